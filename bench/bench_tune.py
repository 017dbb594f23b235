"""Benchmark: the three Table 3 PSO tunings (paper setting) through the batched C core.

Each tuning is 30 particles x 100 iterations (3,030 configurations), every
configuration a 10 s closed-loop run at dt = 1 ms (10,001 steps), i.e.
9,090 runs and about 9.1e7 run-steps for the three.  For scale the same
number of evaluations is estimated for

* a plain Python loop: a simple-pid-style PI class and the plant as a
  discrete (ZOH) state-space model, stepped in pure Python (timed on a few
  runs and extrapolated), and
* python-control's ``input_output_response`` on the sampled closed loop
  (a discrete NonlinearIOSystem PI in feedback with the sampled plant;
  timed on 1 run and extrapolated).

Usage::

    python bench/bench_tune.py [--json FILE] [--repeat N] [--quick]

Prints a table; ``--json`` writes the numbers.
"""

from __future__ import annotations

import argparse
import heapq
import json
import os
import platform
import sys
import time
from typing import Any

import numpy as np

from aiactl import ipa_paper, simulate_batch
from aiactl.tune import Objective, PSOOptions, SearchSpace, tune
from aiactl.paper.table3 import TABLE3_BOUNDS, setting_setup, table3

T_END, DT = 10.0, 1e-3


