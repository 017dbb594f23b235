"""Tables, the report document and the atomic writing of a results folder.

Layout of a results folder::

    report.md, report.html        the report (HTML self-contained: figures embedded)
    results.json                  every table and verdict (deterministic: same input, same bytes)
    run.json                      command, version, date, run times (changes on every run)
    tables/<setting>/<table>.csv|.json
    figures/<setting>/<figure>.png|.svg
    traces/<setting>/<controller>.csv   (Response.to_csv; thinned unless full_traces)
    experiments/<name>.toml       the experiment files used
    .aiactl-results               marker: a folder aiactl may replace

The folder is written by :class:`aiactl._atomic.OutputFolder`: assembled in a
hidden staging folder next to it and swapped into place at the end, under a
lock, so a reader never sees a half-written result; an existing folder is
replaced only if it carries the marker (or is empty).
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from .._version import __version__
from .._atomic import MARKER, OutputFolder, atomic_write_bytes, atomic_write_text
from .._provenance import run_info
from .doc import (Block, Bullets, Code, Column, FigureBlock, Heading, Para, Table, TableBlock, dumps_json, fmt,
                  to_html, to_markdown)
from .figures import FIGURE_CAPTIONS, setting_figures
from ..paper.numbers import PAPER_TABLE3
from ..paper.verdicts import LETTERS, Verdict, claims_from_rows, table1_cells, table2_rows

__all__ = ["MARKER", "METHOD_NOTES", "setting_tables", "write_results", "slug", "thin_response", "Written",
           "verdict_table", "summary_table"]


def _column_keys(labels: Sequence[str]) -> list[str]:
    """CSV-friendly unique column keys from variant labels ("dt = 1e-4 s" -> "dt_1e_4_s")."""
    import re
    keys: list[str] = []
    for i, lab in enumerate(labels):
        k = re.sub(r"[^0-9A-Za-z]+", "_", lab).strip("_").lower() or f"v{i}"
        while k in keys:
            k += f"_{i}"
        keys.append(k)
    return keys

#: Definitions and global choices stated in every report.
METHOD_NOTES: tuple[str, ...] = (
    "Closed loop in aiactl's C core: at t_k = k dt the plant output is measured (sensor model), the "
    "controller computes u_k, the plant advances over dt with u_k held; linear plants are discretised "
    "exactly (zero-order hold).",
    "Error e = r − y on the true position; IAE = ∫|e|dt, ISE = ∫e²dt, ITAE = ∫t|e|dt (trapezoidal rule).",
    "Overshoot OS = 100·max(y − r_final)/step, %. Settling time Ts: the last time y re-enters the band "
    "|y − r_final| ≤ band·step (interpolated), not defined if that happens within the final ess_window.",
    "Ess = |r_final − y(t_end)| ('final') or the mean of |e| over the last ess_window seconds ('mean').",
    "Main tables use aiactl.metrics.step_metrics on the full traces; the control-step sweep and the "
    "nonlinear-gain grid use the C core's summary figures (Ess = |e(t_end)|, Ts = first sample after "
    "the last one outside the band, no final-window rule), which differ from the former by less than one "
    "step where both are defined.",
    "A run whose |r − y| exceeds diverge_limit is stopped: its metrics are '—' and it is marked diverged; "
    "a diverged run never counts as better in a verdict.",
    "Verdict rule: a claim is split into elementary comparisons; all hold in our numbers → reproduced, "
    "at least half → partly, fewer → not reproduced. The same comparisons on the paper's numbers are shown "
    "beside ours. Table 1 'match': within 10 % of the paper's value or within its rounding (Ess 0.0005 mm, "
    "Ts 0.01 s, OS 0.05 point); Table 2 'match': within 10 % or 0.1 point, 'sign': NonL has less overshoot "
    "but the amount differs.",
)

_SENS_METRICS: dict[str, tuple[str, ...]] = {
    "horizon_ess": ("ess",),
    "settle_band": ("ts",),
    "dt": ("os", "ts", "ess"),
    "reading": ("os", "ts", "ess", "kp"),
    "clip": ("os", "ts", "ess"),
}
_GROUP_TITLES = {
    "horizon_ess": "horizon × Ess definition",
    "settle_band": "settling band",
    "dt": "control step (C core summary)",
    "reading": "reading of y_p, y_i in the AIA law",
    "clip": "clipping rule of the nonlinear gain",
}
_METRIC_NAMES = {"ess": "Ess (mm)", "ts": "Ts (s)", "os": "OS (%)", "kp": "final Kp", "iae": "IAE", "itae": "ITAE"}
_CLAIM_SHORT = {
    "aia_beats_pi_pid": "AIA beats PI/PID",
    "larger_eta_better": "larger η better",
    "nonl_matches_eta1": "NonL ≈ η=1",
    "nonl_beats_fixed": "NonL ≥ every η",
    "nonl_best_indices": "NonL best indices",
    "table2": "Table 2",
}


def slug(text: str) -> str:
    """File-name form of a label ('AIA PI, η = 0.1' -> 'aia-pi-eta-0.1')."""
    s = text.replace("η", "eta").lower()
    s = re.sub(r"[^a-z0-9.]+", "-", s).strip("-.")
    return s or "run"


def thin_response(resp: Any, dt: float, full_until: float = 1.0, every: float = 0.01) -> Any:
    """A copy of a response keeping every sample up to ``full_until`` s, then one per ``every`` s."""
    n = len(resp.t)
    stride = max(1, int(round(every / dt)))
    k = int(np.searchsorted(resp.t, full_until, side="right"))
    idx = np.unique(np.concatenate([np.arange(min(k, n)), np.arange(k, n, stride), [n - 1]]))
    if idx.size == n:
        return resp
    return dataclasses.replace(resp, t=resp.t[idx], r=resp.r[idx], y=resp.y[idx], ym=resp.ym[idx],
                               u=resp.u[idx], kp=resp.kp[idx], ki=resp.ki[idx], kd=resp.kd[idx],
                               eta=resp.eta[idx], i_term=resp.i_term[idx], flags=resp.flags[idx])


# ----------------------------------------------------------------------------- tables

def _note(r: Any) -> str:
    if r.diverged:
        return f"diverged at {r.diverged_at:.4g} s"
    parts = []
    if r.gain_overflow:
        parts.append(f"gain overflow ({r.gain_overflow} samples)")
    if r.n_faults:
        parts.append(f"{r.n_faults} faults")
    return ", ".join(parts)


def verdict_table(key: str, title: str, verdicts: Sequence[Verdict]) -> Table:
    """Table of verdicts."""
    return Table(key, title, (Column("claim", "Claim"), Column("paper", "Paper"), Column("ours", "Ours"),
                              Column("verdict", "Verdict"), Column("reason", "Reason")),
                 tuple(v.as_dict() for v in verdicts))


def setting_tables(res: Any, verdicts: Sequence[Verdict],
                   table3: Sequence[Mapping[str, Any]] | None = None) -> dict[str, Table]:
    """Every table of one setting, keyed by file name."""
    exp = res.experiment
    out: dict[str, Table] = _table1(res, exp)
    t2 = table2_rows(res.rows, exp.controllers)
    if t2:
        out["table2"] = Table(
            "table2", f"Table 2 ({exp.setting}): overshoot minus the nonlinear AIA's (points)",
            (Column("label", "Controller"), Column("paper", "paper"), Column("ours", "ours"), Column("status", "status")),
            tuple(t2))
    if table3:
        out["table3"] = _table3(exp, table3)
    out["verdicts"] = verdict_table("verdicts", f"Verdicts ({exp.setting})", verdicts)
    out.update(_sensitivity_tables(res, exp))
    out.update(_grid_tables(res, exp))
    return out


def _table1(res: Any, exp: Any) -> dict[str, Table]:
    """Table 1 (beside the paper's numbers in a paper setting, neutral otherwise) and its indices."""
    out: dict[str, Table] = {}
    paper = {c.label: c.paper for c in exp.controllers}
    cells = {(c["label"], c["metric"]): c for c in table1_cells(res.rows, exp.controllers)}
    rows = []
    for r in res.rows:
        p = paper.get(r.label)
        marks = []
        for m, name in (("ess", "Ess"), ("ts", "Ts"), ("os", "OS")):
            c = cells.get((r.label, m))
            if c is not None:
                marks.append(f"{name} {'✓' if c['match'] else '✗'}")
        rows.append({"label": r.label, "ess_paper": p.ess if p else None, "ess": r.ess,
                     "ts_paper": p.ts if p else None, "ts": r.ts, "os_paper": p.os if p else None, "os": r.os,
                     "match": " ".join(marks) if marks else "", "note": _note(r)})
    ess_note = (f"Ess = {'|e(t_end)|' if exp.ess == 'final' else f'mean |e| over the last {exp.ess_window:g} s'}, "
                f"t_end = {exp.t_end:g} s, dt = {exp.dt:g} s.",)
    if exp.is_paper_setting:
        out["table1"] = Table(
            "table1", f"Table 1 ({exp.setting}): paper vs ours — Ess (mm), Ts (s, {100 * exp.settle_band:g} % band), OS (%)",
            (Column("label", "Controller"), Column("ess_paper", "Ess paper"), Column("ess", "Ess ours"),
             Column("ts_paper", "Ts paper"), Column("ts", "Ts ours"), Column("os_paper", "OS paper"),
             Column("os", "OS ours"), Column("match", "match"), Column("note", "note")),
            tuple(rows), ess_note)
    else:  # a user's own experiment: a neutral comparison, no paper columns
        out["table1"] = Table(
            "table1", f"Comparison ({exp.setting}): Ess, Ts (s, {100 * exp.settle_band:g} % band), OS (%)",
            (Column("label", "Controller"), Column("ess", "Ess"), Column("ts", "Ts"), Column("os", "OS"),
             Column("note", "note")),
            tuple({k: r[k] for k in ("label", "ess", "ts", "os", "note")} for r in rows), ess_note)
    out["table1_indices"] = Table(
        "table1_indices", f"Table 1b ({exp.setting}): error indices, final gains and control effort",
        (Column("label", "Controller"), Column("iae", "IAE (mm·s)"), Column("ise", "ISE (mm²·s)"),
         Column("itae", "ITAE (mm·s²)"), Column("rise", "rise 10–90 % (s)"), Column("kp", "Kp end"),
         Column("ki", "Ki end"), Column("eta_final", "η end"), Column("max_abs_u", "max |u|"),
         Column("time_saturated", "time at u limit (s)"), Column("u_tv", "Σ|Δu| (chatter)"), Column("note", "note")),
        tuple({**r.as_dict(), "note": _note(r)} for r in res.rows))
    return out


def _table3(exp: Any, table3: Sequence[Mapping[str, Any]]) -> Table:
    """Table 3: the PSO-tuned controllers beside the paper's, with the PSO set-up in the title."""
    rows3 = []
    for r in table3:
        p = PAPER_TABLE3.get(str(r.get("label")), {})
        rows3.append({"label": r.get("label"), "ts_paper": p.get("ts"), "ts": r.get("ts"),
                      "os_paper": p.get("os"), "os": r.get("os"), "ess_paper": p.get("ess"),
                      "ess": r.get("ess"), "params": str(r.get("params", "")), "note": str(r.get("note", ""))})
    first = dict(table3[0]) if table3 else {}
    tn = first.get("tune") or {}
    setup = ""
    if first.get("objective"):
        bounds = "; ".join(f"{lab}: " + ", ".join(f"{k} ∈ [{b[0]:g}, {b[1]:g}]{' log' if b[2] == 'log' else ''}"
                                                  for k, b in (r.get("bounds") or {}).items())
                           for lab, r in ((r.get("label"), r) for r in table3))
        setup = (f" — PSO set-up: objective {first['objective']}, {tn.get('particles', '?')} particles × "
                 f"{tn.get('iterations', '?')} iterations, seed {first.get('seed')}, tuned at dt = "
                 f"{tn.get('dt', float('nan')):g} s over {tn.get('t_end', float('nan')):g} s; bounds {bounds}")
    return Table(
        "table3", f"Table 3 ({exp.setting}): PSO-tuned controllers vs the nonlinear AIA{setup}",
        (Column("label", "Controller"), Column("ts_paper", "Ts paper"), Column("ts", "Ts ours"),
         Column("os_paper", "OS paper"), Column("os", "OS ours"), Column("ess_paper", "Ess paper"),
         Column("ess", "Ess ours"), Column("params", "parameters"), Column("note", "note")),
        tuple(rows3))


def _sensitivity_tables(res: Any, exp: Any) -> dict[str, Table]:
    """The sensitivity cases: all of them, one table per group and metric, and the verdicts under each."""
    out: dict[str, Table] = {}
    groups: dict[str, list[Any]] = {}
    for v in res.variants:
        groups.setdefault(v.group, []).append(v)
    long_rows = []
    for v in res.variants:
        for r in v.rows:
            long_rows.append({"group": v.group, "variant": v.label, **r.as_dict()})
    if long_rows:
        out["sensitivity"] = Table(
            "sensitivity", f"All sensitivity cases ({exp.setting})",
            tuple(Column(k, k) for k in ("group", "variant", "label", "ess", "ts", "os", "iae", "itae", "kp",
                                         "max_abs_u", "diverged_at", "ess_def", "horizon", "band")),
            tuple(long_rows))
    for gname, vs in groups.items():
        for m in _SENS_METRICS.get(gname, ("ess", "ts", "os")):
            keys = _column_keys([v.label for v in vs])
            cols = [Column("label", "Controller")] + [Column(k, v.label) for k, v in zip(keys, vs)]
            trs = []
            for j, e in enumerate(exp.controllers):
                row: dict[str, Any] = {"label": e.label}
                for k, v in zip(keys, vs):
                    r = v.rows[j]
                    row[k] = "div." if r.diverged else getattr(r, m)
                trs.append(row)
            out[f"sens_{gname}_{m}"] = Table(
                f"sens_{gname}_{m}", f"Sensitivity ({exp.setting}) to the {_GROUP_TITLES.get(gname, gname)}: "
                f"{_METRIC_NAMES.get(m, m)}", tuple(cols), tuple(trs))
    if res.variants:
        rob = [{"variant": "main (Table 1 choices)", **{k: LETTERS[x] for k, x in claims_from_rows(res.rows, exp.controllers).items()}}]
        for v in res.variants:
            rob.append({"variant": f"{_GROUP_TITLES.get(v.group, v.group)}: {v.label}",
                        **{k: LETTERS[x] for k, x in claims_from_rows(v.rows, exp.controllers).items()}})
        keys = [k for k in _CLAIM_SHORT if k in rob[0]]
        out["robustness"] = Table(
            "robustness", f"Verdicts under each alternative choice ({exp.setting}; R reproduced, P partly, N not)",
            (Column("variant", "case"), *(Column(k, _CLAIM_SHORT[k]) for k in keys)), tuple(rob))
    return out


def _grid_tables(res: Any, exp: Any) -> dict[str, Table]:
    """The (k_n, e_max) grid of the nonlinear gain: every point, and the ITAE ratio as a pivot."""
    out: dict[str, Table] = {}
    g = res.grid
    if g is not None:
        b = g.baseline
        lr = []
        for i, k in enumerate(g.k_n):
            for j, e in enumerate(g.e_max):
                d = bool(g.diverged[i, j])
                lr.append({"k_n": float(k), "e_max": float(e), "eta_max": math.cosh(k * e),
                           "itae": g.itae[i, j], "iae": g.iae[i, j], "os": g.os[i, j], "ts": g.ts[i, j],
                           "ess": g.ess[i, j], "diverged": d,
                           "itae_ratio": (g.itae[i, j] / b["itae"]) if not d and b["itae"] else None,
                           "os_diff": (g.os[i, j] - b["os"]) if not d else None})
        out["grid"] = Table(
            "grid", f"Nonlinear-gain grid ({exp.setting}); baseline {g.baseline_label}: ITAE {fmt(b['itae'])}, "
            f"OS {fmt(b['os'])} %",
            tuple(Column(k, k) for k in ("k_n", "e_max", "eta_max", "itae", "iae", "os", "ts", "ess", "diverged",
                                         "itae_ratio", "os_diff")), tuple(lr))
        piv = []
        for i, k in enumerate(g.k_n):
            row: dict[str, Any] = {"k_n": float(k)}
            for j, e in enumerate(g.e_max):
                row[f"e{j}"] = "div." if g.diverged[i, j] else g.itae[i, j] / b["itae"]
            piv.append(row)
        out["grid_itae_ratio"] = Table(
            "grid_itae_ratio", f"ITAE of the nonlinear AIA / ITAE of {g.baseline_label} ({exp.setting}); "
            "rows k_n (1/mm), columns e_max (mm); < 1 is better",
            (Column("k_n", "k_n \\ e_max"), *(Column(f"e{j}", f"{e:g}") for j, e in enumerate(g.e_max))), tuple(piv))
    return out


def summary_table(results: Sequence[Any], verdicts: Mapping[str, Sequence[Verdict]]) -> Table:
    """Claims x settings."""
    claims: dict[str, str] = {}
    for name in verdicts:
        for v in verdicts[name]:
            claims.setdefault(v.key, v.claim)
    cols = [Column("claim", "Claim")] + [Column(r.experiment.setting, r.experiment.setting) for r in results]
    rows = []
    for key, text in claims.items():
        row: dict[str, Any] = {"claim": text}
        for r in results:
            vs = {v.key: v for v in verdicts.get(r.experiment.name, ())}
            row[r.experiment.setting] = vs[key].verdict if key in vs else "n/a"
        rows.append(row)
    return Table("summary", "Which of the paper's claims survive in each setting", tuple(cols), tuple(rows))


# ----------------------------------------------------------------------------- document

def _setting_blocks(res: Any, tables: Mapping[str, Table], figs: Mapping[str, str], fig_png: Mapping[str, bytes],
                    table3_note: str | None, level: int = 2) -> list[Block]:
    exp = res.experiment
    blocks: list[Block] = [Heading(level, f"Setting “{exp.setting}”: {exp.title}")]
    if exp.description:
        blocks.append(Para(exp.description.replace("\n", " ")))
    s = exp.sensor
    blocks.append(Bullets((
        f"experiment file: `{Path(exp.source).name}` (copied to `experiments/`)",
        f"plant: {exp.plant_name()}; reference: {exp.reference.describe()}",
        f"dt = {exp.dt:g} s, t_end = {exp.t_end:g} s, substeps = {exp.substeps}, settling band "
        f"{100 * exp.settle_band:g} %, Ess '{exp.ess}' (window {exp.ess_window:g} s), diverge limit {fmt(exp.diverge_limit)}",
        f"sensor: quantum {s.quantum:g}, noise σ {s.noise_std:g}, seed {s.seed}, delay {s.delay} samples",
        f"controller limits: u ∈ [{fmt(exp.controllers[0].config.u_min)}, {fmt(exp.controllers[0].config.u_max)}], "
        f"anti-windup '{exp.controllers[0].config.antiwindup}'",
    )))
    if exp.assumptions:
        blocks.append(Para("**Assumptions of this setting** (from the experiment file):"))
        blocks.append(Bullets(exp.assumptions))
    for key in ("table1", "table1_indices", "table2", "table3"):
        if key in tables:
            blocks.append(TableBlock(tables[key]))
    if "table3" not in tables and exp.is_paper_setting:
        blocks.append(Para(f"**Table 3 (PSO).** {table3_note or 'Not run.'}"))
    if exp.is_paper_setting or tables["verdicts"].rows:
        blocks.append(TableBlock(tables["verdicts"]))
    for name in ("fig6_output", "fig7_error", "fig8_indices", "gains", "control"):
        if name in figs:
            blocks.append(FigureBlock(figs[name], figs[name][:-4] + ".svg", fig_png[name], FIGURE_CAPTIONS[name]))
    sens = [k for k in tables if k.startswith("sens_")]
    if sens:
        blocks.append(Heading(level + 1, f"Sensitivity ({exp.setting})"))
        blocks.append(Para("How much the numbers move when a choice the paper does not state changes; "
                           "every other choice as in Table 1."))
        for k in sens:
            blocks.append(TableBlock(tables[k]))
        if "robustness" in tables:
            blocks.append(TableBlock(tables["robustness"]))
    if "grid_itae_ratio" in tables:
        blocks.append(Heading(level + 1, f"Nonlinear gain over (k_n, e_max) ({exp.setting})"))
        g = res.grid
        nd = int(g.diverged.sum())
        fin = ~g.diverged
        better = int(np.sum((g.itae < g.baseline["itae"]) & fin))
        worse = int(np.sum((g.itae > g.baseline["itae"]) & fin))
        blocks.append(Para(f"{g.itae.size} combinations in one simulate_batch call ({g.runtime:.2f} s): "
                           f"ITAE better than {g.baseline_label} in {better}, worse in {worse}, equal in "
                           f"{g.itae.size - better - worse - nd}, diverged in {nd}. η(e) = cosh(k_n·ē) lies in "
                           "[1, cosh(k_n·e_max)], so k_n = 0 is η = 1 exactly."))
        blocks.append(TableBlock(tables["grid_itae_ratio"]))
        if "grid" in figs:
            blocks.append(FigureBlock(figs["grid"], figs["grid"][:-4] + ".svg", fig_png["grid"], FIGURE_CAPTIONS["grid"]))
    return blocks


@dataclass(frozen=True)
class Written:
    """Paths written by :func:`write_document`."""

    out: Path
    report_md: Path
    report_html: Path
    results_json: Path
    files: tuple[str, ...]
    text: str


@dataclass(frozen=True, eq=False)
class Document:
    """A results folder before it is written: every file's content, in writing order.

    Attributes
    ----------
    entries : tuple of (str, bytes | str | Response)
        Relative path and content; a trace is the response itself (written
        by its ``to_csv``).
    results : dict
        The content of ``results.json`` (deterministic: same input, same bytes).
    run : dict
        The content of ``run.json`` (command, version, date, timings).
    text : str
        The terminal text: side-by-side tables and verdicts.
    """

    entries: tuple[tuple[str, Any], ...]
    results: Mapping[str, Any]
    run: Mapping[str, Any]
    text: str


def build_document(results: Sequence[Any], *, verdicts: Mapping[str, Sequence[Verdict]], command: str,
                   quick: bool = False, full_traces: bool = False, runtime: float | None = None,
                   table3: Mapping[str, Sequence[Mapping[str, Any]] | None] | None = None,
                   table3_notes: Mapping[str, str] | None = None, title: str | None = None,
                   intro: Sequence[Block] = (), extra_meta: Mapping[str, Any] | None = None,
                   tick: Callable[[str], None] | None = None, headline: Sequence[Block] = ()) -> Document:
    """The document of one or more settings' results: tables, figures, traces, report text.

    Parameters
    ----------
    results : sequence of SettingResult
        One per experiment.
    verdicts : mapping
        Experiment name -> its verdicts (:func:`aiactl.paper.verdicts.setting_verdicts`;
        empty for an experiment outside the paper's settings).
    command : str
        The command line recorded in the report.
    quick, full_traces : bool
        Quick mode (recorded); every sample in the trace CSVs.
    runtime : float, optional
        Seconds of simulation, recorded.
    table3, table3_notes : mapping, optional
        Experiment name -> Table 3 rows, or why there are none.
    title : str, optional
        Title of the report.
    intro : sequence of Block
        Blocks after the first screen (the details of the settings follow them).
    headline : sequence of Block
        The first screen, right under the title and above the claims x settings table: the
        question and the answer (e.g. the recommended controller with its held-out figures).
    extra_meta : mapping, optional
        More entries of ``run.json``.
    tick : callable, optional
        Called with a stage name after each setting's figures and after the report text.

    Returns
    -------
    Document
    """
    table3 = table3 or {}
    table3_notes = table3_notes or {}
    tick = tick or (lambda s: None)
    entries: list[tuple[str, Any]] = []

    def put(rel: str, data: Any) -> None:
        entries.append((rel, data))

    per_setting: dict[str, Any] = {}
    body: list[Block] = []
    text: list[str] = []
    for res in results:
        exp = res.experiment
        name = exp.setting
        t3 = table3.get(exp.name)
        setting_v = list(verdicts.get(exp.name, ()))
        tables = setting_tables(res, setting_v, t3)
        put(f"experiments/{Path(exp.source).name}", exp.text or "")
        for k, t in tables.items():
            put(f"tables/{name}/{k}.csv", t.to_csv())
            put(f"tables/{name}/{k}.json", dumps_json(t.to_json()))
        figs: dict[str, str] = {}
        pngs: dict[str, bytes] = {}
        for fname, (png, svg) in setting_figures(res).items():
            put(f"figures/{name}/{fname}.png", png)
            put(f"figures/{name}/{fname}.svg", svg)
            figs[fname] = f"figures/{name}/{fname}.png"
            pngs[fname] = png
        used: set[str] = set()
        for resp in res.responses:
            s = slug(resp.label)
            while s in used:
                s += "_"
            used.add(s)
            put(f"traces/{name}/{s}.csv", resp if full_traces else thin_response(resp, exp.dt))
        body += _setting_blocks(res, tables, figs, pngs, table3_notes.get(exp.name))
        per_setting[exp.name] = {
            "experiment": exp.describe(),
            "tables": {k: t.to_json() for k, t in tables.items()},
            "verdicts": [v.as_dict() for v in setting_v],
        }
        text.append(f"== {exp.title} [{exp.setting}] ==")
        text.append(tables["table1"].to_text())
        if "table2" in tables:
            text.append(tables["table2"].to_text())
        for v in setting_v:
            text.append(f"  [{v.verdict}] {v.claim} — {v.reason}")
        tick(f"figures and tables of {exp.name}")
    summ = summary_table(results, verdicts)
    put("tables/summary.csv", summ.to_csv())
    put("tables/summary.json", dumps_json(summ.to_json()))
    doc_results = {"aiactl_version": __version__, "quick": quick,
                   "settings": per_setting, "summary": summ.to_json()}
    doc_results["headline"] = [b.text for b in headline if isinstance(b, Para)]
    put("results.json", dumps_json(doc_results))
    meta = run_info(command)
    now = _dt.datetime.fromisoformat(meta["date"])
    meta.update({"runtime_s": runtime, "quick": quick, "python": meta["versions"]["python"],
                 "numpy": meta["versions"]["numpy"],
                 "timings_s": {r.experiment.name: dict(r.timings) for r in results},
                 **(dict(extra_meta) if extra_meta else {})})
    put("run.json", dumps_json(meta))
    ttl = title or "aiactl results"
    head: list[Block] = [
        Heading(1, ttl),
        *headline,
        TableBlock(summ),
        Para(f"aiactl {__version__} · {now.strftime('%Y-%m-%d %H:%M UTC')}"
             + (f" · simulations and metrics {runtime:.1f} s (figures and files not included)"
                if runtime is not None else "") + (" · **quick mode**" if quick else "")
             + f" · command: `{command}`"),
        *intro,
        Heading(2, "Method and definitions"),
        Bullets(METHOD_NOTES),
    ]
    blocks = head + body + [
        Heading(2, "Files"),
        Para("`results.json` holds every table and verdict (identical on a re-run); `run.json` the command, "
             "version, date and timings; `tables/<setting>/` CSV and JSON of each table; "
             "`figures/<setting>/` PNG and SVG; `traces/<setting>/` one CSV per controller "
             "(columns t, r, y, ym, u, e, kp, ki, kd, eta, i_term, flags"
             + ("" if full_traces else "; every sample up to 1 s, then one per 10 ms") + "); "
             "`experiments/` the experiment files used."),
    ]
    put("report.md", to_markdown(blocks))
    put("report.html", to_html(blocks, ttl))
    tick("report.md and report.html")
    return Document(tuple(entries), doc_results, meta, "\n".join(text))


def write_document(doc: Document, out: str | Path | OutputFolder) -> Written:
    """Write a document's files into ``out`` (atomically, see the module docstring).

    Parameters
    ----------
    doc : Document
        As :func:`build_document` made it.
    out : path or OutputFolder
        The results folder; an open :class:`~aiactl._atomic.OutputFolder`
        (taken at the start of a long run, so that its lock covers the run)
        is written into and swapped in by its owner.

    Returns
    -------
    Written
        Paths, and the terminal text.
    """
    if not isinstance(out, OutputFolder):
        with OutputFolder(out) as folder:
            return write_document(doc, folder)
    stage = out.path
    files: list[str] = []
    for rel, data in doc.entries:
        p = stage / rel
        if isinstance(data, str):
            atomic_write_text(p, data)
        elif isinstance(data, bytes):
            atomic_write_bytes(p, data)
        else:  # a Response: its trace CSV
            p.parent.mkdir(parents=True, exist_ok=True)
            data.to_csv(p)
        files.append(rel)
    dst = out.out
    return Written(dst, dst / "report.md", dst / "report.html", dst / "results.json", tuple(files), doc.text)


def write_results(results: Sequence[Any], out: str | Path | OutputFolder, *,
                  verdicts: Mapping[str, Sequence[Verdict]], command: str, **options: Any) -> Written:
    """:func:`build_document` then :func:`write_document` (the options as for the former).

    Parameters
    ----------
    results : sequence of SettingResult
        One per experiment.
    out : path or OutputFolder
        The results folder.
    verdicts : mapping
        Experiment name -> its verdicts.
    command : str
        The command line recorded in the report.
    **options
        Keywords of :func:`build_document`.

    Returns
    -------
    Written
    """
    return write_document(build_document(results, verdicts=verdicts, command=command, **options), out)
