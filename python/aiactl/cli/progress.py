"""Progress of a verb, on stderr: a tqdm bar on a terminal, one status line per stage off one.

Every verb receives :class:`Progress` as its ``progress(total, desc)`` factory;
library functions that report progress take such a factory (or a callback) and
never draw anything themselves.  ``AIACTL_NO_PROGRESS=1`` silences the bar
(status lines off a terminal are kept: they are the log of a batch job).
"""

from __future__ import annotations

import os
import sys
import time
from typing import Any

from tqdm import tqdm

__all__ = ["Progress", "ChunkProgress", "emit"]


def emit(text: str) -> None:
    """Write one result line (or block) to stdout, newline-terminated."""
    sys.stdout.write(text if text.endswith("\n") else text + "\n")


class Progress:
    """Progress of `total` units of work on stderr.

    On a terminal a tqdm bar (units done, elapsed time, estimated remaining
    time, the current stage after the bar); off a terminal one line per stage
    (``desc: stage (n/total, 1.2 s)``) whenever the stage text changes, so
    logs show where the time went without carriage-return noise.

    Parameters
    ----------
    total : int
        Number of units of work.
    desc : str
        Label (e.g. the verb).

    Examples
    --------
    >>> bar = Progress(2, "demo")
    >>> bar.update(1, "first half")
    >>> bar.update(1, "second half")
    >>> bar.close()
    >>> bar.n
    2
    """

    def __init__(self, total: int, desc: str = "") -> None:
        self.total = max(int(total), 1)
        self.desc = desc
        self.n = 0
        self.postfix = ""
        self._t0 = time.perf_counter()
        self._tty = sys.stderr.isatty()
        self._quiet = bool(os.environ.get("AIACTL_NO_PROGRESS"))
        self._bar: Any = None
        if self._tty and not self._quiet:
            self._bar = tqdm(total=self.total, desc=desc, file=sys.stderr, leave=True, dynamic_ncols=True,
                             bar_format="{desc} {percentage:3.0f}%|{bar}| {n_fmt}/{total_fmt} "
                                        "[{elapsed}<{remaining}] {postfix}")

    def stage(self, text: str) -> None:
        """Name the work under way without advancing (e.g. before a long step)."""
        self._set(text)

    def update(self, n: int = 1, postfix: str | None = None) -> None:
        """Advance by `n` units; `postfix` names the stage that follows (or that just ended)."""
        step = min(self.n + int(n), self.total) - self.n
        self.n += step
        if self._bar is not None and step:
            self._bar.update(step)
        if postfix is not None:
            self._set(postfix)

    def _set(self, text: str) -> None:
        if text == self.postfix:
            return
        self.postfix = text
        if self._bar is not None:
            self._bar.set_postfix_str(text, refresh=True)
        elif not self._tty and text:
            el = time.perf_counter() - self._t0
            sys.stderr.write(f"{self.desc}: {text} ({self.n}/{self.total}, {el:.1f} s)\n")
            sys.stderr.flush()

    def close(self) -> None:
        """Finish the bar (or write the closing status line)."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        elif not self._tty and self.n >= self.total:  # no "done" for work that stopped or was refused
            el = time.perf_counter() - self._t0
            sys.stderr.write(f"{self.desc}: done ({self.n}/{self.total}, {el:.1f} s)\n")
            sys.stderr.flush()


class ChunkProgress:
    """Progress of a sweep on stderr: a tqdm bar on a terminal, else one status line per chunk.

    Called by :func:`aiactl.sweep.run` as ``progress(done, total, chunk, seconds)``.

    Parameters
    ----------
    total : int
        Number of runs.
    desc : str
        Label.

    Examples
    --------
    >>> bar = ChunkProgress(10, "demo")
    >>> bar.close()
    """

    def __init__(self, total: int, desc: str) -> None:
        self.total = total
        self.t0 = time.perf_counter()
        self.first: int | None = None
        self.tty = sys.stderr.isatty() and not os.environ.get("AIACTL_NO_PROGRESS")
        self.bar = tqdm(total=total, desc=desc, unit="run", file=sys.stderr, dynamic_ncols=True) if self.tty else None

    def __call__(self, done: int, total: int, chunk: int, secs: float) -> None:
        if self.first is None:
            self.first = done - 0
        if self.bar is not None:
            self.bar.update(done - self.bar.n)
            return
        el = time.perf_counter() - self.t0
        rate = done / el if el > 0 else 0.0
        left = (total - done) / rate if rate > 0 else float("nan")
        sys.stderr.write(f"sweep: chunk {chunk} done in {secs:.2f} s; {done}/{total} runs, "
                         f"{rate:.0f} runs/s, {left:.0f} s left\n")
        sys.stderr.flush()

    def write(self, text: str) -> None:
        """A line of text on stderr (above the bar on a terminal)."""
        if self.bar is not None:
            self.bar.write(text, file=sys.stderr)
        else:
            sys.stderr.write(text + "\n")
            sys.stderr.flush()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
