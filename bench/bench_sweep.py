"""`aiactl sweep` end to end (issue 14): runs, Parquet chunks, the final table; 1 core vs 2 cores,
processes vs threads, and the overhead of a Dask LocalCluster.

* linear: the paper's model with the nonlinear AIA PI (signal reading; the branch reading diverges at
  1 ms), 10 s at 1 ms, steps of 10-150 mm up and down anywhere in [0, 200] mm, k_n drawn per run
  (target: 100,000 runs <= 20 s);
* physics: the pneumatic plant, PI (27, 3.5) with valve limits +-100 %, encoder 0.01 mm and sensor
  noise, mass +-30 %, supply pressure +-10 %, friction +-30 %, steps of 10-150 mm (target: 10,000
  runs <= 60 s);
* the Python part per run: the same sweeps with a 2-sample horizon (t_end = 2 dt), one core, so
  that the C core does almost nothing (drawing the inputs, the C structs, the table, the Parquet
  chunks).

Each row gives the wall time, the CPU time of the process and its children (getrusage: less
sensitive than the wall time to other jobs on a shared machine) and the load average (1 min) at
its start and end; a 2-run sweep first loads what every row needs once (the C core's declarations,
pyarrow).  Every variant's table is asserted bit-identical to the 1-core one.

    python bench/bench_sweep.py [--runs-linear N] [--runs-physics N] [--variants 1,2p,2t,dask]
                                [--overhead-runs N] [--json FILE] [--no-dask]
    python bench/bench_sweep.py --profile N     # cProfile of N linear runs in process (chunks + Parquet)

The defaults are the sizes of the speed targets (docs/performance.md); smaller sizes give the per-run cost (printed as runs/s).
"""

from __future__ import annotations

import argparse
import cProfile
import json
import os
import platform
import pstats
import resource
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
ess_window = 3.0
diverge_limit = 1e4
[plant]
type = "preset"
preset = "ipa-paper"
[reference]
type = "step"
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
ess_window = 3.0
[plant]
type = "pneumatic"
preset = "default"
[reference]
type = "step"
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


def _cpu() -> float:
    """CPU seconds of this process and its finished children (the worker processes)."""
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def timed(spec: sw.SweepSpec, **kw: object) -> tuple[dict[str, float], object]:
    """Run the sweep into a fresh folder: ({seconds, cpu_s, load_start, load_end}, table)."""
    d = Path(tempfile.mkdtemp(prefix="aiactl-bench-sweep-"))
    try:
        load0, c0, t0 = os.getloadavg()[0], _cpu(), time.perf_counter()
        table = sw.run(spec, d / "out", **kw)  # type: ignore[arg-type]
        secs, cpu = time.perf_counter() - t0, _cpu() - c0
        return {"seconds": secs, "cpu_s": cpu, "load_start": load0, "load_end": os.getloadavg()[0]}, table
    finally:
        shutil.rmtree(d, ignore_errors=True)


VARIANTS = {"1": ("1 core (in process)", {"workers": 1}),
            "2p": ("2 cores, processes", {"workers": 2}),
            "2t": ("2 cores, threads", {"workers": 2, "executor": "thread"}),
            "dask": ("Dask LocalCluster, 2 worker processes", {"workers": 2, "dask": "local"})}


def short(text: str) -> str:
    """The sweep with a 2-sample horizon (t_end = 2 dt): what is left is the Python part of a run."""
    return text.replace("t_end = 10.0", "t_end = 0.002").replace("ess_window = 3.0", "ess_window = 0.001")


