"""How a verb stops on Ctrl-C (SIGINT) and SIGTERM.

The first signal raises in the main thread (``KeyboardInterrupt``, :class:`Terminated`): the verb
cleans up (workers stopped, staging folders removed) and the dispatcher says what is on disk.  A
second signal while that runs ends the process at once (exit 130 or 143) after one line: the
cleaning up is then left undone, which is safe (workers watch their parent and exit, a lock
whose holder is gone is stale, temporary files are removed by the next run).
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
from typing import Any, Callable, Iterator

__all__ = ["Terminated", "handling_stops", "stop_hint", "rearm"]

_HINT: list[Callable[[], str]] = []
_VERB: list[str] = []
_STOPPING: list[int] = []


class Terminated(BaseException):
    """SIGTERM received (raised in the main thread, so that output folders are cleaned up)."""


def stop_hint(fn: Callable[[], str]) -> None:
    """Register what a second signal should report as written (replaces the previous one)."""
    _HINT[:] = [fn]


def _second(signum: int) -> None:
    code = 130 if signum == signal.SIGINT else 143
    verb = _VERB[0] if _VERB else ""
    what = "nothing was written"
    if _HINT:
        try:
            what = _HINT[0]()
        except Exception:  # noqa: BLE001 - the process ends now whatever happens
            what = "see the output folder"
    with contextlib.suppress(Exception):
        sys.stderr.write(f"\naiactl {verb}: {'interrupted' if code == 130 else 'terminated'} again: stopped at "
                         f"once; {what}\n")
        sys.stderr.flush()
    os._exit(code)


#: Python functions run by ``os.fork`` around a fork (``os.register_at_fork``): an exception raised
#: in them is printed as "Exception ignored" with a traceback and lost, so a first signal that
#: lands there is delivered again 20 ms later instead.
_AT_FORK = {("logging", "_acquireLock"), ("logging", "_releaseLock"), ("logging", "_at_fork_reinit"),
            ("threading", "_after_fork"), ("random", "_inst_at_fork"), ("multiprocessing.util", "_run_after_forkers")}


def _in_at_fork(frame: Any) -> bool:
    return frame is not None and (frame.f_globals.get("__name__"), frame.f_code.co_name) in _AT_FORK


def _on_signal(signum: int, frame: Any) -> None:
    if _STOPPING:
        _second(signum)
    if _in_at_fork(frame):
        threading.Timer(0.02, os.kill, (os.getpid(), signum)).start()
        return
    _STOPPING.append(signum)
    if signum == signal.SIGINT:
        raise KeyboardInterrupt()
    raise Terminated()


def rearm() -> None:
    """After a first stop: make sure a further signal ends the process at once (a library, Dask's
    LocalCluster for one, may have put its own handler in place meanwhile)."""
    if not _STOPPING:
        _STOPPING.append(0)
    if threading.current_thread() is threading.main_thread():
        for s in (signal.SIGINT, signal.SIGTERM):
            signal.signal(s, _on_signal)


@contextlib.contextmanager
def handling_stops(verb: str) -> Iterator[None]:
    """SIGINT and SIGTERM handled as this module describes, for the duration of a verb (main thread
    only; elsewhere nothing changes)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _VERB[:] = [verb]
    _HINT.clear()
    _STOPPING.clear()
    old = {s: signal.signal(s, _on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        if not _STOPPING:
            for s, h in old.items():
                signal.signal(s, h)
            _HINT.clear()
        else:  # after a stop the process is ending: a further signal still ends it at once
            rearm()
