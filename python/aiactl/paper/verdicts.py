"""Verdicts on the paper's claims, computed from the numbers (never hard-coded).

Every claim is checked as a set of elementary comparisons (for example "the
AIA PI with eta = 0.01 has a smaller Ess than both PI and PID").  The verdict
follows from the fraction of comparisons that hold in *our* numbers:

* all hold: **reproduced**;
* at least half hold: **partly**;
* fewer than half: **not reproduced**;
* the comparison cannot be made (missing controller or numbers): **n/a**.

The same comparisons are made on the paper's own numbers and reported next to
ours, so a claim the paper's table itself contradicts is visible.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Mapping, Sequence

from .numbers import PAPER_TABLE3

__all__ = ["Verdict", "MATCH_TOL", "roles", "setting_verdicts", "claims_from_rows", "verdict_of",
           "table1_cells", "table2_rows", "table3_verdicts", "LETTERS"]

REPRODUCED, PARTLY, NOT, NA = "reproduced", "partly", "not reproduced", "n/a"
LETTERS = {REPRODUCED: "R", PARTLY: "P", NOT: "N", NA: "–"}

#: Tolerances of a "match" with a number of Table 1: relative, and absolute
#: (the paper rounds Ts to 0.01 s and OS to 0.1 point).
MATCH_TOL: dict[str, tuple[float, float]] = {"ess": (0.10, 5e-4), "ts": (0.10, 0.01), "os": (0.10, 0.05)}


_NAMES = {"ess": "Ess", "ts": "Ts", "os": "OS", "iae": "IAE", "itae": "ITAE"}


@dataclass(frozen=True)
class Verdict:
    """One claim: the paper's evidence, ours, and the verdict with a one-line reason."""

    key: str
    claim: str
    paper: str
    ours: str
    verdict: str
    reason: str
    holds: int = 0
    total: int = 0

    @property
    def letter(self) -> str:
        """R, P, N or – (n/a)."""
        return LETTERS[self.verdict]

    def as_dict(self) -> dict[str, Any]:
        """Plain dict (for JSON)."""
        return {"key": self.key, "claim": self.claim, "paper": self.paper, "ours": self.ours,
                "verdict": self.verdict, "reason": self.reason, "holds": self.holds, "total": self.total}


def verdict_of(holds: int, total: int) -> str:
    """The verdict rule: all hold -> reproduced, >= half -> partly, else not reproduced."""
    if total == 0:
        return NA
    if holds == total:
        return REPRODUCED
    return PARTLY if 2 * holds >= total else NOT


def _v(x: Any) -> float:
    try:
        f = float(x)
    except (TypeError, ValueError):
        return math.nan
    return f


def _lt(a: float, b: float) -> bool:
    return math.isfinite(a) and (not math.isfinite(b) or a < b)


def _le(a: float, b: float) -> bool:
    return math.isfinite(a) and (not math.isfinite(b) or a <= b)


def _g(x: float) -> str:
    return "—" if not math.isfinite(x) else f"{x:.4g}"


@dataclass(frozen=True)
class Roles:
    """Which label plays which part in the paper's comparison."""

    pi: str | None
    pid: str | None
    fixed: tuple[tuple[float, str], ...]   # (eta, label), increasing eta
    nonlinear: str | None


def roles(entries: Sequence[Any]) -> Roles:
    """Find PI, PID, the fixed-eta AIA controllers and the nonlinear AIA among controller entries."""
    pi = next((e.label for e in entries if e.config.TYPE == "pi"), None)
    pid = next((e.label for e in entries if e.config.TYPE == "pid"), None)
    fixed = tuple(sorted(((float(e.config.eta), e.label) for e in entries if e.config.TYPE == "aia")))
    nl = next((e.label for e in entries if e.config.TYPE == "nonlinear_aia"), None)
    return Roles(pi, pid, fixed, nl)


Values = Mapping[str, Mapping[str, float]]   # label -> metric -> value


Tally = tuple[int, int, list[str]]   # comparisons that hold, comparisons made, why the others fail


def _tally(cases: Iterable[tuple[bool, str]]) -> Tally:
    """Count the comparisons ``(holds, why_not)`` that were made."""
    made = list(cases)
    fails = [why for ok, why in made if not ok]
    return len(made) - len(fails), len(made), fails


def _unknown(x: float, ref: float, *states: Any) -> bool:
    """Neither value is a number and no run diverged: the comparison is not made."""
    return not math.isfinite(x) and not math.isfinite(ref) and "diverged" not in states


