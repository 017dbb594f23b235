"""The work of ``aiactl identify`` (:mod:`aiactl.cli.identify`): fit, diagnose, print and write."""

from __future__ import annotations

import argparse
import json
import math
import warnings

import numpy as np
from dataclasses import replace
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..errors import ConfigError
from .paths import folder_text
from ..ident._closedloop import fit_closed_loop
from ..ident._ctfit import fit_tf
from ..ident._diagnostics import RESPONSE_REL_LIMIT
from ..ident._data import DataError, IOData, load_csv
from ..ident._models import DiscreteModel, TFModel, fit_arx, fit_val_reason
from ..ident._oefit import fit_oe
from ..ident._plot import plot_fit, plot_residuals, plot_response
from ..ident.opendata import plant_data
from ..ident._validate import DEFAULT_ORDERS, OrderSelection, compare_orders, residual_analysis
from .._atomic import maybe_output_folder
from ..plant_io import load_plant
from .._toml import atomic_write_text
from .._provenance import run_info, versions

__all__ = ["run_cli"]


def _num(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _fit_val_text(fit_val: float, reason: str) -> str:
    return f"{fit_val:.2f} %" if math.isfinite(fit_val) else f"n/a ({reason or 'undefined'})"


def _discrete(args: argparse.Namespace, data: IOData) -> tuple[dict[str, Any], list[str], DiscreteModel]:
    """Fit a discrete ARX or OE model; the JSON payload and the text lines."""
    if args.na < 1 or args.nb < 1 or args.nk < 0:
        raise ConfigError(f"need --na >= 1, --nb >= 1, --nk >= 0, got {args.na}, {args.nb}, {args.nk}")
    if args.model == "arx":
        model = fit_arx(data, args.na, args.nb, args.nk, n_est=args.n_est)
    else:
        model = fit_oe(data, args.nb, args.na, args.nk, n_est=args.n_est)
    reason = fit_val_reason(data.y, model.simulate(data.u), model.n_est)
    payload: dict[str, Any] = {
        "model": args.model, "a": [float(v) for v in model.a], "b": [float(v) for v in model.b],
        "nk": model.nk, "dt": model.dt, "fit_est": _num(model.fit_est), "fit_val": _num(model.fit_val),
        "fit_val_reason": reason, "cost": _num(model.cost), "stable": model.stable,
        "search": None if model.search is None else model.search.to_dict(), "warnings": list(model.warnings)}
    name = "A(q) y = B(q) q^-nk u" if args.model == "arx" else "y = B(q)/F(q) q^-nk u"
    lines = [f"{args.model.upper()} model {name}, dt = {model.dt:g} s, nk = {model.nk}",
             f"  {'A' if args.model == 'arx' else 'F'} = {[round(float(v), 8) for v in model.a]}",
             f"  B = {[round(float(v), 8) for v in model.b]}",
             f"fit: estimation {model.fit_est:.2f} %, validation {_fit_val_text(model.fit_val, reason)}"]
    if model.search is not None:
        lines.append(f"search: {model.search.summary()}")
    return payload, lines, model


def _orders(text: str | None, requested: tuple[int, int]) -> list[tuple[int, int]]:
    """Orders of the comparison: ``text`` ("" = none), default the standard set plus the
    requested order."""
    if text is None:
        return sorted(set(DEFAULT_ORDERS) | {requested})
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


_NUMERICAL = ("RuntimeWarning", "BadCoefficients", "LinAlgWarning", "OptimizeWarning", "ComplexWarning")


def _library_warnings(caught: list[warnings.WarningMessage]) -> list[str]:
    """Our own warnings for numerical warnings numpy/scipy raised during the fit (they never
    reach stderr as library text); other warnings stay in ``caught`` for :func:`_pass_on`."""
    seen: dict[str, int] = {}
    for w in _numerical(caught):
        key = f"{w.category.__name__}: {str(w.message).splitlines()[0][:120]}"
        seen[key] = seen.get(key, 0) + 1
    return [f"numerical warning during the fit ({k}, {c}x): the result was checked for finite values, but "
            "treat it with care and report it if it looks wrong" for k, c in seen.items()]


def _numerical(caught: list[warnings.WarningMessage]) -> list[warnings.WarningMessage]:
    return [w for w in caught
            if any(part in w.filename for part in ("numpy", "scipy")) or w.category.__name__ in _NUMERICAL]


def _pass_on(caught: list[warnings.WarningMessage]) -> None:
    """Re-issue the warnings that are not numerical library ones (after the recording block)."""
    numerical = _numerical(caught)
    for w in caught:
        if w not in numerical:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)


