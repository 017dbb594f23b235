"""Python-level benchmark (issue 3): aiactl simulate / simulate_batch against the same loop
written with python-control and as a plain Python per-sample loop.

Workload: nonlinear AIA PI (k_n = 0.02 /mm, e_max = 50 mm, reading "signal", which is stable at
1 ms) on the paper's plant, 100 mm step, 10 s at dt = 1 ms (10,001 samples).  Prints a table
(time per run and ratio to aiactl simulate) and writes JSON.

    python bench/bench_python.py [--json FILE] [--quick]
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from aiactl import NonlinearAIA, ipa_paper, simulate, simulate_batch

from _timing import median_time

G = ipa_paper()
CFG = NonlinearAIA(kp=27.0, ki=3.5, k_n=0.02, e_max=50.0, reading="signal")
DT, T_END, R = 1e-3, 10.0, 100.0


class PlainAIA:
    """A simple-pid-style class: the same law, one Python call per sample."""

    def __init__(self, kp, ki, k_n, e_max, dt):
        self.kp, self.ki, self.k_n, self.e_max, self.dt = kp, ki, k_n, e_max, dt
        self.integral = 0.0

    def __call__(self, r, y):
        e = r - y
        self.integral += self.dt * e
        u = self.kp * e + self.ki * self.integral
        eb = max(-self.e_max, min(self.e_max, e))
        g = math.cosh(self.k_n * eb) * e
        self.kp += self.dt * g * e
        self.ki += self.dt * g * self.integral
        return u


def plain_python_run() -> float:
    Ad, Bd, C, D = G.discretize(DT)
    A = Ad.tolist(); B = Bd.tolist(); Cl = C.tolist()
    n = len(B)
    x = [0.0] * n
    ctl = PlainAIA(27.0, 3.5, 0.02, 50.0, DT)
    y = 0.0
    for _ in range(int(round(T_END / DT)) + 1):
        y = sum(Cl[i] * x[i] for i in range(n))
        u = ctl(R, y)
        x = [sum(A[i][j] * x[j] for j in range(n)) + B[i] * u for i in range(n)]
    return y


def python_control_run(t_end: float) -> float:
    import control as ct
    plant = ct.tf2ss(ct.tf(list(G.num), list(G.den)), inputs="u", outputs="y", name="plant")

    def upd(t, x, u, params):
        e = u[0]
        xi, kp, ki = x
        eb = max(-50.0, min(50.0, e))
        g = math.cosh(0.02 * eb) * e
        return [e, g * e, g * xi]

    def out(t, x, u, params):
        return [x[1] * u[0] + x[2] * x[0]]

    ctrl = ct.nlsys(upd, out, inputs="e", outputs="u", states=3, name="aia")
    err = ct.summing_junction(inputs=["r", "-y"], output="e", name="sum")
    loop = ct.interconnect([plant, ctrl, err], inputs="r", outputs="y")
    t = np.arange(0.0, t_end + DT / 2, DT)
    x0 = np.concatenate([np.zeros(3), [0.0, 27.0, 3.5]])
    resp = ct.input_output_response(loop, t, np.full_like(t, R), X0=x0)
    return float(resp.outputs[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json", default=None)
    ap.add_argument("--quick", action="store_true", help="fewer repeats, python-control on 1 s only")
    args = ap.parse_args()
    rep = 3 if args.quick else 15
    simulate(G, CFG, R, T_END, DT)  # warm up (load, caches)
    t_sim = median_time(lambda: simulate(G, CFG, R, T_END, DT), rep)
    cfgs = [CFG.replace(k_n=0.02 + 1e-6 * i) for i in range(3000)]
    t_batch = median_time(lambda: simulate_batch(G, cfgs, R, T_END, DT), 1 if args.quick else 3)
    t_plain = median_time(plain_python_run, 1 if args.quick else 3)
    pc_horizon = 1.0 if args.quick else 10.0
    t0 = time.perf_counter()
    python_control_run(pc_horizon)
    t_pc = (time.perf_counter() - t0) * (T_END / pc_horizon)
    rows = [
        ("aiactl simulate (one run)", t_sim, 0.5e-3),
        ("aiactl simulate_batch, per run of 3,000", t_batch / 3000, None),
        ("aiactl simulate_batch, 3,000 runs total", t_batch, 0.3),
        ("plain Python loop (one run)", t_plain, None),
        ("python-control input_output_response (one run)" + (" [1 s, scaled]" if args.quick else ""), t_pc, None),
    ]
    print(f"workload: nonlinear AIA PI + paper plant, {T_END:g} s at dt = {DT:g} s ({int(T_END / DT) + 1} samples)")
    print(f"{'case':52s} {'time':>12s} {'ratio to simulate':>18s} {'target':>10s}")
    for name, t, target in rows:
        tgt = f"<= {target * 1e3:g} ms" if target else ""
        print(f"{name:52s} {t * 1e3:10.3f} ms {t / t_sim:18.1f} {tgt:>10s}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"rows": [{"case": n, "seconds": t, "ratio": t / t_sim, "target_s": tg} for n, t, tg in rows]},
                      fh, indent=2)


if __name__ == "__main__":
    main()
