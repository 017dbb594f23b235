"""The positioning features in fixed point on the physics plant (docs/real-actuator.md section 5).

    python tools/fixed_positioning_study.py            # the table of docs/real-actuator.md
    python tools/fixed_positioning_study.py --n 8      # a quick look (first 8 held-out scenarios)
    python tools/fixed_positioning_study.py --tune     # re-tune the positioning PI first

The held-out scenarios of the study (aiactl.tune.physics.HELDOUT_SPREAD: 64 scenarios, seed 2,
10 s from rest, 1 ms control, 0.01 mm encoder with noise 0.005 mm) are run in closed loop with the
C core's physics plant by simulate_batch: the floating-point controller (double build) and the
fixed-point one (simulate_batch(..., fixed=True): aia_sim_run_fx, the controller of aia_fixed.h with
the configuration converted by aia_fx_config_from_real, r and y by aia_fx_from_real, u back to a
real for the plant; the same loop, sensor noise and rounding as every other simulation).

Controllers (the fixed-point core has no PID):
- "positioning PI": a PI with the positioning features, tuned by the study's robust PSO (same budget,
  objective and tuning scenarios as every family of aiactl.tune.physics; --tune rewrites
  experiments/physics-tuned/positioning_pi.toml), and the same PI without the features;
- the positioning PID's settings (experiments/physics-tuned/positioning.toml: gains, band,
  band_exit, u_dz, r_rate) in a PI, that is without its derivative.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from aiactl import PI, simulate_batch
from aiactl.runfile import load_run_config
from aiactl.tune import physics
from aiactl.tune.robust import positioning_metrics, positioning_of, quantiles, robust_tune, travel_time

ROOT = Path(__file__).resolve().parents[1]
TUNED = ROOT / "experiments" / "physics-tuned" / "positioning_pi.toml"
LIM = dict(u_min=-100.0, u_max=100.0, antiwindup="conditional")


def runs(ctrl: PI, scen: Sequence[Any], t_end: float, dt: float, fixed: bool, tt: np.ndarray) -> dict[str, np.ndarray]:
    """The positioning figures of the closed loops (the C summary's, aiactl.tune.robust.positioning_metrics):
    steady mean |e| and hunting p-p over the last 3 s, overshoot %, Ts (2 %) / travel, valve reversals/s."""
    res = simulate_batch([s.plant for s in scen], ctrl, [s.reference for s in scen], t_end, dt,
                         sensor=[s.sensor for s in scen], fixed=fixed, positioning=[positioning_of(s) for s in scen])
    m = positioning_metrics(res.summary, res.t, scen, tt)
    return {"ss": m["hunt_mean_abs_e"], "hunt": m["hunt_pp"], "os": m["overshoot"], "ts_ratio": m["settle_ratio"],
            "rev": m["valve_reversals"]}


def tune_pi() -> None:
    """The positioning PI by the study's robust PSO (the positioning family without the derivative)."""
    from dataclasses import replace

    base = PI(kp=30.0, ki=0.0, u_dz=10.0, band=0.1, band_exit=2.0, **LIM)
    space = ["kp=0:200", "ki=0:20", "u_dz=0:30", "band=0.005:1:log", "band_exit=0.01:20:log", "r_rate=20:2000:log"]
    scen = physics.TUNING_SPREAD.draw(physics.pneumatic_plant())
    res = robust_tune(base, space, scen, physics.OBJECTIVE, t_end=physics.TUNE_T_END, dt=physics.DT,
                      options=physics.BUDGET, seed=1,
                      progress=lambda i, b: print(f"  iteration {i} best {b:.4f}", file=sys.stderr, flush=True))
    path = physics.write_tuned(TUNED.parent, TUNED.stem, replace(res, spread=physics.TUNING_SPREAD))
    print(f"positioning PI: cost {res.best_cost:.4f} (start {res.start_cost:.4f}) -> {path}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=64, help="number of held-out scenarios (default all 64)")
    ap.add_argument("--tune", action="store_true", help=f"re-tune the positioning PI into {TUNED.name}")
    a = ap.parse_args(argv)
    if a.tune:
        tune_pi()
    tuned = load_run_config(TUNED)["controller"]
    rec = load_run_config(ROOT / "experiments" / "physics-tuned" / "positioning.toml")["controller"]
    pid_pos = PI(kp=rec.kp, ki=rec.ki, **LIM, **{k: getattr(rec, k) for k in ("r_rate", "band", "band_exit", "u_dz")})
    ctrls = {"positioning PI (tuned)": tuned,
             "the same PI, no features": tuned.replace(r_rate=math.inf, band=0.0, band_exit=0.0, u_dz=0.0),
             "the positioning PID's settings in a PI": pid_pos}
    scen = physics.HELDOUT_SPREAD.draw(physics.pneumatic_plant())[: a.n]
    dt, t_end = physics.DT, physics.EVAL_T_END
    tt = travel_time(scen, dt=dt)
    print(f"{len(scen)} held-out scenarios (seed {physics.HELDOUT_SPREAD.seed}), {t_end:g} s, dt {dt:g} s; "
          "p50 / p95 (p50 / max for |fixed - double|); the figures of aiactl.tune.robust.positioning_metrics "
          "(the C summary)")
    print("| controller | arithmetic | steady mean \\|e\\| mm | hunting p-p mm | OS % | Ts/travel | reversals/s |")
    print("|---|---|---|---|---|---|---|")
    for name, ctrl in ctrls.items():
        figs = {}
        for prec in ("double", "fixed"):
            print(f"  {name} {prec}", file=sys.stderr, flush=True)
            figs[prec] = runs(ctrl, scen, t_end, dt, prec == "fixed", tt)
            q = quantiles(figs[prec])  # the study's quantiles (aiactl.tune.robust)
            cell = [f"{q[k]['p50']:.3f} / {q[k]['p95']:.3f}" for k in ("ss", "hunt", "os")]
            cell.append(" / ".join("unsettled" if math.isinf(q["ts_ratio"][p]) else f"{q['ts_ratio'][p]:.2f}"
                                   for p in ("p50", "p95")))
            cell.append(f"{q['rev']['p50']:.1f} / {q['rev']['p95']:.1f}")
            print(f"| {name} | {prec} | " + " | ".join(cell) + " |")
        d = {k: np.abs(figs["fixed"][k] - figs["double"][k]) for k in ("ss", "hunt")}
        qd = quantiles(d)
        print(f"|   | \\|fixed - double\\| per run | {qd['ss']['p50']:.4f} / {qd['ss']['max']:.4f} "
              f"(max) | {qd['hunt']['p50']:.4f} / {qd['hunt']['max']:.4f} (max) | | | |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
