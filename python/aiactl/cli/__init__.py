"""The ``aiactl`` command line: one module per verb, the table of verbs in :mod:`aiactl.cli.main`.

Verbs: ``simulate``, ``info``, ``run``, ``reproduce``, ``tune``, ``identify``,
``export``, ``sweep``.  Exit codes: 0 ok, 1 failure, 2 bad input (the message
names the file, line or field; no traceback).  ``--json`` prints
machine-readable JSON; progress goes to stderr (:mod:`aiactl.cli.progress`).
"""

from __future__ import annotations

from .main import VERBS, build_parser, main
from .progress import Progress

__all__ = ["main", "build_parser", "VERBS", "Progress"]
