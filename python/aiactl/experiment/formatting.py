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


def _dash_reasons(r: Row) -> list[str]:
    """Why each "—" of our columns is there (empty when there is none)."""
    if r.diverged:
        return [f"diverged at {r.diverged_at:.4g} s: the run stopped, its metrics are undefined"]
    out = []
    if not math.isfinite(r.ts):
        out.append(f"Ts —: still outside the {100 * r.band:g} % band in the final window, not settled")
    for name, v in (("Ess", r.ess), ("OS", r.os), ("IAE", r.iae), ("ITAE", r.itae), ("Kp end", r.kp),
                    ("max|u|", r.max_abs_u)):
        if not math.isfinite(v):
            out.append(f"{name} —: not finite (a non-finite output or gain)")
    if r.gain_overflow:
        out.append(f"gain overflow ({r.gain_overflow} samples)")
    return out


def format_rows(rows: Sequence[Row], paper: Mapping[str, PaperRow | None] | None = None) -> str:
    """Aligned text table of rows; with `paper`, the paper's Ess, Ts, OS beside ours.

    Every "—" is explained: in the note of its row (our numbers), or under the
    table (a number the paper does not give).  Without `paper` (an experiment
    outside the paper's settings) there are no paper columns.
    """
    show_paper = paper is not None
    paper = paper or {}
    head = ["controller", "Ess"] + (["(paper)"] if show_paper else []) + ["Ts s"] + \
        (["(paper)"] if show_paper else []) + ["OS %"] + (["(paper)"] if show_paper else []) + \
        ["IAE", "ITAE", "Kp end", "max|u|", "note"]
    body = []
    no_paper = []
    for r in rows:
        p = paper.get(r.label)
        cells = [r.label]
        for key in ("ess", "ts", "os"):
            cells.append(_fmt(getattr(r, key)))
            if show_paper:
                cells.append(_fmt(getattr(p, key) if p else None))
        if show_paper and (p is None or any(getattr(p, k) is None for k in ("ess", "ts", "os"))):
            no_paper.append(r.label)
        cells += [_fmt(r.iae), _fmt(r.itae), _fmt(r.kp), _fmt(r.max_abs_u), "; ".join(_dash_reasons(r))]
        body.append(cells)
    w = [max(len(x[j]) for x in [head] + body) for j in range(len(head))]
    lines = ["  ".join(h.ljust(w[0]) if j == 0 else h.rjust(w[j]) for j, h in enumerate(head)).rstrip()]
    lines.append("  ".join("-" * x for x in w))
    for b in body:
        lines.append("  ".join(c.ljust(w[0]) if j == 0 else c.rjust(w[j]) for j, c in enumerate(b)).rstrip())
    if no_paper:
        lines.append(f"(paper) —: the paper gives no number for {', '.join(no_paper)}")
    return "\n".join(lines)
