"""Export a controller configuration as a C header for firmware.

``aiactl export --config tuned.toml --out aiactl_params.h`` writes a header
with a ``static const aia_ctrl_config`` initialiser: every field of the C
struct, in struct order, as a designated initialiser with an exact
(hexadecimal) floating literal, a comment holding the source configuration
text and its SHA-256, the sample period, and an ``<name>_init()`` helper.  The
configuration is validated by the C core (double and float builds) before
anything is written, and the file is replaced atomically.

With ``--fixed`` (controllers the fixed-point core supports: PI structure,
no back-calculation, slew or integral limit) the header also holds an
``aia_fx_config`` initialiser for ``aia_fixed.h``, converted exactly as
``aia_fx_config_from_real()`` does.

Examples
--------
>>> from aiactl import PI
>>> from aiactl.export import export_header
>>> p = export_header(PI(kp=27, ki=3.5), 0.01, "/tmp/aiactl_params_doctest.h")
>>> "static const aia_ctrl_config aia_params" in p.read_text()
True
"""

from __future__ import annotations

import hashlib
import math
import re
from pathlib import Path
from typing import Any, Mapping

from . import __version__
from ._core import Core, load
from .errors import ConfigError

__all__ = [
    "export_header",
    "render_header",
    "c_real_literal",
    "config_fields",
    "config_initializer",
    "fixed_config_fields",
    "fixed_supported",
    "add_cli",
    "run_cli",
]

# Enumerated int fields of aia_ctrl_config and the names of their values.
ENUM_NAMES: dict[str, dict[int, str]] = {
    "deriv": {0: "AIA_DERIV_NONE", 1: "AIA_DERIV_MEASUREMENT", 2: "AIA_DERIV_ERROR"},
    "adapt": {0: "AIA_ADAPT_NONE", 1: "AIA_ADAPT_FIXED", 2: "AIA_ADAPT_NONLINEAR"},
    "reading": {0: "AIA_READING_SIGNAL", 1: "AIA_READING_BRANCH"},
    "clip_rule": {0: "AIA_CLIP_EMAX", 1: "AIA_CLIP_SQRT_EMAX"},
    "antiwindup": {0: "AIA_AW_NONE", 1: "AIA_AW_CONDITIONAL", 2: "AIA_AW_BACKCALC"},
    "fault_policy": {0: "AIA_FAULT_HOLD", 1: "AIA_FAULT_SAFE"},
}

_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


# ----------------------------------------------------------------- literals

def _hex(v: float) -> str:
    """Shortest exact C hexadecimal floating literal of a double (no suffix)."""
    h = float(v).hex()  # e.g. '0x1.47ae147ae147bp-7', '-0x0.0p+0'
    mant, exp = h.split("p")
    if "." in mant:
        mant = mant.rstrip("0")
        if mant.endswith("."):
            mant = mant[:-1]
    return f"{mant}p{exp}"


def c_real_literal(v: float, style: str = "real") -> str:
    """An exact C literal for a value.

    Parameters
    ----------
    v : float
    style : {"real", "float", "double"}
        ``"real"``: ``(aia_real)<hex double>`` (exact in double; rounded to
        nearest in a float build, the same rounding cffi applies when the
        Python side fills a float struct); ``"float"``: a float literal
        (``f`` suffix, `v` must be a float32 value); ``"double"``: a double
        literal.  Infinities and NaN use ``INFINITY`` and ``NAN`` (math.h).
    """
    x = float(v)
    if math.isnan(x):
        return "NAN"
    if math.isinf(x):
        return "INFINITY" if x > 0 else "-INFINITY"
    body = _hex(x)
    if style == "float":
        return body + "f"
    if style == "real":
        return f"(aia_real){body}"
    return body


def config_fields(cfg: Any, core: Core) -> list[tuple[str, str, Any]]:
    """(name, C type, value) of every field of a filled ``aia_ctrl_config *``, in struct order."""
    ct = core.ffi.typeof("aia_ctrl_config")
    out = []
    for name, f in ct.fields:
        out.append((name, f.type.cname, getattr(cfg, name)))
    return out


def config_initializer(cfg: Any, core: Core, *, style: str = "real", indent: str = "    ") -> str:
    """Designated-initialiser lines (``.field = value,``) of an ``aia_ctrl_config``, in struct order."""
    lines = []
    for name, ctype, value in config_fields(cfg, core):
        if ctype in ("float", "double"):
            lit = c_real_literal(float(value), style)
            comment = f"/* {float(value)!r} */"
        else:
            iv = int(value)
            lit = ENUM_NAMES.get(name, {}).get(iv, str(iv))
            comment = ""
        lines.append(f"{indent}.{name} = {lit},{(' ' + comment) if comment else ''}")
    return "\n".join(lines)


