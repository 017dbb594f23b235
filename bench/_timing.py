"""Timing shared by the benchmark scripts (run as ``python bench/X.py``: this folder is on sys.path)."""

from __future__ import annotations

import statistics
import time
from typing import Callable


def median_time(fn: Callable[[], object], repeat: int, clock: Callable[[], float] = time.perf_counter) -> float:
    """Median time of `repeat` calls of fn(), s: wall time, or `clock` (time.thread_time: CPU time)."""
    ts = []
    for _ in range(repeat):
        t0 = clock()
        fn()
        ts.append(clock() - t0)
    return statistics.median(ts)
