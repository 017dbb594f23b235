"""Pneumatic physics plant speed (issue 6): 10 s of closed loop with control every 1 ms and
RK4 plant steps of 0.1 ms, one run and a batch of 30 (target <= 5 ms and <= 100 ms).

    python bench/bench_pneumatic.py [--json FILE]
"""

from __future__ import annotations

import argparse
import json

from aiactl import PI, NonlinearAIA, Sensor, simulate, simulate_batch
from aiactl.pneumatic import pneumatic_plant

from _timing import median_time


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    P = pneumatic_plant()
    s = Sensor(quantum=0.01)
    cfg = NonlinearAIA(kp=2.0, ki=0.5, k_n=0.02, e_max=50.0, u_min=-100, u_max=100, kp_max=50, ki_max=10)
    pi = PI(kp=2.0, ki=0.5, u_min=-100, u_max=100)
    simulate(P, pi, 100.0, 10.0, 1e-3, sensor=s)
    rows = [
        ("one run, PI (10 s, 1 ms control, 0.1 ms RK4)", median_time(lambda: simulate(P, pi, 100.0, 10.0, 1e-3, sensor=s), 7), 5e-3),
        ("one run, bounded nonlinear AIA PI", median_time(lambda: simulate(P, cfg, 100.0, 10.0, 1e-3, sensor=s), 7), 5e-3),
        ("batch of 30 runs (PI, different gains)",
         median_time(lambda: simulate_batch(P, [pi.replace(kp=1.0 + 0.1 * i) for i in range(30)], 100.0, 10.0, 1e-3, sensor=s), 3), 0.1),
    ]
    print(f"{'case':50s} {'time':>10s} {'real-time factor':>17s} {'target':>10s}")
    for name, t, tgt in rows:
        n = 30 if "batch" in name else 1
        print(f"{name:50s} {t * 1e3:8.2f} ms {10.0 * n / t:17.0f} {'<= %g ms' % (tgt * 1e3):>10s}")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump([{"case": n, "seconds": t, "target_s": g} for n, t, g in rows], fh, indent=2)


if __name__ == "__main__":
    main()
