"""The package is typed (it ships ``py.typed``) and ``mypy python/aiactl`` passes with the
settings of ``[tool.mypy]`` in pyproject.toml (strictness: docs/contributing.md, "Types")."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import aiactl

ROOT = Path(__file__).resolve().parents[1]


def test_the_package_ships_py_typed():
    assert (Path(aiactl.__file__).parent / "py.typed").is_file()
    assert (ROOT / "python" / "aiactl" / "py.typed").is_file()


def test_mypy_passes_on_the_package():
    out = subprocess.run([sys.executable, "-m", "mypy", "--config-file", str(ROOT / "pyproject.toml"),
                          str(ROOT / "python" / "aiactl")], capture_output=True, text=True, cwd=ROOT,
                         timeout=900)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "Success: no issues found" in out.stdout
