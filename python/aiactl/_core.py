"""cffi binding of the aiactl C core (ABI mode, the shared library in the package).

The declarations are generated at build time from the public headers by the C
preprocessor (see CMakeLists.txt), so they cannot drift from them; the tests
check that the loaded library's ``aia_real`` matches the declarations.
"""

from __future__ import annotations

import functools
import importlib.util
import os

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from .errors import ConfigError, CoreError

__all__ = ["Core", "load", "check"]

Precision = Literal["double", "float"]

_LIBNAMES = {
    "double": ("libaiactl_core.so", "libaiactl_core.dylib", "aiactl_core.dll"),
    "float": ("libaiactl_core_f32.so", "libaiactl_core_f32.dylib", "aiactl_core_f32.dll"),
}


@dataclass(frozen=True)
class Core:
    """A loaded C core: its cffi ``ffi`` and ``lib``, precision and NumPy dtype."""

    ffi: Any
    lib: Any
    precision: str
    dtype: np.dtype
    path: str

    @property
    def real(self) -> str:
        """C name of the scalar type ("double" or "float")."""
        return "float" if self.precision == "float" else "double"

    @property
    def max_order(self) -> int:
        """AIA_MAX_ORDER of this build."""
        return len(self.ffi.new("aia_lss *").B)

    def message(self, status: int) -> str:
        """Text of a status code."""
        return self.ffi.string(self.lib.aia_status_message(status)).decode()

    def ptr(self, arr: np.ndarray) -> Any:
        """A ``aia_real *`` view of a contiguous array of this core's dtype."""
        if arr.dtype != self.dtype or not arr.flags.c_contiguous:
            raise TypeError(f"need a C-contiguous {self.dtype} array, got {arr.dtype}")
        return self.ffi.cast(f"{self.real} *", self.ffi.from_buffer(arr))


def _search_dirs() -> list[Path]:
    env = os.environ.get("AIACTL_LIB_DIR")
    dirs = [Path(env)] if env else []
    dirs.append(Path(__file__).resolve().parent)
    return dirs


def load(precision: Precision = "double") -> Core:
    """Load the C core of the given precision (cached).

    Parameters
    ----------
    precision : {"double", "float"}
        ``aia_real`` of the library to load; both are installed with the package.

    Returns
    -------
    Core

    Raises
    ------
    ConfigError
        If `precision` is not "double" or "float".
    CoreError
        If the shared library or its declarations cannot be found.
    """
    if precision not in _LIBNAMES:
        raise ConfigError(f"precision must be 'double' or 'float', got {precision!r}")
    return _load(precision)


def _ffi_module(path: Path) -> Any:
    """The ``ffi`` of cffi's out-of-line module built next to the cdef (``core/cffi/emit_ffi.py``),
    or None when it is missing or does not load (the cdef is parsed instead).

    Its type tables are precompiled: loading it takes milliseconds, and resolving a type
    by name (``ffi.new("aia_plant[]", n)``) needs no C parser, where ``cffi.FFI().cdef``
    parses every declaration with pycparser and every new type string again.
    """
    if not path.is_file():
        return None
    spec = importlib.util.spec_from_file_location(f"aiactl._ffi_{path.stem}_{abs(hash(str(path)))}", path)
    if spec is None or spec.loader is None:
        return None
    try:
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        return mod.ffi
    except Exception:  # a module of another cffi version: the cdef still works
        return None


@functools.cache
def _load(precision: str) -> Core:
    import cffi

    for d in _search_dirs():
        cdef = d / f"_cdef_{precision}.h"
        for name in _LIBNAMES[precision]:
            lib_path = d / name
            if cdef.is_file() and lib_path.is_file():
                ffi = _ffi_module(d / f"_ffi_{precision}.py")
                if ffi is None:
                    ffi = cffi.FFI()
                    ffi.cdef(cdef.read_text())
                lib = ffi.dlopen(str(lib_path))
                size = lib.aia_real_size()
                want = 4 if precision == "float" else 8
                if size != want:
                    raise CoreError(
                        f"{lib_path} has sizeof(aia_real) = {size}, expected {want}; rebuild aiactl"
                    )
                dtype = np.dtype(np.float32 if precision == "float" else np.float64)
                return Core(ffi, lib, precision, dtype, str(lib_path))
    raise CoreError(
        "aiactl's C core was not found next to the package "
        f"({', '.join(str(d) for d in _search_dirs())}). Install the package with "
        "`pip install .` (or `make test`), which builds it, or set AIACTL_LIB_DIR."
    )


def check(core: Core, status: int, what: str) -> int:
    """Raise on a negative status of a C call; return the status otherwise."""
    if status < 0:
        raise CoreError(f"{what}: {core.message(status)} (status {status})")
    return status


