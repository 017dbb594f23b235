"""Shared fixture of the identify tests: no numpy/scipy warning may escape (issue 13, item 5).

Numerical warnings of numpy (overflow, invalid value) and scipy (BadCoefficients,
LinAlgWarning, OptimizeWarning) travel through the :mod:`warnings` module before they are
printed on stderr, so recording every warning during a test sees all of them.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterator

import pytest

_LIBRARY_PARTS = ("/numpy/", "/scipy/", "\\numpy\\", "\\scipy\\")
_NUMERICAL = ("RuntimeWarning", "BadCoefficients", "LinAlgWarning", "OptimizeWarning", "ComplexWarning",
              "IntegrationWarning")


def library_warnings(caught: list[warnings.WarningMessage]) -> list[str]:
    """The recorded warnings that come from numpy/scipy or are numerical ones."""
    return [f"{w.category.__name__}: {w.message} ({w.filename}:{w.lineno})" for w in caught
            if any(p in w.filename for p in _LIBRARY_PARTS) or w.category.__name__ in _NUMERICAL]


@pytest.fixture(autouse=True)
def no_library_warnings() -> Iterator[None]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        yield
    leaked = library_warnings(caught)
    assert not leaked, "numpy/scipy warnings escaped:\n" + "\n".join(leaked)
