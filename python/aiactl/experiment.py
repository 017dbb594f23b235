"""Experiment files: loading, validation, and running one experiment (``aiactl run``).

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
    setting = "paper"              # paper | hardware | physics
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

    [plant]                        # as aiactl.plants.plant_from_toml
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

import argparse
import dataclasses
import importlib.resources
import json
import math
import re
import sys
import time
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ._atomic import maybe_output_folder
from .controllers import CONTROLLER_TYPES, AIA, NonlinearAIA, controller_from_toml
from .errors import ConfigError
from .references import reference_from_toml
from .simulate import Response, Sensor, simulate_batch

__all__ = [
    "SETTINGS",
    "ESS_DEFINITIONS",
    "PaperRow",
    "ControllerEntry",
    "SensitivitySpec",
    "GridSpec",
    "QuickSpec",
    "Experiment",
    "Row",
    "Variant",
    "GridResult",
    "SettingResult",
    "load_experiment",
    "parse_experiment",
    "experiments_dir",
    "list_experiments",
    "run_experiment",
    "rows_from_responses",
    "row_from_response",
    "row_from_summary",
    "format_rows",
    "add_cli",
    "run_cli",
]

#: Known settings of the paper reproduction.
SETTINGS: tuple[str, ...] = ("paper", "hardware", "physics", "identified")
#: Definitions of the steady-state error.
ESS_DEFINITIONS: tuple[str, ...] = ("final", "mean")

_TOP_TABLES = ("experiment", "plant", "reference", "sensor", "controller_defaults", "controllers",
               "sensitivity", "grid", "quick")
_EXPERIMENT_KEYS = ("name", "title", "setting", "description", "assumptions", "dt", "t_end", "substeps",
                    "settle_band", "ess", "ess_window", "diverge_limit", "precision")
_EXPERIMENT_DEFAULTS: dict[str, Any] = {"substeps": 1, "settle_band": 0.02, "ess": "final", "ess_window": 1.0,
                                        "diverge_limit": math.inf, "precision": "double"}
_PAPER_KEYS = ("ess", "ts", "os", "os_dev")
_SENS_KEYS = ("horizons", "ess", "settle_bands", "dts", "readings", "clip_rules")
_GRID_KEYS = ("controller", "baseline", "k_n", "e_max")
_QUICK_KEYS = ("t_end", "ess_window", "horizons", "dts", "k_n", "e_max")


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
        """Plant name for reports."""
        if self.plant is not None:
            return str(getattr(self.plant, "name", type(self.plant).__name__))
        return str(self.plant_table.get("preset", self.plant_table.get("name", self.plant_table.get("kind", "?"))))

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
            "controllers": [{"label": c.label, **_jsonable(c.config.to_toml_table()),
                             "paper": c.paper.as_dict() if c.paper else None} for c in self.controllers],
            "assumptions": list(self.assumptions), "implicit": list(self.implicit),
            "quick": self.quick_applied,
        }


def _jsonable(d: Mapping[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, float) and math.isinf(v):
            out[k] = "inf" if v > 0 else "-inf"
        else:
            out[k] = v
    return out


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
    from ._toml import loads, read_text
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

    # [experiment]
    if "experiment" not in doc:
        raise ConfigError("missing table [experiment]", source)
    ex = _table(doc, "experiment", loc, _EXPERIMENT_KEYS)

    def W(key: str) -> str:
        return loc.where("experiment", key=key)

    for req in ("name", "setting", "dt", "t_end"):
        if req not in ex:
            raise ConfigError(f"missing key {req!r}", loc.where("experiment") + f" {req}")
    for k, v in _EXPERIMENT_DEFAULTS.items():
        if k not in ex:
            ex[k] = v
            implicit.append(f"[experiment] {k}")
    if "[experiment] ess_window" in implicit and isinstance(ex["t_end"], (int, float)):
        ex["ess_window"] = min(1.0, 0.1 * float(ex["t_end"]))
    name = _string(ex["name"], W("name"))
    if not re.fullmatch(r"[A-Za-z0-9_.\-]+", name):
        raise ConfigError(f"must contain only letters, digits, '_', '-', '.', got {name!r}", W("name"))
    title = _string(ex.get("title", name), W("title"))
    setting = _string(ex["setting"], W("setting"), SETTINGS)
    description = _string(ex.get("description", ""), W("description"))
    assumptions = tuple(_string(a, W("assumptions")) for a in ex.get("assumptions", []) or [])
    if "assumptions" in ex and not isinstance(ex["assumptions"], list):
        raise ConfigError("must be a list of strings", W("assumptions"))
    dt = _number(ex["dt"], W("dt"), positive=True)
    t_end = _number(ex["t_end"], W("t_end"), positive=True)
    if dt >= t_end:
        raise ConfigError(f"dt = {dt:g} s must be shorter than t_end = {t_end:g} s", W("dt"))
    sub = ex["substeps"]
    if isinstance(sub, bool) or not isinstance(sub, int) or sub < 1:
        raise ConfigError(f"must be an integer >= 1, got {sub!r}", W("substeps"))
    band = _number(ex["settle_band"], W("settle_band"), positive=True)
    if band >= 1:
        raise ConfigError(f"is a fraction of the step (0.02 = 2 %), must be < 1, got {band:g}", W("settle_band"))
    ess = _string(ex["ess"], W("ess"), ESS_DEFINITIONS)
    ess_window = _number(ex["ess_window"], W("ess_window"), positive=True)
    if ess_window >= t_end:
        raise ConfigError(f"must be shorter than t_end = {t_end:g} s, got {ess_window:g}", W("ess_window"))
    diverge_limit = _number(ex["diverge_limit"], W("diverge_limit"), positive=True, allow_inf=True)
    precision = _string(ex["precision"], W("precision"), ("double", "float"))

    # [plant]
    if "plant" not in doc:
        raise ConfigError("missing table [plant] (e.g. kind = \"preset\", preset = \"ipa-paper\")", source)
    plant_table = doc["plant"]
    if not isinstance(plant_table, Mapping):
        raise ConfigError("must be a table", loc.where("plant"))
    from .plants import plant_from_toml
    plant = plant_from_toml(plant_table, loc.where("plant"))

    # [reference]
    if "reference" not in doc:
        raise ConfigError("missing table [reference] (e.g. kind = \"step\", final = 100.0)", source)
    reference = reference_from_toml(doc["reference"], loc.where("reference"), base=Path(source).parent)
    if not reference.is_step:
        raise ConfigError(f"the step metrics need a step reference, got {reference.describe()}",
                          loc.where("reference"))

    # [sensor]
    if "sensor" in doc:
        st = _table(doc, "sensor", loc, ("quantum", "noise_std", "seed", "delay"))
        kw: dict[str, Any] = {}
        for k in ("quantum", "noise_std"):
            if k in st:
                kw[k] = _number(st[k], loc.where("sensor", key=k), nonneg=True)
            else:
                implicit.append(f"[sensor] {k}")
        for k in ("seed", "delay"):
            if k in st:
                if isinstance(st[k], bool) or not isinstance(st[k], int):
                    raise ConfigError(f"must be an integer, got {st[k]!r}", loc.where("sensor", key=k))
                kw[k] = st[k]
            else:
                implicit.append(f"[sensor] {k}")
        try:
            sensor = Sensor(**kw)
        except ConfigError as exc:
            raise ConfigError(str(exc), loc.where("sensor")) from None
    else:
        sensor = Sensor()
        implicit.append("[sensor] (ideal sensor)")

    # [controller_defaults]
    all_fields = {f.name for cls in CONTROLLER_TYPES.values() for f in fields(cls)}
    defaults = _table(doc, "controller_defaults", loc, sorted(all_fields)) if "controller_defaults" in doc else {}

    # [[controllers]]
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
            bad = [k for k in pt if k not in _PAPER_KEYS]
            if bad:
                raise ConfigError(f"unknown key {bad[0]!r}; accepted: {list(_PAPER_KEYS)}", psrc)
            paper = PaperRow(**{k: _number(v, f"{psrc}.{k}") for k, v in pt.items()})
        imp = tuple(n for n in names if n not in merged)
        entries.append(ControllerEntry(lab, cfg, paper, imp))
        implicit += [f"[[controllers]] {lab!r} {n}" for n in imp]

    # [sensitivity]
    sens = None
    if "sensitivity" in doc:
        s = _table(doc, "sensitivity", loc, _SENS_KEYS)

        def S(k: str) -> str:
            return loc.where("sensitivity", key=k)

        sens = SensitivitySpec(
            horizons=_numbers(s["horizons"], S("horizons"), positive=True) if "horizons" in s else (),
            ess=_strings(s["ess"], S("ess"), ESS_DEFINITIONS) if "ess" in s else (),
            settle_bands=_numbers(s["settle_bands"], S("settle_bands"), positive=True) if "settle_bands" in s else (),
            dts=_numbers(s["dts"], S("dts"), positive=True) if "dts" in s else (),
            readings=_strings(s["readings"], S("readings"), ("branch", "signal")) if "readings" in s else (),
            clip_rules=_strings(s["clip_rules"], S("clip_rules"), ("emax", "sqrt_emax")) if "clip_rules" in s else (),
        )
        for h in sens.horizons:
            if h <= ess_window:
                raise ConfigError(f"horizon {h:g} s must exceed ess_window = {ess_window:g} s", S("horizons"))
        for b in sens.settle_bands:
            if b >= 1:
                raise ConfigError(f"bands are fractions (0.02 = 2 %), got {b:g}", S("settle_bands"))
        for d in sens.dts:
            if d >= t_end:
                raise ConfigError(f"dt {d:g} s must be shorter than t_end", S("dts"))

    # [grid]
    grid = None
    if "grid" in doc:
        g = _table(doc, "grid", loc, _GRID_KEYS)
        for k in _GRID_KEYS:
            if k not in g:
                raise ConfigError(f"missing key {k!r}", loc.where("grid") + f" {k}")
        gc = _string(g["controller"], loc.where("grid", key="controller"))
        gb = _string(g["baseline"], loc.where("grid", key="baseline"))
        labels = {e.label: e for e in entries}
        if gc not in labels or not isinstance(labels[gc].config, NonlinearAIA):
            raise ConfigError(f"must be the label of a nonlinear_aia controller, got {gc!r}",
                              loc.where("grid", key="controller"))
        if gb not in labels:
            raise ConfigError(f"must be a controller label, got {gb!r}; labels: {sorted(labels)}",
                              loc.where("grid", key="baseline"))
        grid = GridSpec(gc, gb, _numbers(g["k_n"], loc.where("grid", key="k_n"), nonneg=True),
                        _numbers(g["e_max"], loc.where("grid", key="e_max"), positive=True))

    # [quick]
    quick = None
    if "quick" in doc:
        q = _table(doc, "quick", loc, _QUICK_KEYS)

        def Q(k: str) -> str:
            return loc.where("quick", key=k)

        quick = QuickSpec(
            t_end=_number(q["t_end"], Q("t_end"), positive=True) if "t_end" in q else None,
            ess_window=_number(q["ess_window"], Q("ess_window"), positive=True) if "ess_window" in q else None,
            horizons=_numbers(q["horizons"], Q("horizons"), positive=True) if "horizons" in q else None,
            dts=_numbers(q["dts"], Q("dts"), positive=True) if "dts" in q else None,
            k_n=_numbers(q["k_n"], Q("k_n"), nonneg=True) if "k_n" in q else None,
            e_max=_numbers(q["e_max"], Q("e_max"), positive=True) if "e_max" in q else None,
        )
        qt = quick.t_end if quick.t_end is not None else min(t_end, 2.0)
        qw = quick.ess_window if quick.ess_window is not None else min(ess_window, 0.1 * qt)
        if qw >= qt:
            raise ConfigError(f"ess_window {qw:g} must be shorter than t_end {qt:g}", Q("ess_window"))

    return Experiment(
        name=name, title=title, setting=setting, description=description, assumptions=assumptions,
        dt=dt, t_end=t_end, substeps=int(sub), settle_band=band, ess=ess, ess_window=ess_window,
        diverge_limit=diverge_limit, precision=precision, plant_table=dict(plant_table), plant=plant,
        reference=reference, sensor=sensor, controllers=tuple(entries),
        sensitivity=sens, grid=grid, quick=quick, source=source, text=text, implicit=tuple(implicit),
    )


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
    repo = Path(__file__).resolve().parents[2] / "experiments" / "paper"
    if repo.is_dir():
        return repo
    raise ConfigError("no experiments/paper folder found in the package or the source tree; "
                      "pass --experiments DIR")


def list_experiments(folder: str | Path) -> list[Path]:
    """The ``*.toml`` files of a folder, sorted by name."""
    return sorted(Path(folder).glob("*.toml"))


# --------------------------------------------------------------------------- results

@dataclass(frozen=True)
class Row:
    """Metrics of one controller in one run (NaN where undefined).

    Attributes
    ----------
    label, type : str
        Controller label and type.
    eta : float or None
        Fixed eta of an AIA controller (None otherwise).
    ess, ts, os : float
        Steady-state error (mm), settling time (s), overshoot (%).
    iae, ise, itae : float
        Integral criteria of e = r - y (true output).
    rise : float
        10-90 % rise time, s.
    kp, ki, kd, eta_final : float
        Gains and eta at the end of the run.
    max_abs_u, time_saturated : float
        Largest |u| and time spent at a u limit (s; 0 without limits).
    u_tv : float
        Total variation sum |u_k - u_{k-1}| (chatter of the command; NaN from a summary).
    n_faults, gain_overflow : int
        Fault count and samples with the gain-overflow flag.
    diverged_at : float or None
        Time (s) at which the run stopped, None if it did not.
    ess_def, horizon, band : str, float, float
        The metric definition used.
    """

    label: str
    type: str
    eta: float | None
    ess: float
    ts: float
    os: float
    iae: float
    ise: float
    itae: float
    rise: float
    kp: float
    ki: float
    kd: float
    eta_final: float
    max_abs_u: float
    time_saturated: float
    u_tv: float
    n_faults: int
    gain_overflow: int
    diverged_at: float | None
    ess_def: str
    horizon: float
    band: float

    @property
    def diverged(self) -> bool:
        """True if the run stopped early."""
        return self.diverged_at is not None

    def as_dict(self) -> dict[str, Any]:
        """Plain dict; NaN becomes None (strict JSON)."""
        out = dataclasses.asdict(self)
        for k, v in out.items():
            if isinstance(v, float) and not math.isfinite(v):
                out[k] = None
        return out


@dataclass(frozen=True)
class Variant:
    """Rows of all controllers under one alternative choice (a sensitivity case)."""

    group: str
    label: str
    params: Mapping[str, Any]
    rows: tuple[Row, ...]


@dataclass(frozen=True, eq=False)
class GridResult:
    """Summary figures of the nonlinear AIA over a (k_n, e_max) grid.

    Arrays have shape (len(k_n), len(e_max)); NaN where the run diverged.
    ``baseline`` holds the same figures of the baseline controller.
    """

    controller: str
    baseline_label: str
    k_n: np.ndarray
    e_max: np.ndarray
    itae: np.ndarray
    iae: np.ndarray
    os: np.ndarray
    ts: np.ndarray
    ess: np.ndarray
    diverged: np.ndarray
    baseline: Mapping[str, float]
    runtime: float


@dataclass(frozen=True, eq=False)
class SettingResult:
    """Everything one experiment produced.

    Attributes
    ----------
    experiment : Experiment
    responses : tuple of Response
        Main run, one per controller (full traces).
    rows : tuple of Row
        Main metrics (Table 1), one per controller.
    variants : tuple of Variant
        Sensitivity cases.
    grid : GridResult or None
    timings : dict
        Wall-clock seconds per stage.
    """

    experiment: Experiment
    responses: tuple[Response, ...] = ()
    rows: tuple[Row, ...] = ()
    variants: tuple[Variant, ...] = ()
    grid: GridResult | None = None
    timings: Mapping[str, float] = field(default_factory=dict)

    def row(self, label: str) -> Row:
        """The main row of a controller."""
        for r in self.rows:
            if r.label == label:
                return r
        raise KeyError(label)


def _eta_of(cfg: Any) -> float | None:
    return float(cfg.eta) if isinstance(cfg, AIA) else None


def row_from_response(resp: Response, cfg: Any, label: str, *, ess_def: str, band: float,
                      ess_window: float) -> Row:
    """Metrics of one response by :func:`aiactl.metrics.step_metrics` (interpolated crossings).

    ``ess_def`` "final" is |r_final - y(t_end)|; "mean" the time-mean of |e|
    over the last ``ess_window`` seconds.
    """
    n_ok = len(resp.t)
    div_at = int(resp.summary.get("diverged_at", -1))
    if div_at >= 0:
        n_ok = div_at
    horizon = float(resp.t[-1] - resp.t[0])
    if div_at >= 0:
        nan = math.nan
        return Row(label, cfg.TYPE, _eta_of(cfg), nan, nan, nan, nan, nan, nan, nan,
                   float(resp.kp[max(n_ok - 1, 0)]), float(resp.ki[max(n_ok - 1, 0)]),
                   float(resp.kd[max(n_ok - 1, 0)]), float(resp.eta[max(n_ok - 1, 0)]),
                   float(np.nanmax(np.abs(resp.u[:max(n_ok, 1)]))), nan, nan,
                   int(resp.summary.get("n_faults", 0)), resp.flag_count("gain_overflow"),
                   float(resp.t[div_at]), ess_def, horizon, band)
    m = resp.metrics(settling_band=band, ess_window=min(ess_window, horizon))
    ts = m.time_saturated
    if math.isnan(ts) and not (math.isfinite(cfg.u_min) or math.isfinite(cfg.u_max)):
        ts = 0.0
    ess = m.ess_final if ess_def == "final" else m.ess_mean
    return Row(label, cfg.TYPE, _eta_of(cfg), ess, m.settling_time, m.overshoot, m.iae, m.ise, m.itae,
               m.rise_time, float(resp.kp[-1]), float(resp.ki[-1]), float(resp.kd[-1]), float(resp.eta[-1]),
               m.max_abs_u, ts, float(np.sum(np.abs(np.diff(resp.u)))),
               int(resp.summary.get("n_faults", 0)), resp.flag_count("gain_overflow"),
               None, ess_def, horizon, band)


def row_from_summary(summary: Mapping[str, Any], i: int, cfg: Any, label: str, *, dt: float,
                     horizon: float, band: float) -> Row:
    """Metrics of run ``i`` of a batch from the C core's summary (no traces needed).

    Ess is |e(t_end)|; the settling time is the core's t_{j+1} definition.
    """
    g = {k: float(np.asarray(v)[i]) for k, v in summary.items()}
    div = int(g["diverged_at"])
    return Row(label, cfg.TYPE, _eta_of(cfg), g["final_error"], g["settling_time"], g["overshoot"],
               g["iae"], g["ise"], g["itae"], g["rise_time"], g["final_kp"], g["final_ki"], g["final_kd"],
               math.nan, g["max_abs_u"], g["time_saturated"], math.nan, int(g["n_faults"]), 0,
               div * dt if div >= 0 else None, "final", horizon, band)


def _truncate(resp: Response, n: int) -> Response:
    """The first n samples of a response (the summary is left as is: use the metrics)."""
    sl = slice(0, n)
    div = int(resp.summary.get("diverged_at", -1))
    summ = dict(resp.summary)
    if div >= n:
        summ["diverged_at"] = -1
    return dataclasses.replace(resp, t=resp.t[sl], r=resp.r[sl], y=resp.y[sl], ym=resp.ym[sl], u=resp.u[sl],
                               kp=resp.kp[sl], ki=resp.ki[sl], kd=resp.kd[sl], eta=resp.eta[sl],
                               i_term=resp.i_term[sl], faults=resp.faults[sl], summary=summ)


def rows_from_responses(responses: Sequence[Response], exp: Experiment, configs: Sequence[Any] | None = None, *,
                        ess_def: str | None = None, band: float | None = None,
                        horizon: float | None = None) -> tuple[Row, ...]:
    """Rows of a set of responses (optionally cut to a shorter horizon)."""
    cfgs = configs if configs is not None else [c.config for c in exp.controllers]
    out = []
    for resp, cfg in zip(responses, cfgs):
        r = resp
        if horizon is not None:
            n = int(round(horizon / exp.dt)) + 1
            if n < len(resp.t):
                r = _truncate(resp, n)
        out.append(row_from_response(r, cfg, resp.label, ess_def=ess_def or exp.ess,
                                     band=band if band is not None else exp.settle_band,
                                     ess_window=exp.ess_window))
    return tuple(out)


# --------------------------------------------------------------------------- running

def _batch(exp: Experiment, configs: Sequence[Any], labels: Sequence[str], *, t_end: float | None = None,
           dt: float | None = None, traces: bool = True) -> Any:
    return simulate_batch(exp.plant, list(configs), exp.reference, t_end or exp.t_end, dt or exp.dt,
                          substeps=exp.substeps, sensor=exp.sensor, settle_band=exp.settle_band,
                          diverge_limit=exp.diverge_limit, precision=exp.precision, traces=traces,
                          labels=list(labels))


def _responses(batch: Any) -> tuple[Response, ...]:
    return tuple(batch.response(i) for i in range(len(batch)))


def run_experiment(exp: Experiment, *, sensitivity: bool = True, grid: bool = True,
                   tick: Callable[[str], None] | None = None) -> SettingResult:
    """Run an experiment: the main comparison, the sensitivity sweeps and the grid.

    Parameters
    ----------
    exp : Experiment
        A loaded experiment (apply :meth:`Experiment.with_quick` first for a short run).
    sensitivity, grid : bool
        Run the ``[sensitivity]`` sweeps and the ``[grid]``, if the file has them.
    tick : callable, optional
        Called with a stage name after each stage (progress reporting).

    Returns
    -------
    SettingResult
    """
    tick = tick or (lambda s: None)
    timings: dict[str, float] = {}
    cfgs = [c.config for c in exp.controllers]
    labels = exp.labels
    t0 = time.perf_counter()
    main = _responses(_batch(exp, cfgs, labels))
    rows = rows_from_responses(main, exp)
    timings["main"] = time.perf_counter() - t0
    tick("main")
    variants: list[Variant] = []
    sens = exp.sensitivity if sensitivity else None
    if sens is not None:
        t1 = time.perf_counter()
        variants += _sens_horizon(exp, main, sens)
        for b in sens.settle_bands:
            variants.append(Variant("settle_band", f"band {100 * b:g} %", {"settle_band": b},
                                    rows_from_responses(main, exp, band=b)))
        timings["horizon_band"] = time.perf_counter() - t1
        tick("horizon")
        t1 = time.perf_counter()
        for d in sens.dts:
            if d == exp.dt:
                rr = tuple(row_from_summary(_summary_of(main), i, c, lab, dt=d, horizon=exp.t_end,
                                            band=exp.settle_band) for i, (c, lab) in enumerate(zip(cfgs, labels)))
            else:
                b = _batch(exp, cfgs, labels, dt=d, traces=False)
                rr = tuple(row_from_summary(b.summary, i, c, lab, dt=d, horizon=exp.t_end, band=exp.settle_band)
                           for i, (c, lab) in enumerate(zip(cfgs, labels)))
            variants.append(Variant("dt", f"dt = {d:g} s", {"dt": d}, rr))
        timings["dt"] = time.perf_counter() - t1
        tick("dt")
        t1 = time.perf_counter()
        for rd in sens.readings:
            alt = [c.replace(reading=rd) if isinstance(c, (AIA, NonlinearAIA)) else c for c in cfgs]
            if all(a == c for a, c in zip(alt, cfgs)):
                rr = rows
            else:
                rr = rows_from_responses(_responses(_batch(exp, alt, labels)), exp, alt)
            variants.append(Variant("reading", f"reading = {rd}", {"reading": rd}, rr))
        for cr in sens.clip_rules:
            idx = [i for i, c in enumerate(cfgs) if isinstance(c, NonlinearAIA)]
            alt = [cfgs[i].replace(clip=cr) for i in idx]
            if all(a == cfgs[i] for a, i in zip(alt, idx)):
                rr = rows
            else:
                new = rows_from_responses(_responses(_batch(exp, alt, [labels[i] for i in idx])), exp, alt)
                lst = list(rows)
                for i, r in zip(idx, new):
                    lst[i] = r
                rr = tuple(lst)
            variants.append(Variant("clip", f"clip = {cr}", {"clip": cr}, rr))
        timings["reading_clip"] = time.perf_counter() - t1
        tick("reading")
    gres = None
    if grid and exp.grid is not None:
        gres = run_grid(exp)
        timings["grid"] = gres.runtime
        tick("grid")
    return SettingResult(exp, main, rows, tuple(variants), gres, timings)


def _summary_of(responses: Sequence[Response]) -> dict[str, np.ndarray]:
    keys = responses[0].summary.keys()
    return {k: np.array([r.summary[k] for r in responses]) for k in keys}


def _sens_horizon(exp: Experiment, main: Sequence[Response], sens: SensitivitySpec) -> list[Variant]:
    if not sens.horizons:
        return []
    defs = sens.ess or (exp.ess,)
    hmax = max(sens.horizons)
    if hmax <= exp.t_end + 1e-12:
        long = main
    else:
        long = _responses(_batch(exp, [c.config for c in exp.controllers], exp.labels, t_end=hmax))
    out = []
    for h in sens.horizons:
        for d in defs:
            out.append(Variant("horizon_ess", f"t_end = {h:g} s, Ess {d}", {"horizon": h, "ess": d},
                               rows_from_responses(long, exp, ess_def=d, horizon=h)))
    return out


def run_grid(exp: Experiment) -> GridResult:
    """The (k_n, e_max) grid of the nonlinear AIA and its baseline, in one ``simulate_batch`` call.

    Figures are the C core's summary (ITAE, IAE, overshoot, settling, |e(t_end)|).
    """
    g = exp.grid
    if g is None:
        raise ConfigError("the experiment has no [grid] table", exp.source)
    base = exp.entry(g.controller).config
    ref = exp.entry(g.baseline).config
    cfgs = [base.replace(k_n=k, e_max=e) for k in g.k_n for e in g.e_max] + [ref]
    labels = [f"k_n={k:g},e_max={e:g}" for k in g.k_n for e in g.e_max] + [g.baseline]
    t0 = time.perf_counter()
    b = _batch(exp, cfgs, labels, traces=False)
    rt = time.perf_counter() - t0
    s = b.summary
    shape = (len(g.k_n), len(g.e_max))

    def arr(key: str) -> np.ndarray:
        return np.asarray(s[key][:-1], dtype=float).reshape(shape)

    div = (np.asarray(s["diverged_at"][:-1]) >= 0).reshape(shape)
    baseline = {"itae": float(s["itae"][-1]), "iae": float(s["iae"][-1]), "os": float(s["overshoot"][-1]),
                "ts": float(s["settling_time"][-1]), "ess": float(s["final_error"][-1]),
                "diverged": bool(s["diverged_at"][-1] >= 0)}
    return GridResult(g.controller, g.baseline, np.array(g.k_n), np.array(g.e_max), arr("itae"), arr("iae"),
                      arr("overshoot"), arr("settling_time"), arr("final_error"), div, baseline, rt)


# --------------------------------------------------------------------------- text output

def _fmt(v: Any) -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        x = float(v)
        return "—" if not math.isfinite(x) else f"{x:.4g}"
    return str(v)


def format_rows(rows: Sequence[Row], paper: Mapping[str, PaperRow | None] | None = None) -> str:
    """Aligned text table of rows, with the paper's Ess, Ts, OS beside ours when given."""
    paper = paper or {}
    head = ["controller", "Ess", "(paper)", "Ts s", "(paper)", "OS %", "(paper)", "IAE", "ITAE", "Kp end",
            "max|u|", "note"]
    body = []
    for r in rows:
        p = paper.get(r.label)
        note = f"diverged at {r.diverged_at:.4g} s" if r.diverged else ("gain overflow" if r.gain_overflow else "")
        body.append([r.label, _fmt(r.ess), _fmt(p.ess if p else None), _fmt(r.ts), _fmt(p.ts if p else None),
                     _fmt(r.os), _fmt(p.os if p else None), _fmt(r.iae), _fmt(r.itae), _fmt(r.kp),
                     _fmt(r.max_abs_u), note])
    w = [max(len(x[j]) for x in [head] + body) for j in range(len(head))]
    lines = ["  ".join(h.ljust(w[0]) if j == 0 else h.rjust(w[j]) for j, h in enumerate(head)).rstrip()]
    lines.append("  ".join("-" * x for x in w))
    for b in body:
        lines.append("  ".join(c.ljust(w[0]) if j == 0 else c.rjust(w[j]) for j, c in enumerate(b)).rstrip())
    return "\n".join(lines)


