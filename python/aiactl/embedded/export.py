"""Export a controller configuration as a C header for firmware.

``aiactl export --config tuned.toml --out aiactl_params.h`` writes a header
with a ``static const aia_ctrl_config`` initialiser: every field of the C
struct, in struct order, as a designated initialiser with an exact
(hexadecimal) floating literal, a comment holding the source configuration
text and its SHA-256, the sample period, and an ``<name>_init()`` helper.  The
configuration is validated by the C core (double and float builds) before
anything is written, and the file is replaced atomically.

With ``--fixed`` (controllers the fixed-point core supports: PI structure,
no back-calculation, slew or integral limit, no positioning feature) the header also holds an
``aia_fx_config`` initialiser for ``aia_fixed.h``, converted exactly as
``aia_fx_config_from_real()`` does.

Examples
--------
>>> from aiactl import PI
>>> from aiactl.embedded.export import export_header
>>> p = export_header(PI(kp=27, ki=3.5, u_min=-100, u_max=100), 0.01, "aiactl_params.h")
>>> "static const aia_ctrl_config aia_params" in p.read_text()
True
"""

from __future__ import annotations

import functools
import hashlib
import math
import os
import re
import warnings
from pathlib import Path
from typing import Any, Mapping

from .._version import __version__
from .._atomic import atomic_write_text
from .._core import Core, load
from .._schema import ctrl_fields, enum_names
from ..errors import AiactlWarning, ConfigError
from ..guards import bounds_comment, unbounded_reasons
from .._toml import dumps, loads, read_text
from ..controllers import C_FIELD, controller_from_toml

__all__ = [
    "export_header",
    "render_header",
    "c_real_literal",
    "config_fields",
    "config_initializer",
    "fixed_config_fields",
    "fixed_supported",
    "check_c_name",
]

#: Enumerated int fields of aia_ctrl_config -> value -> the C name of the value, read from the
#: C core (aia_ctrl_config_field and the enums of aia_controller.h).
ENUM_NAMES: dict[str, dict[int, str]] = {f: enum_names(t) for f, t in ctrl_fields().items() if t is not None}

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
        The value.
    style : {"real", "float", "double"}
        ``"real"``: ``(aia_real)<hex double>`` (exact in double; rounded to
        nearest in a float build, the same rounding cffi applies when the
        Python side fills a float struct); ``"float"``: a float literal
        (``f`` suffix, `v` must be a float32 value); ``"double"``: a double
        literal.  Infinities and NaN use ``INFINITY`` and ``NAN`` (math.h).

    Returns
    -------
    str
        The literal (hexadecimal, so no digit is lost).

    Examples
    --------
    >>> from aiactl.embedded.export import c_real_literal
    >>> c_real_literal(0.1)
    '(aia_real)0x1.999999999999ap-4'
    >>> c_real_literal(0.5, "float"), c_real_literal(float("inf"))
    ('0x1p-1f', 'INFINITY')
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
    """(name, C type, value) of every field of a filled ``aia_ctrl_config *``, in struct order.

    Parameters
    ----------
    cfg : cffi pointer
        A filled ``aia_ctrl_config *`` (e.g. from ``PI(...).c_config(dt, core)``).
    core : aiactl._core.Core
        The loaded C core `cfg` belongs to (its declarations give the field order and types).

    Returns
    -------
    list of tuple of (str, str, object)

    Examples
    --------
    >>> import aiactl.embedded.export as ex
    >>> from aiactl import PI
    >>> core = ex.load("double")
    >>> ex.config_fields(PI(kp=27, ki=3.5).c_config(0.001, core), core)[:3]
    [('dt', 'double', 0.001), ('kp', 'double', 27.0), ('ki', 'double', 3.5)]
    """
    ct = core.ffi.typeof("aia_ctrl_config")
    out = []
    for name, f in ct.fields:
        out.append((name, f.type.cname, getattr(cfg, name)))
    return out