# ----------------------------------------------------------- fixed point

def _round_away(v: float) -> int:
    """Round half away from zero, as aia_fixed.c's fx_round_real in double."""
    return int(math.floor(v + 0.5)) if v >= 0 else -int(math.floor(-v + 0.5))


def _fixed(x: float, scale: float, hi: float, lo: float, q_max: int, q_min: int) -> int:
    """round(x scale), q_max at or above hi, q_min at or below lo, 0 for NaN (aia_fixed.c's fx_scale_real)."""
    if math.isnan(x):
        return 0
    v = x * scale
    if v >= hi:
        return q_max
    if v <= lo:
        return q_min
    return _round_away(v)


def _q16(x: float) -> int:
    return _fixed(x, 65536.0, 2147483647.0, -2147483648.0, 2**31 - 1, -(2**31))


def _q32(x: float) -> int:
    return _fixed(x, 4294967296.0, 9223372036854775807.0, -9223372036854775807.0, 2**63 - 1, -(2**63))


def fixed_supported(config: Any) -> str | None:
    """None if the fixed-point core implements `config`, else the reason."""
    if getattr(config, "is_pid", False):
        return "the fixed-point controller is PI only (structure = 'pi', no PID)"
    if config.antiwindup == "backcalc":
        return "the fixed-point controller has no back-calculation anti-windup"
    if math.isfinite(config.slew_rate):
        return "the fixed-point controller has no slew limit"
    if math.isfinite(config.i_term_max):
        return "the fixed-point controller has no integral limit"
    return None


def fixed_config_fields(cfg: Any, core: Core) -> list[tuple[str, str, str]]:
    """(field, C literal, comment) of the ``aia_fx_config`` that aia_fx_config_from_real() makes.

    `cfg` is a validated double ``aia_ctrl_config *``.  Raises ConfigError for
    what the fixed-point core does not implement or cannot represent.
    """
    def num(name: str) -> float:
        return float(getattr(cfg, name))

    if int(cfg.deriv) != 0:
        raise ConfigError("fixed point: PI structure only")
    if int(cfg.antiwindup) == 2:
        raise ConfigError("fixed point: no back-calculation anti-windup")
    if math.isfinite(num("slew_rate")) or math.isfinite(num("i_term_max")):
        raise ConfigError("fixed point: no slew limit and no integral limit")
    dt = num("dt")
    if not dt < 1.0:
        raise ConfigError(f"fixed point: dt must be < 1 s (Q0.32), got {dt}")
    for n, lim in (("kp", 2.0**31), ("ki", 2.0**31), ("eta", 2.0**31), ("k_n", 32768.0),
                   ("e_max", 32768.0), ("leakage", 32768.0), ("adapt_deadzone", 32768.0)):
        if not abs(num(n)) < lim:
            raise ConfigError(f"fixed point: {n} = {num(n):g} is outside the range +-{lim:g}")
    dtq = _round_away(dt * 4294967296.0)
    emax = _q16(num("e_max"))
    if emax <= 0:
        raise ConfigError("fixed point: e_max is below one Q16.16 LSB")
    umin, umax = _q16(num("u_min")), _q16(num("u_max"))
    if not umin < umax:
        raise ConfigError("fixed point: u_min and u_max coincide in Q16.16")

    def q16(n: str) -> tuple[str, str, str]:
        return (n, f"{_q16(num(n))}", f"/* Q16.16 of {num(n)!r} */")

    def q32(n: str, v: float | None = None) -> tuple[str, str, str]:
        x = num(n) if v is None else v
        q = _q32(x)
        lit = "AIA_Q32_MAX" if q == 2**63 - 1 else "AIA_Q32_MIN" if q == -(2**63) else f"INT64_C({q})"
        return (n, lit, f"/* Q32.32 of {x!r} */")

    def q16_lim(name: str, q: int) -> tuple[str, str, str]:
        lit = "AIA_Q16_MAX" if q == 2**31 - 1 else "AIA_Q16_MIN" if q == -(2**31) else str(q)
        return (name, lit, f"/* Q16.16 of {num(name)!r} */")

    return [
        ("dt", f"{dtq}u", f"/* Q0.32 of {dt!r} s */"),
        q32("kp"), q32("ki"),
        ("adapt", ENUM_NAMES["adapt"][int(cfg.adapt)], ""),
        ("reading", ENUM_NAMES["reading"][int(cfg.reading)], ""),
        q32("eta"), q16("k_n"), ("e_max", str(emax), f"/* Q16.16 of {num('e_max')!r} */"),
        ("clip_rule", ENUM_NAMES["clip_rule"][int(cfg.clip_rule)], ""),
        q16_lim("u_min", umin), q16_lim("u_max", umax),
        ("antiwindup", ENUM_NAMES["antiwindup"][int(cfg.antiwindup)], ""),
        q32("kp_min"), q32("kp_max"), q32("ki_min"), q32("ki_max"),
        q16("leakage"), q16("adapt_deadzone"), q16("u_initial"),
    ]


