"""One vocabulary: the glossary of docs/architecture.md against the command line and the TOML files.

The glossary's last column lists retired names (the synonyms a concept no longer has). No CLI flag
of any verb and no key of any TOML file the project ships (experiments, examples, test data) may
be one of them, and the flags and ``[table] key`` names the glossary gives must exist.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import tomllib
from pathlib import Path

import pytest

from aiactl.cli import build_parser

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "architecture.md"
COLUMNS = ("concept", "C", "Python", "TOML", "CLI", "Parquet / JSON", "retired")


def glossary() -> list[dict[str, str]]:
    """The rows of the glossary table (column name -> cell text)."""
    text = DOC.read_text(encoding="utf-8")
    body = text[text.index("## Glossary"):]
    body = body[:body.index("\n## ")]
    rows = [ln for ln in body.splitlines() if ln.startswith("|")]
    head = [c.strip() for c in rows[0].strip("|").split("|")]
    assert tuple(head) == COLUMNS, head
    out = []
    for ln in rows[2:]:
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", ln.strip().strip("|"))]
        assert len(cells) == len(COLUMNS), ln
        out.append(dict(zip(COLUMNS, cells)))
    return out


def names(cell: str) -> list[str]:
    """The backticked names of a cell."""
    return re.findall(r"`([^`]+)`", cell)


def cli_flags() -> dict[str, set[str]]:
    """Verb -> its option strings."""
    parser, _ = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return {verb: {s for a in p._actions for s in a.option_strings} for verb, p in sub.choices.items()}


def _keys(table: object, path: str, out: set[tuple[str, str]]) -> None:
    if isinstance(table, dict):
        for k, v in table.items():
            out.add((path, k))
            _keys(v, f"{path}.{k}" if path else k, out)
    elif isinstance(table, list):
        for v in table:
            _keys(v, path, out)


def toml_keys() -> set[tuple[str, str]]:
    """(table path, key) of every TOML file in the repository (inline tables included)."""
    files = subprocess.run(["git", "ls-files", "*.toml"], cwd=ROOT, capture_output=True, text=True,
                           check=True).stdout.split()
    out: set[tuple[str, str]] = set()
    for f in files:
        if f == "pyproject.toml":
            continue
        _keys(tomllib.loads((ROOT / f).read_text(encoding="utf-8")), "", out)
    assert len(files) > 20
    return out


ROWS = glossary()


def test_the_glossary_has_the_concepts_of_the_vocabulary():
    concepts = {r["concept"].split(" (")[0] for r in ROWS}
    for c in ("controller type", "plant type", "sensor noise seed", "PSO seed", "steady window",
              "error at the end of a run", "hunting figures over the steady window", "no figures written"):
        assert c in concepts, c


def test_no_cli_flag_is_a_retired_name():
    flags = cli_flags()
    every = set().union(*flags.values())
    for row in ROWS:
        for old in names(row["retired"]):
            verb, _, flag = old.rpartition(" ")
            if not flag.startswith("--"):
                continue
            if verb:  # a flag retired in one verb (tune --seed is the sensor seed there now, as elsewhere)
                continue
            assert flag not in every, f"{flag} is retired ({row['concept']})"
    assert "--noise-seed" not in flags["tune"] and "--pso-seed" in flags["tune"]
    assert "--no-plots" not in every and "--no-figures" in flags["tune"] and "--no-figures" in flags["sweep"]


def test_the_cli_flags_of_the_glossary_exist():
    every = set().union(*cli_flags().values())
    for row in ROWS:
        for name in names(row["CLI"]):
            if name.startswith("--"):
                assert name in every, f"{name} ({row['concept']})"


def test_no_toml_key_is_a_retired_name():
    keys = {k for _, k in toml_keys()}
    for row in ROWS:
        for old in names(row["retired"]):
            if old.startswith(("-", "aiactl.")) or " " in old:
                continue
            assert old not in keys, f"TOML key {old!r} is retired ({row['concept']}); the name is {row['TOML']}"


def test_the_toml_keys_of_the_glossary_exist():
    keys = toml_keys()
    for row in ROWS:
        for name in names(row["TOML"]):
            m = re.fullmatch(r"\[\[?([\w.]+)\]?\] (\w+)(?: = .*)?", name)
            if m is None:
                continue
            table, key = m.groups()
            if table == "tune.objective_options":
                continue  # written by `aiactl tune` only when options are set
            assert (table, key) in keys or any(t.endswith(table) and k == key for t, k in keys), name


@pytest.mark.parametrize("old", ["--noise", "--noise-seed", "--no-plots"])
def test_a_retired_flag_is_refused(old, capsys):
    from aiactl.cli import main
    with pytest.raises(SystemExit) as exc:
        main(["tune" if old != "--noise" else "simulate", old, "1"] if old != "--no-plots" else ["tune", old])
    assert exc.value.code == 2
