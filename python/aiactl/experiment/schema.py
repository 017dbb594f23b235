"""Experiment files: the format, loading and validation (``aiactl run FILE``).

An *experiment* is one TOML file that fixes everything a comparison of
controllers needs: the plant, the reference, the sensor, the control step and
horizon, the metric definitions, every controller with every parameter, and
optionally the paper's numbers for each controller, sensitivity sweeps and a
parameter grid for the nonlinear AIA.  The format is documented in
``docs/reproduction.md``; the paper's experiments live in
``experiments/paper/``.

Format (every key; ``[sensor]``, ``[controller_defaults]``, ``[sensitivity]``,
``[grid]`` and ``[quick]`` are optional)::

    [experiment]
    name = "table1-paper"          # identifier (file names, JSON keys)
    title = "Table 1, idealised"   # human title
    setting = "paper"              # paper | hardware | physics | identified: one of the paper's
                                   # (compared with its numbers, verdicts on its claims);
                                   # default "custom": your own experiment, compared neutrally
    description = "..."            # optional free text
    assumptions = ["...", ...]     # optional, listed in the report
    dt = 1e-4                      # control step, s
    t_end = 15.0                   # horizon, s
    substeps = 1                   # plant sub-steps per control step
    settle_band = 0.02             # settling band, fraction of the step
    ess = "final"                  # final: |e(t_end)|; mean: mean |e| over ess_window
    ess_window = 1.0               # s, final window (Ess mean, settling check)
    diverge_limit = 1e4            # stop a run when |r - y| exceeds this
    precision = "double"           # double | float (C core build)

    [plant]                        # as aiactl.plant_io.plant_from_toml
    [reference]                    # as aiactl.references.reference_from_toml (a step)
    [sensor]                       # quantum, noise_std, seed, delay
    [controller_defaults]          # fields applied to every controller that has them
    [[controllers]]                # label, type, every field, optional paper = {...}
    label = "PI"
    type = "pi"
    kp = 27.0
    paper = { ess = 0.0459, ts = 0.65, os = 6.6, os_dev = 6.32 }

    [sensitivity]                  # each list optional
    horizons = [5.0, 10.0, 15.0, 20.0]
    ess = ["final", "mean"]
    settle_bands = [0.02, 0.05]
    dts = [1e-5, 1e-4, 1e-3]
    readings = ["branch", "signal"]
    clip_rules = ["emax", "sqrt_emax"]

    [grid]                         # (k_n, e_max) grid of the nonlinear AIA
    controller = "NonL AIA PI"     # label of a nonlinear_aia controller
    baseline = "AIA PI, η = 1"     # label of the controller it is compared with
    k_n = [0.0, 0.01, ...]
    e_max = [1.0, 10.0, ...]

    [quick]                        # overrides for --quick (short test runs)
    t_end = 2.0
    ess_window = 0.2
    horizons = [0.5, 1.0, 2.0]
    dts = [1e-4, 1e-3]
    k_n = [0.0, 0.02]
    e_max = [10.0, 50.0]

Errors are :class:`~aiactl.errors.ConfigError` naming the file, the line (when
it can be found) and the table and key.
"""

from __future__ import annotations

import dataclasses
import importlib.resources
import math
import re
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from .._json import jsonable
from .._toml import loads, read_text
from ..controllers import CONTROLLER_TYPES, AIA, NonlinearAIA, controller_from_toml
from ..errors import ConfigError
from ..paper.numbers import SETTINGS
from ..plant_io import plant_from_toml
from ..references import reference_from_toml
from ..sensor import Sensor

__all__ = [
    "SETTINGS",
    "USER_SETTING",
    "ESS_DEFINITIONS",
    "PaperRow",
    "ControllerEntry",
    "SensitivitySpec",
    "GridSpec",
    "QuickSpec",
    "Experiment",
    "load_experiment",
    "parse_experiment",
    "experiments_dir",
    "list_experiments",
]

#: The setting of a user's own experiment (the default): compared neutrally, without the
#: paper's numbers or verdicts on its claims.
USER_SETTING = "custom"
#: Definitions of the steady-state error.
ESS_DEFINITIONS: tuple[str, ...] = ("final", "mean")

_TOP_TABLES = ("experiment", "plant", "reference", "sensor", "controller_defaults", "controllers",
               "sensitivity", "grid", "quick")

# --------------------------------------------------------------------------- locating keys

