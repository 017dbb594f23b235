"""What the tuner's page computes, without any widget: a set-up, its run, its margins, its envelope.

Every number comes from the C core through the library: a run is
:func:`aiactl.simulate`, its metrics :meth:`aiactl.Response.metrics` (the
table ``aiactl simulate`` prints), the envelope a sweep of
:mod:`aiactl.sweep` (its spread, drawn by the sweep engine's generator, run in
one :func:`aiactl.simulate_batch` call with traces), the margins
:mod:`aiactl.analysis` (python-control) and the PSO :func:`aiactl.tune.tune`.
The page (:mod:`aiactl.tuner.app`) only shows them; the benchmark and the tests
call these functions directly.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from .._version import __version__
from ..controllers import CONTROLLER_TYPES, _FIELD_DOCS, ControllerConfig, field_choices
from ..errors import ConfigError
from ..plant_io import load_plant
from ..plants import StateSpace, TransferFunction, ipa_paper
from ..pneumatic import PneumaticPlant, pneumatic_plant
from ..pneumatic_params import C_FIELDS
from ..references import MultiStep, Step
from ..runfile import load_run_config, run_config_toml
from ..sensor import Sensor
from ..simulate import Response, simulate, simulate_batch

__all__ = ["FAMILIES", "FAMILY_LABELS", "PNEUMATIC_KNOBS", "Setup", "RunView", "Envelope", "LoopView",
           "family_of", "family_start", "field_rule", "field_doc", "fields_of", "run", "envelope",
           "loop", "setup_toml", "setup_from_file", "parse_multistep", "decimate", "METRIC_ROWS"]

#: The controller families of the page -> the configuration class behind each.  "positioning" is the
#: PID with the positioning features (reference rate limit, error band with hysteresis, valve
#: dead-zone compensation) at the starting point of ``aiactl.tune.physics``.
FAMILIES: dict[str, type] = {"pi": CONTROLLER_TYPES["pi"], "pid": CONTROLLER_TYPES["pid"],
                             "aia": CONTROLLER_TYPES["aia"], "nonlinear_aia": CONTROLLER_TYPES["nonlinear_aia"],
                             "positioning": CONTROLLER_TYPES["pid"]}
#: Names shown on the page.
FAMILY_LABELS: dict[str, str] = {"pi": "PI", "pid": "PID", "aia": "AIA PI (fixed eta)",
                                 "nonlinear_aia": "nonlinear AIA PI", "positioning": "positioning PID"}
#: Fields of the positioning features (what tells the positioning PID from a PID).
_POSITIONING = ("r_rate", "band", "band_exit", "u_dz")
#: The main parameters of the physics plant on the page: field -> (label, unit factor shown, unit).
PNEUMATIC_KNOBS: dict[str, tuple[str, float, str]] = {
    "mass": ("moving mass", 1.0, "kg"), "p_supply": ("supply pressure", 1e-6, "MPa abs"),
    "f_coulomb": ("Coulomb friction", 1.0, "N"), "f_static": ("static friction", 1.0, "N"),
    "t_pwm": ("PWM period", 1e3, "ms"), "t_open": ("valve opening delay", 1e3, "ms"),
    "t_close": ("valve closing delay", 1e3, "ms"),
}
#: Rows of the metrics table: (key of StepMetrics, label, unit).
METRIC_ROWS: tuple[tuple[str, str, str], ...] = (
    ("overshoot", "OS", "%"), ("settling_time", "Ts", "s"), ("final_error", "Ess", "y units"),
    ("iae", "IAE", ""), ("itae", "ITAE", ""), ("hunt_pp", "hunting p-p", "y units"),
    ("max_abs_u", "max |u|", "u units"),
)


def family_of(controller: ControllerConfig) -> str:
    """The page's family of a configuration (a PID with a positioning feature on is "positioning")."""
    if controller.TYPE == "pid" and any(getattr(controller, f) != getattr(type(controller)(), f)
                                        for f in _POSITIONING):
        return "positioning"
    return controller.TYPE


def family_start(family: str, plant: Any = None) -> ControllerConfig:
    """The starting configuration of a family: ``aiactl.tune.physics.FAMILIES`` (bounded output and
    gains) on the physics plant, the C core's preset of the type (the paper's loop) on a linear one."""
    if family not in FAMILIES:
        raise ConfigError(f"family must be one of {sorted(FAMILIES)}, got {family!r}")
    if isinstance(plant, PneumaticPlant) or family == "positioning":
        from ..tune.physics import FAMILIES as PHYS
        return PHYS[family][0]
    return FAMILIES[family]()


