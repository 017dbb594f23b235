"""Strict JSON for every file and ``--json`` output of the package (one helper).

JSON has no NaN or infinity.  Two conventions are in use, chosen per output
and kept stable: ``nonfinite="null"`` (reports: a value that does not exist
is ``null``) and ``nonfinite="text"`` (configurations and run records: "no
limit" stays readable as ``"inf"``, ``"-inf"`` or ``"nan"``).  NumPy scalars
and arrays become plain numbers and lists; anything else without a JSON form
becomes its ``str``.
"""

from __future__ import annotations

import json
import math
from typing import Any, Literal, Mapping

import numpy as np

__all__ = ["jsonable", "dumps"]

NonFinite = Literal["null", "text"]


def jsonable(v: Any, nonfinite: NonFinite = "null") -> Any:
    """The value with only JSON types (dict, list, str, int, float, bool, None) in it."""
    if isinstance(v, Mapping):
        return {str(k): jsonable(x, nonfinite) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [jsonable(x, nonfinite) for x in v]
    if isinstance(v, np.ndarray):
        return jsonable(v.tolist(), nonfinite)
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        x = float(v)
        if math.isfinite(x):
            return x
        if nonfinite == "null":
            return None
        return "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")
    if isinstance(v, str) or v is None:
        return v
    return str(v)


def dumps(obj: Any, nonfinite: NonFinite = "null", *, newline: bool = True) -> str:
    """Strict, stable JSON text (indent 2, UTF-8 characters kept), with a final newline unless told."""
    text = json.dumps(jsonable(obj, nonfinite), indent=2, ensure_ascii=False, allow_nan=False)
    return text + "\n" if newline else text
