"""``aiactl reproduce``: the paper's Tables 1–3 and Figs. 6–8 in every setting, with verdicts.

For each setting (``paper``: the idealised loop the paper describes;
``hardware``: 10 ms control, limited valve command, quantised noisy sensor;
``physics``: the nonlinear pneumatic plant) the experiment files of
``experiments/paper/`` are loaded and run (:func:`aiactl.experiment.run_experiment`):
Table 1 and 2 side by side with the paper's numbers, the sensitivity sweeps,
the nonlinear-gain grid, the figures, and the verdicts on the paper's claims
(:mod:`aiactl.report.verdicts`).

Table 3 (PSO) hook
------------------
If a module :data:`TABLE3_HOOK` (``aiactl.tune.table3``) exists and defines
``table3(experiment, *, quick) -> list[dict] | None``, it is called for each
setting that ran; each returned row has ``label`` (``"PSO PI"``, ``"PSO PID"``,
``"PSO AIA"``), ``ts`` (s), ``os`` (%), ``ess`` (mm) and optionally ``params``
(text) and ``note``.  The rows are tabulated beside the paper's Table 3 and
judged against the nonlinear AIA's row.  ``None`` means "not for this setting".
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from . import __version__
from ._atomic import OutputFolder, maybe_output_folder
from .errors import ConfigError
from .experiment import (SETTINGS, Experiment, SettingResult, experiments_dir, list_experiments, load_experiment,
                         run_experiment)

__all__ = ["TABLE3_HOOK", "PAPER_TITLE", "PHYSICS_TUNED", "ALL_SETTINGS", "physics_tuned_blocks",
           "ReproduceResult", "select_experiments", "table3_function", "reproduce",
           "add_cli", "run_cli"]

#: Module and function of the optional Table 3 (PSO) helper.
TABLE3_HOOK = "aiactl.tune.table3:table3"
PAPER_TITLE = "Development of Nonlinear Adaptive PI Controller For Improved Pneumatic Actuator System"
#: The realistic setting: every controller tuned by the same robust PSO on the physics plant
#: (committed under experiments/physics-tuned/, evaluated here on the held-out scenarios).
PHYSICS_TUNED = "physics-tuned"
ALL_SETTINGS: tuple[str, ...] = SETTINGS + (PHYSICS_TUNED,)


def physics_tuned_blocks(folder: Path, *, quick: bool = False) -> tuple[list[Any], str, dict[str, Any]]:
    """Report blocks, terminal text and JSON of the physics-tuned setting (docs/real-actuator.md)."""
    from dataclasses import replace

    from .report.doc import Bullets, Code, Heading, Para
    from .tune import physics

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
        blocks += [Para("The issue's targets, for the positioning PID (the recommended controller):"),
                   Bullets(tuple(targets))]
    text = "\n".join([f"== {PHYSICS_TUNED} ==", table, "", *("- " + v for v in verdicts),
                      *(["", "targets (positioning PID):"] + ["- " + t for t in targets] if targets else [])])
    js = {"setup": setup, "stats": {n: res.stats[n] for n in res.names}, "verdicts": verdicts, "targets": targets}
    return blocks, text, js


@dataclass(frozen=True, eq=False)
class ReproduceResult:
    """What :func:`reproduce` did.

    Attributes
    ----------
    results : tuple of SettingResult
        One per experiment file run.
    table3 : dict
        Experiment name -> rows from the Table 3 hook (or None).
    table3_notes : dict
        Experiment name -> why there is no Table 3.
    written : Written or None
        The results folder, if one was written.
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


def table3_function() -> Callable[..., Any] | None:
    """The Table 3 hook function, or None if the tuning helper is not installed."""
    mod_name, _, fn_name = TABLE3_HOOK.partition(":")
    try:
        mod = importlib.import_module(mod_name)
    except ModuleNotFoundError as exc:
        if exc.name and mod_name.startswith(exc.name):
            return None
        raise
    fn = getattr(mod, fn_name, None)
    return fn if callable(fn) else None


