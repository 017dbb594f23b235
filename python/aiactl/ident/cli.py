"""``aiactl identify``: transfer-function identification from a CSV or one of our plants."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..errors import ConfigError
from . import (DataError, IOData, compare_orders, fit_tf, load_csv, make_data, multistep_signal, plot_fit,
               plot_residuals, prbs_signal, residual_analysis, step_signal)

__all__ = ["add_cli", "run_cli", "plant_data"]


def add_cli(sub: Any) -> None:
    """Register the ``identify`` verb."""
    p = sub.add_parser(
        "identify", help="identify a transfer function from data (CSV or a plant of ours)",
        description="Fit a continuous-time transfer function by output-error minimisation (SRIVC/ARX "
        "start, least-squares refinement) from a CSV (columns t,u,y) or from a plant of ours driven by a "
        "test signal; print the model, its fit on estimation and validation data and an order "
        "comparison; write model.toml (a plant every verb accepts), fit.png and residuals.png to --out.")
    p.add_argument("csv", nargs="?", default=None, help="CSV with a header; columns --time-col, --input-col, --output-col")
    p.add_argument("--time-col", default="t", help="time column of the CSV (default t)")
    p.add_argument("--input-col", default="u", help="input (command) column (default u)")
    p.add_argument("--output-col", default="y", help="output (position) column (default y)")
    g = p.add_argument_group("data from a plant instead of a CSV")
    g.add_argument("--plant", default=None, help="ipa-paper, pneumatic[:light|heavy] or a plant TOML")
    g.add_argument("--signal", choices=("step", "multistep", "prbs"), default="step",
                   help="test signal (default step, as the paper)")
    g.add_argument("--amplitude", type=float, default=None,
                   help="signal amplitude in command units (default 1 for linear plants, 30 %% duty for pneumatic)")
    g.add_argument("--samples", type=int, default=2000, help="number of samples (default 2000, as the paper)")
    g.add_argument("--dt", type=float, default=0.01, help="sample time, s (default 0.01, as the paper)")
    g.add_argument("--noise", type=float, default=0.0, help="output noise standard deviation")
    g.add_argument("--seed", type=int, default=0, help="seed of the noise and the PRBS")
    g.add_argument("--quantum", type=float, default=None, help="output quantisation (default 0.01 mm for pneumatic)")
    m = p.add_argument_group("model")
    m.add_argument("--model", choices=("tf", "arx", "oe"), default="tf",
                   help="tf: continuous transfer function (default); arx / oe: discrete ARX or OE "
                   "models with --na/--nb/--nk (printed; the plant TOML needs a tf)")
    m.add_argument("--na", type=int, default=3, help="arx: A order; oe: F order (default 3)")
    m.add_argument("--nb", type=int, default=3, help="B order (default 3)")
    m.add_argument("--nk", type=int, default=1, help="input delay in samples (default 1)")
    m.add_argument("--poles", type=int, default=3, help="number of poles (default 3)")
    m.add_argument("--zeros", type=int, default=2, help="number of zeros (default 2)")
    m.add_argument("--n-est", type=int, default=None, help="estimation samples (default 1200 of 2000, else 60 %%)")
    m.add_argument("--delay", default="0", help="input delay in s, or 'estimate'")
    m.add_argument("--initial-condition", choices=("zero", "estimate"), default="zero",
                   help="initial state of the model: zero (at rest, default) or estimated")
    m.add_argument("--orders", default="1:0,2:1,3:2,4:3,5:4",
                   help="orders to compare, as poles:zeros pairs (default 1:0,2:1,3:2,4:3,5:4); '' = none")
    p.add_argument("--out", default=None, help="output folder")
    p.add_argument("--json", action="store_true", help="print JSON")


def plant_data(plant: Any, signal: str, n: int, dt: float, amplitude: float, *, noise: float = 0.0,
               seed: int = 0, quantum: float = 0.0) -> IOData:
    """Open-loop data from a plant of ours driven by a test signal (exact ZOH, C core for the physics plant)."""
    if n < 10:
        raise ConfigError(f"--samples must be >= 10, got {n}")
    if not (math.isfinite(dt) and dt > 0):
        raise ConfigError(f"--dt must be > 0, got {dt}")
    if signal == "step":
        u = step_signal(n, dt, amplitude)
    elif signal == "multistep":
        levels = amplitude * np.array([1.0, 0.5, 1.5, 0.25, 1.0])
        times = np.linspace(0.0, n * dt, len(levels), endpoint=False)
        u = multistep_signal(n, dt, levels, times)
    else:
        u = prbs_signal(n, dt, amplitude, order=7, clock_period=max(1, int(round(0.5 / dt))), seed=seed,
                        levels="unipolar")

    def run(u_arr: np.ndarray) -> np.ndarray:
        return open_loop(plant, u_arr, dt, quantum)

    data = make_data(run, u, dt, noise_std=noise, seed=seed)
    return IOData(data.t, data.u, data.y, "t", "u", "y", source=f"{getattr(plant, 'name', 'plant')} {signal}")


def open_loop(plant: Any, u: np.ndarray, dt: float, quantum: float = 0.0) -> np.ndarray:
    """Output samples y_k of a plant of ours for input samples u_k held over [t_k, t_k+dt)."""
    from .._core import load
    from ..simulate import _plant_struct
    core = load("double")
    p, _ = _plant_struct(core, plant, dt, 1, 0.0)
    y = np.empty(u.size)
    out = core.ffi.new("double *")
    lib = core.lib
    held = 0.0
    for k in range(u.size):
        lib.aia_plant_output(p, held, out)
        y[k] = out[0]
        lib.aia_plant_advance(p, float(u[k]), dt)
        held = float(u[k])
    if quantum > 0:
        y = quantum * np.round(y / quantum)
    return y


def _discrete(args: argparse.Namespace, data: IOData, emit: Callable[[str], None]) -> int:
    """Fit and print a discrete ARX or OE model."""
    from . import fit_arx, fit_oe
    if args.na < 1 or args.nb < 1 or args.nk < 0:
        raise ConfigError(f"need --na >= 1, --nb >= 1, --nk >= 0, got {args.na}, {args.nb}, {args.nk}")
    if args.model == "arx":
        model = fit_arx(data, args.na, args.nb, args.nk, n_est=args.n_est)
    else:
        model = fit_oe(data, args.nb, args.na, args.nk, n_est=args.n_est)
    payload = {"model": args.model, "a": [float(v) for v in model.a], "b": [float(v) for v in model.b],
               "nk": model.nk, "dt": model.dt, "fit_est": float(model.fit_est),
               "fit_val": None if math.isnan(model.fit_val) else float(model.fit_val),
               "warnings": list(model.warnings)}
    if args.out:
        from .._toml import atomic_write_text
        atomic_write_text(Path(args.out) / "identify.json", json.dumps(payload, indent=2) + "\n")
    if args.json:
        emit(json.dumps(payload, indent=2))
        return 0
    name = "A(q) y = B(q) q^-nk u" if args.model == "arx" else "y = B(q)/F(q) q^-nk u"
    emit(f"{args.model.upper()} model {name}, dt = {model.dt:g} s, nk = {model.nk}")
    emit(f"  {'A' if args.model == 'arx' else 'F'} = {[round(float(v), 8) for v in model.a]}")
    emit(f"  B = {[round(float(v), 8) for v in model.b]}")
    fv = "n/a" if math.isnan(model.fit_val) else f"{model.fit_val:.2f} %"
    emit(f"fit: estimation {model.fit_est:.2f} %, validation {fv}")
    for w in model.warnings:
        emit(f"warning: {w}")
    return 0


def _orders(text: str) -> list[tuple[int, int]]:
    out = []
    for item in filter(None, (s.strip() for s in text.split(","))):
        a, sep, b = item.partition(":")
        try:
            out.append((int(a), int(b)))
        except ValueError:
            raise ConfigError(f"--orders expects poles:zeros pairs like 3:2, got {item!r}") from None
        if out[-1][0] < 1 or not 0 <= out[-1][1] <= out[-1][0]:
            raise ConfigError(f"--orders: need poles >= 1 and 0 <= zeros <= poles, got {item!r}")
    return out


def run_cli(args: argparse.Namespace, *, emit: Callable[[str], None], progress: Any) -> int:
    """Handler of ``aiactl identify``."""
    from .._toml import atomic_write_text
    from ..plants import load_plant

    if (args.csv is None) == (args.plant is None):
        raise ConfigError("give either a CSV file or --plant (with --signal) to make data")
    if args.poles < 1 or not 0 <= args.zeros <= args.poles:
        raise ConfigError(f"need --poles >= 1 and 0 <= --zeros <= --poles, got {args.poles} poles, {args.zeros} zeros")
    delay: Any = args.delay
    if delay != "estimate":
        try:
            delay = float(delay)
        except ValueError:
            raise ConfigError(f"--delay must be seconds or 'estimate', got {args.delay!r}") from None
        if not (math.isfinite(delay) and delay >= 0):
            raise ConfigError(f"--delay must be >= 0 s (or 'estimate'), got {args.delay!r}")
    try:
        if args.csv is not None:
            data = load_csv(args.csv, args.time_col, args.input_col, args.output_col)
        else:
            plant = load_plant(args.plant)
            pneu = hasattr(plant, "params")
            amp = args.amplitude if args.amplitude is not None else (30.0 if pneu else 1.0)
            quantum = args.quantum if args.quantum is not None else (0.01 if pneu else 0.0)
            data = plant_data(plant, args.signal, args.samples, args.dt, amp, noise=args.noise,
                              seed=args.seed, quantum=quantum)
        if args.model != "tf":
            return _discrete(args, data, emit)
        orders = _orders(args.orders)
        bar = progress(1 + len(orders), "identify")
        model = fit_tf(data, args.poles, args.zeros, n_est=args.n_est, delay=delay,
                       initial_condition=args.initial_condition)
        bar.update(1)
        sel = None
        if orders:
            sel = compare_orders(data, orders, n_est=args.n_est, initial_condition=args.initial_condition)
            bar.update(len(orders))
        bar.close()
        res = residual_analysis(model, data)
    except DataError as exc:
        raise ConfigError(str(exc)) from None
    payload = {
        "source": data.source, "samples": len(data), "dt": data.dt,
        "n_poles": model.n_poles, "n_zeros": model.n_zeros,
        "num": [float(v) for v in model.num], "den": [float(v) for v in model.den],
        "poles": [str(complex(p)) for p in model.poles], "zeros": [str(complex(z)) for z in model.zeros],
        "dc_gain": float(model.dc_gain), "stable": bool(model.stable), "delay": float(model.delay),
        "fit_est": float(model.fit_est), "fit_val": None if math.isnan(model.fit_val) else float(model.fit_val),
        "n_est": model.n_est, "n_val": model.n_val, "method": model.method, "warnings": list(model.warnings),
        "residuals_white": bool(res.passed) if hasattr(res, "passed") else None,
        "orders": None if sel is None else [
            {"n_poles": r.n_poles, "n_zeros": r.n_zeros, "fit_est": r.fit_est,
             "fit_val": None if math.isnan(r.fit_val) else r.fit_val, "aic": r.aic, "bic": r.bic,
             "stable": r.stable} for r in sel.rows],
        "recommended": None if sel is None else list(sel.recommended),
    }
    if args.out:
        out = Path(args.out)
        atomic_write_text(out / "model.toml", model.to_toml())
        plot_fit(model, data, out / "fit.png")
        plot_residuals(model, data, out / "residuals.png", analysis=res)
        atomic_write_text(out / "identify.json", json.dumps(payload, indent=2) + "\n")
    if args.json:
        emit(json.dumps(payload, indent=2))
        return 0
    emit(f"data: {data.source}, {len(data)} samples at dt = {data.dt:g} s "
         f"({model.n_est} estimation / {model.n_val} validation)")
    emit(f"G(s) = {_poly(model.num)} / {_poly(model.den)}" + (f" * exp(-{model.delay:g} s)" if model.delay else ""))
    emit(f"poles: {', '.join(_c(p) for p in model.poles)}; zeros: {', '.join(_c(z) for z in model.zeros) or 'none'}; "
         f"DC gain {model.dc_gain:.6g}; {'stable' if model.stable else 'NOT STABLE'}")
    fv = "n/a" if math.isnan(model.fit_val) else f"{model.fit_val:.2f} %"
    emit(f"fit: estimation {model.fit_est:.2f} %, validation {fv} (100 (1 - |y - yhat| / |y - mean y|))")
    emit(f"residuals: {'white' if payload['residuals_white'] else 'NOT white'} at 99 % (see residuals.png)")
    for w in model.warnings:
        emit(f"warning: {w}")
    if sel is not None:
        emit("order comparison:")
        emit(sel.table())
    if args.out:
        emit(f"wrote {args.out}/model.toml (use: --plant {args.out}/model.toml), fit.png, residuals.png, identify.json")
    return 0


def _c(z: complex) -> str:
    z = complex(z)
    return f"{z.real:.4g}" if abs(z.imag) < 1e-12 else f"{z.real:.4g}{z.imag:+.4g}j"


def _poly(c: Any) -> str:
    n = len(c) - 1
    terms = []
    for i, v in enumerate(c):
        p = n - i
        terms.append(f"{float(v):.6g}" + ("" if p == 0 else (" s" if p == 1 else f" s^{p}")))
    return "(" + " + ".join(terms).replace("+ -", "- ") + ")"
