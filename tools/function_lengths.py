"""Functions of the package longer than the limit (120 lines of code; the docstring not counted).

``python tools/function_lengths.py [--limit N] [--all]`` lists every function or method of
``python/aiactl`` whose code (from its ``def`` line to its last line, less its docstring)
exceeds the limit, longest first, with the total length beside it; ``--all`` lists every
function over the limit even when its docstring gives a reason.  A function may exceed the
limit only with a reason in its docstring, a paragraph starting ``Not split:``.
``tests/test_layout.py`` fails when one exceeds it without.
"""
from __future__ import annotations

import argparse
import ast
import sys
from pathlib import Path
from typing import NamedTuple

ROOT = Path(__file__).resolve().parents[1]
LIMIT = 120
REASON = "Not split:"


class Length(NamedTuple):
    """One function: where, its code lines (docstring excluded), its total lines, a reason given."""

    path: str
    line: int
    name: str
    code: int
    total: int
    reason: bool


def lengths(package: Path) -> list[Length]:
    """Every function and method under *package*, longest code first."""
    out = []
    for p in sorted(package.rglob("*.py")):
        tree = ast.parse(p.read_text(encoding="utf-8"))
        for n in ast.walk(tree):
            if not isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)) or n.end_lineno is None:
                continue
            total = n.end_lineno - n.lineno + 1
            doc_lines = 0
            first = n.body[0]
            if (isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant)
                    and isinstance(first.value.value, str) and first.end_lineno is not None):
                doc_lines = first.end_lineno - first.lineno + 1
            doc = ast.get_docstring(n) or ""
            reason = any(par.strip().startswith(REASON) for par in doc.split("\n\n"))
            out.append(Length(str(p.relative_to(package.parent)), n.lineno, n.name, total - doc_lines, total,
                              reason))
    return sorted(out, key=lambda f: -f.code)


def too_long(package: Path, limit: int = LIMIT, *, with_reason: bool = False) -> list[Length]:
    """The functions whose code exceeds *limit* lines (without a reason, unless *with_reason*)."""
    return [f for f in lengths(package) if f.code > limit and (with_reason or not f.reason)]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--limit", type=int, default=LIMIT, help=f"lines of code (default {LIMIT})")
    ap.add_argument("--all", action="store_true", help="also the functions whose docstring gives a reason")
    ap.add_argument("--package", type=Path, default=ROOT / "python" / "aiactl")
    a = ap.parse_args(argv)
    found = too_long(a.package, a.limit, with_reason=a.all)
    for f in found:
        print(f"{f.path}:{f.line}: {f.name}: {f.code} lines of code ({f.total} with the docstring)"
              + (" [reason given]" if f.reason else ""))
    print(f"{len(found)} function(s) over {a.limit} lines of code")
    return 1 if any(not f.reason for f in found) else 0


if __name__ == "__main__":
    sys.exit(main())
