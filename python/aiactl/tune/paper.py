"""Deprecated: Table 3 of the paper moved to :mod:`aiactl.paper.table3` (removed in the next release).

``table3_verdicts`` is now :func:`aiactl.paper.table3.os_reduction_verdicts`
(the abstract's overshoot reductions), ``PAPER_TABLE3`` and
``PAPER_OS_REDUCTION`` are in :mod:`aiactl.paper.numbers` (keys ``ts``,
``os``, ``ess``), and the set-ups come from the experiment files
(:func:`aiactl.paper.table3.setting_setup`).
"""

from __future__ import annotations

import warnings

from ..paper.numbers import PAPER_OS_REDUCTION, PAPER_TABLE3
from ..paper.table3 import (TABLE3_BOUNDS, evaluate_rows, format_table3, nonl_row, run_table3, setting_setup,
                            setup_from_experiment, table3)
from ..paper.table3 import os_reduction_verdicts as table3_verdicts

__all__ = ["PAPER_TABLE3", "PAPER_OS_REDUCTION", "TABLE3_BOUNDS", "evaluate_rows", "format_table3", "nonl_row",
           "run_table3", "setting_setup", "setup_from_experiment", "table3", "table3_verdicts"]

warnings.warn("aiactl.tune.paper moved to aiactl.paper.table3 (and aiactl.paper.numbers); "
              "the old module goes in the next release", DeprecationWarning, stacklevel=2)
