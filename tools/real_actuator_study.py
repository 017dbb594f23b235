"""The realistic comparison on the physics plant (docs/real-actuator.md).

    python tools/real_actuator_study.py            # evaluate experiments/physics-tuned/*.toml on the held-out set
    python tools/real_actuator_study.py --tune     # re-tune every family (same robust PSO budget), then evaluate
    python tools/real_actuator_study.py --out DIR  # also write table.md, verdicts and figures to DIR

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

import numpy as np

from aiactl.tune import physics

ROOT = Path(__file__).resolve().parents[1]
TUNED = ROOT / "experiments" / "physics-tuned"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tune", action="store_true", help="re-tune every family before evaluating")
    ap.add_argument("--families", default=",".join(physics.FAMILIES), help="families to tune (default all)")
    ap.add_argument("--dir", default=str(TUNED), help="directory of the tuned TOML files (default %(default)s)")
    ap.add_argument("--out", default=None, help="write table.md, results.json and figures here")
    a = ap.parse_args(argv)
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
    if a.out:
        out = Path(a.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "table.md").write_text(physics.format_table(res) + "\n")
        (out / "results.json").write_text(json.dumps({n: res.stats[n] for n in res.names}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
