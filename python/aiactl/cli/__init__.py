"""The ``aiactl`` command line: one module per verb, the table of verbs in :mod:`aiactl.cli.main`.

Verbs: ``simulate``, ``info``, ``run``, ``reproduce``, ``tune``, ``identify``,
``export``, ``sweep``.  Exit codes: 0 ok, 1 failure, 2 bad input (the message
names the file, line or field; no traceback).  ``--json`` prints
machine-readable JSON; progress goes to stderr (:mod:`aiactl.cli.progress`).
"""

from __future__ import annotations

import warnings
from typing import Any

from .main import VERBS, build_parser, main
from .progress import Progress

__all__ = ["main", "build_parser", "VERBS", "Progress"]

_MOVED = {"load_run_config": "aiactl.runfile", "run_config_toml": "aiactl.runfile", "reference_csv": "aiactl.runfile",
          "json_text": "aiactl._json (dumps)", "sim_inputs": "aiactl.cli.sim_options"}


def __getattr__(name: str) -> Any:
    # deprecated aliases (one release) of what aiactl/cli.py used to hold
    if name not in _MOVED:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    warnings.warn(f"aiactl.cli.{name} moved to {_MOVED[name]}; the old name goes in the next release",
                  DeprecationWarning, stacklevel=2)
    from .. import _json, runfile
    from . import sim_options
    if name == "json_text":
        return lambda obj: _json.dumps(obj, "text", newline=False)
    return getattr(sim_options if name == "sim_inputs" else runfile, name)
