"""The physics plant's speed targets, fixed-step RK4 (rk_tol = 0) against integration by error
(rk_tol = 1e-6, the default since 2026-12-24), side by side in one run:

1. one 10 s closed loop, the paper's PI (27, 3.5) with valve limits +-100 %, encoder 0.01 mm and noise
   (the valves chatter), and the bounded nonlinear AIA PI of the bars (kp_max 200): real-time factor
   (target >= 2,000);
2. a batch on one core: 32 such chattering runs (noise seeds differ; target >= 8,000 per core) and 32
   runs of the sweep's spread (mass +-30 %, supply +-10 %, friction +-30 %, steps of 10-150 mm;
   target >= 15,000 per core);
3. one robust tuning of the PI family of `physics-tuned` (16 particles x 20 iterations x 16 scenarios
   x 6 s) with 2 threads (target <= 30 s), and every family (target <= 3 min; the default integrator
   only, ``--skip-families`` leaves it out);
4. the 10,000-run physics sweep of bench/bench_sweep.py on 2 processes (target <= 10 s);
   ``--sweep-runs N`` times N runs and scales to 10,000.  Then where its CPU goes: per run in the
   worker processes, of which the C batch alone (timed in this process on 200 of the runs), and in
   the main process, with the wall time that CPU allows on 2 free cores.

Rows 1-2 are CPU time of the process (``time.process_time``, one thread at work: a busy machine
deschedules a process, it does not slow its instructions much); rows 3-4 wall time on 2 cores, with the CPU time of the process
and its children after the slash.  The load average is printed: on a shared machine compare the two
columns of a row, measured one after the other.  At the end the rows again as a markdown table
(docs/performance.md's).

    python bench/bench_physics.py [--json FILE] [--skip-families] [--sweep-runs N] [--skip-tune]
"""

from __future__ import annotations

import os

# the CPU time of the process counts every thread: no idle BLAS threads spinning in it
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import dataclasses
import json
import platform
import resource
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from aiactl import PI, NonlinearAIA, Sensor, TransferFunction, simulate, simulate_batch
from aiactl.pneumatic import PneumaticPlant, pneumatic_plant
from aiactl.tune import physics
from aiactl.tune.robust import ScenarioSpread

from _timing import median_time


def cpu_time(fn, repeat: int) -> float:  # type: ignore[no-untyped-def]
    """Median CPU time of the process over `repeat` calls of fn(), s.  The process's, not the calling
    thread's: a long C call runs in a worker thread (``simulate._call_interruptibly``)."""
    return median_time(fn, repeat, clock=time.process_time)


def _cpu2() -> tuple[float, float]:
    """CPU seconds of this process and of its finished children (the sweep's worker processes)."""
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime, kids.ru_utime + kids.ru_stime


def _cpu() -> float:
    return sum(_cpu2())

TOL = 1e-6
PI_PAPER = PI(kp=27.0, ki=3.5, u_min=-100.0, u_max=100.0)
NL_BARS = NonlinearAIA(kp=27.0, ki=3.5, k_n=0.02, e_max=50.0, u_min=-100.0, u_max=100.0, kp_max=200.0,
                       ki_max=50.0)


def plants(tol: float) -> PneumaticPlant:
    base = pneumatic_plant()
    return PneumaticPlant(dataclasses.replace(base.params, rk_tol=tol))


def with_tol(p: PneumaticPlant, tol: float) -> PneumaticPlant:
    return PneumaticPlant(dataclasses.replace(p.params, rk_tol=tol), name=p.name)


def single(tol: float, cfg: object) -> float:
    P = plants(tol)
    s = Sensor(quantum=0.01, noise_std=0.005, seed=1)
    simulate(P, cfg, 100.0, 10.0, 1e-3, sensor=s)
    return 10.0 / cpu_time(lambda: simulate(P, cfg, 100.0, 10.0, 1e-3, sensor=s), 5)


def batch_chatter(tol: float) -> float:
    P = plants(tol)
    sens = [Sensor(quantum=0.01, noise_std=0.005, seed=i + 1) for i in range(32)]
    return 320.0 / cpu_time(lambda: simulate_batch(P, PI_PAPER, 100.0, 10.0, 1e-3, sensor=sens, workers=1), 3)