def config_initializer(cfg: Any, core: Core, *, style: str = "real", indent: str = "    ") -> str:
    """Designated-initialiser lines (``.field = value,``) of an ``aia_ctrl_config``, in struct order.

    Parameters
    ----------
    cfg : cffi pointer
        A filled ``aia_ctrl_config *``.
    core : aiactl._core.Core
        The loaded C core `cfg` belongs to.
    style : {"real", "float", "double"}
        Literal style of the real fields (:func:`c_real_literal`); enumerations are written
        by their C names.
    indent : str
        Prefix of each line.

    Returns
    -------
    str
        One line per field, each real value followed by its decimal form as a comment.

    Examples
    --------
    >>> from aiactl import PI
    >>> from aiactl._core import load
    >>> from aiactl.embedded.export import config_initializer
    >>> core = load("double")
    >>> print(config_initializer(PI(kp=27, ki=3.5).c_config(0.001, core), core).splitlines()[1])
        .kp = (aia_real)0x1.bp+4, /* 27.0 */
    """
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

_Q16_EXTREMES = {2**31 - 1: "AIA_Q16_MAX", -(2**31): "AIA_Q16_MIN"}
_Q32_EXTREMES = {2**63 - 1: "AIA_Q32_MAX", -(2**63): "AIA_Q32_MIN"}


#: What the fixed-point core lacks, by the status ``aia_fx_config_from_real()`` refuses it with
#: (any other field it does not implement: ``AIA_ERR_FIXED_UNSUPPORTED``, the field named by C).
_FX_UNSUPPORTED: dict[str, str] = {
    "AIA_ERR_STRUCTURE": "the fixed-point controller is PI only (structure = 'pi', no PID)",
    "AIA_ERR_ANTIWINDUP": "the fixed-point controller has no back-calculation anti-windup",
}


def fixed_supported(config: Any) -> str | None:
    """None if the fixed-point core implements `config`, else the reason.

    The C core decides: ``aia_fx_config_from_real_check()`` (at dt = 1 ms) refuses the
    features the fixed-point controller does not have and names the field; a value it
    cannot represent is reported by :func:`fixed_config_fields` at the real dt.

    Parameters
    ----------
    config : PI | PID | AIA | NonlinearAIA
        The controller configuration.

    Returns
    -------
    str or None

    Examples
    --------
    >>> from aiactl import PI
    >>> from aiactl.embedded.export import fixed_supported
    >>> fixed_supported(PI(kp=27, ki=3.5)) is None
    True
    >>> fixed_supported(PI(kp=27, ki=3.5, slew_rate=100.0))
    'slew_rate = 100.0: the fixed-point controller does not implement slew_rate (leave it at its default)'
    """
    core = load()
    fx = core.ffi.new("aia_fx_config *")
    bad = core.ffi.new("const char **")
    st = core.lib.aia_fx_config_from_real_check(fx, config.c_config(0.001, core), bad)
    if st == core.lib.AIA_ERR_FIXED_UNSUPPORTED:
        c_name = core.ffi.string(bad[0]).decode()
        py = next((p for p, c in C_FIELD.items() if c == c_name), c_name)
        return (f"{py} = {getattr(config, py)!r}: the fixed-point controller does not implement "
                f"{py} (leave it at its default)")
    return next((why for name, why in _FX_UNSUPPORTED.items() if st == getattr(core.lib, name)), None)