def fields_of(controller: ControllerConfig) -> list[str]:
    """Fields of the configuration the family uses (the PID-only ones only with a PID structure)."""
    out = []
    for f in fields(controller):
        if f.name in ("kd", "derivative", "d_filter_tau", "d_filter_n") and not controller.is_pid:
            continue
        out.append(f.name)
    return out


def field_doc(name: str) -> str:
    """The field's documentation (the text of ``help(PI)``), without reST markup."""
    return _FIELD_DOCS.get(name, name).replace("``", "")


def field_rule(controller: ControllerConfig, name: str) -> tuple[float, float]:
    """The range the C check accepts for a numeric field, holding the other fields: (lo, hi).

    Found by asking ``aia_ctrl_config_check`` (through the class's validation) about values
    around zero and at the infinities: a field with ``>= 0`` gives (0, inf), ``> 0`` gives
    (tiny, inf), an unrestricted one (-inf, inf).  A slider starts at lo when it is finite.
    """
    def ok(v: float) -> bool:
        try:
            controller.replace(**{name: v})
            return True
        except (ConfigError, TypeError):
            return False
    lo = -math.inf if ok(-math.inf) or ok(-1e300) else (-1.0 if ok(-1.0) else (0.0 if ok(0.0) else 5e-324))
    if lo == -1.0:
        lo = -math.inf if ok(-1e6) else -1.0
    hi = math.inf if ok(math.inf) or ok(1e300) else 1e6
    return lo, hi


@dataclass(frozen=True)
class Setup:
    """Everything one run of the page needs (what ``aiactl simulate --config`` reads back).

    Parameters
    ----------
    plant : TransferFunction, StateSpace or PneumaticPlant
        The plant.
    controller : PI | PID | AIA | NonlinearAIA
        The controller.
    reference : Step or MultiStep
        The reference.
    sensor : Sensor
        Quantisation, noise and delay of the measurement.
    t_end, dt : float
        Horizon and control period, s.
    substeps : int
        Plant sub-steps per control sample (linear plants).
    settle_band : float
        Settling band, fraction of the step.
    plant_source : str
        Where the plant came from ("ipa-paper", "pneumatic" or a file path).
    """

    plant: Any = field(default_factory=ipa_paper)
    controller: ControllerConfig = field(default_factory=lambda: CONTROLLER_TYPES["pi"]())
    reference: Any = field(default_factory=lambda: Step(final=100.0))
    sensor: Sensor = field(default_factory=Sensor)
    t_end: float = 10.0
    dt: float = 1e-3
    substeps: int = 1
    settle_band: float = 0.02
    plant_source: str = "ipa-paper"

    def replace(self, **changes: Any) -> "Setup":
        """A copy with fields replaced."""
        return dataclasses.replace(self, **changes)

    @property
    def linear(self) -> bool:
        """True for a transfer-function or state-space plant (margins and Bode are defined)."""
        return isinstance(self.plant, (TransferFunction, StateSpace))


def setup_from_file(path: str | Path) -> Setup:
    """The set-up of a single-run TOML (``aiactl simulate --config``) or of a plant TOML.

    Raises
    ------
    ConfigError
        The message ``aiactl simulate`` gives for the same file.
    """
    p = Path(path)
    from .._toml import read_toml
    doc = read_toml(p)
    if "controller" not in doc and "plant" in doc:
        plant = load_plant(p)
        return Setup(plant=plant, controller=family_start("pi", plant), sensor=_sensor_for(plant),
                     plant_source=str(p))
    cfg = load_run_config(p)
    plant = cfg.get("plant", ipa_paper())
    sim = cfg.get("simulation", {})
    ref = cfg.get("reference", Step(final=100.0))
    if not isinstance(ref, (Step, MultiStep)):
        raise ConfigError(f"the tuner takes a step or multistep reference, this file has {ref.describe()}", str(p))
    return Setup(plant=plant, controller=cfg.get("controller", family_start("pi", plant)), reference=ref,
                 sensor=cfg.get("sensor", _sensor_for(plant)), t_end=float(sim.get("t_end", 10.0)),
                 dt=float(sim.get("dt", 1e-3)), substeps=int(sim.get("substeps", getattr(plant, "default_substeps", 1))),
                 settle_band=float(sim.get("settle_band", 0.02)),
                 plant_source=str(p) if "plant" in cfg else "ipa-paper")


def _sensor_for(plant: Any) -> Sensor:
    return plant.recommended_sensor if isinstance(plant, PneumaticPlant) else Sensor()