class _Locator:
    """Finds the line of a table or key in TOML text (for error messages)."""

    _header = re.compile(r"^\s*(\[\[?)\s*([A-Za-z0-9_.\-\"' ]+?)\s*\]\]?\s*(#.*)?$")
    _keyline = re.compile(r"^\s*([A-Za-z0-9_\-\"']+)\s*=")

    def __init__(self, text: str, path: str) -> None:
        self.path = path
        self.lines = text.splitlines()

    def line(self, table: str, index: int | None = None, key: str | None = None) -> int | None:
        """1-based line of ``key`` in ``[table]`` (or the ``index``-th ``[[table]]``), or of the header."""
        count = -1
        inside = table == ""
        header_line: int | None = None
        for i, ln in enumerate(self.lines, start=1):
            m = self._header.match(ln)
            if m:
                name = m.group(2).strip()
                if name == table:
                    if m.group(1) == "[[":
                        count += 1
                        inside = index is None or count == index
                    else:
                        inside = True
                    if inside:
                        header_line = i
                        if key is None:
                            return i
                else:
                    inside = False
                continue
            if inside and key is not None:
                km = self._keyline.match(ln)
                if km and km.group(1).strip("\"'") == key:
                    return i
        return header_line

    def where(self, table: str, index: int | None = None, key: str | None = None,
              label: str | None = None) -> str:
        """``path:line: [table][index] key`` for a ConfigError source."""
        ln = self.line(table, index, key)
        loc = f"{self.path}:{ln}" if ln else self.path
        tab = f"[[{table}]] #{index + 1}" if index is not None else f"[{table}]"
        if label:
            tab += f" ({label!r})"
        return f"{loc}: {tab}" + (f" {key}" if key else "")


def _at_key(exc: ConfigError, loc: _Locator, table: str) -> ConfigError:
    """`exc` with its line moved to the key's, when its source is ``<where(table)> <key>`` (the
    readers of sub-tables, e.g. an identified plant, name the key but know only the table's line)."""
    head = loc.where(table)
    src = exc.source or ""
    key = src[len(head) + 1:] if src.startswith(head + " ") else ""
    if not re.fullmatch(r"[A-Za-z0-9_]+", key):
        return exc
    return ConfigError(str(exc)[len(src) + 2:], loc.where(table, key=key))


# --------------------------------------------------------------------------- value checks

