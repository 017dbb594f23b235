"""The landing law of the whole-stroke study, stepped sample by sample in Python (docs/real-actuator.md, section 10).

The prototype of the controller's landing fields (``land_zone`` and the ``land_*`` fields of
AIA_CTRL_CONFIG_FIELDS, step 5d of aia_controller.h), written from the header's text and stepped
against the C plant and sensor (``aia_sim_ext``, the loop of the processor-in-the-loop runs), so the
C core's landing can be replayed against an independent implementation (tests/test_landing.py).

    python tools/stroke_landing.py            # the landing law (Python, per sample) against the
                                              # whole-stroke PID on two design draws (seed 13, 32 runs;
                                              # seed 14, 96 runs)
    python tools/stroke_landing.py --calibrate    # the overrun after a cut, on the C plant (the model
                                              # land_tau_*, land_taux_*, land_pulse_* is fitted to it)
    python tools/stroke_landing.py --slide    # the slowest steady slide of the valves (below it: stick-slip)

The law: outside land_zone of the target the full command towards it; inside, a steady slide at a
fixed command (land_u_pos / land_u_neg, above the stick-slip range of the valves) and, at a PWM
period start, the cut where the predicted stop v (land_tau + land_taux (y - r_min)) plus a partial
last pulse reaches the target; then the valves stay closed.  A first approach shorter than
land_back backs off first (on the side the step comes from), so the slide starts at speed.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from aiactl import _core
from aiactl.pil import HostLoop
from aiactl.runfile import load_run_config
from aiactl.simulate import POSITIONING_FIELDS, SUMMARY_FIELDS, _grid, _pos_columns, _struct_dtype
from aiactl.tune import physics
from aiactl.tune.robust import Scenario, ScenarioSpread, check_disjoint, positioning_metrics, positioning_of, travel_time

ROOT = Path(__file__).resolve().parents[1]
CORE = _core.load("double")
DT = 1e-3
START, MOVE, CUT, SETTLE, HOLD, WAIT = range(6)
#: A second design draw (neither tuned on nor judged on), larger than STROKE_DESIGN_SPREAD.
DESIGN2_SPREAD = physics.STROKE_DESIGN2_SPREAD


class Landing:
    """The landing law of a controller configuration (its ``land_*`` fields), one sample at a time.

    A transcription of step 5d of aia_controller.h (not a binding of the C code).
    """

    def __init__(self, cfg: Any, dt: float = DT) -> None:
        self.c = cfg
        self.dt = dt
        self.period = max(1, int(cfg.land_pwm / dt + 0.5))
        self.bx = max(cfg.band, cfg.band_exit)
        self.n = 0
        self.mode, self.v, self.aim, self.tgt, self.t, self.side, self.phase = START, 0.0, 0.0, 0.0, 0.0, 1.0, 0
        self.first, self.dist = True, False
        self.prev_y = 0.0
        self.u = 0.0

    def step(self, r: float, y: float) -> float:
        c, dt = self.c, self.dt
        tgt = min(max(r, c.r_min), c.r_max)
        if self.n == 0:
            self.v, self.phase = 0.0, 0
            self.tgt, self.side, self.mode, self.first, self.dist, self.t = tgt, (1.0 if y > tgt else -1.0), START, True, False, 0.0
        else:
            self.v = (c.land_tau_v * self.v + (y - self.prev_y)) / (c.land_tau_v + dt)
            self.phase = 0 if self.phase + 1 >= self.period else self.phase + 1
            if tgt != self.tgt:
                self.tgt, self.side, self.mode, self.first = tgt, (1.0 if y > tgt else -1.0), START, True
        at = self.phase == 0
        et = tgt - y
        lu = 0.0
        if self.mode == HOLD:
            self.t += dt
            if abs(et) > self.bx:
                self.mode, self.dist = START, self.t > c.land_wait
        if self.mode == START:
            db = c.land_back if self.first else (0.0 if self.dist else c.land_retry)
            self.aim, go = tgt, True
            if db > 0 and (abs(et) < db or (y - tgt) * self.side < 0):
                tb = min(max(tgt + self.side * db, c.r_min + c.land_stay), c.r_max - c.land_stay)
                if abs(tb - tgt) >= 2 * c.land_stay:
                    self.aim = tb
                elif abs(et) < c.land_stay:
                    go = False
            self.first = False
            if go:
                self.mode = MOVE
            else:
                self.mode, self.t, self.dist = HOLD, 0.0, False
        if self.mode == MOVE:
            e = self.aim - y
            sg = 1.0 if e > 0 else -1.0
            vt = sg * self.v
            tau = (c.land_tau_pos + c.land_taux_pos * (y - c.r_min)) if sg > 0 else \
                (c.land_tau_neg + c.land_taux_neg * (y - c.r_min))
            o0 = (vt if vt > 0 else 0.0) * tau
            full = c.u_max if sg > 0 else c.u_min
            if self.aim != tgt:
                if sg * e <= o0:
                    self.mode, self.t = WAIT, 0.0
                else:
                    lu = full
            elif abs(e) > c.land_zone:
                lu = full
            else:
                ul = c.land_u_pos if sg > 0 else c.land_u_neg
                lu = sg * ul
                if at:
                    rem = abs(e) - o0
                    kq = c.land_pulse_pos if sg > 0 else c.land_pulse_neg
                    if rem <= kq * ul:
                        lu = sg * (rem / kq if rem > 0 else 0.0)
                        self.mode = CUT
        elif self.mode == CUT:
            if at:
                self.mode, self.t = SETTLE, 0.0
            else:
                lu = self.u
        elif self.mode in (SETTLE, WAIT):
            if abs(self.v) < c.land_still:
                self.t += dt
                if self.t > c.land_wait:
                    if self.mode == SETTLE:
                        self.mode, self.t, self.dist = HOLD, 0.0, False
                    else:
                        self.mode, self.aim, self.t = MOVE, tgt, 0.0
            else:
                self.t = 0.0
        self.u = min(max(lu, c.u_min), c.u_max)
        self.prev_y = y
        self.n += 1
        return self.u


def run(cfg: Any, sc: Scenario, t_end: float = physics.EVAL_T_END, *, law: bool = True,
        ym_in: np.ndarray | None = None) -> tuple[dict[str, float], dict[str, np.ndarray], np.ndarray]:
    """One scenario in the C plant and sensor (``aia_sim_ext``) with the Python landing law (`law`) or the
    C controller (``aia_ctrl_step``) in the loop: (C summary with the positioning figures, traces, t)."""
    ffi, lib = CORE.ffi, CORE.lib
    n, t = _grid(t_end, DT)
    r = np.full(n, sc.reference.final)
    pos = _pos_columns([positioning_of(sc, 3.0)], t)
    host = HostLoop(sc.plant, r, DT, sensor=sc.sensor, substeps=1, y0=sc.reference.initial, limit=1e4,
                    win_start=int(pos["win_start"][0]), hunting=True)
    for k, v in pos.items():
        setattr(host.ext.opts, k, v[0].item())
    ym = ffi.new("double *")
    uo = ffi.new("double *")
    lw = Landing(cfg) if law else None
    ctrl = None
    if not law:
        ctrl = ffi.new("aia_ctrl *")
        lib.aia_ctrl_init(ctrl, cfg.c_config(DT, CORE))
    for k in range(n):
        if lib.aia_sim_ext_measure(host.ext, ym) == lib.AIA_WARN_DIVERGED:
            break
        if lw is not None:
            u = lw.step(float(r[k]), float(ym[0]))
        else:
            lib.aia_ctrl_step(ctrl, r[k], ym[0], uo)
            u = float(uo[0])
        lib.aia_sim_ext_apply(host.ext, u, 0.0, 0.0, 0.0, 0.0, 0.0, 0, 0)
    sums = ffi.new("aia_summary *")
    lib.aia_sim_ext_end(host.ext, sums, 0.0, 0.0, 0.0)
    sarr = np.frombuffer(ffi.buffer(sums), dtype=_struct_dtype(CORE, "aia_summary"))
    return {f: float(sarr[f][0]) for f in SUMMARY_FIELDS + POSITIONING_FIELDS}, host.traces, t


def replay(cfg: Any, r: np.ndarray, ym: np.ndarray) -> np.ndarray:
    """The Python landing law's commands for a recorded reference and measurement (an open-loop replay)."""
    lw = Landing(cfg)
    return np.array([lw.step(float(a), float(b)) for a, b in zip(r, ym)])


