"""Write the out-of-line ABI cffi module of a cdef (build step, see CMakeLists.txt).

    python emit_ffi.py CDEF_H OUT_PY

The module holds cffi's precompiled type tables: loading it and resolving a type by
name need no C parser at run time (``cffi.FFI().cdef`` would parse the whole cdef
with pycparser at import, and every new type string again).  ``aiactl._core`` falls
back to the cdef when the module is missing or does not load.
"""

from __future__ import annotations

import sys
from pathlib import Path


def main() -> int:
    import cffi

    cdef, out = Path(sys.argv[1]), Path(sys.argv[2])
    ffi = cffi.FFI()
    ffi.cdef(cdef.read_text())
    ffi.set_source(out.stem, None)
    tmp = out.with_suffix(".tmp")
    ffi.emit_python_code(str(tmp))
    tmp.replace(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
