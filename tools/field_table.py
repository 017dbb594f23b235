"""The table of every field of ``aia_ctrl_config``, generated from the C X-macro.

Each row is one entry of ``AIA_CTRL_CONFIG_FIELDS_DOC`` (core/include/aiactl/aia_controller.h):
the C name, the Python name where it differs (``aiactl.controllers.C_FIELD``), the type (an
``aia_real`` or the enum), the default of ``aia_ctrl_config_default()`` and the field's
``D("...")`` documentation, read through the installed package (``aiactl._schema``).

The documentation site shows it in docs/core.md: ``docs/conf.py`` writes it on every build
(:func:`write`, to ``docs/_generated/controller_fields.md``, which docs/core.md includes), so
adding a field changes no committed document.

Usage::

    python tools/field_table.py            # print the table
    python tools/field_table.py --out F    # write it to the file F
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "core.md"
#: The generated table, included by docs/core.md (``{include}``; not committed).
GENERATED = ROOT / "docs" / "_generated" / "controller_fields.md"


def _default(v: object) -> str:
    if isinstance(v, float):
        if math.isinf(v):
            return "INFINITY" if v > 0 else "-INFINITY"
        return f"{v:g}"
    return f"`{v}`"


def table() -> str:
    """The Markdown table (one row per field, struct order)."""
    from aiactl import _schema
    from aiactl.controllers import C_FIELD
    py_name = {c: py for py, c in C_FIELD.items() if c is not None}
    fields = _schema.ctrl_fields()
    docs = _schema.ctrl_field_docs()
    dflt = _schema.ctrl_preset(_schema.CORE.lib.AIA_CTRL_PRESET_PI)
    lines = ["| field (C) | Python | type | default | meaning |", "| --- | --- | --- | --- | --- |"]
    for name, etype in fields.items():
        py = py_name.get(name, name)
        cell = "–" if name in ("dt", "adapt") else (f"`{py}`" if py != name else "same")
        doc = docs[name].replace("|", "\\|")
        lines.append(f"| `{name}` | {cell} | {etype or 'aia_real'} | {_default(dflt[name])} | {doc} |")
    return "\n".join(lines)


def write(path: Path = GENERATED) -> Path:
    """Write the table to *path* (created with its folder) and return it."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(table() + "\n", encoding="utf-8")
    return path


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=None, help="write the table to this file (default: print it)")
    args = ap.parse_args(argv)
    if args.out is not None:
        write(args.out)
    else:
        print(table())
    return 0


if __name__ == "__main__":
    sys.exit(main())
