"""Generated numpydoc ``Parameters`` sections for configuration dataclasses.

The documentation of a configuration's fields lives once, in a mapping next to
the class (``controllers._FIELD_DOCS``, ``pneumatic_params.FIELD_DOCS``);
:func:`document` writes the section into the class docstring with each field's
type, choices and default taken from the class, so ``help()``, the API
reference and the signature check in ``tests/test_docstrings.py`` all see it.
"""

from __future__ import annotations

import dataclasses
import inspect
import math
import re
import textwrap
from typing import Any, Callable, Iterable, Mapping

__all__ = ["document"]


def _fmt_default(v: Any) -> str:
    if isinstance(v, float) and math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return repr(v)


def document(docs: Mapping[str, str], choices: Mapping[str, Iterable[str]] | None = None,
             raises: str | None = None) -> Callable[[type], type]:
    """A class decorator adding a ``Parameters`` section for every dataclass field.

    Parameters
    ----------
    docs : Mapping
        Field name -> description (units included).  Every field needs one.
    choices : Mapping, optional
        Field name -> accepted strings, shown as numpydoc's ``{'a', 'b'}`` type.
    raises : str, optional
        Body of a ``Raises`` section added after ``Parameters`` (shared by the classes).

    Returns
    -------
    callable
        The decorator; it inserts the section before the first section of the
        class docstring (numpydoc's order) and returns the class.
    """
    choices = choices or {}

    def deco(cls: type) -> type:
        entries = []
        for f in dataclasses.fields(cls):
            if not f.init:
                continue
            if f.name not in docs:
                raise AssertionError(f"{cls.__name__}.{f.name} has no documentation entry")
            kind = (f"{{{', '.join(repr(k) for k in choices[f.name])}}}" if f.name in choices
                    else str(f.type))
            text = textwrap.fill(docs[f.name], 76, initial_indent="    ", subsequent_indent="    ")
            entries.append(f"{f.name} : {kind}, default {_fmt_default(f.default)}\n{text}")
        section = "Parameters\n----------\n" + "\n".join(entries) + "\n\n"
        if raises:
            section += "Raises\n------\n" + raises + "\n\n"
        doc = inspect.cleandoc(cls.__doc__ or "") + "\n"
        first = re.search(r"^[A-Z][A-Za-z ]*\n-{3,}\n", doc, flags=re.M)
        at = first.start() if first else len(doc)
        cls.__doc__ = doc[:at].rstrip() + "\n\n" + section + doc[at:]
        return cls

    return deco
