"""Experiment files and their runs: :mod:`~aiactl.experiment.schema` (the format, loading,
validation), :mod:`~aiactl.experiment.runner` (the batch runs, sweeps and grid),
:mod:`~aiactl.experiment.results` (rows of metrics) and :mod:`~aiactl.experiment.formatting`
(the printed table).  The names below are the public ones; ``aiactl run FILE`` is
:mod:`aiactl.cli.run`.
"""

from __future__ import annotations

from .formatting import format_rows
from .results import (GridResult, Row, SettingResult, Variant, row_from_response, row_from_summary,
                      rows_from_responses)
from .runner import run_experiment, run_grid, stage_count
from .schema import (ESS_DEFINITIONS, SETTINGS, USER_SETTING, ControllerEntry, Experiment, GridSpec, PaperRow,
                     QuickSpec, SensitivitySpec, experiments_dir, list_experiments, load_experiment,
                     parse_experiment)

__all__ = [
    "SETTINGS", "USER_SETTING", "ESS_DEFINITIONS", "PaperRow", "ControllerEntry", "SensitivitySpec", "GridSpec",
    "QuickSpec", "Experiment", "Row", "Variant", "GridResult", "SettingResult", "load_experiment",
    "parse_experiment", "experiments_dir", "list_experiments", "run_experiment", "run_grid", "stage_count",
    "rows_from_responses", "row_from_response", "row_from_summary", "format_rows",
]
