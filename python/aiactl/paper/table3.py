"""Table 3 of the paper: PSO-tuned PI, PID and AIA (fixed eta) against the nonlinear AIA PI.

The paper tunes "PSO PI" (Kp, Ki), "PSO PID" (Kp, Ki, Kd) and "PSO AIA"
(the fixed eta of the AIA PI) by PSO, but gives no PSO settings, cost
function or bounds.  :func:`table3` redoes the three tunings with documented
choices and :func:`os_reduction_verdicts` checks the paper's overshoot-reduction
claims ("about 19.72 %, 11.72 % and 0.22 % overshoot were successfully
reduced by the nonlinear adaptive AIA PI compared to optimal PSO PI, PSO PID
and PSO AIA"; the numbers are differences of Table 3's overshoots in
percentage points: 20 - 0.28, 12 - 0.28, 0.5 - 0.28).

Settings (``setting``): "paper" and "hardware", set up by the reproduction's
experiment files ``experiments/paper/table1-paper.toml`` and
``table1-hardware.toml`` (:func:`setting_setup` reads them; nothing is
re-stated here).  In the "paper" setting (dt = 1e-4 s over 15 s) tuning at
the experiment's step would cost about 9e8 run-steps, so the swarms are
**tuned at dt = 1e-3 s over 10 s and the winners re-evaluated at the
experiment's step and horizon**; the rows report the re-evaluated metrics
(``Ts``, ``OS``, ``Ess``, ``ITAE``) and, under ``at_tune_dt``, those at the
tuning step.  "hardware" is tuned and evaluated at its own dt = 0.01 s.

Objective: ITAE (see docs/tuning.md for the reasons); bounds Kp in [0, 200],
Ki in [0, 50], Kd in [0, 10], eta in [1e-4, 10] (log).  The starting
controllers are the experiment file's PI, PID, AIA and nonlinear AIA entries.

:func:`table3_rows` is what ``aiactl reproduce`` calls for each setting it ran.
The paper's numbers are in :mod:`aiactl.paper.numbers`; the verdicts of the
reproduction's report in :mod:`aiactl.paper.verdicts`.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Mapping, Sequence
from typing import Any

from dataclasses import replace

from ..errors import ConfigError
from ..experiment import experiments_dir, load_experiment
from ..simulate import _default_workers, simulate_batch
from ..tune.objectives import Objective
from ..tune.pso import PSOOptions
from ..tune.space import SearchSpace
from ..tune.tuning import tune
from .numbers import PAPER_OS_REDUCTION, PAPER_TABLE3

__all__ = [
    "SUPPORTED_SETTINGS",
    "TABLE3_BOUNDS",
    "evaluate_rows",
    "format_table3",
    "nonl_row",
    "run_table3",
    "tune_table3",
    "setting_setup",
    "setup_from_experiment",
    "table3",
    "table3_rows",
    "os_reduction_verdicts",
]

#: Settings Table 3 is redone in (the linear IPA model); others get no Table 3.
SUPPORTED_SETTINGS = ("paper", "hardware")

#: Search bounds of the three tunings (documented choices: the paper gives none).
TABLE3_BOUNDS: dict[str, tuple[str, ...]] = {
    "PSO PI": ("kp=0:200", "ki=0:50"),
    "PSO PID": ("kp=0:200", "ki=0:50", "kd=0:10"),
    "PSO AIA": ("eta=1e-4:10:log",),
}

#: Quick mode (tests): swarm and iterations (the horizon is the setting's quick_t_end).
QUICK = {"n_particles": 10, "n_iterations": 10}

#: Coarsest step at which the "paper" setting is tuned (finer experiment steps are re-evaluated).
TUNE_DT_PAPER = 1e-3
#: Longest tuning horizon in the "paper" setting, s.
TUNE_T_END_PAPER = 10.0

_OBJECTIVE_NOTE = {
    "itae": "ITAE = int t |e| dt over the tuning horizon (e in mm), no penalties; diverged runs "
            "get worst_cost 1e12",
    "gaing": "Gaing (2004) W = (1 - e^-1)(Mp + Ess/100) + e^-1 (ts - tr), unsettled ts = t_end; "
             "diverged runs get worst_cost 1e12",
}


def setting_setup(setting: str, *, quick: bool = False, sensor_seed: int | None = None) -> dict[str, Any]:
    """The Table 3 set-up of a setting, from the reproduction's experiment file of that setting.

    Parameters
    ----------
    setting : {"paper", "hardware"}
        The file is ``experiments/paper/table1-<setting>.toml`` (the set-up
        is stated there once: plant, reference, sensor, controllers, steps).
    quick : bool
        Apply the file's ``[quick]`` overrides (short horizon).
    sensor_seed : int, optional
        Replace the sensor's noise seed (a noisy sensor only).

    Returns
    -------
    dict
        As :func:`setup_from_experiment`.

    Examples
    --------
    >>> setting_setup("hardware")["eval_dt"]
    0.01
    """
    if setting not in SUPPORTED_SETTINGS:
        raise ConfigError(f"unknown Table 3 setting {setting!r}; choose one of {list(SUPPORTED_SETTINGS)}")
    exp = load_experiment(experiments_dir() / f"table1-{setting}.toml")
    if quick:
        exp = exp.with_quick()
    setup = setup_from_experiment(exp)
    if sensor_seed is not None and setup["sensor"].noise_std > 0:
        setup["sensor"] = replace(setup["sensor"], seed=int(sensor_seed))
    return setup


def setup_from_experiment(exp: Any) -> dict[str, Any]:
    """The Table 3 set-up of a reproduction experiment (:class:`aiactl.experiment.Experiment`).

    Plant, reference, sensor, horizon, step, settling band, divergence limit
    and Ess definition are the experiment's.  The starting controllers are
    its "PI", "PID" and first "aia" entries and its "nonlinear_aia" entry
    (so limits, anti-windup and the AIA reading are the experiment's); the
    PSO AIA keeps the AIA entry's initial gains and tunes eta.  The swarm
    is tuned at ``max(exp.dt, 1e-3)`` s over ``min(exp.t_end, 10)`` s in the
    "paper" setting (and at the experiment's own step and horizon
    otherwise), then re-evaluated at the experiment's step and horizon.
    """
    entries = list(exp.controllers)

    def first(pred: Any, what: str) -> Any:
        for c in entries:
            if pred(c):
                return c.config
        raise ConfigError(f"experiment {exp.name!r} has no {what} controller for Table 3",
                          getattr(exp, "source", None))

    bases = {
        "PSO PI": first(lambda c: c.config.TYPE == "pi", "PI"),
        "PSO PID": first(lambda c: c.config.TYPE == "pid", "PID"),
        "PSO AIA": first(lambda c: c.config.TYPE == "aia", "AIA"),
        "NonL AIA": first(lambda c: c.config.TYPE == "nonlinear_aia", "nonlinear AIA"),
    }
    paper_like = exp.setting == "paper"
    tune_dt = max(float(exp.dt), TUNE_DT_PAPER) if paper_like else float(exp.dt)
    tune_t_end = min(float(exp.t_end), TUNE_T_END_PAPER) if paper_like else float(exp.t_end)
    desc = (f"{exp.plant_name()}, {exp.reference.describe()}, experiment {exp.name} "
            f"({exp.setting}); tuned at dt = {tune_dt:g} s over {tune_t_end:g} s, evaluated at "
            f"dt = {float(exp.dt):g} s over {float(exp.t_end):g} s")
    return {
        "setting": exp.setting, "description": desc, "plant": exp.plant,
        "reference": exp.reference, "sensor": exp.sensor, "bases": bases,
        "tune_dt": tune_dt, "tune_t_end": tune_t_end, "eval_dt": float(exp.dt),
        "eval_t_end": float(exp.t_end), "substeps": int(exp.substeps),
        "settle_band": float(exp.settle_band),
        "diverge_limit": float(exp.diverge_limit), "precision": exp.precision,
        "ess_def": exp.ess, "ess_window": float(exp.ess_window),
    }


def _objective(name: str, t_end: float) -> Objective:
    if name == "itae":
        return Objective("itae")
    if name == "gaing":
        return Objective("gaing", final_scale=100.0, t_unsettled=t_end)
    raise ConfigError(f"Table 3 objective must be 'itae' or 'gaing', got {name!r}")


def evaluate_rows(setup: Mapping[str, Any], controllers: Sequence[Any]) -> list[dict[str, Any]]:
    """Metrics of controllers at the set-up's evaluation step and horizon (one traced batch).

    The metrics are :func:`aiactl.metrics.step_metrics` (interpolated
    crossings, as in the reproduction's tables): ``Ts`` (NaN if unsettled),
    ``OS`` (%), ``Ess`` (``|r - y(t_end)|``, or the mean ``|e|`` over the last
    ``ess_window`` if ``ess_def == "mean"``), ``ITAE``, ``IAE``; plus
    ``max_abs_u``, ``final_kp``, ``final_ki`` and ``diverged``.  A diverged
    run has NaN metrics.
    """
    res = simulate_batch(setup["plant"], list(controllers), setup["reference"],
                         setup["eval_t_end"], setup["eval_dt"], substeps=setup["substeps"],
                         sensor=setup["sensor"], settle_band=setup["settle_band"],
                         diverge_limit=setup["diverge_limit"], precision=setup["precision"],
                         traces=True)
    out = []
    for i in range(len(res)):
        resp = res.response(i)
        div = resp.diverged
        n_ok = int(resp.summary["diverged_at"]) if div else len(resp.t)
        last = max(n_ok - 1, 0)
        row: dict[str, Any] = {"final_kp": float(resp.kp[last]), "final_ki": float(resp.ki[last]),
                               "final_kd": float(resp.kd[last]), "diverged": bool(div)}
        if div:
            row.update(Ts=math.nan, OS=math.nan, Ess=math.nan, ITAE=math.nan, IAE=math.nan,
                       max_abs_u=math.nan)
        else:
            horizon = float(resp.t[-1] - resp.t[0])
            m = resp.metrics(settle_band=setup["settle_band"],
                             ess_window=min(setup["ess_window"], horizon))
            ess = m.final_error if setup["ess_def"] == "final" else m.ess_mean
            row.update(Ts=float(m.settling_time), OS=float(m.overshoot), Ess=float(ess),
                       ITAE=float(m.itae), IAE=float(m.iae), max_abs_u=float(m.max_abs_u))
        out.append(row)
    return out


def _params_text(params: Mapping[str, float]) -> str:
    return ", ".join(f"{k} = {v:.4g}" for k, v in params.items())


def tune_table3(setup: Mapping[str, Any], *, quick: bool = False, progress: Any = None, seed: int = 1,
                objective: str = "itae") -> dict[str, Any]:
    """The three PSO tunings of Table 3 on a set-up, side by side.

    The tunings are independent, so without a progress factory they run at once, one
    thread each, and the C batches of one overlap the Python part of the others.  Each
    tuning's batches run on its share of the cores (``cores // 3``, at least 1: on two
    cores every batch stays on its tuning's thread, since a 30-run batch split over two
    threads costs more CPU than it saves while the other tunings keep the cores busy;
    docs/performance.md has the figures).  Each tuning gives the result
    it gives alone, bit for bit (its own seeded swarm; tested).  With `progress` they run
    one after the other (one bar at a time), each batch on every core.

    Parameters
    ----------
    setup : mapping
        :func:`setting_setup` or :func:`setup_from_experiment`.
    quick : bool
        :data:`QUICK` swarms instead of 30 particles x 100 iterations.
    progress : callable, optional
        As in :func:`aiactl.tune.tune`.
    seed : int
        Seed of every swarm.
    objective : {"itae", "gaing"}
        The cost.

    Returns
    -------
    dict of str to TuneResult
        By label of :data:`TABLE3_BOUNDS`.

    Examples
    --------
    >>> res = tune_table3(setting_setup("hardware", quick=True), quick=True)
    >>> list(res), res["PSO PI"].n_evaluations
    (['PSO PI', 'PSO PID', 'PSO AIA'], 110)
    """
    t_dt, t_end_tune = float(setup["tune_dt"]), float(setup["tune_t_end"])
    n, iters = (QUICK["n_particles"], QUICK["n_iterations"]) if quick else (30, 100)
    opts = PSOOptions(n_particles=n, n_iterations=iters, seed=seed)
    obj = _objective(objective, t_end_tune)

    side_by_side = progress is None
    workers = max(1, _default_workers() // len(TABLE3_BOUNDS)) if side_by_side else None

    def one(label: str) -> Any:
        return tune(
            setup["plant"], setup["bases"][label], SearchSpace.from_strings(TABLE3_BOUNDS[label]), obj,
            reference=setup["reference"], t_end=t_end_tune, dt=t_dt, substeps=setup["substeps"],
            sensor=setup["sensor"], options=opts, seed=seed, progress=progress, settle_band=setup["settle_band"],
            diverge_limit=setup["diverge_limit"], precision=setup["precision"], desc=f"{setup['setting']}: {label}",
            workers=workers)

    if not side_by_side:
        return {label: one(label) for label in TABLE3_BOUNDS}
    # daemon threads, waited for interruptibly: Ctrl-C raises here at once (the tunings in progress
    # run on in the background and are dropped), as a long C call does (aiactl.simulate)
    out: dict[str, Any] = {}
    errors: dict[str, BaseException] = {}

    def run(label: str) -> None:
        try:
            out[label] = one(label)
        except BaseException as exc:  # handed to the calling thread
            errors[label] = exc

    threads = [threading.Thread(target=run, args=(label,), name=f"aiactl-table3-{i}", daemon=True)
               for i, label in enumerate(TABLE3_BOUNDS)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    for label in TABLE3_BOUNDS:
        if label in errors:
            raise errors[label]
    return {label: out[label] for label in TABLE3_BOUNDS}


def run_table3(setup: Mapping[str, Any], *, quick: bool = False, progress: Any = None,
               seed: int = 1, objective: str = "itae") -> list[dict[str, Any]]:
    """The three tunings of Table 3 on a set-up (:func:`setting_setup`, :func:`setup_from_experiment`)."""
    t_dt, e_dt = float(setup["tune_dt"]), float(setup["eval_dt"])
    t_end_tune, t_end_eval = float(setup["tune_t_end"]), float(setup["eval_t_end"])
    n, iters = (QUICK["n_particles"], QUICK["n_iterations"]) if quick else (30, 100)
    opts = PSOOptions(n_particles=n, n_iterations=iters, seed=seed)
    results = tune_table3(setup, quick=quick, progress=progress, seed=seed, objective=objective)
    metrics = evaluate_rows(setup, [r.best for r in results.values()])
    rows: list[dict[str, Any]] = []
    for (label, res), m in zip(results.items(), metrics):
        b = res.best_summary
        at_tune = {"Ts": b["settling_time"], "OS": b["overshoot"], "Ess": b["final_error"],
                   "ITAE": b["itae"], "diverged": bool(b["diverged"]),
                   "metrics": "C core summary"}
        at_bound = [s.name for s in res.space.specs if res.best_params[s.name] in (s.low, s.high)]
        note = _row_note(label, setup["setting"], res, m, at_bound, t_dt, e_dt, t_end_tune,
                         t_end_eval)
        desc = setup["description"] + (f" (quick: {n} particles x {iters} iterations)"
                                       if quick else "")
        rows.append({
            "controller": label, "label": label, "type": res.best.TYPE,
            "setting": setup["setting"], "setting_description": desc,
            "Ts": m["Ts"], "OS": m["OS"], "Ess": m["Ess"], "ITAE": m["ITAE"],
            "ts": m["Ts"], "os": m["OS"], "ess": m["Ess"], "itae": m["ITAE"],
            "IAE": m["IAE"], "max_abs_u": m["max_abs_u"], "final_kp": m["final_kp"],
            "final_ki": m["final_ki"], "diverged": m["diverged"],
            "tuned": res.best_params, "params": _params_text(res.best_params),
            "bounds": {s.name: [s.low, s.high, s.scale] for s in res.space.specs},
            "at_bound": at_bound, "objective": objective,
            "objective_note": _OBJECTIVE_NOTE[objective], "seed": seed,
            "paper": dict(PAPER_TABLE3[label]), "at_tune_dt": at_tune,
            "tune": {"dt": t_dt, "t_end": t_end_tune, "particles": n, "iterations": iters,
                     "variant": opts.variant, "n_evaluations": res.n_evaluations,
                     "n_diverged": int(res.n_diverged.sum()), "best_cost": res.best_cost,
                     "wall_time_s": res.wall_time},
            "evaluation": {"dt": e_dt, "t_end": t_end_eval, "metrics": "aiactl.metrics.step_metrics",
                           "ess": setup["ess_def"]},
            "config": res.best.to_toml_table(),
            "note": note,
        })
    return rows


def table3(setting: str, *, quick: bool = False, progress: Any = None, seed: int = 1,
           objective: str = "itae", sensor_seed: int = 1, tune_dt: float | None = None,
           eval_dt: float | None = None) -> list[dict[str, Any]]:
    """Redo the paper's three PSO tunings of Table 3.

    Parameters
    ----------
    setting : {"paper", "hardware"}
        See the module docstring.
    quick : bool
        10 particles x 10 iterations over a short horizon (2 s paper, 4 s
        hardware), for tests; the default is 30 particles x 100 iterations.
    progress : callable, optional
        ``progress(total, desc)`` factory (e.g. ``aiactl.cli.Progress``), one
        bar per tuning.
    seed : int
        PSO seed of every tuning (recorded in the rows).
    objective : {"itae", "gaing"}
        Cost.  Default ITAE.
    sensor_seed : int
        Noise seed of the "hardware" setting.
    tune_dt, eval_dt : float, optional
        Override the setting's tuning and evaluation steps.

    Returns
    -------
    list of dict
        One row per controller ("PSO PI", "PSO PID", "PSO AIA") with
        ``controller`` (= ``label``), ``Ts`` (s, NaN if unsettled), ``OS``
        (%), ``Ess`` (mm) and ``ITAE`` at the evaluation step (also as
        lower-case ``ts``, ``os``, ``ess``, ``itae``), the tuned values
        ``tuned`` (dict) and ``params`` (text), ``bounds``, ``at_bound``
        (parameters that ended on a bound), ``objective``,
        ``objective_note``, ``seed``, ``paper`` (the paper's Ts, OS, Ess),
        ``at_tune_dt`` (C core metrics at the tuning step), the tuning
        record ``tune``, ``evaluation``, ``config`` (the controller's TOML
        table) and ``note``.
    """
    setup = setting_setup(setting, quick=quick, sensor_seed=sensor_seed)
    if tune_dt is not None:
        setup["tune_dt"] = float(tune_dt)
    if eval_dt is not None:
        setup["eval_dt"] = float(eval_dt)
    return run_table3(setup, quick=quick, progress=progress, seed=seed, objective=objective)


def _row_note(label: str, setting: str, res: Any, m: Mapping[str, Any], at_bound: list[str],
              t_dt: float, e_dt: float, t_end_tune: float, t_end_eval: float) -> str:
    parts = []
    if at_bound:
        parts.append(f"{', '.join(at_bound)} ended on its bound: the {res.objective.name} optimum "
                     "lies at or beyond the documented bounds")
    if t_dt != e_dt or t_end_tune != t_end_eval:
        parts.append(f"tuned at dt = {t_dt:g} s over {t_end_tune:g} s, metrics re-evaluated at "
                     f"dt = {e_dt:g} s over {t_end_eval:g} s")
    if label == "PSO AIA" and int(res.n_diverged.sum()) > 0:
        parts.append(f"{int(res.n_diverged.sum())} of {res.n_evaluations} runs diverged during "
                     "tuning; the best eta lies just below the discrete-time stability limit of "
                     f"the tuning step (dt = {t_dt:g} s), so it depends on dt")
    if label == "PSO AIA" and math.isfinite(m["final_kp"]) and abs(m["final_kp"]) > 1e6:
        parts.append(f"Kp grows without bound (final Kp = {m['final_kp']:.3g})")
    if m["diverged"]:
        parts.append("the re-evaluated run diverged")
    return "; ".join(parts)


def nonl_row(setting: str, controller: Any = None, *, quick: bool = False,
             sensor_seed: int = 1, eval_dt: float | None = None) -> dict[str, Any]:
    """The NonL AIA row evaluated exactly like :func:`table3`'s winners.

    Parameters
    ----------
    controller : NonlinearAIA, optional
        Default: the reproduction's ``NonlinearAIA(kp=27, ki=3.5, k_n=0.02,
        e_max=50, reading="branch")`` (the paper gives neither k_n nor e_max)
        with the setting's output limits.
    """
    setup = setting_setup(setting, quick=quick, sensor_seed=sensor_seed)
    if eval_dt is not None:
        setup["eval_dt"] = float(eval_dt)
    if controller is None:
        controller = setup["bases"]["NonL AIA"]
    m = evaluate_rows(setup, [controller])[0]
    params = {"k_n": controller.k_n, "e_max": controller.e_max} if hasattr(controller, "k_n") \
        else {}
    return {"controller": "NonL AIA", "label": "NonL AIA", "type": controller.TYPE,
            "setting": setting, **{k: m[k] for k in ("Ts", "OS", "Ess", "ITAE")},
            "ts": m["Ts"], "os": m["OS"], "ess": m["Ess"], "itae": m["ITAE"], "IAE": m["IAE"],
            "max_abs_u": m["max_abs_u"], "final_kp": m["final_kp"], "diverged": m["diverged"],
            "tuned": params, "params": _params_text(params),
            "paper": dict(PAPER_TABLE3["NonL AIA"]),
            "evaluation": {"dt": setup["eval_dt"], "t_end": setup["eval_t_end"]},
            "config": controller.to_toml_table()}


def _os(row: Mapping[str, Any]) -> float:
    for k in ("OS", "overshoot", "os"):
        if k in row and row[k] is not None:
            return float(row[k])
    raise KeyError(f"row {row.get('controller', '?')!r} has no overshoot ('OS' or 'overshoot')")


def os_reduction_verdicts(rows: Sequence[Mapping[str, Any]], nonl_row: Mapping[str, Any],
                    *, rel_tol: float = 0.25, abs_tol: float = 0.1) -> list[dict[str, Any]]:
    """Check the paper's overshoot reductions by the NonL AIA against our rows.

    Parameters
    ----------
    rows : list of dict
        Rows of :func:`table3` (``controller`` and ``OS`` in %).
    nonl_row : dict
        The NonL AIA's row (``OS`` or ``overshoot`` in %), e.g. :func:`nonl_row`
        or the reproduction's.
    rel_tol, abs_tol : float
        "reproduced" when our reduction is within ``max(rel_tol * paper,
        abs_tol)`` points of the paper's.

    Returns
    -------
    list of dict
        One per claim: ``claim``, ``versus``, ``paper`` (points), ``ours``
        (points), ``paper_os`` / ``our_os`` of the PSO controller and the
        NonL AIA, ``verdict`` ("reproduced", "partly" or "not reproduced")
        and a one-line ``reason``.

    Notes
    -----
    "partly": the NonL AIA does have less overshoot (the direction of the
    claim holds) but the size of the reduction differs from the paper's by
    more than the tolerance.  "not reproduced": it does not have less
    overshoot, or less by a negligible amount (below ``min(abs_tol, paper/2)``
    or below 5 % of the paper's reduction), or a run is missing or diverged.
    """
    by_name = {r.get("controller"): r for r in rows}
    os_n = _os(nonl_row)
    out = []
    for name, paper in PAPER_OS_REDUCTION.items():
        claim = f"NonL AIA reduces overshoot by {paper:g} points vs {name}"
        rec: dict[str, Any] = {"claim": claim, "versus": name, "paper": paper,
                               "paper_os": PAPER_TABLE3[name]["os"],
                               "paper_os_nonl": PAPER_TABLE3["NonL AIA"]["os"],
                               "our_os_nonl": os_n}
        row = by_name.get(name)
        if row is None:
            rec.update(ours=math.nan, our_os=math.nan, verdict="not reproduced",
                       reason=f"no {name} row was given")
            out.append(rec)
            continue
        os_r = _os(row)
        ours = os_r - os_n
        rec.update(ours=ours, our_os=os_r)
        tol = max(rel_tol * abs(paper), abs_tol)
        if row.get("diverged") or nonl_row.get("diverged") or not (math.isfinite(os_r)
                                                                   and math.isfinite(os_n)):
            verdict = "not reproduced"
            reason = "a run diverged or its overshoot is undefined"
        elif ours <= 0:
            verdict = "not reproduced"
            reason = (f"our {name} overshoots {os_r:.3g} %, not more than the NonL AIA's "
                      f"{os_n:.3g} %: no reduction (paper {PAPER_TABLE3[name]['os']:g} % vs 0.28 %)")
        elif ours < min(abs_tol, 0.5 * abs(paper)) or ours < 0.05 * abs(paper):
            verdict = "not reproduced"
            reason = (f"the NonL AIA overshoots less ({os_n:.3g} % vs {os_r:.3g} %) but only by "
                      f"{ours:.2g} points, negligible against the paper's {paper:g}")
        elif abs(ours - paper) <= tol:
            verdict = "reproduced"
            reason = (f"{os_r:.3g} % - {os_n:.3g} % = {ours:.3g} points, within {tol:.2g} of "
                      f"the paper's {paper:g}")
        else:
            verdict = "partly"
            reason = (f"the NonL AIA does overshoot less ({os_n:.3g} % vs {os_r:.3g} %), but by "
                      f"{ours:.3g} points, not {paper:g}: our {name} overshoots "
                      f"{os_r:.3g} %, the paper's {PAPER_TABLE3[name]['os']:g} % (its PSO cost "
                      "and bounds are not given)")
        # a verdict that hinges on the simulation step is flagged
        at_tune = row.get("at_tune_dt")
        ev, tu = row.get("evaluation", {}).get("dt"), row.get("tune", {}).get("dt")
        if at_tune and ev is not None and tu is not None and ev != tu:
            alt = float(at_tune.get("OS", math.nan)) - os_n
            if math.isfinite(alt) and abs(alt - ours) > tol:
                reason += (f" (but at the tuning step dt = {tu:g} s the same {name} "
                           f"overshoots {float(at_tune['OS']):.3g} %, not {os_r:.3g} %: this "
                           "comparison depends on dt)")
                rec["dt_sensitive"] = True
        rec.update(verdict=verdict, reason=reason)
        out.append(rec)
    return out


def format_table3(rows: Sequence[Mapping[str, Any]], nonl: Mapping[str, Any] | None = None) -> str:
    """Text table: ours against the paper's Ts, OS, Ess, with ITAE and the tuned parameters."""
    def g(v: Any, nd: int = 4) -> str:
        if v is None or (isinstance(v, float) and not math.isfinite(v)):
            return "-"
        return f"{v:.{nd}g}"

    head = (f"{'controller':<10}{'Ts s':>11}{'(paper)':>9}{'OS %':>11}{'(paper)':>9}"
            f"{'Ess mm':>11}{'(paper)':>10}{'ITAE':>11}  parameters")
    lines = [head, "-" * len(head)]
    for r in ([nonl] if nonl is not None else []) + list(rows):
        p = r.get("paper", {})
        params = r.get("params", "")
        if isinstance(params, Mapping):
            params = _params_text(params)
        lines.append(f"{r['controller']:<10} {g(r['Ts']):>10}{g(p.get('Ts')):>9} {g(r['OS']):>10}"
                     f"{g(p.get('OS')):>9} {g(r['Ess']):>10}{g(p.get('Ess')):>10} "
                     f"{g(r['ITAE']):>10}  {params}")
    return "\n".join(lines)


def table3_rows(experiment: Any, *, quick: bool = False, progress: Any = None,
                seed: int = 1, objective: str = "itae") -> list[dict[str, Any]] | None:
    """PSO PI, PSO PID and PSO AIA rows for one reproduction experiment (what ``reproduce`` tabulates).

    Parameters
    ----------
    experiment : aiactl.experiment.Experiment
        As run by the reproduction (with its ``[quick]`` overrides applied
        when ``quick``); the set-up is :func:`setup_from_experiment`.
    quick : bool
        10 particles x 10 iterations instead of 30 x 100.
    progress : callable, optional
        ``progress(total, desc)`` factory.
    seed, objective
        As in :func:`table3`.

    Returns
    -------
    list of dict or None
        As :func:`run_table3`; ``None`` for a setting other than "paper" or
        "hardware" (the nonlinear plants: Table 3 is not redone there).

    Examples
    --------
    >>> from aiactl.experiment import experiments_dir, load_experiment
    >>> exp = load_experiment(experiments_dir() / "table1-physics.toml")
    >>> table3_rows(exp) is None
    True
    """
    if getattr(experiment, "setting", None) not in SUPPORTED_SETTINGS:
        return None
    setup = setup_from_experiment(experiment)
    return run_table3(setup, quick=quick, progress=progress, seed=seed, objective=objective)
