"""``aiactl export``: a C header with a controller's parameters for firmware (:mod:`aiactl.embedded.export`)."""

from __future__ import annotations

import os
import re
import sys
import warnings
from typing import Any

from .._json import dumps
from ..errors import AiactlWarning
from ..embedded.export import export_header

__all__ = ["add_cli", "run_cli"]


def add_cli(subparsers: Any) -> None:
    """Add the ``export`` verb to an argparse subparsers object."""
    p = subparsers.add_parser(
        "export", help="write a C header with the controller's parameters for firmware",
        description="Write a C header with a static, validated aia_ctrl_config initialiser "
        "(and optionally an aia_fx_config for the fixed-point core) for firmware.")
    p.add_argument("--config", required=True, help="TOML with a [controller] table (e.g. written by `aiactl tune`)")
    p.add_argument("--out", default="aiactl_params.h", help="header to write (default aiactl_params.h)")
    p.add_argument("--dt", type=float, default=None, help="sample period, s (default: [simulation] dt of the file)")
    p.add_argument("--name", default="aia_params", help="C identifier of the initialiser (default aia_params)")
    p.add_argument("--fixed", action="store_true", help="also write the fixed-point (aia_fixed.h) initialiser")
    p.add_argument("--allow-unbounded", action="store_true",
                   help="export an adaptive controller without gain bounds or a controller without output limits")
    p.add_argument("--json", action="store_true", help="print JSON")


def run_cli(args: Any, *, emit: Any = print, progress: Any = None) -> int:
    """Run ``aiactl export``; returns the exit code (errors raise ConfigError)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", AiactlWarning)
        out = export_header(args.config, args.dt, args.out, name=args.name, fixed=args.fixed,
                            allow_unbounded=getattr(args, "allow_unbounded", False))
    for w in caught:
        if issubclass(w.category, AiactlWarning):
            sys.stderr.write(f"aiactl export: warning: {w.message}\n")
        else:
            warnings.showwarning(w.message, w.category, w.filename, w.lineno)
    text = out.read_text()
    sha = re.search(r'_SHA256 "([0-9a-f]{64})"', text)
    info = {"out": str(out), "name": args.name, "sha256": sha.group(1) if sha else None,
            "fixed": bool(args.fixed)}
    if getattr(args, "json", False):
        emit(dumps(info, "text", newline=False))
    else:
        via = f" (through the link to {os.path.realpath(out)})" if out.is_symlink() else ""
        emit(f"wrote {out}{via} ({args.name}, source SHA-256 {info['sha256']})")
    return 0
