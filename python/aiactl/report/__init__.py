"""Reports of experiments: tables, figures, report.md / report.html, in two steps.

:func:`build_document` makes every file's content (tables, figures, traces,
the report text) from the results and the verdicts it is given
(:mod:`aiactl.paper.verdicts` computes those); :func:`write_document` writes
them as a results folder, atomically (see :mod:`aiactl.report.writer`).
"""

from __future__ import annotations

from .writer import MARKER, Document, Written, build_document, setting_tables, write_document, write_results

__all__ = ["MARKER", "Document", "Written", "build_document", "write_document", "setting_tables", "write_results"]
