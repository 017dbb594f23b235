"""Docstrings that are tested: doctests, numpydoc sections against signatures, the CLI reference.

The public names are those of the API reference (``docs/_ext/api_pages.py``:
the ``__all__`` of aiactl, aiactl.metrics, aiactl.tune, aiactl.ident,
aiactl.pneumatic, aiactl.embedded.export and aiactl.sweep), so the
site and these checks cover the same names.

* every doctest of the package runs and passes;
* every public name has a docstring (constants: a ``#:`` comment), every
  public function and class an ``Examples`` section;
* no documented numpydoc parameter is missing from the signature and no
  parameter of the signature is undocumented, for every public function,
  class and public method (and every public property has a docstring);
* ``help(PI)`` shows the parameters (a numpydoc section, not attribute
  docstrings that help() does not show);
* the CLI reference lists every option of every verb with its default, as the
  parser defines it.
"""

from __future__ import annotations

import dataclasses
import doctest
import importlib
import importlib.util
import inspect
import pkgutil
import pydoc
import sys
from pathlib import Path
from typing import Any, Iterator

import pytest

import aiactl

# numpydoc and Sphinx come with the docs extra (in the lock, so `make test` has them);
# `make test-latest` installs only the test extra
numpydoc = pytest.importorskip("numpydoc")
pytest.importorskip("sphinx")
import numpydoc.docscrape  # noqa: E402
from sphinx.pycode import ModuleAnalyzer  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "docs" / "_ext"))
import api_pages  # noqa: E402
import cli_reference  # noqa: E402

PUBLIC = api_pages.public_objects()


def _is_api(obj: Any) -> bool:
    return inspect.isclass(obj) or inspect.isfunction(obj)


def _members(cls: type) -> Iterator[tuple[str, Any]]:
    """Public methods and properties a class defines itself or inherits from aiactl classes."""
    for klass in cls.__mro__:
        if not klass.__module__.startswith("aiactl"):
            continue
        for name, member in vars(klass).items():
            if name.startswith("_"):
                continue
            if isinstance(member, (staticmethod, classmethod)):
                member = member.__func__
            if inspect.isfunction(member) or isinstance(member, property):
                yield name, member


def _api_objects() -> dict[str, Any]:
    """Dotted name -> object, for every public function, class and public method/property."""
    out: dict[str, Any] = {}
    for mod, name, obj in PUBLIC:
        if not _is_api(obj):
            continue
        out[f"{mod}.{name}"] = obj
        if inspect.isclass(obj):
            for m, member in _members(obj):
                out.setdefault(f"{mod}.{name}.{m}", member)
    return out


API_OBJECTS = _api_objects()
API_NAMES = list(API_OBJECTS)


# ----------------------------------------------------------------- doctests

def _package_modules() -> list[str]:
    """Every Python module of the package (not ``__main__``, which runs the CLI, nor the C libraries)."""
    names = ["aiactl"]
    for info in pkgutil.walk_packages(aiactl.__path__, "aiactl."):
        spec = importlib.util.find_spec(info.name)
        if info.name.endswith("__main__") or spec is None or not str(spec.origin).endswith(".py"):
            continue
        names.append(info.name)
    return sorted(names)


@pytest.mark.parametrize("modname", _package_modules())
def test_doctests(modname: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)  # examples that write files write here
    mod = importlib.import_module(modname)
    finder = doctest.DocTestFinder(exclude_empty=True)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    tests = [t for t in finder.find(mod, modname) if t.examples]
    for t in tests:
        runner.run(t)
    res = runner.summarize(verbose=False)
    assert res.failed == 0, f"{res.failed} of {res.attempted} doctest examples of {modname} failed (output above)"


def test_the_public_api_has_doctests() -> None:
    # not a formality: at least one example per public function and class (see below) runs here
    finder = doctest.DocTestFinder()
    n = sum(len(t.examples) for m in _package_modules() for t in finder.find(importlib.import_module(m)))
    assert n >= len([1 for _, _, o in PUBLIC if _is_api(o)])


# --------------------------------------------------------------- docstrings

def _constant_doc(namespace: str, name: str) -> str:
    """The ``#:`` comment of a module-level constant, searched in the module defining it."""
    obj = getattr(importlib.import_module(namespace), name)
    for modname in [namespace] + _package_modules():
        mod = importlib.import_module(modname)
        if getattr(mod, name, None) is not obj:
            continue
        try:
            docs = ModuleAnalyzer.for_module(modname).find_attr_docs()
        except Exception:  # noqa: BLE001 - a module without source
            continue
        if ("", name) in docs:
            return "\n".join(docs[("", name)]).strip()
    return ""


@pytest.mark.parametrize("namespace,name", [(m, n) for m, n, _ in PUBLIC], ids=[f"{m}.{n}" for m, n, _ in PUBLIC])
def test_public_name_has_a_docstring(namespace: str, name: str) -> None:
    obj = getattr(importlib.import_module(namespace), name)
    if _is_api(obj):
        assert (inspect.getdoc(obj) or "").strip(), f"{namespace}.{name} has no docstring"
    else:
        assert _constant_doc(namespace, name), f"constant {namespace}.{name} has no '#:' doc comment"


def _documented_parameters(obj: Any) -> tuple[list[str], set[str]]:
    """(names in the Parameters sections, names in the Attributes section), numpydoc-parsed."""
    doc = numpydoc.docscrape.ClassDoc(obj, config={"show_class_members": False}) if inspect.isclass(obj) \
        else numpydoc.docscrape.FunctionDoc(obj)
    params = [n.strip().lstrip("*") for p in doc["Parameters"] + doc["Other Parameters"]
              for n in p.name.split(",") if n.strip()]
    attrs = {n.strip() for p in doc["Attributes"] for n in p.name.split(",") if n.strip()}
    return params, attrs


