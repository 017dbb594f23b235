"""Sweep files: parsing, validation, and the inputs of run i (reproducible from (seed, i) alone).

The format is documented in ``docs/sweeps.md``.  In short::

    [sweep]                    # name, seed, samples, chunk, dt, t_end, ess_window, ...
    [plant] [reference] [sensor] [controller_defaults] [[controllers]]   # the base set-up,
                               # exactly as in an experiment file (docs/reproduction.md)
    [vary.plant]               # mass = { dist = "uniform", rel = 0.3 }, friction = {...},
                               # den = { dist = "normal", rel = 0.05 }, poles = {...}, ...
    [vary.step]                # size, start, direction; bounds = [lo, hi]
    [vary.sensor]              # quantum, noise_std, delay
    [vary.controllers."LABEL"] # any field of that controller

An axis is ``{ values = [...] }`` (a grid axis: the runs are the product of the
grid axes, times ``samples``) or ``{ dist = ..., ... }`` (a random axis, drawn
per run).  Random draws are a counter-based generator (SplitMix64 of the seed,
the axis and the index), so the values of run i depend on (seed, i) alone.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping, Sequence

import numpy as np
import scipy.special

from ..errors import ConfigError
from ..experiment.schema import _REQUIRED, Experiment, _Key, _Locator, _read_keys, parse_experiment
from ..plants import StateSpace, TransferFunction
from ..pneumatic import PneumaticPlant
from ..pneumatic_params import C_FIELDS
from ..references import Step
from ..simulate import Sensor
from .._toml import loads, read_text

__all__ = ["Axis", "SweepSpec", "RunInput", "RunBatch", "load_spec", "parse_spec", "uniforms", "DISTS"]

#: Distributions of a random axis.
DISTS: tuple[str, ...] = ("uniform", "normal", "loguniform", "choice")

_TOP = ("sweep", "plant", "reference", "sensor", "controller_defaults", "controllers", "vary")
_AXIS_KEYS = ("values", "dist", "low", "high", "rel", "mean", "std", "clip")
_LINEAR_AXES = ("num", "den", "poles", "zeros", "gain")
_STEP_AXES = ("size", "start", "direction")
_SENSOR_AXES = ("quantum", "noise_std", "delay")
#: Pneumatic friction factor: scales these three together (keeps f_static >= f_coulomb).
FRICTION_FIELDS = ("f_static", "f_coulomb", "c_viscous")
_TRUNC = 3.0  # normal draws are truncated at +-3 sigma


# ----------------------------------------------------------------------------- random numbers

_U64 = np.uint64


def _mix(z: np.ndarray) -> np.ndarray:
    """SplitMix64 finaliser (Steele, Lea & Flood 2014) on uint64 arrays (wrapping arithmetic)."""
    z = (z ^ (z >> _U64(30))) * _U64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> _U64(27))) * _U64(0x94D049BB133111EB)
    return z ^ (z >> _U64(31))


def _key(seed: int, stream: int, slot: int) -> np.ndarray:
    a = np.array([seed & 0xFFFFFFFFFFFFFFFF], dtype=np.uint64)
    b = np.array([(stream * 0x100000001B3 + slot * 0x9E3779B1 + 1) & 0xFFFFFFFFFFFFFFFF], dtype=np.uint64)
    return _mix(a ^ _mix(b))


def uniforms(seed: int, stream: int, slot: int, index: np.ndarray) -> np.ndarray:
    """Uniform numbers in [0, 1) for the given indices: a function of (seed, stream, slot, index) only.

    SplitMix64 is counter-based: the value at index i is the finaliser of
    ``key + (i + 1) * golden``, so any subset of runs is re-drawn exactly.
    """
    idx = np.asarray(index, dtype=np.uint64)
    with np.errstate(over="ignore"):
        z = _key(seed, stream, slot) + (idx + _U64(1)) * _U64(0x9E3779B97F4A7C15)
        z = _mix(z)
    return (z >> _U64(11)).astype(np.float64) * (1.0 / 9007199254740992.0)


def seed64(seed: int, stream: int, slot: int, index: np.ndarray) -> np.ndarray:
    """63-bit integer seeds (sensor noise) from (seed, stream, slot, index)."""
    idx = np.asarray(index, dtype=np.uint64)
    with np.errstate(over="ignore"):
        z = _mix(_key(seed, stream, slot) + (idx + _U64(1)) * _U64(0x9E3779B97F4A7C15))
    return (z >> _U64(1)).astype(np.int64)


#: A small sweep document (the parsed form of a sweep file) for the examples and for trying the
#: API: the paper's plant with a ±10 % spread of its denominator, one PI, four 2 s runs.
EXAMPLE_SWEEP: dict[str, Any] = {
    "sweep": {"name": "demo", "seed": 1, "samples": 4, "dt": 0.001, "t_end": 2.0},
    "plant": {"type": "preset", "preset": "ipa-paper"},
    "reference": {"type": "step", "initial": 0.0, "final": 10.0},
    "controllers": [{"label": "PI", "type": "pi", "kp": 27.0, "ki": 3.5}],
    "vary": {"plant": {"den": {"dist": "uniform", "rel": 0.1}}},
}


# ----------------------------------------------------------------------------- axes

@dataclass(frozen=True)
class Axis:
    """One varied quantity.

    Attributes
    ----------
    group : str
        'plant', 'step', 'sensor' or 'controller'.
    name : str
        Parameter name (``mass``, ``den``, ``size``, ``kp``, ...).
    values : tuple or None
        Grid values (``values = [...]``) or the options of ``dist = "choice"``.
    dist : str or None
        None for a grid axis, else one of ``aiactl.sweep.spec.DISTS``.
    low, high, rel, mean, std : float or None
        Distribution parameters: absolute bounds, a relative spread of the base
        value (uniform: ±rel, normal: σ = rel), or a normal's mean and σ.
    clip : tuple or None
        Bounds applied after drawing.
    where : str
        File, line and key (for messages).
    label : str
        The controller label of a controller axis ("" for the other groups).

    Examples
    --------
    A relative uniform spread of ±10 % around a base value of 2.0:

    >>> import numpy as np
    >>> from aiactl.sweep import Axis
    >>> ax = Axis("plant", "mass", None, "uniform", rel=0.1)
    >>> ax.draw(np.array([0.0, 0.5, 1.0]), base=2.0)
    array([1.8, 2. , 2.2])
    >>> [float(v) for v in ax.extremes(base=2.0)]
    [1.8, 2.2]
    """

    group: str
    name: str
    values: tuple[Any, ...] | None
    dist: str | None
    low: float | None = None
    high: float | None = None
    rel: float | None = None
    mean: float | None = None
    std: float | None = None
    clip: tuple[float, float] | None = None
    where: str = ""
    label: str = ""

    @property
    def grid(self) -> bool:
        """True for a grid axis (``values`` without ``dist``)."""
        return self.dist is None

    @property
    def relative(self) -> bool:
        """True when the draws are factors of the base value (``rel``)."""
        return self.rel is not None

    def draw(self, u: np.ndarray, base: float | None = None) -> np.ndarray:
        """Values of a random axis for uniform variates.

        Parameters
        ----------
        u : numpy.ndarray
            Uniform variates in [0, 1), one per value (the sweep draws them from
            (seed, run index)).
        base : float, optional
            The base value a relative axis (``rel``) multiplies; ignored otherwise.

        Returns
        -------
        numpy.ndarray
            Floats, or objects for ``dist = "choice"``; clipped to ``clip`` if given.

        Examples
        --------
        >>> import numpy as np
        >>> from aiactl.sweep import Axis
        >>> Axis("step", "size", None, "uniform", low=10.0, high=150.0).draw(np.array([0.0, 0.5]))
        array([10., 80.])
        """
        if self.dist == "choice":
            assert self.values is not None
            k = np.minimum((u * len(self.values)).astype(np.int64), len(self.values) - 1)
            return np.asarray(self.values, dtype=object)[k]
        if self.dist == "uniform":
            if self.rel is not None:
                x = 1.0 + self.rel * (2.0 * u - 1.0)
            else:
                x = self.low + (self.high - self.low) * u  # type: ignore[operator]
        elif self.dist == "loguniform":
            lo, hi = math.log(self.low), math.log(self.high)  # type: ignore[arg-type]
            x = np.exp(lo + (hi - lo) * u)
        else:  # normal, truncated at +-3 sigma by the inverse CDF
            p0 = scipy.special.ndtr(-_TRUNC)
            z = scipy.special.ndtri(p0 + (1.0 - 2.0 * p0) * u)
            x = 1.0 + self.rel * z if self.rel is not None else self.mean + self.std * z
        if self.rel is not None and base is not None:
            x = base * x
        if self.clip is not None:
            x = np.clip(x, self.clip[0], self.clip[1])
        return np.asarray(x, dtype=float)

    def extremes(self, base: float | None = None) -> list[Any]:
        """The smallest and largest values the axis can give (for validation).

        Parameters
        ----------
        base : float, optional
            The base value of a relative axis.

        Returns
        -------
        list
            Every value of a grid or choice axis, else the values at u = 0 and u → 1.
        """
        if self.values is not None:
            if self.dist is None or self.dist == "choice":
                return list(self.values)
        return list(self.draw(np.array([0.0, 1.0 - 2.0**-53]), base))


def _axis(group: str, name: str, t: Any, where: str, *, label: str = "") -> Axis:
    if not isinstance(t, Mapping):
        raise ConfigError("must be an inline table such as { dist = \"uniform\", rel = 0.1 } or "
                          "{ values = [1, 2] }", where)
    extra = [k for k in t if k not in _AXIS_KEYS]
    if extra:
        raise ConfigError(f"unknown key {extra[0]!r}; accepted: {list(_AXIS_KEYS)}", where)

    def num(k: str, **kw: Any) -> float | None:
        if k not in t:
            return None
        v = t[k]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
            raise ConfigError(f"{k} must be a finite number, got {v!r}", where)
        x = float(v)
        if kw.get("positive") and not x > 0:
            raise ConfigError(f"{k} must be > 0, got {x:g}", where)
        return x

    dist = t.get("dist")
    values = t.get("values")
    if values is not None:
        if not isinstance(values, list) or not values:
            raise ConfigError("values must be a non-empty list (zero samples)", where)
        values = tuple(values)
    if dist is None:
        if values is None:
            raise ConfigError("give values = [...] (a grid axis) or dist = one of " + str(list(DISTS)), where)
        if len(t) > 1:
            raise ConfigError(f"a grid axis takes only values, got {sorted(t)}", where)
        return Axis(group, name, values, None, where=where, label=label)
    if dist not in DISTS:
        raise ConfigError(f"dist must be one of {list(DISTS)}, got {dist!r}", where)
    clip = None
    if "clip" in t:
        c = t["clip"]
        if (not isinstance(c, list) or len(c) != 2 or any(isinstance(x, bool) or not isinstance(x, (int, float))
                                                          for x in c) or not c[0] < c[1]):
            raise ConfigError(f"clip must be [low, high] with low < high, got {c!r}", where)
        clip = (float(c[0]), float(c[1]))
    if dist == "choice":
        if values is None or set(t) - {"dist", "values"}:
            raise ConfigError("dist = \"choice\" takes values = [...] only", where)
        return Axis(group, name, values, "choice", where=where, label=label)
    if values is not None:
        raise ConfigError(f"values go with a grid axis or dist = \"choice\", not dist = {dist!r}", where)
    rel, low, high, mean, std = num("rel", positive=True), num("low"), num("high"), num("mean"), num("std")
    if dist in ("uniform", "loguniform"):
        if dist == "uniform" and rel is not None:
            if low is not None or high is not None:
                raise ConfigError("give rel (a relative spread) or low and high, not both", where)
        else:
            if low is None or high is None or not low < high:
                raise ConfigError(f"dist = {dist!r} needs low < high" + (" (or rel)" if dist == "uniform" else ""),
                                  where)
            if dist == "loguniform" and not low > 0:
                raise ConfigError("dist = \"loguniform\" needs low > 0", where)
        if mean is not None or std is not None:
            raise ConfigError(f"mean and std go with dist = \"normal\", not {dist!r}", where)
    else:  # normal
        if rel is None and (mean is None or std is None):
            raise ConfigError("dist = \"normal\" needs rel (σ relative to the base value) or mean and std", where)
        if rel is not None and (mean is not None or std is not None):
            raise ConfigError("give rel or mean and std, not both", where)
        if std is not None and not std > 0:
            raise ConfigError(f"std must be > 0, got {std:g}", where)
        if low is not None or high is not None:
            raise ConfigError("a normal axis is bounded with clip = [low, high]", where)
    return Axis(group, name, None, dist, low, high, rel, mean, std, clip, where, label)


# ----------------------------------------------------------------------------- the spec

@dataclass(frozen=True)
class RunInput:
    """Everything one run needs, and the varied inputs as table columns.

    Parameters
    ----------
    index : int
        Run index in the sweep (the table's ``run`` column).
    scenario : int
        Scenario index (plant, step and sensor draw); every controller runs every scenario.
    label : str
        Controller label.
    plant : object
        The plant of the run (``aiactl.plants.Plant`` or ``aiactl.pneumatic.PneumaticPlant``).
    controller : object
        The controller configuration (``aiactl.PI``, ``aiactl.AIA``, ...).
    reference : aiactl.references.Step
        The step of the run.
    sensor : aiactl.Sensor
        Quantisation, noise (with the run's seed) and delay.
    inputs : Mapping[str, object]
        The drawn values, keyed by table column (``plant.mass``, ``step.size``, ...).

    Examples
    --------
    >>> import aiactl.sweep as sw
    >>> spec = sw.parse_spec(sw.EXAMPLE_SWEEP)      # 4 runs of 2 s, see EXAMPLE_SWEEP
    >>> r = spec.runs([2])[0]
    >>> r.index, r.label, sorted(r.inputs)[:2]
    (2, 'PI', ['plant.den[0]', 'plant.den[1]'])
    """

    index: int
    scenario: int
    label: str
    plant: Any
    controller: Any
    reference: Step
    sensor: Sensor
    inputs: Mapping[str, Any]


@dataclass(frozen=True, eq=False)
class SweepSpec:
    """A validated sweep file (format in docs/sweeps.md); build it with :func:`load_spec` or :func:`parse_spec`.

    Parameters
    ----------
    name, title, description : str
        From the ``[sweep]`` table.
    seed : int
        Seed of every draw: run i's inputs depend on (seed, i) only.
    samples : int
        Monte Carlo scenarios per grid point of the scenario axes.
    chunk : int
        Runs per chunk (the unit of parallel work, of the chunk files and of ``--resume``).
    ess_window : float
        Length in s of the last part of the run over which the hunting figures are taken.
    worst : int
        Worst runs per controller written by the report.
    base : aiactl.experiment.Experiment
        The base set-up (plant, reference, horizon, sensor, controllers).
    plant_axes, step_axes, sensor_axes : tuple of Axis
        The varied plant, step and sensor quantities.
    ctrl_axes : Mapping[str, tuple of Axis]
        Varied controller fields, by controller label.
    bounds : tuple of float or None
        The stroke ``[low, high]`` steps must stay within.
    source : str
        The file name (for messages).
    text : str
        The file's text (for line numbers in messages).
    digest : str
        SHA-256 of the text (``--resume`` refuses a different file).

    Examples
    --------
    >>> import aiactl.sweep as sw
    >>> spec = sw.parse_spec(sw.EXAMPLE_SWEEP)      # 4 runs of 2 s, see EXAMPLE_SWEEP
    >>> spec.n_runs, spec.n_chunks, spec.dt, spec.t_end
    (4, 1, 0.001, 2.0)
    >>> spec.chunk_range(0)
    range(0, 4)
    """

    name: str
    title: str
    description: str
    seed: int
    samples: int
    chunk: int
    ess_window: float
    worst: int
    base: Experiment
    plant_axes: tuple[Axis, ...]
    step_axes: tuple[Axis, ...]
    sensor_axes: tuple[Axis, ...]
    ctrl_axes: Mapping[str, tuple[Axis, ...]]
    bounds: tuple[float, float] | None
    source: str
    text: str
    digest: str = field(default="")

    # -- sizes ---------------------------------------------------------------
    @property
    def labels(self) -> list[str]:
        """Controller labels in file order."""
        return self.base.labels

    @property
    def dt(self) -> float:
        """Control period in s."""
        return self.base.dt

    @property
    def t_end(self) -> float:
        """Horizon of every run in s."""
        return self.base.t_end

    def _scen_axes(self) -> tuple[Axis, ...]:
        return self.plant_axes + self.step_axes + self.sensor_axes

    def _scen_sizes(self) -> list[int]:
        return [len(a.values) for a in self._scen_axes() if a.grid]  # type: ignore[arg-type]

    def _ctrl_sizes(self, label: str) -> list[int]:
        return [len(a.values) for a in self.ctrl_axes.get(label, ()) if a.grid]  # type: ignore[arg-type]

    @property
    def n_scenarios(self) -> int:
        """Scenarios (plant, step, sensor): the grid points times ``samples``."""
        return math.prod(self._scen_sizes()) * self.samples

    @property
    def block(self) -> int:
        """Runs per scenario: one per controller and controller grid point."""
        return sum(math.prod(self._ctrl_sizes(c)) for c in self.labels)

    @property
    def n_runs(self) -> int:
        """Runs in the sweep: scenarios times runs per scenario."""
        return self.n_scenarios * self.block

    @property
    def n_chunks(self) -> int:
        """Chunks of ``chunk`` runs (the last may be shorter)."""
        return (self.n_runs + self.chunk - 1) // self.chunk

    def chunk_range(self, k: int) -> range:
        """Run indices of a chunk.

        Parameters
        ----------
        k : int
            Chunk index, 0 … ``n_chunks`` − 1.

        Returns
        -------
        range
        """
        return range(k * self.chunk, min(self.n_runs, (k + 1) * self.chunk))

    def input_columns(self) -> list[str]:
        """Names of the varied-input columns of the table, in order."""
        cols: list[str] = []
        for a in self.plant_axes:
            cols += self._plant_cols(a)
        cols += [f"step.{a.name}" for a in self.step_axes]
        cols += [f"sensor.{a.name}" for a in self.sensor_axes]
        seen: set[str] = set()
        for lab in self.labels:
            for a in self.ctrl_axes.get(lab, ()):
                if f"ctrl.{a.name}" not in seen:
                    seen.add(f"ctrl.{a.name}")
                    cols.append(f"ctrl.{a.name}")
        return cols

    def _plant_cols(self, a: Axis) -> list[str]:
        if a.name in ("num", "den"):
            n = len(getattr(self.base.plant, a.name))
            return [f"plant.{a.name}[{j}]" for j in range(n)]
        if a.name in ("poles", "zeros"):
            n = len(self._roots(a.name))
            return [f"plant.{a.name[:-1]}[{j}]" for j in range(n)]
        return [f"plant.{a.name}"]

    def _roots(self, which: str) -> np.ndarray:
        p = self.base.plant
        return np.roots(p.den if which == "poles" else p.num)

    # -- the inputs of runs ----------------------------------------------------
    def runs(self, indices: Sequence[int] | range) -> list[RunInput]:
        """The inputs of the given runs (any subset, any order: each depends on (seed, index) only).

        Parameters
        ----------
        indices : sequence of int or range
            Run indices, 0 … ``n_runs`` − 1.

        Returns
        -------
        list of RunInput

        Raises
        ------
        aiactl.ConfigError
            An index is out of range.
        """
        b = self.batch(indices)
        out = []
        for j, i in enumerate(b.index.tolist()):
            ci = int(b.ctrl[j])
            cv = b.ctrl_changes(j)
            inputs: dict[str, Any] = {k: _py(v[j]) for k, v in b.inputs.items()}
            inputs.update({f"ctrl.{k}": v for k, v in cv.items()})
            out.append(RunInput(i, int(b.scenario[j]), self.labels[ci], b.plants[j], self.config(i, ci, cv),
                                b._reference(j), b._sensor(j), inputs))
        return out

    def config(self, index: int, ci: int, changes: Mapping[str, Any]) -> Any:
        """The validated controller configuration of a run (the base one with the run's changes).

        Parameters
        ----------
        index : int
            Run index (for the message).
        ci : int
            The controller's position in the file (``labels[ci]``).
        changes : Mapping[str, object]
            The run's values of the varied fields (:meth:`RunBatch.ctrl_changes`).

        Returns
        -------
        PI | PID | AIA | NonlinearAIA

        Raises
        ------
        aiactl.ConfigError
            The controller rejects the values: the message names the run, the field and the
            ``[vary.controllers."LABEL"]`` table.

        Examples
        --------
        >>> import aiactl.sweep as sw
        >>> spec = sw.parse_spec(sw.EXAMPLE_SWEEP)      # 4 runs of 2 s, see EXAMPLE_SWEEP
        >>> spec.config(0, 0, {"kp": 30.0}).kp
        30.0
        """
        cfg = self.base.controllers[ci].config
        if not changes:
            return cfg
        lab = self.labels[ci]
        try:
            return cfg.replace(**changes)
        except (ConfigError, TypeError) as exc:
            axes = self.ctrl_axes[lab]
            raise ConfigError(f"run {index}: controller {lab!r} rejects {dict(changes)}: {exc}",
                              axes[0].where) from None

    def batch(self, indices: Sequence[int] | range | np.ndarray) -> "RunBatch":
        """The inputs of the given runs as arrays, one entry per run (no object per run).

        The same values as :meth:`runs` (which is built on it); the controller
        configurations are left as the base configuration and the run's changes
        (:meth:`RunBatch.ctrl_changes`), to be validated by the C core per run.

        Parameters
        ----------
        indices : sequence of int, range or numpy.ndarray
            Run indices, 0 … ``n_runs`` − 1.

        Returns
        -------
        RunBatch

        Raises
        ------
        aiactl.ConfigError
            An index is out of range, or a drawn step or sensor value is invalid.

        Examples
        --------
        >>> import aiactl.sweep as sw
        >>> spec = sw.parse_spec(sw.EXAMPLE_SWEEP)      # 4 runs of 2 s, see EXAMPLE_SWEEP
        >>> b = spec.batch(range(4))
        >>> len(b), b.inputs["plant.den[0]"].shape
        (4, (4,))
        """
        idx = np.asarray(indices if isinstance(indices, np.ndarray) else list(indices), dtype=np.int64)
        if idx.size and (idx.min() < 0 or idx.max() >= self.n_runs):
            raise ConfigError(f"run index out of range 0..{self.n_runs - 1}")
        B = self.block
        scen = idx // B
        off = idx % B
        sv = self._scenario_values(scen)
        owners = self._owners()
        ctrl = (np.searchsorted(owners[1], off, side="right") - 1).astype(np.int64) if idx.size \
            else np.zeros(0, np.int64)
        plants, inputs = self._plants(sv, idx.size)
        ini, fin, scols = self._steps(sv, idx.size)
        inputs.update(scols)
        sens, ncols = self._sensors(sv, idx.size)
        inputs.update(ncols)
        rows, changes = self._ctrl_arrays(idx, off, ctrl, owners)
        return RunBatch(idx, scen, ctrl, plants, ini, fin, sens, inputs, rows, changes, self.base.reference,
                        self.base.sensor)

    def _owners(self) -> tuple[np.ndarray, np.ndarray]:
        """(controller position, first offset) of each controller's runs in a block of runs: offset
        o belongs to the controller ``ci[j]`` with the largest ``start[j] <= o`` (its grid point is
        ``o - start[j]``, decoded by :func:`_grid_index`)."""
        sizes = [math.prod(self._ctrl_sizes(lab)) for lab in self.labels]
        start = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
        return np.arange(len(self.labels), dtype=np.int64), start

    def _scenario_values(self, scen: np.ndarray) -> dict[str, np.ndarray]:
        axes = self._scen_axes()
        gpt = scen // self.samples
        sizes = self._scen_sizes()
        vals: dict[str, np.ndarray] = {}
        gi = 0
        for slot, a in enumerate(axes):
            key = f"{a.group}.{a.name}"
            if a.grid:
                col = np.asarray(a.values, dtype=object)
                vals[key] = col[_grid_index(gpt, sizes, gi)]
                gi += 1
            else:
                n = self._n_draws(a)
                base = self._base_value(a)
                if n == 1:
                    vals[key] = a.draw(uniforms(self.seed, 0, slot * 64, scen), base)
                else:
                    vals[key] = np.stack([a.draw(uniforms(self.seed, 0, slot * 64 + k, scen), 1.0 if a.rel else None)
                                          for k in range(n)], axis=1)
        noisy = self.base.sensor.noise_std > 0 or any(a.name == "noise_std" for a in self.sensor_axes)
        if noisy:
            vals["sensor.seed"] = seed64(self.seed, 0, 10_000, scen)
        return vals

    def _ctrl_arrays(self, idx: np.ndarray, off: np.ndarray, ctrl: np.ndarray, owners: tuple[np.ndarray, np.ndarray]
                     ) -> tuple[dict[int, np.ndarray], dict[int, dict[str, np.ndarray]]]:
        """Per controller with varied fields: the positions of its runs, and each field's values there."""
        rows_of: dict[int, np.ndarray] = {}
        changes: dict[int, dict[str, np.ndarray]] = {}
        for ci, lab in enumerate(self.labels):
            axes = self.ctrl_axes.get(lab, ())
            if not axes:
                continue
            rows = np.flatnonzero(ctrl == ci)
            if not rows.size:
                continue
            sel = idx[rows]
            base_cfg = self.base.controllers[ci].config
            vals: dict[str, np.ndarray] = {}
            gi = 0
            local = off[rows] - owners[1][ci]
            sizes = self._ctrl_sizes(lab)
            for slot, a in enumerate(axes):
                if a.grid:
                    col = np.asarray(a.values, dtype=object)
                    vals[a.name] = col[_grid_index(local, sizes, gi)]
                    gi += 1
                else:
                    vals[a.name] = a.draw(uniforms(self.seed, 1 + ci, slot, sel), getattr(base_cfg, a.name, None)
                                          if a.rel else None)
            rows_of[ci] = rows
            changes[ci] = vals
        return rows_of, changes

    def _n_draws(self, a: Axis) -> int:
        if a.group == "plant" and a.name in ("num", "den"):
            return len(getattr(self.base.plant, a.name))
        if a.group == "plant" and a.name in ("poles", "zeros"):
            return len(self._roots(a.name))
        return 1

    def _base_value(self, a: Axis) -> float | None:
        if not a.relative:
            return None
        if a.group == "plant":
            p = self.base.plant
            if a.name in ("gain", "friction"):
                return 1.0
            if isinstance(p, PneumaticPlant):
                return float(getattr(p.params, a.name))
        if a.group == "sensor":
            return float(getattr(self.base.sensor, a.name))
        if a.group == "step":
            r = self.base.reference
            return {"size": abs(r.r_final - r.r_initial), "start": r.r_initial}.get(a.name)
        return None

    def _plant(self, sv: Mapping[str, Any], cache: dict) -> tuple[Any, dict[str, Any]]:
        base = self.base.plant
        if not self.plant_axes:
            return base, {}
        cols: dict[str, Any] = {}
        if isinstance(base, PneumaticPlant):
            ch: dict[str, float] = {}
            fric = 1.0
            for a in self.plant_axes:
                v = float(sv[f"plant.{a.name}"])
                cols[f"plant.{a.name}"] = v
                if a.name == "friction":
                    fric = v
                else:
                    ch[a.name] = v
            if fric != 1.0:
                for f in FRICTION_FIELDS:
                    ch[f] = ch.get(f, getattr(base.params, f)) * fric
            key = tuple(sorted(ch.items()))
            if key not in cache:
                cache[key] = dataclasses.replace(base, params=base.params.replace(**ch))
            return cache[key], cols
        num = np.array(base.num, dtype=float)
        den = np.array(base.den, dtype=float)
        for a in self.plant_axes:
            v = sv[f"plant.{a.name}"]
            if a.name in ("num", "den"):
                f = np.asarray(v, dtype=float)  # type: ignore[assignment]
                tgt = num if a.name == "num" else den
                tgt *= f
                for j, x in enumerate(tgt):
                    cols[f"plant.{a.name}[{j}]"] = float(x)
            elif a.name in ("poles", "zeros"):
                f = np.asarray(v, dtype=float)  # type: ignore[assignment]
                roots = _scale_roots(self._roots(a.name), f)  # type: ignore[arg-type]
                lead = num[0] if a.name == "zeros" else den[0]
                poly = lead * np.real(np.poly(roots))
                if a.name == "zeros":
                    num = poly
                else:
                    den = poly
                for j, x in enumerate(f):
                    cols[f"plant.{a.name[:-1]}[{j}]"] = float(x)
            elif a.name == "gain":
                num = num * float(v)
                cols["plant.gain"] = float(v)
        key = (tuple(num), tuple(den))
        if key not in cache:
            cache[key] = TransferFunction(tuple(num), tuple(den), name=base.name, input_unit=base.input_unit,
                                          output_unit=base.output_unit)
        return cache[key], cols

    def _plants(self, sv: Mapping[str, np.ndarray], n: int) -> tuple[list[Any], dict[str, np.ndarray]]:
        """The plant of each run (one object per distinct plant) and the plant input columns."""
        if not self.plant_axes:
            return [self.base.plant] * n, {}
        cache: dict[tuple, Any] = {}
        plants = []
        rows: list[dict[str, Any]] = []
        for j in range(n):
            p, cols = self._plant({k: v[j] for k, v in sv.items()}, cache)
            plants.append(p)
            rows.append(cols)
        names = list(rows[0]) if rows else [c for a in self.plant_axes for c in self._plant_cols(a)]
        return plants, {k: np.array([r[k] for r in rows], dtype=float) for k in names}

    def _steps(self, sv: Mapping[str, np.ndarray], n: int) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        """Start and target of each run's step (kept in the stroke), and the step input columns.

        The operations of one run, on arrays: the start moves, never the size.
        """
        r = self.base.reference
        cols: dict[str, np.ndarray] = {}
        if not self.step_axes:
            return np.full(n, float(r.r_initial)), np.full(n, float(r.r_final)), cols
        up = np.full(n, r.r_final >= r.r_initial)
        size = np.full(n, abs(r.r_final - r.r_initial))
        start = np.full(n, float(r.r_initial))
        if "step.size" in sv:
            size = np.asarray(sv["step.size"], dtype=float)
            cols["step.size"] = size
        if "step.direction" in sv:
            d = np.array([str(x) for x in sv["step.direction"]], dtype=object)
            up = d == "up"
            cols["step.direction"] = d
        if "step.start" in sv:
            start = np.asarray(sv["step.start"], dtype=float)
            cols["step.start"] = start
        if self.bounds is not None:
            lo, hi = self.bounds
            # min(max(start, lo), hi) of Python floats, exactly (including which zero)
            start = np.where(lo > start, lo, start)
            start = np.where(hi < start, hi, start)
            start = np.where(up & (start + size > hi), hi - size, start)
            start = np.where(~up & (start - size < lo), lo + size, start)
        final = np.where(up, start + size, start - size)
        bad = ~(np.isfinite(start) & np.isfinite(final) & (final != start))
        if bad.any():  # the message of the run's Step
            j = int(np.argmax(bad))
            Step(final=float(final[j]), initial=float(start[j]), t_step=r.t_step)
        return start, final, cols

    def _sensors(self, sv: Mapping[str, np.ndarray], n: int) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
        """The sensor of each run as columns (quantum, noise_std, delay, seed), and its input columns."""
        s = self.base.sensor
        cols: dict[str, np.ndarray] = {}
        out = {"quantum": np.full(n, s.quantum), "noise_std": np.full(n, s.noise_std),
               "delay": np.full(n, s.delay, dtype=np.int64), "seed": np.full(n, s.seed, dtype=np.uint64)}
        for a in self.sensor_axes:
            v = sv[f"sensor.{a.name}"]
            if a.name == "delay":  # whole numbers of samples (checked at parsing: no fractional delay)
                x = np.array([int(d) for d in v], dtype=np.int64)
                for d in np.unique(x):  # Sensor's rule and message, once per distinct value
                    Sensor(delay=int(d))
            else:
                x = np.asarray(v, dtype=float)
                bad = ~(np.isfinite(x) & (x >= 0))
                if bad.any():
                    Sensor(**{a.name: float(x[np.argmax(bad)])})  # type: ignore[arg-type]
            out[a.name] = x
            cols[f"sensor.{a.name}"] = x
        if "sensor.seed" in sv:
            out["seed"] = np.asarray(sv["sensor.seed"]).astype(np.uint64)
        return out, cols


@dataclass(frozen=True, eq=False)
class RunBatch:
    """The inputs of a set of runs as arrays (:meth:`SweepSpec.batch`), one entry per run.

    Parameters
    ----------
    index, scenario : numpy.ndarray
        Run and scenario indices (int64).
    ctrl : numpy.ndarray
        Position of each run's controller in the file (``SweepSpec.labels``).
    plants : list
        The plant of each run (runs with the same plant share one object).
    r_initial, r_final : numpy.ndarray
        Start and target of each run's step.
    sensor : Mapping[str, numpy.ndarray]
        ``quantum``, ``noise_std``, ``delay`` (int64) and ``seed`` (uint64) of each run.
    inputs : Mapping[str, numpy.ndarray]
        The drawn plant, step and sensor values by table column (floats; ``step.direction``
        strings).
    ctrl_rows : Mapping[int, numpy.ndarray]
        For each controller with varied fields, the positions of its runs in the batch.
    ctrl_values : Mapping[int, Mapping[str, numpy.ndarray]]
        For each such controller, each varied field's values at those positions (floats, or
        objects for grid and choice axes).
    base_reference : object
        The sweep's reference (the runs' reference when no step is varied).
    base_sensor : aiactl.Sensor
        The sweep's sensor.

    Examples
    --------
    >>> import aiactl.sweep as sw
    >>> spec = sw.parse_spec(sw.EXAMPLE_SWEEP)      # 4 runs of 2 s, see EXAMPLE_SWEEP
    >>> b = spec.batch([3, 1])
    >>> b.index.tolist(), float(b.r_final[0]), b.ctrl_changes(0)
    ([3, 1], 10.0, {})
    """

    index: np.ndarray
    scenario: np.ndarray
    ctrl: np.ndarray
    plants: list[Any]
    r_initial: np.ndarray
    r_final: np.ndarray
    sensor: Mapping[str, np.ndarray]
    inputs: Mapping[str, np.ndarray]
    ctrl_rows: Mapping[int, np.ndarray]
    ctrl_values: Mapping[int, Mapping[str, np.ndarray]]
    base_reference: Any
    base_sensor: Sensor

    def __len__(self) -> int:
        return int(self.index.size)

    @property
    def varies_step(self) -> bool:
        """True when a step is drawn per run (else every run has the base reference)."""
        return any(k.startswith("step.") for k in self.inputs)

    def ctrl_changes(self, j: int) -> dict[str, Any]:
        """The varied controller fields of the run at position j, as Python values.

        Parameters
        ----------
        j : int
            Position in the batch.

        Returns
        -------
        dict
            Field name -> value (empty when the run's controller has no varied field).
        """
        ci = int(self.ctrl[j])
        rows = self.ctrl_rows.get(ci)
        if rows is None:
            return {}
        k = int(np.searchsorted(rows, j))
        return {name: _py(v[k]) for name, v in self.ctrl_values[ci].items()}

    def _reference(self, j: int) -> Any:
        """The reference of the run at position j (a Step, or the base reference)."""
        if not self.varies_step:
            return self.base_reference
        return Step(final=float(self.r_final[j]), initial=float(self.r_initial[j]), t_step=self.base_reference.t_step)

    def _sensor(self, j: int) -> Sensor:
        """The sensor of the run at position j."""
        s = self.base_sensor
        ch: dict[str, Any] = {}
        for k in ("quantum", "noise_std", "delay"):
            if f"sensor.{k}" in self.inputs:
                ch[k] = int(self.sensor[k][j]) if k == "delay" else float(self.sensor[k][j])
        if int(self.sensor["seed"][j]) != s.seed or ch:
            ch["seed"] = int(self.sensor["seed"][j])
        return dataclasses.replace(s, **ch) if ch else s


def _grid_index(point: np.ndarray, sizes: Sequence[int], j: int) -> np.ndarray:
    """Index along grid axis j of grid points numbered as ``itertools.product`` lists them (the last
    axis fastest): the grid is indexed, never built."""
    inner = math.prod(sizes[j + 1:])
    return (np.asarray(point, dtype=np.int64) // inner) % sizes[j]


def _py(x: Any) -> Any:
    """A NumPy scalar as the Python value (float, int or str); anything else unchanged."""
    return x.item() if hasattr(x, "item") else x


def _scale_roots(roots: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Roots scaled by factors; a complex pair shares the factor of its first member."""
    out = roots.astype(complex).copy()
    used = np.zeros(len(out), bool)
    for j, r in enumerate(roots):
        if used[j]:
            continue
        out[j] = r * f[j]
        used[j] = True
        if abs(np.imag(r)) > 0:
            for k in range(j + 1, len(roots)):
                if not used[k] and abs(roots[k] - np.conj(r)) <= 1e-9 * abs(r):
                    out[k] = np.conj(out[j])
                    used[k] = True
                    break
    return out


# ----------------------------------------------------------------------------- parsing

def load_spec(path: str | Path) -> SweepSpec:
    """Read and validate a sweep file.

    Parameters
    ----------
    path : str or Path
        The TOML sweep file (docs/sweeps.md).

    Returns
    -------
    SweepSpec

    Raises
    ------
    aiactl.ConfigError
        A bad file, key or value: the message names the file, line and key.

    Examples
    --------
    >>> import aiactl.sweep as sw
    >>> spec = sw.load_spec("experiments/sweeps/paper-spread.toml")   # doctest: +SKIP
    >>> sw.load_spec("missing.toml")
    Traceback (most recent call last):
    ...
    aiactl...ConfigError: ...missing.toml...
    """
    p = Path(path)
    text = read_text(p, "sweep file")
    return parse_spec(loads(text, str(p)), str(p), text)


def parse_spec(doc: Mapping[str, Any], source: str = "<sweep>", text: str = "") -> SweepSpec:
    """Validate a parsed sweep document (the tables of a sweep file, as a mapping).

    Parameters
    ----------
    doc : Mapping[str, object]
        The parsed TOML (``[sweep]``, ``[plant]``, ``[reference]``, ``[[controllers]]``, ``[vary.*]``).
    source : str
        Name used in messages (the file name).
    text : str
        The file's text, so messages can give line numbers.

    Returns
    -------
    SweepSpec
        The validated sweep (its ``source`` and ``text`` are the arguments).

    Raises
    ------
    aiactl.ConfigError
        Naming the key (and the line, when `text` is given).

    Examples
    --------
    >>> import aiactl.sweep as sw
    >>> spec = sw.parse_spec(sw.EXAMPLE_SWEEP)      # 4 runs of 2 s, see EXAMPLE_SWEEP
    >>> spec.n_runs
    4
    >>> sw.parse_spec({"sweep": {"name": "x"}, "plant": {"type": "preset", "preset": "ipa-paper"},
    ...                "typo": {}})
    Traceback (most recent call last):
    ...
    aiactl...ConfigError: <sweep>: [typo]: unknown table or key 'typo'...
    """
    loc = _Locator(text, source)
    extra = [k for k in doc if k not in _TOP]
    if extra:
        raise ConfigError(f"unknown table or key {extra[0]!r}; accepted tables: {['[' + t + ']' for t in _TOP]}",
                          loc.where(extra[0]))
    if "sweep" not in doc or not isinstance(doc["sweep"], Mapping):
        raise ConfigError("missing table [sweep]", source)
    sw = _sweep_table(doc["sweep"], loc)
    base = _base_experiment(doc, sw, loc, source, text)
    vary = doc.get("vary", {})
    if not isinstance(vary, Mapping):
        raise ConfigError("must be a table [vary]", loc.where("vary"))
    badv = [k for k in vary if k not in ("plant", "step", "sensor", "controllers")]
    if badv:
        raise ConfigError(f"unknown table [vary.{badv[0]}]; accepted: [vary.plant], [vary.step], [vary.sensor], "
                          "[vary.controllers.\"LABEL\"]", loc.where("vary." + badv[0]))
    plant_axes = _plant_axes(vary.get("plant") or {}, base, loc)
    bounds, step_axes = _step_axes(dict(vary.get("step") or {}), base, loc)
    sensor_axes = _sensor_axes(vary.get("sensor") or {}, loc)
    ctrl_axes = _ctrl_axes(vary.get("controllers") or {}, base, loc)
    spec = SweepSpec(name=base.name, title=str(sw.get("title", base.name)), description=str(sw["description"]),
                     seed=sw["seed"], samples=sw["samples"], chunk=sw["chunk"], ess_window=float(sw["ess_window"]),
                     worst=sw["worst"], base=base,
                     plant_axes=tuple(plant_axes), step_axes=tuple(step_axes), sensor_axes=tuple(sensor_axes),
                     ctrl_axes=ctrl_axes, bounds=bounds, source=source, text=text)
    _check_extremes(spec)
    digest = hashlib.sha256(repr((text if text else repr(doc))).encode()).hexdigest()[:16]
    return dataclasses.replace(spec, digest=digest)


def _integer(low: int, what: str = "") -> Callable[[Any, str], int]:
    def read(v: Any, src: str) -> int:
        if isinstance(v, bool) or not isinstance(v, int) or v < low:
            raise ConfigError(f"must be an integer >= {low}, got {v!r}" + what, src)
        return v
    return read


def _positive(v: Any, src: str) -> Any:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
        raise ConfigError(f"must be a finite number > 0, got {v!r}", src)
    return v


def _as_given(v: Any, src: str) -> Any:
    """A value passed on as it is (checked by the experiment's key table)."""
    return v


#: The keys of ``[sweep]``, in the order of the accepted list; ``substeps``, ``settle_band``,
#: ``diverge_limit`` and ``precision`` are checked as the experiment's keys.
_SWEEP: tuple[_Key, ...] = (
    _Key("name", "string", lambda v, src: _name(v, src), _REQUIRED, "identifier (file names)"),
    _Key("title", "string", _as_given, doc="human title; default the name"),
    _Key("description", "string", _as_given, "", "free text"),
    _Key("seed", "integer >= 0", _integer(0), 0, "seed of every drawn input"),
    _Key("samples", "integer >= 1", _integer(1, " (zero samples)"), 1, "scenarios; every controller runs each"),
    _Key("chunk", "integer >= 1", _integer(1), 256, "runs per chunk (one Parquet file)"),
    _Key("dt", "number > 0", _positive, _REQUIRED, "control step, s"),
    _Key("t_end", "number > 0", _positive, _REQUIRED, "horizon, s"),
    _Key("substeps", "integer >= 1", _as_given, 1, "plant sub-steps per control step"),
    _Key("settle_band", "number in (0, 1)", _as_given, 0.02, "settling band, fraction of the step"),
    _Key("diverge_limit", "number > 0 or inf", _as_given, math.inf, "stop a run when |r - y| exceeds this"),
    _Key("ess_window", "number in (0, t_end)", _as_given, lambda got: 0.1 * float(got["t_end"]),
         "hunting window, s; default t_end/10"),
    _Key("precision", "string", _as_given, "double", "C core build"),
    _Key("worst", "integer >= 0", _integer(0), 3, "worst runs kept per controller"),
)
_SWEEP_KEYS = tuple(k.name for k in _SWEEP)


def _sweep_table(t: Mapping[str, Any], loc: _Locator) -> dict[str, Any]:
    """The ``[sweep]`` table read by ``_SWEEP``; the hunting window checked against the horizon."""
    bad = [k for k in t if k not in _SWEEP_KEYS]
    if bad:
        raise ConfigError(f"unknown key {bad[0]!r}; accepted: {list(_SWEEP_KEYS)}", loc.where("sweep", key=bad[0]))
    sw = _read_keys(t, _SWEEP, lambda k: loc.where("sweep", key=k))
    t_end, win = float(sw["t_end"]), sw["ess_window"]
    if isinstance(win, bool) or not isinstance(win, (int, float)) or not (0 < float(win) < t_end):
        raise ConfigError(f"the hunting window must be a number of seconds in (0, t_end = {t_end:g}), got {win!r}",
                          loc.where("sweep", key="ess_window"))
    return sw


def _base_experiment(doc: Mapping[str, Any], sw: Mapping[str, Any], loc: _Locator, source: str,
                     text: str) -> Experiment:
    """The sweep's base: an experiment of its ``[sweep]`` settings, plant, reference, sensor and
    controllers (its messages name ``[sweep]``)."""
    exp_doc: dict[str, Any] = {
        "experiment": {"name": sw["name"], "setting": "physics", "dt": sw["dt"], "t_end": float(sw["t_end"]),
                       "substeps": sw["substeps"], "settle_band": sw["settle_band"], "ess": "mean",
                       "ess_window": float(sw["ess_window"]), "diverge_limit": sw["diverge_limit"],
                       "precision": sw["precision"]},
    }
    for k in ("plant", "reference", "sensor", "controller_defaults", "controllers"):
        if k in doc:
            exp_doc[k] = doc[k]
    try:
        base = parse_experiment(exp_doc, source, text)
    except ConfigError as exc:
        raise ConfigError(str(exc).replace("[experiment]", "[sweep]")) from None
    if not isinstance(base.plant, (PneumaticPlant, TransferFunction, StateSpace)):
        raise ConfigError("a sweep needs a tf, preset or pneumatic plant", loc.where("plant"))
    return base


def _plant_axes(tables: Mapping[str, Any], base: Experiment, loc: _Locator) -> list[Axis]:
    """The axes of ``[vary.plant]``: pneumatic parameters, or a linear plant's coefficients."""
    pneu = isinstance(base.plant, PneumaticPlant)
    plant_axes = []
    for name, t in tables.items():
        where = loc.where("vary.plant", key=name)
        if pneu:
            if name not in C_FIELDS and name != "friction":
                raise ConfigError(f"unknown pneumatic parameter {name!r}; accepted: 'friction' and {list(C_FIELDS)}",
                                  where)
        else:
            if not isinstance(base.plant, TransferFunction):
                raise ConfigError("plant spreads of a state-space plant are not supported; give it as type = \"tf\"",
                                  where)
            if name in ("f_step", "t_step"):
                raise ConfigError(f"{name}: load steps are a parameter of the pneumatic plant only; a linear plant "
                                  "has no load input (docs/sweeps.md, Load steps)", where)
            if name not in _LINEAR_AXES:
                raise ConfigError(f"unknown parameter {name!r} of a linear plant; accepted: {list(_LINEAR_AXES)}",
                                  where)
        a = _axis("plant", name, t, where)
        _check_kind(a, "number")
        if (not pneu or name == "friction") and not a.grid and not a.relative and a.dist != "choice":
            raise ConfigError(f"{name} is varied by a relative spread: give rel (or values = [factors])", where)
        if not pneu and name in ("num", "den", "poles", "zeros") and a.grid:
            raise ConfigError(f"{name} takes a random relative spread (dist and rel), one draw per coefficient",
                              where)
        plant_axes.append(a)
    return plant_axes


def _step_axes(step: dict[str, Any], base: Experiment,
               loc: _Locator) -> tuple[tuple[float, float] | None, list[Axis]]:
    """The stroke bounds and the axes of ``[vary.step]``."""
    bounds = None
    if "bounds" in step:
        b = step.pop("bounds")
        if (not isinstance(b, list) or len(b) != 2 or any(isinstance(x, bool) or not isinstance(x, (int, float))
                                                          for x in b) or not b[0] < b[1]):
            raise ConfigError(f"must be [low, high] with low < high, got {b!r}", loc.where("vary.step", key="bounds"))
        bounds = (float(b[0]), float(b[1]))
    elif isinstance(base.plant, PneumaticPlant):
        bounds = (0.0, base.plant.params.stroke * 1000.0)

    def check(name: str, a: Axis) -> None:
        _check_kind(a, "string" if name == "direction" else "number")
        if name == "direction" and any(v not in ("up", "down") for v in (a.values or ())) or (
                name == "direction" and a.values is None):
            raise ConfigError("direction takes values (or dist = \"choice\") among \"up\" and \"down\"", a.where)

    return bounds, _named_axes("step", step, loc, _STEP_AXES, check, extra=("bounds",))


def _named_axes(group: str, tables: Mapping[str, Any], loc: _Locator, accepted: Sequence[str],
                check: Callable[[str, Axis], None], extra: Sequence[str] = ()) -> list[Axis]:
    """The axes of ``[vary.<group>]``, key by key: an unknown key is refused (naming the accepted
    ones and *extra*), each axis read and then checked by ``check(name, axis)``."""
    axes = []
    for name, t in tables.items():
        where = loc.where(f"vary.{group}", key=name)
        if name not in accepted:
            raise ConfigError(f"unknown key {name!r}; accepted: {list(accepted) + list(extra)}", where)
        a = _axis(group, name, t, where)
        check(name, a)
        axes.append(a)
    return axes


def _sensor_axes(tables: Mapping[str, Any], loc: _Locator) -> list[Axis]:
    """The axes of ``[vary.sensor]``."""

    def check(name: str, a: Axis) -> None:
        if name == "delay" and a.values is None:
            raise ConfigError("delay (samples) takes values = [...] or dist = \"choice\"", a.where)
        _check_kind(a, "integer" if name == "delay" else "number")

    return _named_axes("sensor", tables, loc, _SENSOR_AXES, check)


def _ctrl_axes(ctabs: Any, base: Experiment, loc: _Locator) -> dict[str, tuple[Axis, ...]]:
    """The axes of each ``[vary.controllers."LABEL"]``, by label."""
    ctrl_axes: dict[str, tuple[Axis, ...]] = {}
    if not isinstance(ctabs, Mapping):
        raise ConfigError("must be tables [vary.controllers.\"LABEL\"]", loc.where("vary.controllers"))
    for lab, t in ctabs.items():
        tname = _ctrl_table(loc, lab)
        if lab not in base.labels:
            raise ConfigError(f"no controller labelled {lab!r}; labels: {base.labels}", loc.where(tname))
        if not isinstance(t, Mapping):
            raise ConfigError("must be a table of axes", loc.where(tname))
        cfg = base.entry(lab).config
        names = {f.name for f in dataclasses.fields(cfg)}
        axes = []
        for name, at in t.items():
            where = loc.where(tname, key=name)
            if name not in names:
                raise ConfigError(f"unknown field {name!r} of controller {lab!r} (type {cfg.TYPE!r}); "
                                  f"accepted: {sorted(names)}", where)
            a = _axis("controller", name, at, where, label=lab)
            base_v = getattr(cfg, name)
            _check_kind(a, "string" if isinstance(base_v, str) else "bool" if isinstance(base_v, bool) else
                        "number-or-none" if base_v is None else "number")
            axes.append(a)
        ctrl_axes[lab] = tuple(axes)
    return ctrl_axes

#: Largest finite float (a value beyond it is inf in the float build of the C core).
_FLT_MAX = 3.4028234663852886e38


def _check_kind(a: Axis, kind: str) -> None:
    """The values of an axis are of the quantity's kind: finite numbers, whole numbers of samples
    (no fractional delay), strings (an enumerated field: values or dist = "choice" only) or booleans."""
    if kind in ("string", "bool") and a.dist not in (None, "choice"):
        raise ConfigError(f"takes {'names' if kind == 'string' else 'true/false'}: give values = [...] or "
                          f"dist = \"choice\", not dist = {a.dist!r}", a.where)
    for v in a.values or ():
        if kind == "string":
            ok = isinstance(v, str)
        elif kind == "bool":
            ok = isinstance(v, bool)
        elif kind == "integer":
            ok = isinstance(v, int) and not isinstance(v, bool)
        else:
            ok = (not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(float(v))) or (
                kind == "number-or-none" and v is None)
        if not ok:
            want = {"string": "a name (string)", "bool": "true or false",
                    "integer": "a whole number of samples (a fractional delay is refused)"}.get(kind, "a finite number")
            raise ConfigError(f"every value must be {want}, got {v!r}", a.where)


def _name(v: Any, where: str) -> str:
    if not isinstance(v, str):
        raise ConfigError(f"must be a string, got {v!r}", where)
    return v


def _ctrl_table(loc: _Locator, lab: str) -> str:
    for form in (f'vary.controllers."{lab}"', f"vary.controllers.'{lab}'", f"vary.controllers.{lab}"):
        if loc.line(form) is not None:
            return form
    return f'vary.controllers."{lab}"'


def _check_extremes(spec: SweepSpec) -> None:
    """Every axis at each of its extreme values (the others at base) must give a valid set-up."""
    base = spec.base
    p = base.plant
    for a in spec.plant_axes:
        for x in a.extremes(spec._base_value(a)):
            try:
                if isinstance(p, PneumaticPlant):
                    fx = float(x)
                    if a.name == "friction":
                        p.params.replace(**{f: getattr(p.params, f) * fx for f in FRICTION_FIELDS})
                    else:
                        p.params.replace(**{a.name: fx})
                else:
                    num, den = np.array(p.num, float), np.array(p.den, float)
                    fx = float(x)
                    if a.name == "num":
                        num = num * fx
                    elif a.name == "den":
                        den = den * fx
                    elif a.name == "gain":
                        num = num * fx
                    elif a.name == "poles" and fx == 0:
                        raise ConfigError("a factor of 0 puts a pole at the origin")
                    if not fx > 0 and a.name in ("num", "den", "poles", "zeros", "gain"):
                        raise ConfigError(f"the spread reaches a factor of {fx:g}: a coefficient changes sign or "
                                          "vanishes (the leading denominator coefficient 0 makes the plant improper)")
                    TransferFunction(tuple(num), tuple(den))
            except ConfigError as exc:
                raise ConfigError(f"the spread gives an invalid plant at {x!r}: {exc}", a.where) from None
    for a in spec.step_axes:
        if a.name == "size":
            lo = min(float(v) for v in a.extremes(spec._base_value(a)))
            if not lo > 0:
                raise ConfigError(f"step sizes must be > 0, the axis reaches {lo:g}", a.where)
            if spec.bounds is not None:
                hi = max(float(v) for v in a.extremes(spec._base_value(a)))
                if hi > spec.bounds[1] - spec.bounds[0]:
                    raise ConfigError(f"step size {hi:g} exceeds the stroke bounds {list(spec.bounds)}", a.where)
    for a in spec.sensor_axes:
        for x in a.extremes(spec._base_value(a)):
            try:
                Sensor(**{a.name: x.item() if hasattr(x, "item") else x})
            except (ConfigError, TypeError, ValueError) as exc:
                raise ConfigError(f"invalid sensor value {x!r}: {exc}", a.where) from None
    if base.precision == "float":  # every value must fit the float build's range
        for a in spec._scen_axes():
            for x in (a.extremes(spec._base_value(a)) if a.name != "direction" else ()):
                if isinstance(x, (int, float, np.number)) and abs(float(x)) > _FLT_MAX:
                    raise ConfigError(f"the axis reaches {float(x):g}, beyond the range of the float build "
                                      f"(|x| <= {_FLT_MAX:.4g})", a.where)
        for lab, cfg, a, x in _ctrl_extremes(spec):
            if isinstance(x, (int, float, np.number)) and not isinstance(x, bool) and abs(float(x)) > _FLT_MAX:
                raise ConfigError(f"the axis reaches {float(x):g}, beyond the range of the float build "
                                  f"(|x| <= {_FLT_MAX:.4g})", a.where)
    for lab, cfg, a, x in _ctrl_extremes(spec):
        try:
            cfg.replace(**{a.name: x.item() if hasattr(x, "item") else x})
        except (ConfigError, TypeError, ValueError) as exc:
            raise ConfigError(f"controller {lab!r} rejects {a.name} = {x!r}: {exc}", a.where) from None


def _ctrl_extremes(spec: SweepSpec) -> Iterator[tuple[str, Any, Axis, Any]]:
    """``(label, config, axis, value)`` for each extreme value of every controller axis."""
    for lab, axes in spec.ctrl_axes.items():
        cfg = spec.base.entry(lab).config
        for a in axes:
            for x in a.extremes(getattr(cfg, a.name, None) if a.relative else None):
                yield lab, cfg, a, x
