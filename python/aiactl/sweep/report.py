"""Summary and report of a sweep: per-controller percentiles, failure rates, worst runs, figures.

Percentiles are NumPy's default (linear interpolation) over the runs whose
value is finite; a diverged run has NaN figures and counts in the failure
rates only.  The worst runs are written as single-run TOML files that
``aiactl simulate --config`` re-runs.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import pyarrow as pa
from matplotlib.figure import Figure

from .._version import __version__
from ..runfile import run_config_toml
from ..report.doc import Bullets, Column, FigureBlock, Heading, Para, Table, TableBlock, dumps_json, to_html, to_markdown
from ..report.figures import _colors, render
from ..simulate import simulate
from .engine import FAILURES, write_atomic
from .spec import RunInput, SweepSpec

__all__ = ["SUMMARY_METRICS", "summarize", "worst_runs", "write_report", "rerun"]

#: Metrics summarised per controller (median, 5th and 95th percentiles).
SUMMARY_METRICS: tuple[str, ...] = ("overshoot", "rise_time", "settling_time", "final_error", "iae", "itae",
                                    "hunt_pp", "hunt_mean_abs_e", "reversal_rate", "max_abs_u",
                                    "time_saturated", "max_kp", "final_kp")
_UNITS = {"overshoot": "%", "rise_time": "s", "settling_time": "s", "final_error": "mm", "iae": "mm s",
          "itae": "mm s²", "hunt_pp": "mm", "hunt_mean_abs_e": "mm", "reversal_rate": "1/s", "max_abs_u": "",
          "time_saturated": "s", "max_kp": "", "final_kp": ""}


def _col(table: pa.Table, name: str) -> np.ndarray:
    return table.column(name).to_numpy(zero_copy_only=False)


#: Failure causes whose runs count as +inf in every percentile (the run stopped: its figures are those
#: of a partial run).  A NaN figure (a settling time of a run that never settled) counts as +inf too.
FAILED_INF: tuple[str, ...] = ("diverged", "non_finite")


def _percentiles(x: np.ndarray, bad: np.ndarray) -> dict[str, float]:
    """p5, median and p95 of `x` with the `bad` runs as +inf: a percentile that reaches into them is +inf."""
    if not x.size:
        return {"p5": math.nan, "median": math.nan, "p95": math.nan}
    if not bad.any():
        p5, p50, p95 = np.percentile(x, [5, 50, 95])
        return {"p5": float(p5), "median": float(p50), "p95": float(p95)}
    big = np.finfo(float).max
    y = np.where(bad, big, x)
    top = float(np.max(x[~bad])) if (~bad).any() else -math.inf
    out = {}
    for k, q in (("p5", 5), ("median", 50), ("p95", 95)):
        v = float(np.percentile(y, q))
        out[k] = math.inf if v > top else v
    return out


def summarize(table: pa.Table, metrics: Sequence[str] = SUMMARY_METRICS) -> dict[str, Any]:
    """Per-controller statistics of a sweep table.

    Parameters
    ----------
    table : pyarrow.Table
        A sweep table (:func:`run` or :func:`load`).
    metrics : sequence of str
        Metric columns to summarise (default :data:`SUMMARY_METRICS`).  Failed runs count in every
        percentile: a run that diverged or met a non-finite value (``FAILED_INF``), and a NaN
        value (the settling time of a run that never settled), count as +inf, so a percentile that
        reaches them is +inf.

    Returns
    -------
    dict
        ``{label: {"runs": n, "failures": {cause: count}, "failure_rate": {cause: fraction},
        "metrics": {name: {"n": runs with a value, "failed": runs counted as +inf, "p5": .., "median": ..,
        "p95": ..}}}}``
        in the order the controllers first appear.

    Examples
    --------
    >>> import aiactl.sweep as sw
    >>> spec = sw.parse_spec(sw.EXAMPLE_SWEEP)      # 4 runs of 2 s, see EXAMPLE_SWEEP
    >>> s = sw.summarize(sw.run_chunk(spec, 0))
    >>> s["PI"]["runs"], s["PI"]["failures"]["diverged"], s["PI"]["metrics"]["itae"]["n"]
    (4, 0, 4)
    """
    labels = _col(table, "controller")
    fail = _col(table, "failure")
    out: dict[str, Any] = {}
    for lab in dict.fromkeys(labels.tolist()):
        sel = labels == lab
        n = int(sel.sum())
        counts = {c: int(np.count_nonzero(fail[sel] == c)) for c in FAILURES}
        ms: dict[str, Any] = {}
        stopped = np.isin(fail[sel], FAILED_INF)
        for m in metrics:
            x = _col(table, m)[sel].astype(float)
            bad = stopped | ~np.isfinite(x)
            ms[m] = {"n": int(np.count_nonzero(~bad)), "failed": int(np.count_nonzero(bad)),
                     **_percentiles(x, bad)}
        out[lab] = {"runs": n, "failures": counts,
                    "failure_rate": {c: (v / n if n else math.nan) for c, v in counts.items()},
                    "metrics": ms}
    return out


def worst_runs(table: pa.Table, k: int, metric: str = "itae") -> dict[str, list[int]]:
    """Run indices of the k worst runs per controller.

    Failed runs (diverged, non-finite) come first, then the largest `metric` (NaN last);
    ties go to the lower run index.

    Parameters
    ----------
    table : pyarrow.Table
        A sweep table.
    k : int
        Runs per controller.
    metric : str
        The metric column that ranks the runs.

    Returns
    -------
    dict of str to list of int
        Run indices by controller label.

    Examples
    --------
    >>> import aiactl.sweep as sw
    >>> spec = sw.parse_spec(sw.EXAMPLE_SWEEP)      # 4 runs of 2 s, see EXAMPLE_SWEEP
    >>> worst = sw.worst_runs(sw.run_chunk(spec, 0), 2)
    >>> list(worst), len(worst["PI"])
    (['PI'], 2)
    """
    labels = _col(table, "controller")
    runs = _col(table, "run")
    fail = _col(table, "failure")
    val = _col(table, metric).astype(float)
    out: dict[str, list[int]] = {}
    for lab in dict.fromkeys(labels.tolist()):
        idx = np.flatnonzero(labels == lab)
        hard = np.isin(fail[idx], ("diverged", "non_finite"))
        v = np.where(np.isfinite(val[idx]), val[idx], -np.inf)
        order = np.lexsort((runs[idx], -v, ~hard))
        out[lab] = [int(runs[idx][j]) for j in order[:k]]
    return out


def rerun(spec: SweepSpec, index: int) -> Any:
    """Run one run of a sweep again through :func:`aiactl.simulate` (same inputs, same summary bit for bit).

    Parameters
    ----------
    spec : SweepSpec
        The sweep.
    index : int
        Run index (the table's ``run`` column).

    Returns
    -------
    aiactl.Response

    Examples
    --------
    >>> import aiactl.sweep as sw
    >>> spec = sw.parse_spec(sw.EXAMPLE_SWEEP)      # 4 runs of 2 s, see EXAMPLE_SWEEP
    >>> row = sw.run_chunk(spec, 0).slice(1, 1).to_pylist()[0]
    >>> resp = sw.rerun(spec, 1)
    >>> resp.summary["itae"] == row["itae"]
    True
    """
    r = spec.runs([index])[0]
    b = spec.base
    return simulate(r.plant, r.controller, r.reference, b.t_end, b.dt, substeps=b.substeps, sensor=r.sensor,
                    settle_band=b.settle_band, diverge_limit=None if math.isinf(b.diverge_limit) else b.diverge_limit,
                    precision=b.precision, label=r.label, ess_window=spec.ess_window)


def run_toml(spec: SweepSpec, r: RunInput) -> str:
    """Single-run TOML of run r (``aiactl simulate --config``)."""
    b = spec.base
    sim = {"dt": b.dt, "t_end": b.t_end, "substeps": b.substeps, "settle_band": b.settle_band,
           "precision": b.precision}
    if not math.isinf(b.diverge_limit):
        sim["diverge_limit"] = b.diverge_limit
    head = (f"aiactl {__version__} sweep {spec.name!r}: run {r.index} (scenario {r.scenario}, controller "
            f"{r.label!r}), seed {spec.seed}\nre-run: aiactl simulate --config THIS_FILE\n"
            f"hunting figures of the sweep: last {spec.ess_window:g} s (simulate --config: last 10 % of t_end)")
    return run_config_toml(r.controller, r.plant, r.reference, r.sensor, sim, header=head)


# ----------------------------------------------------------------------------- figures

def _by_ctrl(table: pa.Table, metric: str) -> dict[str, np.ndarray]:
    labels = _col(table, "controller")
    x = _col(table, metric).astype(float)
    return {lab: x[labels == lab] for lab in dict.fromkeys(labels.tolist())}


def fig_box(table: pa.Table) -> Figure:
    """Box plots per controller of ITAE, settling time, overshoot and hunting amplitude."""
    ms = ("itae", "settling_time", "overshoot", "hunt_pp")
    fig = Figure(figsize=(11, 6.5), layout="constrained")
    axs = fig.subplots(2, 2)
    for ax, m in zip(axs.ravel(), ms):
        d = _by_ctrl(table, m)
        data = [v[np.isfinite(v)] for v in d.values()]
        ax.boxplot([x if x.size else [np.nan] for x in data], whis=(5, 95), showfliers=True,
                   flierprops={"markersize": 2})
        ax.set_xticks(range(1, len(d) + 1), list(d), rotation=15, fontsize=8)
        ax.set_title(f"{m} [{_UNITS.get(m, '')}] (whiskers 5–95 %, finite runs)", fontsize=9)
        pos = np.concatenate([x[x > 0] for x in data] + [np.array([])])
        if pos.size and pos.max() / max(pos.min(), 1e-300) > 100:
            ax.set_yscale("log")
        ax.grid(alpha=0.3)
    return fig


def fig_cdf(table: pa.Table) -> Figure:
    """Empirical CDFs of ITAE and settling time (a failed run counts as +inf: the curve ends below 1)."""
    fig = Figure(figsize=(11, 4), layout="constrained")
    axs = fig.subplots(1, 2)
    for ax, m in zip(axs, ("itae", "settling_time")):
        d = _by_ctrl(table, m)
        for (lab, v), c in zip(d.items(), _colors(len(d))):
            x = np.sort(v[np.isfinite(v)])
            if x.size:
                ax.step(x, np.arange(1, x.size + 1) / v.size, where="post", label=lab, color=c)
        ax.set_xlabel(f"{m} [{_UNITS.get(m, '')}]")
        ax.set_ylabel("fraction of runs")
        ax.set_ylim(0, 1.02)
        if m == "itae":
            ax.set_xscale("log")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    return fig


def fig_vs_params(table: pa.Table, params: Sequence[str], metric: str = "itae") -> Figure | None:
    """The metric against each swept numeric input, one colour per controller."""
    cols = [p for p in params if p in table.column_names and pa.types.is_floating(table.schema.field(p).type)]
    if not cols:
        return None
    n = len(cols)
    nc = min(3, n)
    nr = (n + nc - 1) // nc
    fig = Figure(figsize=(4 * nc, 3.2 * nr), layout="constrained")
    axs = np.atleast_1d(fig.subplots(nr, nc)).ravel()
    labels = _col(table, "controller")
    y = _col(table, metric).astype(float)
    uniq = list(dict.fromkeys(labels.tolist()))
    for ax, p in zip(axs, cols):
        x = _col(table, p).astype(float)
        for lab, c in zip(uniq, _colors(len(uniq))):
            s = labels == lab
            ax.scatter(x[s], y[s], s=4, alpha=0.5, color=c, label=lab)
        ax.set_xlabel(p, fontsize=8)
        ax.set_ylabel(metric, fontsize=8)
        pos = y[np.isfinite(y) & (y > 0)]
        if pos.size and pos.max() / pos.min() > 100:
            ax.set_yscale("log")
        ax.grid(alpha=0.3)
    axs[0].legend(fontsize=6, markerscale=3)
    for ax in axs[n:]:
        ax.set_visible(False)
    return fig


def fig_gains(responses: Sequence[Any], labels: Sequence[str], points: int = 2000) -> Figure:
    """Kp(t) and Ki(t) of every run (a single-scenario sweep, e.g. the drift study), thinned to `points`."""
    fig = Figure(figsize=(11, 4.2), layout="constrained")
    axs = fig.subplots(1, 2)
    for resp, lab, c in zip(responses, labels, _colors(len(responses))):
        step = max(1, len(resp.t) // points)
        sl = slice(0, None, step)
        axs[0].plot(resp.t[sl], resp.kp[sl], lw=1.0, color=c, label=lab)
        axs[1].plot(resp.t[sl], resp.ki[sl], lw=1.0, color=c, label=lab)
    for ax, name in zip(axs, ("Kp", "Ki")):
        ax.set_xlabel("t [s]")
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
        raw = np.concatenate([getattr(r, name.lower()) for r in responses])
        raw = raw[np.isfinite(raw)]
        vals = np.abs(raw[raw != 0])
        if vals.size and vals.max() / vals.min() > 50:
            if np.all(raw > 0):
                ax.set_yscale("log")
            else:  # a gain that changes sign: log scale away from 0
                ax.set_yscale("symlog", linthresh=max(float(np.percentile(vals, 5)), 1e-12))
    axs[0].legend(fontsize=6)
    return fig


def fig_worst(responses: Sequence[Any], titles: Sequence[str]) -> Figure:
    """Worst-case responses re-simulated with traces: position and command."""
    fig = Figure(figsize=(11, 2.6 * max(1, len(responses))), layout="constrained")
    axs = np.atleast_2d(fig.subplots(max(1, len(responses)), 2, squeeze=False))
    for row, resp, tt in zip(axs, responses, titles):
        ok = np.isfinite(resp.y)
        row[0].plot(resp.t[ok], resp.r[ok], "k--", lw=0.8, label="r")
        row[0].plot(resp.t[ok], resp.y[ok], lw=1.0, label="y")
        row[0].set_ylabel("mm")
        row[0].set_title(tt, fontsize=8)
        row[1].plot(resp.t[ok], resp.u[ok], lw=0.6)
        row[1].set_ylabel("u")
        for ax in row:
            ax.grid(alpha=0.3)
    axs[-1][0].set_xlabel("t [s]")
    axs[-1][1].set_xlabel("t [s]")
    return fig


# ----------------------------------------------------------------------------- the report

def _summary_table(summ: Mapping[str, Any]) -> Table:
    cols = [Column("controller", "controller"), Column("runs", "runs")]
    for m in ("itae", "settling_time", "overshoot", "final_error", "hunt_pp", "hunt_mean_abs_e", "reversal_rate"):
        cols += [Column(f"{m}_median", f"{m} median"), Column(f"{m}_p5", "p5"), Column(f"{m}_p95", "p95")]
    rows = []
    for lab, s in summ.items():
        row: dict[str, Any] = {"controller": lab, "runs": s["runs"]}
        for m in ("itae", "settling_time", "overshoot", "final_error", "hunt_pp", "hunt_mean_abs_e", "reversal_rate"):
            st = s["metrics"].get(m, {"median": None, "p5": None, "p95": None})
            row[f"{m}_median"], row[f"{m}_p5"], row[f"{m}_p95"] = st["median"], st["p5"], st["p95"]
        rows.append(row)
    return Table("summary", "Per controller: median and 5th/95th percentiles over every run (failed runs count as +inf)",
                 tuple(cols), tuple(rows),
                 ("ITAE mm s², settling time s (C summary: first sample after the last exit from the band), "
                  "overshoot %, Ess = |e| at the end (mm), hunting peak-to-peak and mean |e| over the window (mm), "
                  "command reversals per second.",))


def _failure_table(summ: Mapping[str, Any]) -> Table:
    cols = [Column("controller", "controller"), Column("runs", "runs")] + [
        Column(c, c.replace("_", " ")) for c in FAILURES]
    rows = []
    for lab, s in summ.items():
        row: dict[str, Any] = {"controller": lab, "runs": s["runs"]}
        for c in FAILURES:
            row[c] = f"{s['failures'][c]} ({100 * s['failure_rate'][c]:.1f} %)"
        rows.append(row)
    return Table("failures", "Failure causes (each run counted once, in this order)", tuple(cols), tuple(rows),
                 ("diverged: stopped (non-finite y or |r − y| above the limit); non finite: a non-finite input "
                  "or gain; saturated: at a limit the whole run; never settled: outside the band at the end; "
                  "gain bound: an adaptive gain reached kp_max or ki_max.",))


def write_report(spec: SweepSpec, table: pa.Table, out: str | Path, *, figures: bool = True,
                 engine: str = "") -> dict[str, Any]:
    """Write summary.json, summary.md, report.html, figures/ and the worst runs (``worst/*.toml``) into ``out``.

    Parameters
    ----------
    spec : SweepSpec
        The sweep.
    table : pyarrow.Table
        Its table.
    out : str or Path
        The report folder (each file is written atomically).
    figures : bool
        Draw the figures (box plots, CDFs, metric against each parameter, worst responses).
    engine : str
        How the sweep ran (e.g. ``"2 processes"``), stated in the report.

    Returns
    -------
    dict
        The summary (as in summary.json).

    Examples
    --------
    >>> import aiactl.sweep as sw
    >>> spec = sw.parse_spec(sw.EXAMPLE_SWEEP)      # 4 runs of 2 s, see EXAMPLE_SWEEP
    >>> summary = sw.write_report(spec, sw.run_chunk(spec, 0), "demo-report", figures=False)
    >>> import os; sorted(f for f in os.listdir("demo-report") if "." in f)
    ['report.html', 'summary.json', 'summary.md']
    """
    outp = Path(out)
    summ = summarize(table)
    worst = worst_runs(table, spec.worst)
    rows_by_run = {int(r): i for i, r in enumerate(_col(table, "run"))}
    worst_rows = []
    responses, titles = [], []
    for lab, idxs in worst.items():
        for j, i in enumerate(idxs):
            r = spec.runs([i])[0]
            rel = f"worst/{_slug(lab)}-run{i}.toml"
            write_atomic(outp / rel, run_toml(spec, r).encode())
            row = table.slice(rows_by_run[i], 1).to_pylist()[0]
            worst_rows.append({"controller": lab, "run": i, "itae": row["itae"], "failure": row["failure"] or "—",
                               "inputs": ", ".join(f"{k} = {_fmtv(v)}" for k, v in r.inputs.items()) or "base",
                               "step": f"{r.reference.r_initial:.4g} → {r.reference.r_final:.4g}", "file": rel})
            if figures and j == 0:
                responses.append(rerun(spec, i))
                titles.append(f"{lab}: run {i} (worst), {row['failure'] or 'ITAE ' + _fmtv(row['itae'])}")
    payload = {"name": spec.name, "source": spec.source, "digest": spec.digest, "seed": spec.seed,
               "n_runs": spec.n_runs, "ess_window": spec.ess_window, "engine": engine, "controllers": summ,
               "worst": worst}
    write_atomic(outp / "summary.json", dumps_json(payload).encode())
    blocks: list[Any] = [
        Heading(1, f"Sweep: {spec.title}"),
        Para(f"`{spec.source}` (digest `{spec.digest}`), seed {spec.seed}: {spec.n_scenarios} scenarios × "
             f"{spec.block} controller runs = {spec.n_runs} runs of {spec.base.t_end:g} s at dt = {spec.base.dt:g} s "
             f"on {spec.base.plant_name()}; hunting window: the last {spec.ess_window:g} s. {engine}"),
    ]
    if spec.description:
        blocks.append(Para(spec.description))
    varied = [f"{a.group}.{a.name}: " + (f"grid {list(a.values or ())}" if a.grid else _dist_text(a))
              for a in spec.plant_axes + spec.step_axes + spec.sensor_axes]
    varied += [f"controller {lab!r} {a.name}: " + (f"grid {list(a.values or ())}" if a.grid else _dist_text(a))
               for lab, axes in spec.ctrl_axes.items() for a in axes]
    blocks += [Heading(2, "What varies"), Bullets(tuple(varied) or ("nothing (the base set-up only)",)),
               Heading(2, "Results"), TableBlock(_summary_table(summ)), TableBlock(_failure_table(summ))]
    wt = Table("worst", f"The {spec.worst} worst runs per controller (re-run: aiactl simulate --config FILE)",
               (Column("controller", "controller"), Column("run", "run"), Column("failure", "failure"),
                Column("itae", "ITAE"), Column("step", "step"), Column("inputs", "inputs"), Column("file", "file")),
               tuple(worst_rows))
    blocks.append(TableBlock(wt))
    if figures:
        figs = {"box": (fig_box(table), "Box plots per controller (whiskers at the 5th and 95th percentiles)"),
                "cdf": (fig_cdf(table), "Empirical CDFs of ITAE and settling time (failed runs never arrive)")}
        fp = fig_vs_params(table, spec.input_columns())
        if fp is not None:
            figs["vs_params"] = (fp, "ITAE against each swept input")
        if responses:
            figs["worst"] = (fig_worst(responses, titles), "Worst run of each controller, re-simulated with traces")
        if spec.n_scenarios == 1 and spec.n_runs <= 32:
            runs = list(range(spec.n_runs))
            figs["gains"] = (fig_gains([rerun(spec, i) for i in runs], [spec.runs([i])[0].label for i in runs]),
                             "Gains over time of every run (one scenario), re-simulated with traces")
        blocks.append(Heading(2, "Figures"))
        for key, (fig, cap) in figs.items():
            png, svg = render(fig)
            write_atomic(outp / "figures" / f"{key}.png", png)
            write_atomic(outp / "figures" / f"{key}.svg", svg)
            blocks.append(FigureBlock(f"figures/{key}.png", f"figures/{key}.svg", png, cap))
    write_atomic(outp / "summary.md", to_markdown(blocks).encode())
    write_atomic(outp / "report.html", to_html(blocks, f"Sweep {spec.name}").encode())
    return payload


def _dist_text(a: Any) -> str:
    if a.dist == "choice":
        return f"random choice of {list(a.values)}"
    if a.rel is not None:
        return f"{a.dist}, relative spread {'±' if a.dist == 'uniform' else 'σ = '}{100 * a.rel:g} %"
    if a.dist == "normal":
        return f"normal, mean {a.mean:g}, σ {a.std:g} (±3σ)"
    return f"{a.dist} on [{a.low:g}, {a.high:g}]"


def _fmtv(v: Any) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def _slug(text: str) -> str:
    """ASCII file-name form of a label ("AIA PI, η = 0.01" -> "aia-pi-0-01")."""
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-") or "ctrl"