def row_line(name: str, n: int, r: dict[str, float], target: str) -> str:
    return (f"{name:44s} {n:8d} {r['seconds']:8.2f}s {n / r['seconds']:9.0f} {r['cpu_s']:8.2f}s "
            f"{1e6 * r['cpu_s'] / n:9.1f} {r['load_start']:5.1f}-{r['load_end']:<5.1f} {target:>9s}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs-linear", type=int, default=100_000)
    ap.add_argument("--runs-physics", type=int, default=10_000)
    ap.add_argument("--overhead-runs", type=int, default=20_000,
                    help="runs of the 2-sample rows (the Python part per run; 0: none)")
    ap.add_argument("--variants", default="1,2p,2t,dask",
                    help="comma-separated: 1 (one core), 2p (2 processes), 2t (2 threads), dask")
    ap.add_argument("--no-dask", action="store_true")
    ap.add_argument("--json", default=None)
    ap.add_argument("--profile", type=int, default=0, metavar="N",
                    help="only profile N linear runs in this process (cProfile: where the time goes)")
    a = ap.parse_args()
    if a.profile:
        profile(spec_of(LINEAR.format(samples=a.profile), "linear"))
        return
    chosen = [v for v in a.variants.split(",") if v and not (a.no_dask and v == "dask")]
    bad = [v for v in chosen if v not in VARIANTS]
    if bad:
        ap.error(f"unknown variant(s) {bad}; choose among {list(VARIANTS)}")
    rows = []
    cases = [("linear", LINEAR, a.runs_linear, 20.0 * a.runs_linear / 100_000),
             ("physics", PHYSICS, a.runs_physics, 60.0 * a.runs_physics / 10_000)]
    print(f"CPU: {platform.processor() or platform.machine()}, {os.cpu_count()} cores; "
          f"load average {os.getloadavg()[0]:.1f} (shared machine)")
    print(f"{'case':44s} {'runs':>8s} {'time':>9s} {'runs/s':>9s} {'CPU':>9s} {'CPU us/run':>9s} "
          f"{'load':>11s} {'target':>9s}")
    for name, text, n, target in cases:
        if n <= 0:
            continue
        spec = spec_of(text.format(samples=n), name)
        # one-off costs out of the first row: the C core's declarations, pyarrow's pandas shim
        sw.run(spec_of(short(text).format(samples=2), name), workers=1)
        ref = None
        local: dict[str, float] = {}
        for v in chosen:
            vname, kw = VARIANTS[v]
            r, table = timed(spec, **kw)
            if ref is None:
                ref = table
            else:
                assert table.equals(ref) or _same_bits(table, ref), f"{name} {vname}: different table"
            local[v] = r["seconds"]
            rows.append({"case": f"{name}: {vname}", "runs": n, "target_s": target, **r})
            print(row_line(f"{name}: {vname}", n, r, f"{target:.1f}s"), flush=True)
        if "dask" in local and "2p" in local:
            over = local["dask"] - local["2p"]
            rows.append({"case": f"{name}: Dask LocalCluster overhead over 2 processes", "runs": n, "seconds": over})
            print(f"{name + ': Dask overhead over 2 processes':44s} {n:8d} {over:8.2f}s", flush=True)
    for name, text in (("linear", LINEAR), ("physics", PHYSICS)):
        n = a.overhead_runs // (1 if name == "linear" else 10)
        if n <= 0:
            continue
        r, _ = timed(spec_of(short(text).format(samples=n), name), workers=1)
        rows.append({"case": f"{name}: Python part (2-sample runs, 1 core)", "runs": n, **r})
        print(row_line(f"{name}: Python part (2-sample runs, 1 core)", n, r, "-"), flush=True)
    if a.json:
        os.makedirs(os.path.dirname(a.json) or ".", exist_ok=True)
        with open(a.json, "w") as fh:
            json.dump({"cpu": platform.processor(), "cores": os.cpu_count(), "load": os.getloadavg()[0],
                       "rows": rows}, fh, indent=2)


def profile(spec: sw.SweepSpec) -> None:
    """cProfile of every chunk of `spec` run in this process and written to Parquet bytes."""
    sw.run_chunk(spec_of(short(LINEAR).format(samples=2), "warm-up"), 0)
    prof = cProfile.Profile()
    t0 = time.perf_counter()
    prof.enable()
    for k in range(spec.n_chunks):
        sw.engine._parquet_bytes(sw.run_chunk(spec, k))
    prof.disable()
    print(f"{spec.n_runs} runs in {time.perf_counter() - t0:.2f} s (profiled); load average {os.getloadavg()[0]:.1f}")
    pstats.Stats(prof).sort_stats("cumulative").print_stats(20)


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