def _c1(v: Values, ro: Roles) -> Tally:
    """AIA (fixed and nonlinear) better than both PI and PID on Ess, Ts, OS."""
    base = [b for b in (ro.pi, ro.pid) if b is not None and b in v]
    adapt = [lab for _, lab in ro.fixed] + ([ro.nonlinear] if ro.nonlinear else [])
    adapt = [a for a in adapt if a in v]
    if not base or not adapt:
        return 0, 0, []
    cases = []
    for m in ("ess", "ts", "os"):
        ref = min(_v(v[b].get(m)) for b in base)
        if not math.isfinite(ref):
            continue
        for a in adapt:
            x = _v(v[a].get(m))
            cases.append((_lt(x, ref), f"{a} {_NAMES[m]} {_g(x)} ≥ {_g(ref)}"))
    return _tally(cases)


def _c2(v: Values, ro: Roles) -> Tally:
    """Ess, Ts, OS decrease as eta grows."""
    labs = [lab for _, lab in ro.fixed if lab in v]
    cases = []
    for m in ("ess", "ts", "os"):
        for a, b in zip(labs, labs[1:]):
            xa, xb = _v(v[a].get(m)), _v(v[b].get(m))
            if not _unknown(xa, xb, v[a].get("_state"), v[b].get("_state")):
                cases.append((_lt(xb, xa), f"{_NAMES[m]}: {b} {_g(xb)} ≥ {a} {_g(xa)}"))
    return _tally(cases)


def _close(m: str, x: float, ref: float) -> bool:
    rel, ab = MATCH_TOL[m]
    return math.isfinite(x) and math.isfinite(ref) and abs(x - ref) <= max(rel * abs(ref), ab)


def _c3(v: Values, ro: Roles) -> Tally:
    """Nonlinear AIA close to eta = 1 (within the Table 1 match tolerances)."""
    one = next((lab for eta, lab in ro.fixed if eta == 1.0), None)
    if ro.nonlinear is None or one is None or ro.nonlinear not in v or one not in v:
        return 0, 0, []
    cases = []
    for m in ("ess", "ts", "os"):
        x, ref = _v(v[ro.nonlinear].get(m)), _v(v[one].get(m))
        if _unknown(x, ref, v[one].get("_state")):
            continue
        d = f"{100 * (x / ref - 1):+.0f} %" if math.isfinite(x) and math.isfinite(ref) and ref else "—"
        cases.append((_close(m, x, ref), f"{_NAMES[m]} {_g(x)} vs {_g(ref)} ({d})"))
    return _tally(cases)


def _nonl_no_worse(v: Values, ro: Roles, others: Sequence[str], metrics: Sequence[str],
                   strict: bool = False) -> Tally:
    """Nonlinear AIA no worse than (``strict``: better than) each of ``others`` on each metric."""
    if ro.nonlinear is None or ro.nonlinear not in v:
        return 0, 0, []
    cases = []
    for m in metrics:
        x = _v(v[ro.nonlinear].get(m))
        for lab in others:
            row = v[lab]
            ref = _v(row.get(m))
            if m in row and not _unknown(x, ref, row.get("_state")):
                ok = _lt(x, ref) if strict else _le(x, ref)
                cases.append((ok, f"{_NAMES[m]} {_g(x)} {'≥' if strict else '>'} {lab} {_g(ref)}"))
    return _tally(cases)


def _c4(v: Values, ro: Roles, metrics: Sequence[str] = ("ess", "ts", "os")) -> Tally:
    """Nonlinear AIA no worse than each fixed eta."""
    return _nonl_no_worse(v, ro, [lab for _, lab in ro.fixed if lab in v], metrics)


def _c5(v: Values, ro: Roles) -> Tally:
    """Nonlinear AIA has the lowest Ess, IAE, ITAE of all controllers (Fig. 8): a tie is not 'lowest'."""
    return _nonl_no_worse(v, ro, [lab for lab in v if lab != ro.nonlinear], ("ess", "iae", "itae"), strict=True)


