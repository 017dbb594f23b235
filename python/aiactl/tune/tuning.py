"""Tune a controller on a plant: PSO over a search space, the swarm simulated in one batch.

:func:`tune` connects the three pieces of :mod:`aiactl.tune` to the simulator:

* the particles' positions are written into copies of a controller dataclass
  (:meth:`SearchSpace.apply`, a list comprehension of ``dataclasses.replace``);
* the whole swarm -- ``n_particles`` configurations, or ``n_particles x
  n_scenarios`` runs when several scenarios are given -- is simulated in
  **one** :func:`aiactl.simulate.simulate_batch` call per PSO iteration;
* :class:`Objective` turns the batch summary into one finite cost per run
  (diverged or NaN runs get its ``worst_cost``) and :func:`combine` merges
  the scenarios (mean or worst case).

The result, :class:`TuneResult`, holds the best configuration, the PSO
history, counts of diverged runs per iteration, timings, and writes a
single-run TOML (:meth:`TuneResult.to_toml`) that ``aiactl simulate
--config`` (:func:`aiactl.runfile.load_run_config`) accepts unchanged.
"""

from __future__ import annotations

import dataclasses
import math
import secrets
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from .._core import load
from .._json import jsonable
from .._toml import atomic_write_text, dumps
from .._version import __version__
from ..errors import ConfigError
from ..plotting import _finish, _plt
from ..references import as_reference
from ..runfile import run_config_toml
from ..sensor import Sensor
from .._schema import ctrl_check
from ..controllers import _PID_ONLY, C_FIELD
from ..simulate import BatchRunner, _check_workers, _config_row, _struct_dtype, simulate_batch
from .objectives import Objective, combine
from .pso import PSOOptions, PSOResult, pso_minimize
from .space import ParamSpec, SearchSpace, numeric_fields, parse_param

__all__ = [
    "DEFAULT_PARAMS",
    "TuneResult",
    "default_space",
    "evaluate_configs",
    "summary_with_diverged",
    "tune",
]

#: Search space used when no parameter is named, per controller type.
#: The bounds are engineering choices for the paper's plant (ipa-paper, a
#: 100 mm step; u in valve-command units): see docs/tuning.md.
DEFAULT_PARAMS: dict[str, tuple[str, ...]] = {
    "pi": ("kp=0:200", "ki=0:50"),
    "pid": ("kp=0:200", "ki=0:50", "kd=0:10"),
    "aia": ("eta=1e-4:10:log",),
    "nonlinear_aia": ("k_n=1e-3:1:log", "e_max=0.1:100:log"),
}

ProgressFactory = Callable[[int, str], Any]


def default_space(controller: Any) -> SearchSpace:
    """The default search space of a controller (see :data:`DEFAULT_PARAMS`).

    Parameters
    ----------
    controller : PI | PID | AIA | NonlinearAIA
        Its type selects the space.

    Returns
    -------
    SearchSpace

    Raises
    ------
    ConfigError
        For a controller type without a default space.

    Examples
    --------
    >>> from aiactl import PI
    >>> default_space(PI()).names
    ('kp', 'ki')
    """
    kind = getattr(controller, "TYPE", None)
    if kind not in DEFAULT_PARAMS:
        raise ConfigError(
            f"no default search space for {type(controller).__name__}; name the tuned "
            "fields (e.g. --param kp=0:200)"
        )
    return SearchSpace.from_strings(DEFAULT_PARAMS[kind])


def summary_with_diverged(summary: Mapping[str, Any]) -> dict[str, NDArray[Any]]:
    """A simulate_batch summary plus the boolean ``diverged`` key the objectives read.

    ``diverged`` is ``diverged_at >= 0``.  Scalars (a single run, as in the
    ``summary`` of ``aiactl simulate --json``) are turned into length-1 arrays;
    ``None`` (JSON for NaN) becomes NaN.

    Parameters
    ----------
    summary : Mapping
        Summary figures, one array (or scalar) per key, with ``diverged_at``.

    Returns
    -------
    dict of ndarray

    Examples
    --------
    >>> summary_with_diverged({"iae": 1.5, "diverged_at": -1})["diverged"]
    array([False])
    """
    out: dict[str, NDArray[Any]] = {}
    for k, v in summary.items():
        a = np.atleast_1d(np.asarray(np.nan if v is None else v))
        if a.dtype == object:
            a = np.array([np.nan if x is None else x for x in a], dtype=float)
        out[k] = a
    if "diverged" not in out:
        if "diverged_at" not in out:
            raise KeyError("the summary has neither 'diverged' nor 'diverged_at'")
        out["diverged"] = np.asarray(out["diverged_at"]) >= 0
    return out


