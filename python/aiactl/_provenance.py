"""What produced a result: aiactl, Python, the libraries and the C compiler of the core.

:func:`versions` is shown by ``aiactl info`` and recorded in every ``run.json``
and result file a verb writes, so a number can be traced to the set-up that
computed it (``requirements.lock`` pins the libraries).
"""

from __future__ import annotations

import datetime as _dt
import functools
import importlib.metadata
import platform
import shlex
import sys
from typing import Any

from ._version import __version__

__all__ = ["LIBRARIES", "versions", "c_compiler", "run_info"]

#: Distributions whose versions are recorded (None when not installed).
LIBRARIES = ("numpy", "scipy", "matplotlib", "cffi", "pyarrow")


def c_compiler(build_info: str) -> str:
    """The compiler part of ``aia_build_info()`` ("aiactl X, aia_real = T, <compiler>")."""
    parts = build_info.split(", ", 2)
    return parts[2] if len(parts) == 3 else build_info


@functools.cache
def versions() -> dict[str, Any]:
    """Versions of aiactl, Python, :data:`LIBRARIES` and the C compiler of each core build.

    Returns
    -------
    dict
        ``aiactl``, ``python``, one entry per library, ``c_compiler`` (of the
        double build) and ``c_build`` (``aia_build_info()`` of each build).
    """
    from ._core import load  # the core needs cffi: loaded on first use
    out: dict[str, Any] = {"aiactl": __version__, "python": platform.python_version()}
    for name in LIBRARIES:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = None
    builds = {}
    for prec in ("double", "float"):
        core = load(prec)
        builds[prec] = core.ffi.string(core.lib.aia_build_info()).decode()
    out["c_compiler"] = c_compiler(builds["double"])
    out["c_build"] = builds
    return out


def run_info(command: str | None = None) -> dict[str, Any]:
    """The ``run.json`` record of a verb: command, UTC date, platform and :func:`versions`."""
    now = _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0)
    return {"aiactl_version": __version__,
            "command": command if command is not None else "aiactl " + shlex.join(sys.argv[1:]),
            "date": now.isoformat(), "platform": platform.platform(), "versions": versions()}
