"""``aiactl designmap --out DIR``: the hardware design map (:mod:`aiactl.tune.designmap`)."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path
from typing import Any, Callable

from .._json import dumps
from ..errors import ConfigError
from .paths import folder_text
from .stop import stop_hint

__all__ = ["add_cli", "run_cli"]


def _floats(text: str, flag: str) -> tuple[float, ...]:
    try:
        vals = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise ConfigError(f"{flag} must be comma-separated numbers, got {text!r}") from None
    if not vals or not all(v > 0 and v == v and v != float("inf") for v in vals):
        raise ConfigError(f"{flag} must be comma-separated numbers > 0, got {text!r}")
    return vals


def add_cli(subparsers: Any) -> None:
    """Register the ``designmap`` verb."""
    from ..tune import designmap as dm
    p = subparsers.add_parser(
        "designmap", help="hardware design map: PWM period x valve delay x Fs/Fc, re-tuned per cell",
        description="Re-tune the positioning controller on every cell of a grid of pneumatic plants (PWM "
        "period, valve opening delay, static/Coulomb friction ratio) with the robust PSO and judge it on a "
        "held-out spread drawn on the cell (docs/real-actuator.md, 'The hardware design map'). Each cell "
        "is written to DIR/cells/ as it finishes (--resume continues); then DIR/map.md, map.png, map.json.")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--resume", action="store_true", help="keep the cells already in DIR/cells with the same settings")
    p.add_argument("--pwm", default=",".join(f"{v:g}" for v in dm.PWM_MS), help="PWM periods, ms (default: %(default)s)")
    p.add_argument("--delay", default=",".join(f"{v:g}" for v in dm.DELAY_MS),
                   help="valve opening delays, ms; closing 0.75x (default: %(default)s)")
    p.add_argument("--friction", default=",".join(f"{v:g}" for v in dm.FRICTION),
                   help="F_s/F_c ratios (default: %(default)s)")
    p.add_argument("--extra", default=None, metavar="CELLS",
                   help="more cells beyond the grid, PWM/delay/ratio (ms, ms, -) separated by commas, e.g. "
                   "1/0.25/1.05,1/0.25/1.1 (default: none)")
    p.add_argument("--family", default=dm.FAMILY, help="family of aiactl.tune.physics.STROKE_FAMILIES (default: %(default)s)")
    p.add_argument("--particles", type=int, default=dm.BUDGET.n_particles, help="PSO particles (default: %(default)s)")
    p.add_argument("--iterations", type=int, default=dm.BUDGET.n_iterations, help="PSO iterations (default: %(default)s)")
    p.add_argument("--tune-n", type=int, default=dm.MAP_TUNING_SPREAD.n, help="tuning scenarios per cell (default: %(default)s)")
    p.add_argument("--heldout-n", type=int, default=dm.MAP_HELDOUT_SPREAD.n,
                   help="held-out scenarios per cell (default: %(default)s)")
    p.add_argument("--workers", type=int, default=None, help="threads of the C batches (default: every core)")
    p.add_argument("--json", action="store_true", help="print the rows as JSON")


def run_cli(args: argparse.Namespace, *, emit: Callable[[str], None], progress: Any) -> int:
    """Handler of ``aiactl designmap``; returns the exit code."""
    del progress  # one line per cell on stderr
    from ..tune import designmap as dm
    from ..tune.physics import STROKE_FAMILIES
    if args.family not in STROKE_FAMILIES:
        raise ConfigError(f"--family must be one of {', '.join(STROKE_FAMILIES)}, got {args.family!r}")
    for flag, v in (("--particles", args.particles), ("--iterations", args.iterations), ("--tune-n", args.tune_n),
                    ("--heldout-n", args.heldout_n)):
        if v < 1:
            raise ConfigError(f"{flag} must be >= 1, got {v}")
    if args.workers is not None and args.workers < 1:
        raise ConfigError(f"--workers must be >= 1, got {args.workers}")
    cells = dm.grid(_floats(args.pwm, "--pwm"), _floats(args.delay, "--delay"), _floats(args.friction, "--friction"))
    for item in filter(None, (x.strip() for x in (args.extra or "").split(","))):
        vals = _floats(item.replace("/", ","), "--extra")
        if len(vals) != 3:
            raise ConfigError(f"--extra cells are PWM/delay/ratio, got {item!r}")
        cell = dm.Cell(*vals)
        if cell not in cells:
            cells.append(cell)
    options = dataclasses.replace(dm.BUDGET, n_particles=args.particles, n_iterations=args.iterations)
    tune = dataclasses.replace(dm.MAP_TUNING_SPREAD, n=args.tune_n)
    held = dataclasses.replace(dm.MAP_HELDOUT_SPREAD, n=args.heldout_n)
    out = Path(args.out)
    stop_hint(lambda: f"the finished cells are in {out / 'cells'}; continue with the same command and --resume")

    def notice(text: str) -> None:
        sys.stderr.write(f"designmap: {text}\n")
        sys.stderr.flush()

    notice(f"{len(cells)} cells, {args.family}, {options.n_particles} x {options.n_iterations} PSO on {tune.n} "
           f"scenarios, {held.n} held out")
    rows = dm.run_map(out, cells, family=args.family, options=options, tune_spread=tune, heldout_spread=held,
                      resume=args.resume, workers=args.workers, notice=notice)
    if args.json:
        emit(dumps({"rows": rows}, newline=False))
        return 0
    emit((out / "map.md").read_text().rstrip())
    emit(f"wrote {folder_text(str(out))}map.md, map.png, map.json, cells/")
    return 0
