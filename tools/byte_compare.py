"""Check that a change keeps every number a user sees: run, then compare byte for byte.

``run OUT`` writes, with the ``aiactl`` that this Python imports (the installed package, or
the one on ``PYTHONPATH``), everything the comparison covers:

- ``OUT/reproduce``: ``aiactl reproduce`` (``--quick`` with ``--quick``);
- ``OUT/golden.h`` and ``OUT/golden.json``: ``python -m aiactl.embedded.golden``;
- ``OUT/sweeps/NAME``: ``aiactl sweep --no-figures`` of every ``experiments/sweeps/*.toml``.

``compare A B`` compares two such folders: ``results.json`` of the report with source paths
masked (any path up to the package's ``aiactl/`` folder, and the ``--out`` folder), every other
data file of the report (tables, traces; not ``run.json``, the command, date and timings of the
run, nor the figures and pages) byte for byte, the golden header and JSON, and each
sweep's ``results.parquet`` byte for byte and ``summary.json`` without its ``engine`` line (the
workers and wall time of the run). It prints one line per difference and exits 1
if there is any, 0 otherwise.

Typical use, the base commit's package beside the working tree's::

    python tools/byte_compare.py run /tmp/cmp/new
    PYTHONPATH=/tmp/base/site python tools/byte_compare.py run /tmp/cmp/base   # base package
    python tools/byte_compare.py compare /tmp/cmp/base /tmp/cmp/new
"""
from __future__ import annotations

import argparse
import json
import pathlib
import re
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
SWEEPS = ROOT / "experiments" / "sweeps"

# a path of the installed package (site-packages/aiactl/..., python/aiactl/..., a copy elsewhere)
_PKG_PATH = re.compile(r'[^"\s]*?/aiactl/')


def _run(cmd: list[str]) -> None:
    print("+", " ".join(cmd), file=sys.stderr, flush=True)
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)


def run(out: pathlib.Path, quick: bool) -> None:
    """Write the reproduce report, the golden vectors and the sweep tables into *out*."""
    out.mkdir(parents=True, exist_ok=True)
    py = sys.executable
    rep = [py, "-m", "aiactl", "reproduce", "--out", str(out / "reproduce")]
    _run(rep + (["--quick"] if quick else []))
    _run([py, "-m", "aiactl.embedded.golden", "--out", str(out / "golden.h"),
          "--json", str(out / "golden.json")])
    for spec in sorted(SWEEPS.glob("*.toml")):
        _run([py, "-m", "aiactl", "sweep", "--no-figures", "--out", str(out / "sweeps" / spec.stem), str(spec)])


def masked(text: str, folder: pathlib.Path) -> str:
    """*text* with the package's paths and the output folder replaced by placeholders."""
    text = text.replace(str(folder.resolve()), "<out>").replace(str(folder), "<out>")
    return _PKG_PATH.sub("<pkg>/", text)


def _untimed(path: pathlib.Path) -> object:
    """A sweep's summary.json without its ``engine`` line (workers and wall time of the run)."""
    doc = json.loads(path.read_text())
    doc.pop("engine", None)
    return doc


def _files(folder: pathlib.Path) -> dict[str, pathlib.Path]:
    return {str(p.relative_to(folder)): p for p in sorted(folder.rglob("*")) if p.is_file()}


def compare(a: pathlib.Path, b: pathlib.Path) -> list[str]:
    """Differences between the folders *a* and *b* written by :func:`run` (empty: identical)."""
    diffs: list[str] = []
    fa = {k: v for k, v in _files(a).items() if _covered(k)}
    fb = {k: v for k, v in _files(b).items() if _covered(k)}
    for k in sorted(set(fa) ^ set(fb)):
        diffs.append(f"only in {'A' if k in fa else 'B'}: {k}")
    for k in sorted(set(fa) & set(fb)):
        if k.endswith("results.json"):
            same = masked(fa[k].read_text(), a) == masked(fb[k].read_text(), b)
        elif k.endswith("summary.json"):
            same = _untimed(fa[k]) == _untimed(fb[k])
        else:
            same = fa[k].read_bytes() == fb[k].read_bytes()
        if not same:
            diffs.append(f"differs: {k}")
    return diffs


def _covered(rel: str) -> bool:
    """The files compared: the report's data (not its figures), golden, sweep tables."""
    parts = pathlib.PurePosixPath(rel).parts
    if parts[0] == "reproduce":  # run.json: the command, date and timings of the run
        return parts[-1] != "run.json" and not rel.endswith((".png", ".svg", ".pdf", ".html", ".md", ".lock"))
    if parts[0] == "sweeps":
        return parts[-1] in ("results.parquet", "summary.json")
    return rel in ("golden.h", "golden.json")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="write reproduce, golden and sweeps into OUT")
    r.add_argument("out", type=pathlib.Path)
    r.add_argument("--quick", action="store_true", help="aiactl reproduce --quick")
    c = sub.add_parser("compare", help="compare two folders written by run")
    c.add_argument("a", type=pathlib.Path)
    c.add_argument("b", type=pathlib.Path)
    args = ap.parse_args(argv)
    if args.cmd == "run":
        run(args.out, args.quick)
        return 0
    diffs = compare(args.a, args.b)
    for d in diffs:
        print(d)
    n = len([p for p in _files(args.a) if _covered(p)])
    print(f"{n} files compared: {'identical' if not diffs else f'{len(diffs)} differ'}")
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
