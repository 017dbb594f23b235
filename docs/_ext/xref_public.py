"""Sphinx extension: cross-references to where a name is documented.

Docstrings may name an object by the module that defines it
(``:class:`~aiactl.controllers.Controller```) or relative to the module being
read (``:data:`FLAGS``` in ``aiactl.simulate``); the reference documents each
object once, under its public namespace (``aiactl.Controller``).  A
reference that Sphinx cannot resolve is looked up here by object identity and
redirected to the documented name, so nitpicky builds stay strict (a
reference to something that is not documented at all is still an error).

In the user guide (the Markdown pages), an inline code span that names a
public object -- ``simulate_batch``, ``aiactl.tune.tune``, ``PI``,
``step_metrics()`` -- becomes a link to its reference page, so the guide and
the reference are cross-linked without markup in the Markdown.

Members inherited from builtins (``Exception.args``, ``tuple.count``) are
left out of the class pages.
"""

from __future__ import annotations

import builtins
import importlib
import re
from typing import Any

from docutils import nodes
from sphinx import addnodes

import api_pages

_BUILTIN_TYPES = tuple(v for v in vars(builtins).values() if isinstance(v, type))


def _resolve(path: str) -> Any:
    """The object at a dotted path (module, then attributes), or None."""
    parts = path.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj: Any = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        try:
            for attr in parts[i:]:
                obj = getattr(obj, attr)
        except AttributeError:
            return None
        return obj
    return None


def _documented() -> dict[int, str]:
    """id(object) -> documented full name, for every public name and its members."""
    out: dict[int, str] = {}
    for mod, name, obj in api_pages.public_objects():
        if isinstance(obj, (int, float, str, bool, tuple)) or obj is None:
            continue  # immutable constants: identity is not meaningful
        out.setdefault(id(obj), f"{mod}.{name}")
    return out


def _candidates(target: str, node: Any) -> list[str]:
    mod = node.get("py:module") or ""
    cls = node.get("py:class") or ""
    out = [target]
    if mod:
        out.append(f"{mod}.{target}")
        if cls:
            out.append(f"{mod}.{cls}.{target}")
    # a name relative to a public namespace (TFModel.fit_val written in aiactl.ident._models)
    out += [f"{ns}.{target}" for ns, _, _ in api_pages.namespaces()]
    return out


#: Prefixes of names outside aiactl.  The site is built offline (no intersphinx
#: inventories), so types such as ``int`` or ``numpy.ndarray`` in a numpydoc
#: ``Parameters`` section are shown as plain text instead of links.
EXTERNAL = ("python:", "numpy:", "numpy.", "np.", "scipy.", "matplotlib.", "pathlib.", "os.", "typing.",
            "collections.", "control.", "argparse.", "dask.", "dataclasses.", "functools.", "math.")


def _plain(contnode: Any) -> Any:
    """The text of an unresolvable external reference, without its inventory prefix."""
    text = contnode.astext()
    text = text.split(":", 1)[1] if ":" in text else text
    return nodes.inline(text, text)


def missing_reference(app: Any, env: Any, node: Any, contnode: Any) -> Any:
    """Redirect a Python reference to the public name of the same object."""
    target = node.get("reftarget", "")
    if node.get("refdomain") == "std" and node.get("reftype") in ("term", "ref") and ":" in target:
        return _plain(contnode)  # numpydoc's links into Python's docs (numpy:array_like, ...)
    if node.get("refdomain") != "py":
        return None
    if target.startswith(EXTERNAL):
        return _plain(contnode)
    table = env.app.builder.env.__dict__.setdefault("_aiactl_documented", _documented())
    for cand in _candidates(target, node):
        head, _, tail = cand.rpartition(".")
        obj = _resolve(cand)
        public = table.get(id(obj)) if obj is not None else None
        owner_public = None
        if public is None and head:
            owner = _resolve(head)  # a member of a class documented under another name
            owner_public = table.get(id(owner)) if owner is not None else None
            fields = getattr(owner, "__dataclass_fields__", {})
            if owner_public and (hasattr(owner, tail) or tail in fields):
                public = f"{owner_public}.{tail}"
        if public and public != target:
            domain = env.get_domain("py")
            # the member itself; else its class (a field documented in the class's Attributes)
            for name, typ in ((public, node["reftype"]), (public, "obj"), (owner_public, "class")):
                if name is None:
                    continue
                res = domain.resolve_xref(env, node["refdoc"], app.builder, typ, name, node, contnode)
                if res is not None:
                    return res
    return None


def skip_member(app: Any, what: str, name: str, obj: Any, skip: bool, options: Any) -> bool | None:
    """Leave out members a class inherits from a builtin type."""
    owner = getattr(obj, "__objclass__", None)
    if owner is not None and owner in _BUILTIN_TYPES:
        return True
    return None


#: A code span naming an object: ``name``, ``name()`` or a call ``Name(args)``.
_CODE_NAME = re.compile(r"^([A-Za-z_][\w.]*)(\(.*\))?$", re.S)


def _linkable_names() -> dict[str, str]:
    """Text of a code span -> documented name, for full names and unambiguous short names."""
    full: dict[str, str] = {}
    short: dict[str, set[str]] = {}
    for mod, name, obj in api_pages.public_objects():
        target = f"{mod}.{name}"
        full[target] = target
        short.setdefault(name, set()).add(target)
        if mod != "aiactl":
            full[f"{mod.rpartition('.')[2]}.{name}"] = target  # tune.tune, metrics.step_metrics
    for name, targets in short.items():
        # bare names only when unambiguous and unlikely to be an ordinary word
        if len(targets) == 1 and ("_" in name or name[:1].isupper()) and name not in full:
            full[name] = next(iter(targets))
    return full


def link_code_spans(app: Any, doctree: Any) -> None:
    """In Markdown pages, turn code spans naming a public object into references."""
    env = app.env
    if not str(env.doc2path(env.docname)).endswith(".md"):
        return
    table = _linkable_names()
    for lit in list(doctree.findall(nodes.literal)):
        if isinstance(lit.parent, (addnodes.pending_xref, nodes.reference)):
            continue
        m = _CODE_NAME.match(lit.astext())
        if not m:
            continue
        name = m.group(1)
        target = table.get(name)
        if target is None and m.group(2):
            target = table.get(name.rpartition(".")[2])  # resp.metrics() is not linked; tune.tune() is
        if target is None:
            continue
        ref = addnodes.pending_xref("", refdomain="py", reftype="obj", reftarget=target,
                                    refexplicit=True, refwarn=True, refdoc=env.docname)
        lit.replace_self(ref)
        ref += lit


def setup(app: Any) -> dict[str, Any]:
    app.connect("missing-reference", missing_reference)
    app.connect("doctree-read", link_code_spans)
    app.connect("autodoc-skip-member", skip_member)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