def reproduce(*, settings: Sequence[str] = SETTINGS, experiments: str | Path | None = None,
              out: str | Path | None = "results", quick: bool = False, grid: bool = True,
              sensitivity: bool = True, full_traces: bool = False, table3: bool = True,
              command: str = "aiactl reproduce", tick: Callable[[str], None] | None = None) -> ReproduceResult:
    """Run every selected setting and (if ``out``) write the results folder.

    Parameters
    ----------
    settings : sequence of str
        Among ``paper``, ``hardware``, ``physics``.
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
        Call the Table 3 (PSO) hook if it is installed.
    command : str
        The command line recorded in the report.
    tick : callable, optional
        Progress callback, called with a stage name.

    Returns
    -------
    ReproduceResult
    """
    bad = [s for s in settings if s not in ALL_SETTINGS]
    if bad:
        raise ConfigError(f"unknown setting(s) {bad}; choose from {list(ALL_SETTINGS)}")
    t0 = time.perf_counter()
    folder = experiments_dir(experiments)
    exp_settings = [s for s in settings if s != PHYSICS_TUNED]
    if not exp_settings:
        raise ConfigError(f"the {PHYSICS_TUNED} setting runs with at least one other setting, e.g. "
                          f"--settings physics,{PHYSICS_TUNED}")
    exps = select_experiments(folder, exp_settings)
    # the output folder is locked for the whole run: a second writer to it fails now, not at the end
    with maybe_output_folder(out) as dest:
        return _reproduce(exps, folder, dest, t0, quick=quick, grid=grid, sensitivity=sensitivity,
                          full_traces=full_traces, table3=table3, command=command, tick=tick,
                          physics_tuned=PHYSICS_TUNED in settings)


def _reproduce(exps: Sequence[Experiment], folder: Path, dest: OutputFolder | None, t0: float, *, quick: bool,
               grid: bool, sensitivity: bool, full_traces: bool, table3: bool, command: str,
               tick: Callable[[str], None] | None, physics_tuned: bool = False) -> ReproduceResult:
    tick = tick or (lambda s: None)
    hook = table3_function() if table3 else None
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
        if hook is None:
            notes[e.name] = (f"No tuning helper yet: the hook `{TABLE3_HOOK}` (table3(experiment, *, quick) → rows) "
                             "is not installed; the paper's Table 3 and its claims are listed in "
                             "docs/reproduction.md.")
            continue
        try:
            rows = hook(e, quick=quick)
        except Exception as exc:  # a failing helper must not hide Tables 1-2
            notes[e.name] = f"The Table 3 hook failed: {type(exc).__name__}: {exc}"
            failures.append(f"{e.name}: Table 3 hook failed: {exc}")
            continue
        if rows is None:
            notes[e.name] = "The Table 3 hook returned nothing for this setting."
        else:
            t3[e.name] = [dict(r) for r in rows]
    pt_blocks: list[Any] = []
    pt_text = ""
    if physics_tuned:
        pt_blocks, pt_text, _ = physics_tuned_blocks(folder, quick=quick)
        tick(PHYSICS_TUNED)
    runtime = time.perf_counter() - t0
    written = None
    if dest is not None:
        from .report import write_results
        from .report.doc import Para
        intro = [Para(f"Reproduction of *{PAPER_TITLE}* (its Tables 1–3 and Figs. 6–8) with aiactl's C core, "
                      "in the settings below. Every number is computed in this run; the verdicts follow from "
                      "the numbers by the rule stated under *Method and definitions*. "
                      "Assumptions, findings and disagreements are discussed in docs/reproduction.md.")]
        written = write_results(results, dest, command=command, quick=quick, full_traces=full_traces,
                                runtime=runtime, table3=t3, table3_notes=notes,
                                title="Reproduction: nonlinear adaptive AIA PI for the pneumatic actuator",
                                intro=intro + pt_blocks, extra_meta={"simulate_runtime_s": runtime,
                                                         "experiments_dir": str(folder)})
        tick("write")
        runtime = time.perf_counter() - t0
    text = written.text if written is not None else ""
    if pt_text:
        text = f"{text}\n\n{pt_text}" if text else pt_text
    return ReproduceResult(tuple(results), t3, notes, written, runtime, tuple(failures), text)


# ----------------------------------------------------------------------------- CLI

