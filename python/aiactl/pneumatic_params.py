"""Parameters of the physics-based pneumatic actuator model (pure Python).

:class:`PneumaticParams` mirrors the C struct ``aia_pneu_params``
(core/include/aiactl/aia_pneumatic.h) field by field: same names, same order
(:data:`C_FIELDS`), SI units (pressures in Pa *absolute*, lengths in m, masses
in kg, forces in N, times in s).  The checks in :meth:`PneumaticParams.validate`
mirror ``aia_pneu_params_check()``, so a value accepted here is accepted by the
C core.  The model and the source of every default are in
docs/pneumatic-model.md.

No C binding lives here: the binding copies a :class:`PneumaticParams` into
the C struct by field name (``for name in C_FIELDS: setattr(c, name, ...)``).

TOML form (``[plant.params]`` or any table)::

    preset = "heavy"      # optional base: "default", "light" or "heavy"
    mass = 2.5            # any field of C_FIELDS overrides the base
    f_load = 12.0
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Mapping

from ._docfields import document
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

#: Field names of the C struct ``aia_pneu_params``, in struct order.
C_FIELDS: tuple[str, ...] = (
    "p_supply", "p_chamber1", "p_atm", "t_supply", "n_poly",
    "bore", "rod", "stroke", "v_dead2", "mass", "f_load", "k_load",
    "f_static", "f_coulomb", "c_viscous", "v_stribeck", "v_stick",
    "c_in", "b_in", "c_out", "b_out", "c_leak", "r_lam",
    "t_pwm", "t_open", "t_close",
    "dt_int", "x_init", "p2_init",
)

#: Unit and meaning of each field.
FIELD_DOCS: dict[str, str] = {
    "p_supply": "Pa abs; supply pressure at the inlet valve (0.6 MPa gauge = 701325 Pa abs)",
    "p_chamber1": "Pa abs; constant chamber-1 (rod side) pressure",
    "p_atm": "Pa abs; atmospheric pressure (exhaust and leak sink)",
    "t_supply": "K; supply and chamber air temperature",
    "n_poly": "-; polytropic exponent of chamber 2, 1 (isothermal) .. 1.4 (adiabatic)",
    "bore": "m; piston diameter",
    "rod": "m; rod diameter (the rod is in chamber 1), 0 <= rod < bore",
    "stroke": "m; stroke, the piston stays in [0, stroke]",
    "v_dead2": "m^3; chamber-2 dead volume at x = 0",
    "mass": "kg; moving mass (piston, rod, load)",
    "f_load": "N; constant external force opposing extension",
    "k_load": "N/m; stiffness of an elastic load (force k_load*x opposing extension)",
    "f_static": "N; break-away (static) friction, >= f_coulomb",
    "f_coulomb": "N; Coulomb friction",
    "c_viscous": "N s/m; viscous friction coefficient",
    "v_stribeck": "m/s; Stribeck velocity",
    "v_stick": "m/s; Karnopp stick band half-width",
    "c_in": "m^3/(s Pa); ISO 6358 sonic conductance of the inlet valve",
    "b_in": "-; ISO 6358 critical pressure ratio of the inlet valve",
    "c_out": "m^3/(s Pa); ISO 6358 sonic conductance of the exhaust valve",
    "b_out": "-; ISO 6358 critical pressure ratio of the exhaust valve (also the leak's)",
    "c_leak": "m^3/(s Pa); leak conductance chamber 2 -> atmosphere",
    "r_lam": "-; pressure ratio above which the valve flow is laminar (linear)",
    "t_pwm": "s; PWM period",
    "t_open": "s; valve opening delay after the command's rising edge",
    "t_close": "s; valve closing delay after the command's falling edge",
    "dt_int": "s; RK4 integration step",
    "x_init": "m; initial position in [0, stroke]",
    "p2_init": "Pa abs; initial chamber-2 pressure, 0 = force balance at x_init",
}

#: Recommended sensor quantisation for simulations of this plant (KOGANEI optical
#: sensor, 0.01 mm pitch); applied by the simulator options, not by the plant.
SENSOR_Y_QUANTUM_MM = 0.01

P_ATM = 101325.0      #: Pa, standard atmosphere
R_AIR = 287.05        #: J/(kg K), AIA_PNEU_R_AIR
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

    p_supply: float = 701325.0
    p_chamber1: float = 701325.0
    p_atm: float = P_ATM
    t_supply: float = 293.15
    n_poly: float = 1.2
    bore: float = 0.020
    rod: float = 0.008
    stroke: float = 0.200
    v_dead2: float = 2.0e-6
    mass: float = 0.5
    f_load: float = 0.0
    k_load: float = 0.0
    f_static: float = 8.0
    f_coulomb: float = 5.0
    c_viscous: float = 15.0
    v_stribeck: float = 0.01
    v_stick: float = 5.0e-4
    c_in: float = 3.0e-10
    b_in: float = 0.4
    c_out: float = 3.0e-10
    b_out: float = 0.4
    c_leak: float = 2.0e-13
    r_lam: float = 0.995
    t_pwm: float = 0.010
    t_open: float = 0.0020
    t_close: float = 0.0015
    dt_int: float = 1.0e-4
    x_init: float = 0.0
    p2_init: float = 0.0

    def __post_init__(self) -> None:
        for name in C_FIELDS:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ConfigError(f"must be a number ({FIELD_DOCS[name]}), got {v!r}", name)
            object.__setattr__(self, name, float(v))
        self.validate()

    # ------------------------------------------------------------ checks
    def validate(self) -> None:
        """Raise ConfigError naming the first bad field (same order and rules as the C check)."""
        for name in C_FIELDS:
            if not math.isfinite(getattr(self, name)):
                raise ConfigError(f"must be finite, got {getattr(self, name)!r}", name)
        rules: list[tuple[bool, str, str]] = [
            (self.p_atm > 0, "p_atm", "must be > 0 Pa"),
            (self.p_supply > self.p_atm, "p_supply", "must exceed p_atm (absolute pressures)"),
            (self.p_chamber1 > 0, "p_chamber1", "must be > 0 Pa (absolute)"),
            (self.t_supply > 0, "t_supply", "must be > 0 K"),
            (1.0 <= self.n_poly <= 1.4, "n_poly", "must be in [1, 1.4]"),
            (self.bore > 0, "bore", "must be > 0 m"),
            (0 <= self.rod < self.bore, "rod", "must satisfy 0 <= rod < bore"),
            (self.stroke > 0, "stroke", "must be > 0 m"),
            (self.v_dead2 > 0, "v_dead2", "must be > 0 m^3"),
            (self.mass > 0, "mass", "must be > 0 kg"),
            (self.k_load >= 0, "k_load", "must be >= 0 N/m"),
            (self.f_coulomb >= 0, "f_coulomb", "must be >= 0 N"),
            (self.f_static >= self.f_coulomb, "f_static", "must be >= f_coulomb"),
            (self.c_viscous >= 0, "c_viscous", "must be >= 0 N s/m"),
            (self.v_stribeck > 0, "v_stribeck", "must be > 0 m/s"),
            (self.v_stick > 0, "v_stick", "must be > 0 m/s"),
            (0 < self.r_lam < 1, "r_lam", "must be in (0, 1)"),
            (self.c_in >= 0, "c_in", "must be >= 0"),
            (0 <= self.b_in < self.r_lam, "b_in", "must satisfy 0 <= b_in < r_lam"),
            (self.c_out >= 0, "c_out", "must be >= 0"),
            (0 <= self.b_out < self.r_lam, "b_out", "must satisfy 0 <= b_out < r_lam"),
            (self.c_leak >= 0, "c_leak", "must be >= 0"),
            (self.t_pwm > 0, "t_pwm", "must be > 0 s"),
            (0 <= self.t_open < self.t_pwm, "t_open", "must satisfy 0 <= t_open < t_pwm"),
            (0 <= self.t_close < self.t_pwm, "t_close", "must satisfy 0 <= t_close < t_pwm"),
            (0 < self.dt_int <= self.t_pwm, "dt_int", "must satisfy 0 < dt_int <= t_pwm"),
            (0 <= self.x_init <= self.stroke, "x_init", "must be in [0, stroke]"),
            (self.p2_init >= 0, "p2_init", "must be 0 (force balance) or > 0 Pa abs"),
        ]
        for ok, name, msg in rules:
            if not ok:
                raise ConfigError(f"{msg}, got {getattr(self, name)!r}", name)

    # ------------------------------------------------------------ derived
    @property
    def piston_area(self) -> float:
        """Cap-side (chamber 2) area A_p, m^2."""
        return math.pi * self.bore**2 / 4

    @property
    def rod_area(self) -> float:
        """Rod cross-section A_r, m^2."""
        return math.pi * self.rod**2 / 4

    def balance_pressure(self, x: float = 0.0) -> float:
        """Chamber-2 pressure (Pa abs) balancing the forces at position x, no friction.

        Parameters
        ----------
        x : float
            Piston position, m.

        Returns
        -------
        float
        """
        a_p, a_r = self.piston_area, self.rod_area
        return (self.p_chamber1 * (a_p - a_r) + self.p_atm * a_r + self.f_load + self.k_load * x) / a_p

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
        return dataclasses.replace(self, **changes)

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
    d = PneumaticParams()
    return {
        "default": d,
        "light": d.replace(mass=0.2),
        "heavy": d.replace(mass=2.0, f_load=10.0),
    }


def preset(name: str = "default") -> PneumaticParams:
    """One preset by name; ConfigError for an unknown name."""
    all_presets = presets()
    if name not in all_presets:
        raise ConfigError(f"unknown pneumatic preset {name!r}; available: {sorted(all_presets)}", "preset")
    return all_presets[name]


def from_toml(table: Mapping[str, Any], source: str = "[plant.params]") -> PneumaticParams:
    """Module-level alias of :meth:`PneumaticParams.from_toml`."""
    return PneumaticParams.from_toml(table, source)
