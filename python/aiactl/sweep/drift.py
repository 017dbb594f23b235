"""The drift study: adaptive gains while holding a setpoint for ten minutes.

What the paper does not test: each adaptive controller holding 100 mm for 600 s
with the encoder's quantisation and sensor noise, without a safeguard and with
each safeguard alone (gain bounds, leakage, adaptation dead-zone), on the
paper's model (``experiments/sweeps/drift.toml``) and on the physics plant with
valve limits (``drift-physics.toml``).  :func:`drift_study` runs both files,
:func:`drift_blocks` turns the result into a section of the reproduction
report (``aiactl reproduce --settings ...,drift``).  docs/sweeps.md discusses
the numbers.
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .._toml import loads, read_text
from ..report.doc import Bullets, Column, FigureBlock, Heading, Para, Table, TableBlock
from .report import rerun
from .spec import SweepSpec, parse_spec

__all__ = ["DRIFT_FILES", "DriftRun", "DriftResult", "drift_study", "drift_table", "drift_verdicts", "drift_blocks"]

#: The two sweep files of the study (in ``experiments/sweeps/``): the paper's model, the physics plant.
DRIFT_FILES: tuple[tuple[str, str], ...] = (("paper", "drift.toml"), ("physics", "drift-physics.toml"))

#: Points kept per gain trace for the figure (the runs have 600 000 samples).
_TRACE_POINTS = 600


@dataclass(frozen=True)
class DriftRun:
    """One controller of one plant of the drift study.

    Parameters
    ----------
    plant : str
        ``"paper"`` or ``"physics"``.
    label : str
        Controller label of the sweep file (``"AIA PI, leakage"``, ...).
    kp_final, kp_max, ki_final : float
        Gains at the end of the run and the largest Kp.
    kp_tenth : float
        Kp at one tenth of the run (after the step's transient).
    hunt_pp : float
        Peak-to-peak of y over the sweep's last ``ess_window`` seconds (mm).
    kp_bound : float
        The controller's ``kp_max`` (inf without gain bounds).
    t : numpy.ndarray
        Times of the thinned gain trace, s.
    kp : numpy.ndarray
        Kp at those times.

    Examples
    --------
    See :func:`drift_study`.
    """

    plant: str
    label: str
    kp_final: float
    kp_max: float
    ki_final: float
    kp_tenth: float
    hunt_pp: float
    kp_bound: float
    t: np.ndarray
    kp: np.ndarray

    @property
    def growth(self) -> float:
        """Kp at the end minus Kp at a tenth of the run (the drift after the transient)."""
        return self.kp_final - self.kp_tenth


@dataclass(frozen=True)
class DriftResult:
    """The drift study on both plants.

    Parameters
    ----------
    runs : tuple of DriftRun
        Every controller of both files, paper's model first.
    t_end : float
        Length of the runs, s.
    ess_window : Mapping[str, float]
        The hunting window of each plant's file, s.
    quick : bool
        True for the shortened study (60 s instead of 600 s).

    Examples
    --------
    See :func:`drift_study`.
    """

    runs: tuple[DriftRun, ...]
    t_end: float
    ess_window: Mapping[str, float]
    quick: bool = False

    def run(self, plant: str, label: str) -> DriftRun:
        """The run of one controller on one plant.

        Parameters
        ----------
        plant : str
            ``"paper"`` or ``"physics"``.
        label : str
            The controller label.

        Returns
        -------
        DriftRun

        Raises
        ------
        KeyError
            No such run.
        """
        for r in self.runs:
            if r.plant == plant and r.label == label:
                return r
        raise KeyError((plant, label))

    def labels(self) -> list[str]:
        """Controller labels in file order (the paper's file)."""
        return list(dict.fromkeys(r.label for r in self.runs))


def _sweeps_dir(folder: str | Path | None) -> Path:
    if folder is not None:
        return Path(folder)
    here = Path(__file__).resolve().parent.parent
    for cand in (here / "experiments" / "sweeps", here.parents[1] / "experiments" / "sweeps"):
        if (cand / DRIFT_FILES[0][1]).is_file():
            return cand
    return here / "experiments" / "sweeps"


def _spec(path: Path, t_end: float | None) -> SweepSpec:
    text = read_text(path, "sweep file")
    doc = loads(text, str(path))
    if t_end is not None:
        doc["sweep"]["t_end"] = t_end
        doc["sweep"]["ess_window"] = min(float(doc["sweep"].get("ess_window", 0.2)), t_end / 10)
    return parse_spec(doc, str(path), text)


def drift_study(folder: str | Path | None = None, *, t_end: float | None = None, quick: bool = False) -> DriftResult:
    """Run the drift study: every controller of both drift sweep files, one run each.

    Parameters
    ----------
    folder : str or Path, optional
        Folder holding ``drift.toml`` and ``drift-physics.toml``; default the installed
        (or the repository's) ``experiments/sweeps``.
    t_end : float, optional
        Shorten the runs to this many seconds (the files hold 600 s).
    quick : bool
        Shorthand for ``t_end=60`` (the reproduction's quick mode).

    Returns
    -------
    DriftResult

    Examples
    --------
    >>> from aiactl.sweep.drift import drift_study
    >>> res = drift_study(t_end=2.0)
    >>> r = res.run("paper", "AIA PI, gain bounds")
    >>> r.kp_max <= r.kp_bound
    True
    >>> len(res.runs), res.t_end
    (16, 2.0)
    """
    if quick and t_end is None:
        t_end = 60.0
    d = _sweeps_dir(folder)
    runs: list[DriftRun] = []
    ess_window: dict[str, float] = {}
    horizon = math.nan
    for plant, fname in DRIFT_FILES:
        spec = _spec(d / fname, t_end)
        ess_window[plant] = spec.ess_window
        horizon = spec.t_end
        for i in range(spec.n_runs):
            inp = spec.runs([i])[0]
            resp = rerun(spec, i)
            kp = np.asarray(resp.kp, dtype=float)
            t = np.asarray(resp.t, dtype=float)
            step = max(1, len(t) // _TRACE_POINTS)
            tenth = int(np.searchsorted(t, t[-1] / 10))
            s = resp.summary
            runs.append(DriftRun(plant, inp.label, float(kp[-1]), float(np.max(kp)), float(resp.ki[-1]),
                                 float(kp[min(tenth, len(kp) - 1)]), float(s.get("hunt_pp", math.nan)),
                                 float(getattr(inp.controller, "kp_max", math.inf)),
                                 t[::step].copy(), kp[::step].copy()))
    return DriftResult(tuple(runs), horizon, ess_window, quick)


def _figure(res: DriftResult) -> bytes:
    # matplotlib is heavy and only needed for the figure (Agg: no display)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    families = [("AIA PI", "AIA PI,"), ("NonL AIA PI", "NonL AIA PI,")]
    fig, axes = plt.subplots(2, 2, figsize=(10, 6.5), sharex=True, constrained_layout=True)
    for col, (plant, title) in enumerate((("paper", "paper's model"), ("physics", "physics plant, valve limits"))):
        for row, (fam, prefix) in enumerate(families):
            ax = axes[row][col]
            mine = [r for r in res.runs if r.plant == plant and r.label.startswith(prefix)]
            for r, ls, lw in zip(mine, ("-", "--", "-.", ":"), (2.2, 1.6, 1.4, 2.0)):
                # identical curves (a safeguard that never acts) stay visible: each its own dash
                ax.plot(r.t, r.kp, ls, label=r.label[len(prefix):].strip(), lw=lw)
            ax.set_yscale("log")
            ax.set_title(f"{fam}: Kp, {title}", fontsize=10)
            ax.grid(True, which="both", alpha=0.3)
            if row == 1:
                ax.set_xlabel("t [s]")
            if col == 0:
                ax.set_ylabel("Kp")
            ax.legend(fontsize=8)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    return buf.getvalue()


def _fmt(v: float) -> str:
    if not math.isfinite(v):
        return "—"
    return f"{v:.6g}" if abs(v) < 1e4 else f"{v:.4g}"


def drift_table(res: DriftResult) -> Table:
    """The study as a report table (one row per controller, both plants side by side).

    Parameters
    ----------
    res : DriftResult
        The study.

    Returns
    -------
    aiactl.report.doc.Table
    """
    rows = []
    for lab in res.labels():
        p, q = res.run("paper", lab), res.run("physics", lab)
        rows.append({"controller": lab, "p_kp": _fmt(p.kp_final), "p_kpmax": _fmt(p.kp_max),
                     "p_growth": _fmt(p.growth), "p_ki": _fmt(p.ki_final),
                     "q_kp": _fmt(q.kp_final), "q_kpmax": _fmt(q.kp_max), "q_growth": _fmt(q.growth),
                     "q_hunt": _fmt(q.hunt_pp)})
    cols = (Column("controller", "controller"), Column("p_kp", f"paper: Kp at {res.t_end:g} s"),
            Column("p_kpmax", "paper: max Kp"), Column("p_growth", "paper: Kp growth after t/10"),
            Column("p_ki", f"paper: Ki at {res.t_end:g} s"), Column("q_kp", f"physics: Kp at {res.t_end:g} s"),
            Column("q_kpmax", "physics: max Kp"), Column("q_growth", "physics: Kp growth after t/10"),
            Column("q_hunt", f"physics: hunting p-p, last {res.ess_window['physics']:g} s [mm]"))
    return Table("drift", "Drift: adaptive gains holding 100 mm", cols, tuple(rows))


def drift_verdicts(res: DriftResult) -> list[str]:
    """Findings that follow from the numbers (each states the figure it rests on).

    Parameters
    ----------
    res : DriftResult
        The study, both plants (from :func:`drift_study`).

    Returns
    -------
    list of str
    """
    out = []
    for plant, name in (("paper", "the paper's model"), ("physics", "the physics plant")):
        none = [r for r in res.runs if r.plant == plant and r.label.endswith("no safeguard")]
        grow = [r for r in none if r.growth > 0]
        out.append(f"On {name}, without a safeguard Kp {'keeps growing' if len(grow) == len(none) else 'does not always grow'} "
                   f"after the transient in {len(grow)} of {len(none)} adaptive controllers "
                   "(" + "; ".join(f"{r.label}: +{_fmt(r.growth)} from t/10 to the end" for r in none) + ").")
        bounded = [r for r in res.runs if r.plant == plant and math.isfinite(r.kp_bound)]
        held = [r for r in bounded if r.kp_max <= r.kp_bound]
        out.append(f"On {name}, gain bounds hold Kp at or below kp_max in {len(held)} of {len(bounded)} runs "
                   "(" + "; ".join(f"{r.label}: max {_fmt(r.kp_max)} ≤ {_fmt(r.kp_bound)}" for r in bounded) + ").")
        leak = [r for r in res.runs if r.plant == plant and r.label.endswith("leakage")]
        back = all(r.kp_final < r.kp_max for r in leak)
        out.append(f"On {name}, leakage ends the run at Kp " +
                   "; ".join(f"{_fmt(r.kp_final)} ({r.label}, max {_fmt(r.kp_max)})" for r in leak) +
                   (": it pulls the gains back after the transient instead of capping them." if back else
                    ": it does not bring Kp below its maximum in every run."))
        dz = [(r, res.run(plant, r.label.replace("dead-zone", "no safeguard"))) for r in res.runs
              if r.plant == plant and r.label.endswith("dead-zone")]
        out.append(f"On {name}, the adaptation dead-zone changes the final Kp by " +
                   "; ".join(f"{_fmt(d.kp_final - n.kp_final)} ({d.label})" for d, n in dz) +
                   " against no safeguard.")
    return out


def drift_blocks(res: DriftResult, figure_path: str = "figures/drift/gains.png") -> tuple[list[Any], bytes, str]:
    """The report section of the study: blocks, the figure's PNG bytes and the terminal text.

    Parameters
    ----------
    res : DriftResult
        The study.
    figure_path : str
        Where the caller writes the PNG, relative to the report (the Markdown links it).

    Returns
    -------
    tuple of (list, bytes, str)
        Report blocks (:mod:`aiactl.report.doc`), PNG of the gains figure, terminal text.
    """
    table = drift_table(res)
    verdicts = drift_verdicts(res)
    png = _figure(res)
    setup = (f"What the paper does not test: each adaptive controller holding a 100 mm setpoint for {res.t_end:g} s "
             "with the encoder (0.01 mm) and sensor noise (σ = 0.005 mm), signal reading (y_p = e, y_i = ∫e), "
             "without a safeguard and with each safeguard alone: gain bounds (kp_max = 40, ki_max = 6), "
             "σ-leakage (0.05 /s), adaptation dead-zone (0.05 mm); on the paper's model "
             "(experiments/sweeps/drift.toml) and on the physics plant with the valve command limited to "
             "±100 % (drift-physics.toml)." + (" **Quick mode: 60 s runs.**" if res.quick else ""))
    blocks: list[Any] = [Heading(2, "Drift: adaptive gains over a long hold"), Para(setup), TableBlock(table),
                         FigureBlock(figure_path, "", png, "Kp over the hold, log scale, one line per safeguard."),
                         Para("What the numbers show:"), Bullets(tuple(verdicts))]
    text = "\n".join(["== drift ==", table.to_text(), "", *("- " + v for v in verdicts)])
    return blocks, png, text