def _refill_lane_steps(steps: Any, lanes: int = 16, rblk: int = 128) -> int:
    """Lane-steps of a batch whose runs (in order, `steps` samples each) are taken by the first free
    lane of one block, a lane freed at the next `rblk`-sample boundary after its run stops."""
    free = [0] * lanes
    end = 0
    for s in steps:
        t0 = heapq.heappop(free)
        t1 = t0 + int(s)
        heapq.heappush(free, -(-t1 // rblk) * rblk)
        end = max(end, t1)
    return lanes * end


def abandonment_bound(n_particles: int, n_iterations: int) -> dict[str, Any]:
    """What an exact early abandonment of the PSO's runs could save, measured on the tunings' own swarms.

    ITAE sums non-negative terms, so a run whose running ITAE exceeds its particle's personal best
    can never become the new personal best: stopping it there changes no comparison of the swarm.
    For every evaluation after the first swarm: the sample where the running ITAE (trapezoidal, as
    the C summary) first exceeds the personal best, or where the run diverged.  Returned per
    tuning: the fraction of runs that could stop, of run-steps left when every run stops alone,
    and of lane-steps left in the kernel's 16-lane blocks (a block steps until its last lane stops).
    Then the schedules a kernel could take, as fractions of today's lane-steps (16-lane blocks of
    the swarm in order, each stepped until its last run stops, diverged or not): the lanes of a
    swarm's batch refilled with its next run once theirs has stopped (at the next 128-sample
    boundary, the kernel's reference block), without and with the abandonment.
    """
    from aiactl.tune import tuning as tuning_mod
    plant = ipa_paper()
    bases = setting_setup("paper")["bases"]
    n = int(round(T_END / DT)) + 1
    t = np.arange(n) * DT
    out: dict[str, Any] = {}
    for label in TABLE3_BOUNDS:
        swarms: list[list[Any]] = []
        orig = tuning_mod._SwarmCost.__call__

        def spy(self: Any, X: Any, _orig: Any = orig) -> Any:
            swarms.append([self.space.apply(self.base, x) for x in X])
            return _orig(self, X)

        tuning_mod._SwarmCost.__call__ = spy  # type: ignore[method-assign]
        try:
            res = tune(plant, bases[label], SearchSpace.from_strings(TABLE3_BOUNDS[label]), Objective("itae"),
                       reference=100.0, t_end=T_END, dt=DT,
                       options=PSOOptions(n_particles=n_particles, n_iterations=n_iterations), seed=1)
        finally:
            tuning_mod._SwarmCost.__call__ = orig  # type: ignore[method-assign]
        costs = res.pso.history.costs
        pbest = np.minimum.accumulate(costs, axis=0)
        stops = abandoned = 0
        lanes = blocks_full = refilled = refilled_ab = sorted_prev = sorted_true = 0
        prev_stop = None
        for k in range(1, costs.shape[0]):
            r = simulate_batch(plant, swarms[k], 100.0, T_END, DT, outputs=["y"])
            w = t * np.abs(100.0 - r.traces["y"])
            run = np.concatenate([np.zeros((w.shape[0], 1)), np.cumsum(0.5 * DT * (w[:, 1:] + w[:, :-1]), axis=1)],
                                 axis=1)
            div = r.summary["diverged_at"]
            stop = np.full(w.shape[0], n)
            for i in range(w.shape[0]):
                end = int(div[i]) if div[i] >= 0 else n
                over = np.flatnonzero(np.nan_to_num(run[i, :end], nan=np.inf) > pbest[k - 1, i])
                stop[i] = over[0] + 1 if over.size else end
                abandoned += bool(over.size)
            stops += int(stop.sum())
            ends = np.where(div >= 0, div + 1, n)  # the samples each run steps today
            refilled += _refill_lane_steps(ends)
            refilled_ab += _refill_lane_steps(np.minimum(stop, ends))
            # the runs sorted into blocks by the sample where their particle stopped the iteration
            # before (a predictor the PSO has), and by their own stop (an oracle)
            by_prev = stop[np.argsort(prev_stop, kind="stable")] if prev_stop is not None else stop
            by_true = np.sort(stop)
            prev_stop = stop
            for b in range(0, w.shape[0], 16):
                lanes += 16 * int(stop[b:b + 16].max())
                sorted_prev += 16 * int(by_prev[b:b + 16].max())
                sorted_true += 16 * int(by_true[b:b + 16].max())
                live = div[b:b + 16]
                blocks_full += 16 * (int(live.max()) + 1 if (live >= 0).all() else n)
        n_eval = (costs.shape[0] - 1) * costs.shape[1]
        out[label] = {"abandoned": abandoned / n_eval, "run_steps_left": stops / (n_eval * n),
                      "block_lane_steps_left": lanes / blocks_full, "refill_left": refilled / blocks_full,
                      "refill_abandon_left": refilled_ab / blocks_full, "sorted_prev_left": sorted_prev / blocks_full,
                      "sorted_oracle_left": sorted_true / blocks_full}
    return out


def bench_side_by_side(n_particles: int, n_iterations: int, repeat: int) -> dict[str, Any]:
    """The three tunings at once (``tune_table3``: one thread each, what ``aiactl reproduce`` runs):
    the best wall time of `repeat` rounds, its process CPU time, and the optima."""
    from aiactl.paper.table3 import QUICK, tune_table3
    setup = dict(setting_setup("paper"), tune_dt=DT, tune_t_end=T_END, plant=ipa_paper(), reference=100.0,
                 diverge_limit=None)  # the set-up of bench_tunings (tune's default limit)
    quick = (n_particles, n_iterations) == (QUICK["n_particles"], QUICK["n_iterations"])
    if not quick and (n_particles, n_iterations) != (30, 100):
        raise ValueError("tune_table3 runs 30 x 100 (or the quick swarms)")
    best: dict[str, Any] | None = None
    for _ in range(repeat):
        w0, c0 = time.perf_counter(), time.process_time()
        res = tune_table3(setup, quick=quick, seed=1)
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
        if best is None or wall < best["wall_s"]:
            best = {"wall_s": wall, "cpu_s": cpu, "best": {k: r.best_params for k, r in res.items()},
                    "best_cost": {k: r.best_cost for k, r in res.items()}}
    assert best is not None
    return best


def bench_tunings(n_particles: int, n_iterations: int, repeat: int) -> dict[str, Any]:
    """Time the three tunings; the best of `repeat` rounds per tuning."""
    plant = ipa_paper()
    bases = setting_setup("paper")["bases"]
    out: dict[str, Any] = {}
    for label in TABLE3_BOUNDS:
        base = bases[label]
        space = SearchSpace.from_strings(TABLE3_BOUNDS[label])
        best = None
        for _ in range(repeat):
            res = tune(plant, base, space, Objective("itae"), reference=100.0, t_end=T_END, dt=DT,
                       options=PSOOptions(n_particles=n_particles, n_iterations=n_iterations),
                       seed=1)
            if best is None or res.wall_time < best.wall_time:
                best = res
        assert best is not None
        n_steps = int(round(T_END / DT)) + 1
        out[label] = {
            "wall_s": best.wall_time, "sim_s": best.sim_time, "build_s": best.build_time,
            "n_runs": best.n_runs, "n_diverged": int(best.n_diverged.sum()),
            "run_steps_upper": best.n_runs * n_steps,
            "ns_per_run_step": best.sim_time / (best.n_runs * n_steps) * 1e9,
            "best": best.best_params, "best_cost": best.best_cost,
        }
    return out


class SimplePI:
    """A simple-pid-style PI: u = Kp e + Ki sum(e) dt (no limits)."""

    def __init__(self, kp: float, ki: float, dt: float) -> None:
        self.kp, self.ki, self.dt = kp, ki, dt
        self.integral = 0.0

    def __call__(self, r: float, y: float) -> float:
        e = r - y
        self.integral += e * self.dt
        return self.kp * e + self.ki * self.integral


def python_loop_run(kp: float, ki: float, n_steps: int, Ad: Any, Bd: Any, C: Any, D: float,
                    ref: float = 100.0) -> float:
    """One closed-loop run in pure Python lists; returns ITAE."""
    n = len(Bd)
    A = [list(map(float, row)) for row in Ad]
    B = [float(v) for v in Bd]
    Cl = [float(v) for v in C]
    x = [0.0] * n
    pid = SimplePI(kp, ki, DT)
    u = 0.0
    itae = 0.0
    for k in range(n_steps):
        y = sum(Cl[i] * x[i] for i in range(n)) + D * u
        u = pid(ref, y)
        itae += k * DT * abs(ref - y) * DT
        x = [sum(A[i][j] * x[j] for j in range(n)) + B[i] * u for i in range(n)]
    return itae


def bench_python_loop(n_runs_total: int, n_sample: int = 3) -> dict[str, Any]:
    plant = ipa_paper()
    Ad, Bd, C, D = plant.discretize(DT)
    n_steps = int(round(T_END / DT)) + 1
    t0 = time.perf_counter()
    for i in range(n_sample):
        itae = python_loop_run(27.0, 3.5, n_steps, Ad, Bd, C, D)
    per_run = (time.perf_counter() - t0) / n_sample
    # cross-check against the C core (the ITAE quadrature differs slightly)
    from aiactl import PI, simulate
    itae_c = float(simulate(plant, PI(kp=27.0, ki=3.5), 100.0, T_END, DT).summary["itae"])
    return {"per_run_s": per_run, "sampled_runs": n_sample, "estimate_s": per_run * n_runs_total,
            "ns_per_run_step": per_run / n_steps * 1e9, "itae_check": itae, "itae_c_core": itae_c}


def bench_python_control(n_runs_total: int, n_sample: int = 1) -> dict[str, Any] | None:
    try:
        import control as ct
    except ImportError:
        return None
    plant = ipa_paper()
    Pd = ct.sample_system(ct.tf(list(plant.num), list(plant.den)), DT, method="zoh")
    Pd = ct.ss(Pd)
    Pd = ct.LinearIOSystem(Pd, inputs="u", outputs="y", name="plant") if hasattr(
        ct, "LinearIOSystem") else ct.ss(Pd, inputs="u", outputs="y", name="plant")
    kp, ki = 27.0, 3.5

    def upd(t: float, x: Any, u: Any, params: Any) -> Any:
        return np.array([x[0] + (u[0] - u[1]) * DT])

    def out(t: float, x: Any, u: Any, params: Any) -> Any:
        e = u[0] - u[1]
        return np.array([kp * e + ki * (x[0] + e * DT)])

    pi = ct.nlsys(upd, out, inputs=["r", "y"], outputs="u", states=1, dt=DT, name="pi")
    loop = ct.interconnect([Pd, pi], inputs="r", outputs="y")
    n_steps = int(round(T_END / DT)) + 1
    T = np.arange(n_steps) * DT
    R = np.full(n_steps, 100.0)
    t0 = time.perf_counter()
    for _ in range(n_sample):
        resp = ct.input_output_response(loop, T, R)
    per_run = (time.perf_counter() - t0) / n_sample
    y_end = float(np.asarray(resp.outputs).ravel()[-1])
    return {"per_run_s": per_run, "sampled_runs": n_sample, "estimate_s": per_run * n_runs_total,
            "ns_per_run_step": per_run / n_steps * 1e9, "y_end_check": y_end,
            "version": ct.__version__}


def bench_build(n_particles: int, repeat: int = 200) -> dict[str, float]:
    """Cost of building one swarm's configuration list (list comprehension of replace)."""
    out = {}
    rng = np.random.default_rng(0)
    bases = setting_setup("paper")["bases"]
    for label in TABLE3_BOUNDS:
        base = bases[label]
        space = SearchSpace.from_strings(TABLE3_BOUNDS[label])
        X = space.from_unit(rng.random((n_particles, space.n_dims)))
        t0 = time.perf_counter()
        for _ in range(repeat):
            [space.apply(base, x) for x in X]
        out[label] = (time.perf_counter() - t0) / repeat
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--json", default=None, help="write the numbers to this JSON file")
    ap.add_argument("--repeat", type=int, default=2, help="rounds per tuning; the fastest is kept")
    ap.add_argument("--quick", action="store_true", help="10 particles x 10 iterations (smoke test)")
    ap.add_argument("--abandonment", action="store_true",
                    help="also measure what an exact early abandonment of the runs could save (re-runs the swarms)")
    args = ap.parse_args(argv)
    n_p, n_i = (10, 10) if args.quick else (30, 100)

    tunings = bench_tunings(n_p, n_i, args.repeat)
    side = bench_side_by_side(n_p, n_i, args.repeat)
    total = sum(v["wall_s"] for v in tunings.values())
    total_sim = sum(v["sim_s"] for v in tunings.values())
    total_build = sum(v["build_s"] for v in tunings.values())
    n_runs = sum(v["n_runs"] for v in tunings.values())
    t0 = time.perf_counter()
    table3("paper", quick=args.quick)
    t_table3 = time.perf_counter() - t0
    loop = bench_python_loop(n_runs)
    pc = bench_python_control(n_runs)
    build = bench_build(n_p)

    print(f"Table 3 tunings, paper setting: {n_p} particles x {n_i} iterations each, "
          f"{T_END:g} s at dt = {DT:g} s ({int(round(T_END / DT)) + 1} steps per run)")
    print(f"{'tuning':<10}{'wall s':>9}{'sim s':>9}{'build s':>10}{'runs':>7}{'diverged':>10}"
          f"{'ns/run-step':>13}  best")
    for label, v in tunings.items():
        best = ", ".join(f"{k} = {x:.4g}" for k, x in v["best"].items())
        print(f"{label:<10}{v['wall_s']:>9.3f}{v['sim_s']:>9.3f}{v['build_s']:>10.4f}"
              f"{v['n_runs']:>7}{v['n_diverged']:>10}{v['ns_per_run_step']:>13.1f}  {best}")
    print(f"{'total':<10}{total:>9.3f}{total_sim:>9.3f}{total_build:>10.4f}{n_runs:>7}   (one after the other)")
    same = all(side["best"][k] == v["best"] for k, v in tunings.items())
    print(f"{'side by side':<10}{side['wall_s']:>9.3f}   (tune_table3: one thread each; CPU {side['cpu_s']:.3f} s; "
          f"target <= 0.5 s: {'met' if side['wall_s'] <= 0.5 else 'missed'}; the same optima: {same})")
    print(f"table3('paper') end to end (3 tunings + re-evaluation at dt = 1e-4 s over 15 s): "
          f"{t_table3:.3f} s")
    print("building one swarm's configuration list (30 x dataclasses.replace): "
          + ", ".join(f"{k} {v * 1e6:.0f} us" for k, v in build.items()))
    print()
    print(f"same {n_runs} evaluations, estimated:")
    print(f"{'method':<44}{'per run s':>11}{'total s':>11}{'ns/run-step':>13}{'vs C batch':>12}")
    print(f"{'aiactl tune (C batch, measured)':<44}{total / n_runs:>11.2e}{total:>11.2f}"
          f"{total_sim / (n_runs * (int(round(T_END / DT)) + 1)) * 1e9:>13.1f}{1:>11.0f}x")
    print(f"{'pure Python loop (PI class + SS plant)':<44}{loop['per_run_s']:>11.3f}"
          f"{loop['estimate_s']:>11.0f}{loop['ns_per_run_step']:>13.0f}"
          f"{loop['estimate_s'] / total:>11.0f}x")
    print(f"  (check, PI 27/3.5: ITAE {loop['itae_check']:.5g} in Python, "
          f"{loop['itae_c_core']:.5g} in the C core)")
    if pc is not None:
        print(f"{'python-control input_output_response':<44}{pc['per_run_s']:>11.3f}"
              f"{pc['estimate_s']:>11.0f}{pc['ns_per_run_step']:>13.0f}"
              f"{pc['estimate_s'] / total:>11.0f}x")
        print(f"  (timed on {pc['sampled_runs']} run; y(t_end) = {pc['y_end_check']:.5g}, "
              f"python-control {pc['version']})")
    aband = abandonment_bound(n_p, n_i) if args.abandonment else None
    if aband is not None:
        print("\nexact early abandonment (a run stops once its running ITAE exceeds its particle's personal best):")
        print(f"{'tuning':<10}{'runs that stop':>16}{'run-steps left':>16}{'in 16-lane blocks':>19}"
              f"{'sorted by last stop':>21}{'sorted (oracle)':>17}{'lanes refilled':>16}{'refilled + abandoned':>22}")
        for label, v in aband.items():
            print(f"{label:<10}{v['abandoned']:>16.1%}{v['run_steps_left']:>16.1%}{v['block_lane_steps_left']:>19.1%}"
                  f"{v['sorted_prev_left']:>21.1%}{v['sorted_oracle_left']:>17.1%}"
                  f"{v['refill_left']:>16.1%}{v['refill_abandon_left']:>22.1%}")
        print("(fractions of the lane-steps of today's blocks, which step until their last run stops: the runs that")
        print(" could stop, abandoned in the swarm's blocks, in blocks sorted by the particle's stop one iteration")
        print(" before or by its own; or a refilled lane taking the swarm's next run, without and with the abandonment)")
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"(machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
          f"load average {load:.2f} at the end; one after the other: each tuning's batches on the batch threads)")
    if args.json:
        payload = {
            "setting": "paper", "n_particles": n_p, "n_iterations": n_i, "t_end": T_END, "dt": DT,
            "tunings": tunings, "total_s": total, "side_by_side": side, "total_sim_s": total_sim,
            "total_build_s": total_build, "n_runs": n_runs, "table3_paper_s": t_table3,
            "build_one_swarm_s": build, "python_loop": loop, "python_control": pc,
            "abandonment": aband, "target_s": 0.5, "load_average": load, "python": sys.version.split()[0],
        }
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(payload, fh, indent=2)
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
