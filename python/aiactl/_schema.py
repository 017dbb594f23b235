"""The configuration schema, read from the C core (the headers are the schema).

Enumerations, flags, field lists, defaults and range checks live once, in the
C headers (``AIA_CTRL_CONFIG_FIELDS`` in ``aia_controller.h``,
``AIA_PNEU_PARAMS_FIELDS`` in ``aia_pneumatic.h``, the ``aia_*`` enums of
``aia_types.h``); this module reads them through cffi from the double build,
once, when the package is imported.  :mod:`aiactl.controllers`,
:mod:`aiactl.pneumatic_params`, :mod:`aiactl.simulate` and
:mod:`aiactl.embedded.export` take their enums, flags, defaults and checks from here.

The Python name of an enumerator is its C name without the enum's common
prefix, in lower case: ``AIA_AW_BACKCALC`` -> ``"backcalc"``,
``AIA_CLIP_SQRT_EMAX`` -> ``"sqrt_emax"``, ``AIA_FLAG_SAT_HIGH`` -> ``"sat_high"``.
"""

from __future__ import annotations

import os
from typing import Any

from ._core import Core, load

__all__ = ["CORE", "enum_members", "enum_names", "ctrl_fields", "ctrl_enums", "ctrl_preset",
           "ctrl_check", "flags", "pneu_fields", "pneu_preset", "pneu_defaults", "pneu_explain"]

#: The double build of the C core, loaded once: the schema is read from it.
CORE: Core = load("double")


def enum_members(c_type: str) -> dict[str, int]:
    """Python name -> value of the C enum `c_type`, in order of value.

    Parameters
    ----------
    c_type : str
        Name of a C enum type of the API, e.g. ``"aia_antiwindup"``.

    Returns
    -------
    dict
        E.g. ``{"none": 0, "conditional": 1, "backcalc": 2}``.

    Examples
    --------
    >>> enum_members("aia_clip_rule")
    {'emax': 0, 'sqrt_emax': 1}
    """
    rel = CORE.ffi.typeof(c_type).relements
    prefix = os.path.commonprefix(list(rel)) if len(rel) > 1 else ""
    prefix = prefix[: prefix.rfind("_") + 1]
    return {k[len(prefix):].lower(): v for k, v in sorted(rel.items(), key=lambda kv: kv[1])}


def enum_names(c_type: str) -> dict[int, str]:
    """Value -> C name of the enumerators of `c_type` (for C source such as exported headers).

    Parameters
    ----------
    c_type : str
        Name of a C enum type of the API.

    Returns
    -------
    dict

    Examples
    --------
    >>> enum_names("aia_fault_policy")
    {0: 'AIA_FAULT_HOLD', 1: 'AIA_FAULT_SAFE'}
    """
    return {v: k for k, v in sorted(CORE.ffi.typeof(c_type).relements.items(), key=lambda kv: kv[1])}


def _str(p: Any) -> str | None:
    return None if p == CORE.ffi.NULL else CORE.ffi.string(p).decode()


def ctrl_fields() -> dict[str, str | None]:
    """Fields of ``aia_ctrl_config`` in struct order -> their enum type (None for an aia_real).

    Returns
    -------
    dict
        Read from ``aia_ctrl_config_field`` (generated from ``AIA_CTRL_CONFIG_FIELDS``).

    Examples
    --------
    >>> ctrl_fields()["antiwindup"], ctrl_fields()["kp"]
    ('aia_antiwindup', None)
    """
    ffi, lib = CORE.ffi, CORE.lib
    name, etype = ffi.new("const char **"), ffi.new("const char **")
    out: dict[str, str | None] = {}
    for i in range(lib.AIA_CTRL_N_FIELDS):
        if lib.aia_ctrl_config_field(i, name, etype) != lib.AIA_OK:
            raise RuntimeError(f"aia_ctrl_config_field({i}) failed")
        out[_str(name[0]) or ""] = _str(etype[0])
    return out


