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
import sys
import threading
import warnings
from types import ModuleType
from typing import Any, Sequence

from .._version import __version__
from ..errors import ConfigError
from . import analyze, designmap, export, hil, identify, info, pil, record, reproduce, run, simulate, sweep, tune
from . import tuner as tuner_verb
from .progress import Progress, emit
from .stop import Terminated, handling_stops, rearm

__all__ = ["main", "build_parser", "VERBS"]

#: verb name -> module with add_cli and run_cli, in --help order
VERBS: dict[str, ModuleType] = {
    "simulate": simulate, "info": info, "run": run, "reproduce": reproduce, "tune": tune,
    "identify": identify, "export": export, "sweep": sweep,
    "analyze": analyze, "pil": pil, "hil": hil, "record": record,
    "tuner": tuner_verb,
    "designmap": designmap,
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
    wrapped = _Subparsers(sub)
    parser.set_defaults(_verb_parsers=wrapped.parsers)
    for name, mod in VERBS.items():
        mod.add_cli(wrapped)
        handlers[name] = lambda a, m=mod: m.run_cli(a, emit=emit, progress=Progress)
    return parser, handlers


class _Subparsers:
    """The subparsers object, giving every verb's parser the help formatter that shows defaults, and
    no abbreviated flags (a prefix such as ``--noise`` is refused, not read as ``--noise-std``: a flag
    is spelled as the glossary of docs/architecture.md has it)."""

    def __init__(self, sub: Any) -> None:
        self._sub = sub
        self.parsers: dict[str, argparse.ArgumentParser] = {}

    def add_parser(self, name: str, **kw: Any) -> argparse.ArgumentParser:
        kw.setdefault("formatter_class", _DefaultsHelp)
        kw.setdefault("allow_abbrev", False)
        p = self._sub.add_parser(name, **kw)
        self.parsers[name] = p
        return p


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
    args, extra = parser.parse_known_args(argv)
    if extra:  # a misspelled flag: the verb's usage, not the top-level one
        verb_parser = getattr(args, "_verb_parsers", {}).get(args.verb, parser)
        verb_parser.error(f"unrecognized arguments: {' '.join(extra)}")
    if not args.verb:
        parser.print_help()
        return 2
    with handling_stops(args.verb), warnings.catch_warnings():
        if not os.environ.get("AIACTL_DEBUG"):
            # NumPy's floating-point RuntimeWarnings are not messages for a user: every verb checks its
            # results itself and says what went wrong (AIACTL_DEBUG=1 shows them)
            warnings.simplefilter("ignore", RuntimeWarning)
        code = _dispatch(handlers[args.verb], args)
    if code in (130, 143) and threading.current_thread() is threading.main_thread() and (
            argv is None or _stray_threads()):
        # stopped: the process ends now.  A C call may still run in a worker thread (it cannot be
        # interrupted, and the interpreter would wait for it at exit; its result is dropped), and
        # the interpreter's own finalisation (libraries' exit handlers, the signal handlers reset
        # to the default) would leave a further Ctrl-C a window to kill the process mid-way
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    return code


def _stray_threads() -> bool:
    return any(t.is_alive() and not t.daemon for t in threading.enumerate() if t is not threading.current_thread())


def _dispatch(handler: Any, args: argparse.Namespace) -> int:
    try:
        return int(handler(args) or 0)
    except ConfigError as exc:
        sys.stderr.write(f"aiactl {args.verb}: error: {exc}\n")
        return 2
    except KeyboardInterrupt as exc:
        rearm()
        sys.stderr.write(f"aiactl {args.verb}: interrupted; {getattr(exc, 'written', 'nothing was written')}\n")
        return 130
    except Terminated as exc:
        rearm()
        sys.stderr.write(f"aiactl {args.verb}: terminated; {getattr(exc, 'written', 'nothing was written')}\n")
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
