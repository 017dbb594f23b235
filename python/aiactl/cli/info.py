"""``aiactl info``: the version, the libraries and the two builds of the C core."""

from __future__ import annotations

import argparse
import sys
from typing import Any, Callable

from .._core import load
from .._json import dumps
from .._provenance import LIBRARIES, versions
from .._version import __version__

__all__ = ["add_cli", "run_cli"]


def add_cli(sub: Any) -> None:
    """Register the ``info`` verb."""
    p = sub.add_parser("info", help="version and build options", description="Version and build options of the C core.")
    p.add_argument("--json", action="store_true", help="print JSON")


def run_cli(args: argparse.Namespace, *, emit: Callable[[str], None], progress: Any) -> int:
    """Run ``aiactl info``; returns the exit code."""
    v = versions()
    info: dict[str, Any] = {"version": __version__, "python": sys.version.split()[0],
                            "libraries": {k: v[k] for k in LIBRARIES}, "c_compiler": v["c_compiler"]}
    for prec in ("double", "float"):
        core = load(prec)
        info[prec] = {"build": core.ffi.string(core.lib.aia_build_info()).decode(),
                      "sizeof_real": core.lib.aia_real_size(), "max_order": core.max_order,
                      "library": core.path}
    if args.json:
        emit(dumps(info, "text", newline=False))
    else:
        emit(f"aiactl {info['version']} (Python {info['python']})")
        emit("  " + ", ".join(f"{k} {ver or 'not installed'}" for k, ver in info["libraries"].items()))
        emit(f"  C compiler: {info['c_compiler']}")
        for prec in ("double", "float"):
            d = info[prec]
            emit(f"  {prec:6s}: {d['build']}; AIA_MAX_ORDER = {d['max_order']}; {d['library']}")
    return 0
