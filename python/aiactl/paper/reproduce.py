"""``aiactl reproduce``: the paper's Tables 1–3 and Figs. 6–8 in every setting, with verdicts.

For each setting (``paper``: the idealised loop the paper describes;
``hardware``: 10 ms control, limited valve command, quantised noisy sensor;
``physics``: the nonlinear pneumatic plant; ``identified``: a model identified
from the physics plant in closed loop) the experiment files of
``experiments/paper/`` are loaded and run (:func:`aiactl.experiment.run_experiment`):
Table 1 and 2 side by side with the paper's numbers, the sensitivity sweeps,
the nonlinear-gain grid, the figures, and the verdicts on the paper's claims
(:mod:`aiactl.report.verdicts`).  In the ``identified`` setting every paper
controller is then tuned on the model and deployed on the physics plant
(:func:`aiactl.paper.identified.identified_blocks`).

Table 3 (PSO) is redone by :func:`aiactl.paper.table3.table3_rows` for the
settings of the linear IPA model ("paper", "hardware"), tabulated beside the
paper's Table 3 and judged against the nonlinear AIA's row
(:func:`aiactl.paper.verdicts.table3_verdicts`).

The report is built in two steps: the verdicts and the document (tables,
figures, text: :func:`aiactl.report.build_document`), then its files
(:func:`aiactl.report.write_document`); :class:`ReproduceResult` keeps the
document, so ``--json`` prints it without reading the folder back.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from .._atomic import OutputFolder, maybe_output_folder
from ..errors import ConfigError
from ..experiment import (SETTINGS, Experiment, SettingResult, experiments_dir, list_experiments, load_experiment,
                          run_experiment)
from ..report import Document, build_document, write_document
from ..report.doc import Bullets, Code, Heading, Para, dumps_json
from ..sweep.drift import drift_blocks, drift_study
from ..tune import physics
from .identified import identified_blocks
from .numbers import ALL_SETTINGS, DRIFT, EXTRA_SETTINGS, PAPER_TITLE, PHYSICS_TUNED
from .table3 import table3_rows
from .verdicts import setting_verdicts

__all__ = ["PHYSICS_TUNED", "DRIFT", "ALL_SETTINGS", "physics_tuned_blocks", "ReproduceResult", "select_experiments",
           "reproduce", "headline_blocks", "QUESTION"]



#: Where the drift study's figure goes in the results folder.
DRIFT_FIGURE = "figures/drift/gains.png"


def physics_tuned_blocks(folder: Path, *, quick: bool = False) -> tuple[list[Any], str, dict[str, Any]]:
    """Report blocks, terminal text and JSON of the physics-tuned setting (docs/real-actuator.md)."""
    tuned = folder.parent / "physics-tuned"
    if not tuned.is_dir():  # a custom experiments folder: the installed study files
        tuned = experiments_dir(None).parent / "physics-tuned"
    configs = physics.load_tuned(tuned)
    spread = replace(physics.HELDOUT_SPREAD, n=6) if quick else physics.HELDOUT_SPREAD
    res = physics.evaluate_cached(configs, spread=spread, t_end=4.0 if quick else physics.EVAL_T_END)
    table = physics.format_table(res)
    verdicts = physics.verdicts(res)
    targets = physics.target_check(res, "positioning") if "positioning" in configs else []
    setup = (f"Setting {PHYSICS_TUNED}: the default physics plant, 1 ms control, valve command limited to "
             "+-100 %, 0.01 mm encoder with noise 0.005 mm. Each controller family was tuned by the same "
             f"robust PSO ({physics.BUDGET.n_particles} particles x {physics.BUDGET.n_iterations} iterations, "
             f"seed 1) on {physics.TUNING_SPREAD.n} scenarios (seed {physics.TUNING_SPREAD.seed}: steps of "
             "10-150 mm both ways anywhere in the stroke, load mass +-30 %, supply +-10 %, friction +-30 %), "
             "cost CVaR(0.25) of steady mean |e| + hunting peak-to-peak with overshoot > 1 % and settling > "
             "1.2 x the valve-limited travel time penalised; the tuned files are committed in "
             f"experiments/physics-tuned/ (re-tune: python tools/real_actuator_study.py --tune). Evaluated here "
             f"on {spread.n} held-out scenarios (seed {spread.seed}, different draws, asserted), "
             f"{'4' if quick else '10'} s runs; figures over the last 3 s. Medians / 95th percentiles.")
    blocks = [Heading(2, "Physics-tuned setting: every controller robustly tuned on the physics plant"),
              Para(setup), Code(table), Para("Verdicts on the paper's claims in this setting:"),
              Bullets(tuple(verdicts))]
    if targets:
        blocks += [Para("The set-point targets, for the positioning PID (tuned on set-point steps only; the "
                        "recommended controller is judged on the whole stroke below):"),
                   Bullets(tuple(targets))]
    text = "\n".join([f"== {PHYSICS_TUNED} ==", table, "", *("- " + v for v in verdicts),
                      *(["", "targets (positioning PID):"] + ["- " + t for t in targets] if targets else [])])
    js = {"setup": setup, "stats": {n: res.stats[n] for n in res.names}, "verdicts": verdicts, "targets": targets}
    stroke_dir = tuned.parent / "stroke-tuned"
    stroke = {n: c for n, c in physics.load_tuned_stroke(stroke_dir).items()} if stroke_dir.is_dir() else {}
    if stroke:
        sspread = replace(physics.STROKE_LANDING_SPREAD, n=6) if quick else physics.STROKE_LANDING_SPREAD
        sres = physics.evaluate_stroke({**{n: configs[n] for n in ("positioning",) if n in configs}, **stroke},
                                       spread=sspread, plant=physics.stroke_plant(),
                                       t_end=4.0 if quick else physics.EVAL_T_END)
        stable = physics.format_stroke_table(sres)
        rec = physics.STROKE_RECOMMENDED if physics.STROKE_RECOMMENDED in stroke else next(iter(stroke))
        stargets = physics.stroke_target_check(sres, rec)
        ssetup = (f"The whole stroke: {sspread.n} held-out scenarios (seed {sspread.seed}) with targets 2-10 mm "
                  "from a cap, steps of 0.1-10 mm as well as 10-150 mm, and load steps of +-5..20 N while "
                  "holding; the whole-stroke families of experiments/stroke-tuned/ (re-tune: python "
                  "tools/stroke_study.py --tune) beside the positioning PID tuned on set-point steps only.")
        blocks += [Heading(3, "The whole stroke: end stops, small steps and load steps"), Para(ssetup),
                   Code(stable), Para(f"Targets ({physics.LABELS.get(rec, rec)}):"), Bullets(tuple(stargets))]
        text += "\n".join(["", "", "whole stroke:", stable, "", *("- " + t for t in stargets)])
        js["stroke"] = {"setup": ssetup, "n": sspread.n, "stats": {n: sres.stats[n] for n in sres.names},
                        "targets": stargets}
    return blocks, text, js


#: The paper's question, first on the report's first screen.
QUESTION = ("**The question.** Does the paper's nonlinear AIA PI (η(e) = cosh(k_n·e)) beat PI, PID and the "
            "AIA PI with a fixed η on overshoot, settling time, steady-state error, IAE and ITAE, as its "
            "Tables 1–3 claim? The table below gives the verdict on each claim in each setting: the paper's "
            "linear model, the hardware-like settings and the physics plant.")


def headline_blocks(physics_js: Mapping[str, Any] | None, n_heldout: int = 0) -> list[Any]:
    """The report's first screen above the claims x settings table.

    Parameters
    ----------
    physics_js : mapping or None
        The JSON of the physics-tuned setting (:func:`physics_tuned_blocks`), None when it did not run.
        Its ``"stroke"`` part (the whole-stroke held-out set) gives the recommended controller's
        figures; without it the positioning PID's set-point figures are given, named as such.
    n_heldout : int
        Held-out scenarios of the set-point evaluation.

    Returns
    -------
    list of Para
        The paper's question, then the recommended controller with its held-out figures.

    Examples
    --------
    >>> [b.text[:14] for b in headline_blocks(None)]
    ['**The question', '**Recommended ']
    """
    blocks: list[Any] = [Para(QUESTION)]
    js = physics_js or {}
    stats = js.get("stats", {})
    stroke = js.get("stroke", {})
    rec = physics.STROKE_RECOMMENDED
    fmt = (lambda v, nd: "unsettled" if math.isinf(v) else f"{v:.{nd}f}")

    def spread(st: Mapping[str, Any], k: str, nd: int, qs: tuple[str, ...]) -> str:
        return " / ".join(fmt(st[k][q], nd) for q in qs)

    if rec in stroke.get("stats", {}):
        st = stroke["stats"][rec]
        n = int(stroke.get("n", 0))
        load = (f", |e| 0.5 s after a load step {spread(st, 'load_err', 2, ('p50', 'p95', 'max'))} mm"
                if "load_err" in st else "")
        blocks.append(Para(
            f"**Recommended controller: {physics.LABELS.get(rec, rec)}** (experiments/recommended/, robustly "
            "tuned on the physics plant, chosen on the whole stroke; its section below). On "
            f"{n} whole-stroke held-out scenarios (targets 2-10 mm from a cap, small and large steps, load "
            f"steps; p50 / p95 / max): steady mean |e| {spread(st, 'hunt_mean_abs_e', 3, ('p50', 'p95', 'max'))}"
            f" mm, hunting peak-to-peak {spread(st, 'hunt_pp', 3, ('p50', 'p95'))} mm (p50 / p95), overshoot "
            f"beyond the allowance at most {fmt(st['overshoot_excess']['max'], 3)} mm{load}; "
            f"{int(st['stop_contact']['count'])} of {n} runs touch an end stop, "
            f"{int(st['diverged']['count'])} diverged."))
    elif "positioning" in stats:
        st = stats["positioning"]
        blocks.append(Para(
            "**Recommended controller:** the landing law of experiments/recommended/, judged on the whole "
            "stroke (experiments/stroke-tuned/ was not found here, so that part did not run). "
            f"The {physics.LABELS['positioning']} tuned on set-point steps, on {n_heldout} held-out scenarios "
            f"(p50 / p95): steady mean |e| {spread(st, 'hunt_mean_abs_e', 4, ('p50', 'p95'))} mm, hunting "
            f"peak-to-peak {spread(st, 'hunt_pp', 4, ('p50', 'p95'))} mm, overshoot "
            f"{spread(st, 'overshoot', 2, ('p50', 'p95'))} %, settling "
            f"{spread(st, 'settle_ratio', 2, ('p50', 'p95'))} × the valve-limited travel time; "
            f"{int(st['diverged']['count'])} diverged."))
    else:
        blocks.append(Para("**Recommended controller:** given by the physics-tuned setting on held-out scenarios "
                           "(not run here: `aiactl reproduce` with the default settings runs it)."))
    return blocks


@dataclass(frozen=True, eq=False)
class ReproduceResult:
    """What :func:`reproduce` did.

    Attributes
    ----------
    results : tuple of SettingResult
        One per experiment file run.
    table3 : dict
        Experiment name -> Table 3 rows (:func:`aiactl.paper.table3.table3_rows`).
    table3_notes : dict
        Experiment name -> why there is no Table 3.
    written : Written or None
        The results folder, if one was written.
    text : str
        The terminal text (tables and verdicts).
    document : Document
        The report's content (``results.json`` and ``run.json`` as dicts).
    runtime : float
        Wall-clock seconds of the whole run.
    failures : tuple of str
        Problems that make the exit code 1.
    """

    results: tuple[SettingResult, ...]
    table3: Mapping[str, Any]
    table3_notes: Mapping[str, str]
    written: Any
    runtime: float
    failures: tuple[str, ...] = ()
    text: str = ""
    document: Document | None = None


def select_experiments(folder: str | Path, settings: Sequence[str]) -> list[Experiment]:
    """Experiment files of ``folder`` whose setting is in ``settings``, in the order of ``settings``.

    Files are validated completely; a plant that cannot be built raises, like
    any other error in the file.
    """
    exps = [load_experiment(p) for p in list_experiments(folder)]
    out = []
    for s in settings:
        out += [e for e in exps if e.setting == s]
    if not out:
        raise ConfigError(f"no experiment files for settings {list(settings)} in {folder}")
    return out


def reproduce(*, settings: Sequence[str] = SETTINGS, experiments: str | Path | None = None,
              out: str | Path | None = "results", quick: bool = False, grid: bool = True,
              sensitivity: bool = True, full_traces: bool = False, table3: bool = True,
              command: str = "aiactl reproduce", tick: Callable[[str], None] | None = None,
              stage: Callable[[str], None] | None = None) -> ReproduceResult:
    """Run every selected setting and (if ``out``) write the results folder.

    Parameters
    ----------
    settings : sequence of str
        Among ``paper``, ``hardware``, ``physics``, ``identified`` and ``physics-tuned``.
    experiments : path, optional
        Folder of experiment files (default :func:`aiactl.experiment.experiments_dir`).
    out : path or None
        Results folder (replaced atomically); None writes nothing.
    quick : bool
        Apply each file's ``[quick]`` overrides (short horizons; for tests).
    grid, sensitivity : bool
        Run the nonlinear-gain grid and the sensitivity sweeps.
    full_traces : bool
        Write every sample to the trace CSVs.
    table3 : bool
        Redo Table 3's PSO tunings (settings paper and hardware).
    command : str
        The command line recorded in the report.
    tick : callable, optional
        Progress callback, called with a stage name after each unit of work
        (per setting: the main runs, 3 sensitivity groups, the grid, its figures;
        then the report text).
    stage : callable, optional
        Called with the name of a long step before it starts (Table 3, writing).

    Returns
    -------
    ReproduceResult
    """
    bad = [s for s in settings if s not in ALL_SETTINGS]
    if bad:
        raise ConfigError(f"unknown setting(s) {bad}; choose from {list(ALL_SETTINGS)}")
    t0 = time.perf_counter()
    folder = experiments_dir(experiments)
    exp_settings = [s for s in settings if s not in EXTRA_SETTINGS]
    if not exp_settings:
        raise ConfigError(f"the {' and '.join(EXTRA_SETTINGS)} settings run with at least one experiment setting, "
                          f"e.g. --settings physics,{PHYSICS_TUNED}")
    exps = select_experiments(folder, exp_settings)
    # the output folder is locked for the whole run: a second writer to it fails now, not at the end
    with maybe_output_folder(out) as dest:
        return _reproduce(exps, folder, dest, t0, quick=quick, grid=grid, sensitivity=sensitivity,
                          full_traces=full_traces, table3=table3, command=command, tick=tick, stage=stage,
                          physics_tuned=PHYSICS_TUNED in settings, drift=DRIFT in settings)


def _reproduce(exps: Sequence[Experiment], folder: Path, dest: OutputFolder | None, t0: float, *, quick: bool,
               grid: bool, sensitivity: bool, full_traces: bool, table3: bool, command: str,
               tick: Callable[[str], None] | None, stage: Callable[[str], None] | None = None,
               physics_tuned: bool = False, drift: bool = False) -> ReproduceResult:
    tick = tick or (lambda s: None)
    results: list[SettingResult] = []
    t3: dict[str, Any] = {}
    notes: dict[str, str] = {}
    failures: list[str] = []
    for exp in exps:
        e = exp.with_quick() if quick else exp
        res = run_experiment(e, sensitivity=sensitivity, grid=grid, tick=tick)
        results.append(res)
        if not table3:
            notes[e.name] = "Not run (--no-table3)."
            continue
        if stage is not None:
            stage(f"Table 3 (PSO) of {e.name}")
        try:
            rows = table3_rows(e, quick=quick)
        except Exception as exc:  # a failing tuning must not hide Tables 1-2
            notes[e.name] = f"The Table 3 tuning failed: {type(exc).__name__}: {exc}"
            failures.append(f"{e.name}: Table 3 tuning failed: {exc}")
            continue
        if rows is None:
            notes[e.name] = ("Not redone in this setting: Table 3's PSO tunings are redone on the paper's "
                             "linear IPA model (settings paper and hardware).")
        else:
            t3[e.name] = [dict(r) for r in rows]
    pt_blocks: list[Any] = []
    pt_text = ""
    physics_js: dict[str, Any] | None = None
    n_heldout = 0
    extra_files: list[tuple[str, Any]] = []
    for e in exps:
        if e.setting == "identified":  # the deployment: tune on the identified model, run on the physics plant
            id_blocks, pt_text, id_js = identified_blocks(e.with_quick() if quick else e, quick=quick, stage=stage)
            pt_blocks += id_blocks
            extra_files.append(("tables/identified/deployment.json", dumps_json(id_js)))
            tick("identified: deployment")
    if physics_tuned:
        if stage is not None:
            stage(f"{PHYSICS_TUNED}: held-out scenarios")
        p_blocks, p_text, physics_js = physics_tuned_blocks(folder, quick=quick)
        n_heldout = 6 if quick else physics.HELDOUT_SPREAD.n
        pt_blocks += p_blocks
        pt_text = f"{pt_text}\n\n{p_text}" if pt_text else p_text
        tick(PHYSICS_TUNED)
    drift_figure = b""
    if drift:
        if stage is not None:
            stage(f"{DRIFT}: ten minutes of each adaptive controller holding 100 mm" + (" (quick: 60 s)" if quick else ""))
        d_blocks, drift_figure, d_text = drift_blocks(drift_study(quick=quick), DRIFT_FIGURE)
        pt_blocks = pt_blocks + d_blocks
        pt_text = f"{pt_text}\n\n{d_text}" if pt_text else d_text
        tick(DRIFT)
    runtime = time.perf_counter() - t0
    verdicts = {r.experiment.name: setting_verdicts(r, t3.get(r.experiment.name)) for r in results}
    written = None
    document = None
    if dest is not None:
        intro = [Para(f"Reproduction of *{PAPER_TITLE}* (its Tables 1–3 and Figs. 6–8) with aiactl's C core, "
                      "in the settings below. Every number is computed in this run; the verdicts follow from "
                      "the numbers by the rule stated under *Method and definitions*. "
                      "Assumptions, findings and disagreements are discussed in docs/reproduction.md.")]
        if stage is not None:
            stage("figures and tables")
        document = build_document(results, verdicts=verdicts, command=command, quick=quick,
                                  full_traces=full_traces, runtime=runtime, table3=t3, table3_notes=notes,
                                  title="Reproduction: nonlinear adaptive AIA PI for the pneumatic actuator",
                                  intro=intro + pt_blocks, extra_meta={"simulate_runtime_s": runtime,
                                                                       "experiments_dir": str(folder)},
                                  tick=tick, headline=headline_blocks(physics_js, n_heldout))
        if drift_figure:
            extra_files.append((DRIFT_FIGURE, drift_figure))
        if extra_files:
            document = replace(document, entries=document.entries + tuple(extra_files))
        if stage is not None:
            stage("writing the files")
        written = write_document(document, dest)
    runtime = time.perf_counter() - t0
    text = document.text if document is not None else ""
    if pt_text:
        text = f"{text}\n\n{pt_text}" if text else pt_text
    return ReproduceResult(tuple(results), t3, notes, written, runtime, tuple(failures), text, document)


# ----------------------------------------------------------------------------- CLI
