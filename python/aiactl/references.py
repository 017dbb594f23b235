"""Reference signals: step, multi-step, ramp, sine, and arrays from a file.

Each reference gives its values on the simulation grid t_k = k dt and, when it
is a step, the step's initial and final values used by the step metrics.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import math
import numbers
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Union

import numpy as np

from ._files import CSV_LIMIT, confine, csv_rows, read_text
from .errors import ConfigError

__all__ = ["Step", "MultiStep", "Ramp", "Sine", "ArrayReference", "Reference",
           "as_reference", "reference_from_toml"]


def _f(name: str, v: Any) -> float:
    if isinstance(v, bool):
        raise ConfigError(f"{name} must be a number, got {v!r}")
    try:
        x = float(v)
    except (TypeError, ValueError, OverflowError):
        raise ConfigError(f"{name} must be a number within the float range, got {v!r}") from None
    if not math.isfinite(x):
        raise ConfigError(f"{name} must be finite, got {v!r}")
    return x


class _ReferenceInterface(ABC):
    """What every reference provides to the simulator and the step metrics (documented once)."""

    @abstractmethod
    def values(self, t: np.ndarray) -> np.ndarray:
        """The reference on a time grid.

        Parameters
        ----------
        t : ndarray
            Sample instants, s.

        Returns
        -------
        ndarray
            r(t_k), same shape as `t`.
        """
        ...

    @property
    @abstractmethod
    def r_initial(self) -> float:
        """Value before the reference starts moving (the plant starts at rest there)."""
        ...

    @property
    @abstractmethod
    def r_final(self) -> float:
        """Final value (NaN for a reference without one, such as a sine)."""
        ...

    @property
    @abstractmethod
    def is_step(self) -> bool:
        """True if the step metrics apply (one step from r_initial to r_final)."""
        ...

    @abstractmethod
    def describe(self) -> str:
        """One line of text for reports."""
        ...


@dataclass(frozen=True)
class Step(_ReferenceInterface):
    """Step from `initial` to `final` at `t_step` (s); the plant starts at rest at `initial`.

    Parameters
    ----------
    final : float
        Value after the step, error units (mm for the IPA).
    initial : float
        Value before the step; a non-zero value starts the plant at rest there.
    t_step : float
        Instant of the step, s (>= 0).

    Raises
    ------
    ConfigError
        For non-finite values, ``t_step < 0`` or ``final == initial``.

    Examples
    --------
    >>> import numpy as np
    >>> Step(final=150.0, initial=50.0, t_step=1.0).values(np.array([0.0, 1.0, 2.0]))
    array([ 50., 150., 150.])
    """

    final: float = 100.0
    initial: float = 0.0
    t_step: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "final", _f("final", self.final))
        object.__setattr__(self, "initial", _f("initial", self.initial))
        t = _f("t_step", self.t_step)
        if t < 0:
            raise ConfigError(f"t_step must be >= 0, got {t}")
        object.__setattr__(self, "t_step", t)
        if self.final == self.initial:
            raise ConfigError("a step needs final != initial")

    def values(self, t: np.ndarray) -> np.ndarray:
        return np.where(t >= self.t_step - 1e-12, self.final, self.initial)

    @property
    def r_initial(self) -> float:
        return self.initial

    @property
    def r_final(self) -> float:
        return self.final

    @property
    def is_step(self) -> bool:
        return True

    def describe(self) -> str:
        return f"step {self.initial:g} -> {self.final:g} at t = {self.t_step:g} s"


@dataclass(frozen=True, init=False)
class MultiStep(_ReferenceInterface):
    """Piecewise-constant reference: `values[i]` from `times[i]` on, `initial` before `times[0]`.

    Parameters
    ----------
    times : sequence of float
        Switching instants, s: >= 0 and increasing.
    values : sequence of float
        Value from each instant on (as many as `times`), as in TOML; kept as
        the attribute :attr:`levels` (``values(t)`` is the reference's method).
    initial : float
        Value before ``times[0]``.

    Raises
    ------
    ConfigError
        For mismatched lengths, non-increasing times or non-finite values.
    TypeError
        When `values` is not given.

    Examples
    --------
    >>> import numpy as np
    >>> ms = MultiStep(times=(0.0, 2.0), values=(50.0, 100.0))
    >>> ms.values(np.array([1.0, 3.0])), ms.levels
    (array([ 50., 100.]), (50.0, 100.0))
    """

    times: tuple[float, ...]
    levels: tuple[float, ...]
    initial: float = 0.0

    def __init__(self, times: Any, values: Any = None, initial: float = 0.0) -> None:
        if values is None:
            raise TypeError("MultiStep() missing the values, e.g. MultiStep(times=(0, 2), values=(50, 100))")
        t = tuple(_f("times", v) for v in times)
        v = tuple(_f("values", x) for x in values)
        if len(t) != len(v) or not t:
            raise ConfigError("multistep needs as many times as values (at least one)")
        if any(b <= a for a, b in zip(t, t[1:])) or t[0] < 0:
            raise ConfigError(f"multistep times must be >= 0 and increasing, got {list(t)}")
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "levels", v)
        object.__setattr__(self, "initial", _f("initial", initial))

    def values(self, t: np.ndarray) -> np.ndarray:
        idx = np.searchsorted(np.asarray(self.times), t + 1e-12, side="right")
        table = np.concatenate([[self.initial], self.levels])
        return table[idx]

    @property
    def r_initial(self) -> float:
        return self.initial

    @property
    def r_final(self) -> float:
        return self.levels[-1]

    @property
    def is_step(self) -> bool:
        return len(self.times) == 1

    def describe(self) -> str:
        return "multistep " + ", ".join(f"{v:g} at {t:g} s" for t, v in zip(self.times, self.levels))


@dataclass(frozen=True)
class Ramp(_ReferenceInterface):
    """Ramp of `slope` per second from `initial` starting at `t_start`, held at `final` if given.

    Parameters
    ----------
    slope : float
        Rate, error units per second.
    initial : float
        Value until `t_start`.
    t_start : float
        Start of the ramp, s.
    final : float or None
        Value at which the ramp stops and holds; None = no end.

    Examples
    --------
    >>> import numpy as np
    >>> Ramp(slope=10.0, final=15.0).values(np.array([0.0, 1.0, 2.0]))
    array([ 0., 10., 15.])
    """

    slope: float
    initial: float = 0.0
    t_start: float = 0.0
    final: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "slope", _f("slope", self.slope))
        object.__setattr__(self, "initial", _f("initial", self.initial))
        object.__setattr__(self, "t_start", _f("t_start", self.t_start))
        if self.final is not None:
            object.__setattr__(self, "final", _f("final", self.final))

    def values(self, t: np.ndarray) -> np.ndarray:
        r = self.initial + self.slope * np.clip(t - self.t_start, 0.0, None)
        if self.final is not None:
            r = np.minimum(r, self.final) if self.slope >= 0 else np.maximum(r, self.final)
        return r

    @property
    def r_initial(self) -> float:
        return self.initial

    @property
    def r_final(self) -> float:
        return self.final if self.final is not None else math.nan

    @property
    def is_step(self) -> bool:
        return False

    def describe(self) -> str:
        return f"ramp {self.slope:g}/s from {self.initial:g} at {self.t_start:g} s"


@dataclass(frozen=True)
class Sine(_ReferenceInterface):
    """offset + amplitude sin(2 pi frequency t + phase).

    Parameters
    ----------
    amplitude : float
        Amplitude, error units.
    frequency : float
        Frequency, Hz (> 0).
    offset : float
        Mean value, error units.
    phase : float
        Phase at t = 0, rad.

    Examples
    --------
    >>> import numpy as np
    >>> Sine(amplitude=10.0, frequency=0.25, offset=50.0).values(np.array([0.0, 1.0])).round(6)
    array([50., 60.])
    """

    amplitude: float
    frequency: float
    offset: float = 0.0
    phase: float = 0.0

    def __post_init__(self) -> None:
        for n in ("amplitude", "frequency", "offset", "phase"):
            object.__setattr__(self, n, _f(n, getattr(self, n)))
        if self.frequency <= 0:
            raise ConfigError(f"frequency must be > 0 Hz, got {self.frequency}")

    def values(self, t: np.ndarray) -> np.ndarray:
        return self.offset + self.amplitude * np.sin(2 * np.pi * self.frequency * t + self.phase)

    @property
    def r_initial(self) -> float:
        return self.offset + self.amplitude * math.sin(self.phase)

    @property
    def r_final(self) -> float:
        return math.nan

    @property
    def is_step(self) -> bool:
        return False

    def describe(self) -> str:
        return f"sine {self.amplitude:g} at {self.frequency:g} Hz around {self.offset:g}"


@dataclass(frozen=True, eq=False)
class ArrayReference(_ReferenceInterface):
    """Samples (t, r), held between samples (zero-order hold) onto the simulation grid.

    Parameters
    ----------
    t : array_like
        Sample instants, s, increasing.
    r : array_like
        Reference values at those instants (same length), finite.
    source : str
        Where the samples came from, for messages and reports.

    Raises
    ------
    ConfigError
        For mismatched lengths, non-increasing times or non-finite values.

    Examples
    --------
    >>> import numpy as np
    >>> ref = ArrayReference(np.array([0.0, 1.0]), np.array([0.0, 20.0]))
    >>> ref.values(np.array([0.5, 1.5]))
    array([ 0., 20.])
    """

    t: np.ndarray
    r: np.ndarray
    source: str = "array"

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float).ravel()
        r = np.asarray(self.r, dtype=float).ravel()
        if t.size != r.size or t.size == 0:
            raise ConfigError("reference arrays t and r must have the same non-zero length", self.source)
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(r))):
            raise ConfigError("reference arrays must be finite", self.source)
        if np.any(np.diff(t) <= 0):
            raise ConfigError("reference times must be increasing", self.source)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "r", r)

    def values(self, t: np.ndarray) -> np.ndarray:
        idx = np.clip(np.searchsorted(self.t, t + 1e-12, side="right") - 1, 0, self.t.size - 1)
        return self.r[idx]

    @property
    def r_initial(self) -> float:
        return float(self.r[0])

    @property
    def r_final(self) -> float:
        return float(self.r[-1])

    @property
    def is_step(self) -> bool:
        return False

    def describe(self) -> str:
        return f"array from {self.source} ({self.t.size} samples)"

    @classmethod
    def from_csv(cls, path: str | Path, time_col: str = "t", value_col: str = "r") -> "ArrayReference":
        """Read a CSV with a header (extra columns are ignored).

        The file must be a regular file of at most ``aiactl._files.CSV_LIMIT``
        bytes.  Messages name the line and column, never echo a line's text
        (so a wrong path cannot print another file's content).

        Parameters
        ----------
        path : str or Path
            The CSV file.
        time_col, value_col : str
            Header names of the time (s) and the reference columns.

        Returns
        -------
        ArrayReference

        Raises
        ------
        ConfigError
            Naming the file and the line of a missing column or a bad row.
        """
        p = Path(path)
        text = read_text(p, "reference CSV", CSV_LIMIT)
        ts: list[float] = []
        rs: list[float] = []
        rows = csv_rows(text, str(p))
        first = next(rows, None)
        if first is None:
            raise ConfigError("empty file; expected a header line", str(p))
        header = [h.strip() for h in first[1]]
        for col in (time_col, value_col):
            if col not in header:
                found = f"found {header}" if _looks_like_header(header) else \
                    f"the first line is not a CSV header ({len(header)} column{'s' * (len(header) != 1)})"
                raise ConfigError(f"no column {col!r} in the header; {found}", f"{p}:1")
        it, ir = header.index(time_col), header.index(value_col)
        for lineno, row in rows:
            if not row or all(not c.strip() for c in row):
                continue
            vals = []
            for col, i in ((time_col, it), (value_col, ir)):
                if i >= len(row):
                    raise ConfigError(f"the row has {len(row)} cells, no value in column {col!r}", f"{p}:{lineno}")
                try:
                    v = float(row[i])
                except ValueError:
                    raise ConfigError(f"column {col!r} is not a number", f"{p}:{lineno}") from None
                if not math.isfinite(v):
                    raise ConfigError(f"column {col!r} is not finite ({v})", f"{p}:{lineno}")
                vals.append(v)
            ts.append(vals[0])
            rs.append(vals[1])
        if not ts:
            raise ConfigError("no data rows", str(p))
        return cls(np.array(ts), np.array(rs), source=str(p))


_HEADER_NAME = re.compile(r"^[\w .%()\[\]/-]{0,40}$")


def _looks_like_header(names: list[str]) -> bool:
    """True if a first line looks like CSV column names (safe to repeat in a message)."""
    return len(names) >= 2 and all(_HEADER_NAME.match(n) for n in names)


Reference = Union[Step, MultiStep, Ramp, Sine, ArrayReference]





def as_reference(ref: Any) -> Reference:
    """A number is a step from 0 to it; a Reference is returned as is."""
    if isinstance(ref, (Step, MultiStep, Ramp, Sine, ArrayReference)):
        return ref
    if isinstance(ref, numbers.Real) and not isinstance(ref, bool):
        return Step(final=float(ref))
    raise ConfigError("reference must be a number (a step from 0 to it) or a Step/MultiStep/Ramp/Sine/"
                      f"ArrayReference (for samples: ArrayReference(t, r)), got {type(ref).__name__}")


def reference_from_toml(table: Mapping[str, Any], source: str = "[reference]", base: Path | None = None) -> Reference:
    """Reference from a TOML table: kind = step | multistep | ramp | sine | file | array (t, r lists)."""
    if not isinstance(table, Mapping):
        raise ConfigError("the reference must be a table", source)
    kind = table.get("type", "step")
    allowed = {
        "step": {"final", "initial", "t_step"},
        "multistep": {"times", "values", "initial"},
        "ramp": {"slope", "initial", "t_start", "final"},
        "sine": {"amplitude", "frequency", "offset", "phase"},
        "file": {"path", "time_col", "value_col"},
        "array": {"t", "r"},
    }
    if not isinstance(kind, str) or kind not in allowed:
        raise ConfigError(f"type must be one of {sorted(allowed)}, got {kind!r}", source)
    extra = set(table) - allowed[kind] - {"type"}
    if extra:
        raise ConfigError(f"unknown key(s) {sorted(extra)} for type = {kind!r}; accepted: {sorted(allowed[kind])}", source)
    try:
        if kind == "step":
            return Step(**{k: table[k] for k in allowed["step"] if k in table})
        if kind == "multistep":
            return MultiStep(tuple(table.get("times", ())), tuple(table.get("values", ())), table.get("initial", 0.0))
        if kind == "ramp":
            if "slope" not in table:
                raise ConfigError("missing key 'slope'")
            return Ramp(**{k: table[k] for k in allowed["ramp"] if k in table})
        if kind == "sine":
            for k in ("amplitude", "frequency"):
                if k not in table:
                    raise ConfigError(f"missing key {k!r}")
            return Sine(**{k: table[k] for k in allowed["sine"] if k in table})
        if kind == "array":
            for k in ("t", "r"):
                if k not in table:
                    raise ConfigError(f"missing key {k!r}")
            try:
                t_arr = np.asarray(table["t"], dtype=float)
                r_arr = np.asarray(table["r"], dtype=float)
            except (TypeError, ValueError, OverflowError):
                raise ConfigError("t and r must be lists of numbers") from None
            return ArrayReference(t_arr, r_arr, source=source)
        if "path" not in table:
            raise ConfigError("missing key 'path'")
        if not isinstance(table["path"], str) or not table["path"]:
            raise ConfigError(f"path must be a file name, got {table['path']!r}")
        p = Path(table["path"])
        if base is not None:
            p = confine(p, base, source, "reference path")
        return ArrayReference.from_csv(p, table.get("time_col", "t"), table.get("value_col", "r"))
    except ConfigError as exc:
        if exc.source:
            raise
        raise ConfigError(str(exc), source) from None
    except TypeError as exc:
        raise ConfigError(str(exc), source) from None