def parse_multistep(text: str, initial: float = 0.0) -> MultiStep:
    """A multi-step from ``"t1:v1, t2:v2, ..."`` (seconds: level).

    Raises
    ------
    ConfigError
        For a malformed list (the message shows the expected form).
    """
    times, values = [], []
    for part in text.replace(";", ",").split(","):
        if not part.strip():
            continue
        a, sep, b = part.partition(":")
        try:
            if not sep:
                raise ValueError
            times.append(float(a))
            values.append(float(b))
        except ValueError:
            raise ConfigError(f"multi-step: expected 'time:value, time:value, ...' (e.g. '0:20, 3:60'), "
                              f"got {part.strip()!r}") from None
    if not times:
        raise ConfigError("multi-step: give at least one 'time:value'")
    return MultiStep(times=times, values=values, initial=initial)


def decimate(t: np.ndarray, ys: Sequence[np.ndarray], points: int = 2000) -> tuple[np.ndarray, list[np.ndarray]]:
    """At most about `points` samples per trace for the plot, keeping each bucket's min and max.

    The metrics are always computed on the full traces; this thins only what is drawn, so that a
    peak (the overshoot, a limit cycle's extremes) stays visible.
    """
    n = t.size
    if n <= points:
        return t, list(ys)
    b = int(math.ceil(n / (points / 2)))
    m = n // b
    idx = np.arange(m * b).reshape(m, b)
    out_t = np.repeat(t[idx[:, 0]], 2)
    out = []
    for y in ys:
        blk = y[: m * b].reshape(m, b)
        lo, hi = blk.argmin(axis=1), blk.argmax(axis=1)
        first = np.minimum(lo, hi)
        second = np.maximum(lo, hi)
        rows = np.arange(m)
        out.append(np.column_stack([blk[rows, first], blk[rows, second]]).ravel())
    return np.append(out_t, t[-1]), [np.append(o, y[-1]) for o, y in zip(out, ys)]


@dataclass(frozen=True, eq=False)
class RunView:
    """One run of a set-up: the response, its metrics table and the traces to draw.

    Attributes
    ----------
    response : Response
        The C core's run.
    metrics : dict
        Key of :data:`METRIC_ROWS` -> value (NaN where undefined, e.g. a multi-step's overshoot).
    reasons : dict
        Why a metric is undefined (from :func:`aiactl.metrics.step_metrics`).
    """

    response: Response
    metrics: Mapping[str, float]
    reasons: Mapping[str, str]


def run(setup: Setup) -> RunView:
    """Simulate the set-up in the C core and measure it as ``aiactl simulate`` does.

    Returns
    -------
    RunView
    """
    s = setup
    resp = simulate(s.plant, s.controller, s.reference, s.t_end, s.dt, substeps=s.substeps, sensor=s.sensor,
                    settle_band=s.settle_band, label=s.controller.TYPE)
    reasons: dict[str, str] = {}
    if s.reference.is_step:
        m = resp.metrics(settle_band=s.settle_band)
        vals = {k: float(getattr(m, k)) for k, _, _ in METRIC_ROWS}
        reasons = dict(m.reasons)
    else:  # a multi-step: the integral figures and hunting of the whole run (C summary)
        sm = resp.summary
        vals = {k: float(sm.get(k, math.nan)) for k, _, _ in METRIC_ROWS}
        vals["overshoot"] = vals["settling_time"] = math.nan
        reasons = {"overshoot": "a multi-step has no single overshoot", "settling_time": "a multi-step"}
    return RunView(resp, vals, reasons)


@dataclass(frozen=True, eq=False)
class Envelope:
    """The spread of N runs (plant parameters and steps drawn by the sweep engine).

    Attributes
    ----------
    t : ndarray
        Time, s.
    p5, p50, p95 : ndarray
        Percentiles of the output error normalised by each run's step (so runs of different sizes
        share one band): y_n = (y - r_initial) / (r_final - r_initial); 1 is the target.
    metrics : dict
        Metric -> (p5, p50, p95) over the runs (the C core's summary of each run).
    n : int
        Runs.
    n_diverged : int
        Runs that diverged.
    spec_doc : dict
        The sweep document that drew them (``aiactl sweep`` reads it as a file).
    """

    t: np.ndarray
    p5: np.ndarray
    p50: np.ndarray
    p95: np.ndarray
    metrics: Mapping[str, tuple[float, float, float]]
    n: int
    n_diverged: int
    spec_doc: Mapping[str, Any]


