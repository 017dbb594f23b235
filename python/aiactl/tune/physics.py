"""The realistic comparison: every controller tuned by the same robust PSO on the physics plant.

Each controller family of the paper (PI, PID, AIA PI, nonlinear AIA PI, the
adaptive ones with their safeguards as tuned fields) and the positioning PID
(dead-band with hold and hysteresis, valve dead-zone compensation, reference
rate limit) is tuned by :func:`~aiactl.tune.robust.robust_tune` with the same
budget on the same tuning scenarios (:data:`TUNING_SPREAD`) and evaluated on a
held-out set drawn with another seed (:data:`HELDOUT_SPREAD`).  The tuned
configurations are committed as single-run TOML files under
``experiments/physics-tuned/`` (``aiactl simulate --config`` reads them);
:func:`evaluate_cached` evaluates them, :func:`tune_all` re-tunes them
(``python tools/real_actuator_study.py --tune``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from .._toml import dumps, read_toml
from ..controllers import AIA, PI, PID, ControllerConfig, NonlinearAIA, controller_from_toml
from ..errors import ConfigError
from ..pneumatic import PneumaticPlant, pneumatic_plant
from .pso import PSOOptions
from .robust import (RobustObjective, RobustTuneResult, Scenario, ScenarioSpread, check_disjoint, evaluate,
                     quantiles, robust_tune, travel_time)

__all__ = ["FAMILIES", "LABELS", "TUNING_SPREAD", "HELDOUT_SPREAD", "OBJECTIVE", "BUDGET", "TUNE_T_END",
           "EVAL_T_END", "tune_all", "write_tuned", "load_tuned", "evaluate_cached", "StudyResult",
           "format_table", "verdicts", "compare", "study", "ablation", "STROKE_TUNING_SPREAD", "STROKE_HELDOUT_SPREAD",
           "STROKE_DESIGN_SPREAD", "STROKE_DESIGN2_SPREAD", "STROKE_LANDING_SPREAD", "STROKE_OBJECTIVE", "STROKE_FAMILIES", "STROKE_TARGETS", "tune_stroke",
           "load_tuned_stroke", "evaluate_stroke", "format_stroke_table", "stroke_target_check"]

_LIM: dict[str, Any] = dict(u_min=-100.0, u_max=100.0, antiwindup="conditional")

#: family -> (starting configuration, search space); every family gets the same budget.
FAMILIES: dict[str, tuple[ControllerConfig, list[str]]] = {
    "pi": (PI(kp=27.0, ki=3.5, **_LIM), ["kp=0:200", "ki=0:50"]),
    "pid": (PID(kp=27.0, ki=3.5, kd=0.01, d_filter_tau=0.001, **_LIM),
            ["kp=0:200", "ki=0:50", "kd=0:5", "d_filter_tau=0.0005:0.02:log"]),
    "aia": (AIA(kp=27.0, ki=3.5, eta=0.001, reading="branch", kp_min=0.0, kp_max=200.0, ki_min=0.0,
                ki_max=50.0, **_LIM),
            ["kp=0:200", "ki=0:50", "eta=1e-8:0.1:log", "kp_max=200:2000:log", "ki_max=50:500:log",
             "leakage=0:5", "adapt_deadzone=0:2"]),
    "nonlinear_aia": (NonlinearAIA(kp=27.0, ki=3.5, k_n=0.02, e_max=50.0, reading="branch", kp_min=0.0,
                                   kp_max=200.0, ki_min=0.0, ki_max=50.0, **_LIM),
                      ["kp=0:200", "ki=0:50", "k_n=1e-4:1:log", "e_max=0.1:100:log", "kp_max=200:2000:log",
                       "ki_max=50:500:log", "leakage=0:5", "adapt_deadzone=0:2"]),
    "positioning": (PID(kp=30.0, ki=0.0, kd=1.0, d_filter_tau=0.002, u_dz=10.0, band=0.1, band_exit=2.0, **_LIM),
                    ["kp=0:200", "ki=0:20", "kd=0:5", "d_filter_tau=0.0005:0.02:log", "u_dz=0:30",
                     "band=0.005:1:log", "band_exit=0.01:20:log", "r_rate=20:2000:log"]),
}

LABELS = {"pi": "PI", "pid": "PID", "aia": "AIA PI (bounded)", "nonlinear_aia": "NonL AIA PI (bounded)",
          "positioning": "positioning PID"}

#: The tuning scenarios and the held-out ones (another seed: different draws, asserted).
TUNING_SPREAD = ScenarioSpread(n=16, seed=1)
HELDOUT_SPREAD = ScenarioSpread(n=64, seed=2)
#: Cost: CVaR(0.25) of (steady mean |e| + hunting peak-to-peak, mm) with overshoot > 1 % and
#: settling > 1.2 x the travel time penalised.
OBJECTIVE = RobustObjective(metric="composite", aggregate="cvar", alpha=0.25, max_overshoot=1.0,
                            max_settle_ratio=1.2, penalty_weight=0.2)
BUDGET = PSOOptions(n_particles=16, n_iterations=20)
TUNE_T_END = 6.0   # s; the hunting window is the last 3 s
EVAL_T_END = 10.0  # s; the held-out runs
DT = 1e-3


def tune_all(families: Sequence[str] | None = None, *, seed: int = 1, options: PSOOptions = BUDGET,
             spread: ScenarioSpread = TUNING_SPREAD, plant: PneumaticPlant | None = None,
             progress: Callable[[str, int, float], Any] | None = None,
             scenarios: Sequence[Scenario] | None = None, t_end: float = TUNE_T_END,
             workers: int | None = None) -> dict[str, RobustTuneResult]:
    """Tune each family by the same robust PSO (same budget, scenarios and seed); `scenarios`
    replaces ``spread.draw(plant)`` (e.g. the same scenarios moved to an identified model);
    `workers`: threads of the C batches (default every core; same result with any number)."""
    plant = plant or pneumatic_plant()
    scen = spread.draw(plant) if scenarios is None else tuple(scenarios)
    out = {}
    for name in families or list(FAMILIES):
        base, space = FAMILIES[name]
        cb = (lambda i, b, name=name: progress(name, i, b)) if progress else None
        out[name] = robust_tune(base, space, scen, OBJECTIVE, t_end=t_end, dt=DT, options=options,
                                seed=seed, progress=cb, workers=workers)
        out[name] = _with_spread(out[name], spread)
    return out


def _with_spread(r: RobustTuneResult, spread: ScenarioSpread) -> RobustTuneResult:
    from dataclasses import replace
    return replace(r, spread=spread)


def write_tuned(directory: str | Path, name: str, result: RobustTuneResult, *, plant: Any = None,
                plant_table: Mapping[str, Any] | None = None,
                retune: str = "python tools/real_actuator_study.py --tune",
                reference: Mapping[str, Any] | None = None) -> Path:
    """A single-run TOML (``aiactl simulate --config``) with the tuned controller and a ``[tune]`` record
    (`plant`: the plant whose table to record, or `plant_table` itself; default the preset ``default``;
    `retune`: the command named in the header; `reference`: the run's reference table, default the
    step 20 -> 120 mm)."""
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    on = "the physics plant" if plant_table is None else "the model of [plant]"
    if plant_table is None:
        plant_table = plant.to_toml_table() if plant is not None else {"type": "pneumatic", "preset": "default"}
    doc = {
        "simulation": {"dt": result.dt, "t_end": EVAL_T_END},
        "plant": dict(plant_table),
        "reference": dict(reference) if reference is not None else
        {"type": "step", "initial": 20.0, "final": 120.0, "t_step": 0.0},
        "sensor": {"quantum": 0.01, "noise_std": 0.005, "seed": 1},
        "controller": result.best.to_toml_table(),
        "tune": {
            "family": name, "seed": result.seed, "particles": result.pso.options.n_particles,
            "iterations": result.pso.n_iterations, "t_end": result.t_end, "best_cost": result.best_cost,
            "start_cost": result.start_cost, "kept_start": result.kept_start,
            "params": {sp.name: [sp.low, sp.high, sp.scale] for sp in result.space.specs},
            "robust": result.objective.to_toml_table(),
            "scenarios": result.spread.to_toml_table() if result.spread else {},
        },
    }
    head = (f"# {LABELS.get(name, name)} tuned by robust PSO on {on} (aiactl.tune.physics).\n"
            f"# Cost: {result.objective.aggregate} (alpha {result.objective.alpha:g}) of {result.objective.metric}"
            f" over {result.n_scenarios} scenarios (seed {result.spread.seed if result.spread else '?'}),"
            f" {result.pso.options.n_particles} particles x {result.pso.n_iterations} iterations, PSO seed"
            f" {result.seed}.\n" + (f"# Re-tune: {retune}\n" if name in FAMILIES else ""))
    path = d / f"{name}.toml"
    tmp = path.with_suffix(".toml.tmp")
    tmp.write_text(head + dumps(doc))
    tmp.replace(path)
    return path


def load_tuned(directory: str | Path) -> dict[str, ControllerConfig]:
    """The tuned configurations of a directory written by :func:`write_tuned`, in :data:`FAMILIES` order."""
    d = Path(directory)
    out = {}
    for name in FAMILIES:
        p = d / f"{name}.toml"
        if p.is_file():
            out[name] = controller_from_toml(read_toml(p)["controller"], f"{p}: [controller]")
    if not out:
        raise ConfigError(f"no tuned controller files ({', '.join(FAMILIES)}.toml) in {d}")
    return out


@dataclass(frozen=True)
class StudyResult:
    """Held-out figures of each configuration: per-scenario arrays and their percentiles."""

    names: tuple[str, ...]
    per_run: Mapping[str, Mapping[str, np.ndarray]]
    stats: Mapping[str, Mapping[str, Mapping[str, float]]]
    scenarios: tuple[Scenario, ...]
    t_travel: np.ndarray


def evaluate_cached(configs: Mapping[str, ControllerConfig], *, spread: ScenarioSpread = HELDOUT_SPREAD,
                    plant: PneumaticPlant | None = None, t_end: float = EVAL_T_END,
                    tuning_spread: ScenarioSpread = TUNING_SPREAD) -> StudyResult:
    """Every configuration on the held-out scenarios (asserted disjoint from the tuning ones)."""
    plant = plant or pneumatic_plant()
    scen = spread.draw(plant)
    check_disjoint(scen, tuning_spread.draw(plant))
    return study(configs, scen, t_end=t_end)


def study(configs: Mapping[str, ControllerConfig], scenarios: Sequence[Scenario], *,
          t_end: float = EVAL_T_END) -> StudyResult:
    """Every configuration on the given scenarios (their travel times computed on their own plants)."""
    scen = tuple(scenarios)
    tt = travel_time(scen, dt=DT)
    names = tuple(configs)
    ms = evaluate([configs[n] for n in names], scen, t_end=t_end, dt=DT, t_travel=tt)
    per = dict(zip(names, ms))
    return StudyResult(names, per, {n: quantiles(per[n]) for n in names}, scen, tt)


_COLS = (("hunt_mean_abs_e", "steady mean |e| mm", 4), ("hunt_pp", "hunting p-p mm", 4),
         ("overshoot", "OS %", 2), ("settle_ratio", "Ts / travel", 2), ("settling_time", "Ts s", 2),
         ("itae", "ITAE", 1), ("valve_reversals", "reversals/s", 2))


def _fmt(v: float, nd: int) -> str:
    return "unsettled" if math.isinf(v) else f"{v:.{nd}f}"


def format_table(res: StudyResult, labels: Mapping[str, str] | None = None) -> str:
    """Markdown table: median / 95th percentile of each figure, and the divergence count."""
    labels = {**LABELS, **(labels or {})}
    head = "| controller | " + " | ".join(f"{t} (p50 / p95)" for _, t, _ in _COLS) + " | diverged |"
    lines = [head, "|" + "---|" * (len(_COLS) + 2)]
    for n in res.names:
        st = res.stats[n]
        cells = [f"{_fmt(st[k]['p50'], nd)} / {_fmt(st[k]['p95'], nd)}" for k, _, nd in _COLS]
        lines.append(f"| {labels.get(n, n)} | " + " | ".join(cells) + f" | {int(st['diverged']['count'])} |")
    return "\n".join(lines)


#: The set-point targets (docs/real-actuator.md §1), checked on the positioning PID.
TARGETS = {"hunt_mean_abs_e": 0.02, "hunt_pp": 0.02, "overshoot": 1.0, "settle_ratio": 1.2}


def target_check(res: StudyResult, name: str) -> list[str]:
    """One line per target: met or missed, with the p95 figure."""
    st = res.stats[name]
    out = []
    for k, lim in TARGETS.items():
        v = st[k]["p95"] if k in ("hunt_mean_abs_e", "hunt_pp") else st[k]["max"]
        what = "p95" if k in ("hunt_mean_abs_e", "hunt_pp") else "max"
        out.append(f"{k} {what} {_fmt(v, 4)} (target <= {lim:g}): {'met' if v <= lim else 'MISSED'}")
    n_div = int(st["diverged"]["count"])
    out.append(f"diverged runs {n_div} (target 0): {'met' if n_div == 0 else 'MISSED'}")
    return out


def _close(a: float, b: float, rel: float = 0.02) -> bool:
    """Equal within `rel` (relative), or both infinite."""
    if math.isinf(a) or math.isinf(b):
        return a == b
    return abs(a - b) <= rel * max(abs(a), abs(b))


def compare(res: StudyResult, a: str, b: str, key: str) -> str:
    """Is `a` better (lower) than `b` on figure `key`: "yes", "no", "tie" or "mixed", with the numbers.

    "yes": neither the median nor the 95th percentile is worse and one is better; "no": the reverse;
    "tie": both equal within 2 % (relative); "mixed": one better, one worse.
    """
    st = res.stats
    pa, pb = st[a][key]["p50"], st[b][key]["p50"]
    qa, qb = st[a][key]["p95"], st[b][key]["p95"]
    ca, cb = _close(pa, pb), _close(qa, qb)
    if ca and cb:
        word = "tie"
    elif (ca or pa < pb) and (cb or qa < qb):
        word = "yes"
    elif (ca or pa > pb) and (cb or qa > qb):
        word = "no"
    else:
        word = "mixed"
    return f"{word} (p50 {_fmt(pa, 4)} vs {_fmt(pb, 4)}, p95 {_fmt(qa, 4)} vs {_fmt(qb, 4)})"


def verdicts(res: StudyResult) -> list[str]:
    """The paper's claims in this setting, judged on the held-out medians and 95th percentiles.

    "yes": neither the median nor the 95th percentile is worse and one is better; "no": the reverse;
    "tie": both equal within 2 % (relative); "mixed": one better, one worse.
    """
    st = res.stats
    out = []

    def better(a: str, b: str, key: str) -> str:
        return compare(res, a, b, key)

    for ada in ("aia", "nonlinear_aia"):
        if ada not in st:
            continue
        for fixed in ("pi", "pid"):
            if fixed in st:
                out.append(f"{LABELS[ada]} beats {LABELS[fixed]} on steady error: "
                           f"{better(ada, fixed, 'hunt_mean_abs_e')}; on overshoot: {better(ada, fixed, 'overshoot')};"
                           f" on ITAE: {better(ada, fixed, 'itae')}")
    if "nonlinear_aia" in st and "aia" in st:
        out.append(f"NonL AIA matches or beats AIA (steady error): {better('nonlinear_aia', 'aia', 'hunt_mean_abs_e')}")
    if "positioning" in st:
        for other in ("pi", "pid", "aia", "nonlinear_aia"):
            if other in st:
                out.append(f"positioning PID beats {LABELS[other]} on steady error: "
                           f"{better('positioning', other, 'hunt_mean_abs_e')}; on hunting: "
                           f"{better('positioning', other, 'hunt_pp')}")
    return out


def ablation(config: ControllerConfig) -> dict[str, ControllerConfig]:
    """The configuration with each positioning feature switched off in turn (what each one buys)."""
    return {
        "all features": config,
        "no dead-band": config.replace(band=0.0, band_exit=0.0),
        "no hysteresis": config.replace(band_exit=0.0),
        "no dead-zone compensation": config.replace(u_dz=0.0),
        "no rate limit": config.replace(r_rate=math.inf),
        "none (plain PID)": config.replace(band=0.0, band_exit=0.0, u_dz=0.0, r_rate=math.inf),
    }


# ------------------------------------------------------------------ the whole stroke

#: The whole-stroke spreads: a third of the targets within 2-10 mm of a cap, a third of the steps
#: small (0.1-10 mm), 30 % of the runs with a load step of +-5..20 N at 6 s while holding; the rest
#: as :data:`TUNING_SPREAD`.  Tuning seed 11 (24 scenarios), held-out seed 12 (128 scenarios);
#: seed 13 is the design set (looked at while designing; neither tuned on nor judged on).
_STROKE_KINDS: dict[str, Any] = dict(small_fraction=0.35, cap_fraction=0.35, load_fraction=0.3, load_time=6.0)
STROKE_TUNING_SPREAD = ScenarioSpread(n=24, seed=11, **_STROKE_KINDS)
STROKE_HELDOUT_SPREAD = ScenarioSpread(n=128, seed=12, **_STROKE_KINDS)
STROKE_DESIGN_SPREAD = ScenarioSpread(n=32, seed=13, **_STROKE_KINDS)
#: Cost: CVaR(0.25) of steady mean |e| + hunting p-p + overshoot beyond its allowance + the error
#: left 0.5 s after a load step (mm), an end-stop contact 5 mm more; Ts beyond 1.3 x the travel time
#: (band max(2 %, 0.05 mm)) penalised.
STROKE_OBJECTIVE = RobustObjective(metric="stroke", aggregate="cvar", alpha=0.25, max_overshoot=None,
                                   max_settle_ratio=1.3, penalty_weight=0.2)
STROKE_TUNE_T_END = 8.0   # s: the load step at 6 s, its figure over 6.5-8 s
#: The usable stroke of the default cylinder (200 mm): 2 mm from each cap.
STROKE_LIMITS: dict[str, Any] = dict(r_min=2.0, r_max=198.0)
_STROKE_SPACE = ["u_dz=0:30", "band=0.005:1:log", "band_exit=0.01:20:log", "r_rate=20:2000:log",
                 "cap_zone=0:40", "cap_u=20:100", "band_retry=0:1"]
STROKE_FAMILIES: dict[str, tuple[ControllerConfig, list[str]]] = {
    "stroke_pi": (PI(kp=5.0, ki=6.5, u_dz=25.0, band=0.5, band_exit=8.0, r_rate=300.0, cap_zone=10.0,
                     cap_u=40.0, band_retry=0.2, **STROKE_LIMITS, **_LIM),
                  ["kp=0:200", "ki=0:20", *_STROKE_SPACE]),
    "stroke_pid": (PID(kp=30.0, ki=0.0, kd=1.0, d_filter_tau=0.002, u_dz=10.0, band=0.1, band_exit=2.0,
                       cap_zone=10.0, cap_u=40.0, band_retry=0.2, **STROKE_LIMITS, **_LIM),
                   ["kp=0:200", "ki=0:20", "kd=0:5", "d_filter_tau=0.0005:0.02:log", *_STROKE_SPACE]),
}
#: Gains scheduled on the position (``kp_far``, ``kd_far``) and the hold short of a cap (``cap_band``) on
#: top of the whole-stroke families, started from their tuned values (experiments/stroke-tuned/).
_SCHED_SPACE = ["kp_far=0.25:4:log", "cap_band=0:3", "u_ff=0:40"]
STROKE_FAMILIES["sched_pid"] = (
    PID(kp=15.0, ki=1.65, kd=1.87, d_filter_tau=0.00126, u_dz=0.58, band=1.0, band_exit=0.91, r_rate=230.0,
        cap_zone=26.9, cap_u=60.7, band_retry=0.33, **STROKE_LIMITS, **_LIM),
    [*STROKE_FAMILIES["stroke_pid"][1], *_SCHED_SPACE, "kd_far=0.25:4:log"])
STROKE_FAMILIES["sched_pi"] = (
    PI(kp=11.2, ki=5.08, u_dz=1.2, band=0.006, band_exit=0.011, r_rate=722.0, cap_zone=39.7, cap_u=43.8,
       band_retry=0.77, **STROKE_LIMITS, **_LIM),
    [*STROKE_FAMILIES["stroke_pi"][1], *_SCHED_SPACE])
#: The landing law (``land_zone`` and the ``land_*`` fields, step 5d of aia_controller.h): full command
#: outside land_zone, a steady slide inside it, a cut at a PWM period start where the predicted stop
#: reaches the target, a back-off before a short first approach.  The start is the prototype's setting
#: (tools/stroke_landing.py, chosen on the design draws, seeds 13 and 14); the overrun model
#: (land_tau_*, land_taux_*, land_pulse_*) is its calibration on the default plant (the C defaults).
#: The PID gains are not used by the landing law.
STROKE_FAMILIES["land"] = (
    PI(kp=1.0, ki=0.0, band_exit=1.0, land_zone=10.0, land_back=25.0, land_retry=10.0, land_stay=1.5,
       **STROKE_LIMITS, **_LIM),
    ["land_zone=4:20", "land_u_pos=55:95", "land_u_neg=50:90", "land_back=8:40", "land_retry=0:25",
     "band_exit=0.2:3", "land_tau_pos=0.004:0.012", "land_tau_neg=0.003:0.010"])
LABELS.update({"stroke_pi": "whole-stroke PI", "stroke_pid": "whole-stroke PID",
               "sched_pid": "scheduled whole-stroke PID", "sched_pi": "scheduled whole-stroke PI",
               "land": "landing law"})
#: The integrator of the whole-stroke studies: Dormand-Prince at this tolerance (set explicitly, so the
#: figures do not depend on the plant's default).
STROKE_RK_TOL = 1e-6
#: The held-out set of the scheduled families, drawn (seed 112) after they were frozen; disjoint from the
#: tuning (11), design (13) and first held-out (12) sets.
STROKE_FINAL_SPREAD = ScenarioSpread(n=128, seed=112, **_STROKE_KINDS)
#: The landing law's second design draw (tools/stroke_landing.py; looked at while designing it) and the
#: held-out set drawn after the landing family was frozen (seed 212; disjoint from 11, 12, 13, 14 and 112).
STROKE_DESIGN2_SPREAD = ScenarioSpread(n=96, seed=14, **_STROKE_KINDS)
STROKE_LANDING_SPREAD = ScenarioSpread(n=128, seed=212, **_STROKE_KINDS)


#: The recommendation (experiments/recommended/), re-chosen on :data:`STROKE_LANDING_SPREAD` (and
#: :data:`STROKE_FINAL_SPREAD`), and its
#: fixed-point variant (the PI family).
STROKE_RECOMMENDED = "land"
STROKE_RECOMMENDED_FIXED = "sched_pi"


def stroke_plant(plant: PneumaticPlant | None = None) -> PneumaticPlant:
    """`plant` (default: the default plant) integrated with ``rk_tol`` = :data:`STROKE_RK_TOL`."""
    plant = plant or pneumatic_plant()
    return PneumaticPlant(dataclasses.replace(plant.params, rk_tol=STROKE_RK_TOL), name=plant.name)


def tune_stroke(families: Sequence[str] | None = None, *, seed: int = 1, options: PSOOptions = BUDGET,
                spread: ScenarioSpread = STROKE_TUNING_SPREAD, plant: PneumaticPlant | None = None,
                progress: Callable[[str, int, float], Any] | None = None,
                t_end: float = STROKE_TUNE_T_END,
                starts: Mapping[str, ControllerConfig] | None = None) -> dict[str, RobustTuneResult]:
    """Tune the whole-stroke families (:data:`STROKE_FAMILIES`) on the whole-stroke tuning spread
    (`starts`: other starting configurations, e.g. for another plant)."""
    plant = plant or pneumatic_plant()
    scen = spread.draw(plant)
    out = {}
    for name in families or list(STROKE_FAMILIES):
        base, space = STROKE_FAMILIES[name]
        base = (starts or {}).get(name, base)
        cb = (lambda i, b, name=name: progress(name, i, b)) if progress else None
        out[name] = _with_spread(robust_tune(base, space, scen, STROKE_OBJECTIVE, t_end=t_end, dt=DT,
                                             options=options, seed=seed, progress=cb), spread)
    return out


def load_tuned_stroke(directory: str | Path) -> dict[str, ControllerConfig]:
    """The whole-stroke configurations of a directory written by :func:`write_tuned`
    (:data:`STROKE_FAMILIES` order; empty if there are none)."""
    d = Path(directory)
    return {n: controller_from_toml(read_toml(d / f"{n}.toml")["controller"], f"{d / n}.toml: [controller]")
            for n in STROKE_FAMILIES if (d / f"{n}.toml").is_file()}


def evaluate_stroke(configs: Mapping[str, ControllerConfig], *, spread: ScenarioSpread = STROKE_HELDOUT_SPREAD,
                    plant: PneumaticPlant | None = None, t_end: float = EVAL_T_END,
                    tuning_spread: ScenarioSpread = STROKE_TUNING_SPREAD) -> StudyResult:
    """Every configuration on the whole-stroke held-out scenarios (asserted disjoint from the tuning ones)."""
    return evaluate_cached(configs, spread=spread, plant=plant, t_end=t_end, tuning_spread=tuning_spread)


_STROKE_COLS = (("hunt_mean_abs_e", "steady mean \\|e\\| mm", 3), ("hunt_pp", "hunting p-p mm", 3),
                ("overshoot_excess", "overshoot beyond allowance mm", 3), ("settle_ratio_w", "Ts / travel", 2),
                ("load_err", "\\|e\\| 0.5 s after a load step mm", 3))

#: The whole-stroke targets: figure -> (statistic, limit).
STROKE_TARGETS = {"hunt_mean_abs_e": (("max", 0.2), ("p95", 0.1)), "hunt_pp": (("p95", 0.0),),
                  "overshoot_excess": (("max", 0.0),), "settle_ratio_w": (("p95", 1.3),),
                  "load_err": (("max", 0.2),)}


def format_stroke_table(res: StudyResult, labels: Mapping[str, str] | None = None) -> str:
    """Markdown table of the whole-stroke figures: p50 / p95 / max, end-stop contacts and divergences."""
    labels = {**LABELS, **(labels or {})}
    head = ("| controller | " + " | ".join(f"{t} (p50 / p95 / max)" for _, t, _ in _STROKE_COLS)
            + " | end-stop contacts | diverged |")
    lines = [head, "|" + "---|" * (len(_STROKE_COLS) + 3)]
    for n in res.names:
        st = res.stats[n]
        cells = []
        for k, _, nd in _STROKE_COLS:
            q = st.get(k)
            cells.append("—" if q is None else " / ".join(_fmt(q[s], nd) for s in ("p50", "p95", "max")))
        lines.append(f"| {labels.get(n, n)} | " + " | ".join(cells)
                     + f" | {int(st['stop_contact']['count'])} of {len(res.scenarios)} | {int(st['diverged']['count'])} |")
    return "\n".join(lines)


def stroke_target_check(res: StudyResult, name: str) -> list[str]:
    """One line per whole-stroke target: met or missed, with the figure."""
    st = res.stats[name]
    out = []
    for k, checks in STROKE_TARGETS.items():
        if k not in st:
            out.append(f"{k}: no run of this set has one")
            continue
        for stat, lim in checks:
            v = st[k][stat]
            ok = v <= lim + 1e-12
            out.append(f"{k} {stat} {_fmt(v, 4)} (target <= {lim:g}): {'met' if ok else 'MISSED'}")
    for k in ("stop_contact", "diverged"):
        n = int(st[k]["count"])
        out.append(f"{k} runs {n} (target 0): {'met' if n == 0 else 'MISSED'}")
    return out
