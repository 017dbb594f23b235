"""``aiactl tuner``: the interactive tuner's page on a local web server (:mod:`aiactl.tuner`)."""

from __future__ import annotations

import argparse
import sys
from typing import Any, Callable

from ..errors import ConfigError

__all__ = ["add_cli", "run_cli"]


def add_cli(sub: Any) -> None:
    """Register the ``tuner`` verb."""
    p = sub.add_parser("tuner", help="interactive tuner in the browser",
                       description="Serve the interactive tuner on 127.0.0.1 (a free port unless --port): "
                       "plant, controller, reference and sensor widgets, live response, metrics beside a "
                       "pinned baseline, margins and Bode, a robustness envelope, PSO, TOML and header "
                       "export.  Needs the tuner extra: pip install 'aiactl[tuner]'.  Ctrl-C stops it.")
    p.add_argument("config", nargs="?", default=None,
                   help="single-run TOML (as `aiactl simulate --config` reads) or plant TOML to start from "
                   "(default: the paper's plant and PI)")
    p.add_argument("--port", type=int, default=0, help="TCP port (default 0: a free one)")
    p.add_argument("--no-browser", action="store_true", help="do not open a browser, only print the address")


def run_cli(args: argparse.Namespace, *, emit: Callable[[str], None], progress: Any) -> int:
    """Run ``aiactl tuner`` until Ctrl-C or SIGTERM; returns the exit code."""
    if not 0 <= args.port <= 65535:
        raise ConfigError(f"--port must be in 0..65535, got {args.port}")
    try:
        import panel  # noqa: F401
        import bokeh  # noqa: F401
    except ImportError:
        from ..tuner import MISSING
        raise ConfigError(MISSING) from None
    from ..tuner import engine, serve
    start = engine.setup_from_file(args.config) if args.config else None  # a bad file: exit 2 before serving

    def ready(url: str) -> None:
        sys.stderr.write(f"aiactl tuner: serving {url} (Ctrl-C stops)\n")
        sys.stderr.flush()

    from .stop import Terminated
    try:
        serve(start, port=args.port, show=not args.no_browser, ready=ready)
    except (KeyboardInterrupt, Terminated):  # Ctrl-C or SIGTERM: the normal end of a server
        sys.stderr.write("aiactl tuner: stopped\n")
    except OSError as exc:
        raise ConfigError(f"cannot listen on 127.0.0.1:{args.port}: {exc.strerror or exc}") from None
    return 0