def fixed_config_fields(cfg: Any, core: Core) -> list[tuple[str, str, str]]:
    """(field, C literal, comment) of the ``aia_fx_config`` that aia_fx_config_from_real() makes.

    `cfg` is a validated double ``aia_ctrl_config *``; the conversion is the C
    core's own ``aia_fx_config_from_real`` (called through cffi), so the
    header holds exactly what firmware converting at start-up would get.
    Raises ConfigError for what the fixed-point core does not implement or
    cannot represent (the C status message says which field).

    Parameters
    ----------
    cfg : cffi pointer
        A validated double ``aia_ctrl_config *``.
    core : aiactl._core.Core
        The double build of the C core.

    Returns
    -------
    list of tuple of (str, str, str)
        (field, C literal, comment) in the order of ``aia_fx_config``.

    Examples
    --------
    >>> from aiactl.embedded.export import fixed_config_fields
    >>> from aiactl import PI
    >>> from aiactl._core import load
    >>> core = load("double")
    >>> fixed_config_fields(PI(kp=27, ki=3.5).c_config(0.001, core), core)[:2]
    [('dt', '4294967u', '/* Q0.32 of 0.001 s */'), ('kp', 'INT64_C(115964116992)', '/* Q32.32 of 27.0 */')]
    """
    dt = float(cfg.dt)
    if not dt < 1.0 - 2.0**-33:  # rounds to 2^32 in Q0.32 (out of range of uint32_t)
        raise ConfigError(f"fixed point: dt must be < 1 s (Q0.32 rounds {dt!r} s up to 1 s)")
    fx = core.ffi.new("aia_fx_config *")
    st = core.lib.aia_fx_config_from_real(fx, cfg)
    if st == core.lib.AIA_ERR_POSITIONING:
        raise ConfigError("fixed point: a positioning field cannot be held in fixed point: band, band_exit and "
                          "u_dz must be below 32768 (Q16.16) and band, u_dz > 0 at least 2^-17; r_rate below 2^31 "
                          "(Q32.32) with r_rate dt of at least 2^-33 per sample; r_min, r_max, cap_zone, cap_u and u_ff "
                          "within Q16.16, band_retry at least one sample, and a kp_far schedule over less than "
                          "32768 output units")
    if st != 0:
        raise ConfigError(f"fixed point: the C core refuses the conversion: {core.message(st)}")
    st = core.lib.aia_fx_config_validate(fx)
    if st != 0:
        raise ConfigError(f"fixed point: the converted configuration is invalid: {core.message(st)}")
    out = []
    for name, f in core.ffi.typeof("aia_fx_config").fields:
        q = int(getattr(fx, name))
        ctype = f.type.cname
        if name == "band_retry_n":  # a count of samples
            out.append((name, f"{q}u", f"/* floor({float(cfg.band_retry)!r} s / dt) samples */"))
            continue
        if name == "kp_slope":  # the schedule of kp_far as a slope per output unit
            slope = (float(cfg.kp_far) - 1.0) / (float(cfg.r_max) - float(cfg.r_min)) if q else 0.0
            out.append((name, f"INT64_C({q})", f"/* Q32.32 of (kp_far - 1) / (r_max - r_min) = {slope!r} */"))
            continue
        real = float(getattr(cfg, name))
        if ctype == "uint32_t":  # dt, Q0.32
            out.append((name, f"{q}u", f"/* Q0.32 of {real!r} s */"))
        elif ctype == "int64_t" and q == 0 and not math.isfinite(real):  # r_rate = inf: 0 is "none"
            out.append((name, "0", f"/* {real!r}: none (0 = off in fixed point) */"))
        elif ctype == "int64_t":
            out.append((name, _Q32_EXTREMES.get(q, f"INT64_C({q})"), f"/* Q32.32 of {real!r} */"))
        elif ctype == "int32_t":
            out.append((name, _Q16_EXTREMES.get(q, str(q)), f"/* Q16.16 of {real!r} */"))
        else:  # an enumeration
            out.append((name, ENUM_NAMES.get(name, {}).get(q, str(q)), ""))
    return out


# ------------------------------------------------------------------ export

def _load_config(config: Any, dt: float | None) -> tuple[Any, float, str, str]:
    """(controller, dt, source text, source label) from a config object, a table or a TOML file."""

    if isinstance(config, (str, Path)):
        p = Path(config)
        text = read_text(p)
        doc = loads(text, str(p))
        if "controller" not in doc:
            raise ConfigError("no [controller] table", str(p))
        ctrl = controller_from_toml(doc["controller"], f"{p}: [controller]")
        sim = doc.get("simulation", {})
        file_dt = sim.get("dt") if isinstance(sim, Mapping) else None
        if dt is None:
            if file_dt is None:
                raise ConfigError("no sample period: give dt (--dt) or a [simulation] dt", str(p))
            dt = file_dt
        elif isinstance(file_dt, (int, float)) and not isinstance(file_dt, bool) and float(dt) != float(file_dt):
            warnings.warn(f"{p}: exporting at dt = {float(dt):g} s, but the file's [simulation] dt is "
                          f"{float(file_dt):g} s: gains tuned (or simulated) at one sample period are not the same "
                          "controller at another; re-tune or re-simulate at the firmware's period",
                          AiactlWarning, stacklevel=3)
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
    """Text that is inert inside a C block comment, in printable ASCII.

    ``*/`` and ``/*`` are broken up, ``??`` (which starts a trigraph such as
    ``??/``) becomes ``? ?``, and every character outside printable ASCII
    is written as ``<U+hhhh>`` (tabs become spaces, CR LF a newline).
    """
    out = []
    for ch in text.replace("\r\n", "\n").replace("\t", "    "):
        o = ord(ch)
        out.append(ch if ch == "\n" or 0x20 <= o < 0x7F else f"<U+{o:04X}>")
    t = "".join(out)
    while "??" in t:
        t = t.replace("??", "? ?")
    return t.replace("*/", "* /").replace("/*", "/ *")


