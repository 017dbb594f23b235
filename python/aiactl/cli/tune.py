"""The ``aiactl tune`` verb: PSO tuning of controller fields on a plant.

Example::

    aiactl tune --plant ipa-paper --type pi --param kp=0:200 --param ki=0:50 \\
        --objective itae --particles 30 --iterations 100 --pso-seed 1 --out results/tune-pi

writes ``best.toml`` (read unchanged by ``aiactl simulate --config``),
``history.csv``, ``convergence.png``, ``response.png`` and
``result.json`` to ``--out``, and prints a summary.
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any, Callable

from .._atomic import maybe_output_folder
from .._json import dumps
from .._provenance import run_info, versions
from ..errors import ConfigError
from ..guards import run_warnings
from ..tune.objectives import OBJECTIVE_NAMES, Objective
from ..tune.pso import PSOOptions
from ..tune.space import SearchSpace, from_toml_table
from ..tune.tuning import DEFAULT_PARAMS, TuneResult, _check_space, space_from, tune
from .paths import folder_text
from .sim_options import add_sim_options, sim_inputs
from .._toml import read_toml
from ..plant_io import load_plant
from ..references import Step

__all__ = ["add_cli", "run_cli"]

_DEFAULTS_TEXT = "; ".join(f"{k}: {' '.join(v)}" for k, v in DEFAULT_PARAMS.items())


def add_cli(subparsers: Any) -> None:
    """Add the ``tune`` verb."""
    p = subparsers.add_parser(
        "tune", help="PSO tuning of any numeric controller field, batched through the C core",
        description="Tune controller fields by particle-swarm optimisation: every iteration "
        "simulates the whole swarm in one batch. Writes best.toml (a single-run config that "
        "`aiactl simulate --config` reads), history.csv, convergence.png, response.png and "
        "result.json to --out. Default search space if no --param: " + _DEFAULTS_TEXT + ".")
    add_sim_options(p)  # --seed is the sensor-noise seed, as in simulate; the PSO seed is --pso-seed
    t = p.add_argument_group("tuning")
    t.add_argument("--param", action="append", metavar="NAME=LOW:HIGH[:lin|log]",
                   help="a tuned field and its bounds, e.g. kp=0:200 or eta=1e-4:10:log "
                   "(repeatable; default: per controller type, see above)")
    t.add_argument("--objective", choices=OBJECTIVE_NAMES, default=None,
                   help="cost per run (default itae)")
    t.add_argument("--max-overshoot", type=float, default=None, metavar="PERCENT",
                   help="penalise overshoot above this many percent")
    t.add_argument("--max-u", type=float, default=None, metavar="U",
                   help="penalise max |u| above this")
    t.add_argument("--penalty-weight", type=float, default=None,
                   help="weight of the penalties (default 100)")
    t.add_argument("--t-unsettled", type=float, default=None, metavar="S",
                   help="settling time charged to an unsettled run (gaing, composite; default t_end)")
    t.add_argument("--beta", type=float, default=None, help="Gaing's beta (default 1)")
    t.add_argument("--worst-cost", type=float, default=None,
                   help="cost of a diverged run, also a cap (default 1e12)")
    t.add_argument("--particles", type=int, default=None, help="swarm size (default 30)")
    t.add_argument("--iterations", type=int, default=None, help="iterations (default 100)")
    t.add_argument("--variant", choices=("constriction", "inertia"), default=None,
                   help="velocity update (default constriction)")
    t.add_argument("--pso-seed", type=int, default=None,
                   help="PSO seed (default: drawn and recorded in best.toml)")
    t.add_argument("--patience", type=int, default=None,
                   help="stop after this many iterations without improvement (default off)")
    t.add_argument("--scenario", action="append", default=None, metavar="[PLANT]@STEP",
                   help="also evaluate on this plant (preset or TOML; empty = --plant) and step "
                   "size, e.g. @50 or pneumatic:light@100 (repeatable)")
    t.add_argument("--start", choices=("simc", "amigo", "zn", "relay"), default=None,
                   help="start the swarm from a tuning rule's gains: simc/amigo (a FOPDT/SOPDT fitted to the "
                   "linear plant), zn (its ultimate gain), relay (a relay experiment on any plant, "
                   "then Ziegler-Nichols) (default: the configured gains)")
    t.add_argument("--combine", choices=("mean", "worst"), default=None,
                   help="merge the scenarios' costs (default mean)")
    p.add_argument("--out", default=None, help="output folder (best.toml, history.csv, "
                   "convergence.png, response.png, result.json)")
    p.add_argument("--no-figures", action="store_true", help="skip convergence.png and response.png")
    p.add_argument("--json", action="store_true", help="print the result as JSON")


def _tune_table(args: argparse.Namespace) -> dict[str, Any]:
    """The [tune] table of --config, if any (e.g. a best.toml written by a previous run)."""
    if not getattr(args, "config", None):
        return {}

    doc = read_toml(args.config)
    t = doc.get("tune", {})
    if not isinstance(t, dict):
        raise ConfigError("[tune] must be a table", str(args.config))
    return t


def _objective(args: argparse.Namespace, table: dict[str, Any], t_end: float, step: float) -> Objective:
    name = args.objective or table.get("objective", "itae")
    opts: dict[str, Any] = {}
    if args.objective is None or args.objective == table.get("objective"):
        opts.update(table.get("objective_options", {}) or {})
    if name == "gaing":
        opts.setdefault("final_scale", abs(step) if step else 1.0)
    if name in ("gaing", "composite"):
        opts.setdefault("t_unsettled", t_end)
    for flag, key in (("max_overshoot", "max_overshoot"), ("max_u", "max_abs_u"),
                      ("penalty_weight", "penalty_weight"), ("t_unsettled", "t_unsettled"),
                      ("beta", "beta"), ("worst_cost", "worst_cost")):
        v = getattr(args, flag)
        if v is not None:
            opts[key] = v
    try:
        return Objective(name, **opts)
    except (ValueError, TypeError) as exc:
        raise ConfigError(str(exc), "objective") from None


def _options(args: argparse.Namespace, table: dict[str, Any]) -> PSOOptions:
    kw: dict[str, Any] = {}
    for flag, key, tkey in (("particles", "n_particles", "particles"),
                            ("iterations", "n_iterations", "iterations"),
                            ("variant", "variant", "variant"), ("patience", "patience", "patience")):
        v = getattr(args, flag)
        if v is None:
            v = table.get(tkey)
        if v is not None:
            kw[key] = v
    try:
        return PSOOptions(**kw)
    except (ValueError, TypeError) as exc:
        raise ConfigError(str(exc), "PSO options") from None


def _space(args: argparse.Namespace, table: dict[str, Any], controller: Any) -> SearchSpace:
    if args.param or "params" not in table:
        return space_from(args.param, controller)
    try:
        space = from_toml_table(table["params"])
    except ValueError as exc:
        raise ConfigError(str(exc), f"{args.config}: [tune.params]") from None
    _check_space(space, controller)
    return space


def _scenarios(args: argparse.Namespace, plant: Any, reference: Any) -> list[tuple[Any, Any]] | None:
    if not args.scenario:
        return None

    out = [(plant, reference)]
    for text in args.scenario:
        spec, sep, step = text.rpartition("@")
        if not sep:
            raise ConfigError(f"expected [PLANT]@STEP, e.g. @50 or pneumatic:light@100, got {text!r}",
                              "--scenario")
        try:
            final = float(step)
        except ValueError:
            raise ConfigError(f"step {step!r} is not a number in {text!r}", "--scenario") from None
        p = load_plant(spec) if spec else plant
        out.append((p, Step(final=final, initial=getattr(reference, "r_initial", 0.0))))
    return out


def _start(rule: str, plant: Any, ctrl: Any, dt: float, emit: Callable[[str], None]) -> Any:
    """The controller with the gains of a tuning rule (``--start``); the rule and gains printed."""
    from ..rules import rule_gains, with_gains
    pid = getattr(ctrl, "structure", "pid" if hasattr(ctrl, "kd") else "pi") == "pid"
    lim = min(abs(ctrl.u_min), abs(ctrl.u_max))
    relay = {"d": 0.5 * lim if math.isfinite(lim) and lim > 0 else 1.0, "dt": dt} if rule == "relay" else {}
    g = rule_gains(rule, plant, pid=pid, **relay)
    emit(f"start: {rule} rule, kp = {g.kp:.6g}, ki = {g.ki:.6g}" + (f", kd = {g.kd:.6g}" if pid else ""))
    return with_gains(ctrl, g.kp, g.ki, g.kd)


def _margins_line(plant: Any, ctrl: Any) -> str | None:
    """The frozen loop's margins in one line (a linear plant only), beside the step metrics."""
    from ..plants import StateSpace, TransferFunction
    if not isinstance(plant, (TransferFunction, StateSpace)):
        return None
    from ..analysis import margins
    try:
        m = margins(plant, ctrl)
    except (ConfigError, ValueError, ArithmeticError):
        return None
    return (f"  margins of the tuned gains (frozen at their initial values): GM {m.gm:.4g} ({m.gm_db:.3g} dB), PM {m.pm:.4g} deg, "
            f"delay margin {m.delay_margin:.4g} s, Ms {m.ms:.4g}, Mt {m.mt:.4g}, bandwidth {m.bandwidth:.4g} rad/s")