def _signature_parameters(obj: Any) -> list[str]:
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):
        return []
    return [p.name for p in sig.parameters.values() if p.name not in ("self", "cls")]


def _parameter_problems(dotted: str) -> list[str]:
    """What is wrong with the numpydoc parameters of a public name (empty: nothing).

    Every parameter of the signature must be documented and every documented one must exist.
    A record class (a dataclass whose fields are results, e.g. Response) may document its
    fields under ``Attributes`` instead of ``Parameters``: it is built by aiactl, not by you.
    """
    obj = API_OBJECTS[dotted]
    if not (inspect.getdoc(obj) or "").strip():
        return ["no docstring"]
    if isinstance(obj, property) or (inspect.isclass(obj) and issubclass(obj, BaseException)):
        return []  # a property has no parameters; an exception takes its message
    params, attrs = _documented_parameters(obj)
    sig = _signature_parameters(obj)
    accepted = set(params) | (attrs if inspect.isclass(obj) and dataclasses.is_dataclass(obj) else set())
    out = [f"parameter {p!r} of the signature is not documented" for p in sig if p not in accepted]
    out += [f"documented parameter {p!r} is not in the signature" for p in params if p not in sig]
    return out


@pytest.mark.parametrize("dotted", API_NAMES)
def test_numpydoc_parameters_match_the_signature(dotted: str) -> None:
    problems = _parameter_problems(dotted)
    assert not problems, f"{dotted}: {problems}"


def _has_example(namespace: str, name: str) -> bool:
    obj = getattr(importlib.import_module(namespace), name)
    doc = numpydoc.docscrape.ClassDoc(obj) if inspect.isclass(obj) else numpydoc.docscrape.FunctionDoc(obj)
    return any(">>>" in line for line in doc["Examples"])


_CALLABLES = [(m, n) for m, n, o in PUBLIC if _is_api(o)]


@pytest.mark.parametrize("namespace,name", _CALLABLES, ids=[f"{m}.{n}" for m, n in _CALLABLES])
def test_public_function_or_class_has_an_example(namespace: str, name: str) -> None:
    assert _has_example(namespace, name), f"{namespace}.{name} has no Examples section with a doctest"


def test_help_shows_the_parameters_of_a_configuration() -> None:
    text = pydoc.render_doc(aiactl.PI, renderer=pydoc.plaintext)
    assert "Parameters" in text
    for field in ("kp : float", "ki : float", "u_min : float", "antiwindup : {"):
        assert field in text, field
    nl = pydoc.render_doc(aiactl.NonlinearAIA, renderer=pydoc.plaintext)
    for field in ("k_n : float", "e_max : float", "leakage : float", "reading : {"):
        assert field in nl, field


# ------------------------------------------------------------ CLI reference

def _parser_actions() -> Iterator[tuple[str, Any, Any]]:
    import argparse

    from aiactl.cli import build_parser
    parser = build_parser()[0]
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    for verb, p in sub.choices.items():
        for a in p._actions:
            if not isinstance(a, argparse._HelpAction):
                yield verb, p, a


def _option_blocks(page: str) -> dict[tuple[str, str], str]:
    """(program, first option string) -> the text of its ``.. option::`` block."""
    out: dict[tuple[str, str], str] = {}
    program = ""
    lines = page.splitlines()
    for i, line in enumerate(lines):
        if line.startswith(".. program:: "):
            program = line[len(".. program:: "):]
        elif line.startswith(".. option:: "):
            sig = line[len(".. option:: "):]
            body = []
            for nxt in lines[i + 1:]:
                if nxt.startswith(".. ") or (nxt and not nxt.startswith(" ")):
                    break
                body.append(nxt.strip())
            out[(program, sig.split(",")[0].split()[0])] = " ".join(body)
    return out


def test_cli_reference_lists_every_verb_option_and_default() -> None:
    import argparse
    page = cli_reference.render()
    blocks = _option_blocks(page)
    n = 0
    for verb, parser, action in _parser_actions():
        key = (f"aiactl {verb}", action.option_strings[0] if action.option_strings else
               (action.metavar or action.dest))
        assert key in blocks, f"{key} missing from the CLI reference"
        body = blocks[key]
        if action.option_strings:
            if isinstance(action, (argparse._StoreTrueAction, argparse._StoreFalseAction)):
                want = f"default: ``{str(bool(action.default)).lower()}``"
            elif action.default is None:
                want = "default: *none*"
            else:
                want = f"default: ``{action.default}``"
            assert want in body, f"{key}: {want!r} not in {body!r}"
        for c in action.choices or ():
            assert f"``{c}``" in body, f"{key}: choice {c} missing"
        n += 1
    assert n > 50  # every verb's options, not a handful


def test_cli_reference_help_text_is_what_help_prints(capsys: pytest.CaptureFixture[str]) -> None:
    from aiactl.cli import main
    _, verbs = cli_reference.collect()
    for v in verbs:
        with pytest.raises(SystemExit):
            main([v.name, "--help"])
        out = " ".join(capsys.readouterr().out.split())
        for _, opts in v.groups:
            for o in opts:
                # argparse wraps the text; compare with whitespace normalised
                assert " ".join(o.help.split()) in out, (v.name, o.flags, o.help)


def test_cli_reference_is_what_conf_py_writes(tmp_path: Path) -> None:
    conf = (ROOT / "docs" / "conf.py").read_text()
    assert 'cli_reference.write(HERE / "cli.rst")' in conf
    out = cli_reference.write(tmp_path / "cli.rst")
    assert out.read_text() == cli_reference.render()
