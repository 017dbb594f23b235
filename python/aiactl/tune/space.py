"""Search spaces for controller tuning.

A :class:`SearchSpace` is an ordered list of :class:`ParamSpec` (one per
tuned parameter).  It maps between *physical* parameter values and the unit
cube ``[0, 1]^d`` in which the optimiser (:func:`aiactl.tune.pso.pso_minimize`)
moves its particles.  A ``"log"`` parameter is uniform in ``log(x)``, so a
range such as ``1e-4 .. 10`` is searched evenly over its five decades.

Parameters are written as ``name=low:high`` or ``name=low:high:log``
(see :func:`parse_param`), or in TOML as ``[tune.params]`` tables
(see :func:`from_toml_table`).  :meth:`SearchSpace.apply` writes a point into
a copy of a frozen dataclass configuration.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Iterable, Mapping, Sequence
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "ParamSpec",
    "SearchSpace",
    "parse_param",
    "from_toml_table",
    "numeric_fields",
]

Scale = Literal["lin", "log"]

PARAM_SYNTAX = (
    "accepted syntax: NAME=LOW:HIGH or NAME=LOW:HIGH:SCALE with SCALE 'lin' or "
    "'log', e.g. 'kp=0:200' or 'eta=1e-4:10:log' (NAME may be dotted, e.g. "
    "'controller.kp=0:200', to reach a nested dataclass)"
)
TOML_SYNTAX = (
    "accepted TOML forms under [tune.params]: kp = [0, 200], "
    "eta = [1e-4, 10, \"log\"], or eta = {low = 1e-4, high = 10, scale = \"log\"}"
)

_NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*$")


@dataclasses.dataclass(frozen=True)
class ParamSpec:
    """One tuned parameter and its search range.

    Parameters
    ----------
    name : str
        Field name in the configuration dataclass.  A dotted name such as
        ``"controller.kp"`` addresses a field of a nested dataclass.
    low, high : float
        Search bounds, ``low < high``, both finite.
    scale : {"lin", "log"}
        ``"lin"`` searches uniformly in ``x``; ``"log"`` uniformly in
        ``log(x)`` and needs ``low > 0``.

    Raises
    ------
    ValueError
        If the name is not an identifier (or dotted identifiers), the bounds
        are not finite, ``low >= high``, the scale is unknown, or a log
        scale has ``low <= 0``.

    Examples
    --------
    >>> ParamSpec("eta", 1e-4, 10.0, "log")
    ParamSpec(name='eta', low=0.0001, high=10.0, scale='log')
    """

    name: str
    low: float
    high: float
    scale: Scale = "lin"

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not _NAME_RE.match(self.name):
            raise ValueError(
                f"parameter name {self.name!r} is not a valid field name; use a "
                "Python identifier, or dotted identifiers for nested fields "
                "(e.g. 'kp' or 'controller.kp')"
            )
        for attr in ("low", "high"):
            value = getattr(self, attr)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
                raise ValueError(
                    f"parameter {self.name!r}: {attr} must be a number, got "
                    f"{value!r}; {PARAM_SYNTAX}"
                )
            if not math.isfinite(float(value)):
                raise ValueError(
                    f"parameter {self.name!r}: {attr} must be finite, got {value!r}"
                )
            object.__setattr__(self, attr, float(value))
        if self.scale not in ("lin", "log"):
            raise ValueError(
                f"parameter {self.name!r}: unknown scale {self.scale!r}; use 'lin' "
                "or 'log'"
            )
        if not self.low < self.high:
            raise ValueError(
                f"parameter {self.name!r}: low ({self.low:g}) must be smaller than "
                f"high ({self.high:g}); swap or widen the bounds"
            )
        if self.scale == "log" and self.low <= 0.0:
            raise ValueError(
                f"parameter {self.name!r}: a 'log' scale needs low > 0, got low = "
                f"{self.low:g}; use a positive lower bound (e.g. "
                f"'{self.name}=1e-4:{self.high:g}:log') or scale 'lin'"
            )

    def __str__(self) -> str:
        text = f"{self.name}={self.low:g}:{self.high:g}"
        return text + (":log" if self.scale == "log" else "")


def parse_param(text: str) -> ParamSpec:
    """Parse ``"name=low:high"`` or ``"name=low:high:scale"``.

    Parameters
    ----------
    text : str
        For example ``"kp=0:200"`` or ``"eta=1e-4:10:log"``.  Whitespace
        around the tokens is ignored.

    Returns
    -------
    ParamSpec

    Raises
    ------
    ValueError
        On bad syntax, non-numeric bounds, ``low >= high``, an unknown scale
        or a log scale with ``low <= 0``.  The message shows the accepted
        syntax.

    Examples
    --------
    >>> parse_param("eta=1e-4:10:log")
    ParamSpec(name='eta', low=0.0001, high=10.0, scale='log')
    """
    if not isinstance(text, str):
        raise ValueError(f"expected a string such as 'kp=0:200', got {text!r}")
    name, sep, rng = text.partition("=")
    name = name.strip()
    if not sep or not name:
        raise ValueError(f"cannot parse parameter {text!r}: missing 'NAME='; {PARAM_SYNTAX}")
    parts = [p.strip() for p in rng.split(":")]
    if len(parts) not in (2, 3) or any(p == "" for p in parts):
        raise ValueError(
            f"cannot parse parameter {text!r}: expected LOW:HIGH or LOW:HIGH:SCALE "
            f"after '='; {PARAM_SYNTAX}"
        )
    bounds: list[float] = []
    for label, token in zip(("LOW", "HIGH"), parts[:2]):
        try:
            bounds.append(float(token))
        except ValueError:
            raise ValueError(
                f"cannot parse parameter {text!r}: {label} {token!r} is not a "
                f"number; {PARAM_SYNTAX}"
            ) from None
    scale = parts[2].lower() if len(parts) == 3 else "lin"
    if scale not in ("lin", "log"):
        raise ValueError(
            f"cannot parse parameter {text!r}: unknown scale {parts[2]!r}; {PARAM_SYNTAX}"
        )
    try:
        return ParamSpec(name, bounds[0], bounds[1], scale)  # type: ignore[arg-type]
    except ValueError as exc:
        raise ValueError(f"invalid parameter {text!r}: {exc}; {PARAM_SYNTAX}") from None


def numeric_fields(config: Any) -> list[str]:
    """List the numeric fields of a dataclass instance, nested ones dotted.

    A field is numeric if its current value is an ``int`` or ``float``
    (``bool`` excluded) and it can be set through ``dataclasses.replace``
    (``init=True``).  Fields holding dataclass instances are descended into.

    Parameters
    ----------
    config : dataclass instance

    Returns
    -------
    list of str

    Examples
    --------
    >>> from aiactl import PI
    >>> numeric_fields(PI())[:4]
    ['kp', 'ki', 'u_min', 'u_max']
    """
    out: list[str] = []
    if not (dataclasses.is_dataclass(config) and not isinstance(config, type)):
        return out
    for f in dataclasses.fields(config):
        if not f.init:
            continue
        value = getattr(config, f.name)
        if _is_number(value):
            out.append(f.name)
        elif dataclasses.is_dataclass(value) and not isinstance(value, type):
            out.extend(f"{f.name}.{sub}" for sub in numeric_fields(value))
    return out


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(
        value, (bool, np.bool_)
    )


def _replace_path(config: Any, path: list[str], value: float, full: str, root: Any) -> Any:
    if not (dataclasses.is_dataclass(config) and not isinstance(config, type)):
        raise TypeError(
            f"cannot set {full!r}: {type(config).__name__} is not a dataclass "
            "instance; apply() needs a (frozen) dataclass configuration object"
        )
    head = path[0]
    fields = {f.name: f for f in dataclasses.fields(config)}
    if head not in fields or not fields[head].init:
        raise _no_field_error(full, root)
    current = getattr(config, head)
    if len(path) > 1:
        if not (dataclasses.is_dataclass(current) and not isinstance(current, type)):
            raise _no_field_error(full, root)
        new = _replace_path(current, path[1:], value, full, root)
    else:
        if not _is_number(current):
            raise _no_field_error(
                full, root, detail=f"field {full!r} holds {type(current).__name__}, not a number"
            )
        if isinstance(current, (int, np.integer)):
            new = int(round(value))
        else:
            new = float(value)
    return dataclasses.replace(config, **{head: new})


def _no_field_error(full: str, root: Any, detail: str | None = None) -> ValueError:
    available = numeric_fields(root)
    msg = detail or f"{type(root).__name__} has no numeric field {full!r}"
    return ValueError(
        f"{msg}; available numeric fields: {', '.join(available) or '(none)'}. "
        "Rename the tuned parameter to one of these"
    )


@dataclasses.dataclass(frozen=True)
class SearchSpace:
    """An ordered set of tuned parameters.

    Parameters
    ----------
    specs : sequence of ParamSpec
        At least one; names must be unique.  Stored as a tuple.

    Notes
    -----
    The unit-cube coordinate of parameter ``j`` is

    * ``u = (x - low) / (high - low)`` for ``"lin"``,
    * ``u = (ln x - ln low) / (ln high - ln low)`` for ``"log"``.

    :meth:`from_unit` clips its output to ``[low, high]`` so rounding can
    never leave the bounds, and returns ``low`` / ``high`` exactly for
    ``u <= 0`` / ``u >= 1``.

    Examples
    --------
    >>> from aiactl import PI
    >>> space = SearchSpace.from_strings(["kp=0:200", "ki=0:50"])
    >>> space.names, space.n_dims
    (('kp', 'ki'), 2)
    >>> space.apply(PI(), [100.0, 10.0]).kp
    100.0
    """

    specs: tuple[ParamSpec, ...]

    def __post_init__(self) -> None:
        specs = tuple(self.specs)
        if not specs:
            raise ValueError("a SearchSpace needs at least one ParamSpec")
        for s in specs:
            if not isinstance(s, ParamSpec):
                raise TypeError(
                    f"SearchSpace items must be ParamSpec, got {type(s).__name__}; "
                    "build them with parse_param('kp=0:200') or ParamSpec(...)"
                )
        names = [s.name for s in specs]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"duplicate parameter name(s) {dup}; give each parameter once")
        object.__setattr__(self, "specs", specs)

    # -- constructors -------------------------------------------------------
    @classmethod
    def from_strings(cls, texts: Iterable[str]) -> SearchSpace:
        """Build from strings such as ``["kp=0:200", "eta=1e-4:10:log"]``.

        Parameters
        ----------
        texts : iterable of str
            ``NAME=LOW:HIGH[:lin|log]`` each (see :func:`parse_param`).

        Returns
        -------
        SearchSpace
        """
        return cls(tuple(parse_param(t) for t in texts))

    # -- properties ---------------------------------------------------------
    @property
    def names(self) -> tuple[str, ...]:
        """Parameter names, in order."""
        return tuple(s.name for s in self.specs)

    @property
    def n_dims(self) -> int:
        """Number of parameters."""
        return len(self.specs)

    @property
    def lower(self) -> NDArray[np.float64]:
        """Lower bounds, shape ``(n_dims,)``."""
        return np.array([s.low for s in self.specs], dtype=float)

    @property
    def upper(self) -> NDArray[np.float64]:
        """Upper bounds, shape ``(n_dims,)``."""
        return np.array([s.high for s in self.specs], dtype=float)

    @property
    def scales(self) -> tuple[Scale, ...]:
        """Scales (``"lin"`` or ``"log"``), in order."""
        return tuple(s.scale for s in self.specs)

    # -- mapping ------------------------------------------------------------
    def _affine(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
        is_log = np.array([s.scale == "log" for s in self.specs])
        lo = self.lower
        hi = self.upper
        a = np.where(is_log, np.log(np.where(is_log, lo, 1.0)), lo)
        b = np.where(is_log, np.log(np.where(is_log, hi, 1.0)), hi)
        return a, b - a, is_log

    def _check_last_axis(self, arr: NDArray[np.float64], what: str) -> None:
        if arr.ndim == 0 or arr.shape[-1] != self.n_dims:
            raise ValueError(
                f"{what} must have last dimension {self.n_dims} (one column per "
                f"parameter {list(self.names)}), got shape {arr.shape}"
            )

    def to_unit(self, X: ArrayLike) -> NDArray[np.float64]:
        """Map physical values to unit-cube coordinates.

        Parameters
        ----------
        X : array_like, shape (..., n_dims)
            Physical values.  Values outside the bounds map outside
            ``[0, 1]`` (no clipping); a log parameter needs ``X > 0``.

        Returns
        -------
        ndarray, shape (..., n_dims)
        """
        X = np.asarray(X, dtype=float)
        self._check_last_axis(X, "X")
        a, span, is_log = self._affine()
        with np.errstate(divide="ignore", invalid="ignore"):
            T = np.where(is_log, np.log(np.where(is_log, X, 1.0)), X)
        return (T - a) / span

    def from_unit(self, U: ArrayLike) -> NDArray[np.float64]:
        """Map unit-cube coordinates to physical values.

        Parameters
        ----------
        U : array_like, shape (..., n_dims)
            Coordinates, normally in ``[0, 1]``.

        Returns
        -------
        ndarray, shape (..., n_dims)
            Physical values, clipped to ``[low, high]``; exactly ``low``
            (``high``) where ``u <= 0`` (``u >= 1``).
        """
        U = np.asarray(U, dtype=float)
        self._check_last_axis(U, "U")
        a, span, is_log = self._affine()
        T = a + U * span
        X = np.where(is_log, np.exp(T), T)
        lo, hi = self.lower, self.upper
        # Exact bounds at the cube faces (exp(log(lo)) may differ from lo by an ulp).
        X = np.where(U <= 0.0, lo, np.where(U >= 1.0, hi, X))
        return np.clip(X, lo, hi)

    # -- configuration ------------------------------------------------------
    def apply(self, base_config: Any, x: ArrayLike) -> Any:
        """Return a copy of ``base_config`` with the tuned fields set to ``x``.

        Parameters
        ----------
        base_config : dataclass instance
            Typically a frozen dataclass.  It is not modified; the copy is
            made with :func:`dataclasses.replace`, so its ``__post_init__``
            validation runs on the new values.
        x : array_like, shape (n_dims,)
            Physical parameter values in the order of :attr:`names`.

        Returns
        -------
        Same type as ``base_config``.

        Raises
        ------
        ValueError
            If ``x`` has the wrong length, or the configuration has no
            numeric field of a parameter's name (the message lists the
            available numeric fields).
        TypeError
            If ``base_config`` is not a dataclass instance.

        Notes
        -----
        A field whose current value is an ``int`` receives ``round(x_j)``.
        """
        if not (dataclasses.is_dataclass(base_config) and not isinstance(base_config, type)):
            raise TypeError(
                f"apply() needs a dataclass instance as configuration, got "
                f"{type(base_config).__name__}"
            )
        x = np.asarray(x, dtype=float)
        if x.shape != (self.n_dims,):
            raise ValueError(
                f"x must have shape ({self.n_dims},) (parameters {list(self.names)}), "
                f"got shape {x.shape}"
            )
        fast = getattr(base_config, "_replaced", None)
        if fast is not None and not any("." in name for name in self.names):
            # a controller configuration: one copy checking the changed fields only (the same
            # object dataclasses.replace gives, field by field, at a fraction of the cost)
            current = [getattr(base_config, name, None) for name in self.names]
            if all(isinstance(c, float) for c in current):
                return fast({name: float(value) for name, value in zip(self.names, x)})
        cfg = base_config
        for name, value in zip(self.names, x):
            cfg = _replace_path(cfg, name.split("."), float(value), name, base_config)
        return cfg

    def as_dict(self, x: ArrayLike) -> dict[str, float]:
        """Return ``{name: value}`` for a point ``x`` of shape ``(n_dims,)``.

        Parameters
        ----------
        x : array_like
            A point of the space, physical units.

        Returns
        -------
        dict of float
        """
        x = np.asarray(x, dtype=float)
        if x.shape != (self.n_dims,):
            raise ValueError(f"x must have shape ({self.n_dims},), got shape {x.shape}")
        return {n: float(v) for n, v in zip(self.names, x)}


def _spec_from_toml_value(name: str, value: Any) -> ParamSpec:
    if isinstance(value, Mapping):
        unknown = set(value) - {"low", "high", "scale"}
        if unknown or "low" not in value or "high" not in value:
            what = (
                f"unknown key(s) {sorted(unknown)}" if unknown else "missing 'low' or 'high'"
            )
            raise ValueError(f"[tune.params] {name}: {what}; {TOML_SYNTAX}")
        low, high, scale = value["low"], value["high"], value.get("scale", "lin")
    elif isinstance(value, Sequence) and not isinstance(value, str):
        if len(value) == 2:
            (low, high), scale = value, "lin"
        elif len(value) == 3:
            low, high, scale = value
        else:
            raise ValueError(
                f"[tune.params] {name}: expected 2 or 3 items, got {len(value)}; {TOML_SYNTAX}"
            )
    elif isinstance(value, str):
        return parse_param(f"{name}={value}")
    else:
        raise ValueError(
            f"[tune.params] {name}: cannot read {value!r}; {TOML_SYNTAX}"
        )
    if not isinstance(scale, str):
        raise ValueError(f"[tune.params] {name}: scale must be 'lin' or 'log', got {scale!r}")
    try:
        return ParamSpec(name, low, high, scale.lower())  # type: ignore[arg-type]
    except ValueError as exc:
        raise ValueError(f"[tune.params] {name}: {exc}; {TOML_SYNTAX}") from None


def _is_group(value: Any) -> bool:
    return isinstance(value, Mapping) and "low" not in value and "high" not in value


def from_toml_table(table: Mapping[str, Any]) -> SearchSpace:
    """Build a :class:`SearchSpace` from the ``[tune.params]`` TOML table.

    Parameters
    ----------
    table : mapping
        The parsed table (e.g. ``tomllib.load(f)["tune"]["params"]``).  Each
        value is ``[low, high]``, ``[low, high, "log"]``,
        ``{low = .., high = .., scale = ..}`` or a string ``"low:high[:log]"``.
        A sub-table without ``low``/``high`` keys is a group of nested
        fields: ``controller.kp = [0, 200]`` (TOML dotted key) gives the
        parameter ``"controller.kp"``.  Order is kept.

    Returns
    -------
    SearchSpace

    Raises
    ------
    ValueError
        If a value has an unsupported form or invalid bounds.

    Examples
    --------
    >>> from_toml_table({"kp": [0.0, 200.0], "eta": [1e-4, 10.0, "log"]}).names
    ('kp', 'eta')
    """
    if not isinstance(table, Mapping):
        raise ValueError(f"[tune.params] must be a table, got {type(table).__name__}")
    specs: list[ParamSpec] = []

    def walk(prefix: str, tab: Mapping[str, Any]) -> None:
        for key, value in tab.items():
            name = f"{prefix}{key}"
            if _is_group(value):
                if not value:
                    raise ValueError(f"[tune.params] {name}: empty table; {TOML_SYNTAX}")
                walk(name + ".", value)
            else:
                specs.append(_spec_from_toml_value(name, value))

    walk("", table)
    if not specs:
        raise ValueError(f"[tune.params] is empty; {TOML_SYNTAX}")
    return SearchSpace(tuple(specs))
