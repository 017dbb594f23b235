"""TOML reading with file-and-line errors, and a small writer for our own files."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any, Mapping

from . import _files
from ._atomic import atomic_write_bytes, atomic_write_text
from .errors import ConfigError

__all__ = ["read_toml", "read_text", "loads", "dumps", "atomic_write_text", "atomic_write_bytes", "MAX_DEPTH",
           "check_toml_tree"]

#: Deepest nesting of tables and arrays accepted in a TOML document (ours need 4).
MAX_DEPTH = 32
_INT64 = 2**63


def check_toml_tree(doc: Any, source: str) -> None:
    """Refuse nesting deeper than MAX_DEPTH and integers outside TOML's 64-bit range (iteratively)."""
    stack: list[tuple[Any, str, int]] = [(doc, "", 0)]
    while stack:
        v, key, depth = stack.pop()
        if isinstance(v, dict):
            items = [(f"{key}.{k}" if key else str(k), x) for k, x in v.items()]
        elif isinstance(v, list):
            items = [(f"{key}[{i}]", x) for i, x in enumerate(v)]
        else:
            if isinstance(v, int) and not isinstance(v, bool) and not -_INT64 <= v < _INT64:
                raise ConfigError(f"the integer is outside TOML's 64-bit range; write a float such as "
                                  f"{'-' if v < 0 else ''}1e{len(str(abs(v))) - 1} if that is meant", f"{source}: {key}")
            continue
        if depth >= MAX_DEPTH and items:
            raise ConfigError(f"tables or arrays nested more than {MAX_DEPTH} deep", f"{source}: {key or 'top level'}")
        stack.extend((x, k, depth + 1) for k, x in items)


def loads(text: str, source: str = "<string>") -> dict[str, Any]:
    """Parse TOML text; a syntax error becomes a ConfigError naming source and line.

    A leading byte-order mark is ignored; nesting deeper than :data:`MAX_DEPTH`
    and integers outside the 64-bit range TOML defines are refused.
    """
    if text.startswith("\ufeff"):
        text = text[1:]
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"malformed TOML: {exc}", source) from None
    except RecursionError:
        raise ConfigError(f"arrays or inline tables nested too deeply (more than {MAX_DEPTH} levels)",
                          source) from None
    check_toml_tree(doc, source)
    return doc


def read_text(path: str | Path, what: str = "file", limit: int = _files.TOML_LIMIT) -> str:
    """A UTF-8 text file (regular file, at most `limit` bytes); anything else is a ConfigError naming it."""
    return _files.read_text(path, what, limit)


def read_toml(path: str | Path, what: str = "TOML file") -> dict[str, Any]:
    """Read a TOML file; missing file or bad syntax give a ConfigError naming the file and line."""
    return loads(read_text(path, what), str(Path(path)))


def _scalar(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        esc = v.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")
        return f'"{esc}"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_scalar(x) for x in v) + "]"
    if isinstance(v, Mapping):
        return "{ " + ", ".join(f"{_key(k)} = {_scalar(x)}" for k, x in v.items()) + " }"
    if hasattr(v, "item"):  # numpy scalar
        return _scalar(v.item())
    raise TypeError(f"cannot write {type(v).__name__} as TOML")


def _key(k: str) -> str:
    return k if k.replace("_", "").replace("-", "").isalnum() else _scalar(k)


def dumps(doc: Mapping[str, Any], header: str = "") -> str:
    """Write nested mappings as TOML (tables for mappings, inline values otherwise)."""
    lines: list[str] = []
    if header:
        lines += [f"# {ln}" if ln else "#" for ln in header.splitlines()]
        lines.append("")

    def emit(table: Mapping[str, Any], prefix: str) -> None:
        subs = []
        for k, v in table.items():
            if v is None:
                continue
            if isinstance(v, Mapping):
                subs.append((k, v))
            elif isinstance(v, (list, tuple)) and v and all(isinstance(x, Mapping) for x in v):
                subs.append((k, list(v)))  # type: ignore[arg-type]
            else:
                lines.append(f"{_key(k)} = {_scalar(v)}")
        for k, v in subs:
            name = f"{prefix}.{_key(k)}" if prefix else _key(k)
            if isinstance(v, list):
                for item in v:
                    lines.append("")
                    lines.append(f"[[{name}]]")
                    emit(item, name)
            else:
                lines.append("")
                lines.append(f"[{name}]")
                emit(v, name)

    emit(doc, "")
    return "\n".join(lines).lstrip("\n") + "\n"
