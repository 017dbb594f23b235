"""Fixtures shared by test files."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))


@pytest.fixture(scope="session")
def chromium() -> str:
    """Debian's chromium (and its driver), installed with apt-get when missing and root
    (tools/tuner_browser.py); a test that needs it fails under CI or AIACTL_REQUIRE_BROWSER and
    is skipped for a developer who is not root."""
    import tuner_browser as tb

    why = tb.ensure_chromium()
    if why:
        if os.environ.get("CI") or os.environ.get("AIACTL_REQUIRE_BROWSER"):
            pytest.fail(why)
        pytest.skip(why)
    exe = tb.find_exe(tb.CHROMIUM_CANDIDATES, "chromium")
    assert exe is not None
    return exe