def _tf_payload(data: IOData, model: TFModel, res: Any, sel: OrderSelection | None) -> dict[str, Any]:
    idf = model.identifiability
    band = model.response_band()
    return {
        "source": data.source, "samples": len(data), "dt": data.dt,
        "n_poles": model.n_poles, "n_zeros": model.n_zeros,
        "num": [float(v) for v in model.num], "den": [float(v) for v in model.den],
        "poles": [str(complex(p)) for p in model.poles], "zeros": [str(complex(z)) for z in model.zeros],
        "dc_gain": _num(model.dc_gain), "stable": bool(model.stable), "delay": float(model.delay),
        "fit_est": _num(model.fit_est), "fit_val": _num(model.fit_val), "fit_val_reason": model.fit_val_reason,
        "cost": _num(model.cost), "n_est": model.n_est, "n_val": model.n_val, "method": model.method,
        "warnings": list(model.warnings),
        "residuals_white": None if res is None else bool(res.passed),
        "search": None if model.search is None else model.search.to_dict(),
        "identifiability": None if idf is None else idf.to_dict(),
        "band": None if band is None else band.to_dict(),
        "orders": None if sel is None else [
            {"n_poles": r.n_poles, "n_zeros": r.n_zeros, "n_params": r.n_params, "fit_est": _num(r.fit_est),
             "fit_val": _num(r.fit_val), "fit_val_reason": r.model.fit_val_reason, "cost_val": _num(r.cost_val),
             "aic": _num(r.aic), "bic": _num(r.bic), "stable": r.stable} for r in sel.rows],
        "recommended": None if sel is None else list(sel.recommended),
        "order_rule": None if sel is None else sel.rule,
    }


def _tf_lines(data: IOData, model: TFModel, res: Any, sel: OrderSelection | None, out: str | None) -> list[str]:
    lines = [f"data: {data.source}, {len(data)} samples at dt = {data.dt:g} s "
             f"({model.n_est} estimation / {model.n_val} validation)",
             f"G(s) = {_poly(model.num)} / {_poly(model.den)}" + (f" * exp(-{model.delay:g} s)" if model.delay else "")]
    idf = model.identifiability
    pstd = "" if idf is None else "  (99 %: " + ", ".join(
        f"{_c(p)} +- {2.5758 * s:.3g}" for p, s in zip(model.poles, idf.pole_std, strict=True)) + ")"
    lines.append(f"poles: {', '.join(_c(p) for p in model.poles)}; zeros: "
                 f"{', '.join(_c(z) for z in model.zeros) or 'none'}; DC gain {model.dc_gain:.6g}"
                 + ("" if idf is None or not math.isfinite(idf.dc_gain_std) else f" +- {2.5758 * idf.dc_gain_std:.3g}")
                 + f"; {'stable' if model.stable else 'NOT STABLE'}")
    if pstd:
        lines.append(f"pole uncertainty{pstd}")
    lines.append(f"fit: estimation {model.fit_est:.2f} %, validation {_fit_val_text(model.fit_val, model.fit_val_reason)}"
                 "; fit % = 100 (1 - |y - yhat| / |y - mean y|)")
    if model.search is not None:
        lines.append(f"search: {model.search.summary()}")
    if idf is not None:
        lines.append(f"excitation: input persistently exciting of order {idf.pe_order} "
                     f"(a stationary input needs {idf.pe_required}); "
                     f"model {'determined' if idf.determined else 'NOT determined'} by the data"
                     + (f"; step response over {idf.response_horizon:g} s known to +-{100 * idf.response_halfwidth:.3g} %"
                        " of its peak (99 %)" if math.isfinite(idf.response_halfwidth) else "")
                     + (f"; another fit as good on the data differs from it by {100 * idf.response_spread:.3g} %"
                        if idf.response_spread > RESPONSE_REL_LIMIT else ""))
    if res is not None:
        lines.append(f"residuals: {'white' if res.passed else 'NOT white'} at 99 %"
                     + (" (see residuals.png)" if out else ""))
    for w in model.warnings:
        lines.append(f"warning: {w}")
    if sel is not None:
        lines.append("order comparison:")
        lines.append(sel.table())
    return lines


