"""Options shared by the verbs that run one closed loop (``simulate``, ``tune``): plant,
reference, sensor, simulation and controller flags, and their reading into objects."""

from __future__ import annotations

import argparse
import dataclasses
import tomllib
from dataclasses import replace
from typing import Any, Sequence

from .._toml import check_toml_tree
from ..controllers import CONTROLLER_TYPES, controller_from_toml, field_choices
from ..errors import ConfigError
from ..plant_io import load_plant
from ..plants import ipa_paper
from ..references import ArrayReference, Step
from ..runfile import load_run_config
from ..sensor import Sensor

__all__ = ["add_sim_options", "sim_inputs", "sim_defaults", "parse_value", "key_values"]


def parse_value(text: str, flag: str = "--set") -> Any:
    """A TOML value ('1e-3', 'inf', '"x"', 'true'), or the bare text as a string."""
    try:
        doc = tomllib.loads(f"v = {text}")
    except (tomllib.TOMLDecodeError, RecursionError):
        return text
    check_toml_tree(doc, flag)
    return doc["v"]


def key_values(items: Sequence[str] | None, flag: str) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for item in items or ():
        key, sep, val = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"{flag} expects KEY=VALUE, got {item!r}")
        out[key.strip()] = parse_value(val.strip(), f"{flag} {key.strip()}")
    return out


_CTRL_FLAGS = {"kp": float, "ki": float, "kd": float, "eta": float, "k_n": float, "e_max": float,
               "reading": str, "clip": str, "u_min": float, "u_max": float, "structure": str,
               "derivative": str, "antiwindup": str}


def _field_defaults(name: str) -> str:
    """The default of a controller field per type, as --help states it (from the dataclasses)."""
    per = {}
    for t, cls in CONTROLLER_TYPES.items():
        for f in dataclasses.fields(cls):
            if f.name == name and f.default is not dataclasses.MISSING:
                per[t] = f.default
    if not per:
        return "the type's"
    if len(set(map(repr, per.values()))) == 1:
        return f"{next(iter(per.values()))!s}" + ("" if len(per) == len(CONTROLLER_TYPES) else f" ({', '.join(per)})")
    return ", ".join(f"{t} {v!s}" for t, v in per.items())


def add_sim_options(p: argparse.ArgumentParser, *, controller: bool = True) -> None:
    g = p.add_argument_group("plant and reference")
    g.add_argument("--plant", default=None, help="preset (ipa-paper, pneumatic, pneumatic:light|heavy) "
                   "or a plant TOML file; default ipa-paper")
    g.add_argument("--step", type=float, default=None, help="step reference final value (default 100)")
    g.add_argument("--initial", type=float, default=None, help="step initial value (default 0)")
    g.add_argument("--reference-file", default=None, help="CSV with columns t,r for the reference (default: a step, see --step)")
    s = p.add_argument_group("simulation")
    s.add_argument("--t-end", type=float, default=None, help="horizon, s (default 10)")
    s.add_argument("--dt", type=float, default=None, help="control period, s (default 0.001)")
    s.add_argument("--substeps", type=int, default=None, help="plant sub-steps per control sample (default 1)")
    s.add_argument("--settle-band", type=float, default=None, help="settling band, fraction of the step (default 0.02)")
    s.add_argument("--quantum", type=float, default=None, help="sensor quantisation, e.g. 0.01 (mm) (default 0: none; the pneumatic plants: 0.01)")
    s.add_argument("--noise-std", type=float, default=None,
                   help="sensor noise standard deviation, as [sensor] noise_std (default 0)")
    s.add_argument("--seed", type=int, default=None, help="sensor noise seed (default 0)")
    s.add_argument("--delay", type=int, default=None, help="sensor delay, samples (default 0)")
    s.add_argument("--precision", choices=("double", "float"), default=None, help="C core build to run (default double)")
    if controller:
        c = p.add_argument_group("controller (flags override --config)")
        c.add_argument("--config", default=None, help="TOML with [controller] and optionally [plant], "
                       "[reference], [sensor], [simulation] (e.g. written by `aiactl tune`)")
        c.add_argument("--type", dest="ctype", choices=("pi", "pid", "aia", "nonlinear_aia"), default=None,
                       help="controller type (default pi)")
        for name, typ in _CTRL_FLAGS.items():
            c.add_argument(f"--{name.replace('_', '-')}", dest=f"c_{name}", type=typ, default=None, metavar=name.upper(),
                           help=f"controller field {name}"
                           + (f": one of {', '.join(field_choices(name))}" if field_choices(name) else "")
                           + f" (default {_field_defaults(name)})")
        c.add_argument("--set", action="append", metavar="FIELD=VALUE",
                       help="any controller field, e.g. --set leakage=0.1 (repeatable)")


