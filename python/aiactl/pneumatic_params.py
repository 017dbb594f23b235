"""Parameters of the physics-based pneumatic actuator model.

:class:`PneumaticParams` is the C struct ``aia_pneu_params``
(``AIA_PNEU_PARAMS_FIELDS`` in core/include/aiactl/aia_pneumatic.h) field by
field: same names, same order (:data:`C_FIELDS`, read from the C core), SI
units (pressures in Pa *absolute*, lengths in m, masses in kg, forces in N,
times in s).  The defaults are ``aia_pneu_params_default()``'s and
:meth:`PneumaticParams.validate` is ``aia_pneu_params_check()`` itself (through
cffi), so a value accepted here is accepted by the C core.  The model and the
source of every default are in docs/pneumatic-model.md.

The simulator copies a :class:`PneumaticParams` into the C struct by field
name (``for name in C_FIELDS: setattr(c, name, ...)``).

TOML form (``[plant.params]`` or any table)::

    preset = "heavy"      # optional base: "default", "light" or "heavy"
    mass = 2.5            # any field of C_FIELDS overrides the base
    f_load = 12.0
    f_step = 15.0         # a load step of 15 N more ...
    t_step = 5.0          # ... from t = 5 s on
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Mapping

from ._docfields import document
from ._schema import enum_members, pneu_defaults, pneu_explain, pneu_field_docs, pneu_fields, pneu_preset
from .errors import ConfigError

__all__ = [
    "C_FIELDS",
    "FIELD_DOCS",
    "PneumaticParams",
    "presets",
    "preset",
    "from_toml",
    "SENSOR_Y_QUANTUM_MM",
    "P_ATM",
    "R_AIR",
    "T_REF",
    "RHO_REF",
]

#: Field names of the C struct ``aia_pneu_params``, in struct order (read from the C core).
C_FIELDS: tuple[str, ...] = tuple(pneu_fields())
#: ``aia_pneu_params_default()``: the "default" preset.
_D: dict[str, float] = pneu_defaults()

#: Unit and meaning of each field (``"unit; meaning"``): the ``D("...")`` of its entry in the C
#: X-macro ``AIA_PNEU_PARAMS_FIELDS_DOC`` (core/include/aiactl/aia_pneumatic.h), the one copy.
FIELD_DOCS: dict[str, str] = pneu_field_docs()

#: Recommended sensor quantisation for simulations of this plant (KOGANEI optical
#: sensor, 0.01 mm pitch); applied by the simulator options, not by the plant.
SENSOR_Y_QUANTUM_MM = 0.01

P_ATM = _D["p_atm"]   #: Pa, standard atmosphere (the default p_atm)
R_AIR = 287.05        #: J/(kg K), AIA_PNEU_R_AIR (a #define: not visible through cffi)
T_REF = 293.15        #: K, ISO 8778 reference temperature, AIA_PNEU_T_REF
RHO_REF = 1.185       #: kg/m^3, ISO 8778 reference density, AIA_PNEU_RHO_REF


@document({k: (v.partition("; ")[2][:1].upper() + v.partition("; ")[2][1:] + ", " + v.partition("; ")[0] + ".")
           .replace(", -.", ".") for k, v in FIELD_DOCS.items()})
@dataclass(frozen=True)
class PneumaticParams:
    """Parameters of the pneumatic actuator model; defaults = the "default" preset.

    Construct with keywords (``PneumaticParams(mass=1.0)``), from a preset
    (``preset(name)``) or from TOML (:meth:`from_toml`).  Invalid values raise
    :class:`aiactl.errors.ConfigError` naming the field.

    Examples
    --------
    >>> p = PneumaticParams(mass=1.0)
    >>> round(p.piston_area * 1e6, 2)      # mm^2, 20 mm bore
    314.16
    """

    p_supply: float = _D["p_supply"]
    p_chamber1: float = _D["p_chamber1"]
    p_atm: float = _D["p_atm"]
    t_supply: float = _D["t_supply"]
    n_poly: float = _D["n_poly"]
    bore: float = _D["bore"]
    rod: float = _D["rod"]
    stroke: float = _D["stroke"]
    v_dead2: float = _D["v_dead2"]
    mass: float = _D["mass"]
    f_load: float = _D["f_load"]
    k_load: float = _D["k_load"]
    f_step: float = _D["f_step"]
    t_step: float = _D["t_step"]
    f_static: float = _D["f_static"]
    f_coulomb: float = _D["f_coulomb"]
    c_viscous: float = _D["c_viscous"]
    v_stribeck: float = _D["v_stribeck"]
    v_stick: float = _D["v_stick"]
    c_in: float = _D["c_in"]
    b_in: float = _D["b_in"]
    c_out: float = _D["c_out"]
    b_out: float = _D["b_out"]
    c_leak: float = _D["c_leak"]
    r_lam: float = _D["r_lam"]
    t_pwm: float = _D["t_pwm"]
    t_open: float = _D["t_open"]
    t_close: float = _D["t_close"]
    dt_int: float = _D["dt_int"]
    x_init: float = _D["x_init"]
    p2_init: float = _D["p2_init"]
    rk_tol: float = _D["rk_tol"]

    def __post_init__(self) -> None:
        self._set_numbers({name: getattr(self, name) for name in C_FIELDS})
        self.validate()

    def _set_numbers(self, values: Mapping[str, Any]) -> None:
        """Store these fields as floats, in field order; a value that is not a number is refused by name."""
        for name in C_FIELDS:
            if name in values:
                v = values[name]
                if isinstance(v, bool) or not isinstance(v, (int, float)):
                    raise ConfigError(f"must be a number ({FIELD_DOCS[name]}), got {v!r}", name)
                object.__setattr__(self, name, float(v))

    # ------------------------------------------------------------ checks
    def validate(self) -> None:
        """Raise ConfigError naming the first bad field: ``aia_pneu_params_check()`` of the C core.

        The message states the rule the C core applies (its ranges, the relations between
        fields and the stability of RK4 at dt_int).
        """
        bad = pneu_explain(self.to_toml_table())
        if bad is not None:
            name, why = bad
            raise ConfigError(f"{why}, got {getattr(self, name)!r} ({FIELD_DOCS[name]})", name)

    # ------------------------------------------------------------ derived
    @property
    def piston_area(self) -> float:
        """Cap-side (chamber 2) area A_p, m^2."""
        return math.pi * self.bore**2 / 4

    @property
    def rod_area(self) -> float:
        """Rod cross-section A_r, m^2."""
        return math.pi * self.rod**2 / 4

    def balance_pressure(self, x: float = 0.0, after_step: bool = False) -> float:
        """Chamber-2 pressure (Pa abs) balancing the forces at position x, no friction.

        Parameters
        ----------
        x : float
            Piston position, m.
        after_step : bool
            Balance the force after the load step (``f_load + f_step``) instead of ``f_load``.

        Returns
        -------
        float
        """
        a_p, a_r = self.piston_area, self.rod_area
        f = self.f_load + (self.f_step if after_step else 0.0)
        return (self.p_chamber1 * (a_p - a_r) + self.p_atm * a_r + f + self.k_load * x) / a_p

    def max_extension_force(self) -> float:
        """Largest net extending force (P2 = p_supply, before friction and load), N."""
        a_p, a_r = self.piston_area, self.rod_area
        return self.p_supply * a_p - self.p_chamber1 * (a_p - a_r) - self.p_atm * a_r

    # ------------------------------------------------------------ copies and TOML
    def replace(self, **changes: float) -> "PneumaticParams":
        """A copy with some fields changed (validated).

        Parameters
        ----------
        **changes : float
            Field names (``C_FIELDS``) and new values.

        Returns
        -------
        PneumaticParams
        """
        bad = sorted(set(changes) - set(C_FIELDS))
        if bad:
            raise ConfigError(f"unknown field(s) {bad}; accepted: {list(C_FIELDS)}", "PneumaticParams")
        if type(self) is not PneumaticParams:
            return dataclasses.replace(self, **changes)
        # what dataclasses.replace gives, without converting and checking the unchanged fields again
        # (they are floats of a validated copy): the changed ones as __post_init__ takes them (in
        # field order, the same message), then the C core's check of the whole (a sweep makes one
        # copy per run)
        new = object.__new__(PneumaticParams)
        new.__dict__.update(self.__dict__)
        new._set_numbers(changes)
        new.validate()
        return new

    def as_tuple(self) -> tuple[float, ...]:
        """Values in C struct order."""
        return tuple(getattr(self, n) for n in C_FIELDS)

    def to_toml_table(self) -> dict[str, float]:
        """All fields as a flat table (C struct order), readable by :meth:`from_toml`."""
        return {n: getattr(self, n) for n in C_FIELDS}

    @classmethod
    def from_toml(cls, table: Mapping[str, Any], source: str = "[plant.params]") -> "PneumaticParams":
        """Parameters from a TOML table: optional ``preset`` base, then field overrides.

        Unknown keys, non-numbers and out-of-range values raise ConfigError naming them.

        Parameters
        ----------
        table : Mapping
            ``preset`` (optional: "default", "light", "heavy") and field overrides.
        source : str
            Where the table came from, named in error messages.

        Returns
        -------
        PneumaticParams
        """
        if not isinstance(table, Mapping):
            raise ConfigError("the pneumatic parameters must be a table", source)
        unknown = sorted(k for k in table if k != "preset" and k not in C_FIELDS)
        if unknown:
            raise ConfigError(
                f"unknown key(s) {unknown}; accepted: 'preset' and {list(C_FIELDS)}", source
            )
        base_name = table.get("preset", "default")
        all_presets = presets()
        if not isinstance(base_name, str) or base_name not in all_presets:
            raise ConfigError(f"preset must be one of {sorted(all_presets)}, got {base_name!r}", f"{source}.preset")
        values = all_presets[base_name].to_toml_table()
        for k, v in table.items():
            if k == "preset":
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ConfigError(f"must be a number ({FIELD_DOCS[k]}), got {v!r}", f"{source}.{k}")
            values[k] = float(v)
        try:
            return cls(**values)
        except ConfigError as exc:
            field = exc.source or ""
            msg = str(exc)[len(field) + 2:] if field else str(exc)
            raise ConfigError(msg, f"{source}.{field}" if field else source) from None


def presets() -> dict[str, PneumaticParams]:
    """The named parameter sets: "default", "light" (no payload), "heavy" (payload and load force)."""
    return {name: PneumaticParams(**pneu_preset(v)) for name, v in enum_members("aia_pneu_preset").items()}


def preset(name: str = "default") -> PneumaticParams:
    """One preset by name; ConfigError for an unknown name."""
    all_presets = presets()
    if name not in all_presets:
        raise ConfigError(f"unknown pneumatic preset {name!r}; available: {sorted(all_presets)}", "preset")
    return all_presets[name]


def from_toml(table: Mapping[str, Any], source: str = "[plant.params]") -> PneumaticParams:
    """Module-level alias of :meth:`PneumaticParams.from_toml`."""
    return PneumaticParams.from_toml(table, source)
