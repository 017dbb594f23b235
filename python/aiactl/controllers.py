"""Controller configurations (frozen dataclasses) and a stepping object.

Four configurations map one-to-one onto the C core's ``aia_ctrl_config``:
:class:`PI`, :class:`PID`, :class:`AIA` (fixed eta, PI or PID structure) and
:class:`NonlinearAIA` (eta(e) = cosh(k_n ebar)).  Every safeguard of the core
is a field, off by default, so the paper's idealised loop is exact.  The
discretisation is documented in ``core/include/aiactl/aia_controller.h`` and
``docs/core.md``; it is the same in the stepping object, :func:`simulate` and
:func:`simulate_batch`.
"""

from __future__ import annotations

import dataclasses
import math
import threading
from dataclasses import dataclass, field, fields
from typing import Any, ClassVar, Mapping

from ._core import Core, check, load
from ._docfields import document
from ._schema import CORE, ctrl_check, ctrl_enums, ctrl_field_docs, ctrl_fields, ctrl_preset
from .errors import ConfigError
from ._toml import dumps

__all__ = [
    "PI",
    "PID",
    "AIA",
    "NonlinearAIA",
    "ControllerConfig",
    "Controller",
    "controller_from_toml",
    "CONTROLLER_TYPES",
]

inf = math.inf
_lib = CORE.lib

#: The one table between the Python fields and the C struct ``aia_ctrl_config``: Python field ->
#: C field where the names differ (None: no C field).  Every other Python field fills the C field
#: of the same name; a C field the class has no Python field for keeps its C default.  Two C
#: fields have no Python field: ``dt`` (the ``dt`` argument of :meth:`~PI.c_config`) and
#: ``adapt`` (the class).  ``tests/test_schema.py`` fails if a field of either side has no
#: counterpart on the other.
C_FIELD: dict[str, str | None] = {"derivative": "deriv", "clip": "clip_rule", "structure": None}
#: C fields of aia_ctrl_config set by something else than a Python field of the same name.
C_ONLY: dict[str, str] = {"dt": "the dt argument of c_config", "adapt": "the class (AIA_ADAPT_*)"}
#: Fields that reach the C struct only with a PID structure (C ignores them for a PI).
_PID_ONLY = ("kd", "derivative", "d_filter_tau", "d_filter_n")

#: C field -> {Python name: value} of every enumerated field, read from the C enums.
_C_ENUMS: dict[str, dict[str, int]] = ctrl_enums()
#: Accepted strings of each enumerated Python field (the derivative's "none" is structure = "pi").
_CHOICES: dict[str, dict[str, int]] = {
    py: dict(_C_ENUMS[c]) for py, c in  # type: ignore[index]
    ((py, C_FIELD.get(py, py)) for py in ("derivative", "reading", "clip", "antiwindup", "fault_policy"))
}
# an enumerated C field added since (under its C name): its strings from its C enum too
_CHOICES.update({c: dict(v) for c, v in _C_ENUMS.items()
                 if c not in C_ONLY and c not in C_FIELD.values() and c not in _CHOICES})
del _CHOICES["derivative"]["none"]
_CHOICES["structure"] = {"pi": 0, "pid": 1}


def field_choices(name: str) -> tuple[str, ...]:
    """The accepted strings of an enumerated controller field (read from the C enums).

    Parameters
    ----------
    name : str
        Python field name (``reading``, ``clip``, ``derivative``, ``antiwindup``,
        ``fault_policy``, ``structure``).

    Returns
    -------
    tuple of str
        Empty for a field that is not enumerated.

    Examples
    --------
    >>> field_choices("reading")
    ('signal', 'branch')
    >>> field_choices("kp")
    ()
    """
    return tuple(_CHOICES.get(name, ()))

#: Defaults of each controller type: ``aia_ctrl_config_preset`` (C field -> value).
_PI = ctrl_preset(_lib.AIA_CTRL_PRESET_PI)
_PID = ctrl_preset(_lib.AIA_CTRL_PRESET_PID)
_AIA = ctrl_preset(_lib.AIA_CTRL_PRESET_AIA)
_NL = ctrl_preset(_lib.AIA_CTRL_PRESET_NONLINEAR_AIA)