def batch_sweep(tol: float) -> float:
    sc = ScenarioSpread(n=32, seed=7).draw(pneumatic_plant())
    pl = [with_tol(s.plant, tol) for s in sc]
    return 320.0 / cpu_time(lambda: simulate_batch(pl, PI_PAPER, [s.reference for s in sc], 10.0, 1e-3,
                                                      sensor=[s.sensor for s in sc], workers=1), 3)


def floor_rtf(noise: bool) -> float:
    """RTF per core of the sweep case's closed loop with the plant taken away: the same PI and the
    same 32 sensors (quantiser, and the Box-Muller noise if `noise`) on a first-order linear plant,
    one thread (``aia_sim_run``: a sensor with noise takes the scalar path).  No pneumatic run of
    that loop can be faster: this is the controller, the sensor and the sample loop alone."""
    sc = ScenarioSpread(n=32, seed=7).draw(pneumatic_plant())
    sens = [s.sensor if noise else dataclasses.replace(s.sensor, noise_std=0.0) for s in sc]
    plant = TransferFunction([1.0], [0.05, 1.0])
    return 320.0 / cpu_time(lambda: simulate_batch(plant, PI_PAPER, 100.0, 10.0, 1e-3, sensor=sens, workers=1), 5)


CPU: dict[str, float] = {}


def tune(tol: float, families: list[str]) -> float:
    plant = plants(tol)
    c0, t0 = _cpu(), time.perf_counter()
    physics.tune_all(families, plant=plant, workers=2)
    CPU["last"] = _cpu() - c0
    return time.perf_counter() - t0


def sweep(tol: float, runs: int) -> float:
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import bench_sweep as bs
    from aiactl import sweep as sw
    text = bs.PHYSICS.replace('preset = "default"\n', f'preset = "default"\nparams = {{{{ rk_tol = {tol!r} }}}}\n')
    spec = bs.spec_of(text.format(samples=runs), "physics")
    sw.run(bs.spec_of(bs.short(text).format(samples=2), "physics"), workers=1)
    d = Path(tempfile.mkdtemp(prefix="aiactl-bench-physics-"))
    try:
        (m0, k0), t0 = _cpu2(), time.perf_counter()
        sw.run(spec, d / "out", workers=2)
        wall = time.perf_counter() - t0
        m1, k1 = _cpu2()
        CPU["last"] = (m1 - m0 + k1 - k0) * 10_000 / runs
        # where the CPU goes: the C batch (timed in one process on 200 of the runs) against the rest
        # of a worker (drawing the runs, the C structs, the chunk's table and Parquet bytes) and the
        # main process (writing the chunks, results.parquet, the summary)
        n_c = min(runs, 200)
        kern = _sweep_kernel_ms(spec, n_c)
        SPLIT[tol] = {"wall_s": wall, "main_ms": (m1 - m0) / runs * 1e3, "workers_ms": (k1 - k0) / runs * 1e3,
                      "kernel_ms": kern}
        return wall * 10_000 / runs
    finally:
        shutil.rmtree(d, ignore_errors=True)


SPLIT: dict[float, dict[str, float]] = {}