def _simulate_robust(
    plants: Any,
    controllers: list[Any],
    references: Any,
    fallback: Any,
    sim: Mapping[str, Any],
) -> tuple[dict[str, NDArray[Any]], NDArray[np.bool_]]:
    """One simulate_batch call; a configuration the C core rejects is replaced by
    ``fallback`` and flagged (a rare case, e.g. an invalid derived setting)."""

    rejected = np.zeros(len(controllers), dtype=bool)
    try:
        res = simulate_batch(plants, controllers, references, **sim)
    except ConfigError:


        core = load(sim.get("precision", "double"))
        refs = references if isinstance(references, (list, tuple)) else [references] * len(controllers)
        fixed = []
        for i, c in enumerate(controllers):
            try:
                c.c_config(sim["dt"], core)
                # a step starting away from 0 needs ki != 0 to hold the plant there
                ok = not (as_reference(refs[i]).r_initial != 0.0 and c.ki == 0)
            except ConfigError:
                ok = False
            fixed.append(c if ok else fallback)
            rejected[i] = not ok
        if not rejected.any():
            raise
        res = simulate_batch(plants, fixed, references, **sim)
    return summary_with_diverged(res.summary), rejected


def evaluate_configs(
    controllers: Sequence[Any],
    objective: Objective,
    scenarios: Sequence[tuple[Any, Any]],
    *,
    combine_how: Literal["mean", "worst"] = "mean",
    weights: Sequence[float] | None = None,
    fallback: Any = None,
    sim: Mapping[str, Any],
    runner: Any = None,
) -> tuple[NDArray[np.float64], dict[str, NDArray[Any]], NDArray[np.bool_]]:
    """Cost of each configuration over the scenarios, in one simulate_batch call.

    `runner`: an :class:`aiactl.simulate.BatchRunner` of these scenarios' runs (the same summary,
    without converting the plants and references again); a configuration it refuses takes the
    simulate_batch path, which replaces it by `fallback`.

    Returns
    -------
    costs : ndarray, shape (n_configs,)
    summary : dict of ndarray, shape (n_scenarios * n_configs,) each
        Scenario-major: run ``s * n_configs + i`` is configuration ``i`` in
        scenario ``s``.
    rejected : ndarray of bool, shape (n_configs,)
        Configurations the C core refused (they get ``worst_cost``).
    """
    n = len(controllers)
    S = len(scenarios)
    if S == 1:
        plants: Any = scenarios[0][0]
        refs: Any = scenarios[0][1]
        ctrls = list(controllers)
    else:
        plants = [p for p, _ in scenarios for _ in range(n)]
        refs = [r for _, r in scenarios for _ in range(n)]
        ctrls = list(controllers) * S
    fb = controllers[0] if fallback is None else fallback
    summary = None
    if runner is not None and runner.n_runs == len(ctrls):
        try:
            summary, rejected = summary_with_diverged(runner(ctrls)), np.zeros(len(ctrls), dtype=bool)
        except ConfigError:
            summary = None
    if summary is None:
        summary, rejected = _simulate_robust(plants, ctrls, refs, fb, sim)
    per_run = objective.evaluate(summary)
    costs = combine(per_run.reshape(S, n), how=combine_how, weights=weights)
    rej = rejected.reshape(S, n).any(axis=0)
    costs = np.where(rej, objective.worst_cost, costs)
    return np.asarray(costs, dtype=float), summary, rej  # type: ignore[return-value]