def _num(name: str, v: Any) -> float:
    """`v` as a float (a number, not NaN); every range rule is the C core's."""
    if isinstance(v, bool) or not isinstance(v, (int, float)) and not hasattr(v, "__float__"):
        raise ConfigError(f"{name} must be a number, got {v!r}")
    try:
        x = float(v)
    except OverflowError:
        raise ConfigError(f"{name} = {v!r} is beyond the float range (about 1.8e308)") from None
    if math.isnan(x):
        raise ConfigError(f"{name} must not be NaN")
    return x


def _choice(name: str, v: Any) -> str:
    options = _CHOICES[name]
    if v not in options:
        raise ConfigError(f"{name} must be one of {sorted(options)}, got {v!r}")
    return v


#: The documentation of every controller field: the ``D("...")`` of its entry in the C X-macro
#: ``AIA_CTRL_CONFIG_FIELDS_DOC`` (core/include/aiactl/aia_controller.h, the one copy), under
#: its Python name (:data:`C_FIELD`); ``structure``, which has no C field, is documented here.
#: The ``Parameters`` section of each configuration class (what ``help(PI)`` and the API
#: reference show) is generated from it by ``_document``, with the type, the choices and the
#: default taken from the class.  Units: "error units" are those of r and y (mm for the IPA),
#: "command units" those of u (% valve duty on hardware).
_PY_NAME: dict[str, str] = {c: py for py, c in C_FIELD.items() if c is not None}
_FIELD_DOCS: dict[str, str] = {
    **{_PY_NAME.get(c, c): doc for c, doc in ctrl_field_docs().items() if c not in C_ONLY},
    "structure": "``'pi'`` adapts Kp and Ki; ``'pid'`` adds the derivative term and adapts Kd too.",
}


#: The decorator that writes the generated ``Parameters`` section (see :mod:`aiactl._docfields`).
_document = document(_FIELD_DOCS, _CHOICES, raises="ConfigError\n    If a field is out of range (the message names it).")


#: C fields declared on the class of a family (derivative: PID; adaptation: AIA, NonlinearAIA).
#: Every other C field (but :data:`C_ONLY`) is common to all types: a field of ``_Base``.
_FAMILY_C_FIELDS = frozenset(("kd", "deriv", "d_filter_tau", "d_filter_n", "reading", "kp_min", "kp_max",
                              "ki_min", "ki_max", "kd_min", "kd_max", "leakage", "adapt_deadzone", "eta",
                              "k_n", "e_max", "clip_rule", "kd_far"))


def _schema_fields(annotations: dict[str, Any]) -> dict[str, Any]:
    """The common C fields that ``_Base`` does not declare: added to *annotations* (``float``, or
    ``str`` for an enumerated field), their defaults (the C PI preset's) returned.

    So a field added to the C X-macro is a field of every controller class, under its C name,
    with its C default and its ``D("...")`` documentation, without a line of Python; declaring it
    in ``_Base`` (for static type checkers) is optional.
    """
    new = [c for c in ctrl_fields() if c not in C_ONLY and c not in _FAMILY_C_FIELDS
           and c not in C_FIELD.values() and c not in annotations]
    annotations.update({c: "str" if c in _C_ENUMS else "float" for c in new})
    return {c: _PI[c] for c in new}


