"""Deprecated: the golden vectors moved to :mod:`aiactl.embedded.golden` (removed in the next release).

``python -m aiactl.golden`` still runs ``python -m aiactl.embedded.golden``.
"""

from __future__ import annotations

import sys
import warnings

from .embedded.golden import (DOUBLE_ABS_BOUND, DOUBLE_REL_BOUND, GV_ADAPT, GV_CMP_DOUBLE, GV_FIXED, GV_PID,
                              GoldenCase, GoldenVector, cases_json, closed_loop_inputs, default_cases,
                              double_bound_ok, generate, main, render_header, run_case, run_fixed_case,
                              write_header)

__all__ = ["GoldenCase", "GoldenVector", "default_cases", "closed_loop_inputs", "run_case", "run_fixed_case",
           "generate", "render_header", "write_header", "cases_json", "double_bound_ok", "DOUBLE_REL_BOUND",
           "DOUBLE_ABS_BOUND", "GV_CMP_DOUBLE", "GV_FIXED", "GV_PID", "GV_ADAPT", "main"]

warnings.warn("aiactl.golden moved to aiactl.embedded.golden; the old module goes in the next release",
              DeprecationWarning, stacklevel=2)

if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