def add_cli(subparsers: Any) -> None:
    """Register the ``reproduce`` verb."""
    p = subparsers.add_parser(
        "reproduce", help="reproduce the paper's tables and figures, with verdicts",
        description="Run the paper's experiments (experiments/paper/*.toml) in each setting — paper "
        "(idealised), hardware (10 ms control, limited valve, 0.01 mm sensor), physics (nonlinear "
        "pneumatic plant), identified (the physics plant identified the paper's way) — and write report.md, a self-contained "
        "report.html, CSV/JSON of every table, traces and figures into --out.  Prints Table 1 beside "
        "the paper's numbers and the verdicts.  Re-running gives identical numbers.")
    p.add_argument("--out", default="results", metavar="DIR", help="results folder (default: results/); "
                   "replaced atomically; must be new, empty or an earlier aiactl results folder")
    p.add_argument("--json", action="store_true", help="print results JSON (tables, verdicts) instead of the tables")
    p.add_argument("--no-grid", action="store_true", help="skip the (k_n, e_max) grid of the nonlinear gain")
    p.add_argument("--no-sensitivity", action="store_true", help="skip the sensitivity sweeps")
    p.add_argument("--no-table3", action="store_true", help="skip the Table 3 PSO tunings (aiactl.tune.table3)")
    p.add_argument("--settings", default=",".join(ALL_SETTINGS), metavar="LIST",
                   help=f"comma-separated settings to run (default: {','.join(ALL_SETTINGS)}); "
                   f"{PHYSICS_TUNED} evaluates the committed robustly tuned controllers on held-out scenarios")
    p.add_argument("--experiments", default=None, metavar="DIR",
                   help="folder of experiment files (default: the installed aiactl/experiments/paper)")
    p.add_argument("--quick", action="store_true", help="short horizons and small sweeps (tests)")
    p.add_argument("--full-traces", action="store_true", help="write every sample to the trace CSVs (large)")


def run_cli(args: argparse.Namespace, *, emit: Callable[[str], None], progress: Callable[..., Any]) -> int:
    """Handler of ``aiactl reproduce``: 0 ok, 1 failure (ConfigError for bad input)."""
    from .experiment import _command
    settings = [s.strip() for s in str(args.settings).split(",") if s.strip()]
    if not settings:
        raise ConfigError("--settings needs at least one of " + ",".join(ALL_SETTINGS))
    bad = [s for s in settings if s not in ALL_SETTINGS]
    if bad:
        raise ConfigError(f"--settings: unknown setting(s) {bad}; choose from {list(ALL_SETTINGS)}")
    n_exp = len([s for s in settings if s != PHYSICS_TUNED])
    n_units = n_exp * (1 + (0 if args.no_sensitivity else 3) + (0 if args.no_grid else 1)) + 1 + \
        (PHYSICS_TUNED in settings)
    bar = progress(n_units, "reproduce")
    try:
        rr = reproduce(settings=settings, experiments=args.experiments, out=args.out, quick=args.quick,
                       grid=not args.no_grid, sensitivity=not args.no_sensitivity,
                       full_traces=args.full_traces, table3=not args.no_table3, command=_command(),
                       tick=lambda s: bar.update(1))
    finally:
        bar.close()
    if args.json:
        from .report.doc import jsonable
        doc = json.loads((Path(args.out) / "results.json").read_text(encoding="utf-8"))
        doc["run"] = json.loads((Path(args.out) / "run.json").read_text(encoding="utf-8"))
        emit(json.dumps(jsonable(doc), indent=2, ensure_ascii=False, allow_nan=False))
    else:
        emit(rr.text)
        emit("")
        emit(f"report: {Path(args.out) / 'report.html'} (and report.md, results.json, tables/, figures/, traces/)")
        emit(f"finished in {rr.runtime:.1f} s (aiactl {__version__})")
    from .guards import response_warnings
    for res in rr.results:
        for w in response_warnings(res.responses):
            sys.stderr.write(f"aiactl reproduce: warning ({res.experiment.name}): {w}\n")
    for f in rr.failures:
        emit(f"failure: {f}")
    return 1 if rr.failures else 0
