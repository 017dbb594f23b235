"""``aiactl hil``: the PIL experiment against a board on a serial port, running the same firmware."""

from __future__ import annotations

import argparse
from typing import Any, Callable

from ..errors import ConfigError
from ..link import Link, LinkError
from .pil import _inputs, add_common, experiment

__all__ = ["add_cli", "run_cli"]


def add_cli(sub: Any) -> None:
    """Register the ``hil`` verb."""
    p = sub.add_parser(
        "hil", help="the closed loop with the controller on a board over a serial port",
        description="Close the loop sample by sample between the host's plant and a board running the PIL "
        "firmware (aiactl pil builds it; embedded/link/ with the board's pil_port.h), over the wire protocol "
        "on a serial port (a USB CDC device, a pseudo-terminal, a pyserial URL). The same report and files "
        "as aiactl pil; the arithmetic (float or fixed point) is the firmware's.")
    p.add_argument("--port", required=True, help="serial device or pyserial URL (/dev/ttyACM0, socket://host:port)")
    p.add_argument("--baud", type=int, default=921600, help="line speed (a pty ignores it)")
    add_common(p)


def run_cli(args: argparse.Namespace, *, emit: Callable[[str], None], progress: Any) -> int:
    """Run ``aiactl hil``; returns the exit code."""
    inp = _inputs(args)
    with open_port(args.port, args.baud, args.timeout) as link:
        return experiment(inp, link, args, fw=None, emit=emit, verb="hil", fixed=None)


def open_port(port: str, baud: int, timeout: float) -> Link:
    """The link on --port; a port that cannot be opened is bad input (exit 2), naming the flag."""
    try:
        return Link(port, baudrate=baud, timeout=timeout)
    except LinkError as exc:
        raise ConfigError(f"--port {port}: {exc}") from exc