def run_cli(args: argparse.Namespace, *, emit: Callable[[str], None], progress: Any) -> int:
    """Handler of ``aiactl identify``: --out is written as a whole (locked for the run, staged, swapped in)."""
    with maybe_output_folder(args.out) as dest:
        return _run_cli(args, emit, progress, dest.path if dest is not None else None)


def _run_cli(args: argparse.Namespace, emit: Callable[[str], None], progress: Any, dest: Path | None) -> int:
    if (args.csv is None) == (args.plant is None):
        raise ConfigError("give either a CSV file or --plant (with --signal) to make data")
    if args.poles < 1 or not 0 <= args.zeros <= args.poles:
        raise ConfigError(f"need --poles >= 1 and 0 <= --zeros <= --poles, got {args.poles} poles, {args.zeros} zeros")
    delay: Any = args.delay
    auto = delay == "auto"
    if auto:
        delay = 0.0
    elif delay != "estimate":
        try:
            delay = float(delay)
        except ValueError:
            raise ConfigError(f"--delay must be seconds or 'estimate', got {args.delay!r}") from None
        if not (math.isfinite(delay) and delay >= 0):
            raise ConfigError(f"--delay must be >= 0 s (or 'estimate'), got {args.delay!r}")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            data = _load(args)
            if args.closed_loop is not None:
                payload, lines, files = _closed_loop(args, data)
            elif args.model != "tf":
                payload, lines, dmodel = _discrete(args, data)
                extra = _library_warnings(caught)
                payload["warnings"] += extra
                lines += [f"warning: {w}" for w in list(dmodel.warnings) + extra]
                files: dict[str, Any] = {"identify.json": payload}  # type: ignore[no-redef]
            else:
                orders = _orders(args.orders, (args.poles, args.zeros))
                bar = progress(1 + len(orders), "identify")
                model = fit_tf(data, args.poles, args.zeros, n_est=args.n_est, delay=delay,
                               initial_condition=args.initial_condition)
                bar.update(1)
                sel = None
                if orders:
                    # the same delay treatment as the model fitted above, so the rows compare like with like
                    sel = compare_orders(data, orders, n_est=args.n_est, initial_condition=args.initial_condition,
                                         delay=delay)
                    bar.update(len(orders))
                bar.close()
                notes: list[str] = []
                if auto:
                    model, notes = _dead_time_check(data, model, sel, args)
                try:
                    res = residual_analysis(model, data)
                except DataError:
                    res = None  # a perfect fit: the correlation tests are undefined
                extra = _library_warnings(caught)
                if extra:
                    model = replace(model, warnings=model.warnings + tuple(extra))
                payload = _tf_payload(data, model, res, sel)
                payload["warnings"] = list(payload["warnings"]) + notes
                lines = _tf_lines(data, model, res, sel, args.out) + [f"warning: {n}" for n in notes]
                files = {"model.toml": model.to_toml(), "fit.png": (plot_fit, model, data),
                         "residuals.png": (plot_residuals, model, data, res),
                         "response.png": (plot_response, model), "identify.json": payload}
        except DataError as exc:
            raise ConfigError(_cli_names(str(exc))) from None
        except (np.linalg.LinAlgError, FloatingPointError, OverflowError, ZeroDivisionError) as exc:
            raise ConfigError(f"the data cannot be fitted ({type(exc).__name__}: {exc}); check the time step and "
                              "the scaling of the input and output columns", str(args.csv or args.plant)) from None
        fit = payload.get("fit_est") if isinstance(payload, dict) else None
        if "fit_est" in payload and (fit is None or not math.isfinite(fit)):
            raise ConfigError("the fit is not finite (estimation fit NaN): the data is badly scaled or has no "
                              "response to the input; rescale it or give more excitation", str(args.csv or args.plant))
        if dest is not None:
            files["identify.json"] = {**files["identify.json"], "versions": versions()}
            files["run.json"] = run_info()
            written = _write_out(dest, files)
            lines.append(f"wrote {folder_text(args.out)}: {', '.join(written)}"
                         + (f" (use: --plant {folder_text(args.out)}model.toml)" if "model.toml" in written else ""))
    _pass_on(caught)
    if args.json:
        emit(json.dumps(payload, indent=2))
        return 0
    for line in lines:
        emit(line)
    return 0