def sim_inputs(args: argparse.Namespace) -> dict[str, Any]:
    """Plant, controller, reference, sensor and options from --config and flags."""

    cfg = load_run_config(args.config) if getattr(args, "config", None) else {}
    simopt = dict(cfg.get("simulation", {}))
    plant = load_plant(args.plant) if args.plant else cfg.get("plant", ipa_paper())
    ctrl = cfg.get("controller")
    flags = {k: getattr(args, f"c_{k}") for k in _CTRL_FLAGS if getattr(args, f"c_{k}", None) is not None}
    flags.update(key_values(getattr(args, "set", None), "--set"))
    ctype = getattr(args, "ctype", None)
    if ctrl is None or (ctype and ctype != ctrl.TYPE):
        base = ctrl.to_toml_table() if ctrl is not None else {}
        base.pop("type", None)
        cls = CONTROLLER_TYPES[ctype or (ctrl.TYPE if ctrl else "pi")]
        names = {f for f in cls.__dataclass_fields__}  # type: ignore[attr-defined]
        table = {"type": cls.TYPE, **{k: v for k, v in base.items() if k in names}, **flags}  # type: ignore[attr-defined]
        ctrl = controller_from_toml(table, "command-line controller")
    elif flags:
        table = {**ctrl.to_toml_table(), **flags}
        ctrl = controller_from_toml(table, "command-line controller")
    ref = cfg.get("reference")
    if args.reference_file:
        ref = ArrayReference.from_csv(args.reference_file)
    elif args.step is not None or args.initial is not None or ref is None:
        final = args.step if args.step is not None else (ref.r_final if ref is not None and ref.is_step else 100.0)
        initial = args.initial if args.initial is not None else 0.0
        ref = Step(final=final, initial=initial)
    sensor = cfg.get("sensor", Sensor())
    s_over = {k: v for k, v in (("quantum", args.quantum), ("noise_std", args.noise_std), ("seed", args.seed),
                                ("delay", args.delay)) if v is not None}
    if s_over:
        sensor = replace(sensor, **s_over)
    def pick(name: str, flag: Any, default: Any) -> Any:
        return flag if flag is not None else simopt.get(name, default)
    return {
        "plant": plant, "controller": ctrl, "reference": ref, "sensor": sensor,
        "t_end": float(pick("t_end", args.t_end, 10.0)), "dt": float(pick("dt", args.dt, 0.001)),
        "substeps": int(pick("substeps", args.substeps, getattr(plant, "default_substeps", 1))),
        "settle_band": float(pick("settle_band", args.settle_band, 0.02)),
        "precision": pick("precision", args.precision, "double"),
        "diverge_limit": simopt.get("diverge_limit"),
    }


def sim_defaults(**overrides: Any) -> argparse.Namespace:
    """The options of :func:`add_sim_options` at their defaults, with `overrides` (e.g. ``config=path``).

    Parameters
    ----------
    **overrides
        Option values by destination name.

    Returns
    -------
    argparse.Namespace

    Examples
    --------
    >>> sim_defaults(config="best.toml").config
    'best.toml'
    """
    p = argparse.ArgumentParser(add_help=False)
    add_sim_options(p)
    args = p.parse_args([])
    for k, v in overrides.items():
        setattr(args, k, v)
    return args