# ------------------------------------------------------------------ export

def _load_config(config: Any, dt: float | None) -> tuple[Any, float, str, str]:
    """(controller, dt, source text, source label) from a config object, a table or a TOML file."""
    from ._toml import dumps, loads, read_text
    from .controllers import controller_from_toml

    if isinstance(config, (str, Path)):
        p = Path(config)
        text = read_text(p)
        doc = loads(text, str(p))
        if "controller" not in doc:
            raise ConfigError("no [controller] table", str(p))
        ctrl = controller_from_toml(doc["controller"], f"{p}: [controller]")
        if dt is None:
            sim = doc.get("simulation", {})
            if isinstance(sim, Mapping) and "dt" in sim:
                dt = sim["dt"]
            else:
                raise ConfigError("no sample period: give dt (--dt) or a [simulation] dt", str(p))
        return ctrl, dt, text, p.name
    if isinstance(config, Mapping):
        ctrl = controller_from_toml(config)
    elif hasattr(config, "to_toml_table") and hasattr(config, "c_config"):
        ctrl = config
    else:
        raise ConfigError(f"cannot export {type(config).__name__}: give a controller, a [controller] table or a TOML file")
    if dt is None:
        raise ConfigError("no sample period: give dt")
    text = dumps({"simulation": {"dt": _check_dt(dt)}, "controller": ctrl.to_toml_table()})
    return ctrl, dt, text, "(configuration object)"


def _check_dt(dt: Any) -> float:
    if isinstance(dt, bool):
        raise ConfigError(f"dt must be a number, got {dt!r}")
    try:
        x = float(dt)
    except (TypeError, ValueError):
        raise ConfigError(f"dt must be a number, got {dt!r}") from None
    if not (math.isfinite(x) and x > 0):
        raise ConfigError(f"dt must be finite and > 0, got {dt!r}")
    return x


def _comment_safe(text: str) -> str:
    return text.replace("*/", "* /").replace("/*", "/ *")


def render_header(config: Any, dt: float | None = None, *, name: str = "aia_params",
                  guard: str | None = None, fixed: bool = False) -> str:
    """The header text (see :func:`export_header`); validates with the C core."""
    if not isinstance(name, str) or not _IDENT.match(name):
        raise ConfigError(f"name must be a C identifier, got {name!r}")
    ctrl, dt, text, label = _load_config(config, dt)
    dt = _check_dt(dt)
    sha = hashlib.sha256(text.encode("utf-8")).hexdigest()
    core_d = load("double")
    core_f = load("float")
    cfg_d = ctrl.c_config(dt, core_d)   # raises ConfigError when the C core rejects it
    try:
        ctrl.c_config(dt, core_f)
    except ConfigError as exc:
        raise ConfigError(f"the float build of the C core rejects it (values rounded to float): {exc}") from None
    fixed_lines = None
    if fixed:
        why = fixed_supported(ctrl)
        if why:
            raise ConfigError(f"--fixed: {why}")
        fixed_lines = fixed_config_fields(cfg_d, core_d)
    up = name.upper()
    guard = guard or f"{up}_H"
    body = config_initializer(cfg_d, core_d, style="real")
    src = "\n".join(f" *   {ln}".rstrip() for ln in _comment_safe(text).rstrip("\n").splitlines())
    kind = {"pi": "PI", "pid": "PID", "aia": "AIA (fixed eta)", "nonlinear_aia": "nonlinear AIA"}[ctrl.TYPE]
    struct = "PID" if ctrl.is_pid else "PI"
    out = f"""/*
 * {name}: controller parameters exported by `aiactl export` (aiactl {__version__}).
 * Do not edit; regenerate from the source configuration below.
 *
 * Controller: {kind}, {struct} structure; sample period dt = {dt!r} s.
 * Validated by the C core (aia_ctrl_config_validate) in the double and the
 * float build.  Every field of aia_ctrl_config is given, in struct order, as
 * an exact hexadecimal literal cast to aia_real (rounded to nearest in a
 * float build, exactly as the Python side rounds it).
 *
 * Source: {_comment_safe(label)}
 * SHA-256 of the source text: {sha}
 * ---- source configuration ----
{src}
 * ------------------------------
 */
#ifndef {guard}
#define {guard}

#include <math.h>
#include <stdint.h>

#include "aiactl/aia_controller.h"

/** Sample period the parameters were validated for, s. */
#define {up}_DT ((aia_real){_hex(dt)}) /* {dt!r} s */
/** Sample rate, Hz (rounded). */
#define {up}_RATE_HZ {int(round(1.0 / dt))}u
/** SHA-256 of the source configuration text. */
#define {up}_SHA256 "{sha}"

static const aia_ctrl_config {name} = {{
{body}
}};

/** aia_ctrl_init(c, &{name}). */
static inline aia_status {name}_init(aia_ctrl *c)
{{
    return aia_ctrl_init(c, &{name});
}}
"""
    if fixed_lines is not None:
        fx = "\n".join(f"    .{n} = {lit},{(' ' + cm) if cm else ''}" for n, lit, cm in fixed_lines)
        out += f"""
#ifdef AIACTL_AIA_FIXED_H
/* The same controller for aia_fixed.h (integer-only step), as
 * aia_fx_config_from_real(&{name}) gives it from the double values.
 * Include aiactl/aia_fixed.h before this header to get it. */
static const aia_fx_config {name}_fx = {{
{fx}
}};

/** aia_fx_init(c, &{name}_fx). */
static inline aia_status {name}_fx_init(aia_fx_ctrl *c)
{{
    return aia_fx_init(c, &{name}_fx);
}}
#endif /* AIACTL_AIA_FIXED_H */
"""
    out += f"\n#endif /* {guard} */\n"
    return out


