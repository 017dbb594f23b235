"""The whole-stroke positioning study on the physics plant (docs/real-actuator.md, section 10).

    python tools/stroke_study.py                  # evaluate experiments/stroke-tuned/*.toml (and the earlier
                                                  # positioning controllers) on the whole-stroke held-out set
    python tools/stroke_study.py --tune           # re-tune the whole-stroke families, then evaluate
    python tools/stroke_study.py --final          # judge on the final held-out set (seed 112) instead
    python tools/stroke_study.py --landing-set    # judge on the landing held-out set (seed 212) instead
    python tools/stroke_study.py --landing-set --recommend land   # write experiments/recommended/ from the
                                                  # landing held-out run (fixed-point variant sched_pi)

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

from aiactl.controllers import ControllerConfig
from aiactl.runfile import load_run_config
from aiactl.tune import PSOOptions, physics

ROOT = Path(__file__).resolve().parents[1]
TUNED = ROOT / "experiments" / "stroke-tuned"
EARLIER = {"positioning": ROOT / "experiments" / "physics-tuned" / "positioning.toml",
           "positioning_pi": ROOT / "experiments" / "physics-tuned" / "positioning_pi.toml"}
physics.LABELS.setdefault("positioning_pi", "positioning PI")


def load(path: Path) -> ControllerConfig:
    config: ControllerConfig = load_run_config(path)["controller"]
    return config


def ablation(cfg: ControllerConfig) -> dict[str, ControllerConfig]:
    """The whole-stroke controller with one feature off in turn."""
    if cfg.land_zone > 0:
        return landing_ablation(cfg)
    return {
        "all features": cfg,
        "no usable-stroke limit": cfg.replace(r_min=-math.inf, r_max=math.inf, kp_far=1.0,
                                              **({"kd_far": 1.0} if hasattr(cfg, "kd_far") else {})),
        "no braking (cap_zone 0)": cfg.replace(cap_zone=0.0),
        "no hold retry (band_retry 0)": cfg.replace(band_retry=0.0),
        "no hold short of a cap (cap_band 0)": cfg.replace(cap_band=0.0),
        "no dead-band": cfg.replace(band=0.0, band_exit=0.0, band_retry=0.0),
        "no dead-zone compensation": cfg.replace(u_dz=0.0),
        "no rate limit": cfg.replace(r_rate=math.inf),
        **({"no position schedule (kp_far, kd_far 1)": cfg.replace(kp_far=1.0, **({"kd_far": 1.0} if hasattr(cfg, "kd_far") else {})),
            "no Coulomb feed-forward (u_ff 0)": cfg.replace(u_ff=0.0)}
           if cfg.kp_far != 1.0 or getattr(cfg, "kd_far", 1.0) != 1.0 or cfg.u_ff != 0.0 else {}),
    }


def landing_ablation(cfg: ControllerConfig) -> dict[str, ControllerConfig]:
    """The landing law with one of its parts off in turn."""
    return {
        "all features": cfg,
        "no back-off before a short first approach (land_back 0)": cfg.replace(land_back=0.0),
        "no back-off before a retry (land_retry 0)": cfg.replace(land_retry=0.0),
        "no slow slide: the full command up to the cut (land_u_pos, land_u_neg 100)":
            cfg.replace(land_u_pos=100.0, land_u_neg=100.0),
        "no overrun prediction: the cut at the target (land_tau_*, land_taux_* 0)":
            cfg.replace(land_tau_pos=0.0, land_tau_neg=0.0, land_taux_pos=0.0, land_taux_neg=0.0),
        "no speed along the stroke in the prediction (land_taux_* 0)":
            cfg.replace(land_taux_pos=0.0, land_taux_neg=0.0),
        "no landing law (land_zone 0: the stroke PID of experiments/stroke-tuned)":
            load(TUNED / "stroke_pid.toml"),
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
    ap.add_argument("--recommend-fixed", default=physics.STROKE_RECOMMENDED_FIXED, metavar="FAMILY",
                    help="with --recommend: the fixed-point variant (a PI family; default %(default)s)")
    ap.add_argument("--out", default=None, help="write table.md / results.json here")
    ap.add_argument("--final", action="store_true",
                    help="judge on the final held-out set (seed 112, drawn after the scheduled families were "
                         "frozen) instead of the first one (seed 12)")
    ap.add_argument("--landing-set", action="store_true",
                    help="judge on the held-out set drawn after the landing family was frozen (seed 212)")
    a = ap.parse_args(argv)
    options = PSOOptions(n_particles=a.particles, n_iterations=a.iterations)
    d = Path(a.dir)
    if a.tune:
        t0 = time.time()
        for name in a.families.split(","):
            plant = physics.stroke_plant()
            res = physics.tune_stroke([name], options=options, plant=plant, progress=progress(t0))[name]
            path = physics.write_tuned(d, name, res, plant=plant,
                                       retune=f"python tools/stroke_study.py --tune --families {name}")
            print(f"{name}: cost {res.best_cost:.4f} (start {res.start_cost:.4f}) -> {path}", file=sys.stderr)
    configs: dict[str, ControllerConfig] = {n: load(p) for n, p in EARLIER.items()}
    configs.update({n: load(d / f"{n}.toml") for n in physics.STROKE_FAMILIES if (d / f"{n}.toml").is_file()})
    spread = heldout_spread(a.final, a.landing_set)
    res = physics.evaluate_stroke(configs, spread=spread, plant=physics.stroke_plant())
    print(f"held-out set: {spread.n} scenarios, seed {spread.seed}, rk_tol {physics.STROKE_RK_TOL:g}")
    print(physics.format_stroke_table(res))
    out_lines = [physics.format_stroke_table(res), ""]
    best = a.recommend or min((n for n in physics.STROKE_FAMILIES if n in configs),
                              key=lambda n: res.stats[n]["hunt_mean_abs_e"]["p95"], default=None)
    if best is not None:
        print(f"\ntargets ({physics.LABELS.get(best, best)}):")
        for line in physics.stroke_target_check(res, best):
            print("-", line)
        abl = physics.evaluate_stroke(ablation(configs[best]), spread=spread, plant=physics.stroke_plant())
        print(f"\nablation ({physics.LABELS.get(best, best)}, one feature off):")
        print(physics.format_stroke_table(abl))
        out_lines += ["ablation:", physics.format_stroke_table(abl)]
    fx_name = a.recommend_fixed
    if (a.final or a.landing_set) and fx_name in configs:
        for line in fixed_point_check(configs[fx_name], spread):
            print(line)
            out_lines.append(line)
    if a.recommend:
        recommend(a.recommend, d, res, spread, a.recommend_fixed)
    if a.out:
        out = Path(a.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "table.md").write_text("\n".join(out_lines) + "\n")
        (out / "results.json").write_text(json.dumps({n: res.stats[n] for n in res.names}, indent=1))
    return 0


def fixed_point_check(cfg: ControllerConfig, spread: physics.ScenarioSpread) -> list[str]:
    """The fixed-point variant run in fixed point (the C core's aia_sim_run_fx) against double on the
    held-out scenarios: steady error p50/p95/max (numpy quantiles), p95 hunting, worst overshoot beyond
    the allowance, worst load-step error, contacts, and the largest per-run steady-error difference."""
    import numpy as np

    from aiactl import simulate_batch
    from aiactl.tune.robust import U_OPEN, positioning_metrics, positioning_of, travel_time

    sc = spread.draw(physics.stroke_plant())
    tt = travel_time(sc)
    lines, ss = [], {}
    for fixed in (False, True):
        r = simulate_batch([s.plant for s in sc], [cfg] * len(sc), [s.reference for s in sc], physics.EVAL_T_END,
                           physics.DT, sensor=[s.sensor for s in sc], diverge_limit=1e4, fixed=fixed,
                           positioning=[positioning_of(s, 3.0, U_OPEN) for s in sc])
        m = positioning_metrics(r.summary, r.t, sc, tt)
        ss[fixed] = m["hunt_mean_abs_e"]
        q = np.quantile(m["hunt_mean_abs_e"], [0.5, 0.95, 1.0])
        lines.append(f"fixed-point variant in {'fixed point' if fixed else 'double'}: steady mean |e| "
                     f"{q[0]:.3f} / {q[1]:.3f} / {q[2]:.3f} mm, hunting p95 {np.quantile(m['hunt_pp'], 0.95):.3f} mm, "
                     f"overshoot beyond allowance max {np.max(m['overshoot_excess']):.3f} mm, load-step error max "
                     f"{np.nanmax(m['load_err']):.3f} mm, contacts {int(np.sum(m['stop_contact']))}")
    lines.append(f"largest per-run difference of the steady error, fixed - double: "
                 f"{np.max(np.abs(ss[True] - ss[False])):.4f} mm")
    return lines


def heldout_spread(final: bool, landing: bool = False) -> physics.ScenarioSpread:
    """The held-out spread (the landing one, seed 212; the final one, seed 112; or the first, seed 12), checked
    disjoint from the tuning and design sets (and the later ones from the earlier held-out sets too)."""
    from aiactl.tune.robust import check_disjoint

    plant = physics.stroke_plant()
    spread = physics.STROKE_LANDING_SPREAD if landing else \
        (physics.STROKE_FINAL_SPREAD if final else physics.STROKE_HELDOUT_SPREAD)
    held = spread.draw(plant)
    others = [physics.STROKE_TUNING_SPREAD, physics.STROKE_DESIGN_SPREAD, physics.STROKE_DESIGN2_SPREAD] + \
        ([physics.STROKE_HELDOUT_SPREAD] if final or landing else []) + \
        ([physics.STROKE_FINAL_SPREAD] if landing else [])
    for other in others:
        check_disjoint(other.draw(plant), held)
    return spread


_SET_FLAG = {physics.STROKE_FINAL_SPREAD.seed: " --final", physics.STROKE_LANDING_SPREAD.seed: " --landing-set"}


def recommend(family: str, tuned_dir: Path, res: physics.StudyResult, sp: physics.ScenarioSpread,
              fixed_family: str | None = None) -> None:
    """experiments/recommended/: controller.toml, aiactl_params.h, heldout.md, and the fixed-point variant
    controller_fixed.toml, aiactl_params_fixed.h (a PI family)."""
    from aiactl.embedded.export import export_header

    rec = ROOT / "experiments" / "recommended"
    rec.mkdir(parents=True, exist_ok=True)
    src = (tuned_dir / f"{family}.toml").read_text()
    (rec / "controller.toml").write_text(
        "# The controller this study recommends for the default physics plant (docs/real-actuator.md, section 10).\n"
        f"# Copied from experiments/stroke-tuned/{family}.toml by tools/stroke_study.py --recommend.\n"
        "# Run: aiactl simulate --config experiments/recommended/controller.toml\n" + src)
    export_header(rec / "controller.toml", None, rec / "aiactl_params.h", name="aia_params", allow_unbounded=False)
    lines = [f"# Held-out Monte Carlo of the recommended controller ({physics.LABELS.get(family, family)})", "",
             f"{len(res.scenarios)} whole-stroke held-out scenarios (seed {sp.seed}: {sp.cap_fraction:.0%} of the "
             f"targets 2-10 mm from a cap, {sp.small_fraction:.0%} of the steps 0.1-10 mm, {sp.load_fraction:.0%} "
             f"with a load step of +-5..20 N at {sp.load_time:g} s), 10 s runs from rest, 1 ms control, valve "
             f"limits, 0.01 mm encoder, noise 0.005 mm, rk_tol {physics.STROKE_RK_TOL:g}. Made by "
             f"`python tools/stroke_study.py{_SET_FLAG.get(sp.seed, '')} --recommend "
             f"{family}`.", "", physics.format_stroke_table(res), "", "Targets:", ""]
    lines += [f"- {t}" for t in physics.stroke_target_check(res, family)]
    if fixed_family:
        fsrc = (tuned_dir / f"{fixed_family}.toml").read_text()
        (rec / "controller_fixed.toml").write_text(
            "# The fixed-point variant of the recommendation (an FPU-less target: aiactl export --fixed).\n"
            f"# Copied from experiments/stroke-tuned/{fixed_family}.toml by tools/stroke_study.py --recommend.\n"
            "# Run: aiactl simulate --config experiments/recommended/controller_fixed.toml\n" + fsrc)
        export_header(rec / "controller_fixed.toml", None, rec / "aiactl_params_fixed.h", name="aia_params",
                      fixed=True, allow_unbounded=False)
        lines += ["", f"Fixed-point variant ({physics.LABELS.get(fixed_family, fixed_family)}, "
                  "controller_fixed.toml, aiactl_params_fixed.h):", ""]
        lines += [f"- {t}" for t in physics.stroke_target_check(res, fixed_family)]
    (rec / "heldout.md").write_text("\n".join(lines) + "\n")
    print(f"wrote {rec}/controller.toml, aiactl_params.h, heldout.md", file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
