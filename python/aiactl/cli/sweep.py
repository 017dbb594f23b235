"""``aiactl sweep FILE.toml --out DIR``: Monte Carlo and grid studies (:mod:`aiactl.sweep`)."""

from __future__ import annotations

import argparse
import os
import shlex
import sys
import time
from pathlib import Path
from typing import Any, Callable

from .._json import dumps
from ..errors import ConfigError
from .paths import folder_text
from .progress import ChunkProgress
from .stop import stop_hint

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
    p.add_argument("--max-runs", type=int, default=None, metavar="N",
                   help="refuse a sweep of more runs (default: 10,000,000; aiactl.sweep.MAX_RUNS)")
    p.add_argument("--no-figures", action="store_true", help="skip the figures (and the re-simulated worst runs)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")


def run_cli(args: argparse.Namespace, *, emit: Callable[[str], None], progress: Callable[..., Any]) -> int:
    """Handler of ``aiactl sweep``; returns the exit code."""
    del progress  # this verb draws its own (per chunk)
    # the sweep package pulls in pyarrow, scipy.special and matplotlib (seconds): imported when a
    # sweep runs, so that `aiactl --help` and the other verbs start fast
    from ..sweep.engine import check_size, run
    from ..sweep.report import summarize, write_report
    from ..sweep.spec import load_spec

    spec = load_spec(args.file)
    if args.resume and not args.out:
        raise ConfigError("--resume needs --out DIR (the folder of the interrupted sweep)")
    if args.max_runs is not None and args.max_runs < 1:
        raise ConfigError(f"--max-runs must be >= 1, got {args.max_runs}")
    if args.workers is not None and args.workers < 1:
        raise ConfigError(f"--workers must be >= 1, got {args.workers}")
    n_workers = args.workers or os.cpu_count() or 1
    est = check_size(spec, 1 if args.dask else n_workers, args.max_runs)
    sys.stderr.write(f"sweep {spec.name}: {spec.n_runs:,} runs in {spec.n_chunks:,} chunk(s) of {spec.chunk}; "
                     f"memory about {est['table_bytes'] / 2**20:.3g} MiB for the table + "
                     f"{est['chunk_bytes'] / 2**20:.3g} MiB per worker\n")
    sys.stderr.flush()
    bar = ChunkProgress(spec.n_runs, f"sweep {spec.name}")
    t0 = time.perf_counter()
    stop_hint(lambda: on_disk(spec, args.file, args.out))

    def notice(text: str) -> None:
        bar.write(f"sweep: {text}")

    try:
        try:
            table = run(spec, args.out, workers=args.workers, dask=args.dask, resume=args.resume,
                        executor=args.executor, progress=bar, max_runs=args.max_runs, notice=notice)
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
    except BaseException as exc:
        if not isinstance(exc, Exception):  # Ctrl-C, SIGTERM: the dispatcher says what is on disk
            exc.written = on_disk(spec, args.file, args.out)  # type: ignore[attr-defined]
        raise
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


def on_disk(spec: Any, file: str, out: str | None) -> str:
    """What an interrupted or failed sweep leaves, exactly, and how to continue it."""
    if not out:
        return "nothing was written (the sweep ran in memory, without --out)"
    chunks = Path(out) / "chunks"
    files = sorted(chunks.glob("chunk-*.parquet")) if chunks.is_dir() else []
    if not Path(out).exists() or not files:
        return "no chunk was written" + (f"; {out} holds only the sweep's manifest" if Path(out).exists() else "")
    if (Path(out) / "results.parquet").exists():
        return (f"the sweep finished: {Path(out) / 'results.parquet'} holds all {spec.n_runs:,} runs; the report "
                f"files may be incomplete: run aiactl sweep {shlex.quote(file)} --out {shlex.quote(out)} --resume "
                "to write them again")
    runs = 0
    for f in files:
        try:
            runs += len(spec.chunk_range(int(f.stem.split("-")[1])))
        except (ValueError, IndexError):
            pass
    cmd = f"aiactl sweep {shlex.quote(file)} --out {shlex.quote(out)} --resume"
    return (f"{len(files)} of {spec.n_chunks} chunks ({runs:,} of {spec.n_runs:,} runs) are in {chunks}; "
            f"continue with: {cmd}")
