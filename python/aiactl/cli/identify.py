"""``aiactl identify``: transfer-function identification from a CSV or one of our plants.

The parser is here; the work is :mod:`aiactl.cli.identify_run`, imported when
the verb runs (it pulls in scipy.signal, .optimize and .stats, about a second),
so that ``aiactl --help`` and the other verbs start fast.
"""

from __future__ import annotations

import argparse
from typing import Any, Callable


__all__ = ["add_cli", "run_cli"]


def add_cli(sub: Any) -> None:
    """Register the ``identify`` verb."""
    p = sub.add_parser(
        "identify", help="identify a transfer function from data (CSV or a plant of ours)",
        description="Fit a continuous-time transfer function by output-error minimisation (global "
        "multi-start search: SRIVC, ARX and spread starts, least-squares refinement) from a CSV (columns t,u,y) "
        "or from a plant of ours driven by a test signal; print the model, its fit on estimation and "
        "validation data, the search (starts, spread of their costs), parameter uncertainty, what the data "
        "do not determine (with a better experiment) and an order comparison; write model.toml (a plant "
        "every verb accepts), fit.png, residuals.png, response.png (step and Bode with 99 % bands) and "
        "identify.json to --out.")
    p.add_argument("csv", nargs="?", default=None, help="CSV with a header; columns --time-col, --input-col, --output-col")
    p.add_argument("--max-rows", type=int, default=200_000, metavar="N",
                   help="refuse a CSV of more data rows (the fits' cost grows faster than the rows; decimate "
                   "long records) (default: 200000)")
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
    g.add_argument("--noise-std", type=float, default=0.0,
                   help="output noise standard deviation, as [sensor] noise_std (default 0)")
    g.add_argument("--seed", type=int, default=0, help="seed of the noise and the PRBS")
    g.add_argument("--quantum", type=float, default=None, help="output quantisation (default 0.01 mm for pneumatic)")
    g.add_argument("--prbs-bit", type=float, default=0.5, help="prbs: bit (clock) time, s (default 0.5)")
    g.add_argument("--prbs-order", type=int, default=7,
                   help="prbs: register order, period (2^order - 1) bits (default 7)")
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
    m.add_argument("--delay", default="auto",
                   help="input (dead) time in s, 'estimate', or 'auto': fit without a delay, and when the model "
                   "(or the recommended order) has right-half-plane zeros, compare all-pole models with an estimated "
                   "delay by BIC and take the better one, saying so (default auto)")
    m.add_argument("--initial-condition", choices=("zero", "estimate"), default="zero",
                   help="initial state of the model: zero (at rest, default) or estimated")
    m.add_argument("--orders", default=None,
                   help="orders to compare, as poles:zeros pairs (default 1:0,2:1,3:2,4:3,5:4 and the "
                   "requested --poles:--zeros); '' = none")
    c = p.add_argument_group("closed-loop data (a CSV taken under a known P or PI controller)")
    c.add_argument("--closed-loop", default=None, metavar="KP[:KI]",
                   help="the data were taken under u = KP e + KI int e, e = r - y: fit the plant through the "
                   "loop from the reference column (default: open-loop data)")
    c.add_argument("--reference-col", default="r", help="closed loop: reference column of the CSV (default r)")
    c.add_argument("--closed-loop-method", choices=("indirect", "direct"), default="indirect",
                   help="closed loop: indirect (fit r -> y through the known controller, consistent; default) "
                   "or direct (fit u -> y ignoring the loop, biased by the noise fed back)")
    p.add_argument("--out", default=None, help="output folder")
    p.add_argument("--json", action="store_true", help="print JSON")


def run_cli(args: argparse.Namespace, *, emit: Callable[[str], None], progress: Any) -> int:
    """Run ``aiactl identify``; returns the exit code."""
    from . import identify_run  # heavy (scipy.signal/.optimize/.stats): see the module docstring
    return identify_run.run_cli(args, emit=emit, progress=progress)