#: Summary fields of the envelope's percentile table.
_ENV_METRICS = ("overshoot", "settling_time", "final_error", "iae", "itae", "hunt_pp")


def sweep_doc(setup: Setup, n: int = 64, plant_spread: float = 0.2, step_spread: float = 0.3,
              seed: int = 1) -> dict[str, Any]:
    """The sweep document of the envelope: the set-up as the base, a spread of the plant and the step.

    Linear plant: ``gain`` and ``poles`` each uniform ±`plant_spread`; physics plant: ``mass``,
    ``friction`` and ``p_supply`` ±`plant_spread`.  The step size is uniform ±`step_spread` around
    the set-up's (only for a step reference).
    """
    s = setup
    if not (0 <= plant_spread < 1 and 0 <= step_spread < 1):
        raise ConfigError("the spreads are fractions in [0, 1)")
    from .._toml import loads
    from ..plants import plant_to_toml
    ctrl = s.controller.to_toml_table()
    ctrl["label"] = "tuner"
    ref = s.reference
    doc: dict[str, Any] = {
        "sweep": {"name": "tuner-envelope", "seed": int(seed), "samples": int(n), "dt": s.dt, "t_end": s.t_end,
                  "substeps": s.substeps, "settle_band": s.settle_band},
        "plant": loads(plant_to_toml(s.plant))["plant"],
        "reference": {"kind": "step", "initial": ref.r_initial, "final": ref.r_final,
                      **({"t_step": ref.t_step} if isinstance(ref, Step) else {})},
        "sensor": dataclasses.asdict(s.sensor),
        "controllers": [ctrl],
        "vary": {"plant": {}},
    }
    vp = doc["vary"]["plant"]
    if plant_spread > 0:
        names = ("mass", "friction", "p_supply") if isinstance(s.plant, PneumaticPlant) else ("gain", "poles")
        for k in names:
            vp[k] = {"dist": "uniform", "rel": plant_spread}
    size = abs(ref.r_final - ref.r_initial)
    if step_spread > 0 and size > 0 and isinstance(ref, Step):
        doc["vary"]["step"] = {"size": {"dist": "uniform", "low": size * (1 - step_spread),
                                        "high": size * (1 + step_spread)},
                               "start": {"values": [ref.r_initial]},
                               "direction": {"values": ["up" if ref.r_final >= ref.r_initial else "down"]}}
    if not vp:
        del doc["vary"]["plant"]
    if not doc["vary"]:
        doc["vary"] = {"sensor": {"noise_std": {"values": [s.sensor.noise_std]}}}
    return doc


def envelope(setup: Setup, n: int = 64, *, plant_spread: float = 0.2, step_spread: float = 0.3,
             seed: int = 1) -> Envelope:
    """The p5-p95 band and median of `n` runs over a spread of the plant and the step.

    The runs are drawn by the sweep engine (:meth:`aiactl.sweep.SweepSpec.batch`, reproducible from
    the seed) and run in one :func:`aiactl.simulate_batch` call with traces; the percentiles of the
    metrics are taken over the C core's summaries of the runs.

    Returns
    -------
    Envelope
    """
    from ..sweep import parse_spec
    doc = sweep_doc(setup, n, plant_spread, step_spread, seed)
    spec = parse_spec(doc, "<tuner envelope>")
    b = spec.batch(range(spec.n_runs))
    refs = [b._reference(j) for j in range(len(b))]
    sensors = [b._sensor(j) for j in range(len(b))]
    res = simulate_batch(b.plants, setup.controller, refs, setup.t_end, setup.dt, substeps=setup.substeps,
                         sensor=sensors, settle_band=setup.settle_band, traces=True)
    assert res.traces is not None
    y = res.traces["y"]
    r0 = np.array([r.r_initial for r in refs])[:, None]
    r1 = np.array([r.r_final for r in refs])[:, None]
    span = np.where(r1 - r0 == 0, 1.0, r1 - r0)
    yn = (y - r0) / span
    div = res.summary["diverged_at"] >= 0
    ok = ~div if (~div).any() else np.ones_like(div)
    with np.errstate(invalid="ignore"):
        p5, p50, p95 = np.nanpercentile(yn[ok], [5, 50, 95], axis=0)
    mets: dict[str, tuple[float, float, float]] = {}
    for k in _ENV_METRICS:
        v = np.asarray(res.summary[k], dtype=float)[ok]
        v = v[np.isfinite(v)]
        mets[k] = tuple(float(x) for x in np.percentile(v, [5, 50, 95])) if v.size else (math.nan,) * 3  # type: ignore[assignment]
    return Envelope(res.t, p5, p50, p95, mets, int(len(b)), int(div.sum()), doc)