@dataclasses.dataclass(frozen=True, eq=False)
class TuneResult:
    """Outcome of :func:`tune`.

    Attributes
    ----------
    best : controller dataclass
        The best configuration found (the base configuration with the
        tuned fields replaced).
    best_cost : float
        Its cost (combined over the scenarios).
    base : controller dataclass
        The starting configuration.
    pso : PSOResult
        PSO result and history (``pso.history.costs`` holds every particle's
        cost, worst costs included).
    objective : Objective
    space : SearchSpace
    n_evaluations : int
        Configurations evaluated (``n_particles * (iterations + 1)``).
    n_runs : int
        Closed-loop simulations run (``n_evaluations * n_scenarios``).
    n_diverged : ndarray of int, shape (iterations + 1,)
        Simulations per iteration that diverged (``diverged_at >= 0``).
    n_worst : ndarray of int, shape (iterations + 1,)
        Particles per iteration whose cost was the objective's worst cost
        (diverged, NaN metric, unsettled with ``t_unsettled = None``, or a
        configuration the controller rejected).
    wall_time : float
        Seconds for the whole run.
    build_time, sim_time : float
        Seconds spent building the configuration lists and inside
        ``simulate_batch`` (plus the objective), summed over iterations.
    seed : int or None
        The seed of the PSO random generator (None if a Generator was given).
    best_summary : dict of float
        Summary figures of the best configuration in the first (nominal)
        scenario.
    start_cost, start_summary
        The same for the starting configuration (cost combined over the
        scenarios).
    plant, reference, sensor, scenarios, combine, simulation
        The set-up: nominal plant and reference, sensor, the scenario list
        (``[(plant, reference), ...]``, first = nominal), ``"mean"`` or
        ``"worst"``, and the simulation options (dt, t_end, substeps,
        settle_band, diverge_limit, precision).

    Examples
    --------
    >>> from aiactl import PI, ipa_paper
    >>> res = tune(ipa_paper(), PI(), ["kp=0:100", "ki=0:20"], "itae", t_end=3.0, dt=1e-2,
    ...            options=PSOOptions(n_particles=6, n_iterations=3, seed=1))
    >>> res.space.names, res.n_runs, res.pso.history.costs.shape
    (('kp', 'ki'), 24, (4, 6))
    >>> sorted(res.best_summary)[:2]
    ['diverged', 'diverged_at']
    """

    best: Any
    best_cost: float
    base: Any
    pso: PSOResult
    objective: Objective
    space: SearchSpace
    n_evaluations: int
    n_runs: int
    n_diverged: NDArray[np.int64]
    n_worst: NDArray[np.int64]
    wall_time: float
    build_time: float
    sim_time: float
    seed: int | None
    best_summary: dict[str, float]
    start_cost: float
    start_summary: dict[str, float]
    plant: Any
    reference: Any
    sensor: Any
    scenarios: tuple[tuple[Any, Any], ...]
    combine: str
    simulation: dict[str, Any]

    # -- views ----------------------------------------------------------------
    @property
    def violations(self) -> list[str]:
        """The constraints of the objective the tuned configuration does not meet (nominal run).

        The constraints (``max_overshoot``, ``max_abs_u``) are penalties, so a swarm can end on
        a configuration that breaks them; check this before using the result.
        """
        return self.objective.violations(self.best_summary)

    @property
    def start_outside_bounds(self) -> list[str]:
        """Tuned fields whose starting value lies outside the search bounds.

        The start is simulated for comparison only; outside the bounds it is not a candidate.
        """
        return [s.name for s in self.space.specs
                if not s.low <= float(_get_path(self.base, s.name)) <= s.high]

    @property
    def best_params(self) -> dict[str, float]:
        """Tuned values of the best configuration, by parameter name."""
        return {n: float(v) for n, v in zip(self.space.names, self.pso.best_x)}

    @property
    def start_params(self) -> dict[str, float]:
        """Values of the tuned fields in the starting configuration."""
        return {n: float(_get_path(self.base, n)) for n in self.space.names}

    def _counts(self) -> dict[str, Any]:
        """Evaluations, runs, iterations, why the swarm stopped, diverged and worst-cost runs."""
        return {
            "n_evaluations": self.n_evaluations,
            "n_runs": self.n_runs,
            "n_iterations": self.pso.n_iterations,
            "stop_reason": self.pso.stop_reason,
            "n_diverged": int(self.n_diverged.sum()),
            "n_worst": int(self.n_worst.sum()),
        }

    def tune_table(self) -> dict[str, Any]:
        """The ``[tune]`` table written by :meth:`to_toml` (objective, bounds, seed, PSO, result)."""
        opts = self.pso.options
        obj_defaults = Objective()
        obj_opts = {
            f.name: getattr(self.objective, f.name)
            for f in dataclasses.fields(Objective)
            if f.name != "name" and getattr(self.objective, f.name) != getattr(obj_defaults, f.name)
        }
        pso = {k: v for k, v in dataclasses.asdict(opts).items() if v is not None}
        pso["c1"], pso["c2"] = opts.coefficients
        if opts.variant == "constriction":
            pso["chi"] = opts.chi
        return {
            "objective": self.objective.name,
            "objective_options": obj_opts or None,
            "seed": self.seed,
            "particles": opts.n_particles,
            "iterations": opts.n_iterations,
            "variant": opts.variant,
            "patience": opts.patience,
            "combine": self.combine if len(self.scenarios) > 1 else None,
            "n_scenarios": len(self.scenarios),
            "params": {s.name: [s.low, s.high, s.scale] for s in self.space.specs},
            "pso": pso,
            "result": {
                "best_cost": self.best_cost,
                "best": self.best_params,
                "start": self.start_params,
                **self._counts(),
                "wall_time_s": round(self.wall_time, 6),
            },
        }

    def header(self) -> str:
        """Comment block of the TOML: objective, bounds, seed, PSO options and cost."""

        opts = self.pso.options
        obj = self.objective
        obj_extra = ", ".join(
            f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}"
            for k, v in (self.tune_table()["objective_options"] or {}).items()
        )
        sim = self.simulation
        c1, c2 = opts.coefficients
        lines = [
            f"aiactl {__version__} tune: best {self.best.TYPE} configuration",
            f"objective: {obj.name}" + (f" ({obj_extra})" if obj_extra else ""),
            "bounds: " + ", ".join(str(s) for s in self.space.specs),
            f"seed: {self.seed}",
            f"PSO: {opts.n_particles} particles x {opts.n_iterations} iterations, "
            f"{opts.variant} (c1 = {c1:g}, c2 = {c2:g}"
            + (f", chi = {opts.chi:.5f}" if opts.variant == "constriction" else
               f", w = {opts.w_start:g} -> {opts.w_end:g}")
            + f"), velocity clamp {opts.velocity_clamp}, boundary {opts.boundary}, "
            f"patience {opts.patience}",
            f"simulation: dt = {sim['dt']:g} s, t_end = {sim['t_end']:g} s, "
            f"substeps = {sim['substeps']}"
            + (f", {len(self.scenarios)} scenarios ({self.combine})" if len(self.scenarios) > 1 else ""),
            f"cost: {self.best_cost!r} after {self.n_evaluations} evaluations "
            f"({self.pso.n_iterations} iterations, {self.pso.stop_reason}; "
            f"{int(self.n_diverged.sum())} diverged runs), {self.wall_time:.3f} s",
            "best: " + ", ".join(f"{k} = {v!r}" for k, v in self.best_params.items()),
            "start: " + ", ".join(f"{k} = {v!r}" for k, v in self.start_params.items()),
        ]
        return "\n".join(lines)

    def to_toml(self) -> str:
        """Single-run TOML of the best configuration, with a ``[tune]`` record.

        ``aiactl simulate --config`` (and ``load_run_config``) read it
        unchanged: the ``[tune]`` table is accepted and ignored there.
        """

        sim = {k: v for k, v in self.simulation.items() if v is not None}
        text = run_config_toml(
            self.best, self.plant, self.reference, self.sensor, sim, header=self.header()
        )
        return text + "\n" + dumps({"tune": self.tune_table()})

    def write_toml(self, path: str | Path) -> Path:
        """Write :meth:`to_toml` atomically.

        Parameters
        ----------
        path : str or Path
            The file (``best.toml`` in ``aiactl tune --out``).

        Returns
        -------
        Path
        """

        return atomic_write_text(path, self.to_toml())

    def history_csv(self, path: str | Path) -> Path:
        """PSO history as CSV, with ``n_diverged`` and ``n_worst`` columns.

        Parameters
        ----------
        path : str or Path
            The file, written atomically (see :meth:`PSOResult.history_csv`).

        Returns
        -------
        Path
        """
        return self.pso.history_csv(
            path, extra={"n_diverged": list(self.n_diverged), "n_worst": list(self.n_worst)}
        )

    def responses(self) -> tuple[Any, Any]:
        """Traced runs of the best and the starting configuration (nominal scenario)."""

        sim = self.simulation
        res = simulate_batch(self.plant, [self.best, self.base], self.reference, sim["t_end"],
                             sim["dt"], substeps=sim["substeps"], sensor=self.sensor,
                             settle_band=sim["settle_band"], diverge_limit=sim["diverge_limit"],
                             precision=sim["precision"], traces=True,
                             labels=["tuned", "start"])
        return res.response(0), res.response(1)

    def plot_convergence(self, path: str | Path | None = None) -> Any:
        """Best cost per iteration, every particle's cost, and diverged runs.

        Parameters
        ----------
        path : str or Path, optional
            Save the figure there.

        Returns
        -------
        matplotlib.figure.Figure
        """

        plt = _plt()
        h = self.pso.history
        it = np.arange(h.best_cost.shape[0])
        fig, ax = plt.subplots(2, 1, sharex=True, figsize=(8, 6),
                               gridspec_kw={"height_ratios": [3, 1]})
        worst = self.objective.worst_cost
        C = np.where(h.costs >= worst, np.nan, h.costs)
        ax[0].plot(np.repeat(it, C.shape[1]), C.ravel(), ".", ms=2, color="0.7",
                   label="particles (finite cost)")
        ax[0].plot(it, h.best_cost, "-", color="tab:blue", lw=2, label="best so far")
        pos = h.best_cost[h.best_cost < worst]
        if pos.size and np.all(pos > 0) and np.all(np.nan_to_num(C, nan=1.0) > 0):
            ax[0].set_yscale("log")
        ax[0].set_ylabel(f"cost ({self.objective.name})")
        ax[0].legend(loc="upper right")
        ax[0].grid(alpha=0.3)
        ax[1].bar(it, self.n_worst, color="tab:red", width=0.8, label="worst cost")
        ax[1].plot(it, self.n_diverged, "k.", ms=3, label="diverged runs")
        ax[1].set_ylabel("count")
        ax[1].set_xlabel("iteration")
        ax[1].legend(loc="upper right")
        ax[1].grid(alpha=0.3)
        return _finish(fig, f"PSO convergence: {self.best.TYPE}, {self.objective.name}, "
                       f"best {self.best_cost:.6g}, seed {self.seed}", path)

    def plot_response(self, path: str | Path | None = None) -> Any:
        """Step response (output and control) of the tuned against the starting configuration.

        Parameters
        ----------
        path : str or Path, optional
            Save the figure there.

        Returns
        -------
        matplotlib.figure.Figure
        """

        plt = _plt()
        tuned, start = self.responses()
        fig, ax = plt.subplots(2, 2, sharex="col", figsize=(11, 6))
        ts = [m.get("settling_time", math.nan) for m in (self.best_summary, self.start_summary)]
        ts = [v for v in ts if isinstance(v, float) and math.isfinite(v) and v > 0]
        t_end = float(tuned.t[-1])
        t_zoom = min(t_end, max(3.0 * max(ts), 20 * self.simulation["dt"])) if ts else t_end
        for col, (t_hi, what) in enumerate(((t_end, "whole run"), (t_zoom, "start of the step"))):
            a0, a1 = ax[0, col], ax[1, col]
            a0.plot(tuned.t, tuned.r, "k--", lw=1, label="reference")
            for resp, lab, colr in ((start, "start", "tab:gray"), (tuned, "tuned", "tab:blue")):
                params = ", ".join(f"{n} = {_get_path(resp.controller, n):.4g}"
                                   for n in self.space.names)
                a0.plot(resp.t, resp.y, color=colr, lw=1.5, label=f"{lab}: {params}")
                a1.plot(resp.t, resp.u, color=colr, lw=1)
            a0.set_xlim(0.0, t_hi)
            a0.set_title(what, fontsize=9)
            a1.set_yscale("symlog")
            a1.set_xlabel("time [s]")
            for a in (a0, a1):
                a.grid(alpha=0.3)
        yu = getattr(self.plant, "output_unit", "")
        uu = getattr(self.plant, "input_unit", "")
        ax[0, 0].set_ylabel(f"output [{yu}]" if yu else "output")
        ax[1, 0].set_ylabel(f"u [{uu}]" if uu else "u")
        ax[0, 1].legend(loc="lower right", fontsize=8)
        return _finish(fig, f"{self.best.TYPE} on {getattr(self.plant, 'name', 'plant')}: tuned vs start "
                       f"({self.objective.name} {self.best_cost:.4g} vs {self.start_cost:.4g})", path)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready summary (NaN/inf as None)."""

        t = self.tune_table()
        return jsonable({
            "controller": self.best.to_toml_table(),
            "start": self.base.to_toml_table(),
            "objective": t["objective"],
            "objective_options": t["objective_options"] or {},
            "seed": self.seed,
            "params": t["params"],
            "pso": t["pso"],
            "best_cost": self.best_cost,
            "best": self.best_params,
            "start_params": self.start_params,
            "best_summary": self.best_summary,
            "start_cost": self.start_cost,
            "start_summary": self.start_summary,
            "constraints_met": not self.violations,
            "violations": self.violations,
            "start_outside_bounds": self.start_outside_bounds,
            **self._counts(),
            "wall_time_s": self.wall_time,
            "build_time_s": self.build_time,
            "sim_time_s": self.sim_time,
            "simulation": self.simulation,
            "n_scenarios": len(self.scenarios),
            "combine": self.combine,
            "history_best_cost": list(self.pso.history.best_cost),
        })


def _get_path(config: Any, name: str) -> Any:
    for part in name.split("."):
        config = getattr(config, part)
    return config


def _check_space(space: SearchSpace, base: Any) -> None:
    available = numeric_fields(base)
    missing = [n for n in space.names if n not in available]
    if missing:
        raise ConfigError(
            f"{base.TYPE if hasattr(base, 'TYPE') else type(base).__name__} controller has no "
            f"numeric field(s) {missing}; tunable fields: {', '.join(available)}"
        )


def _objective_and_space(objective: Objective | str, space: SearchSpace | Sequence[str] | None,
                         base: Any) -> tuple[Objective, SearchSpace]:
    """The objective (a name uses default options) and the search space of :func:`tune`."""
    if isinstance(objective, str):
        objective = Objective(objective)  # type: ignore[arg-type]
    if not isinstance(objective, Objective):
        raise TypeError(f"objective must be an Objective or a name, got {type(objective).__name__}")
    if space is None:
        space = default_space(base)
    elif not isinstance(space, SearchSpace):
        space = SearchSpace.from_strings(list(space))
    _check_space(space, base)
    return objective, space


def _scenarios(plant: Any, reference: Any, scenarios: Sequence[tuple[Any, Any]] | None,
               weights: Sequence[float] | None) -> tuple[tuple[Any, Any], ...]:
    """The (plant, reference) pairs of :func:`tune`: the nominal one alone by default."""
    if scenarios is None:
        scen: tuple[tuple[Any, Any], ...] = ((plant, reference),)
    else:
        scen = tuple((p, as_reference(r)) for p, r in scenarios)
        if not scen:
            raise ConfigError("scenarios is empty; give at least one (plant, reference) pair")
    if weights is not None and len(weights) != len(scen):
        raise ConfigError(f"{len(weights)} scenario weights for {len(scen)} scenarios")
    return scen


def _pso_seed(rng: np.random.Generator | int | None, seed: int | None,
              opts: PSOOptions) -> tuple[Any, int | None]:
    """The PSO's random source and the effective seed, recorded so that every run can be repeated."""
    if isinstance(rng, np.random.Generator):
        return rng, None
    used_seed = rng if rng is not None else seed if seed is not None else opts.seed
    if used_seed is None:
        used_seed = secrets.randbits(63)
    used_seed = int(used_seed)
    return used_seed, used_seed


