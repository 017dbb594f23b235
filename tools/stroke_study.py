"""The whole-stroke positioning study on the physics plant (docs/real-actuator.md, section 10).

    python tools/stroke_study.py                  # evaluate experiments/stroke-tuned/*.toml (and the earlier
                                                  # positioning controllers) on the whole-stroke held-out set
    python tools/stroke_study.py --tune           # re-tune the whole-stroke families, then evaluate
    python tools/stroke_study.py --recommend stroke_pid   # write experiments/recommended/ from the run

The hardware design map (PWM x valve delay x Fs/Fc) is `aiactl designmap --out DIR` (aiactl.tune.designmap).

Spreads (aiactl.tune.physics): tuning STROKE_TUNING_SPREAD (24 scenarios, seed 11), held-out
STROKE_HELDOUT_SPREAD (128 scenarios, seed 12): a third of the targets 2-10 mm from a cap, a third
of the steps 0.1-10 mm, 30 % of the runs with a load step of +-5..20 N at 6 s.  Cost: CVaR(0.25)
of the whole-stroke composite (aiactl.tune.robust, metric "stroke").
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

from aiactl.controllers import ControllerConfig, controller_from_toml
from aiactl._toml import read_toml
from aiactl.tune import PSOOptions, physics

ROOT = Path(__file__).resolve().parents[1]
TUNED = ROOT / "experiments" / "stroke-tuned"
EARLIER = {"positioning": ROOT / "experiments" / "physics-tuned" / "positioning.toml",
           "positioning_pi": ROOT / "experiments" / "physics-tuned" / "positioning_pi.toml"}
physics.LABELS.setdefault("positioning_pi", "positioning PI")


def load(path: Path) -> ControllerConfig:
    return controller_from_toml(read_toml(path)["controller"], f"{path}: [controller]")


def ablation(cfg: ControllerConfig) -> dict[str, ControllerConfig]:
    """The whole-stroke controller with one feature off in turn."""
    return {
        "all features": cfg,
        "no usable-stroke limit": cfg.replace(r_min=-math.inf, r_max=math.inf),
        "no braking (cap_zone 0)": cfg.replace(cap_zone=0.0),
        "no hold retry (band_retry 0)": cfg.replace(band_retry=0.0),
        "no hold short of a cap (cap_band 0)": cfg.replace(cap_band=0.0),
        "no dead-band": cfg.replace(band=0.0, band_exit=0.0, band_retry=0.0),
        "no dead-zone compensation": cfg.replace(u_dz=0.0),
        "no rate limit": cfg.replace(r_rate=math.inf),
    }


def progress(t0: float):
    def cb(name: str, i: int, best: float) -> None:
        print(f"  {name}: iteration {i} best {best:.4f} ({time.time() - t0:.0f} s)", file=sys.stderr, flush=True)
    return cb


# ------------------------------------------------------------------ main

def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tune", action="store_true", help="re-tune the whole-stroke families first")
    ap.add_argument("--families", default=",".join(physics.STROKE_FAMILIES), help="families (default %(default)s)")
    ap.add_argument("--particles", type=int, default=physics.BUDGET.n_particles, help="PSO particles (%(default)s)")
    ap.add_argument("--iterations", type=int, default=physics.BUDGET.n_iterations, help="PSO iterations (%(default)s)")
    ap.add_argument("--dir", default=str(TUNED), help="tuned TOML files (default %(default)s)")
    ap.add_argument("--recommend", default=None, metavar="FAMILY", help="write experiments/recommended/ from FAMILY")
    ap.add_argument("--out", default=None, help="write table.md / results.json here")
    a = ap.parse_args(argv)
    options = PSOOptions(n_particles=a.particles, n_iterations=a.iterations)
    d = Path(a.dir)
    if a.tune:
        t0 = time.time()
        for name in a.families.split(","):
            res = physics.tune_stroke([name], options=options, progress=progress(t0))[name]
            path = physics.write_tuned(d, name, res, retune="python tools/stroke_study.py --tune")
            print(f"{name}: cost {res.best_cost:.4f} (start {res.start_cost:.4f}) -> {path}", file=sys.stderr)
    configs: dict[str, ControllerConfig] = {n: load(p) for n, p in EARLIER.items()}
    configs.update({n: load(d / f"{n}.toml") for n in physics.STROKE_FAMILIES if (d / f"{n}.toml").is_file()})
    res = physics.evaluate_stroke(configs)
    print(physics.format_stroke_table(res))
    out_lines = [physics.format_stroke_table(res), ""]
    best = a.recommend or min((n for n in physics.STROKE_FAMILIES if n in configs),
                              key=lambda n: res.stats[n]["hunt_mean_abs_e"]["p95"], default=None)
    if best is not None:
        print(f"\ntargets ({physics.LABELS.get(best, best)}):")
        for line in physics.stroke_target_check(res, best):
            print("-", line)
        abl = physics.evaluate_stroke(ablation(configs[best]))
        print(f"\nablation ({physics.LABELS.get(best, best)}, one feature off):")
        print(physics.format_stroke_table(abl))
        out_lines += ["ablation:", physics.format_stroke_table(abl)]
    if a.recommend:
        recommend(a.recommend, d, res)
    if a.out:
        out = Path(a.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "table.md").write_text("\n".join(out_lines) + "\n")
        (out / "results.json").write_text(json.dumps({n: res.stats[n] for n in res.names}, indent=1))
    return 0


def recommend(family: str, tuned_dir: Path, res: physics.StudyResult) -> None:
    """experiments/recommended/: controller.toml, aiactl_params.h, heldout.md."""
    from aiactl.embedded.export import export_header

    rec = ROOT / "experiments" / "recommended"
    rec.mkdir(parents=True, exist_ok=True)
    src = (tuned_dir / f"{family}.toml").read_text()
    (rec / "controller.toml").write_text(
        "# The controller this study recommends for the default physics plant (docs/real-actuator.md, section 10).\n"
        f"# Copied from experiments/stroke-tuned/{family}.toml by tools/stroke_study.py --recommend.\n"
        "# Run: aiactl simulate --config experiments/recommended/controller.toml\n" + src)
    export_header(rec / "controller.toml", None, rec / "aiactl_params.h", name="aia_params", allow_unbounded=False)
    sp = physics.STROKE_HELDOUT_SPREAD
    lines = [f"# Held-out Monte Carlo of the recommended controller ({physics.LABELS.get(family, family)})", "",
             f"{len(res.scenarios)} whole-stroke held-out scenarios (seed {sp.seed}: {sp.cap_fraction:.0%} of the "
             f"targets 2-10 mm from a cap, {sp.small_fraction:.0%} of the steps 0.1-10 mm, {sp.load_fraction:.0%} "
             f"with a load step of +-5..20 N at {sp.load_time:g} s), 10 s runs from rest, 1 ms control, valve "
             "limits, 0.01 mm encoder, noise 0.005 mm. Made by `python tools/stroke_study.py --recommend "
             f"{family}`.", "", physics.format_stroke_table(res), "", "Targets:", ""]
    lines += [f"- {t}" for t in physics.stroke_target_check(res, family)]
    (rec / "heldout.md").write_text("\n".join(lines) + "\n")
    print(f"wrote {rec}/controller.toml, aiactl_params.h, heldout.md", file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