@dataclass(frozen=True, eq=False)
class LoopView:
    """Margins and Bode data of the loop with the gains frozen.

    Attributes
    ----------
    margins : aiactl.analysis.Margins
    omega, mag_db, phase_deg : ndarray
        The Bode plot of L.
    gains : tuple of float
        (kp, ki, kd) frozen.
    t_freeze : float or None
        When the adaptive gains were frozen (None: the initial gains).
    """

    margins: Any
    omega: np.ndarray
    mag_db: np.ndarray
    phase_deg: np.ndarray
    gains: tuple[float, float, float]
    t_freeze: float | None


def loop(setup: Setup, response: Response | None = None, t_freeze: float | None = None) -> LoopView:
    """Margins and Bode data of the sampled loop (python-control, :mod:`aiactl.analysis`).

    Fixed gains: the controller's.  Adaptive gains: those of `response` at `t_freeze` (the initial
    ones without it).

    Raises
    ------
    ConfigError
        For a nonlinear (physics) plant.
    """
    if not setup.linear:
        raise ConfigError("margins and Bode need a linear plant (a transfer function or state space); "
                          "the physics plant is nonlinear")
    from .. import analysis
    c = setup.controller
    kp, ki = float(c.kp), float(c.ki)
    kd = float(getattr(c, "kd", 0.0))
    if response is not None and t_freeze is not None and c.TYPE in ("aia", "nonlinear_aia"):
        k = min(int(np.searchsorted(response.t, t_freeze - 1e-9)), response.t.size - 1)
        kp, ki, kd = float(response.kp[k]), float(response.ki[k]), float(response.kd[k])
    else:
        t_freeze = None
    cls = CONTROLLER_TYPES["pid"] if c.is_pid else CONTROLLER_TYPES["pi"]
    kw: dict[str, Any] = {"kp": kp, "ki": ki}
    if c.is_pid:
        kw.update(kd=kd, d_filter_tau=getattr(c, "d_filter_tau"), d_filter_n=getattr(c, "d_filter_n"))
    frozen = cls(**kw)
    m = analysis.margins(setup.plant, frozen, dt=setup.dt)
    w, mag, ph = analysis.bode_data(setup.plant, frozen, dt=setup.dt)
    with np.errstate(divide="ignore"):
        db = 20 * np.log10(mag)
    return LoopView(m, w, db, ph, (kp, ki, kd if c.is_pid else 0.0), t_freeze)


def setup_toml(setup: Setup) -> str:
    """The set-up as the single-run TOML ``aiactl simulate --config`` reads."""
    s = setup
    return run_config_toml(s.controller, s.plant, s.reference, s.sensor,
                           {"dt": s.dt, "t_end": s.t_end, "substeps": s.substeps, "settle_band": s.settle_band},
                           header=f"aiactl {__version__} tuner: re-run with `aiactl simulate --config FILE`")


def plant_for(source: str, knobs: Mapping[str, float] | None = None, base: Any = None) -> Any:
    """The plant of a source: "ipa-paper", "pneumatic" (with the knobs' values, SI) or a file path.

    Raises
    ------
    ConfigError
        The message ``aiactl simulate --plant FILE`` gives.
    """
    if source == "pneumatic":
        p = base if isinstance(base, PneumaticPlant) else pneumatic_plant()
        if knobs:
            vals = {k: float(v) for k, v in knobs.items() if k in C_FIELDS}
            if "f_coulomb" in vals and "f_static" in vals and vals["f_static"] < vals["f_coulomb"]:
                raise ConfigError(f"f_static = {vals['f_static']:g} N must be >= f_coulomb = {vals['f_coulomb']:g} N "
                                  "(the C check of aia_pneu_params)")
            p = dataclasses.replace(p, params=p.params.replace(**vals))
        return p
    return load_plant(source)


def with_valve_limits(controller: ControllerConfig, plant: Any) -> ControllerConfig:
    """The controller with the valve's ±100 % limits when it has none and the plant is the physics one."""
    if isinstance(plant, PneumaticPlant) and not (math.isfinite(controller.u_min) or math.isfinite(controller.u_max)):
        return controller.replace(u_min=-100.0, u_max=100.0)
    return controller


def choices(name: str) -> tuple[str, ...]:
    """The accepted strings of an enumerated field (the C enums)."""
    return field_choices(name)