def evaluate(cfg: Any, scenarios: Sequence[Scenario], tt: np.ndarray) -> dict[str, np.ndarray]:
    """The positioning figures of the Python landing law on the scenarios."""
    rows = [run(cfg, s) for s in scenarios]
    summ = {k: np.array([row[0][k] for row in rows]) for k in rows[0][0]}
    return positioning_metrics(summ, rows[0][2], scenarios, tt)


def fmt(m: dict[str, np.ndarray]) -> str:
    def q(a: np.ndarray) -> str:
        a = np.asarray(a, dtype=float)
        return " / ".join("unsettled" if math.isinf(v) else f"{v:.3f}"
                          for v in (np.nanquantile(a, 0.5), np.nanquantile(a, 0.95), np.nanmax(a)))
    return (f"| {q(m['hunt_mean_abs_e'])} | {q(m['hunt_pp'])} | {q(m['overshoot_excess'])} | "
            f"{q(m['settle_ratio_w'])} | {q(m['load_err'])} | {int(np.sum(m['stop_contact']))} |")


def calibrate() -> list[str]:
    """Overrun after a cut at a PWM period start, on the C plant (nominal factors): the table the landing
    model land_tau_* / land_taux_* / land_pulse_* is fitted to."""
    sys.path.insert(0, str(ROOT / "tools"))
    from stroke_limits import _plant  # the C plant at rest at x, rk_tol of the study

    lib = CORE.lib
    lines = ["| direction | x at the cut mm | speed mm/s | overrun, last pulse 0 / 30 / 60 % mm |", "|---|---:|---:|---|"]
    for sgn in (1, -1):
        for x_end in (15.0, 30.0, 60.0, 100.0, 140.0, 170.0, 195.0):
            x0 = x_end - sgn * 25.0
            if not 0.5 < x0 < 199.5:
                continue
            for u2 in (62.0 if sgn < 0 else 70.0, 100.0):
                overs = []
                for d in (0.0, 30.0, 60.0):
                    s = _plant(x0)
                    k5, x5, v5 = None, 0.0, 0.0
                    for k in range(3000):
                        y = s.x * 1e3
                        if k5 is None:
                            uu = 100.0 * sgn if k < 150 else u2 * sgn
                            if k >= 300 and k % 10 == 0 and (y - x_end) * sgn >= 0:
                                k5, x5, v5 = k, y, s.v * 1e3
                        if k5 is not None:
                            uu = d * sgn if k == k5 else 0.0
                            if k > k5 + 400:
                                break
                        lib.aia_pneu_advance(s, uu, DT)
                    overs.append((s.x * 1e3 - x5) * sgn)
                lines.append(f"| {'+' if sgn > 0 else '-'} | {x5:.1f} | {abs(v5):.1f} | "
                             + " / ".join(f"{o:.3f}" for o in overs) + " |")
    return lines


