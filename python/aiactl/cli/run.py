"""``aiactl run FILE``: one experiment file (controllers side by side), or a single-run file.

A file with ``[controller]`` and no ``[[controllers]]`` (e.g. ``aiactl tune``'s
best.toml) is a single run: it runs as ``aiactl simulate --config FILE`` would.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from typing import Any, Callable

from .._json import dumps
from ..guards import GAIN_FACTOR
from .paths import folder_text

__all__ = ["add_cli", "run_cli", "command_line"]


def add_cli(subparsers: Any) -> None:
    """Register the ``run`` verb."""
    p = subparsers.add_parser(
        "run", help="run one experiment file (controllers side by side)",
        description="Run one experiment TOML (plant, reference, sensor, controllers, optional paper "
        "numbers, sensitivity sweeps and a nonlinear-gain grid; format in docs/reproduction.md). "
        "Prints the comparison table; with --out writes the tables (CSV, JSON), traces, figures "
        "and report.md / report.html.  A single-run file ([controller], e.g. tune's best.toml) "
        "runs as `aiactl simulate --config FILE`.")
    p.add_argument("file", metavar="FILE.toml", help="experiment file, e.g. experiments/paper/table1-paper.toml")
    p.add_argument("--out", default=None, metavar="DIR", help="write results into DIR (created or replaced)")
    p.add_argument("--json", action="store_true", help="print machine-readable JSON instead of the table")
    p.add_argument("--quick", action="store_true", help="short horizons and a small grid (tests)")
    p.add_argument("--no-grid", action="store_true", help="skip the (k_n, e_max) grid")
    p.add_argument("--no-sensitivity", action="store_true", help="skip the sensitivity sweeps")
    p.add_argument("--full-traces", action="store_true", help="write every sample to the trace CSVs (large)")


def run_cli(args: argparse.Namespace, *, emit: Callable[[str], None], progress: Callable[..., Any]) -> int:
    """Handler of ``aiactl run``; returns the exit code (1 if a run diverged)."""
    # the experiment runner, the report and the verdicts are imported when the verb runs, so that
    # `aiactl --help` and `--version` start fast
    from .._atomic import maybe_output_folder
    from ..experiment import format_rows, load_experiment, run_experiment
    from ..guards import response_warnings
    from ..paper.verdicts import setting_verdicts
    from ..report import write_results
    from ..runfile import is_single_run
    from .sim_options import sim_defaults, sim_inputs
    from .simulate import run_single

    if is_single_run(args.file):
        inp = sim_inputs(sim_defaults(config=args.file))
        return run_single(inp, out=args.out, as_json=args.json, warn_gain_factor=GAIN_FACTOR, emit=emit,
                          verb="run")
    exp = load_experiment(args.file)
    if args.quick:
        exp = exp.with_quick()
    do_sens = not args.no_sensitivity and exp.sensitivity is not None
    do_grid = not args.no_grid and exp.grid is not None
    bar = progress(1 + 3 * do_sens + do_grid + (1 if args.out else 0), f"run {exp.name}")
    t0 = time.perf_counter()
    try:
        # the output folder is locked for the whole run and swapped in whole at the end
        with maybe_output_folder(args.out) as dest:
            res = run_experiment(exp, sensitivity=do_sens, grid=do_grid, tick=lambda s: bar.update(1, s))
            # the paper's claims are judged only in the paper's settings; a user's own experiment
            # (setting "custom") gets a neutral comparison
            verdicts = setting_verdicts(res) if exp.is_paper_setting else []
            if dest is not None:
                bar.stage("writing the report")
                write_results([res], dest, command=command_line(), quick=exp.quick_applied,
                              verdicts={exp.name: verdicts}, full_traces=args.full_traces,
                              runtime=time.perf_counter() - t0)
                bar.update(1, "written")
    finally:
        bar.close()
    for w in response_warnings(res.responses):
        sys.stderr.write(f"aiactl run: warning: {w}\n")
    if args.json:
        payload = {"experiment": exp.describe(), "rows": [r.as_dict() for r in res.rows],
                   "variants": [{"group": v.group, "label": v.label, "params": dict(v.params),
                                 "rows": [r.as_dict() for r in v.rows]} for v in res.variants],
                   "verdicts": [v.as_dict() for v in verdicts]}
        emit(dumps(payload, "text", newline=False))
    else:
        emit(f"{exp.title}  [{exp.source}]")
        emit(f"plant: {exp.plant_name()}; reference: {exp.reference.describe()}; dt = {exp.dt:g} s, t_end = {exp.t_end:g} s, "
             f"Ess = {exp.ess}, band {100 * exp.settle_band:g} %")
        emit(format_rows(res.rows, {c.label: c.paper for c in exp.controllers} if exp.is_paper_setting else None))
        for v in verdicts:
            emit(f"  [{v.verdict}] {v.claim}: {v.reason}")
        if args.out:
            emit(f"wrote {folder_text(args.out)}report.md, report.html, tables/, traces/, figures/")
    return 0


def command_line() -> str:
    """The command line of this process, as the report records it (``aiactl VERB ...``)."""
    return "aiactl " + shlex.join(sys.argv[1:])