def ctrl_field_docs() -> dict[str, str]:
    """Fields of ``aia_ctrl_config`` in struct order -> their documentation.

    Returns
    -------
    dict
        Read from ``aia_ctrl_config_field_doc``: the ``D("...")`` of each entry of
        ``AIA_CTRL_CONFIG_FIELDS_DOC``, the one copy of each field's description.

    Examples
    --------
    >>> ctrl_field_docs()["dt"]
    'Sample period, s; finite, > 0.'
    """
    return _field_docs(ctrl_fields(), "aia_ctrl_config_field_doc")


def _field_docs(names: Any, function: str) -> dict[str, str]:
    """Field name -> the doc the C function *function* gives for field i (struct order)."""
    doc = CORE.ffi.new("const char **")
    get = getattr(CORE.lib, function)
    out: dict[str, str] = {}
    for i, name in enumerate(names):
        if get(i, doc) != CORE.lib.AIA_OK:
            raise RuntimeError(f"{function}({i}) failed")
        out[name] = _str(doc[0]) or ""
    return out


def ctrl_enums() -> dict[str, dict[str, int]]:
    """C field of ``aia_ctrl_config`` -> Python name -> value, for every enumerated field.

    Returns
    -------
    dict
        E.g. ``{"deriv": {"none": 0, "measurement": 1, "error": 2}, ...}``.

    Examples
    --------
    >>> ctrl_enums()["fault_policy"]
    {'hold': 0, 'safe': 1}
    """
    return {f: enum_members(t) for f, t in ctrl_fields().items() if t is not None}


def ctrl_preset(preset: int) -> dict[str, Any]:
    """The fields of ``aia_ctrl_config_preset(preset)`` as Python values (enums as their names).

    Parameters
    ----------
    preset : int
        ``lib.AIA_CTRL_PRESET_*``.

    Returns
    -------
    dict
        C field name -> float, or str for an enumerated field.

    Examples
    --------
    >>> d = ctrl_preset(CORE.lib.AIA_CTRL_PRESET_PI)
    >>> d["kp"], d["ki"], d["antiwindup"]
    (27.0, 3.5, 'conditional')
    """
    cfg = CORE.ffi.new("aia_ctrl_config *")
    if CORE.lib.aia_ctrl_config_preset(cfg, preset) != CORE.lib.AIA_OK:
        raise ValueError(f"unknown controller preset {preset!r}")
    enums = ctrl_enums()
    out: dict[str, Any] = {}
    for name in ctrl_fields():
        v = getattr(cfg, name)
        out[name] = {val: k for k, val in enums[name].items()}[v] if name in enums else float(v)
    return out


def ctrl_check(cfg: Any, core: Core | None = None) -> tuple[str, str] | None:
    """None if ``aia_ctrl_config_check`` accepts `cfg`, else (C field, the rule it breaks).

    Parameters
    ----------
    cfg : cffi pointer
        A filled ``aia_ctrl_config *`` of `core`.
    core : Core, optional
        The core `cfg` belongs to (default: :data:`CORE`).

    Returns
    -------
    tuple or None
        The field and ``aia_ctrl_config_explain``'s reason, read after the field name.

    Examples
    --------
    >>> cfg = CORE.ffi.new("aia_ctrl_config *")
    >>> _ = CORE.lib.aia_ctrl_config_default(cfg)
    >>> cfg.slew_rate = 0.0
    >>> ctrl_check(cfg)
    ('slew_rate', 'must be > 0 (+inf for no limit)')
    """
    core = core or CORE
    bad, why = core.ffi.new("const char **"), core.ffi.new("const char **")
    st = core.lib.aia_ctrl_config_explain(cfg, bad, why)
    if st == core.lib.AIA_OK:
        return None
    return (core.ffi.string(bad[0]).decode() if bad[0] != core.ffi.NULL else "?",
            core.ffi.string(why[0]).decode() if why[0] != core.ffi.NULL else core.message(st))


def flags() -> dict[str, int]:
    """The controller flags ``AIA_FLAG_*`` as Python name -> bit, in order of bit.

    Returns
    -------
    dict

    Examples
    --------
    >>> flags()["sat_high"], flags()["band"]
    (1, 1024)
    """
    return enum_members("aia_flag")