def slide_table() -> list[str]:
    """Can the piston slide steadily at a low speed?  On the C plant (nominal factors): full command for
    0.25 s (at full speed), then a constant command u2 for 0.35 s; the speed over its last 0.25 s (mean,
    min, max) and the time at rest in it.  Below the lowest command that keeps min > 0 the motion is
    stick-slip, whatever the mean speed."""
    sys.path.insert(0, str(ROOT / "tools"))
    from stroke_limits import _plant

    lib = CORE.lib
    lines = ["| start x mm | direction | command % | speed mean / min / max mm/s | time at rest ms |",
             "|---:|---|---:|---|---:|"]
    for x0, sgn in ((10.0, 1), (60.0, 1), (100.0, 1), (120.0, -1), (190.0, -1)):
        for u2 in (100, 70, 55, 45, 35):
            s = _plant(x0)
            vs = []
            for k in range(600):
                lib.aia_pneu_advance(s, float((100 if k < 250 else u2) * sgn), DT)
                vs.append(s.v * 1e3 * sgn)
            seg = np.array(vs[350:600])
            lines.append(f"| {x0:g} | {'+' if sgn > 0 else '-'} | {u2} | {seg.mean():.1f} / {seg.min():.1f} / "
                         f"{seg.max():.1f} | {int(np.sum(seg < 0.5))} |")
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--calibrate", action="store_true", help="the overrun table on the C plant")
    ap.add_argument("--slide", action="store_true", help="the steady-slide table on the C plant")
    ap.add_argument("--config", default=str(ROOT / "experiments" / "stroke-tuned" / "land.toml"),
                    help="the landing controller (default %(default)s)")
    a = ap.parse_args(argv)
    if a.calibrate or a.slide:
        print("\n".join(calibrate() if a.calibrate else slide_table()))
        return 0
    plant = physics.stroke_plant()
    cfg = load_run_config(a.config)["controller"]
    rec = load_run_config(ROOT / "experiments" / "stroke-tuned" / "stroke_pid.toml")["controller"]
    print("| design draw | controller | steady mean \\|e\\| mm | hunting p-p mm | overshoot beyond allowance mm | "
          "Ts / travel | \\|e\\| 0.5 s after a load step mm | end-stop contacts |")
    print("|---|---|---|---|---|---|---|---|")
    for sp in (physics.STROKE_DESIGN_SPREAD, DESIGN2_SPREAD):
        sc = sp.draw(plant)
        for other in (physics.STROKE_TUNING_SPREAD, physics.STROKE_HELDOUT_SPREAD, physics.STROKE_FINAL_SPREAD):
            check_disjoint(other.draw(plant), sc)
        tt = travel_time(sc)
        base = physics.study({"rec": rec}, sc).per_run["rec"]
        print(f"| seed {sp.seed}, {sp.n} runs | whole-stroke PID (stroke-tuned/stroke_pid.toml) {fmt(base)}")
        print(f"| seed {sp.seed}, {sp.n} runs | landing law (Python, per sample) {fmt(evaluate(cfg, sc, tt))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
