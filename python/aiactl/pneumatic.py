"""The physics-based pneumatic actuator as a plant of the simulator.

The model itself (PWM on/off valves, ISO 6358 flow, polytropic chamber 2,
Karnopp friction, end stops) is in C (``core/src/aia_pneumatic.c``,
documented in ``docs/pneumatic-model.md``); this module wraps its parameters
(:class:`~aiactl.pneumatic_params.PneumaticParams`) as a plant that
:func:`aiactl.simulate`, :func:`aiactl.simulate_batch`, ``tune`` and
``reproduce`` accept wherever a transfer function is accepted.

Input: valve command u in percent duty, clipped to [-100, 100] (u > 0 opens
the inlet for u % of each PWM period, u < 0 the exhaust); output: piston
position in mm.  The encoder (0.01 mm) is applied by the simulator's sensor
options: pass ``sensor=plant.recommended_sensor`` or set ``Sensor(quantum=0.01)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping

from ._core import Core, check
from .errors import ConfigError
from .sensor import Sensor
from .pneumatic_params import C_FIELDS, SENSOR_Y_QUANTUM_MM, PneumaticParams, preset

__all__ = ["PneumaticPlant", "PneumaticParams", "pneumatic_plant", "pneumatic_plant_from_toml"]


@dataclass(frozen=True)
class PneumaticPlant:
    """Physics-based IPA model as a simulator plant.

    Parameters
    ----------
    params : PneumaticParams
        Model parameters (SI units); see :doc:`/pneumatic-model`.
    name : str
        Label used in reports.
    input_unit, output_unit : str
        Units of u (% PWM duty) and y (mm), for reports and plots.

    Examples
    --------
    >>> from aiactl import PI, simulate
    >>> plant = PneumaticPlant(PneumaticParams(), name="my cylinder")
    >>> resp = simulate(plant, PI(kp=27, ki=3.5, u_min=-100, u_max=100), 20.0, t_end=3.0, dt=0.01)
    >>> bool(abs(resp.y[-1] - 20.0) < 1.0)
    True
    """

    params: PneumaticParams = field(default_factory=PneumaticParams)
    name: str = "pneumatic"
    input_unit: str = "% duty"
    output_unit: str = "mm"

    @property
    def recommended_sensor(self) -> Any:
        """The IPA's encoder: quantisation 0.01 mm."""
        return Sensor(quantum=SENSOR_Y_QUANTUM_MM)

    def c_plant(self, core: Core, dt: float, substeps: int, y0: float) -> tuple[Any, float]:
        """An initialised ``aia_plant *`` resting at position y0, and its holding command (0).

        Used by the simulator; you do not need to call it.

        Parameters
        ----------
        core : Core
            Loaded C core.
        dt : float
            Control period, s.
        substeps : int
            Unused: the model integrates internally (RK4 at its own step).
        y0 : float
            Initial position, mm (within the stroke).

        Returns
        -------
        tuple
            (``aia_plant *``, 0.0).

        Raises
        ------
        ConfigError
            If y0 is outside the stroke or a parameter is out of range.
        """
        ffi, lib = core.ffi, core.lib
        prm = ffi.new("aia_pneu_params *")
        for name in C_FIELDS:
            setattr(prm, name, float(getattr(self.params, name)))
        if y0 != 0.0:
            x0 = y0 / 1000.0
            if not 0.0 <= x0 <= self.params.stroke:
                raise ConfigError(f"initial position {y0:g} mm is outside the stroke [0, {self.params.stroke * 1e3:g}] mm")
            prm.x_init = x0
            prm.p2_init = 0.0  # force balance at x0: the piston rests there with both valves closed
        bad = ffi.new("const char **")
        st = lib.aia_pneu_params_check(prm, bad)
        if st != 0:
            name = ffi.string(bad[0]).decode() if bad[0] != ffi.NULL else "?"
            raise ConfigError(f"pneumatic parameter {name} out of range: {core.message(st)}")
        s = ffi.new("aia_pneu *")
        check(core, lib.aia_pneu_init(s, prm), "aia_pneu_init")
        p = ffi.new("aia_plant *")
        check(core, lib.aia_plant_from_pneu(p, s), "aia_plant_from_pneu")
        return p, 0.0

    def to_toml_table(self) -> dict[str, Any]:
        """``[plant]`` table: type = "pneumatic" with every parameter in ``params``."""
        return {"type": "pneumatic", "name": self.name, "params": self.params.to_toml_table()}

    def describe(self) -> str:
        """One line of text for reports: bore, rod, stroke, mass, PWM period."""
        p = self.params
        return (f"pneumatic IPA model: bore {p.bore * 1e3:g} mm, rod {p.rod * 1e3:g} mm, stroke "
                f"{p.stroke * 1e3:g} mm, mass {p.mass:g} kg, PWM {p.t_pwm * 1e3:g} ms")


def pneumatic_plant(name: str = "default") -> PneumaticPlant:
    """A preset pneumatic plant: "default", "light" or "heavy".

    Parameters
    ----------
    name : {"default", "light", "heavy"}
        The preset (see :doc:`/pneumatic-model`).

    Returns
    -------
    PneumaticPlant

    Examples
    --------
    >>> pneumatic_plant("light").name
    'pneumatic:light'
    """
    return PneumaticPlant(preset(name), name="pneumatic" if name == "default" else f"pneumatic:{name}")


def pneumatic_plant_from_toml(table: Mapping[str, Any], source: str = "[plant]") -> PneumaticPlant:
    """``[plant] type = "pneumatic"`` with optional ``preset`` and a ``[plant.params]`` table of overrides.

    Parameters
    ----------
    table : Mapping
        The ``[plant]`` table: ``type``, optional ``name``, ``preset`` and ``params``.
    source : str
        Where the table came from, named in error messages.

    Returns
    -------
    PneumaticPlant

    Raises
    ------
    ConfigError
        For an unknown key or a parameter out of range (named).

    Examples
    --------
    >>> p = pneumatic_plant_from_toml({"type": "pneumatic", "preset": "heavy", "params": {"mass": 3.0}})
    >>> p.params.mass
    3.0
    """
    extra = set(table) - {"type", "name", "preset", "params", "input_unit", "output_unit"}
    if extra:
        raise ConfigError(f"unknown key(s) {sorted(extra)} for type = 'pneumatic'; accepted: preset, params, name", source)
    params_table = dict(table.get("params", {}))
    if "preset" in table:
        params_table.setdefault("preset", table["preset"])
    params = PneumaticParams.from_toml(params_table, f"{source}.params")
    return PneumaticPlant(params, name=str(table.get("name", "pneumatic")))
