"""Deprecated: the C header export moved to :mod:`aiactl.embedded.export` (removed in the next release)."""

from __future__ import annotations

import warnings

from .embedded.export import (ENUM_NAMES, c_real_literal, check_c_name, config_fields, config_initializer,
                              export_header, fixed_config_fields, fixed_supported, render_header)

__all__ = ["export_header", "render_header", "c_real_literal", "config_fields", "config_initializer",
           "fixed_config_fields", "fixed_supported", "check_c_name", "ENUM_NAMES"]

warnings.warn("aiactl.export moved to aiactl.embedded.export; the old module goes in the next release",
              DeprecationWarning, stacklevel=2)
