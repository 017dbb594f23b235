"""Robust tuning over a spread of scenarios (positioning on the pneumatic plant).

A *scenario* is one closed-loop run: a plant (the pneumatic model with its load
mass, supply pressure and friction scaled), a step from rest somewhere in the
stroke, and a sensor (encoder quantum, noise with its own seed).
:class:`ScenarioSpread` draws a reproducible set of them from a seed;
:func:`positioning_metrics` measures each run (settling, overshoot and the
hunting figures over the last part of the run); :class:`RobustObjective` turns
the figures into one cost per run (a metric plus penalties) and aggregates the
costs over the scenarios (mean, worst case or CVaR); :func:`robust_tune` runs
the PSO on that cost and :func:`evaluate` reports a configuration on another
(held-out) set.

The figures are the C summary's (``aia_sim.h``, "Positioning figures"; :class:`aiactl.Positioning`),
computed while the runs are stepped, without traces:

- ``hunt_mean_abs_e``: mean of ``|r - y|`` over the last ``ess_window`` seconds before the load step
  (before the end of the run without one), true position;
- ``hunt_pp``: peak-to-peak of ``r - y`` over the same window (the one definition of hunting);
- ``valve_reversals``: sign changes per second between successive commands that
  open a valve (``|u| >= u_open``, the valves' dead zone), over the whole run;
- ``settle_ratio``: settling time / ``travel_time`` of the scenario, the first
  arrival of the full-command open loop (``u = +-u_limit``) from the same rest.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ..controllers import PI, ControllerConfig
from ..errors import ConfigError
from ..pneumatic import PneumaticPlant
from ..references import Step
from ..simulate import POSITIONING_FIELDS, Positioning, Sensor, simulate_batch
from ..simulate import _check_workers as _workers
from .pso import PSOOptions, PSOResult, pso_minimize
from .space import SearchSpace

__all__ = [
    "Scenario",
    "ScenarioSpread",
    "POSITIONING_KEYS",
    "positioning_metrics",
    "positioning_of",
    "run_scenarios",
    "travel_time",
    "RobustObjective",
    "RobustTuneResult",
    "robust_tune",
    "evaluate",
    "quantiles",
    "check_disjoint",
]

#: Per-run figures of :func:`positioning_metrics`.
POSITIONING_KEYS = ("hunt_mean_abs_e", "hunt_pp", "valve_reversals", "overshoot", "settling_time",
                    "settle_ratio", "itae", "max_abs_u", "time_saturated", "final_error",
                    "overshoot_mm", "overshoot_excess", "settling_time_w", "settle_ratio_w", "stop_contact",
                    "load_err", "load_recovery", "diverged")

#: The whole-stroke allowances: overshoot max(1 % of the step, 0.05 mm); settling band max(2 % of the
#: step, 0.05 mm); after a load step, back within 0.2 mm 0.5 s after it.
OS_FRACTION, OS_FLOOR = 0.01, 0.05
#: Figures defined only for the runs with a load step (NaN in the others).
LOAD_KEYS = ("load_err", "load_recovery")
BAND_FRACTION, BAND_FLOOR = 0.02, 0.05
LOAD_TOL, LOAD_RECOVER = 0.2, 0.5
#: An end-stop contact: the true position within this of 0 or of the stroke, mm.
STOP_EPS = 1e-6
#: ``|u|`` from which a command opens a valve (the valves' dead zone, %), for ``valve_reversals``.
U_OPEN = 20.0


@dataclass(frozen=True)
class Scenario:
    """One run of a spread: plant, step from rest, sensor, and the drawn factors.

    Parameters
    ----------
    plant : aiactl.pneumatic.PneumaticPlant
        The plant with the scenario's load mass, supply pressure and friction.
    reference : aiactl.Step
        The step, from rest at ``reference.initial`` (mm).
    sensor : aiactl.Sensor
        Encoder quantum and noise, with the scenario's own noise seed.
    factors : Mapping[str, float]
        The drawn relative factors (``mass``, ``supply``, ``friction``).
    load_step : float
        Load-force step while holding, N (0: none).
    load_time : float
        When the load step comes, s (``inf``: never).

    Examples
    --------
    >>> from aiactl import PI, pneumatic, tune
    >>> scenarios = tune.robust.ScenarioSpread(n=2, seed=3, step_max=50.0).draw(pneumatic.PneumaticPlant())
    >>> s = scenarios[0]
    >>> round(s.step, 3), sorted(s.factors)
    (13.426, ['friction', 'mass', 'supply'])
    """

    plant: Any
    reference: Step
    sensor: Sensor
    factors: Mapping[str, float] = field(default_factory=dict)
    load_step: float = 0.0
    load_time: float = math.inf

    @property
    def has_load_step(self) -> bool:
        """True if the plant has a load step while holding (``load_step`` N at ``load_time`` s)."""
        return self.load_step != 0.0

    @property
    def step(self) -> float:
        """Signed step size r_final - r_initial."""
        return self.reference.final - self.reference.initial


#: The accepted range of each key of ``[tune.scenarios]`` / ``[tune.heldout]`` (inclusive; the relative
#: spreads mass, supply and friction must also be < 1, step_min <= step_max).
SCENARIO_RANGES: dict[str, tuple[float, float]] = {
    "n": (1, 100_000), "seed": (0, 2**63 - 1), "step_min": (0.0, 1e4), "step_max": (0.0, 1e4),
    "margin": (0.0, 1e4), "mass": (0.0, 1.0), "supply": (0.0, 1.0), "friction": (0.0, 1.0),
    "gain": (0.0, 1.0), "time_constants": (0.0, 1.0), "delay": (0.0, 1.0),
    "quantum": (0.0, 100.0), "noise_std": (0.0, 100.0),
}


#: spreads of a linear plant's gain, time constants and dead time, and their default
_LINEAR_SPREADS = ("gain", "time_constants", "delay")
_LINEAR_DEFAULT = 0.3


@dataclass(frozen=True, kw_only=True)
class ScenarioSpread:
    """A reproducible spread of positioning scenarios (the ``[tune.scenarios]`` table).

    Parameters
    ----------
    n : int
        Number of scenarios.
    seed : int
        Seed of the draw (steps, start positions, factors, noise seeds).
    step_min, step_max : float
        Step sizes, uniform in [step_min, step_max] (plant output units, mm).
    directions : {"both", "up", "down"}
        Step directions (``both``: each direction with probability 1/2).
    margin : float
        Start and target stay at least this far from the end stops (mm).
    mass, supply, friction : float
        Relative spreads of the pneumatic plant: load mass x U(1 - mass, 1 + mass); supply (and chamber-1)
        gauge pressure x U(1 - supply, 1 + supply); static, Coulomb and viscous
        friction x U(1 - friction, 1 + friction), one factor for the three.
    gain, time_constants, delay : float
        Relative spreads of a linear (TF/SS) plant: its gain x U(1 - gain, 1 + gain); every time
        constant x U(1 - time_constants, 1 + time_constants), one factor (G(s) -> G(f s): poles and
        zeros / f); its dead time x U(1 - delay, 1 + delay).  A linear plant's scenario steps from rest
        at 0 (the stroke and margin are the pneumatic plant's).
    quantum, noise_std : float
        Encoder quantum and sensor noise (each scenario has its own noise seed).
    small_fraction : float
        Probability that a scenario is a small step, uniform in [small_min, small_max] mm
        (otherwise [step_min, step_max]).
    small_min, small_max : float
        Small step sizes, mm.
    cap_fraction : float
        Probability that the target lies within [cap_min, cap_max] mm of an end of the stroke
        (either end with probability 1/2); the step then approaches that end (a small step
        may also leave it).  Otherwise start and target stay ``margin`` from the stops.
    cap_min, cap_max : float
        Distance of a near-cap target from the cap, mm.
    load_fraction : float
        Probability that the scenario has a load step while holding: ``f_step`` of
        ±U(load_min, load_max) N (either sign) at ``load_time`` s.
    load_min, load_max, load_time : float
        The load step's size (N) and time (s).

    Raises
    ------
    aiactl.ConfigError
        A value out of range (naming the field).

    Notes
    -----
    The scenario kinds are drawn from a second generator (seeded by ``[seed, 21]``), so a
    spread with the three fractions at 0 draws the same scenarios as before they existed.

    Examples
    --------
    >>> from aiactl import PI, pneumatic, tune
    >>> scenarios = tune.robust.ScenarioSpread(n=2, seed=3, step_max=50.0).draw(pneumatic.PneumaticPlant())
    >>> len(scenarios), scenarios[0].sensor.quantum
    (2, 0.01)
    >>> tune.robust.ScenarioSpread.from_toml({"n": 4, "seed": 2}).to_toml_table()["n"]
    4
    """

    n: int = 16
    seed: int = 1
    step_min: float = 10.0
    step_max: float = 150.0
    directions: str = "both"
    margin: float = 5.0
    mass: float = 0.3
    supply: float = 0.1
    friction: float = 0.3
    gain: float = 0.3
    time_constants: float = 0.3
    delay: float = 0.3
    quantum: float = 0.01
    noise_std: float = 0.005
    small_fraction: float = 0.0
    small_min: float = 0.1
    small_max: float = 10.0
    cap_fraction: float = 0.0
    cap_min: float = 2.0
    cap_max: float = 10.0
    load_fraction: float = 0.0
    load_min: float = 5.0
    load_max: float = 20.0
    load_time: float = 6.0

    def __post_init__(self) -> None:
        for name in ("n", "seed"):
            v = getattr(self, name)
            lo, hi = SCENARIO_RANGES[name]
            if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
                raise ConfigError(f"scenarios {name} must be an integer in [{lo:g}, {hi:g}], got {v!r}")
        for name in ("step_min", "step_max", "margin", "mass", "supply", "friction", "gain",
                     "time_constants", "delay", "quantum", "noise_std"):
            v = getattr(self, name)
            lo, hi = SCENARIO_RANGES[name]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not lo <= v <= hi:
                raise ConfigError(f"scenarios {name} must be a finite number in [{lo:g}, {hi:g}], got {v!r}")
            object.__setattr__(self, name, float(v))
        if not 0 < self.step_min <= self.step_max:
            raise ConfigError(f"scenarios need 0 < step_min <= step_max, got {self.step_min:g}, {self.step_max:g}")
        if self.directions not in ("both", "up", "down"):
            raise ConfigError(f"scenarios directions must be 'both', 'up' or 'down', got {self.directions!r}")
        for name in ("mass", "supply", "friction", "gain", "time_constants", "delay"):
            if getattr(self, name) >= 1:
                raise ConfigError(f"scenarios {name} is a relative spread and must be < 1, got {getattr(self, name):g}")
        for name in ("small_fraction", "small_min", "small_max", "cap_fraction", "cap_min", "cap_max",
                     "load_fraction", "load_min", "load_max", "load_time"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise ConfigError(f"scenarios {name} must be a finite number >= 0, got {v!r}")
            object.__setattr__(self, name, float(v))
        for name in ("small_fraction", "cap_fraction", "load_fraction"):
            if getattr(self, name) > 1:
                raise ConfigError(f"scenarios {name} is a probability and must be <= 1, got {getattr(self, name):g}")
        pairs: tuple[tuple[str, str], ...] = (("small_min", "small_max"), ("cap_min", "cap_max"),
                                               ("load_min", "load_max"))
        for key_lo, key_hi in pairs:
            if getattr(self, key_lo) > getattr(self, key_hi):
                raise ConfigError(f"scenarios need {key_lo} <= {key_hi}, got {getattr(self, key_lo):g}, "
                                  f"{getattr(self, key_hi):g}")
        if self.small_fraction > 0 and self.small_min <= 0:
            raise ConfigError(f"scenarios small_min must be > 0, got {self.small_min:g}")

    @classmethod
    def from_toml(cls, table: Mapping[str, Any], source: str = "[tune.scenarios]") -> "ScenarioSpread":
        """Build from a TOML table with the field names as keys (unknown keys are errors).

        Parameters
        ----------
        table : Mapping[str, object]
            The ``[tune.scenarios]`` table.
        source : str
            Where the table came from (for messages).

        Returns
        -------
        ScenarioSpread

        Raises
        ------
        aiactl.ConfigError
            An unknown key or a bad value, naming `source`.
        """
        names = {f.name for f in dataclasses.fields(cls)}
        extra = set(table) - names
        if extra:
            raise ConfigError(f"unknown key(s) {sorted(extra)}; accepted: {', '.join(sorted(names))}", source)
        try:
            return cls(**dict(table))
        except ConfigError as exc:
            raise ConfigError(str(exc), source) from None

    def to_toml_table(self) -> dict[str, Any]:
        """The ``[tune.scenarios]`` table (the linear-plant spreads only where they differ from their defaults,
        so that a pneumatic spread's table is what it was before they existed)."""
        t = dataclasses.asdict(self)
        for name in _LINEAR_SPREADS:
            if t[name] == _LINEAR_DEFAULT:
                del t[name]
        for kind, keys in (("small_fraction", ("small_min", "small_max")), ("cap_fraction", ("cap_min", "cap_max")),
                           ("load_fraction", ("load_min", "load_max", "load_time"))):
            if t[kind] == 0:  # the small-step, near-cap and load-step keys only when used
                for key in (kind, *keys):
                    del t[key]
        return t

    def _draw_linear(self, plant: Any) -> tuple[Scenario, ...]:
        """The scenarios on a TF/SS plant: gain, time constants and dead time scaled."""
        from ..plants import TransferFunction, StateSpace
        rng = np.random.default_rng(self.seed)
        out = []
        for _ in range(self.n):
            size = float(rng.uniform(self.step_min, self.step_max))
            up = {"both": bool(rng.random() < 0.5), "up": True, "down": False}[self.directions]
            fk, ft, fd = (float(rng.uniform(1 - s, 1 + s)) for s in (self.gain, self.time_constants, self.delay))
            noise_seed = int(rng.integers(0, 2**63))
            if isinstance(plant, TransferFunction):
                def scaled(c: tuple[float, ...]) -> tuple[float, ...]:
                    n = len(c) - 1
                    return tuple(v * ft ** (n - i) for i, v in enumerate(c))
                p: Any = TransferFunction(tuple(fk * v for v in scaled(plant.num)), scaled(plant.den), plant.name,
                                          plant.input_unit, plant.output_unit, delay=plant.delay * fd)
            else:
                A, B, C, D = plant.matrices()
                p = StateSpace(A / ft, B / ft, C * fk, D * fk, plant.name, plant.input_unit, plant.output_unit,
                               delay=plant.delay * fd)
            out.append(Scenario(p, Step(initial=0.0, final=size if up else -size),
                                Sensor(quantum=self.quantum, noise_std=self.noise_std, seed=noise_seed),
                                {"gain": fk, "time_constants": ft, "delay": fd}))
        return tuple(out)

    def draw(self, plant: Any) -> tuple[Scenario, ...]:
        """The scenarios on a plant, in a fixed order (the same for the same spread).

        Parameters
        ----------
        plant : aiactl.pneumatic.PneumaticPlant, TransferFunction or StateSpace
            The nominal plant; each scenario scales the pneumatic plant's load mass, gauge pressures
            and friction, or a linear plant's gain, time constants and dead time.

        Returns
        -------
        tuple of Scenario

        Raises
        ------
        aiactl.ConfigError
            `plant` is not the pneumatic plant, or ``step_max`` does not fit its stroke.
        """
        from ..plants import StateSpace, TransferFunction
        if isinstance(plant, (TransferFunction, StateSpace)):
            return self._draw_linear(plant)
        if not isinstance(plant, PneumaticPlant):
            raise ConfigError("scenario spreads need the pneumatic plant or a linear plant (type = 'pneumatic', "
                              "'tf' or 'ss')")
        base = plant.params
        stroke = base.stroke * 1e3
        if self.step_max > stroke - 2 * self.margin:
            raise ConfigError(f"step_max {self.step_max:g} mm does not fit the stroke {stroke:g} mm "
                              f"with margins of {self.margin:g} mm")
        rng = np.random.default_rng(self.seed)
        kinds = np.random.default_rng([self.seed, 21])
        out = []
        for _ in range(self.n):
            size = float(rng.uniform(self.step_min, self.step_max))
            up = {"both": bool(rng.random() < 0.5), "up": True, "down": False}[self.directions]
            lo, hi = self.margin, stroke - self.margin
            x0 = float(rng.uniform(lo, hi - size) if up else rng.uniform(lo + size, hi))
            fm, fp, ff = (float(rng.uniform(1 - s, 1 + s)) for s in (self.mass, self.supply, self.friction))
            noise_seed = int(rng.integers(0, 2**63))
            x1 = x0 + size if up else x0 - size
            f_step = 0.0
            if self.small_fraction > 0 or self.cap_fraction > 0 or self.load_fraction > 0:
                small = bool(kinds.random() < self.small_fraction)
                cap = bool(kinds.random() < self.cap_fraction)
                load = bool(kinds.random() < self.load_fraction)
                size = float(kinds.uniform(self.small_min, self.small_max)) if small else size
                if cap:
                    low_end = bool(kinds.random() < 0.5)
                    d = float(kinds.uniform(self.cap_min, self.cap_max))
                    x1 = d if low_end else stroke - d
                    # towards the cap, or (a small step that fits) away from it
                    away = small and bool(kinds.random() < 0.5) and d - size >= self.cap_min
                    toward = 1.0 if low_end else -1.0
                    x0 = x1 + toward * size * (-1.0 if away else 1.0)
                elif small:
                    up = bool(kinds.random() < 0.5) if self.directions == "both" else up
                    x0 = float(kinds.uniform(lo, hi - size) if up else kinds.uniform(lo + size, hi))
                    x1 = x0 + size if up else x0 - size
                if load:
                    f_step = float(kinds.uniform(self.load_min, self.load_max)) * (1.0 if kinds.random() < 0.5 else -1.0)
            pa = base.p_atm
            params = dataclasses.replace(
                base, mass=base.mass * fm,
                p_supply=(base.p_supply - pa) * fp + pa, p_chamber1=(base.p_chamber1 - pa) * fp + pa,
                f_static=base.f_static * ff, f_coulomb=base.f_coulomb * ff, c_viscous=base.c_viscous * ff,
                **({"f_step": f_step, "t_step": self.load_time} if f_step else {}))
            out.append(Scenario(PneumaticPlant(params, name=plant.name), Step(initial=x0, final=x1),
                                Sensor(quantum=self.quantum, noise_std=self.noise_std, seed=noise_seed),
                                {"mass": fm, "supply": fp, "friction": ff}, f_step,
                                self.load_time if f_step else math.inf))
        return tuple(out)


#: Two scenarios are the same draw when their noise seeds are equal, or when every spread factor agrees
#: within this relative tolerance and both ends of the step within ``STEP_TOL`` mm.
FACTOR_TOL = 1e-3
STEP_TOL = 0.5


def _same_draw(s: Scenario, t: Scenario) -> bool:
    if set(s.factors) != set(t.factors):
        return False
    close = all(abs(s.factors[k] - t.factors[k]) <= FACTOR_TOL * max(abs(s.factors[k]), abs(t.factors[k]), 1e-300)
                for k in s.factors)
    return close and abs(s.reference.initial - t.reference.initial) <= STEP_TOL and \
        abs(s.reference.final - t.reference.final) <= STEP_TOL


def check_disjoint(a: Sequence[Scenario], b: Sequence[Scenario]) -> None:
    """Raise ``ValueError`` if a scenario of `b` repeats a draw of `a`.

    Compares the drawn scenarios, not the tables that drew them: a scenario repeats another when
    they share the sensor's noise seed (with noise), or when every spread factor agrees within
    ``FACTOR_TOL`` (relative) and both ends of the step within ``STEP_TOL`` mm (the same
    seed with step_min changed in the sixth digit draws the same factors and seeds).

    Parameters
    ----------
    a, b : sequence of Scenario
        The tuning set and the held-out set.

    Raises
    ------
    ValueError
        Saying how many held-out scenarios repeat tuning ones.

    Examples
    --------
    >>> from aiactl import PI, pneumatic, tune
    >>> scenarios = tune.robust.ScenarioSpread(n=2, seed=3, step_max=50.0).draw(pneumatic.PneumaticPlant())
    >>> held_out = tune.robust.ScenarioSpread(n=2, seed=4, step_max=50.0).draw(pneumatic.PneumaticPlant())
    >>> check_disjoint(scenarios, held_out)     # no output: the sets are disjoint
    >>> nearly = tune.robust.ScenarioSpread(n=2, seed=3, step_min=10.000001, step_max=50.0)
    >>> check_disjoint(scenarios, nearly.draw(pneumatic.PneumaticPlant()))
    Traceback (most recent call last):
    ...
    ValueError: 2 of 2 held-out scenario(s) repeat tuning scenarios (the same noise seed, or spread factors within 0.1 % and steps within 0.5 mm); draw the held-out set with another seed
    """
    seeds = {s.sensor.seed for s in a if s.sensor.noise_std > 0}
    common = 0
    for t in b:
        if (t.sensor.noise_std > 0 and t.sensor.seed in seeds) or any(_same_draw(s, t) for s in a):
            common += 1
    if common:
        raise ValueError(f"{common} of {len(b)} held-out scenario(s) repeat tuning scenarios (the same noise seed, "
                         f"or spread factors within {FACTOR_TOL * 100:g} % and steps within {STEP_TOL:g} mm); draw the "
                         "held-out set with another seed")


def positioning_of(scenario: Scenario, ess_window: float = 3.0, u_open: float = U_OPEN) -> Positioning:
    """The C summary's positioning options of a scenario's run (:class:`aiactl.Positioning`):
    the window, its load step, the allowances of ``POSITIONING_KEYS`` and its plant's end stops
    (none on a linear plant).

    Parameters
    ----------
    scenario : Scenario
        The run: its plant (end stops from ``params.stroke`` when it has one) and load step.
    ess_window : float
        Length of the hunting window, s.
    u_open : float
        Command, %, beyond which a valve counts as open (valve reversals).

    Returns
    -------
    aiactl.Positioning
        The options of ``opts.pos``.

    Examples
    --------
    >>> from aiactl import pneumatic, tune
    >>> s = tune.robust.ScenarioSpread(n=1, seed=3, step_max=50.0).draw(pneumatic.PneumaticPlant())[0]
    >>> pos = tune.robust.positioning_of(s)
    >>> pos.window, pos.stop_lo < pos.stop_hi
    (3.0, True)
    """
    stroke = getattr(getattr(scenario.plant, "params", None), "stroke", math.inf) * 1e3
    return Positioning(window=ess_window, load_time=scenario.load_time, settle_floor=BAND_FLOOR,
                       os_fraction=OS_FRACTION, os_floor=OS_FLOOR, u_open=u_open,
                       stop_lo=STOP_EPS if math.isfinite(stroke) else -math.inf, stop_hi=stroke - STOP_EPS,
                       load_tol=LOAD_TOL, load_settle=LOAD_RECOVER)


def run_scenarios(configs: Sequence[ControllerConfig], scenarios: Sequence[Scenario], t_end: float, dt: float,
                  precision: str = "double", chunk: int | None = None, workers: int | None = None, *,
                  traces: bool = True, ess_window: float = 3.0, u_open: float = U_OPEN
                  ) -> tuple[dict[str, np.ndarray], np.ndarray | None, np.ndarray | None, np.ndarray]:
    """Every configuration on every scenario (configuration-major), batched through the C core, with
    the C summary's positioning figures.

    Parameters
    ----------
    configs : sequence of controller configurations
    scenarios : sequence of Scenario
    t_end, dt : float
        Horizon and control period, s.
    precision : {"double", "float"}
        C core build.
    chunk : int, optional
        Runs per batch (default: all of them at once without traces, 96 with).
    workers : int, optional
        Threads of each batch (:func:`~aiactl.simulate_batch`'s, default every core): the same
        bits with any number.
    traces : bool
        Return the position and command traces (the summary does not need them).
    ess_window, u_open : float
        The hunting window (s) and the valves' dead zone (%) of the positioning figures.

    Returns
    -------
    summary : dict
        The C summary of every run (arrays, run-major), with the positioning figures.
    y, u : ndarray, shape (n_runs, n_steps), or None
        Position and command traces (None without `traces`).
    t : ndarray
        Sample times, s.

    Examples
    --------
    >>> from aiactl import PI, pneumatic
    >>> from aiactl.tune.robust import ScenarioSpread, run_scenarios
    >>> sc = ScenarioSpread(n=1, seed=3, step_max=20.0).draw(pneumatic.PneumaticPlant())
    >>> summary, y, u, t = run_scenarios([PI(kp=2.0, ki=0.5, u_min=-100, u_max=100)], sc, 0.2, 1e-3)
    >>> y.shape, t.size, int(summary["n_stop"][0])
    ((1, 201), 201, 0)
    """
    runs = [(c, s) for c in configs for s in scenarios]
    pos = [positioning_of(s, ess_window, u_open) for s in scenarios]
    step = chunk or (96 if traces else max(1, len(runs)))
    summ: dict[str, list[np.ndarray]] = {}
    ys, us = [], []
    t = np.empty(0)
    for i in range(0, len(runs), step):
        part = runs[i:i + step]
        res = simulate_batch([s.plant for _, s in part], [c for c, _ in part], [s.reference for _, s in part],
                             t_end, dt, sensor=[s.sensor for _, s in part], traces=traces,
                             diverge_limit=1e4, precision=precision, workers=workers,
                             positioning=[pos[(i + j) % len(scenarios)] for j in range(len(part))])
        for k, v in res.summary.items():
            summ.setdefault(k, []).append(np.asarray(v))
        if traces:
            ys.append(res.traces["y"])  # type: ignore[index]
            us.append(res.traces["u"])  # type: ignore[index]
        t = res.t
    out = {k: np.concatenate(v) for k, v in summ.items()}
    if not traces:
        return out, None, None, t
    return out, np.concatenate(ys), np.concatenate(us), t


def travel_time(scenarios: Sequence[Scenario], *, dt: float = 1e-3, u_limit: float = 100.0,
                t_max: float = 10.0, precision: str = "double") -> np.ndarray:
    """Valve-limited travel time of each scenario (s): first arrival at the target of the full-command
    open loop, u = ±u_limit, from the same rest (NaN if not reached within t_max).

    Parameters
    ----------
    scenarios : sequence of Scenario
        The scenarios.
    dt : float
        Control period, s.
    u_limit : float
        The full command (valve duty, %).
    t_max : float
        Longest run, s.
    precision : {"double", "float"}
        Build of the C core.

    Returns
    -------
    numpy.ndarray
        One time per scenario, s.

    Examples
    --------
    >>> from aiactl import PI, pneumatic, tune
    >>> scenarios = tune.robust.ScenarioSpread(n=2, seed=3, step_max=50.0).draw(pneumatic.PneumaticPlant())
    >>> from aiactl.tune.robust import travel_time
    >>> travel_time(scenarios, t_max=2.0).round(3)
    array([0.285, 0.188])
    """
    bang = PI(kp=1e9, ki=0.0, u_min=-u_limit, u_max=u_limit)
    # the C summary's first arrival (t_arrive); no load step in this open loop
    plain = [dataclasses.replace(s, load_step=0.0, load_time=math.inf) for s in scenarios]
    summary, _, _, _ = run_scenarios([bang], plain, t_max, dt, precision, traces=False, ess_window=t_max)
    return np.asarray(summary["t_arrive"], dtype=float)


def positioning_metrics(summary: Mapping[str, np.ndarray], t: np.ndarray, scenarios: Sequence[Scenario],
                        t_travel: np.ndarray) -> dict[str, np.ndarray]:
    """The figures of :data:`POSITIONING_KEYS` from the C summary of runs laid out configuration-major
    over `scenarios` (:func:`run_scenarios`: the positioning figures of ``aia_sim.h``).

    Parameters
    ----------
    summary : Mapping[str, numpy.ndarray]
        The C summary of the runs with the positioning figures (``BatchResult.summary`` of a batch
        with ``positioning``; :func:`run_scenarios`), one value per run.
    t : numpy.ndarray
        The time grid, s.
    scenarios : sequence of Scenario
        The scenarios; run i is scenario ``i % len(scenarios)``.
    t_travel : numpy.ndarray
        :func:`travel_time` of each scenario, s.

    Returns
    -------
    dict of str to numpy.ndarray
        One array per key of :data:`POSITIONING_KEYS`, one value per run.

    Examples
    --------
    :func:`evaluate` runs the scenarios and calls this; the same figures directly:

    >>> from aiactl import PI, pneumatic, tune
    >>> from aiactl.tune.robust import positioning_metrics, run_scenarios, travel_time
    >>> scenarios = tune.robust.ScenarioSpread(n=2, seed=3, step_max=50.0).draw(pneumatic.PneumaticPlant())
    >>> summary, _, _, t = run_scenarios([PI(kp=2.0, ki=0.5, u_min=-100, u_max=100)], scenarios, 2.0, 1e-3,
    ...                                  traces=False, ess_window=0.5)
    >>> m = positioning_metrics(summary, t, scenarios, travel_time(scenarios, t_max=2.0))
    >>> m["hunt_pp"].round(3)
    array([0.   , 1.219])
    """
    missing = [k for k in POSITIONING_FIELDS if k not in summary]
    if missing:
        raise ConfigError(f"the summary has no positioning figures ({', '.join(missing)}): run the batch with "
                          "positioning (aiactl.tune.robust.run_scenarios)")
    n_runs = len(np.asarray(summary["diverged_at"]))
    reps = n_runs // len(scenarios)
    dt = dt_of(t)
    f = {k: np.asarray(summary[k], dtype=float) for k in summary}
    diverged = np.asarray(summary["diverged_at"]) >= 0
    ts = f["settling_time"]
    tt = np.tile(t_travel, reps)
    has_load = np.tile(np.array([math.isfinite(s.load_time) and s.load_time < t[-1] for s in scenarios]), reps)
    return {
        "hunt_mean_abs_e": f["hunt_mean_abs_e"], "hunt_pp": f["hunt_pp"],
        "valve_reversals": f["n_valve_reversals"] / max(float(t[-1]), dt),
        "overshoot": f["overshoot"], "settling_time": ts,
        "settle_ratio": ts / tt, "itae": f["itae"], "max_abs_u": f["max_abs_u"],
        "time_saturated": f["time_saturated"], "final_error": f["final_error"],
        "overshoot_mm": f["overshoot_abs"], "overshoot_excess": f["overshoot_excess"],
        "settling_time_w": f["settling_time_w"], "settle_ratio_w": f["settling_time_w"] / tt,
        "stop_contact": np.asarray(summary["n_stop"]) > 0,
        "load_err": np.where(has_load, f["load_err"], np.nan),
        "load_recovery": np.where(has_load, f["load_recovery"], np.nan), "diverged": diverged,
    }


def dt_of(t: np.ndarray) -> float:
    """Sample period of a time grid (1 for a single sample)."""
    return float(t[1] - t[0]) if len(t) > 1 else 1.0


#: The accepted range of each number of ``[tune.robust]`` (inclusive; alpha > 0), and whether it may be
#: unset.  A run that never settles must cost at least what one that settles does: t_unsettled and
#: ratio_unsettled are positive (the CLI also asks t_unsettled >= t_end), and worst_cost >= 1 stays
#: above every real cost so that failures rank last.
ROBUST_RANGES: dict[str, tuple[float, float, bool]] = {
    "alpha": (0.0, 1.0, False), "max_overshoot": (0.0, 1e6, True), "max_hunt_pp": (0.0, 1e6, True),
    "max_u": (0.0, 1e9, True), "max_saturation": (0.0, 1e6, True), "max_settle_ratio": (0.0, 1e6, True),
    "penalty_weight": (0.0, 1e6, False), "t_unsettled": (1e-9, 1e6, False), "ratio_unsettled": (1.0, 1e6, False),
    "worst_cost": (1.0, 1e12, False),
}


@dataclass(frozen=True, kw_only=True)
class RobustObjective:
    """Cost of a configuration over scenarios: a per-run metric plus penalties, aggregated.

    Parameters
    ----------
    metric : str
        ``"composite"`` (``hunt_mean_abs_e + hunt_pp``, mm), ``"stroke"`` (the composite plus
        ``overshoot_excess`` and, in a run with a load step, ``load_err``, mm; settling is then
        judged by ``settle_ratio_w`` and an end-stop contact costs ``stop_cost``) or any key of :data:`POSITIONING_KEYS`
        except ``diverged`` (a NaN settling time or ratio counts as ``t_unsettled`` or
        ``ratio_unsettled``).
    aggregate : {"mean", "worst", "cvar"}
        Over the scenarios: mean, maximum, or CVaR = mean of the worst ``alpha`` fraction.
    alpha : float
        CVaR fraction, 0 < alpha <= 1 (``ceil(alpha n)`` worst runs).
    max_overshoot, max_hunt_pp, max_u, max_saturation, max_settle_ratio : float or None
        Constraints as penalties ``penalty_weight * max(0, value - limit)`` (overshoot in
        percentage points, hunting in mm, u relative to the limit, saturation in s).
    penalty_weight : float
        Weight of the constraint penalties against the metric.
    t_unsettled, ratio_unsettled : float
        The settling time (s) and settling ratio a run that never settles counts as.
    worst_cost : float
        Cost of a diverged run (and cap of every cost).
    stop_cost : float
        Added to the cost of a run that touches an end stop (metric ``"stroke"``), mm.

    Raises
    ------
    aiactl.ConfigError
        A bad metric, aggregate or limit.

    Examples
    --------
    >>> import numpy as np
    >>> from aiactl.tune.robust import RobustObjective
    >>> obj = RobustObjective(aggregate="worst", max_overshoot=1.0)
    >>> m = {"hunt_mean_abs_e": np.array([0.1, 0.2]), "hunt_pp": np.array([0.0, 0.5]),
    ...      "settling_time": np.array([0.5, np.nan]), "settle_ratio": np.array([1.0, np.nan]),
    ...      "overshoot": np.array([0.0, 6.0]), "max_abs_u": np.array([100.0, 100.0]),
    ...      "time_saturated": np.array([0.1, 0.1]), "diverged": np.array([False, False])}
    >>> obj.per_run(m)          # run 2: 0.7 + 0.2 * (5 percentage points + ratio 10 - 1.2)
    array([0.1 , 3.46])
    >>> obj.combine(obj.per_run(m)[None, :])
    array([3.46])
    """

    metric: str = "composite"
    aggregate: str = "cvar"
    alpha: float = 0.25
    max_overshoot: float | None = 1.0
    max_hunt_pp: float | None = None
    max_u: float | None = None
    max_saturation: float | None = None
    max_settle_ratio: float | None = 1.2
    penalty_weight: float = 0.2
    t_unsettled: float = 10.0
    ratio_unsettled: float = 10.0
    worst_cost: float = 1e3
    stop_cost: float = 5.0

    def __post_init__(self) -> None:
        if self.metric not in ("composite", "stroke") and self.metric not in POSITIONING_KEYS or self.metric == "diverged":
            raise ConfigError(f"objective metric must be 'composite', 'stroke' or one of {list(POSITIONING_KEYS[:-1])}, "
                              f"got {self.metric!r}")
        if self.aggregate not in ("mean", "worst", "cvar"):
            raise ConfigError(f"objective aggregate must be 'mean', 'worst' or 'cvar', got {self.aggregate!r}")
        for name, (lo, hi, optional) in ROBUST_RANGES.items():
            v = getattr(self, name)
            if v is None and optional:
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and lo <= v <= hi) \
                    or (name == "alpha" and v == 0):
                rng = "(0, 1]" if name == "alpha" else f"[{lo:g}, {hi:g}]"
                raise ConfigError(f"objective {name} must be a finite number in {rng}{' or unset' if optional else ''}, "
                                  f"got {v!r}")
        if not (isinstance(self.stop_cost, (int, float)) and math.isfinite(self.stop_cost) and self.stop_cost >= 0):
            raise ConfigError(f"objective stop_cost must be a finite number >= 0, got {self.stop_cost!r}")

    def per_run(self, m: Mapping[str, np.ndarray]) -> np.ndarray:
        """One finite cost per run.

        Parameters
        ----------
        m : Mapping[str, numpy.ndarray]
            Figures of :func:`positioning_metrics`.

        Returns
        -------
        numpy.ndarray
            The metric plus the weighted penalties, capped at ``worst_cost`` (a diverged or
            non-finite run costs ``worst_cost``).
        """
        ts = np.nan_to_num(m["settling_time"], nan=self.t_unsettled)
        ratio = np.nan_to_num(m["settle_ratio_w" if self.metric == "stroke" else "settle_ratio"],
                              nan=self.ratio_unsettled)
        if self.metric == "composite":
            base = m["hunt_mean_abs_e"] + m["hunt_pp"]
        elif self.metric == "stroke":
            load = np.nan_to_num(np.asarray(m["load_err"], dtype=float), nan=0.0, posinf=self.worst_cost)
            base = (m["hunt_mean_abs_e"] + m["hunt_pp"] + m["overshoot_excess"] + load
                    + self.stop_cost * np.asarray(m["stop_contact"], dtype=float))
        elif self.metric == "settling_time":
            base = ts
        elif self.metric == "settle_ratio":
            base = ratio
        else:
            base = np.asarray(m[self.metric], dtype=float)
        pen = np.zeros_like(base)
        os_ = np.nan_to_num(m["overshoot"], nan=100.0)
        if self.max_overshoot is not None:
            pen += np.maximum(0.0, os_ - self.max_overshoot)
        if self.max_hunt_pp is not None:
            pen += np.maximum(0.0, m["hunt_pp"] - self.max_hunt_pp)
        if self.max_u is not None and self.max_u > 0:
            pen += np.maximum(0.0, m["max_abs_u"] - self.max_u) / self.max_u
        if self.max_saturation is not None:
            pen += np.maximum(0.0, m["time_saturated"] - self.max_saturation)
        if self.max_settle_ratio is not None:
            pen += np.maximum(0.0, ratio - self.max_settle_ratio)
        with np.errstate(invalid="ignore", over="ignore"):
            cost = base + self.penalty_weight * pen
        bad = m["diverged"] | ~np.isfinite(cost)
        return np.where(bad, self.worst_cost, np.minimum(cost, self.worst_cost))

    def combine(self, costs: np.ndarray) -> np.ndarray:
        """One cost per configuration from the per-run costs.

        Parameters
        ----------
        costs : numpy.ndarray
            Shape (n_configs, n_scenarios) (a 1-D array is one configuration).

        Returns
        -------
        numpy.ndarray
            Mean, maximum or CVaR over the scenarios, one per configuration.
        """
        c = np.atleast_2d(costs)
        if self.aggregate == "mean":
            return c.mean(axis=1)
        if self.aggregate == "worst":
            return c.max(axis=1)
        k = max(1, int(math.ceil(self.alpha * c.shape[1] - 1e-12)))
        return np.sort(c, axis=1)[:, -k:].mean(axis=1)

    def to_toml_table(self) -> dict[str, Any]:
        """The objective as a TOML table (unset limits left out)."""
        return {k: v for k, v in dataclasses.asdict(self).items() if v is not None}


@dataclass(frozen=True)
class RobustTuneResult:
    """Result of :func:`robust_tune`: the tuned configuration, its cost and the search record.

    Parameters
    ----------
    best : ControllerConfig
        The tuned configuration (the start if no particle beat it).
    best_cost, start_cost : float
        Aggregated cost of `best` and of the starting configuration.
    pso : aiactl.tune.PSOResult
        The swarm's record.
    space : aiactl.tune.SearchSpace
        The tuned fields and their bounds.
    objective : RobustObjective
        The cost.
    spread : ScenarioSpread or None
        The spread the scenarios came from (None if they were given).
    n_scenarios : int
        Scenarios tuned on.
    seed : int
        Seed of the swarm.
    t_end, dt : float
        Run length and control period, s.
    kept_start : bool
        True if no particle beat the starting configuration, which is then returned as ``best``.

    Examples
    --------
    >>> from aiactl import PI, pneumatic, tune
    >>> res = robust_tune(PI(kp=2.0, ki=0.5, u_min=-100, u_max=100), ["kp=0.5:5"], plant=pneumatic.PneumaticPlant(),
    ...                   spread=ScenarioSpread(n=1, seed=3, step_max=20.0), t_end=0.5, ess_window=0.2,
    ...                   options=tune.PSOOptions(n_particles=2, n_iterations=1, seed=1))
    >>> type(res.best).__name__, res.space.names, res.n_scenarios
    ('PI', ('kp',), 1)
    """

    best: ControllerConfig
    best_cost: float
    start_cost: float
    pso: PSOResult
    space: SearchSpace
    objective: RobustObjective
    spread: ScenarioSpread | None
    n_scenarios: int
    seed: int
    t_end: float
    dt: float
    kept_start: bool = False


def _evaluate_many(configs: Sequence[ControllerConfig], scenarios: Sequence[Scenario], t_travel: np.ndarray,
                   t_end: float, dt: float, ess_window: float, precision: str, workers: int | None = None
                   ) -> dict[str, np.ndarray]:
    summary, _, _, t = run_scenarios(configs, scenarios, t_end, dt, precision, workers=workers, traces=False,
                                     ess_window=ess_window)
    return positioning_metrics(summary, t, scenarios, t_travel)


def robust_tune(base: ControllerConfig, space: SearchSpace | Sequence[str], scenarios: Sequence[Scenario] | None = None,
                objective: RobustObjective | None = None, *, plant: Any = None,
                spread: ScenarioSpread | None = None, t_end: float = 10.0, dt: float = 1e-3,
                ess_window: float = 3.0, options: PSOOptions | None = None, seed: int = 1,
                precision: str = "double", progress: Callable[[int, float], Any] | None = None,
                workers: int | None = None) -> RobustTuneResult:
    """Tune `base` by PSO on the aggregated cost over a set of scenarios.

    Give either `scenarios` or `spread` and `plant` (``spread.draw(plant)``).  A position the
    controller's validation refuses gets the objective's worst cost.  Same seed, same result
    (bit for bit): the swarm's random numbers come from ``seed`` and the scenarios from the
    spread's own seed.

    Parameters
    ----------
    base : ControllerConfig
        The starting configuration; its other fields stay as they are.
    space : SearchSpace or sequence of str
        The tuned fields (``"kp=0.5:5"``, ``"eta=1e-4:1:log"``, ...).
    scenarios : sequence of Scenario, optional
        The tuning scenarios.
    objective : RobustObjective, optional
        Default ``RobustObjective()`` (CVaR of the composite, overshoot ≤ 1 %).
    plant : aiactl.pneumatic.PneumaticPlant, optional
        With `spread`, instead of `scenarios`.
    spread : ScenarioSpread, optional
        With `plant`, instead of `scenarios`.
    t_end, dt : float
        Run length and control period, s.
    ess_window : float
        Last part of the run for the hunting figures, s.
    options : aiactl.tune.PSOOptions, optional
        Swarm size, iterations and the rest.
    seed : int
        Seed of the swarm.
    precision : {"double", "float"}
        Build of the C core.
    progress : callable, optional
        ``progress(iteration, best_cost)``; a true return value stops the search.
    workers : int, optional
        Threads of the C batches (:func:`~aiactl.simulate_batch`'s, default every core); the
        result is the same bit for bit with any number.

    Returns
    -------
    RobustTuneResult

    Raises
    ------
    aiactl.ConfigError
        Neither `scenarios` nor `spread` and `plant` given, or a bad search space.

    Examples
    --------
    >>> from aiactl import PI
    >>> from aiactl.pneumatic import PneumaticPlant
    >>> from aiactl.tune import PSOOptions
    >>> from aiactl.tune.robust import ScenarioSpread, robust_tune
    >>> res = robust_tune(PI(kp=2.0, ki=0.5, u_min=-100, u_max=100), ["kp=0.5:5", "ki=0:2"],
    ...                   plant=PneumaticPlant(), spread=ScenarioSpread(n=2, seed=3, step_max=50.0),
    ...                   t_end=1.0, ess_window=0.3, options=PSOOptions(n_particles=4, n_iterations=2, seed=1))
    >>> res.best_cost <= res.start_cost, res.n_scenarios
    (True, 2)
    """
    objective = objective or RobustObjective()
    if scenarios is None:
        if spread is None or plant is None:
            raise ConfigError("robust_tune needs scenarios, or a spread and a plant")
        scenarios = spread.draw(plant)
    scenarios = tuple(scenarios)
    if not isinstance(space, SearchSpace):
        space = SearchSpace.from_strings(list(space))
    options = options or PSOOptions()
    n_workers = _workers(workers)
    t_travel = travel_time(scenarios, dt=dt, precision=precision)

    def f_batch(X: np.ndarray) -> np.ndarray:
        configs: list[ControllerConfig | None] = []
        for x in X:
            try:
                configs.append(space.apply(base, x))
            except (ConfigError, ValueError):
                configs.append(None)
        ok = [c for c in configs if c is not None]
        out = np.full(len(configs), objective.worst_cost)
        if ok:
            m = _evaluate_many(ok, scenarios, t_travel, t_end, dt, ess_window, precision, n_workers)
            costs = objective.combine(objective.per_run(m).reshape(len(ok), len(scenarios)))
            idx = [i for i, c in enumerate(configs) if c is not None]
            out[idx] = costs
        return out

    res = pso_minimize(f_batch, space.lower, space.upper, options, rng=seed, scale=space.scales,
                       names=space.names, callback=(lambda i, b: bool(progress(i, b))) if progress else None)
    best = space.apply(base, res.best_x)
    m0 = _evaluate_many([base], scenarios, t_travel, t_end, dt, ess_window, precision, n_workers)
    start_cost = float(objective.combine(objective.per_run(m0).reshape(1, -1))[0])
    kept = start_cost < res.best_cost
    return RobustTuneResult(base if kept else best, min(start_cost, float(res.best_cost)), start_cost, res, space,
                            objective, spread, len(scenarios), int(seed), float(t_end), float(dt), kept)


def evaluate(configs: Sequence[ControllerConfig] | ControllerConfig, scenarios: Sequence[Scenario], *,
             t_end: float = 10.0, dt: float = 1e-3, ess_window: float = 3.0, precision: str = "double",
             t_travel: np.ndarray | None = None) -> list[dict[str, np.ndarray]]:
    """Figures of :data:`POSITIONING_KEYS` of each configuration on every scenario (one dict each).

    Parameters
    ----------
    configs : ControllerConfig or sequence of ControllerConfig
        The configurations.
    scenarios : sequence of Scenario
        The scenarios (for a held-out evaluation: drawn with another seed than tuning's).
    t_end, dt : float
        Run length and control period, s.
    ess_window : float
        Last part of the run for the hunting figures, s.
    precision : {"double", "float"}
        Build of the C core.
    t_travel : numpy.ndarray, optional
        :func:`travel_time` of the scenarios, if already computed.

    Returns
    -------
    list of dict of str to numpy.ndarray
        For each configuration, one array per key of :data:`POSITIONING_KEYS`.

    Examples
    --------
    >>> from aiactl import PI, pneumatic, tune
    >>> scenarios = tune.robust.ScenarioSpread(n=2, seed=3, step_max=50.0).draw(pneumatic.PneumaticPlant())
    >>> from aiactl.tune.robust import evaluate, quantiles
    >>> (m,) = evaluate(PI(kp=2.0, ki=0.5, u_min=-100, u_max=100), scenarios, t_end=2.0, ess_window=0.5)
    >>> m["hunt_pp"].round(3)
    array([0.   , 1.219])
    """
    configs = [configs] if hasattr(configs, "c_config") else list(configs)  # type: ignore[list-item]
    scenarios = tuple(scenarios)
    tt = travel_time(scenarios, dt=dt, precision=precision) if t_travel is None else t_travel
    m = _evaluate_many(configs, scenarios, tt, t_end, dt, ess_window, precision)
    ns = len(scenarios)
    return [{k: v[i * ns:(i + 1) * ns] for k, v in m.items()} for i in range(len(configs))]


def quantiles(m: Mapping[str, np.ndarray], qs: Sequence[float] = (50.0, 95.0)) -> dict[str, dict[str, float]]:
    """Percentiles of each figure over the scenarios; a NaN (unsettled) counts as +inf.

    Parameters
    ----------
    m : Mapping[str, numpy.ndarray]
        Figures of one configuration (an item of :func:`evaluate`).
    qs : sequence of float
        Percentiles (0–100); each is a value of the data (``method="higher"``), never an
        interpolation.

    Returns
    -------
    dict of str to dict of str to float
        ``{figure: {"p50": ..., "p95": ..., "max": ...}}``, and ``{"count": n}`` for ``diverged``.

    Examples
    --------
    >>> import numpy as np
    >>> from aiactl.tune.robust import quantiles
    >>> quantiles({"hunt_pp": np.array([0.0, 1.0, np.nan]), "diverged": np.array([False, False, True])})
    {'hunt_pp': {'p50': 1.0, 'p95': inf, 'max': inf}, 'diverged': {'count': 1.0}}
    """
    out: dict[str, dict[str, float]] = {}
    for k, v in m.items():
        if k in ("diverged", "stop_contact"):
            out[k] = {"count": float(np.count_nonzero(v))}
            continue
        x = np.asarray(v, dtype=float)
        if k in LOAD_KEYS:
            x = x[~np.isnan(x)]      # the runs with a load step only (an unrecovered one is +inf)
            if x.size == 0:
                continue
        x = np.where(np.isnan(x), np.inf, x)
        out[k] = {f"p{q:g}": float(np.percentile(x, q, method="higher")) for q in qs}
        out[k]["max"] = float(np.max(x))
    return out
