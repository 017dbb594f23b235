"""The intra-package import graph of aiactl, computed from the sources (ast).

Every ``import`` / ``from ... import`` statement anywhere in a module counts
(at module top, in a function or method, in a module-level ``__getattr__``, in a
try block), except those under ``if TYPE_CHECKING:`` (never run); an import of a package counts as an edge to its
``__init__``, ``from pkg import name`` as an edge to ``pkg.name`` when that is
a module and to ``pkg`` otherwise.  Implicit parent-package imports (Python
runs ``aiactl/__init__.py`` before ``aiactl.x``) are not edges.

Usage::

    python tools/import_graph.py            # print the listing
    python tools/import_graph.py --write    # rewrite the listing in docs/architecture.md
    python tools/import_graph.py --check    # exit 1 if docs/architecture.md is out of date

The listing sits in ``docs/architecture.md`` between the two marker lines
(``BEGIN``/``END``), one line per module: ``module: dependency, dependency``.
"""

from __future__ import annotations

import argparse
import ast
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "python" / "aiactl"
DOC = ROOT / "docs" / "architecture.md"
BEGIN = "<!-- BEGIN module dependencies (tools/import_graph.py --write) -->"
END = "<!-- END module dependencies -->"


#: Modules written by the build into an installed package (cffi's out-of-line modules of the
#: declarations, core/cffi/emit_ffi.py): not sources, never imported by name.
GENERATED = ("_ffi_double.py", "_ffi_float.py")


def modules(package: Path = PACKAGE) -> dict[str, Path]:
    """Dotted module name -> source file, for every ``.py`` file of the package (not the generated ones)."""
    out: dict[str, Path] = {}
    base = package.parent
    for path in sorted(package.rglob("*.py")):
        if path.parent == package and path.name in GENERATED:
            continue
        parts = list(path.relative_to(base).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _is_type_checking(node: ast.If) -> bool:
    t = node.test
    return (isinstance(t, ast.Name) and t.id == "TYPE_CHECKING") or \
        (isinstance(t, ast.Attribute) and t.attr == "TYPE_CHECKING")


def _imports(tree: ast.AST) -> list[ast.Import | ast.ImportFrom]:
    found: list[ast.Import | ast.ImportFrom] = []

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and _is_type_checking(node):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            found.append(node)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    return found


def dependencies(name: str, path: Path, known: set[str]) -> set[str]:
    """The package's modules that module `name` (source `path`) imports."""
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    is_pkg = path.name == "__init__.py"
    here = name.split(".") if is_pkg else name.split(".")[:-1]
    deps: set[str] = set()
    root = name.split(".")[0]
    for node in _imports(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == root:
                    target = alias.name
                    while target not in known and "." in target:
                        target = target.rsplit(".", 1)[0]
                    deps.add(target)
            continue
        if node.level:
            base = here[: len(here) - (node.level - 1)] if node.level > 1 else list(here)
            mod = ".".join(base + ([node.module] if node.module else []))
        else:
            mod = node.module or ""
        if mod.split(".")[0] != root:
            continue
        added = False
        for alias in node.names:
            sub = f"{mod}.{alias.name}"
            if sub in known:
                deps.add(sub)
                added = True
        if not added or any(f"{mod}.{a.name}" not in known for a in node.names):
            target = mod
            while target not in known and "." in target:
                target = target.rsplit(".", 1)[0]
            deps.add(target)
    deps.discard(name)
    return deps


def graph(package: Path = PACKAGE) -> dict[str, list[str]]:
    """Module -> sorted list of the package modules it imports."""
    mods = modules(package)
    known = set(mods)
    return {m: sorted(dependencies(m, p, known)) for m, p in sorted(mods.items())}


def cycles(g: dict[str, list[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    counter = [0]

    def strong(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in g.get(v, ()):
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    sys.setrecursionlimit(max(10000, sys.getrecursionlimit()))
    for v in sorted(g):
        if v not in index:
            strong(v)
    return sorted(out)


def listing(g: dict[str, list[str]]) -> str:
    """The text kept in docs/architecture.md (a fenced block, one module a line)."""
    lines = ["```text"]
    for m, deps in g.items():
        lines.append(f"{m}: {', '.join(deps)}" if deps else f"{m}:")
    lines.append("```")
    return "\n".join(lines)


def documented(doc: Path = DOC) -> str:
    """The listing currently in the document (between the markers)."""
    text = doc.read_text(encoding="utf-8")
    start, end = text.index(BEGIN) + len(BEGIN), text.index(END)
    return text[start:end].strip("\n")


def write(doc: Path = DOC) -> None:
    """Rewrite the listing in the document."""
    text = doc.read_text(encoding="utf-8")
    start, end = text.index(BEGIN) + len(BEGIN), text.index(END)
    doc.write_text(text[:start] + "\n" + listing(graph()) + "\n" + text[end:], encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--write", action="store_true", help="rewrite the listing in docs/architecture.md")
    ap.add_argument("--check", action="store_true", help="exit 1 when docs/architecture.md is out of date")
    args = ap.parse_args(argv)
    g = graph()
    cyc = cycles(g)
    for c in cyc:
        sys.stderr.write("import cycle: " + " <-> ".join(c) + "\n")
    if args.write:
        write()
    elif args.check:
        if documented() != listing(g):
            sys.stderr.write("docs/architecture.md: the module listing is out of date; "
                             "run python tools/import_graph.py --write\n")
            return 1
    else:
        print(listing(g))
    return 1 if cyc else 0


if __name__ == "__main__":
    sys.exit(main())