# ------------------------------------------------------------- C names

_C_KEYWORDS = frozenset(
    # C99, C11 and C23 keywords (and C++ ones a firmware build may meet)
    "auto break case char const continue default do double else enum extern float for goto if inline int "
    "long register restrict return short signed sizeof static struct switch typedef union unsigned void "
    "volatile while _Bool _Complex _Imaginary _Alignas _Alignof _Atomic _Generic _Noreturn _Static_assert "
    "_Thread_local _BitInt _Decimal32 _Decimal64 _Decimal128 alignas alignof bool constexpr false nullptr "
    "static_assert thread_local true typeof typeof_unqual class namespace template this new delete operator "
    "private protected public virtual friend mutable explicit try catch throw".split())

_MATH = ("acos asin atan atan2 cos sin tan acosh asinh atanh cosh sinh tanh exp exp2 expm1 frexp ilogb ldexp "
         "log log10 log1p log2 logb modf scalbn scalbln cbrt fabs hypot pow sqrt erf erfc lgamma tgamma ceil "
         "floor nearbyint rint lrint llrint round lround llround trunc fmod remainder remquo copysign nan "
         "nextafter nexttoward fdim fmax fmin fma").split()
_STD_NAMES = frozenset(
    [f + sfx for f in _MATH for sfx in ("", "f", "l")]
    + "NAN INFINITY HUGE_VAL HUGE_VALF HUGE_VALL FP_NAN FP_INFINITE FP_ZERO FP_NORMAL FP_SUBNORMAL FP_FAST_FMA "
      "FP_ILOGB0 FP_ILOGBNAN MATH_ERRNO MATH_ERREXCEPT math_errhandling fpclassify isfinite isinf isnan isnormal "
      "signbit isgreater isgreaterequal isless islessequal islessgreater isunordered float_t double_t M_PI M_E "
      "NULL offsetof size_t ptrdiff_t wchar_t max_align_t errno assert main "
      "INTMAX_C UINTMAX_C INTMAX_MAX INTMAX_MIN UINTMAX_MAX INTPTR_MAX INTPTR_MIN UINTPTR_MAX PTRDIFF_MAX "
      "PTRDIFF_MIN SIZE_MAX SIG_ATOMIC_MAX SIG_ATOMIC_MIN WCHAR_MAX WCHAR_MIN WINT_MAX WINT_MIN".split()
    + [f"{p}int{n}_t" for p in ("", "u") for n in (8, 16, 32, 64)]
    + [f"{p}int_{k}{n}_t" for p in ("", "u") for k in ("least", "fast") for n in (8, 16, 32, 64)]
    + ["intmax_t", "uintmax_t", "intptr_t", "uintptr_t"]
    + [f"{p}INT{n}_{m}" for p in ("", "U") for n in (8, 16, 32, 64) for m in ("MAX", "MIN", "C")]
    + [f"{p}INT_{k}{n}_{m}" for p in ("", "U") for k in ("LEAST", "FAST") for n in (8, 16, 32, 64)
       for m in ("MAX", "MIN")])


@functools.cache
def _api_names() -> frozenset[str]:
    """Every name the aiactl C API declares: functions, types, enumerators and header macros."""
    names: set[str] = set()
    for prec in ("double", "float"):
        core = load(prec)
        typedefs, structs, unions = core.ffi.list_types()
        names.update(typedefs, structs, unions, dir(core.lib))
    here = Path(__file__).resolve().parent
    for inc in (here / "include" / "aiactl", here.parents[1] / "core" / "include" / "aiactl"):
        for h in sorted(inc.glob("*.h")) if inc.is_dir() else ():
            names.update(re.findall(r"^\s*#\s*define\s+([A-Za-z_]\w*)", h.read_text(), re.M))
    return frozenset(names)


