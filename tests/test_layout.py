"""The package's layout: every module imports on its own, the import graph has no cycle and is the
one docs/architecture.md lists, and ``import aiactl`` (and the command line's parser) stays light."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import aiactl

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("import_graph", ROOT / "tools" / "import_graph.py")
assert _spec is not None and _spec.loader is not None
import_graph = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(import_graph)

# the graph is computed from the sources next to the installed package (the same files in a
# development tree; an installed wheel holds the same sources)
PACKAGE = Path(aiactl.__file__).resolve().parent


def _run(code: str) -> str:
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return out.stdout


def test_every_module_imports_in_isolation():
    # one interpreter; before each module every aiactl module is dropped from sys.modules, so each
    # import starts from nothing of ours (third-party modules stay loaded: they are not under test),
    # except the cffi binding aiactl._core (parsing the C declarations is the slow part of an import;
    # it is imported first, from nothing, like the others)
    names = sorted(m for m in import_graph.modules(PACKAGE) if not m.endswith("__main__"))
    code = f"""
import importlib, json, sys
failed = {{}}
for name in ["aiactl._core"] + {names!r}:
    for k in [k for k in sys.modules if (k == "aiactl" or k.startswith("aiactl.")) and k != "aiactl._core"]:
        del sys.modules[k]
    try:
        importlib.import_module(name)
    except Exception as exc:  # noqa: BLE001 - reported below
        failed[name] = f"{{type(exc).__name__}}: {{exc}}"
print(json.dumps(failed))
"""
    failed = json.loads(_run(code).strip().splitlines()[-1])
    assert failed == {}, failed
    assert len(names) > 50  # the walk found the package


def test_the_import_graph_has_no_cycle():
    g = import_graph.graph(PACKAGE)
    assert import_graph.cycles(g) == []
    # the check itself finds a cycle when there is one
    assert import_graph.cycles({"a": ["b"], "b": ["c"], "c": ["a"], "d": ["a"]}) == [["a", "b", "c"]]


def test_the_graph_counts_imports_in_functions_and_module_getattr(tmp_path):
    # a circle closed only by an import inside a function and one inside a module-level
    # __getattr__ (the two places that run late) is still a circle
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("def __getattr__(name):\n    from . import b\n    return getattr(b, name)\n")
    (pkg / "b.py").write_text("def f():\n    from .c import g\n    return g()\n")
    (pkg / "c.py").write_text("import pkg.a\n\ndef g():\n    return 1\n")
    (pkg / "d.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from . import a\n")
    g = import_graph.graph(pkg)
    assert g["pkg.a"] == ["pkg.b"] and g["pkg.b"] == ["pkg.c"] and g["pkg.d"] == []
    assert import_graph.cycles(g) == [["pkg.a", "pkg.b", "pkg.c"]]


def test_no_deprecation_shims():
    # nothing in the package warns of a deprecated name: renamed things simply change (CHANGELOG.md)
    hits = [m for m, path in import_graph.modules(PACKAGE).items()
            if "DeprecationWarning" in path.read_text(encoding="utf-8")]
    assert hits == []


def test_no_module_level_getattr_aliases():
    # one path per public name: no module of the package resolves names lazily through __getattr__
    import ast
    found = [m for m, path in import_graph.modules(PACKAGE).items()
             if any(isinstance(n, ast.FunctionDef) and n.name == "__getattr__"
                    for n in ast.parse(path.read_text(encoding="utf-8")).body)]
    assert found == []


def test_docs_architecture_lists_the_module_dependencies():
    listed = import_graph.documented(ROOT / "docs" / "architecture.md")
    assert listed == import_graph.listing(import_graph.graph(PACKAGE)), (
        "docs/architecture.md is out of date: run `python tools/import_graph.py --write`")


def test_library_packages_never_import_the_command_line():
    g = import_graph.graph(PACKAGE)
    bad = {m: [d for d in deps if d == "aiactl.cli" or d.startswith("aiactl.cli.")]
           for m, deps in g.items() if not (m == "aiactl.cli" or m.startswith("aiactl.cli.") or m == "aiactl.__main__")}
    assert {m: d for m, d in bad.items() if d} == {}


HEAVY = ("matplotlib", "scipy.signal", "scipy.linalg", "scipy.optimize", "scipy.stats", "pyarrow")


def test_import_aiactl_and_the_parser_load_no_heavy_library():
    code = f"""
import json, sys
import aiactl
light = [m for m in {HEAVY!r} if m in sys.modules]
from aiactl.cli import build_parser
build_parser()
parser = [m for m in {HEAVY!r} if m in sys.modules]
print(json.dumps([light, parser]))
"""
    light, parser = json.loads(_run(code).strip().splitlines()[-1])
    assert light == [], f"import aiactl loads {light}"
    assert parser == [], f"building the aiactl parser (--help, --version, info) loads {parser}"


_spec_fl = importlib.util.spec_from_file_location("function_lengths", ROOT / "tools" / "function_lengths.py")
assert _spec_fl is not None and _spec_fl.loader is not None
function_lengths = importlib.util.module_from_spec(_spec_fl)
_spec_fl.loader.exec_module(function_lengths)


def test_no_function_over_120_lines_of_code_without_a_reason():
    # the code of a function (its docstring not counted) fits in 120 lines, or its docstring says
    # why not in a paragraph "Not split: ..." (python tools/function_lengths.py lists them)
    found = function_lengths.too_long(PACKAGE)
    assert found == [], "\n".join(f"{f.path}:{f.line} {f.name}: {f.code} lines" for f in found)


def test_the_length_check_counts_code_not_the_docstring(tmp_path):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    body = "".join(f"    x{i} = {i}\n" for i in range(121))
    doc = '    """Doc.\n' + "\n" * 200 + '    """\n'
    reason = '    """Doc.\n\n    Not split: one table.\n    """\n'
    (pkg / "a.py").write_text("def long():\n" + body + "\n\ndef documented():\n" + doc + "    return 1\n"
                              "\n\nclass C:\n    def excused(self):\n" + reason.replace("    ", "        ")
                              + body.replace("    ", "        "))
    found = {f.name: f for f in function_lengths.lengths(pkg)}
    assert found["long"].code == 122 and found["documented"].code == 2 and found["documented"].total == 204
    assert [f.name for f in function_lengths.too_long(pkg)] == ["long"]
    assert {f.name for f in function_lengths.too_long(pkg, with_reason=True)} == {"long", "excused"}