def _fmt(v: Any, nd: int = 4) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{v:.{nd}g}" if isinstance(v, float) else str(v)


def summary_text(res: TuneResult) -> str:
    """The human-readable summary printed by ``aiactl tune``."""
    o = res.pso.options
    lines = [
        f"tune: {res.best.TYPE} on {getattr(res.plant, 'name', 'plant')}, "
        f"{res.reference.describe()}, objective {res.objective.name}, "
        f"{o.n_particles} particles x {o.n_iterations} iterations ({o.variant}), seed {res.seed}",
        f"  dt = {res.simulation['dt']:g} s, t_end = {res.simulation['t_end']:g} s"
        + (f", {len(res.scenarios)} scenarios ({res.combine})" if len(res.scenarios) > 1 else ""),
        f"  {'parameter':<14}{'bounds':<24}{'start':>12}{'tuned':>14}",
    ]
    for s in res.space.specs:
        b = f"{s.low:g} .. {s.high:g} ({s.scale})"
        lines.append(f"  {s.name:<14}{b:<24}{res.start_params[s.name]:>12.6g}"
                     f"{res.best_params[s.name]:>14.6g}")
    lines.append(f"  cost {res.best_cost:.6g} (start {res.start_cost:.6g}); "
                 f"{res.n_evaluations} evaluations, {res.pso.n_iterations} iterations "
                 f"({res.pso.stop_reason}); {int(res.n_diverged.sum())} diverged runs, "
                 f"{int(res.n_worst.sum())} worst-cost particles")
    lines.append(f"  {res.wall_time:.2f} s (simulation and objective {res.sim_time:.2f} s, "
                 f"building configurations {res.build_time:.3f} s)")
    lines.append(f"  {'':<14}{'overshoot %':>12}{'settling s':>12}{'final err':>12}"
                 f"{'ITAE':>12}{'max |u|':>12}")
    for lab, m in (("tuned", res.best_summary), ("start", res.start_summary)):
        lines.append(f"  {lab:<14}" + "".join(
            f"{_fmt(m.get(k)):>12}" for k in ("overshoot", "settling_time", "final_error",
                                              "itae", "max_abs_u")))
    return "\n".join(lines)


