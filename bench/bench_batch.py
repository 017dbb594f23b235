"""Benchmark: simulate_batch from the first call, its memory, its threads, against a Numba peer.

Workload (as bench_python.py): nonlinear AIA PI (kp 27, ki 3.5, k_n 0.02 /mm, e_max 50 mm,
reading "signal") on the paper's plant, 10 s at dt = 1 ms (10,001 samples), one Step per run
(finals from 50 to 150 mm).

Rows:

* runs 1,000 / 3,000 / 10,000 / 30,000 (and 1,000,000 unless --quick): wall time of the first
  call and of a repeat in a fresh process, peak RSS of that process;
* 3,000 runs on 1 and 2 threads (``workers=``), and the Numba peer under ``prange`` on 1 and 2
  threads (``numba.set_num_threads``), each the median of a few calls after a warm-up;
* one run from Python: aiactl ``simulate_batch`` (summary) and ``simulate(outputs=["y", "u", "kp",
  "ki"], hunting=False)`` (those four traces and the summary) against the Numba loop asked for the
  same outputs, ``simulate`` with its defaults (nine traces, the hunting figures) beside them, and the
  largest difference of the outputs;
* the three PSO tunings of Table 3 (``bench_tune.py``'s workload, 9,090 runs): side by side
  (``aiactl.paper.table3.tune_table3``, what ``aiactl reproduce`` runs) and one after the other;

then the targets, each with its figure and whether it is met.  The output is Markdown (tables
ready to paste into docs/performance.md); ``--json`` writes the numbers.

The Numba peer is what a skilled user writes instead: the same closed loop (ZOH plant, the
controller's law, the summary's IAE/ISE/ITAE/ITSE, max |u|, overshoot, final error) hand-unrolled
in one ``@njit`` function.  Without numba (the ``bench`` extra) its rows say so and are skipped.

    python bench/bench_batch.py [--json FILE] [--quick] [--no-million]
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
            [Step(final=50.0 + 100.0 * i / n) for i in range(n)])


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
    rss = _peak_rss()
    print(json.dumps({"runs": n, "import_s": t_import, "first_s": times[0],
                      "diverged": int(np.sum(res.summary["diverged_at"] >= 0)),
                      "steady_s": float(np.median(times[1:])) if repeat else None, "rss_bytes": rss}))


def _peak_rss() -> int:
    """Peak resident set size of this process, bytes: VmHWM (getrusage's ru_maxrss keeps the parent's
    peak across fork and exec on Linux, so a child of a large parent would report the parent's)."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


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


def _cpu() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            cpu = next(line.split(":", 1)[1].strip() for line in fh if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return cpu


def _timed(fn: Any, repeat: int) -> tuple[float, float]:
    """(median wall s, median process CPU s) of `repeat` calls."""
    walls, cpus = [], []
    for _ in range(repeat):
        w0, c0 = time.perf_counter(), time.process_time()
        fn()
        walls.append(time.perf_counter() - w0)
        cpus.append(time.process_time() - c0)
    return float(np.median(walls)), float(np.median(cpus))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json", default=None)
    ap.add_argument("--quick", action="store_true", help="fewer repeats, no 10^6-run row, no Table 3")
    ap.add_argument("--no-million", action="store_true", help="leave out the 10^6-run row (about 2 min idle)")
    ap.add_argument("--child", type=int, default=None, help=argparse.SUPPRESS)
    ap.add_argument("--repeat", type=int, default=2, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child is not None:
        child(args.child, args.repeat)
        return 0

    from aiactl import simulate, simulate_batch
    rep = 3 if args.quick else 5
    load = os.getloadavg()
    cpu = _cpu()
    print(f"CPU: {cpu}, {os.cpu_count()} cores; load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} "
          "(a busy machine gives slower absolute figures: compare the ratios of one run)")
    print(f"workload: nonlinear AIA PI + paper plant, {T_END:g} s at dt = {DT:g} s, one Step per run\n")
    rows: dict[str, Any] = {"cpu": cpu, "cores": os.cpu_count(), "load_before": load}
    targets: list[tuple[str, str, str, str, str, bool | None]] = []  # what, aiactl, peer, figure, target, met
    peer = numba_peer()
    plant, cfg, refs_all = workload(30_000)
    Ad, Bd, C, D = plant.discretize(DT)
    Ad, Bd, C = np.ascontiguousarray(Ad), np.ascontiguousarray(Bd), np.ascontiguousarray(C)
    n_steps = int(round(T_END / DT)) + 1
    if peer is not None:
        numba, loop, batch = peer
        numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
        out = np.empty((2, 7))
        batch(Ad, Bd, C, float(D), np.array([50.0, 60.0]), KN, n_steps, DT, out)  # compile

    # 1. first call in a fresh process, memory; the Numba peer on the same runs (warm, prange)
    sizes = [1000, 3000, 10_000, 30_000] + ([] if args.quick or args.no_million else [1_000_000])
    print("| runs | first call (fresh process) | repeat | first / repeat | peak RSS | Numba prange, same runs |")
    print("|---:|---:|---:|---:|---:|---:|")
    table = []
    for n in sizes:
        r = fresh(n, 0 if n >= 1_000_000 else 2)
        nb = None
        if peer is not None and n <= 30_000:
            _, _, refs = workload(n)
            finals = np.array([x.final for x in refs])
            out = np.empty((n, 7))
            nb = _timed(lambda: batch(Ad, Bd, C, float(D), finals, KN, n_steps, DT, out), 1)[0]
        r["numba_s"] = nb
        table.append(r)
        steady = r["steady_s"]
        print(f"| {n:,} | {r['first_s']:.3f} s | " + (f"{steady:.3f} s | {r['first_s'] / steady:.2f} |" if steady
                                                     else "— | — |")
              + f" {r['rss_bytes'] / 2**20:.0f} MB | " + (f"{nb:.3f} s |" if nb is not None else "— |"), flush=True)
    rows["fresh"] = table
    first = table[0]
    targets.append(("first call / repeat, 1,000 runs, fresh process", f"{first['first_s']:.3f} s / "
                    f"{first['steady_s']:.3f} s", "—", f"{first['first_s'] / first['steady_s']:.2f}", "≤ 1.3",
                    first["first_s"] / first["steady_s"] <= 1.3))
    million = next((r for r in table if r["runs"] == 1_000_000), None)
    if million is not None:
        targets.append(("10⁶ runs without traces: peak RSS", f"{million['rss_bytes'] / 2**20:.0f} MB", "—",
                        f"{million['rss_bytes'] / 2**30:.2f} GiB", "≤ 1 GB", million["rss_bytes"] <= 1e9))

    # 2. 3,000 runs on 1 and 2 threads, and the Numba peer
    refs = refs_all[:3000]
    simulate_batch(plant, cfg, refs[:64], T_END, DT)  # warm
    t1, c1 = _timed(lambda: simulate_batch(plant, cfg, refs, T_END, DT, workers=1), rep)
    t2, c2 = _timed(lambda: simulate_batch(plant, cfg, refs, T_END, DT, workers=2), rep)
    # the part of the call outside the C kernel (Python under the GIL: structs, columns, results), the
    # same 3,000 runs of 2 samples: what cannot run in parallel, so the bound of 2 free cores
    _, c_py = _timed(lambda: simulate_batch(plant, cfg, refs, 2 * DT, DT, workers=1), rep)
    bound = c1 / (c_py + (c1 - c_py) / 2)
    rows["threads"] = {"aiactl_1": t1, "aiactl_2": t2, "aiactl_1_cpu": c1, "aiactl_2_cpu": c2,
                       "python_part_cpu": c_py, "bound_2_cores": bound}
    finals = np.array([r.final for r in refs])
    nt: dict[int, tuple[float, float]] = {}
    if peer is not None:
        out = np.empty((finals.size, 7))
        for th in (1, 2):
            numba.set_num_threads(min(th, numba.config.NUMBA_NUM_THREADS))
            nt[th] = _timed(lambda: batch(Ad, Bd, C, float(D), finals, KN, n_steps, DT, out), rep)
        rows["threads"].update({"numba_1": nt[1][0], "numba_2": nt[2][0], "numba_1_cpu": nt[1][1],
                                "numba_2_cpu": nt[2][1]})
    nb1 = f"{nt[1][0]:.3f} s (CPU {nt[1][1]:.3f} s)" if nt else "—"
    nb2 = f"{nt[2][0]:.3f} s (CPU {nt[2][1]:.3f} s)" if nt else "—"
    targets.append(("3,000 runs, 2 threads against 1 (wall)", f"{t1:.3f} s → {t2:.3f} s (CPU {c1:.3f} → {c2:.3f} s)",
                    f"{nt[1][0]:.3f} s → {nt[2][0]:.3f} s" if nt else "—", f"{t1 / t2:.2f}×", "≥ 1.8×",
                    t1 / t2 >= 1.8))
    targets.append(("3,000 runs: the serial part (outside C; CPU), and the speed-up it allows on 2 free cores",
                    f"{c_py * 1e3:.1f} ms of {c1:.3f} s ({100 * c_py / c1:.1f} %)", "—", f"≤ {bound:.2f}×", "≥ 1.8×",
                    bound >= 1.8))
    if nt:
        targets.append(("3,000 runs on 2 threads, against Numba prange on 2", f"{t2:.3f} s", nb2,
                        f"{nt[2][0] / t2:.2f}× faster", "≥ 1.5×", nt[2][0] / t2 >= 1.5))
        targets.append(("3,000 runs on 1 thread, against Numba on 1", f"{t1:.3f} s", nb1,
                        f"{nt[1][0] / t1:.2f}× faster", "—", None))

    # 3. one run from Python, the same outputs
    if peer is not None:
        res = simulate_batch(plant, cfg, 100.0, T_END, DT)
        s = loop(Ad, Bd, C, float(D), 100.0, KN, n_steps, DT, np.empty(0), np.empty(0), np.empty(0), np.empty(0),
                 False)
        ty, tu, tkp, tki = (np.empty(n_steps) for _ in range(4))
        same = {"outputs": ("y", "u", "kp", "ki"), "hunting": False}  # what the Numba peer computes
        simulate(plant, cfg, 100.0, T_END, DT, **same)
        simulate(plant, cfg, 100.0, T_END, DT)
        # interleaved rounds, the median of each: both see the same load
        nb_s, ai_s, nb_t, ai_t, ai_all = [], [], [], [], []
        for _ in range(7):
            nb_s.append(median_time(lambda: loop(Ad, Bd, C, float(D), 100.0, KN, n_steps, DT, ty, tu, tkp, tki,
                                                 False), 7))
            ai_s.append(median_time(lambda: simulate_batch(plant, cfg, 100.0, T_END, DT), 7))
            nb_t.append(median_time(lambda: loop(Ad, Bd, C, float(D), 100.0, KN, n_steps, DT, ty, tu, tkp, tki,
                                                 True), 7))
            ai_t.append(median_time(lambda: simulate(plant, cfg, 100.0, T_END, DT, **same), 7))
            ai_all.append(median_time(lambda: simulate(plant, cfg, 100.0, T_END, DT), 7))
        t_nb, t_b1, t_nbt, t_s1, t_all = (float(np.median(x)) for x in (nb_s, ai_s, nb_t, ai_t, ai_all))
        # the same on this thread's CPU clock (a loaded machine's pre-emptions left out), interleaved too
        ck = time.thread_time
        cpu: list[list[float]] = [[], [], [], []]
        for _ in range(7):
            cpu[0].append(median_time(lambda: loop(Ad, Bd, C, float(D), 100.0, KN, n_steps, DT, ty, tu, tkp, tki,
                                                   False), 7, ck))
            cpu[1].append(median_time(lambda: simulate_batch(plant, cfg, 100.0, T_END, DT), 7, ck))
            cpu[2].append(median_time(lambda: loop(Ad, Bd, C, float(D), 100.0, KN, n_steps, DT, ty, tu, tkp, tki,
                                                   True), 7, ck))
            cpu[3].append(median_time(lambda: simulate(plant, cfg, 100.0, T_END, DT, **same), 7, ck))
        c_nb, c_b1, c_nbt, c_s1 = (float(np.median(x)) for x in cpu)
        resp = simulate(plant, cfg, 100.0, T_END, DT, **same)
        dev = max(abs(res.summary[k][0] - v) / max(abs(v), 1e-300)
                  for k, v in zip(("iae", "ise", "itae", "itse", "max_abs_u"), s))
        tdev = max(float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))
                   for a, b in ((resp.y, ty), (resp.u, tu), (resp.kp, tkp), (resp.ki, tki)))
        rows["one_run"] = {"numba_summary": t_nb, "aiactl_batch_summary": t_b1, "numba_traces": t_nbt,
                           "aiactl_simulate": t_s1, "aiactl_simulate_defaults": t_all,
                           "max_rel_dev_summary": dev, "max_rel_dev_traces": tdev,
                           "cpu": {"numba_summary": c_nb, "aiactl_batch_summary": c_b1, "numba_traces": c_nbt,
                                   "aiactl_simulate": c_s1}}
        targets.append(("one run, summary (`simulate_batch`; Numba: the same figures)", f"{t_b1 * 1e3:.3f} ms",
                        f"{t_nb * 1e3:.3f} ms", f"{t_b1 / t_nb:.2f}×", "≤ 1.1×", t_b1 / t_nb <= 1.1))
        targets.append(("one run, traces y, u, kp, ki (`simulate(outputs=[y, u, kp, ki], hunting=False)`; "
                        "Numba: the same)", f"{t_s1 * 1e3:.3f} ms", f"{t_nbt * 1e3:.3f} ms", f"{t_s1 / t_nbt:.2f}×",
                        "≤ 1.1×", t_s1 / t_nbt <= 1.1))
        targets.append(("one run, `simulate` defaults (nine traces, hunting figures; Numba: four traces)",
                        f"{t_all * 1e3:.3f} ms", f"{t_nbt * 1e3:.3f} ms", f"{t_all / t_nbt:.2f}×", "—", None))
        targets.append(("one run, summary, CPU time (`time.thread_time`)", f"{c_b1 * 1e3:.3f} ms",
                        f"{c_nb * 1e3:.3f} ms", f"{c_b1 / c_nb:.2f}×", "≤ 1.1×", c_b1 / c_nb <= 1.1))
        targets.append(("one run, traces, CPU time", f"{c_s1 * 1e3:.3f} ms", f"{c_nbt * 1e3:.3f} ms",
                        f"{c_s1 / c_nbt:.2f}×", "≤ 1.1×", c_s1 / c_nbt <= 1.1))
    else:
        print("\nNumba peer: numba is not installed (pip install '.[bench]'): its rows are skipped")

    # 4. Table 3: the three PSO tunings
    if not args.quick:
        from bench_tune import bench_side_by_side, bench_tunings
        tun = bench_tunings(30, 100, 1)
        seq = sum(v["wall_s"] for v in tun.values())
        side = bench_side_by_side(30, 100, 1)
        rows["table3"] = {"one_by_one": tun, "one_by_one_s": seq, "side_by_side": side}
        targets.append(("Table 3's three PSO tunings (30 × 100 each, 9,090 runs), side by side (`tune_table3`)",
                        f"{side['wall_s']:.3f} s (CPU {side['cpu_s']:.3f} s; one by one {seq:.3f} s)", "—",
                        f"{side['wall_s']:.3f} s", "≤ 0.5 s", side["wall_s"] <= 0.5))

    print("\n| case | aiactl | Numba peer | figure | target | met |")
    print("|---|---:|---:|---:|---:|:---:|")
    for what, ai, nb, fig, tgt, met in targets:
        print(f"| {what} | {ai} | {nb} | {fig} | {tgt} | {'—' if met is None else 'yes' if met else '**no**'} |")
    if peer is not None:
        print(f"\nsame outputs as the Numba peer: largest relative difference {dev:.1e} (summary), "
              f"{tdev:.1e} (traces)")
    rows["targets"] = [dict(zip(("case", "aiactl", "numba", "figure", "target", "met"), t)) for t in targets]
    rows["load_after"] = os.getloadavg()
    print(f"load average before {load[0]:.2f}, after {rows['load_after'][0]:.2f} {rows['load_after'][1]:.2f} "
          f"{rows['load_after'][2]:.2f}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