class _SwarmCost:
    """The batch objective of :func:`tune`: the cost of every particle of a swarm, in one batch.

    A particle the controller refuses gets the objective's worst cost without a run; the
    diverged and worst-cost runs of each call and the build and simulation times are kept.
    """

    def __init__(self, space: SearchSpace, base: Any, objective: Objective,
                 scen: tuple[tuple[Any, Any], ...], combine_how: Literal["mean", "worst"], weights: Sequence[float] | None,
                 sim: Mapping[str, Any]) -> None:
        self.space, self.base, self.objective, self.scen = space, base, objective, scen
        self.combine_how, self.weights, self.sim = combine_how, weights, sim
        self.n_div: list[int] = []
        self.n_worst: list[int] = []
        self.timers = {"build": 0.0, "sim": 0.0}
        self.runner: BatchRunner | None = None
        self.rows = _DirectRows(space, base, sim)

    def _runner(self, n: int) -> BatchRunner | None:
        """The BatchRunner of a swarm of n particles over the scenarios (built on the first swarm)."""
        if self.runner is None or self.runner.n_runs != n * len(self.scen):
            sim = {k: v for k, v in self.sim.items() if k not in ("t_end", "dt")}
            try:
                self.runner = BatchRunner([p for p, _ in self.scen for _ in range(n)],
                                          [r for _, r in self.scen for _ in range(n)], self.sim["t_end"],
                                          self.sim["dt"], n_runs=n * len(self.scen), **sim)
            except ConfigError:  # the plain path reports it
                return None
        return self.runner

    def __call__(self, X: NDArray[np.float64]) -> NDArray[np.float64]:
        space, base, objective = self.space, self.base, self.objective
        t0 = time.perf_counter()
        rows = self.rows.of(X)
        runner = self._runner(X.shape[0])
        if rows is not None and runner is not None:  # the swarm's C rows straight from the positions
            t1 = time.perf_counter()
            try:
                summary = summary_with_diverged(runner._run_rows(np.tile(rows, len(self.scen))))
            except ConfigError:  # a particle the C core refuses: the path below replaces it
                summary = None
            if summary is not None:
                costs = combine(objective.evaluate(summary).reshape(len(self.scen), -1), how=self.combine_how,
                                weights=self.weights)
                return self._count(costs, summary, None, t0, t1)
        bad = None
        try:
            configs = [space.apply(base, x) for x in X]
        except ValueError:  # ConfigError is a ValueError: a value the controller refuses
            configs, bad = [], np.zeros(X.shape[0], dtype=bool)
            for i, x in enumerate(X):
                try:
                    configs.append(space.apply(base, x))
                except ValueError:
                    configs.append(base)
                    bad[i] = True
        t1 = time.perf_counter()
        costs, summary, rejected = evaluate_configs(
            configs, objective, self.scen, combine_how=self.combine_how, weights=self.weights,
            fallback=base, sim=self.sim, runner=runner)
        if bad is not None:
            costs = np.where(bad, objective.worst_cost, costs)
        elif not rejected.any():
            self.rows.check(X, configs)
        return self._count(costs, summary, bad, t0, t1)

    def _count(self, costs: NDArray[np.float64], summary: Mapping[str, Any], bad: NDArray[np.bool_] | None,
               t0: float, t1: float) -> NDArray[np.float64]:
        """Record the swarm's diverged and worst-cost runs and its times; its costs."""
        div = np.asarray(summary["diverged"], dtype=bool).reshape(len(self.scen), -1)
        if bad is not None:
            div = div & ~bad[None, :]
        self.n_div.append(int(div.sum()))
        self.n_worst.append(int(np.count_nonzero(costs >= self.objective.worst_cost)))
        self.timers["build"] += t1 - t0
        self.timers["sim"] += time.perf_counter() - t1
        return costs


