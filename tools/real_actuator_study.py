"""The realistic comparison on the physics plant (docs/real-actuator.md).

    python tools/real_actuator_study.py            # evaluate experiments/physics-tuned/*.toml on the held-out set
    python tools/real_actuator_study.py --tune     # re-tune every family (same robust PSO budget), then evaluate
    python tools/real_actuator_study.py --out DIR  # also write table.md, verdicts and figures to DIR
    python tools/real_actuator_study.py --band-sweep   # the positioning PID with smaller/larger bands
    python tools/real_actuator_study.py --limits       # the physical limits of docs/real-actuator.md section 4

Tuning: aiactl.tune.physics (16 tuning scenarios, seed 1; 16 particles x 20 iterations, PSO seed 1;
CVaR(0.25) of steady mean |e| + hunting p-p with overshoot and settling penalties).
Held-out: 64 scenarios, seed 2, 10 s runs.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from aiactl.tune import physics

ROOT = Path(__file__).resolve().parents[1]
TUNED = ROOT / "experiments" / "physics-tuned"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tune", action="store_true", help="re-tune every family before evaluating")
    ap.add_argument("--families", default=",".join(physics.FAMILIES), help="families to tune (default all)")
    ap.add_argument("--dir", default=str(TUNED), help="directory of the tuned TOML files (default %(default)s)")
    ap.add_argument("--out", default=None, help="write table.md, results.json and figures here")
    ap.add_argument("--band-sweep", action="store_true", help="also evaluate the positioning PID with other bands")
    ap.add_argument("--limits", action="store_true", help="print the physical limits (stick-slip jump, valve quanta) and exit")
    a = ap.parse_args(argv)
    if a.limits:
        print_limits()
        return 0
    if a.tune:
        t0 = time.time()

        def prog(name: str, i: int, best: float) -> None:
            print(f"  {name}: iteration {i} best {best:.4f} ({time.time() - t0:.0f} s)", file=sys.stderr, flush=True)

        for name in a.families.split(","):
            res = physics.tune_all([name], progress=prog)[name]
            path = physics.write_tuned(a.dir, name, res)
            print(f"{name}: cost {res.best_cost:.4f} (start {res.start_cost:.4f}) -> {path}", file=sys.stderr, flush=True)
    configs = physics.load_tuned(a.dir)
    res = physics.evaluate_cached(configs)
    print(physics.format_table(res))
    print()
    for line in physics.verdicts(res):
        print("-", line)
    if "positioning" in configs:
        print("\ntargets (positioning PID):")
        for line in physics.target_check(res, "positioning"):
            print("-", line)
        abl = physics.evaluate_cached(physics.ablation(configs["positioning"]))
        print("\nwhat each feature buys (positioning PID with one feature off):")
        print(physics.format_table(abl))
    if a.band_sweep and "positioning" in configs:
        pos = configs["positioning"]
        sweep = physics.evaluate_cached({f"band {b:g} mm": pos.replace(band=b) for b in (0.02, 0.05, 0.1, 0.2, 0.6)})
        print("\nthe positioning PID with other dead-bands (band_exit unchanged):")
        print(physics.format_table(sweep))
    if a.out:
        out = Path(a.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "table.md").write_text(physics.format_table(res) + "\n")
        (out / "results.json").write_text(json.dumps({n: res.stats[n] for n in res.names}, indent=1))
    return 0


def print_limits() -> None:
    """Stick-slip jump 2 (F_s - F_c) / k_air along the stroke, and the valve quanta (default plant)."""
    import math

    from aiactl.pneumatic_params import RHO_REF, R_AIR, T_REF, PneumaticParams

    p = PneumaticParams()
    a, ar = math.pi * p.bore ** 2 / 4, math.pi * p.rod ** 2 / 4
    p2 = (p.p_chamber1 * (a - ar) + p.p_atm * ar + p.f_load) / a
    print(f"balance pressure {p2:.0f} Pa abs")
    print("| x | k_air | jump 2(F_s - F_c)/k_air, friction x 0.7 / 1 / 1.3 |")
    print("|---:|---:|---:|")
    for x in (0.010, 0.050, 0.100, 0.150, 0.190):
        k = p.n_poly * p2 * a ** 2 / (p.v_dead2 + a * x)
        jumps = " / ".join(f"{2 * (p.f_static - p.f_coulomb) * f / k * 1e3:.2f}" for f in (0.7, 1.0, 1.3))
        print(f"| {x * 1e3:.0f} mm | {k / 1e3:.2f} N/mm | {jumps} mm |")
    kin = p.c_in * RHO_REF * math.sqrt(T_REF / p.t_supply)
    r = p2 / p.p_supply
    mdot = kin * p.p_supply * math.sqrt(1 - ((r - p.b_in) / (1 - p.b_in)) ** 2)
    dm = mdot * p.t_close
    print(f"smallest valve pulse (t_close = {p.t_close * 1e3:g} ms open): {dm:.3g} kg of air = "
          f"{dm * R_AIR * p.t_supply / (p2 * a) * 1e3:.3f} mm of travel at the balance pressure")
    print(f"one PWM period ({p.t_pwm * 1e3:g} ms) at 62 / 95 mm/s: {62 * p.t_pwm:.2f} / {95 * p.t_pwm:.2f} mm")


if __name__ == "__main__":
    sys.exit(main())
