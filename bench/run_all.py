"""`make bench`: every benchmark of aiactl, side by side, one after the other.

Each benchmark prints its own table (ratios measured in the same run) and writes
JSON into build/bench/.  Figures are recorded in docs/performance.md with the
command that gives them.  Missing optional parts (the Cortex-M tool chain) are
reported, not fatal.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "build" / "bench"


def run(title: str, cmd: list[str]) -> int:
    print(f"\n=== {title}\n$ {' '.join(cmd)}", flush=True)
    return subprocess.call(cmd, cwd=ROOT)


def main() -> int:
    OUT.mkdir(parents=True, exist_ok=True)
    py = sys.executable
    failures = 0
    for prec in ("double", "float"):
        exe = ROOT / "build" / prec / "bench_core"
        if exe.exists():
            failures += run(f"C core ({prec})", [str(exe), "--json", str(OUT / f"core_{prec}.json")]) != 0
        else:
            print(f"\n=== C core ({prec}): {exe} not built (make test-c builds it)")
    failures += run("Python API vs python-control and plain Python",
                    [py, "bench/bench_python.py", "--json", str(OUT / "python.json")]) != 0
    if (ROOT / "bench" / "bench_batch.py").exists():
        failures += run("simulate_batch: first call, memory, threads, Numba peer",
                        [py, "bench/bench_batch.py", "--json", str(OUT / "batch.json")]) != 0
    if (ROOT / "bench" / "bench_tune.py").exists():
        failures += run("PSO tuning (Table 3 workload)", [py, "bench/bench_tune.py", "--json", str(OUT / "tune.json")]) != 0
    if (ROOT / "bench" / "bench_pneumatic.py").exists():
        failures += run("Pneumatic physics plant", [py, "bench/bench_pneumatic.py", "--json", str(OUT / "pneumatic.json")]) != 0
    if (ROOT / "bench" / "bench_physics.py").exists():
        failures += run("Physics plant: the four speed targets, fixed RK4 vs integration by error",
                        [py, "bench/bench_physics.py", "--json", str(OUT / "physics.json")]) != 0
    if (ROOT / "bench" / "bench_stroke_tune.py").exists():
        failures += run("Robust tuning at the design map's budget (<= 30 s per family)",
                        [py, "bench/bench_stroke_tune.py", "--json", str(OUT / "stroke_tune.json")]) != 0
    if (ROOT / "bench" / "bench_reproduce.py").exists():
        failures += run("aiactl reproduce", [py, "bench/bench_reproduce.py", "--json", str(OUT / "reproduce.json")]) != 0
    if (ROOT / "bench" / "bench_ident.py").exists():
        # IDENT_SEEDS: noise seeds per data set (the documented figures: see docs/identification.md)
        seeds = os.environ.get("IDENT_SEEDS", "100")
        failures += run("Identification vs N4SID and ARX (5 plants x step/PRBS)",
                        [py, "bench/bench_ident.py", "--seeds", seeds, "--json", str(OUT / "ident.json")]) != 0
    if (ROOT / "bench" / "bench_sweep.py").exists():
        failures += run("aiactl sweep (100,000 linear runs, 10,000 physics runs)",
                        [py, "bench/bench_sweep.py", "--json", str(OUT / "sweep.json")]) != 0
    if shutil.which("arm-none-eabi-gcc") and shutil.which("qemu-system-arm"):
        failures += run("PIL on QEMU (10 s at 1 kHz, physics plant)",
                        [py, "bench/bench_pil.py", "--json", str(OUT / "pil.json")]) != 0
    if (ROOT / "bench" / "bench_tuner.py").exists():
        failures += run("aiactl tuner in headless Chromium (slider -> update latency)",
                        [py, "bench/bench_tuner.py", "--json", str(OUT / "tuner.json")]) != 0
    emb = ROOT / "embedded" / "bench.sh"
    if emb.exists():
        if shutil.which("arm-none-eabi-gcc") and shutil.which("qemu-system-arm"):
            failures += run("Cortex-M3 instructions per step", ["bash", str(emb), str(OUT / "embedded.json")]) != 0
        else:
            print("\n=== Cortex-M3: arm-none-eabi-gcc / qemu-system-arm not installed "
                  "(make test installs them via tests/test_embedded.py)")
    print(f"\nJSON in {OUT}", flush=True)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