# --------------------------------------------------------------------------- CLI

def add_cli(subparsers: Any) -> None:
    """Register the ``run`` verb."""
    p = subparsers.add_parser(
        "run", help="run one experiment file (controllers side by side)",
        description="Run one experiment TOML (plant, reference, sensor, controllers, optional paper "
        "numbers, sensitivity sweeps and a nonlinear-gain grid; format in docs/reproduction.md). "
        "Prints the comparison table; with --out writes the tables (CSV, JSON), traces, figures "
        "and report.md / report.html.")
    p.add_argument("file", metavar="FILE.toml", help="experiment file, e.g. experiments/paper/table1-paper.toml")
    p.add_argument("--out", default=None, metavar="DIR", help="write results into DIR (created or replaced)")
    p.add_argument("--json", action="store_true", help="print machine-readable JSON instead of the table")
    p.add_argument("--quick", action="store_true", help="short horizons and a small grid (tests)")
    p.add_argument("--no-grid", action="store_true", help="skip the (k_n, e_max) grid")
    p.add_argument("--no-sensitivity", action="store_true", help="skip the sensitivity sweeps")
    p.add_argument("--full-traces", action="store_true", help="write every sample to the trace CSVs (large)")


def run_cli(args: argparse.Namespace, *, emit: Callable[[str], None], progress: Callable[..., Any]) -> int:
    """Handler of ``aiactl run``; returns the exit code (1 if a run diverged)."""
    exp = load_experiment(args.file)
    if getattr(args, "quick", False):
        exp = exp.with_quick()
    do_sens = not getattr(args, "no_sensitivity", False) and exp.sensitivity is not None
    do_grid = not getattr(args, "no_grid", False) and exp.grid is not None
    bar = progress(1 + 3 * do_sens + do_grid + (1 if args.out else 0), f"run {exp.name}")
    t0 = time.perf_counter()
    try:
        # the output folder is locked for the whole run and swapped in whole at the end
        with maybe_output_folder(args.out) as dest:
            res = run_experiment(exp, sensitivity=do_sens, grid=do_grid, tick=lambda s: bar.update(1))
            if dest is not None:
                from .report import write_results
                write_results([res], dest, command=_command(), quick=exp.quick_applied,
                              full_traces=getattr(args, "full_traces", False), runtime=time.perf_counter() - t0)
                bar.update(1)
    finally:
        bar.close()
    from .guards import response_warnings
    from .report.verdicts import setting_verdicts
    for w in response_warnings(res.responses):
        sys.stderr.write(f"aiactl run: warning: {w}\n")
    verdicts = setting_verdicts(res)
    if args.json:
        payload = {"experiment": exp.describe(), "rows": [r.as_dict() for r in res.rows],
                   "variants": [{"group": v.group, "label": v.label, "params": dict(v.params),
                                 "rows": [r.as_dict() for r in v.rows]} for v in res.variants],
                   "verdicts": [v.as_dict() for v in verdicts]}
        emit(json.dumps(payload, indent=2, allow_nan=False, default=str))
    else:
        emit(f"{exp.title}  [{exp.source}]")
        emit(f"plant {exp.plant_name()}, {exp.reference.describe()}, dt = {exp.dt:g} s, t_end = {exp.t_end:g} s, "
             f"Ess = {exp.ess}, band {100 * exp.settle_band:g} %")
        emit(format_rows(res.rows, {c.label: c.paper for c in exp.controllers}))
        for v in verdicts:
            emit(f"  [{v.verdict}] {v.claim}: {v.reason}")
        if args.out:
            emit(f"wrote {args.out}/report.md, report.html, tables/, traces/, figures/")
    return 0


def _command() -> str:
    import shlex
    import sys
    argv = sys.argv[1:] if sys.argv and Path(sys.argv[0]).name in ("aiactl", "__main__.py", "cli.py") else sys.argv[1:]
    return "aiactl " + shlex.join(argv)
