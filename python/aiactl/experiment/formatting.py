"""Text output of an experiment: the aligned comparison table ``aiactl run`` prints."""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

import numpy as np

from .results import Row
from .schema import PaperRow

__all__ = ["format_rows"]


def _fmt(v: Any) -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        x = float(v)
        return "—" if not math.isfinite(x) else f"{x:.4g}"
    return str(v)


def format_rows(rows: Sequence[Row], paper: Mapping[str, PaperRow | None] | None = None) -> str:
    """Aligned text table of rows, with the paper's Ess, Ts, OS beside ours when given."""
    paper = paper or {}
    head = ["controller", "Ess", "(paper)", "Ts s", "(paper)", "OS %", "(paper)", "IAE", "ITAE", "Kp end",
            "max|u|", "note"]
    body = []
    for r in rows:
        p = paper.get(r.label)
        note = f"diverged at {r.diverged_at:.4g} s" if r.diverged else ("gain overflow" if r.gain_overflow else "")
        body.append([r.label, _fmt(r.ess), _fmt(p.ess if p else None), _fmt(r.ts), _fmt(p.ts if p else None),
                     _fmt(r.os), _fmt(p.os if p else None), _fmt(r.iae), _fmt(r.itae), _fmt(r.kp),
                     _fmt(r.max_abs_u), note])
    w = [max(len(x[j]) for x in [head] + body) for j in range(len(head))]
    lines = ["  ".join(h.ljust(w[0]) if j == 0 else h.rjust(w[j]) for j, h in enumerate(head)).rstrip()]
    lines.append("  ".join("-" * x for x in w))
    for b in body:
        lines.append("  ".join(c.ljust(w[0]) if j == 0 else c.rjust(w[j]) for j, c in enumerate(b)).rstrip())
    return "\n".join(lines)