class _DirectRows:
    """The C configuration rows of a swarm written straight from the positions (no configuration
    objects), when that gives the bytes of :meth:`SearchSpace.apply` and ``c_config``.

    Only for tuned fields that are plain numeric fields of a controller configuration, each its
    own C field.  It starts off: :meth:`check` switches it on once a whole swarm built the slow
    way (every particle accepted) has exactly the bytes these rows give.  Each swarm is also
    checked as :meth:`SearchSpace.apply` checks a copy (``aia_ctrl_config_explain`` on the
    configuration with every field, at the base's own dt); a swarm with a particle refused there,
    or by the C core's ``aia_ctrl_init`` in the run, takes the slow path, which refuses it.
    """

    def __init__(self, space: SearchSpace, base: Any, sim: Mapping[str, Any]) -> None:
        self.space, self.base, self.sim = space, base, sim
        self.on = False
        self.names: list[str] | None = None
        is_pid = bool(getattr(base, "is_pid", False))
        if hasattr(base, "_replaced") and all(
                "." not in n and isinstance(getattr(base, n, None), float) and C_FIELD.get(n, n) is not None
                and (is_pid or n not in _PID_ONLY) for n in space.names):
            self.names = [str(C_FIELD.get(n, n)) for n in space.names]

    def _write(self, row: bytes, X: NDArray[np.float64], core: Any) -> np.ndarray:
        # n copies of the row's bytes, padding included (np.repeat of a struct dtype copies the fields only)
        rows = np.frombuffer(bytearray(row * X.shape[0]), dtype=_struct_dtype(core, "aia_ctrl_config"))
        assert self.names is not None
        for j, c_name in enumerate(self.names):
            rows[c_name] = X[:, j]
        return rows

    def of(self, X: NDArray[np.float64]) -> np.ndarray | None:
        """The rows of the swarm X, or None (the slow path)."""
        if not self.on or not np.all(np.isfinite(X)):
            return None
        proto = self.base.__dict__.get("_c_check")  # what SearchSpace.apply checks (the double build's struct)
        if proto is None:
            return None
        dbl = load("double")
        checks = np.ascontiguousarray(self._write(proto, X, dbl))
        ptr = dbl.ffi.cast("aia_ctrl_config *", dbl.ffi.from_buffer(checks))
        if any(ctrl_check(ptr + i, dbl) is not None for i in range(X.shape[0])):
            return None
        core = load(self.sim["precision"])
        return self._write(_config_row(core, self.base, float(self.sim["dt"])), X, core)

    def check(self, X: NDArray[np.float64], configs: Sequence[Any]) -> None:
        """Switch on if the rows of X are the bytes of `configs` (a swarm every particle of which was accepted)."""
        if self.on or self.names is None or not np.all(np.isfinite(X)):
            return
        core = load(self.sim["precision"])
        dt = float(self.sim["dt"])
        try:
            slow = b"".join(_config_row(core, c, dt) for c in configs)
            fast = self._write(_config_row(core, self.base, dt), X, core).tobytes()
        except ConfigError:
            return
        self.on = fast == slow and "_c_check" in self.base.__dict__