def _sweep_kernel_ms(spec: Any, n: int) -> float:
    """CPU ms per run of the C batch call alone on the sweep's first n runs (one thread, this process)."""
    import importlib
    from aiactl.sweep import engine
    sim = importlib.import_module("aiactl.simulate")
    acc = [0.0]
    orig = getattr(sim, "_call_interruptibly")

    def timed(*a: Any, **k: Any) -> Any:
        c0 = time.process_time()
        try:
            return orig(*a, **k)
        finally:
            acc[0] += time.process_time() - c0

    setattr(sim, "_call_interruptibly", timed)
    try:
        engine._table(spec, spec.batch(range(n)))
    finally:
        setattr(sim, "_call_interruptibly", orig)
    return acc[0] / n * 1e3


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--json", default=None)
    ap.add_argument("--skip-families", action="store_true", help="do not tune every family")
    ap.add_argument("--sweep-runs", type=int, default=10_000, help="runs of the sweep row (0: skip)")
    ap.add_argument("--skip-tune", action="store_true")
    a = ap.parse_args()
    print(f"CPU: {platform.processor() or platform.machine()}, {os.cpu_count()} cores; "
          f"load average {os.getloadavg()[0]:.1f} at the start (shared machine: compare within a row)")
    load0 = os.getloadavg()[0]
    print(f"{'case':58s} {'RK4 (rk_tol 0)':>14s} {'1e-6 (default)':>14s} {'target':>12s}")
    rows = []

    def fmt(v: float | None, c: float | None, unit: str) -> str:
        if v is None:
            return "-"
        return f"{v:,.0f}" if unit == "RTF" else f"{v:.1f} s / {c:.0f} s"

    def row(name: str, fn, unit: str, target: str, ok, both: bool = True) -> None:  # type: ignore[no-untyped-def]
        CPU.clear()
        old = fn(0.0) if both else None
        c_old = CPU.get("last")
        new = fn(TOL)
        c_new = CPU.get("last")
        rows.append({"case": name, "rk4": old, "rk_tol_1e-6": new, "unit": unit, "target": target,
                     "cpu_s": [c_old, c_new], "met": bool(ok(new)), "load": os.getloadavg()[0]})
        print(f"{name:58s} {fmt(old, c_old, unit):>14s} {fmt(new, c_new, unit):>14s} {target:>12s} "
              f"{'met' if ok(new) else 'MISSED'}", flush=True)

    row("1. one 10 s run, PI 27/3.5, valve limits (real-time factor)", lambda t: single(t, PI_PAPER), "RTF",
        ">= 2,000", lambda v: v >= 2000)
    row("   the same, bounded nonlinear AIA PI (kp_max 200)", lambda t: single(t, NL_BARS), "RTF",
        ">= 2,000", lambda v: v >= 2000)
    row("2. batch of 32 chattering runs, one core (RTF per core)", batch_chatter, "RTF", ">= 8,000",
        lambda v: v >= 8000)
    row("   batch of 32 runs of the sweep's spread, one core", batch_sweep, "RTF", ">= 15,000",
        lambda v: v >= 15000)
    fl = {"noise": floor_rtf(True), "no_noise": floor_rtf(False)}
    print(f"   floor: the sweep case's PI and sensors on a first-order linear plant, one core: RTF per core "
          f"{fl['noise']:,.0f} ({fl['no_noise']:,.0f} without the sensor noise); no pneumatic run of that loop "
          f"is faster (target 15,000)", flush=True)
    if not a.skip_tune:
        row("3. robust tuning, PI family, 16 x 20 x 16 x 6 s, 2 threads", lambda t: tune(t, ["pi"]), "s",
            "<= 30 s", lambda v: v <= 30)
        if not a.skip_families:
            row("   every family of physics-tuned, 2 threads", lambda t: tune(t, list(physics.FAMILIES)), "s",
                "<= 180 s", lambda v: v <= 180, both=False)
    if a.sweep_runs > 0:
        row(f"4. physics sweep, 10,000 runs, 2 processes (from {a.sweep_runs:,})",
            lambda t: sweep(t, a.sweep_runs), "s", "<= 10 s", lambda v: v <= 10)
    for tol, sp in SPLIT.items():
        print(f"   sweep, rk_tol {tol:g}: CPU per run {sp['workers_ms']:.3f} ms in the workers (of which the C batch "
              f"{sp['kernel_ms']:.3f} ms), {sp['main_ms']:.3f} ms in the main process; 10,000 runs on 2 free cores "
              f"need at least {10_000 * (sp['workers_ms'] + sp['main_ms']) / 2e3:.1f} s (target <= 10 s)")
    load1 = os.getloadavg()[0]
    print(f"load average {load1:.1f} at the end")
    print()
    print(f"Markdown (rows 1-2: real-time factor, CPU time of the process; rows 3-4: wall / CPU; load average "
          f"{load0:.1f} at the start, {load1:.1f} at the end; {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} cores):")
    print()
    print("| case | fixed RK4 (`rk_tol` 0) | `rk_tol` 1e-6 (default) | target | |")
    print("|---|---:|---:|---:|---|")
    for r in rows:
        c_old, c_new = r["cpu_s"]
        print(f"| {r['case'].strip()} | {fmt(r['rk4'], c_old, r['unit'])} | **{fmt(r['rk_tol_1e-6'], c_new, r['unit'])}** "
              f"| {r['target'].replace('>=', '≥').replace('<=', '≤')} | {'**met**' if r['met'] else '**missed**'} |")
    if a.json:
        Path(a.json).parent.mkdir(parents=True, exist_ok=True)
        for r in rows:
            if r["case"].startswith("4."):
                r["cpu_split"] = {str(k): v for k, v in SPLIT.items()}
        with open(a.json, "w") as fh:
            json.dump({"rows": rows, "floor_rtf_per_core": fl}, fh, indent=2)


if __name__ == "__main__":
    main()