@dataclass(frozen=True, kw_only=True)
class _Base:
    """Fields shared by every controller (gains and output-side safeguards).

    Defaults: ``aia_ctrl_config_preset`` of the C core (the PI preset here; each class its own).
    Checks: the C core's ``aia_ctrl_config_check``, on construction (at the C default dt) and in
    :meth:`c_config` (at the given dt); Python only converts the values (numbers, not NaN; the
    names of the enumerations).
    """

    TYPE: ClassVar[str] = ""
    #: ``AIA_ADAPT_*`` of the class.
    _ADAPT: ClassVar[int] = _lib.AIA_ADAPT_NONE

    kp: float = _PI["kp"]
    ki: float = _PI["ki"]
    u_min: float = _PI["u_min"]
    u_max: float = _PI["u_max"]
    antiwindup: str = _PI["antiwindup"]
    aw_tt: float = _PI["aw_tt"]
    slew_rate: float = _PI["slew_rate"]
    i_term_max: float = _PI["i_term_max"]
    fault_policy: str = _PI["fault_policy"]
    u_safe: float = _PI["u_safe"]
    u_initial: float = _PI["u_initial"]
    r_rate: float = _PI["r_rate"]
    band: float = _PI["band"]
    band_exit: float = _PI["band_exit"]
    u_dz: float = _PI["u_dz"]
    r_min: float = _PI["r_min"]
    r_max: float = _PI["r_max"]
    cap_zone: float = _PI["cap_zone"]
    cap_u: float = _PI["cap_u"]
    band_retry: float = _PI["band_retry"]
    cap_band: float = _PI["cap_band"]
    # the landing law (step 5d), declared for static type checkers
    land_zone: float = _PI["land_zone"]
    land_u_pos: float = _PI["land_u_pos"]
    land_u_neg: float = _PI["land_u_neg"]
    land_tau_pos: float = _PI["land_tau_pos"]
    land_tau_neg: float = _PI["land_tau_neg"]
    land_taux_pos: float = _PI["land_taux_pos"]
    land_taux_neg: float = _PI["land_taux_neg"]
    land_pulse_pos: float = _PI["land_pulse_pos"]
    land_pulse_neg: float = _PI["land_pulse_neg"]
    land_pwm: float = _PI["land_pwm"]
    land_tau_v: float = _PI["land_tau_v"]
    land_back: float = _PI["land_back"]
    land_retry: float = _PI["land_retry"]
    land_stay: float = _PI["land_stay"]
    land_still: float = _PI["land_still"]
    land_wait: float = _PI["land_wait"]
    # every other C field common to all types comes from the schema (see _schema_fields)
    vars().update(_schema_fields(__annotations__))

    def __post_init__(self) -> None:
        self._validate()

    # -- validation --------------------------------------------------------
    def _validate(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in _CHOICES:
                _choice(f.name, v)
            else:
                object.__setattr__(self, f.name, _num(f.name, v))
        core = load()
        cfg = core.ffi.new("aia_ctrl_config *")
        core.lib.aia_ctrl_config_default(cfg)
        self._fill(cfg, float(cfg.dt), pid_fields=True)
        self._raise_if_rejected(cfg, core)

    def _raise_if_rejected(self, cfg: Any, core: Core, context: str = "") -> None:
        bad = ctrl_check(cfg, core)
        if bad is None:
            return
        c_name, msg = bad
        py = next((p for p, c in C_FIELD.items() if c == c_name), c_name)
        value = getattr(self, py) if hasattr(self, py) else getattr(cfg, c_name)
        raise ConfigError(f"{py} = {value!r}{context} is rejected by the C core: {py} {msg}")

    # -- conversion --------------------------------------------------------
    @property
    def type(self) -> str:
        """TOML type name of this controller."""
        return self.TYPE

    @property
    def is_pid(self) -> bool:
        """True for a PID structure."""
        return False

    def replace(self, **changes: Any) -> "ControllerConfig":
        """A copy with fields replaced (validated).

        Parameters
        ----------
        **changes
            Field names and their new values.

        Returns
        -------
        PI | PID | AIA | NonlinearAIA
            A new configuration of the same type.

        Raises
        ------
        ConfigError
            If a new value is invalid; TypeError for an unknown field.

        Examples
        --------
        >>> PI(kp=27, ki=3.5).replace(u_min=-100, u_max=100).u_max
        100.0
        """
        return dataclasses.replace(self, **changes)  # type: ignore[return-value]

    def to_toml_table(self) -> dict[str, Any]:
        """The ``[controller]`` table: ``type`` and every field."""
        t: dict[str, Any] = {"type": self.TYPE}
        for f in fields(self):
            t[f.name] = getattr(self, f.name)
        return t

    def to_toml(self) -> str:
        """TOML text with a ``[controller]`` table."""
        return dumps({"controller": self.to_toml_table()})

    def _fill(self, c: Any, dt: float, *, pid_fields: bool = False) -> None:
        """Copy the fields into an ``aia_ctrl_config`` through :data:`C_FIELD`.

        The PID-only fields reach it with a PID structure, or with `pid_fields` (the check on
        construction, which so sees every value the user gave); ``deriv`` only with a PID.
        """
        c.dt = dt
        c.adapt = self._ADAPT
        for f in fields(self):
            c_name = C_FIELD.get(f.name, f.name)
            if c_name is None or (f.name in _PID_ONLY and not self.is_pid and
                                  (not pid_fields or c_name == "deriv")):
                continue
            v = getattr(self, f.name)
            setattr(c, c_name, _C_ENUMS[c_name][v] if c_name in _C_ENUMS else v)

    def c_config(self, dt: float, core: Core | None = None) -> Any:
        """A validated ``aia_ctrl_config *`` (cffi) for the C core.

        Parameters
        ----------
        dt : float
            Sample period, s.
        core : Core, optional
            Loaded C core (default: the double build).

        Returns
        -------
        cffi pointer
            ``aia_ctrl_config *``, validated by ``aia_ctrl_config_validate``.

        Raises
        ------
        ConfigError
            If the C core rejects the configuration at this dt.
        """
        core = core or load()
        cfg = core.ffi.new("aia_ctrl_config *")
        core.ffi.memmove(cfg, self._c_fill(float(dt), core), core.ffi.sizeof("aia_ctrl_config"))
        self._raise_if_rejected(cfg, core, f" (dt = {float(dt)!r} s, {core.precision} build)")
        return cfg

    # -- fast copies (the PSO's particles) --------------------------------
    def _c_fill(self, dt: float, core: Core) -> bytes:
        """The bytes of this configuration's filled ``aia_ctrl_config`` at dt (before the check), cached.

        A copy made by :meth:`_replaced` starts from its origin's bytes and writes the changed
        fields only; anything else fills every field.
        """
        cache = self.__dict__.setdefault("_c_fills", {})
        key = (dt, core.precision)
        got = cache.get(key)
        if got is None:
            cfg = core.ffi.new("aia_ctrl_config *")
            origin = self.__dict__.get("_c_origin")
            if origin is None:
                core.lib.aia_ctrl_config_default(cfg)
                self._fill(cfg, dt)
            else:
                base, vals = origin
                core.ffi.memmove(cfg, base._c_fill(dt, core), core.ffi.sizeof("aia_ctrl_config"))
                pid = self.is_pid
                for name, v in vals.items():
                    c_name = C_FIELD.get(name, name)
                    if c_name is not None and (pid or name not in _PID_ONLY):
                        setattr(cfg, c_name, v)
            got = cache[key] = bytes(core.ffi.buffer(cfg))
        return got

    def _replaced(self, changes: Mapping[str, Any]) -> "_Base":
        """``dataclasses.replace(self, **changes)`` for numeric fields, checking only what changed.

        The copy equals what :meth:`replace` gives (the same type and field values; the new values
        pass the same ``_num`` conversion and the C core's ``aia_ctrl_config_explain`` on the
        filled configuration), at a fraction of the cost: the fields that did not change are not
        converted again and the C configuration is the origin's with the changed fields written.
        Anything refused is handed to :meth:`replace`, which raises its own error.
        """
        if not all(isinstance(self.__dict__.get(k), float) for k in changes):  # not a numeric field
            return self.replace(**changes)
        try:
            vals = {k: _num(k, v) for k, v in changes.items()}
        except ConfigError:
            return self.replace(**changes)
        origin = self.__dict__.get("_c_origin")
        root, merged = (self, vals) if origin is None else (origin[0], {**origin[1], **vals})
        core = load()
        proto = self.__dict__.get("_c_check")
        if proto is None:  # what _validate checks: every field, the PID-only ones included
            cfg = core.ffi.new("aia_ctrl_config *")
            core.lib.aia_ctrl_config_default(cfg)
            self._fill(cfg, float(cfg.dt), pid_fields=True)
            proto = self.__dict__["_c_check"] = bytes(core.ffi.buffer(cfg))
        cfg = core.ffi.new("aia_ctrl_config *")
        core.ffi.memmove(cfg, proto, len(proto))
        for name, v in vals.items():
            c_name = C_FIELD.get(name, name)
            if c_name is not None:
                setattr(cfg, c_name, v)
        if ctrl_check(cfg, core) is not None:
            return self.replace(**changes)
        new = object.__new__(type(self))
        state = dict(self.__dict__)
        for k in _C_CACHES:
            state.pop(k, None)
        state.update(vals)
        state["_c_origin"] = (root, merged)
        new.__dict__.update(state)
        return new


#: What a configuration caches in its ``__dict__`` besides its fields (:meth:`_Base._c_fill`,
#: :meth:`_Base._replaced`, the validated rows of ``aiactl.simulate._config_row``): never copied
#: to another configuration.
_C_CACHES = ("_c_fills", "_c_check", "_c_origin", "_c_rows")


@_document
@dataclass(frozen=True, kw_only=True)
class PI(_Base):
    """PI controller u = Kp e + Ki int e dt, e = r - y.

    A frozen configuration: every field is validated on construction, and
    :meth:`replace` gives a modified copy.  Run it with :func:`aiactl.simulate`
    or step it yourself with :class:`Controller`.

    Examples
    --------
    >>> PI(kp=27, ki=3.5).kp
    27.0
    >>> PI(kp=27, ki=3.5, u_min=-100, u_max=100).to_toml_table()["u_max"]
    100.0
    """

    TYPE: ClassVar[str] = "pi"


@dataclass(frozen=True, kw_only=True)
class _DerivMixin(_Base):
    kd: float = _PID["kd"]
    derivative: str = _PID["deriv"]
    d_filter_tau: float = _PID["d_filter_tau"]
    d_filter_n: float = _PID["d_filter_n"]
    kd_far: float = _PID["kd_far"]


@_document
@dataclass(frozen=True, kw_only=True)
class PID(_DerivMixin):
    """PID controller with derivative on measurement (default) or error and a first-order filter.

    u = Kp e + Ki int e dt + Kd d, d = -dy/dt (``derivative='measurement'``: no
    kick on a reference step) or de/dt, filtered by 1 / (tau s + 1).

    Examples
    --------
    >>> from aiactl import ipa_paper, simulate
    >>> pid = PID(kp=27, ki=3.5, kd=0.01, d_filter_tau=0.001)
    >>> resp = simulate(ipa_paper(), pid, 100.0, t_end=5.0, dt=1e-3)
    >>> bool(resp.metrics().overshoot < 10)
    True
    """

    TYPE: ClassVar[str] = "pid"

    @property
    def is_pid(self) -> bool:
        """True: a PID always has the derivative term."""
        return True


@dataclass(frozen=True, kw_only=True)
class _Adaptive(_DerivMixin):
    structure: str = "pi" if _AIA["deriv"] == "none" else "pid"
    reading: str = _AIA["reading"]
    kp_min: float = _AIA["kp_min"]
    kp_max: float = _AIA["kp_max"]
    ki_min: float = _AIA["ki_min"]
    ki_max: float = _AIA["ki_max"]
    kd_min: float = _AIA["kd_min"]
    kd_max: float = _AIA["kd_max"]
    leakage: float = _AIA["leakage"]
    adapt_deadzone: float = _AIA["adapt_deadzone"]

    @property
    def is_pid(self) -> bool:
        """True for ``structure = 'pid'``."""
        return self.structure == "pid"


@_document
@dataclass(frozen=True, kw_only=True)
class AIA(_Adaptive):
    """Adaptive-interaction PI/PID with fixed eta: dKp/dt = eta e y_p, dKi/dt = eta e y_i (Eq. 19).

    The gains start at ``kp``, ``ki`` (``kd``) and follow the gradient laws;
    with e = r - y and eta > 0 they descend e^2.  Without gain bounds or
    output limits (the defaults, the paper's setting) the gains can grow
    without bound: see the safeguard fields.

    Examples
    --------
    >>> from aiactl import ipa_paper, simulate
    >>> resp = simulate(ipa_paper(), AIA(eta=0.1), 100.0, t_end=2.0, dt=1e-4)
    >>> bool(resp.kp[-1] > resp.kp[0])      # Kp adapted upwards from 27
    True
    """

    TYPE: ClassVar[str] = "aia"
    _ADAPT: ClassVar[int] = _lib.AIA_ADAPT_FIXED
    eta: float = _AIA["eta"]


@_document
@dataclass(frozen=True, kw_only=True)
class NonlinearAIA(_Adaptive):
    """AIA PI/PID with eta(e) = cosh(k_n ebar), ebar = e clipped at +-e_max (Eq. 20).

    ``clip = 'sqrt_emax'`` uses the paper's printed rule ebar = sign(e) sqrt(e_max)
    outside the range, which makes eta jump at ``|e| = e_max``.  eta(0) = 1.

    Examples
    --------
    >>> ctl = NonlinearAIA(kp=27, ki=3.5, k_n=0.02, e_max=50)
    >>> ctl.eta_of([0.0, 50.0, 100.0]).round(4)     # cosh(0.02 * min(|e|, 50))
    array([1.    , 1.5431, 1.5431])
    """

    TYPE: ClassVar[str] = "nonlinear_aia"
    _ADAPT: ClassVar[int] = _lib.AIA_ADAPT_NONLINEAR
    k_n: float = _NL["k_n"]
    e_max: float = _NL["e_max"]
    clip: str = _NL["clip_rule"]

    def eta_of(self, e: Any) -> Any:
        """eta(e) for an array of errors, computed by the C core's cosh.

        Parameters
        ----------
        e : array_like
            Errors r - y, error units.

        Returns
        -------
        ndarray
            eta for each error (same shape).
        """
        import numpy as np
        core = load()
        e = np.asarray(e, dtype=float)
        f = np.frompyfunc(lambda x: core.lib.aia_nonlinear_eta(x, self.k_n, self.e_max, _CHOICES["clip"][self.clip]), 1, 1)
        return f(e).astype(float)



ControllerConfig = PI | PID | AIA | NonlinearAIA
CONTROLLER_TYPES: dict[str, type] = {"pi": PI, "pid": PID, "aia": AIA, "nonlinear_aia": NonlinearAIA}


def controller_from_toml(table: Mapping[str, Any], source: str = "[controller]") -> ControllerConfig:
    """Build a controller from a ``[controller]`` table with a ``type`` key.

    Parameters
    ----------
    table : Mapping
        ``type`` (``"pi"``, ``"pid"``, ``"aia"`` or ``"nonlinear_aia"``) and any
        fields of that class; an optional ``label`` is ignored.
    source : str
        Where the table came from, for error messages (file and table name).

    Returns
    -------
    PI | PID | AIA | NonlinearAIA

    Raises
    ------
    ConfigError
        Naming the table and the key that is missing, unknown or invalid.

    Examples
    --------
    >>> controller_from_toml({"type": "nonlinear_aia", "k_n": 0.02, "e_max": 50}).e_max
    50.0
    """
    if not isinstance(table, Mapping):
        raise ConfigError("the controller must be a table", source)
    kind = table.get("type")
    if not isinstance(kind, str) or kind not in CONTROLLER_TYPES:
        raise ConfigError(f"type must be one of {sorted(CONTROLLER_TYPES)}, got {kind!r}", source)
    cls = CONTROLLER_TYPES[kind]
    names = {f.name for f in fields(cls)}
    extra = [k for k in table if k not in names and k not in ("type", "label")]
    if extra:
        raise ConfigError(f"unknown key(s) {extra} for type = {kind!r}; accepted: {sorted(names)}", source)
    kwargs = {k: v for k, v in table.items() if k in names}
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        raise ConfigError(str(exc), source) from None
    except TypeError as exc:
        raise ConfigError(str(exc), source) from None


class Controller:
    """A controller you step yourself (hardware-in-the-loop, your own plant).

    Thread-safe: every call runs under the controller's lock (the C call releases the GIL, and
    the output buffer is the controller's), so a step from one thread never returns another
    thread's output.  Steps from several threads still advance one controller state, in
    whatever order they take the lock.

    Parameters
    ----------
    config : PI | PID | AIA | NonlinearAIA
        The configuration.
    dt : float
        Sample period, s.
    precision : {"double", "float"}
        Which build of the C core runs it.

    Examples
    --------
    >>> ctl = Controller(PI(kp=2.0, ki=1.0), dt=0.01)
    >>> ctl.step(1.0, 0.0)
    2.01
    """

    def __init__(self, config: ControllerConfig, dt: float, precision: str = "double") -> None:
        self.config = config
        self.dt = float(dt)
        self._core = load(precision)  # type: ignore[arg-type]
        self._c = self._core.ffi.new("aia_ctrl *")
        check(self._core, self._core.lib.aia_ctrl_init(self._c, config.c_config(self.dt, self._core)), "aia_ctrl_init")
        self._u = self._core.ffi.new(f"{self._core.real} *")
        self._lock = threading.Lock()

    def step(self, r: float, y: float) -> float:
        """One sample: reference r, measurement y -> control output u.

        Parameters
        ----------
        r, y : float
            Reference and measurement at this sample, error units.

        Returns
        -------
        float
            The control output u, command units (held until the next step).
        """
        with self._lock:
            check(self._core, self._core.lib.aia_ctrl_step(self._c, r, y, self._u), "aia_ctrl_step")
            return float(self._u[0])

    def reset(self) -> None:
        """Gains back to their initial values; integral, derivative and history cleared."""
        with self._lock:
            check(self._core, self._core.lib.aia_ctrl_reset(self._c), "aia_ctrl_reset")

    def set_gains(self, kp: float, ki: float, kd: float = 0.0) -> None:
        """Set the current gains (bumpless: the integral term is preserved).

        Parameters
        ----------
        kp, ki, kd : float
            New gains (same units as the configuration's).
        """
        with self._lock:
            check(self._core, self._core.lib.aia_ctrl_set_gains(self._c, kp, ki, kd), "aia_ctrl_set_gains")

    def set_integral_term(self, i_term: float) -> None:
        """Set the integral state so that Ki * integral = i_term.

        Parameters
        ----------
        i_term : float
            Integral term, command units (e.g. the command that holds the plant).
        """
        with self._lock:
            check(self._core, self._core.lib.aia_ctrl_set_integral_term(self._c, i_term), "aia_ctrl_set_integral_term")

    def set_last_output(self, u: float) -> None:
        """Set the output assumed before the next sample.

        Parameters
        ----------
        u : float
            Output, command units (used by the slew limit and ``fault_policy='hold'``).
        """
        with self._lock:
            check(self._core, self._core.lib.aia_ctrl_set_last_output(self._c, u), "aia_ctrl_set_last_output")

    @property
    def gains(self) -> tuple[float, float, float]:
        """Current (Kp, Ki, Kd), used by the next step."""
        return float(self._c.kp), float(self._c.ki), float(self._c.kd)

    @property
    def eta(self) -> float:
        """eta used by the last step."""
        return float(self._c.eta)

    @property
    def flags(self) -> int:
        """AIA_FLAG_* bits of the last step (see :data:`aiactl.FLAGS`)."""
        return int(self._c.flags)

    @property
    def signals(self) -> dict[str, float]:
        """Internal signals of the last step."""
        c = self._c
        return {
            "e": float(c.e), "p_term": float(c.p_term), "i_term": float(c.i_term),
            "d_term": float(c.d_term), "integral": float(c.integ), "derivative": float(c.deriv),
            "u_unsat": float(c.u_unsat), "u": float(c.u), "eta": float(c.eta),
            "kp": float(c.kp), "ki": float(c.ki), "kd": float(c.kd),
            "n_steps": int(c.n_steps), "n_faults": int(c.n_faults), "flags": int(c.flags),
        }

    @property
    def c_struct(self) -> Any:
        """The underlying ``aia_ctrl *`` (for advanced use)."""
        return self._c

    def __repr__(self) -> str:
        return f"Controller({self.config!r}, dt={self.dt!r})"