_CLAIMS: tuple[tuple[str, str, Callable[[Values, Roles], Tally]], ...] = (
    ("aia_beats_pi_pid", "AIA PI (every η and the nonlinear gain) beats PI and PID on Ess, Ts and OS", _c1),
    ("larger_eta_better", "Larger η is better: Ess, Ts and OS fall from η = 0.001 to 1", _c2),
    ("nonl_matches_eta1", "The nonlinear AIA matches η = 1 (Ess, Ts, OS within the Table 1 match tolerance)", _c3),
    ("nonl_beats_fixed", "The nonlinear AIA is at least as good as every fixed η on Ess, Ts and OS", _c4),
    ("nonl_best_indices", "The nonlinear AIA has the lowest Ess, IAE and ITAE of all controllers (Fig. 8)", _c5),
)


def _values_from_rows(rows: Sequence[Any]) -> dict[str, dict[str, Any]]:
    out: dict[str, dict[str, Any]] = {}
    for r in rows:
        out[r.label] = {"ess": r.ess, "ts": r.ts, "os": r.os, "iae": r.iae, "itae": r.itae,
                        "_state": "diverged" if r.diverged else "ok"}
    return out


def _values_from_paper(entries: Sequence[Any]) -> dict[str, dict[str, float]]:
    out: dict[str, dict[str, float]] = {}
    for e in entries:
        if e.paper is not None:
            out[e.label] = {k: (math.nan if getattr(e.paper, k) is None else float(getattr(e.paper, k)))
                            for k in ("ess", "ts", "os")}
    return out


def _summary(holds: int, total: int, fails: list[str], n: int = 2) -> str:
    if total == 0:
        return "not applicable"
    s = f"{holds}/{total} comparisons hold"
    if fails:
        s += "; fails: " + "; ".join(fails[:n]) + (f"; … ({len(fails) - n} more)" if len(fails) > n else "")
    return s


def claims_from_rows(rows: Sequence[Any], entries: Sequence[Any]) -> dict[str, str]:
    """Verdict of each claim (key -> verdict) for one set of rows (used for the sensitivity cases)."""
    ro = roles(entries)
    v = _values_from_rows(rows)
    out = {}
    for key, _, fn in _CLAIMS:
        h, t, _f = fn(v, ro)
        out[key] = verdict_of(h, t)
    t2 = table2_rows(rows, entries)
    if t2:
        out["table2"] = _table2_verdict(t2)[0]
    return out


def table1_cells(rows: Sequence[Any], entries: Sequence[Any]) -> list[dict[str, Any]]:
    """Per controller and metric: paper value, ours, ratio and whether it matches (MATCH_TOL)."""
    out = []
    by = {r.label: r for r in rows}
    for e in entries:
        if e.paper is None or e.label not in by:
            continue
        r = by[e.label]
        for m in ("ess", "ts", "os"):
            p = getattr(e.paper, m)
            if p is None:
                continue
            x = _v(getattr(r, m))
            out.append({"label": e.label, "metric": m, "paper": float(p), "ours": x,
                        "ratio": x / p if math.isfinite(x) and p else math.nan,
                        "match": _close(m, x, float(p))})
    return out


def table2_rows(rows: Sequence[Any], entries: Sequence[Any]) -> list[dict[str, Any]]:
    """Table 2: overshoot of each controller minus the nonlinear AIA's, ours and the paper's."""
    ro = roles(entries)
    if ro.nonlinear is None:
        return []
    by = {r.label: r for r in rows}
    if ro.nonlinear not in by:
        return []
    nl = _v(by[ro.nonlinear].os)
    out = []
    for e in entries:
        if e.label == ro.nonlinear or e.label not in by:
            continue
        ours = _v(by[e.label].os) - nl
        paper = e.paper.os_dev if e.paper is not None else None
        if paper is None:
            status = "—"
        elif not math.isfinite(ours):
            status = "no"
        elif abs(ours - paper) <= max(0.1 * abs(paper), 0.1):
            status = "match"
        elif ours > 0 and paper > 0:
            status = "sign"
        else:
            status = "no"
        out.append({"label": e.label, "paper": paper, "ours": ours, "status": status})
    return out


def _table2_verdict(t2: Sequence[Mapping[str, Any]]) -> tuple[str, int, int]:
    rows = [r for r in t2 if r["paper"] is not None]
    if not rows:
        return NA, 0, 0
    match = sum(r["status"] == "match" for r in rows)
    sign = sum(r["status"] in ("match", "sign") for r in rows)
    if match == len(rows):
        return REPRODUCED, match, len(rows)
    if sign == len(rows) or 2 * match >= len(rows):
        return PARTLY, match, len(rows)
    return NOT, match, len(rows)


