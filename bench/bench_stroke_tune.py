"""One family's robust tuning at the budget of the design map: 16 particles x 20 iterations x 16
scenarios x 6 s, 2 threads, rk_tol 1e-6, the positioning figures from the C summary (no traces):

1. the PI family of `physics-tuned` (aiactl.tune.physics.TUNING_SPREAD, the plant with rk_tol 1e-6);
2. the whole-stroke PID of one design-map cell (aiactl.tune.designmap: PWM 10 ms, delay 2 ms,
   F_s/F_c 1.6, MAP_TUNING_SPREAD: small steps, near-cap targets, load steps).

Target: <= 30 s wall on the 2 cores.  Wall time and the CPU time of the process (both threads) are
printed with the load average before and after: on a busy machine the wall time is not the
machine's, the CPU time is the fairer figure (a free 2-core machine gives about CPU / 2).

    python bench/bench_stroke_tune.py [--json FILE] [--workers N]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import time
from pathlib import Path

from aiactl.pneumatic import PneumaticPlant, pneumatic_plant
from aiactl.tune import designmap, physics
from aiactl.tune.robust import robust_tune

TOL = 1e-6


def timed(fn):  # type: ignore[no-untyped-def]
    c0, w0, l0 = time.process_time(), time.perf_counter(), os.getloadavg()[0]
    fn()
    return time.perf_counter() - w0, time.process_time() - c0, l0, os.getloadavg()[0]


def pi_family(workers: int) -> None:
    base = pneumatic_plant()
    plant = PneumaticPlant(dataclasses.replace(base.params, rk_tol=TOL))
    physics.tune_all(["pi"], plant=plant, workers=workers)


def map_cell(workers: int) -> None:
    cell = designmap.Cell(10.0, 2.0, 1.6)
    plant = designmap.cell_plant(cell)
    start, space = physics.STROKE_FAMILIES[designmap.FAMILY]
    sc = designmap.MAP_TUNING_SPREAD.draw(plant)
    robust_tune(start, space, sc, physics.STROKE_OBJECTIVE, t_end=designmap.TUNE_T_END, dt=physics.DT,
                options=designmap.BUDGET, seed=designmap.PSO_SEED, workers=workers)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--json", default=None)
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    print(f"CPU: {platform.processor() or platform.machine()}, {os.cpu_count()} cores; {a.workers} threads; "
          "wall / CPU time; load average before -> after")
    rows = []
    for name, fn in (("1. PI family of physics-tuned, 16 x 20 x 16 x 6 s", pi_family),
                     ("2. whole-stroke PID, one design-map cell, 16 x 20 x 16 x 6 s", map_cell)):
        wall, cpu, l0, l1 = timed(lambda fn=fn: fn(a.workers))
        ok = wall <= 30.0
        rows.append({"case": name, "wall_s": wall, "cpu_s": cpu, "load_before": l0, "load_after": l1,
                     "target": "<= 30 s wall", "met": ok, "workers": a.workers})
        print(f"{name:64s} {wall:6.1f} s / {cpu:5.1f} s CPU   load {l0:4.1f} -> {l1:4.1f}   target <= 30 s: "
              f"{'met' if ok else 'MISSED'}", flush=True)
    if a.json:
        Path(a.json).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json).write_text(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
