"""Report drift between the lock file and the newest releases (``make test-latest``).

Run inside the ``.venv-latest`` interpreter::

    python tools/drift.py --lock requirements.lock --out build/latest -- python -m pytest -q tests

It lists every installed distribution whose version differs from the one the lock pins for
this interpreter, runs the command after ``--`` (the test suite), and writes both to
``OUT/drift.txt`` and ``OUT/drift.json``.  The exit status is 0 whatever the tests gave:
drift is reported, main is not failed by a library release.  It is 2 only when the call
itself is wrong (no lock file, no command).
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
from importlib import metadata
from pathlib import Path

from packaging.markers import Marker
from packaging.utils import canonicalize_name

_PIN = re.compile(r"^([A-Za-z0-9][A-Za-z0-9._-]*)(?:\[[^\]]*\])?==([^\s;\\]+)\s*(?:;\s*([^\\#]+))?")


def locked_versions(lock: Path) -> dict[str, str]:
    """Return ``{name: version}`` of the pins of *lock* whose markers hold here."""
    pins: dict[str, str] = {}
    for line in lock.read_text(encoding="utf-8").splitlines():
        m = _PIN.match(line.strip())
        if not m:
            continue
        name, version, marker = m.group(1), m.group(2), m.group(3)
        if marker and not Marker(marker.strip()).evaluate():
            continue
        pins[canonicalize_name(name)] = version
    return pins


def installed_versions() -> dict[str, str]:
    """Return ``{name: version}`` of every distribution installed in this interpreter."""
    return {canonicalize_name(d.metadata["Name"]): d.version for d in metadata.distributions()
            if d.metadata["Name"]}


def main(argv: list[str] | None = None) -> int:
    """Entry point; see the module docstring."""
    argv = list(sys.argv[1:] if argv is None else argv)
    cmd: list[str] = []
    if "--" in argv:
        i = argv.index("--")
        argv, cmd = argv[:i], argv[i + 1:]
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--lock", type=Path, required=True)
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args(argv)
    if not args.lock.is_file() or not cmd:
        sys.stderr.write("drift: need an existing --lock file and a command after --\n")
        return 2
    pins, have = locked_versions(args.lock), installed_versions()
    changed = sorted((n, pins[n], have[n]) for n in pins if n in have and have[n] != pins[n])
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    tail = (proc.stdout + proc.stderr).strip().splitlines()[-40:]
    verdict = "no drift in the tests" if proc.returncode == 0 else (
        f"DRIFT: the tests exit {proc.returncode} with the newest releases")
    lines = [f"drift against {args.lock}: {verdict}", "",
             "versions that differ from the lock (name: locked -> newest):"]
    lines += [f"  {n}: {a} -> {b}" for n, a, b in changed] or ["  none"]
    lines += ["", "last lines of the test run:"] + [f"  {t}" for t in tail]
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "drift.txt").write_text("\n".join(lines) + "\n", encoding="utf-8")
    (args.out / "drift.json").write_text(json.dumps(
        {"tests_exit": proc.returncode, "verdict": verdict,
         "changed": [{"name": n, "locked": a, "newest": b} for n, a, b in changed]},
        indent=2) + "\n", encoding="utf-8")
    sys.stdout.write("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
