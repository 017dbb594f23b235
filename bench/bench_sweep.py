"""`aiactl sweep` end to end (issue 14): runs, Parquet chunks, the final table; 1 core vs 2 cores,
processes vs threads, and the overhead of a Dask LocalCluster.

* linear: the paper's model with the nonlinear AIA PI (signal reading; the branch reading diverges at
  1 ms), 10 s at 1 ms, steps of 10-150 mm up and down anywhere in [0, 200] mm, k_n drawn per run
  (target: 100,000 runs <= 20 s);
* physics: the pneumatic plant, PI (27, 3.5) with valve limits +-100 %, encoder 0.01 mm and sensor
  noise, mass +-30 %, supply pressure +-10 %, friction +-30 %, steps of 10-150 mm (target: 10,000
  runs <= 60 s).

    python bench/bench_sweep.py [--runs-linear N] [--runs-physics N] [--json FILE] [--no-dask]

The defaults are the issue's sizes; smaller sizes give the per-run cost (printed as runs/s).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import tempfile
import time
from pathlib import Path

import aiactl.sweep as sw
from aiactl._toml import loads

LINEAR = """
[sweep]
name = "bench-linear"
seed = 1
samples = {samples}
chunk = 500
dt = 0.001
t_end = 10.0
window = 3.0
diverge_limit = 1e4
[plant]
kind = "preset"
preset = "ipa-paper"
[reference]
kind = "step"
final = 100.0
[[controllers]]
label = "NonL AIA PI"
type = "nonlinear_aia"
kp = 27.0
ki = 3.5
reading = "signal"
k_n = 0.02
e_max = 50.0
[vary.step]
bounds = [0.0, 200.0]
size = {{ dist = "uniform", low = 10.0, high = 150.0 }}
start = {{ dist = "uniform", low = 0.0, high = 200.0 }}
direction = {{ dist = "choice", values = ["up", "down"] }}
[vary.controllers."NonL AIA PI"]
k_n = {{ dist = "uniform", low = 0.0, high = 0.05 }}
"""

PHYSICS = """
[sweep]
name = "bench-physics"
seed = 2
samples = {samples}
chunk = 100
dt = 0.001
t_end = 10.0
window = 3.0
[plant]
kind = "pneumatic"
preset = "default"
[reference]
kind = "step"
final = 100.0
[sensor]
quantum = 0.01
noise_std = 0.005
[[controllers]]
label = "PI"
type = "pi"
kp = 27.0
ki = 3.5
u_min = -100.0
u_max = 100.0
[vary.plant]
mass = {{ dist = "uniform", rel = 0.3 }}
p_supply = {{ dist = "uniform", rel = 0.1 }}
friction = {{ dist = "uniform", rel = 0.3 }}
[vary.step]
size = {{ dist = "uniform", low = 10.0, high = 150.0 }}
start = {{ dist = "uniform", low = 0.0, high = 200.0 }}
direction = {{ dist = "choice", values = ["up", "down"] }}
"""


def spec_of(text: str, name: str) -> sw.SweepSpec:
    return sw.parse_spec(loads(text, name), name, text)


def timed(spec: sw.SweepSpec, **kw: object) -> tuple[float, object]:
    d = Path(tempfile.mkdtemp(prefix="aiactl-bench-sweep-"))
    try:
        t0 = time.perf_counter()
        table = sw.run(spec, d / "out", **kw)  # type: ignore[arg-type]
        return time.perf_counter() - t0, table
    finally:
        shutil.rmtree(d, ignore_errors=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs-linear", type=int, default=100_000)
    ap.add_argument("--runs-physics", type=int, default=10_000)
    ap.add_argument("--no-dask", action="store_true")
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    rows = []
    cases = [("linear", LINEAR, a.runs_linear, 20.0 * a.runs_linear / 100_000),
             ("physics", PHYSICS, a.runs_physics, 60.0 * a.runs_physics / 10_000)]
    print(f"CPU: {platform.processor() or platform.machine()}, {os.cpu_count()} cores; "
          f"load average {os.getloadavg()[0]:.1f} (shared machine)")
    print(f"{'case':44s} {'runs':>8s} {'time':>9s} {'runs/s':>9s} {'target':>9s}")
    for name, text, n, target in cases:
        if n <= 0:
            continue
        spec = spec_of(text.format(samples=n), name)
        ref = None
        variants = [("1 core (in process)", {"workers": 1}), ("2 cores, processes", {"workers": 2}),
                    ("2 cores, threads", {"workers": 2, "executor": "thread"})]
        if not a.no_dask:
            variants.append(("Dask LocalCluster, 2 worker processes", {"workers": 2, "dask": "local"}))
        for vname, kw in variants:
            secs, table = timed(spec, **kw)
            if ref is None:
                ref = table
            else:
                assert table.equals(ref) or _same_bits(table, ref), f"{name} {vname}: different table"
            rows.append({"case": f"{name}: {vname}", "runs": n, "seconds": secs, "target_s": target})
            print(f"{name + ': ' + vname:44s} {n:8d} {secs:8.2f}s {n / secs:9.0f} {target:8.1f}s", flush=True)
    if a.json:
        with open(a.json, "w") as fh:
            json.dump({"cpu": platform.processor(), "cores": os.cpu_count(), "load": os.getloadavg()[0],
                       "rows": rows}, fh, indent=2)


def _same_bits(x: object, y: object) -> bool:
    import numpy as np
    for name in x.column_names:  # type: ignore[attr-defined]
        p = x.column(name).to_numpy(zero_copy_only=False)  # type: ignore[attr-defined]
        q = y.column(name).to_numpy(zero_copy_only=False)  # type: ignore[attr-defined]
        if p.dtype.kind == "f":
            if not np.array_equal(p.view(np.uint64), q.view(np.uint64)):
                return False
        elif not (p == q).all():
            return False
    return True


if __name__ == "__main__":
    main()
