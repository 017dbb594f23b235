"""The whole-stroke positioning study on the physics plant (docs/real-actuator.md, section 10).

    python tools/stroke_study.py                  # evaluate experiments/stroke-tuned/*.toml (and the earlier
                                                  # positioning controllers) on the whole-stroke held-out set
    python tools/stroke_study.py --tune           # re-tune the whole-stroke families, then evaluate
    python tools/stroke_study.py --final --recommend stroke_pid   # write experiments/recommended/ from the
                                                  # final held-out run (seed 112; fixed-point variant sched_pi)
    python tools/stroke_study.py --map --out DIR  # the hardware design map (PWM x valve delay x Fs/Fc)

Spreads (aiactl.tune.physics): tuning STROKE_TUNING_SPREAD (24 scenarios, seed 11), held-out
STROKE_HELDOUT_SPREAD (128 scenarios, seed 12): a third of the targets 2-10 mm from a cap, a third
of the steps 0.1-10 mm, 30 % of the runs with a load step of +-5..20 N at 6 s.  Cost: CVaR(0.25)
of the whole-stroke composite (aiactl.tune.robust, metric "stroke").
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from aiactl.controllers import ControllerConfig, controller_from_toml
from aiactl._toml import read_toml
from aiactl.pneumatic import PneumaticPlant, pneumatic_plant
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


def progress(t0: float):
    def cb(name: str, i: int, best: float) -> None:
        print(f"  {name}: iteration {i} best {best:.4f} ({time.time() - t0:.0f} s)", file=sys.stderr, flush=True)
    return cb


# ------------------------------------------------------------------ design map

PWM = (0.002, 0.005, 0.010, 0.020)
DELAY = (0.0005, 0.001, 0.002)
FRICTION = (1.1, 1.3, 1.6)


def map_plant(t_pwm: float, delay: float, ratio: float) -> PneumaticPlant:
    """The default plant with PWM period `t_pwm`, opening delay `delay` (closing 0.75 x, as the default's
    2.0 / 1.5 ms) and F_s = ratio x F_c (F_c as today)."""
    base = pneumatic_plant().params
    p = dataclasses.replace(base, t_pwm=t_pwm, t_open=delay, t_close=0.75 * delay,
                            f_static=ratio * base.f_coulomb)
    return PneumaticPlant(p, name=f"pwm{t_pwm * 1e3:g}ms-delay{delay * 1e3:g}ms-fs{ratio:g}")


def design_map(family: str, options: PSOOptions, n_tune: int, n_heldout: int, out: Path | None) -> list[dict[str, Any]]:
    base, _ = physics.STROKE_FAMILIES[family]
    tuned = TUNED / f"{family}.toml"
    start = load(tuned) if tuned.is_file() else base
    tune_spread = dataclasses.replace(physics.STROKE_TUNING_SPREAD, n=n_tune)
    held = dataclasses.replace(physics.STROKE_HELDOUT_SPREAD, n=n_heldout)
    rows = []
    t0 = time.time()
    for t_pwm in PWM:
        for delay in DELAY:
            for ratio in FRICTION:
                row: dict[str, Any] = {"t_pwm_ms": t_pwm * 1e3, "delay_ms": delay * 1e3, "fs_fc": ratio}
                if delay + 0.75 * delay >= t_pwm:
                    row["status"] = "valve cannot open and close within one PWM period"
                    rows.append(row)
                    print(f"{row}", file=sys.stderr, flush=True)
                    continue
                plant = map_plant(t_pwm, delay, ratio)
                res = physics.tune_stroke([family], options=options, spread=tune_spread, plant=plant,
                                          starts={family: start})[family]
                st = physics.evaluate_stroke({family: res.best}, spread=held, plant=plant,
                                             tuning_spread=tune_spread).stats[family]
                row.update(status="ok", cost=res.best_cost,
                           ss_p50=st["hunt_mean_abs_e"]["p50"], ss_p95=st["hunt_mean_abs_e"]["p95"],
                           ss_max=st["hunt_mean_abs_e"]["max"], os_excess_max=st["overshoot_excess"]["max"],
                           ts_ratio_p95=st["settle_ratio_w"]["p95"],
                           load_err_max=st.get("load_err", {}).get("max", math.nan),
                           stop_contacts=st["stop_contact"]["count"], diverged=st["diverged"]["count"])
                rows.append(row)
                print(f"{row} ({time.time() - t0:.0f} s)", file=sys.stderr, flush=True)
    if out is not None:
        write_map(rows, out, family, options, n_tune, n_heldout)
    return rows


def _f(v: Any, nd: int = 3) -> str:
    return "unsettled" if isinstance(v, float) and math.isinf(v) else f"{v:.{nd}f}"


def write_map(rows: list[dict[str, Any]], out: Path, family: str, options: PSOOptions, n_tune: int,
              n_heldout: int) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    (out / "map.json").write_text(json.dumps({"family": family, "particles": options.n_particles,
                                              "iterations": options.n_iterations, "tuning_scenarios": n_tune,
                                              "heldout_scenarios": n_heldout, "rows": rows}, indent=1))
    lines = ["| PWM ms | delay ms | Fs/Fc | steady \\|e\\| mm p50 / p95 / max | overshoot beyond allowance max mm "
             "| Ts/travel p95 | \\|e\\| after load step max mm | end-stop contacts |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if r["status"] != "ok":
            lines.append(f"| {r['t_pwm_ms']:g} | {r['delay_ms']:g} | {r['fs_fc']:g} | {r['status']} | | | | |")
            continue
        lines.append(f"| {r['t_pwm_ms']:g} | {r['delay_ms']:g} | {r['fs_fc']:g} | {_f(r['ss_p50'])} / {_f(r['ss_p95'])} / "
                     f"{_f(r['ss_max'])} | {_f(r['os_excess_max'])} | {_f(r['ts_ratio_p95'], 2)} | "
                     f"{_f(r['load_err_max'])} | {int(r['stop_contacts'])} |")
    ok = [r for r in rows if r["status"] == "ok" and r["ss_p95"] <= 0.02]
    cheapest = max(ok, key=lambda r: (r["t_pwm_ms"], r["delay_ms"], r["fs_fc"])) if ok else None
    lines += ["", "Cheapest cell with p95 steady error <= 0.02 mm: " +
              (f"PWM {cheapest['t_pwm_ms']:g} ms, delay {cheapest['delay_ms']:g} ms, Fs/Fc {cheapest['fs_fc']:g}"
               if cheapest else "none in this map")]
    (out / "map.md").write_text("\n".join(lines) + "\n")
    fig, ax = plt.subplots(figsize=(8, 5))
    for delay in DELAY:
        for ratio in FRICTION:
            pts = [(r["t_pwm_ms"], r["ss_p95"]) for r in rows
                   if r["status"] == "ok" and r["delay_ms"] == delay * 1e3 and r["fs_fc"] == ratio]
            if pts:
                x, y = zip(*pts)
                ax.plot(x, y, marker="o", label=f"delay {delay * 1e3:g} ms, Fs/Fc {ratio:g}")
    ax.axhline(0.02, color="k", ls="--", lw=0.8)
    ax.set(xlabel="PWM period (ms)", ylabel="p95 steady mean |e| (mm)", yscale="log",
           title=f"{physics.LABELS.get(family, family)} re-tuned per cell ({options.n_particles} x "
                 f"{options.n_iterations} PSO, {n_tune} tuning / {n_heldout} held-out scenarios)")
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(out / "map.png", dpi=90)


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
    ap.add_argument("--map", action="store_true", help="the hardware design map instead of the study")
    ap.add_argument("--map-family", default="stroke_pid", help="family re-tuned per map cell (%(default)s)")
    ap.add_argument("--map-tune", type=int, default=physics.STROKE_TUNING_SPREAD.n, help="tuning scenarios per cell")
    ap.add_argument("--map-heldout", type=int, default=physics.STROKE_HELDOUT_SPREAD.n, help="held-out scenarios per cell")
    ap.add_argument("--out", default=None, help="write table.md / results.json (or the map) here")
    ap.add_argument("--final", action="store_true",
                    help="judge on the final held-out set (seed 112, drawn after the scheduled families were "
                         "frozen) instead of the first one (seed 12)")
    a = ap.parse_args(argv)
    options = PSOOptions(n_particles=a.particles, n_iterations=a.iterations)
    if a.map:
        design_map(a.map_family, options, a.map_tune, a.map_heldout, Path(a.out) if a.out else None)
        return 0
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
    spread = heldout_spread(a.final)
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
    if a.final and fx_name in configs:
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
    from aiactl import simulate_batch
    from aiactl.tune.robust import positioning_metrics, travel_time

    sc = spread.draw(physics.stroke_plant())
    tt = travel_time(sc)
    lines, ss = [], {}
    for fixed in (False, True):
        r = simulate_batch([s.plant for s in sc], [cfg] * len(sc), [s.reference for s in sc], physics.EVAL_T_END,
                           physics.DT, sensor=[s.sensor for s in sc], traces=True, diverge_limit=1e4, fixed=fixed)
        m = positioning_metrics(r.summary, r.traces["y"], r.traces["u"], r.t, sc, tt)
        ss[fixed] = m["hunt_mean_abs_e"]
        q = np.quantile(m["hunt_mean_abs_e"], [0.5, 0.95, 1.0])
        lines.append(f"fixed-point variant in {'fixed point' if fixed else 'double'}: steady mean |e| "
                     f"{q[0]:.3f} / {q[1]:.3f} / {q[2]:.3f} mm, hunting p95 {np.quantile(m['hunt_pp'], 0.95):.3f} mm, "
                     f"overshoot beyond allowance max {np.max(m['overshoot_excess']):.3f} mm, load-step error max "
                     f"{np.nanmax(m['load_err']):.3f} mm, contacts {int(np.sum(m['stop_contact']))}")
    lines.append(f"largest per-run difference of the steady error, fixed - double: "
                 f"{np.max(np.abs(ss[True] - ss[False])):.4f} mm")
    return lines


def heldout_spread(final: bool) -> physics.ScenarioSpread:
    """The held-out spread (the final one, seed 112, or the first, seed 12), checked disjoint from the tuning
    and design sets (and the final one from the first held-out set too)."""
    from aiactl.tune.robust import check_disjoint

    plant = physics.stroke_plant()
    spread = physics.STROKE_FINAL_SPREAD if final else physics.STROKE_HELDOUT_SPREAD
    held = spread.draw(plant)
    others = [physics.STROKE_TUNING_SPREAD, physics.STROKE_DESIGN_SPREAD] + \
        ([physics.STROKE_HELDOUT_SPREAD] if final else [])
    for other in others:
        check_disjoint(other.draw(plant), held)
    return spread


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
             f"`python tools/stroke_study.py{' --final' if sp is physics.STROKE_FINAL_SPREAD else ''} --recommend "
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