_C_KEYWORDS = frozenset(
    "auto break case char const continue default do double else enum extern float for goto if inline int "
    "long register restrict return short signed sizeof static struct switch typedef union unsigned void "
    "volatile while _Bool _Complex _Imaginary".split())


def export_header(config: Any, dt: float | None, out_path: str | Path, *, name: str = "aia_params",
                  fixed: bool = False) -> Path:
    """Write a C header with a validated ``aia_ctrl_config`` initialiser.

    Parameters
    ----------
    config : PI | PID | AIA | NonlinearAIA, Mapping or path
        The controller: a configuration object, a ``[controller]`` table, or
        a TOML file with a ``[controller]`` table (and optionally
        ``[simulation] dt``); the file's text goes into the header comment.
    dt : float or None
        Sample period, s; None takes ``[simulation] dt`` from the file.
    out_path : path
        Header to write (atomically; folders are created).
    name : str
        C identifier of the initialiser; the macros are its upper-case form
        (``AIA_PARAMS_DT``, ``AIA_PARAMS_SHA256``).
    fixed : bool
        Also write an ``aia_fx_config`` initialiser (fixed-point core).

    Returns
    -------
    Path

    Raises
    ------
    ConfigError
        If the configuration, dt or name is invalid, or the C core rejects it.
    """
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name) or name in _C_KEYWORDS:
        raise ConfigError(f"--name {name!r} is not a usable C identifier (letters, digits, '_', "
                          "not starting with a digit, not a C keyword)")
    from ._toml import atomic_write_text

    p = Path(out_path)
    stem = re.sub(r"[^A-Za-z0-9]", "_", p.name).upper()
    guard = f"AIACTL_EXPORT_{stem}" if stem[0].isalpha() else f"AIACTL_EXPORT__{stem}"
    text = render_header(config, dt, name=name, guard=guard, fixed=fixed)
    return atomic_write_text(p, text)


# --------------------------------------------------------------------- CLI

def add_cli(subparsers: Any) -> None:
    """Add the ``export`` verb to an argparse subparsers object."""
    p = subparsers.add_parser(
        "export", help="write a C header with the controller's parameters for firmware",
        description="Write a C header with a static, validated aia_ctrl_config initialiser "
        "(and optionally an aia_fx_config for the fixed-point core) for firmware.")
    p.add_argument("--config", required=True, help="TOML with a [controller] table (e.g. written by `aiactl tune`)")
    p.add_argument("--out", default="aiactl_params.h", help="header to write (default aiactl_params.h)")
    p.add_argument("--dt", type=float, default=None, help="sample period, s (default: [simulation] dt of the file)")
    p.add_argument("--name", default="aia_params", help="C identifier of the initialiser (default aia_params)")
    p.add_argument("--fixed", action="store_true", help="also write the fixed-point (aia_fixed.h) initialiser")
    p.add_argument("--json", action="store_true", help="print JSON")


def run_cli(args: Any, *, emit: Any = print, progress: Any = None) -> int:
    """Run ``aiactl export``; returns the exit code (errors raise ConfigError)."""
    import json

    out = export_header(args.config, args.dt, args.out, name=args.name, fixed=args.fixed)
    text = out.read_text()
    sha = re.search(r'_SHA256 "([0-9a-f]{64})"', text)
    info = {"out": str(out), "name": args.name, "sha256": sha.group(1) if sha else None,
            "fixed": bool(args.fixed)}
    if getattr(args, "json", False):
        emit(json.dumps(info, indent=2))
    else:
        emit(f"wrote {out} ({args.name}, source SHA-256 {info['sha256']})")
    return 0
