"""``aiactl simulate``: one closed loop, its metrics, and with --out its files."""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any, Callable

from .._atomic import maybe_output_folder
from .._json import dumps
from .._provenance import run_info, versions
from .._version import __version__
from ..guards import GAIN_FACTOR, run_warnings
from ..metrics import metrics_table
from ..references import ArrayReference
from ..runfile import reference_csv, run_config_toml
from ..simulate import simulate
from .paths import folder_text
from .sim_options import add_sim_options, sim_inputs

__all__ = ["add_cli", "run_cli", "run_single", "fault_text"]


def add_cli(sub: Any) -> None:
    """Register the ``simulate`` verb."""
    p = sub.add_parser("simulate", help="simulate one closed loop",
                       description="Simulate one closed loop; print its metrics; with --out write "
                       "response.csv, metrics.json, response.png and config.toml.")
    add_sim_options(p)
    add_output_options(p)


def add_output_options(p: argparse.ArgumentParser) -> None:
    """--out, --json and --warn-gain-factor (also used by ``run`` on a single-run file)."""
    p.add_argument("--out", default=None, help="output folder (default: none, print only)")
    p.add_argument("--json", action="store_true", help="print JSON instead of the table")
    p.add_argument("--warn-gain-factor", type=float, default=GAIN_FACTOR,
                   help="warn when an adaptive gain grows by more than this factor (default %(default)g)")


def run_cli(args: argparse.Namespace, *, emit: Callable[[str], None], progress: Any) -> int:
    """Run ``aiactl simulate``; returns the exit code."""
    return run_single(sim_inputs(args), out=args.out, as_json=args.json,
                      warn_gain_factor=args.warn_gain_factor, emit=emit, verb="simulate")


def run_single(inp: dict[str, Any], *, out: str | None, as_json: bool, warn_gain_factor: float,
               emit: Callable[[str], None], verb: str) -> int:
    """Simulate the closed loop of `inp` (:func:`sim_inputs`), print and write it; the exit code."""
    # the output folder is locked for the run, staged, and swapped in whole at the end
    with maybe_output_folder(out) as dest:
        resp = simulate(inp["plant"], inp["controller"], inp["reference"], inp["t_end"], inp["dt"],
                        substeps=inp["substeps"], sensor=inp["sensor"], settle_band=inp["settle_band"],
                        diverge_limit=inp["diverge_limit"], precision=inp["precision"],
                        label=inp["controller"].TYPE)
        n_samples = int(resp.t.size) if not resp.diverged else int(resp.summary["diverged_at"]) + 1
        n_faults = int(resp.summary["n_faults"])
        all_faulted = n_faults >= n_samples
        m = resp.metrics(settle_band=inp["settle_band"]) if inp["reference"].is_step and not all_faulted else None
        payload = {
            "version": __version__,
            "plant": getattr(inp["plant"], "name", type(inp["plant"]).__name__),
            "controller": inp["controller"].to_toml_table(),
            "reference": inp["reference"].describe(),
            "dt": inp["dt"], "t_end": inp["t_end"], "substeps": inp["substeps"],
            "precision": inp["precision"],
            "metrics": m.as_dict(nan_to_none=True) if m is not None else None,
            "summary": {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                        for k, v in resp.summary.items()},
            "samples": n_samples, "faulted_samples": n_faults,
            "versions": versions(),
        }
        files = ["response.csv", "metrics.json", "response.png", "config.toml", "run.json"]
        if dest is not None:
            ref_file = None
            if isinstance(inp["reference"], ArrayReference):
                ref_file = "reference.csv"
                (dest.path / ref_file).write_text(reference_csv(inp["reference"]), encoding="utf-8")
                files.append(ref_file)
            resp.to_csv(dest.path / "response.csv")
            (dest.path / "metrics.json").write_text(dumps(payload, "text"), encoding="utf-8")
            resp.plot(dest.path / "response.png")
            (dest.path / "config.toml").write_text(run_config_toml(
                inp["controller"], inp["plant"], inp["reference"], inp["sensor"],
                {"dt": inp["dt"], "t_end": inp["t_end"], "substeps": inp["substeps"],
                 "settle_band": inp["settle_band"], "precision": inp["precision"],
                 "diverge_limit": inp["diverge_limit"]}, header=f"aiactl {__version__} simulate",
                reference_file=ref_file), encoding="utf-8")
            (dest.path / "run.json").write_text(dumps(run_info(), "text"), encoding="utf-8")
    faults = fault_text(n_faults, n_samples)
    if as_json:
        emit(dumps(payload, "text", newline=False))
    else:
        emit(f"plant: {payload['plant']}  controller: {inp['controller'].TYPE}  reference: {payload['reference']}  "
              f"dt = {inp['dt']:g} s, t_end = {inp['t_end']:g} s")
        if m is not None:
            emit(metrics_table({inp["controller"].TYPE: m}))
            for k, v in m.reasons.items():
                emit(f"  {k}: {v}")
        s = resp.summary
        emit(f"final gains: Kp = {s['final_kp']:.6g}, Ki = {s['final_ki']:.6g}, Kd = {s['final_kd']:.6g}")
        if faults:
            emit(faults)
        if out:
            emit(f"wrote {folder_text(out)}" + ", ".join(files))
    for w in run_warnings(inp["controller"], resp.summary, plant=inp["plant"], gain_factor=warn_gain_factor,
                          dt=inp["dt"]):
        sys.stderr.write(f"aiactl {verb}: warning: {w}\n")
    if all_faulted:
        sys.stderr.write(f"aiactl {verb}: failed: every one of the {n_samples} samples faulted: the controller "
                         "produced no valid output (check the gains and the reference against the precision's "
                         "range)\n")
        return 1
    return 1 if resp.diverged else 0


def fault_text(n_faults: int, n_samples: int) -> str | None:
    """The line that reports faulted samples (None when there are none)."""
    if n_faults <= 0:
        return None
    return (f"faults: {n_faults} of {n_samples} samples faulted (non-finite reference or measurement, or a "
            "non-finite controller value; the output was held or set safe there)")