def check_c_name(name: Any) -> str:
    """`name` if it can name the exported initialiser, else a ConfigError saying why.

    Refused: what is not a C identifier or is longer than 63 characters; C
    keywords; reserved identifiers (a leading underscore; names ending in
    ``_t``, reserved by POSIX); ``main``; names of the standard headers the
    header includes (``math.h``, ``stdint.h``, ``stddef.h``: ``NAN``,
    ``INFINITY``, ``uint32_t``, ``sqrt`` ...); and names of the aiactl API
    (``aia_ctrl_init``, ``aia_real``, ``AIA_OK`` ...) -- for the name itself
    and for every name derived from it (``<name>_init``, ``<name>_fx``,
    ``<name>_fx_init``, ``<NAME>_DT``, ``<NAME>_RATE_HZ``, ``<NAME>_SHA256``).

    Parameters
    ----------
    name : str
        The proposed name (``aiactl export --name``).

    Returns
    -------
    str
        `name`, unchanged.

    Raises
    ------
    aiactl.ConfigError
        Saying why the name cannot be used.

    Examples
    --------
    >>> from aiactl.embedded.export import check_c_name
    >>> check_c_name("ipa_params")
    'ipa_params'
    >>> check_c_name("main")
    Traceback (most recent call last):
    ...
    aiactl.errors.ConfigError: --name 'main' is not a usable C identifier: 'main' is a name of the C standard library; choose another name, e.g. ipa_params
    """
    if not isinstance(name, str) or not _IDENT.match(name):
        raise ConfigError(f"--name {name!r} is not a C identifier (letters, digits and '_', not starting "
                          "with a digit)")
    if len(name) > 63:
        raise ConfigError(f"--name is not a usable C identifier: {len(name)} characters long; C guarantees "
                          "63 significant characters")
    if name.startswith("_"):
        raise ConfigError(f"--name {name!r} is not a usable C identifier: a leading '_' is reserved for the C "
                          "implementation")
    if name.endswith("_t"):
        raise ConfigError(f"--name {name!r} is not a usable C identifier: names ending in '_t' are reserved "
                          "(POSIX types)")
    up = name.upper()
    derived = [name, f"{name}_init", f"{name}_fx", f"{name}_fx_init", f"{up}_DT", f"{up}_RATE_HZ", f"{up}_SHA256"]
    for n in derived:
        why = ("a C keyword" if n in _C_KEYWORDS else "a name of the C standard library" if n in _STD_NAMES
               else "a name of the aiactl C API" if n in _api_names() else None)
        if why:
            what = "" if n == name else f" (the header would define {n})"
            raise ConfigError(f"--name {name!r} is not a usable C identifier{what}: {n!r} is {why}; choose "
                              "another name, e.g. ipa_params")
    return name