def _run_robust(args: argparse.Namespace, table: dict[str, Any], inp: dict[str, Any], space: SearchSpace,
                options: PSOOptions, seed: int | None, emit: Callable[[str], None]) -> int:
    """Robust tuning: ``[tune.scenarios]`` (a ScenarioSpread), ``[tune.robust]`` (a RobustObjective),
    ``[tune.heldout]`` (fields of the held-out spread, default seed = tuning seed + 1)."""
    # robust tuning over scenarios (and the physics study's writer) is imported when asked for
    from ..tune.physics import write_tuned
    from ..tune.robust import RobustObjective, ScenarioSpread, check_disjoint, evaluate, quantiles, robust_tune

    from dataclasses import replace


    src = f"{args.config}: [tune.scenarios]"
    spread = ScenarioSpread.from_toml(table["scenarios"], src)
    robust = table.get("robust", {}) or {}
    known = {"metric", "aggregate", "alpha", "max_overshoot", "max_hunt_pp", "max_u", "max_saturation",
             "max_settle_ratio", "penalty_weight", "t_unsettled", "ratio_unsettled", "worst_cost"}
    if not isinstance(robust, dict):
        raise ConfigError(f"[tune.robust] must be a table of {sorted(known)}", str(args.config))
    if set(robust) - known:
        raise ConfigError(f"[tune.robust]: unknown key(s) {sorted(set(robust) - known)}; accepted: {sorted(known)}",
                          str(args.config))
    try:
        objective = RobustObjective(**robust)
    except ConfigError as exc:
        raise ConfigError(f"[tune.robust]: {exc}", str(args.config)) from None
    if "t_unsettled" in robust and objective.t_unsettled < inp["t_end"]:
        raise ConfigError(f"[tune.robust]: t_unsettled = {objective.t_unsettled:g} s is below the horizon t_end = "
                          f"{inp['t_end']:g} s: a run that never settles would cost less than one that settles late",
                          str(args.config))
    held_over = table.get("heldout", {}) or {}
    if not isinstance(held_over, dict):
        raise ConfigError("[tune.heldout] must be a table", str(args.config))
    held_over = dict(held_over)
    held_over.setdefault("seed", spread.seed + 1)
    names = set(spread.to_toml_table())
    if set(held_over) - names:
        raise ConfigError(f"[tune.heldout]: unknown key(s) {sorted(set(held_over) - names)}; accepted: "
                          f"{', '.join(sorted(names))}", str(args.config))
    try:
        held = replace(spread, **held_over)
    except (TypeError, ConfigError) as exc:
        raise ConfigError(f"[tune.heldout]: {exc}", str(args.config)) from None
    plant = inp["plant"]
    tune_set, held_set = spread.draw(plant), held.draw(plant)
    try:
        check_disjoint(tune_set, held_set)
    except ValueError as exc:
        raise ConfigError(str(exc), f"{args.config}: [tune.heldout]") from None
    res = robust_tune(inp["controller"], space, tune_set, objective, t_end=inp["t_end"], dt=inp["dt"],
                      options=options, seed=seed if seed is not None else 1, precision=inp["precision"])
    res = replace(res, spread=spread)
    q = quantiles(evaluate(res.best, held_set, t_end=inp["t_end"], dt=inp["dt"], precision=inp["precision"])[0])
    emit(f"robust tune: {res.best.TYPE}, {objective.aggregate} (alpha {objective.alpha:g}) of {objective.metric} "
         f"over {spread.n} scenarios (seed {spread.seed}); cost {res.best_cost:.6g} (start {res.start_cost:.6g})"
         + (" - no particle beat the start, kept" if res.kept_start else ""))
    for name in res.space.names:
        emit(f"  {name:<16}{getattr(res.best, name.split('.')[-1], float('nan')):>14.6g}")
    emit(f"held-out: {held.n} scenarios (seed {held.seed}); p50 / p95:")
    for k in ("hunt_mean_abs_e", "hunt_pp", "overshoot", "settle_ratio", "itae", "valve_reversals"):
        emit(f"  {k:<16}{q[k]['p50']:>12.6g}{q[k]['p95']:>12.6g}")
    emit(f"  diverged        {int(q['diverged']['count'])}")
    line = _margins_line(plant, res.best)
    if line:
        emit(line)
    if args.out:
        path = write_tuned(args.out, "best", res, plant=plant)
        emit(f"wrote {path}")
    return 0