def _rhp_zeros(model: TFModel) -> list[complex]:
    """The zeros of a model in the right half plane (beyond rounding)."""
    z = np.asarray(model.zeros, dtype=complex)
    scale = max(float(np.max(np.abs(z))) if z.size else 0.0, 1e-300)
    return [complex(v) for v in z if v.real > 1e-9 * scale]


def _bic(model: TFModel, data: IOData) -> float:
    """BIC of a fit on its estimation record (the order table's formula: the delay counts as a parameter)."""
    ne = model.n_est
    floor_e = (1e-6 * float(np.std(data.y[:ne]))) ** 2
    return ne * math.log(max(model.cost, floor_e)) + model.n_params * math.log(ne)


def _dead_time_check(data: IOData, model: TFModel, sel: OrderSelection | None,
                     args: argparse.Namespace) -> tuple[TFModel, list[str]]:
    """--delay auto: when the model or the recommended order has right-half-plane zeros, fit all-pole
    models with an estimated delay; if one is better by BIC, it replaces the model (with a note naming
    the options that give it); otherwise a note says the zeros are not a dead time's."""
    rec = sel.best if sel is not None else model
    suspects = [m for m in (model, rec) if _rhp_zeros(m)]
    if not suspects:
        return model, []
    cands = []
    for n_p in range(1, max(args.poles, 2) + 1):
        try:
            cands.append(fit_tf(data, n_p, 0, n_est=args.n_est, delay="estimate",
                                initial_condition=args.initial_condition))
        except (DataError, ValueError):
            continue
    cands = [c for c in cands if c.stable]
    zs = ", ".join(_c(z) for z in _rhp_zeros(suspects[0]))
    which = (f"the {suspects[0].n_poles}-pole, {suspects[0].n_zeros}-zero model"
             + (" (the recommended order)" if suspects[0] is rec and rec is not model else ""))
    if not cands:
        return model, [f"{which} has right-half-plane zeros ({zs}); no all-pole model with a dead time could be "
                       "fitted to compare"]
    best = min(cands, key=lambda c: _bic(c, data))
    worst_rhp = min(_bic(m, data) for m in suspects)
    fix = f"--poles {best.n_poles} --zeros 0 --delay estimate"
    if _bic(best, data) < worst_rhp:
        note = (f"{which} has right-half-plane zeros ({zs}) that a dead time explains better: {best.n_poles} poles "
                f"and a delay of {best.delay:.4g} s have the lower BIC ({_bic(best, data):.1f} against "
                f"{worst_rhp:.1f}); the model printed and saved is that one ({fix}; --delay 0 keeps the rational model)")
        return best, [note]
    return model, [f"{which} has right-half-plane zeros ({zs}); an all-pole model with a dead time does not explain "
                   f"the data better by BIC ({_bic(best, data):.1f} against {worst_rhp:.1f}, {fix})"]


def _closed_loop(args: argparse.Namespace, data: IOData) -> tuple[dict[str, Any], list[str], dict[str, Any]]:
    """``--closed-loop KP[:KI]``: the plant fitted through the known loop (:func:`fit_closed_loop`)."""
    if args.csv is None:
        raise ConfigError("--closed-loop needs a CSV with the reference column (--reference-col); to make "
                          "closed-loop data from a plant of ours, see tools/closed_loop_ident_study.py")
    if args.model != "tf":
        raise ConfigError("--closed-loop fits a transfer function (--model tf)")
    kp_text, _, ki_text = args.closed_loop.partition(":")
    try:
        kp, ki = float(kp_text), float(ki_text or 0.0)
    except ValueError:
        raise ConfigError(f"--closed-loop expects KP or KP:KI, got {args.closed_loop!r}") from None
    if not (math.isfinite(kp) and math.isfinite(ki)) or (kp == 0 and ki == 0):
        raise ConfigError(f"--closed-loop: need finite gains, not both zero, got {args.closed_loop!r}")
    if max(abs(kp), abs(ki)) > GAIN_MAX:
        raise ConfigError(f"--closed-loop: gains must be within +-{GAIN_MAX:g}, got {args.closed_loop!r}")
    if args.zeros >= args.poles:
        raise ConfigError(f"--closed-loop needs a strictly proper plant (--zeros < --poles), got {args.poles} "
                          f"poles, {args.zeros} zeros")
    ref = load_csv(args.csv, args.time_col, args.reference_col, args.output_col).u
    model = fit_closed_loop(data, ref, args.poles, args.zeros, kp=kp, ki=ki, method=args.closed_loop_method,
                            n_est=args.n_est)
    payload = _tf_payload(data, model, None, None)
    payload["closed_loop"] = {"kp": kp, "ki": ki, "method": args.closed_loop_method, "reference_col": args.reference_col}
    lines = _tf_lines(data, model, None, None, args.out)
    lines.insert(1, f"closed loop: u = {kp:g} e + {ki:g} int e, e = {args.reference_col} - y; "
                    + ("plant fitted through the loop from the reference (indirect)" if args.closed_loop_method
                       == "indirect" else "plant fitted from u -> y ignoring the loop (direct: biased by the noise "
                       "fed back)") + "; fit % is of the closed-loop output")
    files = {"model.toml": model.to_toml(), "response.png": (plot_response, model), "identify.json": payload}
    return payload, lines, files


