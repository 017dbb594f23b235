"""Benchmark: simulate_batch from the first call, its memory, its threads, against a Numba peer.

Workload (as bench_python.py): nonlinear AIA PI (kp 27, ki 3.5, k_n 0.02 /mm, e_max 50 mm,
reading "signal") on the paper's plant, 10 s at dt = 1 ms (10,001 samples), one Step per run
(finals 50 mm + 0.01 mm i).

Rows:

* runs 1,000 / 3,000 / 10,000 / 30,000 (and 1,000,000 unless --quick): wall time of the first
  call and of a repeat in a fresh process, peak RSS of that process;
* 3,000 runs on 1 and 2 threads (``workers=``), and the Numba peer under ``prange`` on 1 and 2
  threads (``numba.set_num_threads``), each the median of a few calls after a warm-up;
* one run from Python: aiactl ``simulate_batch`` (summary) and ``simulate`` (traces and summary)
  against the Numba loop asked for the same outputs, and the largest difference of the outputs.

The Numba peer is what a skilled user writes instead: the same closed loop (ZOH plant, the
controller's law, the summary's IAE/ISE/ITAE/ITSE, max |u|, overshoot, final error) hand-unrolled
in one ``@njit`` function.  Without numba (the ``bench`` extra) its rows say so and are skipped.

    python bench/bench_batch.py [--json FILE] [--quick]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import resource
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from _timing import median_time

T_END, DT, KP, KI, KN, EMAX = 10.0, 1e-3, 27.0, 3.5, 0.02, 50.0
ROOT = Path(__file__).resolve().parent


def workload(n: int) -> tuple[Any, Any, list[Any]]:
    from aiactl import NonlinearAIA, Step, ipa_paper
    return (ipa_paper(), NonlinearAIA(kp=KP, ki=KI, k_n=KN, e_max=EMAX, reading="signal"),
            [Step(final=50.0 + 0.01 * i) for i in range(n)])


def child(n: int, repeat: int) -> None:
    """In a fresh process: the first call, then `repeat` more; peak RSS."""
    t0 = time.perf_counter()
    from aiactl import simulate_batch
    t_import = time.perf_counter() - t0
    plant, cfg, refs = workload(n)
    times = []
    for _ in range(1 + repeat):
        t0 = time.perf_counter()
        res = simulate_batch(plant, cfg, refs, T_END, DT)
        times.append(time.perf_counter() - t0)
    assert int(np.sum(res.summary["diverged_at"] >= 0)) == 0
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    print(json.dumps({"runs": n, "import_s": t_import, "first_s": times[0],
                      "steady_s": float(np.median(times[1:])) if repeat else None, "rss_bytes": rss}))


def fresh(n: int, repeat: int) -> dict[str, Any]:
    out = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--child", str(n), "--repeat", str(repeat)],
                         capture_output=True, text=True, check=True, cwd=ROOT)
    return json.loads(out.stdout.strip().splitlines()[-1])


# ------------------------------------------------------------------ the Numba peer
def numba_peer() -> Any:
    """The closed loop in Numba, or None without numba."""
    try:
        import numba
    except ImportError:
        return None
    from numba import njit, prange

    @njit(cache=False, fastmath=False)
    def loop(Ad, Bd, C, D, r_fin, k_n, n, dt, trace_y, trace_u, trace_kp, trace_ki, want_trace):
        # one run: plant x <- Ad x + Bd u, y = C x + D u_prev; PI with the nonlinear AIA adaptation
        m = Bd.shape[0]
        x = np.zeros(m)
        xn = np.zeros(m)
        u_prev = 0.0
        kp = KP
        ki = KI
        integ = 0.0
        iae = ise = itae = itse = 0.0
        pabs = psq = 0.0
        maxu = 0.0
        os_ = 0.0
        y = 0.0
        for k in range(n):
            t = k * dt
            y = D * u_prev
            for i in range(m):
                y += C[i] * x[i]
            e = r_fin - y
            integ_n = integ + dt * e
            u = kp * e + ki * integ_n
            ae = abs(e)
            eb = e if ae <= EMAX else (EMAX if e > 0 else -EMAX)
            g = math.cosh(k_n * eb) * e
            kp_n = kp + dt * (g * e)
            ki_n = ki + dt * (g * integ_n)
            if want_trace:
                trace_y[k] = y
                trace_u[k] = u
                trace_kp[k] = kp_n
                trace_ki[k] = ki_n
            # summary (trapezoidal rule, t from 0)
            if k > 0:
                iae += 0.5 * dt * (pabs + ae)
                ise += 0.5 * dt * (psq + e * e)
                itae += 0.5 * dt * ((t - dt) * pabs + t * ae)
                itse += 0.5 * dt * ((t - dt) * psq + t * e * e)
            pabs = ae
            psq = e * e
            if abs(u) > maxu:
                maxu = abs(u)
            if y - r_fin > os_:
                os_ = y - r_fin
            for i in range(m):
                a = Bd[i] * u
                for j in range(m):
                    a += Ad[i, j] * x[j]
                xn[i] = a
            for i in range(m):
                x[i] = xn[i]
            u_prev = u
            kp = kp_n
            ki = ki_n
            integ = integ_n
        return iae, ise, itae, itse, maxu, 100.0 * os_ / r_fin, abs(r_fin - y)

    @njit(parallel=True)
    def batch(Ad, Bd, C, D, r_fin, k_n, n, dt, out):
        empty = np.zeros(0)
        for i in prange(r_fin.size):
            s = loop(Ad, Bd, C, D, r_fin[i], k_n, n, dt, empty, empty, empty, empty, False)
            for j in range(7):
                out[i, j] = s[j]

    return numba, loop, batch


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json", default=None)
    ap.add_argument("--quick", action="store_true", help="fewer repeats, no 10^6-run row")
    ap.add_argument("--child", type=int, default=None, help=argparse.SUPPRESS)
    ap.add_argument("--repeat", type=int, default=2, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child is not None:
        child(args.child, args.repeat)
        return 0

    from aiactl import simulate, simulate_batch
    rep = 3 if args.quick else 5
    load = os.getloadavg()
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            cpu = next(line.split(":", 1)[1].strip() for line in fh if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    print(f"CPU: {cpu}, {os.cpu_count()} cores; load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} "
          "(a busy machine gives slower absolute figures: compare the ratios of one run)")
    print(f"workload: nonlinear AIA PI + paper plant, {T_END:g} s at dt = {DT:g} s, one Step per run")
    rows: dict[str, Any] = {"cpu": cpu, "cores": os.cpu_count(), "load_before": load}

    # 1. first call in a fresh process, memory
    sizes = [1000, 3000, 10_000, 30_000] + ([] if args.quick else [1_000_000])
    print(f"\n{'runs':>10} {'first call':>11} {'repeat':>9} {'ratio':>6} {'peak RSS':>9}")
    table = []
    for n in sizes:
        r = fresh(n, 0 if n >= 1_000_000 else 2)
        table.append(r)
        steady = r["steady_s"]
        ratio = f"{r['first_s'] / steady:6.2f}" if steady else "     -"
        st = f"{steady:8.3f}s" if steady else "        -"
        print(f"{n:>10,} {r['first_s']:10.3f}s {st} {ratio} {r['rss_bytes'] / 2**20:7.0f} MB", flush=True)
    rows["fresh"] = table

    # 2. 3,000 runs on 1 and 2 threads, and the Numba peer
    plant, cfg, refs = workload(3000)
    simulate_batch(plant, cfg, refs[:64], T_END, DT)  # warm
    t1 = median_time(lambda: simulate_batch(plant, cfg, refs, T_END, DT, workers=1), rep)
    t2 = median_time(lambda: simulate_batch(plant, cfg, refs, T_END, DT, workers=2), rep)
    Ad, Bd, C, D = plant.discretize(DT)
    Ad, Bd, C = np.ascontiguousarray(Ad), np.ascontiguousarray(Bd), np.ascontiguousarray(C)
    n_steps = int(round(T_END / DT)) + 1
    finals = np.array([r.final for r in refs])
    peer = numba_peer()
    rows["threads"] = {"aiactl_1": t1, "aiactl_2": t2}
    print(f"\n3,000 runs: aiactl 1 thread {t1:.3f} s, 2 threads {t2:.3f} s: {t1 / t2:.2f}x (target >= 1.8x)")
    if peer is None:
        print("Numba peer: numba is not installed (pip install '.[bench]'): its rows are skipped")
    else:
        numba, loop, batch = peer
        out = np.empty((finals.size, 7))
        batch(Ad, Bd, C, float(D), finals, KN, n_steps, DT, out)  # compile
        nt = {}
        for th in (1, 2):
            numba.set_num_threads(min(th, numba.config.NUMBA_NUM_THREADS))
            nt[th] = median_time(lambda: batch(Ad, Bd, C, float(D), finals, KN, n_steps, DT, out), rep)
        rows["threads"].update({"numba_1": nt[1], "numba_2": nt[2]})
        print(f"3,000 runs: Numba prange 1 thread {nt[1]:.3f} s, 2 threads {nt[2]:.3f} s; "
              f"aiactl on 2 threads is {nt[2] / t2:.2f}x faster than Numba on 2 (target >= 1.5x)")
        # 3. one run from Python, the same outputs
        res = simulate_batch(plant, cfg, 100.0, T_END, DT)
        s = loop(Ad, Bd, C, float(D), 100.0, KN, n_steps, DT, np.empty(0), np.empty(0), np.empty(0), np.empty(0),
                 False)
        ty, tu, tkp, tki = (np.empty(n_steps) for _ in range(4))
        t_nb = median_time(lambda: loop(Ad, Bd, C, float(D), 100.0, KN, n_steps, DT, ty, tu, tkp, tki, False), 21)
        t_nbt = median_time(lambda: loop(Ad, Bd, C, float(D), 100.0, KN, n_steps, DT, ty, tu, tkp, tki, True), 21)
        t_b1 = median_time(lambda: simulate_batch(plant, cfg, 100.0, T_END, DT), 21)
        t_s1 = median_time(lambda: simulate(plant, cfg, 100.0, T_END, DT), 21)
        resp = simulate(plant, cfg, 100.0, T_END, DT)
        dev = max(abs(res.summary[k][0] - v) / max(abs(v), 1e-300)
                  for k, v in zip(("iae", "ise", "itae", "itse", "max_abs_u"), s))
        tdev = max(float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))
                   for a, b in ((resp.y, ty), (resp.u, tu), (resp.kp, tkp), (resp.ki, tki)))
        rows["one_run"] = {"numba_summary": t_nb, "aiactl_batch_summary": t_b1, "numba_traces": t_nbt,
                           "aiactl_simulate": t_s1, "max_rel_dev_summary": dev, "max_rel_dev_traces": tdev}
        print(f"one run, summary:  aiactl simulate_batch {t_b1 * 1e3:.3f} ms, Numba {t_nb * 1e3:.3f} ms: "
              f"{t_b1 / t_nb:.2f}x (target <= 1.1x)")
        print(f"one run, traces:   aiactl simulate {t_s1 * 1e3:.3f} ms, Numba (y, u, kp, ki + summary) "
              f"{t_nbt * 1e3:.3f} ms: {t_s1 / t_nbt:.2f}x")
        print(f"same outputs: largest relative difference {dev:.1e} (summary), {tdev:.1e} (traces)")
    rows["load_after"] = os.getloadavg()
    print(f"load average after: {rows['load_after'][0]:.2f} {rows['load_after'][1]:.2f} {rows['load_after'][2]:.2f}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