def pneu_fields() -> dict[str, tuple[float, float]]:
    """Fields of ``aia_pneu_params`` in struct order -> their accepted range (lo, hi).

    Returns
    -------
    dict
        Read from ``aia_pneu_param_info`` (generated from ``AIA_PNEU_PARAMS_FIELDS``).

    Examples
    --------
    >>> pneu_fields()["n_poly"]
    (1.0, 1.4)
    """
    ffi, lib = CORE.ffi, CORE.lib
    name, lo, hi = ffi.new("const char **"), ffi.new("double *"), ffi.new("double *")
    out: dict[str, tuple[float, float]] = {}
    for i in range(lib.AIA_PNEU_N_PARAMS):
        if lib.aia_pneu_param_info(i, name, lo, hi) != lib.AIA_OK:
            raise RuntimeError(f"aia_pneu_param_info({i}) failed")
        out[_str(name[0]) or ""] = (float(lo[0]), float(hi[0]))
    return out


def pneu_field_docs() -> dict[str, str]:
    """Fields of ``aia_pneu_params`` in struct order -> their documentation, ``"unit; meaning"``.

    Returns
    -------
    dict
        Read from ``aia_pneu_param_doc`` (the ``D("...")`` of each entry of
        ``AIA_PNEU_PARAMS_FIELDS_DOC``).

    Examples
    --------
    >>> pneu_field_docs()["mass"]
    'kg; moving mass (piston, rod, load)'
    """
    return _field_docs(pneu_fields(), "aia_pneu_param_doc")


def pneu_preset(preset: int) -> dict[str, float]:
    """``aia_pneu_params_preset(preset)``: field -> value, in struct order.

    Parameters
    ----------
    preset : int
        ``lib.AIA_PNEU_PRESET_*`` (see :func:`enum_members` of ``"aia_pneu_preset"``).

    Returns
    -------
    dict

    Examples
    --------
    >>> pneu_preset(CORE.lib.AIA_PNEU_PRESET_HEAVY)["mass"]
    2.0
    """
    prm = CORE.ffi.new("aia_pneu_params *")
    if CORE.lib.aia_pneu_params_preset(prm, preset) != CORE.lib.AIA_OK:
        raise ValueError(f"unknown pneumatic preset {preset!r}")
    return {n: float(getattr(prm, n)) for n in pneu_fields()}


def pneu_defaults() -> dict[str, float]:
    """``aia_pneu_params_default``: field -> default value, in struct order.

    Returns
    -------
    dict

    Examples
    --------
    >>> pneu_defaults()["p_supply"]
    701325.0
    """
    return pneu_preset(CORE.lib.AIA_PNEU_PRESET_DEFAULT)


def pneu_explain(values: dict[str, float]) -> tuple[str, str] | None:
    """None if ``aia_pneu_params_check`` accepts `values`, else (field, the rule it breaks).

    Parameters
    ----------
    values : dict
        Every field of ``aia_pneu_params``.

    Returns
    -------
    tuple or None
        For a field outside its accepted range the reason states the range.

    Examples
    --------
    >>> v = pneu_defaults(); v["mass"] = -1.0
    >>> pneu_explain(v)
    ('mass', 'is outside its accepted range [1e-06, 1e+06]')
    """
    ffi, lib = CORE.ffi, CORE.lib
    prm = ffi.new("aia_pneu_params *")
    for n, v in values.items():
        setattr(prm, n, v)
    bad, why = ffi.new("const char **"), ffi.new("const char **")
    if lib.aia_pneu_params_explain(prm, bad, why) == lib.AIA_OK:
        return None
    field, reason = _str(bad[0]) or "?", _str(why[0]) or CORE.message(lib.AIA_ERR_PNEU_PARAM)
    if "accepted range" in reason:
        lo, hi = pneu_fields()[field]
        reason = f"is outside its accepted range [{lo:g}, {hi:g}]"
    return field, reason