def tune(
    plant: Any,
    base_controller: Any,
    space: SearchSpace | Sequence[str] | None = None,
    objective: Objective | str = "itae",
    *,
    reference: Any = 100.0,
    t_end: float = 10.0,
    dt: float = 1e-3,
    substeps: int = 1,
    sensor: Any = None,
    scenarios: Sequence[tuple[Any, Any]] | None = None,
    combine: Literal["mean", "worst"] = "mean",
    scenario_weights: Sequence[float] | None = None,
    options: PSOOptions | None = None,
    rng: np.random.Generator | int | None = None,
    seed: int | None = None,
    progress: ProgressFactory | None = None,
    settle_band: float = 0.02,
    diverge_limit: float | None = None,
    precision: str = "double",
    desc: str = "tune",
    workers: int | None = None,
) -> TuneResult:
    """Tune the fields named in ``space`` of ``base_controller`` on ``plant`` by PSO.

    Parameters
    ----------
    plant : TransferFunction | StateSpace | PneumaticPlant
        The nominal plant.
    base_controller : PI | PID | AIA | NonlinearAIA
        Starting configuration; every field not tuned keeps its value.
    space : SearchSpace or list of str, optional
        Tuned fields and bounds, e.g. ``["kp=0:200", "ki=0:50"]``.  Default
        :func:`default_space` of the controller type.
    objective : Objective or str
        Cost per run (an objective name uses default options).
    reference : float or Reference
        Nominal reference (a number is a step from 0).
    t_end, dt, substeps, sensor, settle_band, diverge_limit, precision
        Simulation set-up, as in :func:`aiactl.simulate.simulate_batch`.
    scenarios : list of (plant, reference), optional
        Evaluate every particle on each of these (plant, reference) pairs --
        all ``n_particles * n_scenarios`` runs in one batch -- and merge the
        costs with ``combine``.  Default: the single scenario
        ``(plant, reference)``.  The first scenario is reported as the
        nominal one (``best_summary``, the TOML's plant and reference).
    combine : {"mean", "worst"}
        Mean (weighted by ``scenario_weights``) or worst case over scenarios.
    options : PSOOptions, optional
        Swarm size, iterations, variant, patience, ...
    rng, seed : Generator or int, optional
        Random source of the PSO: ``rng`` if given, else ``seed``, else
        ``options.seed``, else a fresh seed (drawn and recorded, so the run
        can be repeated).
    scenario_weights : sequence of float, optional
        Weights of the scenarios for ``combine="mean"`` (default equal).
    progress : callable, optional
        ``progress(total, desc)`` returning an object with
        ``update(n=1, postfix=str)`` and ``close()`` (e.g. ``aiactl.cli.Progress``);
        updated once per iteration with the best cost.
    desc : str
        Label of the progress bar.
    workers : int, optional
        Threads of each swarm's batch (:func:`~aiactl.simulate_batch`'s, default every core):
        the same result with any number.  1 keeps every batch on the calling thread, for
        several tunings run side by side (``aiactl.paper.table3.tune_table3``).

    Returns
    -------
    TuneResult

    Notes
    -----
    Each iteration builds the swarm's configurations by a list
    comprehension of ``dataclasses.replace`` (timed in ``build_time``) and
    simulates them in one ``simulate_batch`` call.  A configuration that the
    controller's validation rejects (e.g. a negative ``eta``) gets the
    objective's ``worst_cost`` without being simulated; so does a run that
    diverges or has a NaN metric.  Both are counted (``n_worst``,
    ``n_diverged``).  With the same seed two calls give bit-for-bit the
    same result.

    Examples
    --------
    >>> from aiactl import PI, TransferFunction
    >>> plant = TransferFunction([2.0], [0.5, 1.5, 1.0], input_unit="% duty")
    >>> res = tune(plant, PI(u_min=-100, u_max=100), ["kp=0:20", "ki=0:20"],
    ...            Objective("itae", max_overshoot=2.0), reference=50.0, t_end=5.0, dt=1e-2,
    ...            options=PSOOptions(n_particles=8, n_iterations=5, seed=1))
    >>> bool(0 <= res.best.kp <= 20 and 0 <= res.best.ki <= 20), res.n_evaluations
    (True, 48)
    >>> print(res.to_toml().splitlines()[0])
    # aiactl 0.1.0 tune: best pi configuration
    """
    t_start = time.perf_counter()
    objective, space = _objective_and_space(objective, space, base_controller)
    opts = PSOOptions() if options is None else options
    if combine not in ("mean", "worst"):
        raise ConfigError(f"combine must be 'mean' or 'worst', got {combine!r}")
    reference = as_reference(reference)
    sensor = sensor if sensor is not None else Sensor()
    scen = _scenarios(plant, reference, scenarios, scenario_weights)
    sim = {"t_end": float(t_end), "dt": float(dt), "substeps": int(substeps), "sensor": sensor,
           "settle_band": float(settle_band), "diverge_limit": diverge_limit, "precision": precision,
           "workers": _check_workers(workers)}
    gen_or_seed, used_seed = _pso_seed(rng, seed, opts)
    base = base_controller
    f_batch = _SwarmCost(space, base, objective, scen, combine, scenario_weights, sim)
    bar = progress(opts.n_iterations + 1, desc) if progress is not None else None

    def callback(k: int, best: float) -> None:
        if bar is not None:
            bar.update(1, postfix=f"best {best:.6g}")

    try:
        res = pso_minimize(f_batch, space.lower, space.upper, opts, scale=space.scales,
                           names=space.names, callback=callback, rng=gen_or_seed)
    finally:
        if bar is not None:
            bar.close()
    try:
        best = space.apply(base, res.best_x)
    except ValueError as exc:  # every particle was refused by the controller's validation
        raise ConfigError(
            f"no valid configuration was found: the controller refused every particle "
            f"({exc}); narrow the bounds ({', '.join(str(s) for s in space.specs)})"
        ) from None
    # the best and the starting configuration: cost over the scenarios, and
    # summary in the nominal scenario (two more runs per scenario, one batch)
    ends, ends_summary, _ = evaluate_configs([best, base], objective, scen, combine_how=combine,
                                             weights=scenario_weights, fallback=base, sim=sim)
    best_summary, start_summary = (
        {k: (bool(v[i]) if np.asarray(v).dtype == bool else float(v[i]))
         for k, v in ends_summary.items()}
        for i in (0, 1)
    )
    wall = time.perf_counter() - t_start
    simulation = {k: v for k, v in sim.items() if k not in ("sensor", "workers")}
    return TuneResult(
        best=best,
        best_cost=float(res.best_cost),
        base=base,
        pso=res,
        objective=objective,
        space=space,
        n_evaluations=res.n_evaluations,
        n_runs=res.n_evaluations * len(scen),
        n_diverged=np.array(f_batch.n_div, dtype=np.int64),
        n_worst=np.array(f_batch.n_worst, dtype=np.int64),
        wall_time=wall,
        build_time=f_batch.timers["build"],
        sim_time=f_batch.timers["sim"],
        seed=used_seed,
        best_summary=best_summary,
        start_cost=float(ends[1]),
        start_summary=start_summary,
        plant=scen[0][0],
        reference=scen[0][1],
        sensor=sensor,
        scenarios=scen,
        combine=combine,
        simulation=simulation,
    )


def space_from(params: Sequence[str] | None, controller: Any) -> SearchSpace:
    """Search space from ``--param`` strings, or the controller's default.

    Bad syntax or an unknown field raises :class:`ConfigError` naming the
    parameter and the accepted syntax / the tunable fields.
    """
    if not params:
        return default_space(controller)
    specs: list[ParamSpec] = []

    for text in params:
        try:
            specs.append(parse_param(text))
        except ValueError as exc:
            raise ConfigError(str(exc), "--param") from None
    try:
        space = SearchSpace(tuple(specs))
    except ValueError as exc:
        raise ConfigError(str(exc), "--param") from None
    _check_space(space, controller)
    return space
