"""``aiactl reproduce``: the paper's tables and figures in every setting, with verdicts (:mod:`aiactl.paper`)."""

from __future__ import annotations

import argparse
import sys
from typing import Any, Callable

from .._json import dumps
from .._version import __version__
from ..errors import ConfigError
from ..paper.numbers import ALL_SETTINGS, DRIFT, EXTRA_SETTINGS, PHYSICS_TUNED
from .paths import folder_text
from .run import command_line

__all__ = ["add_cli", "run_cli"]


def add_cli(subparsers: Any) -> None:
    """Register the ``reproduce`` verb."""
    p = subparsers.add_parser(
        "reproduce", help="reproduce the paper's tables and figures, with verdicts",
        description="Run the paper's experiments (experiments/paper/*.toml) in each setting — paper "
        "(idealised), hardware (10 ms control, limited valve, 0.01 mm sensor), physics (nonlinear "
        "pneumatic plant), identified (the physics plant identified in closed loop; the controllers tuned on the model "
        "and deployed on the physics plant) — and write report.md, a self-contained "
        "report.html, CSV/JSON of every table, traces and figures into --out.  Prints Table 1 beside "
        "the paper's numbers and the verdicts.  Re-running gives identical numbers.")
    p.add_argument("--out", default="results", metavar="DIR", help="results folder (default: results/); "
                   "replaced atomically; must be new, empty or an earlier aiactl results folder")
    p.add_argument("--json", action="store_true", help="print results JSON (tables, verdicts) instead of the tables")
    p.add_argument("--no-grid", action="store_true", help="skip the (k_n, e_max) grid of the nonlinear gain")
    p.add_argument("--no-sensitivity", action="store_true", help="skip the sensitivity sweeps")
    p.add_argument("--no-table3", action="store_true", help="skip the Table 3 PSO tunings (aiactl.paper.table3)")
    p.add_argument("--settings", default=",".join(ALL_SETTINGS), metavar="LIST",
                   help=f"comma-separated settings to run (default: {','.join(ALL_SETTINGS)}); "
                   f"{PHYSICS_TUNED} evaluates the committed robustly tuned controllers on held-out scenarios; "
                   f"{DRIFT} holds 100 mm for ten minutes with each adaptive controller and safeguard")
    p.add_argument("--experiments", default=None, metavar="DIR",
                   help="folder of experiment files (default: the installed aiactl/experiments/paper)")
    p.add_argument("--quick", action="store_true", help="short horizons and small sweeps (tests)")
    p.add_argument("--full-traces", action="store_true", help="write every sample to the trace CSVs (large)")
    p.add_argument("--verbose", action="store_true",
                   help="print every table and every warning (default: a short summary, warnings grouped)")


def run_cli(args: argparse.Namespace, *, emit: Callable[[str], None], progress: Callable[..., Any]) -> int:
    """Handler of ``aiactl reproduce``: 0 ok, 1 failure (ConfigError for bad input)."""
    # the reproduction (experiments, PSO, report, figures) is imported when the verb runs, so that
    # `aiactl --help` and `--version` start fast
    from ..experiment import experiments_dir, stage_count
    from ..guards import response_warnings
    from ..paper.reproduce import reproduce, select_experiments

    settings = [s.strip() for s in str(args.settings).split(",") if s.strip()]
    if not settings:
        raise ConfigError("--settings needs at least one of " + ",".join(ALL_SETTINGS))
    bad = [s for s in settings if s not in ALL_SETTINGS]
    if bad:
        raise ConfigError(f"--settings: unknown setting(s) {bad}; choose from {list(ALL_SETTINGS)}")
    # the bar's total: per experiment its stages and its figures, then physics-tuned and the report
    exp_settings = [s for s in settings if s not in EXTRA_SETTINGS]
    exps = select_experiments(experiments_dir(args.experiments), exp_settings) if exp_settings else []
    if args.quick:
        exps = [e.with_quick() for e in exps]
    n_units = sum(stage_count(e, sensitivity=not args.no_sensitivity, grid=not args.no_grid) + 1 for e in exps) \
        + 1 + (PHYSICS_TUNED in settings) + (DRIFT in settings) + sum(e.setting == "identified" for e in exps)
    bar = progress(n_units, "reproduce")
    try:
        rr = reproduce(settings=settings, experiments=args.experiments, out=args.out, quick=args.quick,
                       grid=not args.no_grid, sensitivity=not args.no_sensitivity,
                       full_traces=args.full_traces, table3=not args.no_table3, command=command_line(),
                       tick=lambda s: bar.update(1, s), stage=bar.stage)
    finally:
        bar.close()
    if args.json:
        assert rr.document is not None  # reproduce() always returns its document
        doc = dict(rr.document.results)
        doc["run"] = rr.document.run
        emit(dumps(doc, newline=False))
    elif args.verbose:
        emit(rr.text)
        emit("")
    else:
        emit(short_summary(rr))
    if not args.json:
        emit(f"report: {folder_text(args.out)}report.html (and report.md, results.json, tables/, figures/, traces/)")
        emit(f"finished in {rr.runtime:.1f} s (aiactl {__version__})")
    found = [(res.experiment.name, w) for res in rr.results for w in response_warnings(res.responses)]
    if args.verbose:
        for name, w in found:
            sys.stderr.write(f"aiactl reproduce: warning ({name}): {w}\n")
    else:
        for line in grouped_warnings(found):
            sys.stderr.write(line + "\n")
    for f in rr.failures:
        emit(f"failure: {f}")
    return 1 if rr.failures else 0


def short_summary(rr: Any) -> str:
    """The terminal's short summary: the claims x settings verdicts and the headline (the report has the rest)."""
    res = rr.document.results if rr.document is not None else {}
    lines = [str(x) for x in res.get("headline", [])]
    summ = res.get("summary")
    if summ:
        cols = summ["columns"]
        rows = [[str(r.get(c["key"], "")) for c in cols] for r in summ["rows"]]
        head = [c["header"] for c in cols]
        w = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h) for i, h in enumerate(head)]
        w[0] = min(w[0], 60)
        lines += ["", summ["title"] + ":",
                  "  ".join(h[:w[i]].ljust(w[i]) for i, h in enumerate(head))]
        lines += ["  ".join(c[:w[i]].ljust(w[i]) for i, c in enumerate(r)) for r in rows]
    lines += ["", "every table and warning: --verbose, or the report"]
    return "\n".join(lines).replace("**", "")


def grouped_warnings(found: list[tuple[str, str]]) -> list[str]:
    """Warnings grouped by kind (numbers and the controller's label set aside), one line each."""
    import re

    if not found:
        return []
    kinds: dict[str, list[tuple[str, str]]] = {}
    for name, w in found:
        label, sep, rest = w.partition(": ")
        text = rest if sep else w
        key = re.sub(r"[-+]?\d[\d.]*(e[-+]?\d+)?", "#", text)
        kinds.setdefault(key, []).append((name, label if sep else ""))
    out = [f"aiactl reproduce: {len(found)} warning(s) of {len(kinds)} kind(s) (--verbose lists each):"]
    for key, where in kinds.items():
        names = sorted({f"{n}: {lab}" if lab else n for n, lab in where})
        more = f", and {len(names) - 3} more" if len(names) > 3 else ""
        out.append(f"  {len(where)} x {key[:160]} ({'; '.join(names[:3])}{more})")
    return out
