"""``aiactl sweep FILE.toml --out DIR``: Monte Carlo and grid studies (:mod:`aiactl.sweep`)."""

from __future__ import annotations

import argparse
import os
import time
from typing import Any, Callable

from .._json import dumps
from ..errors import ConfigError
from .paths import folder_text
from .progress import ChunkProgress

__all__ = ["add_cli", "run_cli"]


def add_cli(subparsers: Any) -> None:
    """Register the ``sweep`` verb."""
    p = subparsers.add_parser(
        "sweep", help="Monte Carlo and grid studies over plants, steps, sensors and controllers",
        description="Run a sweep file (format in docs/sweeps.md): every run's drawn inputs come from "
        "(seed, run index) alone. Results: one row per run in Parquet, written chunk by chunk "
        "(each atomically; --resume continues an interrupted sweep), then a summary per controller "
        "(summary.md, report.html, summary.json, figures/, worst/*.toml).")
    p.add_argument("file", metavar="FILE.toml", help="sweep file, e.g. experiments/sweeps/paper-spread.toml")
    p.add_argument("--out", default=None, metavar="DIR", help="output folder (default: run in memory, print the summary)")
    p.add_argument("--resume", action="store_true", help="continue the sweep already in --out (default: refuse a folder holding a sweep)")
    p.add_argument("--workers", type=int, default=None, help="parallel workers (default: every core)")
    p.add_argument("--executor", choices=("process", "thread"), default="process",
                   help="local parallelism over chunks (default: process)")
    p.add_argument("--dask", default=None, metavar="ADDRESS",
                   help="run the chunks on a Dask cluster: a scheduler address, or 'local' for a LocalCluster "
                   "on 127.0.0.1 (default: local processes)")
    p.add_argument("--no-figures", action="store_true", help="skip the figures (and the re-simulated worst runs)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")


def run_cli(args: argparse.Namespace, *, emit: Callable[[str], None], progress: Callable[..., Any]) -> int:
    """Handler of ``aiactl sweep``; returns the exit code."""
    del progress  # this verb draws its own (per chunk)
    # the sweep package pulls in pyarrow, scipy.special and matplotlib (seconds): imported when a
    # sweep runs, so that `aiactl --help` and the other verbs start fast
    from ..sweep.engine import run
    from ..sweep.report import summarize, write_report
    from ..sweep.spec import load_spec

    spec = load_spec(args.file)
    if args.resume and not args.out:
        raise ConfigError("--resume needs --out DIR (the folder of the interrupted sweep)")
    bar = ChunkProgress(spec.n_runs, f"sweep {spec.name}")
    t0 = time.perf_counter()
    try:
        table = run(spec, args.out, workers=args.workers, dask=args.dask, resume=args.resume,
                    executor=args.executor, progress=bar)
    finally:
        bar.close()
    secs = time.perf_counter() - t0
    where = f"Dask {args.dask}" if args.dask else f"{args.workers or os.cpu_count()} {args.executor} worker(s)"
    engine = f"Ran on {where} in {secs:.1f} s."
    if args.out:
        payload = write_report(spec, table, args.out, figures=not args.no_figures, engine=engine)
        summ = payload["controllers"]
    else:
        summ = summarize(table)
    if args.json:
        emit(dumps({"name": spec.name, "n_runs": spec.n_runs, "seconds": secs, "controllers": summ},
                   newline=False))
        return 0
    emit(f"sweep {spec.name}: {spec.n_runs} runs in {secs:.1f} s ({where})")
    emit(f"{'controller':<22}{'runs':>7}{'failed':>8}{'ITAE p50':>11}{'ITAE p95':>11}{'Ts p50':>9}"
         f"{'Ts p95':>9}{'hunt p95':>10}")
    for lab, s in summ.items():
        m = s["metrics"]
        nf = sum(s["failures"].values())
        emit(f"{lab:<22}{s['runs']:>7}{nf:>8}{m['itae']['median']:>11.4g}{m['itae']['p95']:>11.4g}"
             f"{m['settling_time']['median']:>9.4g}{m['settling_time']['p95']:>9.4g}{m['hunt_pp']['p95']:>10.4g}")
    if args.out:
        emit(f"wrote {folder_text(args.out)}results.parquet, summary.md, report.html, summary.json, figures/, worst/")
    return 0