#: The ranges identification accepts (beyond them the least-squares problems overflow or lose every
#: digit): the time step in s, |u| and |y| in their units, and the gains of --closed-loop.
DT_RANGE = (1e-9, 1e5)
VALUE_MAX = 1e100
GAIN_MAX = 1e12


def _check_scale(data: IOData, where: str) -> None:
    dt = float(np.median(np.diff(data.t))) if data.t.size > 1 else math.nan
    if not DT_RANGE[0] <= dt <= DT_RANGE[1]:
        raise ConfigError(f"the time step is {dt:g} s, outside {DT_RANGE[0]:g} ... {DT_RANGE[1]:g} s: give the time "
                          "column in seconds (--time-col)", where)
    for name, x in (("input", data.u), ("output", data.y)):
        m = float(np.max(np.abs(x))) if x.size else 0.0
        if not m <= VALUE_MAX:
            raise ConfigError(f"the {name} reaches {m:g}, beyond +-{VALUE_MAX:g}: rescale it (e.g. to mm or %)", where)


def _check_rows(args: argparse.Namespace) -> None:
    """Refuse, before parsing, a CSV of more lines than --max-rows (counted in 16 MiB blocks)."""
    limit = getattr(args, "max_rows", None)
    if limit is None:
        return
    if limit < 2:
        raise ConfigError(f"--max-rows must be >= 2, got {limit}")
    n = 0
    try:
        with open(args.csv, "rb") as fh:
            while block := fh.read(16 << 20):
                n += block.count(b"\n")
                if n > limit + 1:  # the header aside
                    raise ConfigError(f"has more than {limit:,} rows (the limit of --max-rows): decimate the "
                                      "record or raise --max-rows", str(args.csv))
    except OSError:
        return  # the reader gives the message


def _cli_names(text: str) -> str:
    """A data message in the command line's words (the flags, not the Python arguments)."""
    return text.replace("pass time_col/input_col/output_col", "pass --time-col/--input-col/--output-col") \
        .replace("time_col", "--time-col").replace("input_col", "--input-col").replace("output_col", "--output-col")


def _load(args: argparse.Namespace) -> IOData:
    if args.csv is not None:
        _check_rows(args)
        try:
            data = load_csv(args.csv, args.time_col, args.input_col, args.output_col)
        except DataError as exc:
            raise ConfigError(_cli_names(str(exc))) from None
        _check_scale(data, str(args.csv))
        return data
    plant = load_plant(args.plant)
    pneu = hasattr(plant, "params")
    amp = args.amplitude if args.amplitude is not None else (30.0 if pneu else 1.0)
    quantum = args.quantum if args.quantum is not None else (0.01 if pneu else 0.0)
    return plant_data(plant, args.signal, args.samples, args.dt, amp, noise_std=args.noise_std, seed=args.seed,
                      quantum=quantum, prbs_bit=args.prbs_bit, prbs_order=args.prbs_order)


def _write_out(out: Path, files: dict[str, Any]) -> list[str]:
    """Write the result files into ``out``; a tuple value is ``(plot function, *args)``."""
    written = []
    for name, content in files.items():
        target = out / name
        if isinstance(content, tuple):
            fn, *rest = content
            if fn is plot_residuals:
                if rest[2] is None:
                    continue
                fn(rest[0], rest[1], target, analysis=rest[2])
            else:
                fn(*rest, target)
        elif isinstance(content, dict):
            atomic_write_text(target, json.dumps(content, indent=2) + "\n")
        else:
            atomic_write_text(target, content)
        written.append(name)
    return written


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