def run_cli(args: argparse.Namespace, *, emit: Callable[[str], None],
            progress: Callable[..., Any]) -> int:
    """Run ``aiactl tune``; returns the exit code."""
    table = _tune_table(args)
    inp = sim_inputs(args)
    if args.start:
        inp["controller"] = _start(args.start, inp["plant"], inp["controller"], inp["dt"], emit)
    ctrl = inp["controller"]
    space = _space(args, table, ctrl)
    ref = inp["reference"]
    options = _options(args, table)
    seed = args.pso_seed if args.pso_seed is not None else table.get("seed")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
        raise ConfigError(f"--seed must be an integer >= 0, got {seed!r}")
    if "scenarios" in table:
        return _run_robust(args, table, inp, space, options, seed, emit)
    step = (ref.r_final - ref.r_initial) if getattr(ref, "is_step", False) else 1.0
    objective = _objective(args, table, inp["t_end"], step)
    scenarios = _scenarios(args, inp["plant"], ref)
    combine: Any = args.combine or table.get("combine") or "mean"
    files: list[str] = []
    # the output folder is locked for the run, staged, and swapped in whole at the end
    with maybe_output_folder(args.out) as dest:
        res = tune(inp["plant"], ctrl, space, objective, reference=ref, t_end=inp["t_end"],
                   dt=inp["dt"], substeps=inp["substeps"], sensor=inp["sensor"],
                   scenarios=scenarios, combine=combine, options=options, seed=seed,
                   progress=progress, settle_band=inp["settle_band"],
                   diverge_limit=inp["diverge_limit"], precision=inp["precision"])
        if dest is not None:
            out = dest.path
            res.write_toml(out / "best.toml")
            res.history_csv(out / "history.csv")
            files += ["best.toml", "history.csv"]
            if not args.no_figures:
                import matplotlib.pyplot as plt

                plt.close(res.plot_convergence(out / "convergence.png"))
                plt.close(res.plot_response(out / "response.png"))
                files += ["convergence.png", "response.png"]
            payload = res.as_dict()
            payload["files"] = files + ["result.json", "run.json"]
            payload["versions"] = versions()
            (out / "result.json").write_text(dumps(payload, "text"), encoding="utf-8")
            (out / "run.json").write_text(dumps(run_info(), "text"), encoding="utf-8")
            files += ["result.json", "run.json"]
    ok = res.best_cost < objective.worst_cost
    if args.json:
        payload = res.as_dict()
        payload["out"] = args.out
        payload["files"] = files
        emit(dumps(payload, "text", newline=False))
    else:
        emit(summary_text(res))
        line = _margins_line(res.plant, res.best)
        if line:
            emit(line)
        if args.out:
            emit(f"wrote {folder_text(args.out)}" + ", ".join(files))
        if not ok:
            emit("no configuration with a finite cost was found: every particle diverged or was "
                 "rejected; narrow the bounds")
        elif res.best_cost > res.start_cost:
            emit(f"warning: the tuned configuration is worse than the starting one (cost {res.best_cost:.6g} > "
                 f"{res.start_cost:.6g}); the start lies outside the bounds or the swarm was too small: "
                 "widen the bounds or raise --particles/--iterations")
    for w in tune_warnings(res):
        sys.stderr.write(f"aiactl tune: warning: {w}\n")
    for w in run_warnings(res.best, res.best_summary, plant=res.plant):
        sys.stderr.write(f"aiactl tune: warning (tuned configuration): {w}\n")
    return 0 if ok else 1


def tune_warnings(res: Any) -> list[str]:
    """What a user must know about a tuning result before using it: unmet constraints, a start
    outside the bounds."""
    out = []
    if res.violations:
        out.append("the tuned configuration does not meet its constraints (they are penalties in the cost): "
                   + "; ".join(res.violations) + ". Widen the bounds, raise --particles/--iterations or "
                   "--penalty-weight, or relax the constraint")
    for name in res.start_outside_bounds:
        s = next(x for x in res.space.specs if x.name == name)
        out.append(f"the start value of {name} ({res.start_params[name]:g}) lies outside its bounds "
                   f"{s.low:g} .. {s.high:g}: it is simulated for comparison but is not a candidate; give a start "
                   f"inside the bounds (--{name.replace('_', '-')} or --set {name}=...)")
    return out
