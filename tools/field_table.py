"""The table of every field of ``aia_ctrl_config`` in docs/core.md, generated from the C X-macro.

Each row is one entry of ``AIA_CTRL_CONFIG_FIELDS_DOC`` (core/include/aiactl/aia_controller.h):
the C name, the Python name where it differs (``aiactl.controllers.C_FIELD``), the type (an
``aia_real`` or the enum), the default of ``aia_ctrl_config_default()`` and the field's
``D("...")`` documentation, read through the installed package (``aiactl._schema``).

Usage::

    python tools/field_table.py            # print the table
    python tools/field_table.py --write    # rewrite it in docs/core.md
    python tools/field_table.py --check    # exit 1 if docs/core.md is out of date
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "core.md"
BEGIN = "<!-- BEGIN controller fields (tools/field_table.py --write) -->"
END = "<!-- END controller fields -->"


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


def documented(doc: Path = DOC) -> str:
    """The table currently in the document (between the markers)."""
    text = doc.read_text(encoding="utf-8")
    return text[text.index(BEGIN) + len(BEGIN):text.index(END)].strip("\n")


def write(doc: Path = DOC) -> None:
    """Rewrite the table in the document."""
    text = doc.read_text(encoding="utf-8")
    start, end = text.index(BEGIN) + len(BEGIN), text.index(END)
    doc.write_text(text[:start] + "\n" + table() + "\n" + text[end:], encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--write", action="store_true", help="rewrite the table in docs/core.md")
    ap.add_argument("--check", action="store_true", help="exit 1 when docs/core.md is out of date")
    args = ap.parse_args(argv)
    if args.write:
        write()
    elif args.check:
        if documented() != table():
            sys.stderr.write("docs/core.md: the controller field table is out of date; "
                             "run python tools/field_table.py --write\n")
            return 1
    else:
        print(table())
    return 0


if __name__ == "__main__":
    sys.exit(main())
