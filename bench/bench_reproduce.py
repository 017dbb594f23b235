"""`aiactl reproduce` wall time (issue 4 target: paper + hardware settings, no grid, < 30 s),
and the full default run for reference.

    python bench/bench_reproduce.py [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def timed(args: list[str]) -> float:
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "aiactl", "reproduce", "--out", str(Path(d) / "r"), *args],
                       check=True, stdout=subprocess.DEVNULL)
        return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    rows = [
        ("reproduce --settings paper,hardware --no-grid", timed(["--settings", "paper,hardware", "--no-grid"]), 30.0),
        ("reproduce (all settings, grid, Table 3 PSO)", timed([]), None),
    ]
    print(f"{'case':50s} {'wall time':>10s} {'target':>10s}")
    for name, t, tgt in rows:
        print(f"{name:50s} {t:8.1f} s {'< %g s' % tgt if tgt else '':>10s}")
    if a.json:
        Path(a.json).write_text(json.dumps([{"case": n, "seconds": t, "target_s": g} for n, t, g in rows], indent=2))


if __name__ == "__main__":
    main()
