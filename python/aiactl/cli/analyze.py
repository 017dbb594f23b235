"""``aiactl analyze``: margins and loop shapes of a run file's loop with the gains frozen."""

from __future__ import annotations

import argparse
from typing import Any, Callable

from .._atomic import maybe_output_folder
from .._json import dumps
from .._version import __version__
from ..errors import ConfigError
from ..plant_io import load_plant
from ..plants import ipa_paper
from ..rules import with_gains
from ..runfile import load_run_config
from .paths import folder_text

__all__ = ["add_cli", "run_cli"]


def add_cli(sub: Any) -> None:
    """Register the ``analyze`` verb."""
    p = sub.add_parser(
        "analyze", help="gain/phase/delay margins, Ms, Mt, bandwidth of a loop (gains frozen)",
        description="Frequency-domain analysis of the loop of CONFIG (a run file with [controller] and "
        "[plant], as `aiactl tune` writes) with the controller's gains frozen: gain and phase margins with "
        "their frequencies, delay margin, peak sensitivities Ms and Mt, closed-loop bandwidth (python-control). "
        "With --out: bode.png, nyquist.png, sensitivity.png and margins.json.")
    p.add_argument("config", metavar="CONFIG", help="run TOML with [controller] and optionally [plant]")
    p.add_argument("--plant", default=None, help="linear plant TOML or preset overriding CONFIG's [plant] "
                   "(default: CONFIG's, else ipa-paper)")
    p.add_argument("--sampled", action="store_true",
                   help="analyse the sampled loop at CONFIG's dt as the C core runs it (default: continuous time)")
    p.add_argument("--dt", type=float, default=None, help="sample period of --sampled, s (default: CONFIG's dt)")
    p.add_argument("--t-freeze", default=None, metavar="T|initial|final",
                   help="where an adaptive law's gains are frozen: a time of a step run (s), 'initial' "
                   "(the configured gains) or 'final' (default: initial)")
    p.add_argument("--out", default=None, help="output folder (default: none, print only)")
    p.add_argument("--json", action="store_true", help="print JSON instead of the table")


def _t_freeze(text: str | None) -> Any:
    if text is None or text in ("initial", "final"):
        return text
    try:
        return float(text)
    except ValueError:
        raise ConfigError(f"--t-freeze must be a time in s, 'initial' or 'final', got {text!r}") from None


def run_cli(args: argparse.Namespace, *, emit: Callable[[str], None], progress: Any) -> int:
    """Run ``aiactl analyze``; returns the exit code."""
    from .. import analysis
    cfg = load_run_config(args.config)
    if "controller" not in cfg:
        raise ConfigError("no [controller] table", args.config)
    plant = load_plant(args.plant) if args.plant else cfg.get("plant", ipa_paper())
    ctrl = cfg["controller"]
    dt = None
    if args.sampled or args.dt is not None:
        dt = args.dt if args.dt is not None else float(cfg.get("simulation", {}).get("dt", 0.001))
    tf = _t_freeze(args.t_freeze)
    ref = cfg.get("reference")
    # the frozen gains of an adaptive law come from CONFIG's step (from 0 to its final value)
    kp, ki, kd = analysis.frozen_gains(plant, ctrl, dt=dt, t_freeze=tf,
                                       reference=float(getattr(ref, "r_final", 100.0)) if ref is not None else 100.0)
    frozen = with_gains(ctrl, kp, ki, kd) if hasattr(ctrl, "structure") else ctrl
    m = analysis.margins(plant, frozen, dt=dt)
    payload = {"version": __version__, "plant": getattr(plant, "name", type(plant).__name__),
               "delay": float(getattr(plant, "delay", 0.0)), "controller": ctrl.TYPE,
               "gains": {"kp": kp, "ki": ki, "kd": kd}, "dt": dt, "t_freeze": tf,
               "margins": {k: (None if v != v else v) for k, v in m.as_dict().items()}}
    files = ["margins.json", "bode.png", "nyquist.png", "sensitivity.png"]
    with maybe_output_folder(args.out) as dest:
        if dest is not None:
            (dest.path / "margins.json").write_text(dumps(payload, "text"), encoding="utf-8")
            analysis.plot_bode(plant, frozen, dest.path / "bode.png", dt=dt)
            analysis.plot_nyquist(plant, frozen, dest.path / "nyquist.png", dt=dt)
            analysis.plot_sensitivity(plant, frozen, dest.path / "sensitivity.png", dt=dt)
    if args.json:
        emit(dumps(payload, "text", newline=False))
        return 0
    where = "continuous time" if dt is None else f"sampled at dt = {dt:g} s"
    emit(f"plant: {payload['plant']}" + (f" (delay {payload['delay']:g} s)" if payload["delay"] else "")
         + f"  controller: {ctrl.TYPE}  gains frozen: Kp = {kp:.6g}, Ki = {ki:.6g}, Kd = {kd:.6g}  ({where})")
    emit(analysis.margins_table(m))
    if args.out:
        emit(f"wrote {folder_text(args.out)}" + ", ".join(files))
    return 0
