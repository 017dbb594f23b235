"""aiactl.cli.stop: a first Ctrl-C that lands in a fork handler is not lost."""

from __future__ import annotations

import signal
import time

import pytest

from aiactl.cli import stop


def _frame_of(module: str, name: str) -> object:
    g: dict[str, object] = {"__name__": module}
    exec(compile(f"def {name}():\n    import sys\n    return sys._getframe()\n", module, "exec"), g)
    return g[name]()  # type: ignore[operator]


def test_a_signal_inside_an_at_fork_handler_is_delivered_again() -> None:
    frame = _frame_of("logging", "_releaseLock")
    with pytest.raises(KeyboardInterrupt):
        with stop.handling_stops("test"):
            try:
                stop._on_signal(signal.SIGINT, frame)  # raised there: printed as "Exception ignored", lost
            except KeyboardInterrupt:
                pytest.fail("raised inside the fork handler")
            assert not stop._STOPPING  # not counted as the first stop
            t0 = time.monotonic()
            while time.monotonic() - t0 < 5.0:  # delivered again, to this (the main) thread
                time.sleep(0.01)
    assert stop._STOPPING == [signal.SIGINT]
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    stop._STOPPING.clear()


def test_a_signal_elsewhere_raises_at_once() -> None:
    frame = _frame_of("aiactl.sweep", "run")
    with pytest.raises(KeyboardInterrupt):
        with stop.handling_stops("test"):
            stop._on_signal(signal.SIGINT, frame)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    stop._STOPPING.clear()