def render_header(config: Any, dt: float | None = None, *, name: str = "aia_params",
                  guard: str | None = None, fixed: bool = False, allow_unbounded: bool = False) -> str:
    """The header text :func:`export_header` writes; validates with the C core (double and float builds).

    Parameters
    ----------
    config : PI | PID | AIA | NonlinearAIA, Mapping or path
        The controller (as for :func:`export_header`).
    dt : float or None
        Sample period, s; None takes ``[simulation] dt`` from the file.
    name : str
        C identifier of the initialiser (:func:`check_c_name`).
    guard : str or None
        Include-guard macro; default ``<NAME>_H``.
    fixed : bool
        Also write the ``aia_fx_config`` initialiser.
    allow_unbounded : bool
        Export an unbounded controller anyway (see :func:`export_header`); default False.

    Returns
    -------
    str

    Raises
    ------
    aiactl.ConfigError
        If the configuration, dt or name is invalid, or the C core rejects it.

    Examples
    --------
    >>> from aiactl import PI
    >>> from aiactl.embedded.export import render_header
    >>> text = render_header(PI(kp=27, ki=3.5, u_min=-100, u_max=100), 0.001, name="ipa_params")
    >>> [ln for ln in text.splitlines() if ln.startswith("#define IPA_PARAMS_RATE_HZ")]
    ['#define IPA_PARAMS_RATE_HZ 1000u']
    """
    check_c_name(name)
    ctrl, dt, text, label = _load_config(config, dt)
    dt = _check_dt(dt)
    rate = round(1.0 / dt)
    if not 1 <= rate <= 2**32 - 1:
        raise ConfigError(f"dt = {dt!r} s gives a sample rate of {1.0 / dt:.6g} Hz, which the header's "
                          f"integer RATE_HZ (1 .. 2^32 - 1 Hz) cannot hold; give dt in seconds between "
                          f"{1 / (2**32 - 0.5):.3g} and 2 s")
    unbounded = unbounded_reasons(ctrl)
    if unbounded and not allow_unbounded:
        raise ConfigError("refusing to export an unbounded controller: " + "; ".join(unbounded) +
                          " (set the bounds, or pass --allow-unbounded)")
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
    src = "\n".join(f" *   {ln}".rstrip() for ln in _comment_safe(text).rstrip("\n").split("\n"))
    kind = {"pi": "PI", "pid": "PID", "aia": "AIA (fixed eta)", "nonlinear_aia": "nonlinear AIA"}[ctrl.TYPE]
    struct = "PID" if ctrl.is_pid else "PI"
    out = f"""/*
 * {name}: controller parameters exported by `aiactl export` (aiactl {__version__}).
 * Do not edit; regenerate from the source configuration below.
 *
 * Controller: {kind}, {struct} structure; sample period dt = {dt!r} s.
 * {_comment_safe(bounds_comment(ctrl))}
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
#define {up}_RATE_HZ {rate}u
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


def export_header(config: Any, dt: float | None, out_path: str | Path, *, name: str = "aia_params",
                  fixed: bool = False, allow_unbounded: bool = False) -> Path:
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
        Header to write (atomically).  Its folder must exist; a symbolic
        link is written through (the file it points to is replaced, the link
        kept), so a firmware tree linking to the header sees the new one.
    name : str
        C identifier of the initialiser; the macros are its upper-case form
        (``AIA_PARAMS_DT``, ``AIA_PARAMS_SHA256``).
    fixed : bool
        Also write an ``aia_fx_config`` initialiser (fixed-point core).
    allow_unbounded : bool
        Default False: refuse an adaptive controller without finite gain bounds (both
        ``kp_min``/``kp_max`` and ``ki_min``/``ki_max``) and any controller without output
        limits, as ``aiactl export`` does unless ``--allow-unbounded``. True exports it anyway;
        the header comment states the bounds either way.

    Warns
    -----
    AiactlWarning
        When `dt` differs from the ``[simulation] dt`` of the file: gains tuned at one period
        are not the same controller at another.

    Returns
    -------
    Path

    Raises
    ------
    ConfigError
        If the configuration, dt or name is invalid, or the C core rejects it.

    Examples
    --------
    >>> from aiactl import PI
    >>> from aiactl.embedded.export import export_header
    >>> export_header(PI(kp=27, ki=3.5, u_min=-100, u_max=100), 0.001, "ipa_params.h", name="ipa_params")
    PosixPath('ipa_params.h')
    """
    check_c_name(name)
    p = _header_path(out_path)
    stem = re.sub(r"[^A-Za-z0-9]", "_", p.name).upper()
    guard = f"AIACTL_EXPORT_{stem}"
    text = render_header(config, dt, name=name, guard=guard, fixed=fixed, allow_unbounded=allow_unbounded)
    return atomic_write_text(p, text, parents=False)


def _header_path(out_path: Any) -> Path:
    """The header file to write: a file name whose folder exists (a symbolic link is written through)."""
    if out_path is None or str(out_path) == "":
        raise ConfigError("--out is empty; give the header file to write, e.g. aiactl_params.h")
    p = Path(out_path)
    if str(out_path).endswith(("/", "\\")) or p.name in ("", ".", "..") or p.is_dir():
        raise ConfigError("is a folder; give the header file to write, e.g. DIR/aiactl_params.h", str(out_path))
    real = Path(os.path.realpath(p))
    if real.is_dir():
        raise ConfigError(f"is a link to the folder {real}; give a header file to write", str(out_path))
    if not real.parent.is_dir():
        raise ConfigError(f"the folder {real.parent} does not exist; create it first (aiactl does not create "
                          "folders for a header)", str(out_path))
    return p


# --------------------------------------------------------------------- CLI
