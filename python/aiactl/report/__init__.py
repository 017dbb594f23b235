"""Reports of experiments: tables, figures, verdicts, report.md / report.html.

:func:`write_results` writes a results folder atomically (see
:mod:`aiactl.report.writer`); :mod:`aiactl.report.verdicts` computes the
verdicts on the paper's claims from the numbers.
"""

from __future__ import annotations

from .writer import MARKER, Written, setting_tables, write_results

__all__ = ["MARKER", "Written", "setting_tables", "write_results"]
