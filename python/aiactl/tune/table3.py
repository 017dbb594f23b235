"""Deprecated: the Table 3 rows of the reproduction are :func:`aiactl.paper.table3.table3_rows`
(removed in the next release)."""

from __future__ import annotations

import warnings

from ..paper.table3 import SUPPORTED_SETTINGS
from ..paper.table3 import table3_rows as table3

__all__ = ["table3", "SUPPORTED_SETTINGS"]

warnings.warn("aiactl.tune.table3 moved to aiactl.paper.table3 (table3_rows); "
              "the old module goes in the next release", DeprecationWarning, stacklevel=2)
