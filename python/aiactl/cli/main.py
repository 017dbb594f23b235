"""The ``aiactl`` command: the parser built from the table of verbs, and the dispatcher.

Each verb is a module of this package with ``add_cli(subparsers)`` (registers
its sub-parser) and ``run_cli(args, *, emit, progress) -> int`` (runs it).
:data:`VERBS` lists them, in the order ``aiactl --help`` shows them.  The
dispatcher turns every failure into an exit code and one message on stderr:
0 ok, 1 failure, 2 bad input (the message names the file, line or field; no
traceback), 130 interrupted, 143 terminated.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
from types import ModuleType
from typing import Any, Sequence

from .._version import __version__
from ..errors import ConfigError
from . import export, identify, info, reproduce, run, simulate, sweep, tune
from .progress import Progress, emit

__all__ = ["main", "build_parser", "VERBS"]

#: verb name -> module with add_cli and run_cli, in --help order
VERBS: dict[str, ModuleType] = {
    "simulate": simulate, "info": info, "run": run, "reproduce": reproduce, "tune": tune,
    "identify": identify, "export": export, "sweep": sweep,
}


class _DefaultsHelp(argparse.HelpFormatter):
    """Help that states every default: ``(default: X)`` added where the text does not give it."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if "default" in text or action.default is argparse.SUPPRESS or action.nargs == 0 \
                or isinstance(action, (argparse._HelpAction, argparse._VersionAction)):
            return text
        if action.option_strings or action.nargs in (argparse.OPTIONAL, argparse.ZERO_OR_MORE):
            shown = "none" if action.default is None else "%(default)s"
            return f"{text} (default: {shown})"
        return text


def build_parser() -> tuple[argparse.ArgumentParser, dict[str, Any]]:
    """The argument parser and a map verb -> handler ``handler(args) -> exit code``.

    Returns
    -------
    parser : argparse.ArgumentParser
    handlers : dict
        Verb name -> callable taking the parsed arguments.

    Examples
    --------
    >>> parser, handlers = build_parser()
    >>> sorted(handlers) == sorted(VERBS)
    True
    """
    parser = argparse.ArgumentParser(
        prog="aiactl", formatter_class=_DefaultsHelp,
        description="Adaptive-interaction (AIA) PI control of pneumatic actuators: "
        "simulate, reproduce the paper, tune, identify, export to firmware.")
    parser.add_argument("--version", action="version", version=f"aiactl {__version__}")
    sub = parser.add_subparsers(dest="verb", metavar="VERB")
    handlers: dict[str, Any] = {}
    for name, mod in VERBS.items():
        mod.add_cli(_Subparsers(sub))
        handlers[name] = lambda a, m=mod: m.run_cli(a, emit=emit, progress=Progress)
    return parser, handlers


class _Subparsers:
    """The subparsers object, giving every verb's parser the help formatter that shows defaults, and
    no abbreviated flags (a prefix such as ``--noise`` is refused, not read as ``--noise-std``: a flag
    is spelled as the glossary of docs/architecture.md has it)."""

    def __init__(self, sub: Any) -> None:
        self._sub = sub

    def add_parser(self, name: str, **kw: Any) -> argparse.ArgumentParser:
        kw.setdefault("formatter_class", _DefaultsHelp)
        kw.setdefault("allow_abbrev", False)
        return self._sub.add_parser(name, **kw)


class Terminated(BaseException):
    """SIGTERM received (raised in the main thread, so that output folders are cleaned up)."""


def _on_sigterm(signum: int, frame: Any) -> None:
    raise Terminated()


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``aiactl`` command; returns the exit code.

    Exit codes: 0 ok, 1 failure, 2 bad input, 130 interrupted (Ctrl-C),
    143 terminated (SIGTERM); an interrupted run leaves no staging folder and
    any earlier output folder as it was.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments after ``aiactl`` (default: ``sys.argv[1:]``).

    Returns
    -------
    int

    Examples
    --------
    >>> main(["--version"])  # doctest: +SKIP
    aiactl 0.1.0
    """
    os.environ.setdefault("MPLBACKEND", "Agg")  # the command line only writes image files
    parser, handlers = build_parser()
    args = parser.parse_args(argv)
    if not args.verb:
        parser.print_help()
        return 2
    old_term = None
    if threading.current_thread() is threading.main_thread():  # only it may install handlers
        old_term = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        return _dispatch(handlers[args.verb], args)
    finally:
        if old_term is not None:
            signal.signal(signal.SIGTERM, old_term)


def _dispatch(handler: Any, args: argparse.Namespace) -> int:
    try:
        return int(handler(args) or 0)
    except ConfigError as exc:
        sys.stderr.write(f"aiactl {args.verb}: error: {exc}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write(f"aiactl {args.verb}: interrupted; nothing was written\n")
        return 130
    except Terminated:
        sys.stderr.write(f"aiactl {args.verb}: terminated; nothing was written\n")
        return 143
    except OSError as exc:
        # almost always a path given on the command line (missing, unwritable, a folder, a full disk)
        where = f" {exc.filename}" if getattr(exc, "filename", None) else ""
        sys.stderr.write(f"aiactl {args.verb}: error: cannot use{where}: {exc.strerror or exc}; "
                         "nothing was written\n")
        return 2
    except RecursionError:
        sys.stderr.write(f"aiactl {args.verb}: error: the input is nested too deeply\n")
        return 2
    except MemoryError:
        sys.stderr.write(f"aiactl {args.verb}: error: not enough memory for this run; "
                         "shorten t_end, enlarge dt or run fewer configurations\n")
        return 2
    except Exception as exc:  # noqa: BLE001 - the CLI never shows a traceback
        if os.environ.get("AIACTL_DEBUG"):
            raise
        sys.stderr.write(f"aiactl {args.verb}: failed: {type(exc).__name__}: {exc} "
                         "(set AIACTL_DEBUG=1 for a traceback)\n")
        return 1