def _number(v: Any, src: str, *, positive: bool = False, nonneg: bool = False, allow_inf: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ConfigError(f"must be a number, got {type(v).__name__} {v!r}", src)
    x = float(v)
    if math.isnan(x) or (math.isinf(x) and not allow_inf):
        raise ConfigError(f"must be finite, got {x}", src)
    if positive and not x > 0:
        raise ConfigError(f"must be > 0, got {x:g}", src)
    if nonneg and not x >= 0:
        raise ConfigError(f"must be >= 0, got {x:g}", src)
    return x


def _string(v: Any, src: str, choices: Sequence[str] | None = None) -> str:
    if not isinstance(v, str):
        raise ConfigError(f"must be a string, got {type(v).__name__} {v!r}", src)
    if choices is not None and v not in choices:
        raise ConfigError(f"must be one of {list(choices)}, got {v!r}", src)
    return v


def _list(v: Any, src: str) -> list[Any]:
    if not isinstance(v, list) or not v:
        raise ConfigError(f"must be a non-empty list, got {v!r}", src)
    return v


def _numbers(v: Any, src: str, **kw: Any) -> tuple[float, ...]:
    return tuple(_number(x, src, **kw) for x in _list(v, src))


def _strings(v: Any, src: str, choices: Sequence[str]) -> tuple[str, ...]:
    return tuple(_string(x, src, choices) for x in _list(v, src))


def _table(doc: Mapping[str, Any], name: str, loc: _Locator, allowed: Sequence[str]) -> dict[str, Any]:
    t = doc.get(name, {})
    if not isinstance(t, Mapping):
        raise ConfigError(f"must be a table [{name}], got {type(t).__name__}", loc.where(name))
    extra = [k for k in t if k not in allowed]
    if extra:
        raise ConfigError(f"unknown key {extra[0]!r}; accepted: {list(allowed)}", loc.where(name, key=extra[0]))
    return dict(t)


# --------------------------------------------------------------------------- key tables

#: ``_Key.default`` of a key that must be given.
_REQUIRED: Any = object()
#: ``_Key.default`` of an optional key without a default: left out of the parsed table.
_ABSENT: Any = object()


@dataclass(frozen=True)
class _Key:
    """One key of a table: its name, type, reader (type and range check), default and doc.

    ``read(value, source)`` returns the checked value or raises :class:`ConfigError` with
    *source*; ``default`` is a value, a function of the keys read before it, ``_REQUIRED`` or
    ``_ABSENT``; ``implicit`` says whether a defaulted key is listed as implicit.
    """

    name: str
    type: str
    read: Callable[[Any, str], Any]
    default: Any = _ABSENT
    doc: str = ""
    implicit: bool = True


def _read_keys(t: Mapping[str, Any], keys: Sequence[_Key], where: Callable[[str | None], str],
               implicit: list[str] | None = None, table: str = "") -> dict[str, Any]:
    """The keys of table *t* read by the key table *keys*, in its order.

    A missing required key is refused (all of them before any value is read), a defaulted
    one takes its default, an absent optional one is left out; both are listed in *implicit*
    as ``[table] key`` (unless the key says not).  *where(key)* is the error source of a key, *where(None)* the table's.
    """
    for k in keys:
        if k.default is _REQUIRED and k.name not in t:
            raise ConfigError(f"missing key {k.name!r}", where(None) + f" {k.name}")
    out: dict[str, Any] = {}
    for k in keys:
        if k.name in t:
            out[k.name] = k.read(t[k.name], where(k.name))
        else:
            if implicit is not None and k.implicit:
                implicit.append(f"[{table}] {k.name}")
            if k.default is not _ABSENT:
                out[k.name] = k.default(out) if callable(k.default) else k.default
    return out


def _num(**kw: Any) -> Callable[[Any, str], float]:
    return lambda v, src: _number(v, src, **kw)


def _nums(**kw: Any) -> Callable[[Any, str], tuple[float, ...]]:
    return lambda v, src: _numbers(v, src, **kw)


def _str(choices: Sequence[str] | None = None) -> Callable[[Any, str], str]:
    return lambda v, src: _string(v, src, choices)


def _strs(choices: Sequence[str]) -> Callable[[Any, str], tuple[str, ...]]:
    return lambda v, src: _strings(v, src, choices)


def _name(v: Any, src: str) -> str:
    name = _string(v, src)
    if not re.fullmatch(r"[A-Za-z0-9_.\-]+", name):
        raise ConfigError(f"must contain only letters, digits, '_', '-', '.', got {name!r}", src)
    return name


def _assumptions(v: Any, src: str) -> tuple[str, ...]:
    out = tuple(_string(a, src) for a in v or [])
    if not isinstance(v, list):
        raise ConfigError("must be a list of strings", src)
    return out


def _substeps(v: Any, src: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < 1:
        raise ConfigError(f"must be an integer >= 1, got {v!r}", src)
    return int(v)


def _fraction(v: Any, src: str) -> float:
    band = _number(v, src, positive=True)
    if band >= 1:
        raise ConfigError(f"is a fraction of the step (0.02 = 2 %), must be < 1, got {band:g}", src)
    return band


def _integer(v: Any, src: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise ConfigError(f"must be an integer, got {v!r}", src)
    return v


def _default_ess_window(got: Mapping[str, Any]) -> float:
    return min(1.0, 0.1 * float(got["t_end"]))


#: The keys of ``[experiment]``.
_EXPERIMENT: tuple[_Key, ...] = (
    _Key("name", "string", _name, _REQUIRED, "identifier (file names, JSON keys)"),
    _Key("title", "string", _str(), lambda got: got["name"], "human title; default the name", implicit=False),
    _Key("setting", "string", _str(SETTINGS + (USER_SETTING,)), USER_SETTING,
         "one of the paper's settings, or custom", implicit=False),
    _Key("description", "string", _str(), "", "free text", implicit=False),
    _Key("assumptions", "list of strings", _assumptions, (), "listed in the report", implicit=False),
    _Key("dt", "number > 0", _num(positive=True), _REQUIRED, "control step, s"),
    _Key("t_end", "number > 0", _num(positive=True), _REQUIRED, "horizon, s"),
    _Key("substeps", "integer >= 1", _substeps, 1, "plant sub-steps per control step"),
    _Key("settle_band", "number in (0, 1)", _fraction, 0.02, "settling band, fraction of the step"),
    _Key("ess", "string", _str(ESS_DEFINITIONS), "final", "final: |e(t_end)|; mean: mean |e| over ess_window"),
    _Key("ess_window", "number > 0", _num(positive=True), _default_ess_window,
         "s, final window (Ess mean, settling check); default min(1, t_end/10)"),
    _Key("diverge_limit", "number > 0 or inf", _num(positive=True, allow_inf=True), math.inf,
         "stop a run when |r - y| exceeds this"),
    _Key("precision", "string", _str(("double", "float")), "double", "C core build"),
)
#: The keys of ``[sensor]`` (absent ones take :class:`~aiactl.sensor.Sensor`'s defaults).
_SENSOR: tuple[_Key, ...] = (
    _Key("quantum", "number >= 0", _num(nonneg=True), doc="resolution of the reading"),
    _Key("noise_std", "number >= 0", _num(nonneg=True), doc="standard deviation of the noise"),
    _Key("seed", "integer", _integer, doc="seed of the noise"),
    _Key("delay", "integer", _integer, doc="delay of the reading, samples"),
)
#: The keys of a controller's ``paper = {...}``.
_PAPER: tuple[_Key, ...] = tuple(
    _Key(k, "number", _num(), doc=d) for k, d in
    (("ess", "steady-state error, mm"), ("ts", "settling time, s"), ("os", "overshoot, %"),
     ("os_dev", "overshoot minus the nonlinear AIA's, points")))
#: The keys of ``[sensitivity]``.
_SENSITIVITY: tuple[_Key, ...] = (
    _Key("horizons", "list of numbers > 0", _nums(positive=True), (), "horizons t_end, s"),
    _Key("ess", "list of strings", _strs(ESS_DEFINITIONS), (), "definitions of Ess"),
    _Key("settle_bands", "list of numbers > 0", _nums(positive=True), (), "settling bands, fractions"),
    _Key("dts", "list of numbers > 0", _nums(positive=True), (), "control steps, s"),
    _Key("readings", "list of strings", _strs(("branch", "signal")), (), "readings of the AIA law"),
    _Key("clip_rules", "list of strings", _strs(("emax", "sqrt_emax")), (), "clip rules of the nonlinear AIA"),
)
#: The keys of ``[grid]``.
_GRID: tuple[_Key, ...] = (
    _Key("controller", "string", _str(), _REQUIRED, "label of a nonlinear_aia controller"),
    _Key("baseline", "string", _str(), _REQUIRED, "label of the controller it is compared with"),
    _Key("k_n", "list of numbers >= 0", _nums(nonneg=True), _REQUIRED, "k_n values"),
    _Key("e_max", "list of numbers > 0", _nums(positive=True), _REQUIRED, "e_max values"),
)
#: The keys of ``[quick]`` (absent: None, keep).
_QUICK: tuple[_Key, ...] = (
    _Key("t_end", "number > 0", _num(positive=True), None, "horizon, s"),
    _Key("ess_window", "number > 0", _num(positive=True), None, "final window, s"),
    _Key("horizons", "list of numbers > 0", _nums(positive=True), None, "sensitivity horizons, s"),
    _Key("dts", "list of numbers > 0", _nums(positive=True), None, "sensitivity control steps, s"),
    _Key("k_n", "list of numbers >= 0", _nums(nonneg=True), None, "grid k_n values"),
    _Key("e_max", "list of numbers > 0", _nums(positive=True), None, "grid e_max values"),
)


def _names(keys: Sequence[_Key]) -> tuple[str, ...]:
    return tuple(k.name for k in keys)


# --------------------------------------------------------------------------- specification

@dataclass(frozen=True)
class PaperRow:
    """The paper's numbers for one controller (Tables 1 and 2); None where it gives none.

    Attributes
    ----------
    ess : float or None
        Steady-state error, mm.
    ts : float or None
        Settling time, s.
    os : float or None
        Overshoot, %.
    os_dev : float or None
        Table 2: overshoot minus the nonlinear AIA's, percentage points.
    """

    ess: float | None = None
    ts: float | None = None
    os: float | None = None
    os_dev: float | None = None

    def as_dict(self) -> dict[str, float | None]:
        """Plain dict (for JSON)."""
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class ControllerEntry:
    """One ``[[controllers]]`` entry.

    Attributes
    ----------
    label : str
        Unique label (tables, legends, file names).
    config : PI | PID | AIA | NonlinearAIA
        The validated controller configuration.
    paper : PaperRow or None
        The paper's numbers for this controller, if any.
    implicit : tuple of str
        Fields that were not in the file and took the library default.
    """

    label: str
    config: Any
    paper: PaperRow | None = None
    implicit: tuple[str, ...] = ()

    @property
    def kind(self) -> str:
        """'pi', 'pid', 'aia' or 'nonlinear_aia'."""
        return str(self.config.TYPE)

    @property
    def adaptive(self) -> bool:
        """True for AIA and nonlinear AIA controllers."""
        return isinstance(self.config, (AIA, NonlinearAIA))


@dataclass(frozen=True)
class SensitivitySpec:
    """Sweeps of the choices the paper does not state (each tuple may be empty)."""

    horizons: tuple[float, ...] = ()
    ess: tuple[str, ...] = ()
    settle_bands: tuple[float, ...] = ()
    dts: tuple[float, ...] = ()
    readings: tuple[str, ...] = ()
    clip_rules: tuple[str, ...] = ()


@dataclass(frozen=True)
class GridSpec:
    """(k_n, e_max) grid of the nonlinear AIA, compared with a baseline controller."""

    controller: str
    baseline: str
    k_n: tuple[float, ...]
    e_max: tuple[float, ...]


@dataclass(frozen=True)
class QuickSpec:
    """Overrides applied by ``--quick`` (None = keep)."""

    t_end: float | None = None
    ess_window: float | None = None
    horizons: tuple[float, ...] | None = None
    dts: tuple[float, ...] | None = None
    k_n: tuple[float, ...] | None = None
    e_max: tuple[float, ...] | None = None


@dataclass(frozen=True, eq=False)
class Experiment:
    """A validated experiment file (see the module docstring for the format)."""

    @property
    def is_paper_setting(self) -> bool:
        """True when the setting is one of the paper's (its numbers and claims apply)."""
        return self.setting in SETTINGS

    name: str
    title: str
    setting: str
    description: str
    assumptions: tuple[str, ...]
    dt: float
    t_end: float
    substeps: int
    settle_band: float
    ess: str
    ess_window: float
    diverge_limit: float
    precision: str
    plant_table: Mapping[str, Any]
    plant: Any
    reference: Any
    sensor: Sensor
    controllers: tuple[ControllerEntry, ...]
    sensitivity: SensitivitySpec | None
    grid: GridSpec | None
    quick: QuickSpec | None
    source: str
    text: str
    implicit: tuple[str, ...] = ()
    quick_applied: bool = False

    @property
    def labels(self) -> list[str]:
        """Controller labels in file order."""
        return [c.label for c in self.controllers]

    def entry(self, label: str) -> ControllerEntry:
        """The controller entry with this label."""
        for c in self.controllers:
            if c.label == label:
                return c
        raise ConfigError(f"no controller labelled {label!r}; labels: {self.labels}", self.source)

    def plant_name(self) -> str:
        """Plant name for reports (an unnamed linear plant: its kind and transfer function)."""
        if self.plant is not None:
            name = str(getattr(self.plant, "name", type(self.plant).__name__))
            if name == "plant":  # the default name of a tf/ss table without one
                return f"{self.plant_table.get('type', 'tf')} {self.plant}"
            return name
        return str(self.plant_table.get("preset", self.plant_table.get("name", self.plant_table.get("type", "?"))))

    def with_quick(self) -> "Experiment":
        """This experiment with the ``[quick]`` overrides applied (short horizons, small grid)."""
        if self.quick_applied:
            return self
        q = self.quick or QuickSpec()
        t_end = q.t_end if q.t_end is not None else min(self.t_end, 2.0)
        win = q.ess_window if q.ess_window is not None else min(self.ess_window, 0.1 * t_end)
        sens = self.sensitivity
        if sens is not None:
            hz = q.horizons if q.horizons is not None else tuple(h * t_end / self.t_end for h in sens.horizons)
            dts = q.dts if q.dts is not None else sens.dts
            sens = dataclasses.replace(sens, horizons=tuple(h for h in hz if h > win), dts=dts)
        grid = self.grid
        if grid is not None:
            grid = dataclasses.replace(grid, k_n=q.k_n if q.k_n is not None else grid.k_n[:3],
                                       e_max=q.e_max if q.e_max is not None else grid.e_max[:3])
        return dataclasses.replace(self, t_end=t_end, ess_window=win, sensitivity=sens, grid=grid,
                                   quick_applied=True)

    def describe(self) -> dict[str, Any]:
        """The settings of this experiment as a plain dict (for JSON and the report)."""
        s = self.sensor
        return {
            "name": self.name, "title": self.title, "setting": self.setting, "source": self.source,
            "plant": self.plant_name(), "plant_table": dict(self.plant_table),
            "reference": self.reference.describe(),
            "dt": self.dt, "t_end": self.t_end, "substeps": self.substeps,
            "settle_band": self.settle_band, "ess": self.ess, "ess_window": self.ess_window,
            "diverge_limit": None if math.isinf(self.diverge_limit) else self.diverge_limit,
            "precision": self.precision,
            "sensor": {"quantum": s.quantum, "noise_std": s.noise_std, "seed": s.seed, "delay": s.delay},
            "controllers": [{"label": c.label, **jsonable(c.config.to_toml_table(), "text"),
                             "paper": c.paper.as_dict() if c.paper else None} for c in self.controllers],
            "assumptions": list(self.assumptions), "implicit": list(self.implicit),
            "quick": self.quick_applied,
        }


# --------------------------------------------------------------------------- loading

def load_experiment(path: str | Path) -> Experiment:
    """Read and validate an experiment file.

    Parameters
    ----------
    path : str or Path
        The TOML file.

    Returns
    -------
    Experiment

    Raises
    ------
    ConfigError
        Bad syntax (with the line), unknown table or key, wrong type or value,
        missing required key or table; the message names file, line, table and key.
    """
    p = Path(path)
    text = read_text(p, "experiment file")
    doc = loads(text, str(p))
    return parse_experiment(doc, str(p), text)


def parse_experiment(doc: Mapping[str, Any], source: str = "<experiment>", text: str = "") -> Experiment:
    """Validate a parsed experiment document (see :func:`load_experiment`)."""
    loc = _Locator(text, source)
    extra = [k for k in doc if k not in _TOP_TABLES]
    if extra:
        raise ConfigError(f"unknown table or key {extra[0]!r} at the top level; accepted tables: "
                          f"{['[' + t + ']' for t in _TOP_TABLES]}", loc.where(extra[0]))
    implicit: list[str] = []
    ex = _parse_header(doc, loc, source, implicit)
    plant_table, plant = _parse_plant(doc, loc, source)

    # [reference]
    if "reference" not in doc:
        raise ConfigError("missing table [reference] (e.g. type = \"step\", final = 100.0)", source)
    reference = reference_from_toml(doc["reference"], loc.where("reference"), base=Path(source).parent)
    if not reference.is_step:
        raise ConfigError(f"the step metrics need a step reference, got {reference.describe()}",
                          loc.where("reference"))

    # [sensor]
    if "sensor" in doc:
        st = _table(doc, "sensor", loc, _names(_SENSOR))
        kw = _read_keys(st, _SENSOR, lambda k: loc.where("sensor", key=k), implicit, "sensor")
        try:
            sensor = Sensor(**kw)
        except ConfigError as exc:
            raise ConfigError(str(exc), loc.where("sensor")) from None
    else:
        sensor = Sensor()
        implicit.append("[sensor] (ideal sensor)")

    entries = _parse_controllers(doc, loc, source, implicit)
    sens = _parse_sensitivity(doc, loc, ex["t_end"], ex["ess_window"])
    grid = _parse_grid(doc, loc, entries)
    quick = _parse_quick(doc, loc, ex["t_end"], ex["ess_window"])
    return Experiment(
        name=ex["name"], title=ex["title"], setting=ex["setting"], description=ex["description"],
        assumptions=ex["assumptions"], dt=ex["dt"], t_end=ex["t_end"], substeps=int(ex["substeps"]),
        settle_band=ex["settle_band"], ess=ex["ess"], ess_window=ex["ess_window"],
        diverge_limit=ex["diverge_limit"], precision=ex["precision"], plant_table=dict(plant_table), plant=plant,
        reference=reference, sensor=sensor, controllers=tuple(entries),
        sensitivity=sens, grid=grid, quick=quick, source=source, text=text, implicit=tuple(implicit),
    )


def _parse_header(doc: Mapping[str, Any], loc: _Locator, source: str, implicit: list[str]) -> dict[str, Any]:
    """The ``[experiment]`` table, read by ``_EXPERIMENT`` and checked across keys."""
    if "experiment" not in doc:
        raise ConfigError("missing table [experiment]", source)
    ex = _table(doc, "experiment", loc, _names(_EXPERIMENT))

    def W(key: str | None) -> str:
        return loc.where("experiment", key=key)

    out = _read_keys(ex, _EXPERIMENT, W, implicit, "experiment")
    if out["dt"] >= out["t_end"]:
        raise ConfigError(f"dt = {out['dt']:g} s must be shorter than t_end = {out['t_end']:g} s", W("dt"))
    if out["ess_window"] >= out["t_end"]:
        raise ConfigError(f"must be shorter than t_end = {out['t_end']:g} s, got {out['ess_window']:g}",
                          W("ess_window"))
    return out


def _parse_plant(doc: Mapping[str, Any], loc: _Locator, source: str) -> tuple[Mapping[str, Any], Any]:
    """The ``[plant]`` table and the plant it describes."""
    if "plant" not in doc:
        raise ConfigError("missing table [plant] (e.g. type = \"preset\", preset = \"ipa-paper\")", source)
    plant_table = doc["plant"]
    if not isinstance(plant_table, Mapping):
        raise ConfigError("must be a table", loc.where("plant"))
    try:
        plant = plant_from_toml(plant_table, loc.where("plant"))
    except ConfigError as exc:
        raise _at_key(exc, loc, "plant") from None
    return plant_table, plant


def _parse_controllers(doc: Mapping[str, Any], loc: _Locator, source: str,
                       implicit: list[str]) -> list[ControllerEntry]:
    """The ``[[controllers]]`` entries, with ``[controller_defaults]`` applied."""
    all_fields = {f.name for cls in CONTROLLER_TYPES.values() for f in fields(cls)}
    defaults = _table(doc, "controller_defaults", loc, sorted(all_fields)) if "controller_defaults" in doc else {}
    ctab = doc.get("controllers")
    if ctab is None:
        raise ConfigError("missing [[controllers]] entries", source)
    if not isinstance(ctab, list) or not ctab or not all(isinstance(c, Mapping) for c in ctab):
        raise ConfigError("must be an array of tables [[controllers]]", loc.where("controllers"))
    entries: list[ControllerEntry] = []
    seen: set[str] = set()
    for i, c in enumerate(ctab):
        lab = c.get("label")
        if lab is None:
            raise ConfigError("missing key 'label'", loc.where("controllers", i))
        lab = _string(lab, loc.where("controllers", i, "label"))
        if lab in seen:
            raise ConfigError(f"duplicate label {lab!r}", loc.where("controllers", i, "label"))
        seen.add(lab)
        entries.append(_parse_controller(c, i, lab, defaults, loc))
        implicit += [f"[[controllers]] {lab!r} {n}" for n in entries[-1].implicit]
    return entries


def _parse_controller(c: Mapping[str, Any], i: int, lab: str, defaults: Mapping[str, Any],
                      loc: _Locator) -> ControllerEntry:
    """The *i*-th ``[[controllers]]`` entry, labelled *lab*."""
    kind = c.get("type")
    if kind not in CONTROLLER_TYPES:
        raise ConfigError(f"type must be one of {sorted(CONTROLLER_TYPES)}, got {kind!r}",
                          loc.where("controllers", i, "type", lab))
    cls = CONTROLLER_TYPES[kind]
    names = [f.name for f in fields(cls)]
    for k in c:
        if k not in names and k not in ("label", "type", "paper"):
            raise ConfigError(f"unknown key {k!r} for type = {kind!r}; accepted: {sorted(names)}",
                              loc.where("controllers", i, k, lab))
    merged = {k: v for k, v in defaults.items() if k in names}
    merged.update({k: v for k, v in c.items() if k in names})
    for k, v in merged.items():
        if isinstance(v, (list, dict)):
            raise ConfigError(f"must be a scalar, got {v!r}", loc.where("controllers", i, k, lab))
    try:
        cfg = controller_from_toml({"type": kind, **merged}, "")
    except ConfigError as exc:
        msg = str(exc)
        m = re.match(r"(?:need )?([a-z_]+)\b", msg)
        key = m.group(1) if m and m.group(1) in names else None
        raise ConfigError(msg, loc.where("controllers", i, key, lab)) from None
    paper = None
    if "paper" in c:
        pt = c["paper"]
        psrc = loc.where("controllers", i, "paper", lab)
        if not isinstance(pt, Mapping):
            raise ConfigError("must be an inline table such as { ess = 0.0459, ts = 0.65, os = 6.6 }", psrc)
        bad = [k for k in pt if k not in _names(_PAPER)]
        if bad:
            raise ConfigError(f"unknown key {bad[0]!r}; accepted: {list(_names(_PAPER))}", psrc)
        readers = {k.name: k.read for k in _PAPER}
        paper = PaperRow(**{k: readers[k](v, f"{psrc}.{k}") for k, v in pt.items()})
    imp = tuple(n for n in names if n not in merged)
    return ControllerEntry(lab, cfg, paper, imp)


def _parse_sensitivity(doc: Mapping[str, Any], loc: _Locator, t_end: float,
                       ess_window: float) -> SensitivitySpec | None:
    """The ``[sensitivity]`` table, read by ``_SENSITIVITY``, or None."""
    if "sensitivity" not in doc:
        return None
    s = _table(doc, "sensitivity", loc, _names(_SENSITIVITY))

    def S(k: str | None) -> str:
        return loc.where("sensitivity", key=k)

    sens = SensitivitySpec(**_read_keys(s, _SENSITIVITY, S))
    for h in sens.horizons:
        if h <= ess_window:
            raise ConfigError(f"horizon {h:g} s must exceed ess_window = {ess_window:g} s", S("horizons"))
    for b in sens.settle_bands:
        if b >= 1:
            raise ConfigError(f"bands are fractions (0.02 = 2 %), got {b:g}", S("settle_bands"))
    for d in sens.dts:
        if d >= t_end:
            raise ConfigError(f"dt {d:g} s must be shorter than t_end", S("dts"))
    return sens


def _parse_grid(doc: Mapping[str, Any], loc: _Locator, entries: Sequence[ControllerEntry]) -> GridSpec | None:
    """The ``[grid]`` table, read by ``_GRID``, its labels checked against *entries*, or None."""
    if "grid" not in doc:
        return None
    g = _read_keys(_table(doc, "grid", loc, _names(_GRID)), _GRID, lambda k: loc.where("grid", key=k))
    gc, gb = g["controller"], g["baseline"]
    labels = {e.label: e for e in entries}
    if gc not in labels or not isinstance(labels[gc].config, NonlinearAIA):
        raise ConfigError(f"must be the label of a nonlinear_aia controller, got {gc!r}",
                          loc.where("grid", key="controller"))
    if gb not in labels:
        raise ConfigError(f"must be a controller label, got {gb!r}; labels: {sorted(labels)}",
                          loc.where("grid", key="baseline"))
    return GridSpec(gc, gb, g["k_n"], g["e_max"])


def _parse_quick(doc: Mapping[str, Any], loc: _Locator, t_end: float, ess_window: float) -> QuickSpec | None:
    """The ``[quick]`` table, read by ``_QUICK``, or None."""
    if "quick" not in doc:
        return None

    def Q(k: str | None) -> str:
        return loc.where("quick", key=k)

    quick = QuickSpec(**_read_keys(_table(doc, "quick", loc, _names(_QUICK)), _QUICK, Q))
    qt = quick.t_end if quick.t_end is not None else min(t_end, 2.0)
    qw = quick.ess_window if quick.ess_window is not None else min(ess_window, 0.1 * qt)
    if qw >= qt:
        raise ConfigError(f"ess_window {qw:g} must be shorter than t_end {qt:g}", Q("ess_window"))
    return quick


def experiments_dir(override: str | Path | None = None) -> Path:
    """Folder of the paper's experiment files.

    Order: ``override`` if given; the copy installed in the package
    (``aiactl/experiments/paper``); the repository's ``experiments/paper``
    next to the sources (development checkouts).

    Raises
    ------
    ConfigError
        If the override is not a folder, or no folder is found.
    """
    if override is not None:
        p = Path(override)
        if not p.is_dir():
            raise ConfigError("not a folder of experiment files", str(p))
        return p
    try:
        res = importlib.resources.files("aiactl") / "experiments" / "paper"
        if res.is_dir():
            return Path(str(res))
    except (ModuleNotFoundError, TypeError):  # pragma: no cover
        pass
    repo = Path(__file__).resolve().parents[3] / "experiments" / "paper"
    if repo.is_dir():
        return repo
    raise ConfigError("no experiments/paper folder found in the package or the source tree; "
                      "pass --experiments DIR")


def list_experiments(folder: str | Path) -> list[Path]:
    """The ``*.toml`` files of a folder, sorted by name."""
    return sorted(Path(folder).glob("*.toml"))
