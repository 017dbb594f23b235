"""Plants from files: the ``[plant]`` table of every kind, and ``--plant`` specifications.

``tf``, ``ss`` and ``preset`` build the linear plants of :mod:`aiactl.plants`,
``pneumatic`` the nonlinear cylinder of :mod:`aiactl.pneumatic`, ``identified``
the paper's identification run on a plant of ours (:mod:`aiactl.ident.pipeline`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

from ._toml import read_toml
from .errors import ConfigError
from .plants import PRESETS, StateSpace, TransferFunction
from .pneumatic import pneumatic_plant, pneumatic_plant_from_toml

__all__ = ["plant_from_toml", "load_plant"]


def plant_from_toml(table: Mapping[str, Any], source: str = "[plant]") -> Any:
    """Build a plant from a TOML ``[plant]`` table.

    Accepted shapes::

        type = "tf"     ; num = [...]; den = [...]; delay = 0.0 (transport delay, s)
        type = "ss"     ; A = [[...], ...]; B = [...]; C = [...]; D = 0.0; delay = 0.0
        type = "preset" ; name = "ipa-paper"
        type = "pneumatic" ; preset = "default" ; [plant.params] overrides
        type = "identified"; source = {...}; experiment = "open-loop" (signal, amplitude) or
                           "closed-loop" (kp, reference_amplitude, bit, method, ...); samples, dt,
                           n_est, poles, zeros (an identification experiment run on a plant of ours;
                           see aiactl.ident.pipeline)

    Optional: name, input_unit, output_unit.

    Parameters
    ----------
    table : Mapping
        The ``[plant]`` table, as read from TOML.
    source : str
        Where the table came from, named in error messages.

    Returns
    -------
    TransferFunction | StateSpace | PneumaticPlant
        The plant the table describes (its ``name`` and units included).

    Raises
    ------
    ConfigError
        For a key that is missing, unknown or invalid; the message names the table and the key.

    Examples
    --------
    >>> plant_from_toml({"type": "tf", "num": [2.0], "den": [0.5, 1.0]}).dc_gain()
    2.0
    """
    if not isinstance(table, Mapping):
        raise ConfigError("the plant must be a table ([plant])", source)
    kind = table.get("type")
    labels = {k: str(table[k]) for k in ("name", "input_unit", "output_unit") if k in table}

    def need(key: str) -> Any:
        if key not in table:
            raise ConfigError(f"missing key '{key}' for type = {kind!r}", source)
        return table[key]

    def reject_unknown(allowed: set[str]) -> None:
        common = {"type", "name", "input_unit", "output_unit", "identification"}
        extra = set(table) - allowed - common
        if extra:
            raise ConfigError(
                f"unknown key(s) {sorted(extra)} for type = {kind!r}; accepted: {sorted(allowed | common)}", source
            )

    if kind == "tf":
        reject_unknown({"num", "den", "delay"})
        return TransferFunction(need("num"), need("den"), source=source, delay=table.get("delay", 0.0), **labels)
    if kind == "ss":
        reject_unknown({"A", "B", "C", "D", "delay"})
        return StateSpace(need("A"), need("B"), need("C"), table.get("D", 0.0), source=source,
                          delay=table.get("delay", 0.0), **labels)
    if kind == "preset":
        reject_unknown({"preset"} | {"name"})
        name = table.get("preset", table.get("name"))
        if isinstance(name, str) and name in PRESETS:
            return PRESETS[name]()
        if isinstance(name, str) and name.startswith("pneumatic"):
            return pneumatic_plant(name.partition(":")[2] or "default")
        raise ConfigError(f"unknown preset {name!r}; available: {sorted(PRESETS)} or 'pneumatic[:default|light|heavy]'", source)
    if kind == "pneumatic":
        return pneumatic_plant_from_toml(table, source)
    if kind == "identified":
        # aiactl.ident pulls scipy.signal/optimize/stats (~0.5 s): imported for an identified plant only
        from .ident.pipeline import identified_plant_from_toml
        return identified_plant_from_toml(table, source, read_plant=plant_from_toml)
    raise ConfigError(f"type must be 'tf', 'ss', 'preset', 'pneumatic' or 'identified', got {kind!r}", source)


def load_plant(spec: str | Path) -> Any:
    """Plant from a preset name (``ipa-paper``, ``pneumatic``, ``pneumatic:light``) or a TOML file.

    Parameters
    ----------
    spec : str or Path
        A preset name, or a TOML file with a ``[plant]`` table (see
        :func:`plant_from_toml`).

    Returns
    -------
    TransferFunction | StateSpace | PneumaticPlant
        The preset, or the plant of the file's ``[plant]`` table.

    Raises
    ------
    ConfigError
        For an unknown preset, a file without ``[plant]`` or a bad table.

    Examples
    --------
    >>> load_plant("ipa-paper").name
    'ipa-paper'
    >>> _ = open("my_rig.toml", "w").write('[plant]\\ntype = "tf"\\nnum = [2.0]\\nden = [0.5, 1.5, 1.0]\\n')
    >>> load_plant("my_rig.toml").poles()
    array([-2., -1.])
    """
    text = str(spec)
    if text in PRESETS:
        return PRESETS[text]()
    if text.startswith("pneumatic") and not text.endswith(".toml"):
        return pneumatic_plant(text.partition(":")[2] or "default")
    path = Path(text)
    doc = read_toml(path)
    if "plant" not in doc:
        raise ConfigError("no [plant] table", str(path))
    return plant_from_toml(doc["plant"], f"{path}: [plant]")
