"""Deprecated: ``aiactl identify`` is :mod:`aiactl.cli.identify`; the open-loop data generation
:func:`aiactl.ident.opendata.plant_data` (and :func:`aiactl.simulate.open_loop`).  This alias
goes in the next release."""

from __future__ import annotations

import warnings

from ..simulate import open_loop
from .opendata import plant_data

__all__ = ["plant_data", "open_loop"]

warnings.warn("aiactl.ident.cli moved: plant_data is aiactl.ident.opendata.plant_data, open_loop "
              "aiactl.simulate.open_loop; the old module goes in the next release", DeprecationWarning, stacklevel=2)