def table3_verdicts(rows3: Sequence[Mapping[str, Any]] | None, nonl_row: Any | None) -> list[Verdict]:
    """Claims of Table 3 (PSO) from the rows a tuning hook returned (empty if none).

    Each row: ``label`` (as in :data:`aiactl.paper.numbers.PAPER_TABLE3`, e.g. "PSO PI"), ``ts``, ``os``, ``ess``.
    """
    if not rows3 or nonl_row is None:
        return []
    out = []
    nl = {"ts": _v(nonl_row.ts), "os": _v(nonl_row.os), "ess": _v(nonl_row.ess)}
    p_nl = PAPER_TABLE3["NonL AIA"]
    for r in rows3:
        lab = str(r.get("label"))
        p = PAPER_TABLE3.get(lab)
        ours_red = _v(r.get("os")) - nl["os"]
        holds = sum(_lt(nl[m], _v(r.get(m))) for m in ("ts", "os", "ess"))
        paper_red = (p["os"] - p_nl["os"]) if p else math.nan
        paper_holds = sum(p_nl[m] < p[m] for m in ("ts", "os", "ess")) if p else 0
        out.append(Verdict(
            f"table3_{lab.lower().replace(' ', '_')}",
            f"Table 3: the nonlinear AIA beats {lab} on Ts, OS and Ess",
            f"OS reduced by {_g(paper_red)} points; better on {paper_holds}/3",
            f"OS reduced by {_g(ours_red)} points; better on {holds}/3",
            verdict_of(holds, 3),
            f"{lab}: Ts {_g(_v(r.get('ts')))} s, OS {_g(_v(r.get('os')))} %, Ess {_g(_v(r.get('ess')))}",
            holds, 3))
    return out


def setting_verdicts(res: Any, table3_rows: Sequence[Mapping[str, Any]] | None = None) -> list[Verdict]:
    """All verdicts for one setting's result (:class:`aiactl.experiment.SettingResult`)."""
    entries = res.experiment.controllers
    ro = roles(entries)
    ours = _values_from_rows(res.rows)
    paper = _values_from_paper(entries)
    out: list[Verdict] = []
    cells = table1_cells(res.rows, entries)
    if cells:
        n_ok = sum(c["match"] for c in cells)
        bad = [f"{c['label']} {_NAMES[c['metric']]} {_g(c['ours'])} vs {_g(c['paper'])}" for c in cells if not c["match"]]
        out.append(Verdict("table1_values", "Table 1 numbers (Ess, Ts, OS of every controller)",
                           f"{len(cells)} numbers", f"{n_ok}/{len(cells)} match",
                           verdict_of(n_ok, len(cells)), _summary(n_ok, len(cells), bad, 3), n_ok, len(cells)))
    for key, text, fn in _CLAIMS:
        h, t, f = fn(ours, ro)
        if t == 0:
            continue
        if key == "nonl_best_indices":
            ptxt = "claimed (Fig. 8 gives no numbers)"
        else:
            ph, pt, pf = fn(paper, ro) if paper else (0, 0, [])
            ptxt = f"{ph}/{pt} hold in the paper's Table 1" if pt else "—"
            if pf:
                ptxt += " (" + "; ".join(pf[:2]) + ")"
        out.append(Verdict(key, text, ptxt, f"{h}/{t} hold", verdict_of(h, t), _summary(h, t, f), h, t))
    t2 = table2_rows(res.rows, entries)
    if t2:
        verd, m, n = _table2_verdict(t2)
        bad = [f"{r['label']} {_g(r['ours'])} vs {_g(r['paper'])}" for r in t2 if r["status"] != "match" and r["paper"] is not None]
        top = max((r for r in t2 if r["paper"] is not None), key=lambda r: r["paper"], default=None)
        ptxt = "; ".join(f"{r['label']} {_g(r['paper'])}" for r in t2 if r["paper"] is not None)
        out.append(Verdict("table2", "Table 2: overshoot reductions of the nonlinear AIA over each controller",
                           ptxt, "; ".join(f"{r['label']} {_g(r['ours'])}" for r in t2),
                           verd, f"{m}/{n} within 10 % (or 0.1 point)" + ("; off: " + "; ".join(bad[:3]) if bad else "")
                           + ("" if top is None else ""), m, n))
    nonl = next((r for r in res.rows if r.label == ro.nonlinear), None)
    out += table3_verdicts(table3_rows, nonl)
    return out
