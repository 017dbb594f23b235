"""The paper's pipeline on the physics plant, done properly (docs/real-actuator.md §8).

identify -> tune on the identified model -> deploy on the physics plant, for three kinds of
identification data on the default pneumatic plant (1 ms control, 0.01 mm encoder with sensor
noise 0.005 mm, valve limits +-100 % duty):

* ``open-loop step`` (the paper's experiment, the ``identified`` setting of ``aiactl
  reproduce``): one valve step of 62 % from the end stop, 2000 samples at 0.01 s;
* ``open-loop PRBS`` around a held position (mid-stroke): a +-A % duty PRBS on the valve with
  the piston resting at 100 mm;
* ``closed-loop PRBS``: a gentle P controller (kp = KP_ID %/mm) holding 100 mm, the
  reference 100 mm +- 10 mm PRBS; the plant fitted through the loop (``fit_closed_loop``,
  indirect) and, for comparison, directly from u -> y.

For each model: a PID (valve limits, conditional anti-windup) is tuned by PSO (ITAE, the same
budget) on the identified model for the 20 -> 120 mm step, then run on the physics plant with
the encoder.  "Survives" compares the ITAE the model promised (the tuned PID on the model)
with the ITAE on the physics plant, and with a PID tuned by the same PSO directly on the
physics plant.

    .venv/bin/python tools/closed_loop_ident_study.py            # the figures of docs/real-actuator.md
    .venv/bin/python tools/closed_loop_ident_study.py --quick    # a small PSO budget (smoke run)
    .venv/bin/python tools/closed_loop_ident_study.py --tune     # re-tune experiments/identified-tuned/

``--tune`` re-tunes the controllers the ``identified`` setting of ``aiactl reproduce`` deploys: each
paper family tuned on the setting's closed-loop model and on the paper's open-loop step model by
the robust PSO of the physics-tuned setting (aiactl.paper.identified.retune, about 60 s of CPU).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from aiactl import PID, simulate
from aiactl import ident
from aiactl.experiment import load_experiment
from aiactl.paper.identified import retune
from aiactl.plants import TransferFunction
from aiactl.pneumatic import pneumatic_plant
from aiactl.references import ArrayReference, Step
from aiactl.simulate import Sensor, open_loop
from aiactl.tune.pso import PSOOptions
from aiactl.tune.tuning import tune

DT_CTRL = 1e-3      # control period of the deployed loop and of the identification loop, s
DT_ID = 0.01        # logging period of the identification data, s
Y_OP = 100.0        # operating point (mid-stroke), mm
KP_ID = 6.0         # the gentle P controller of the closed-loop experiment, % duty per mm (paper: 27)
R_AMP = 5.0         # reference PRBS amplitude, mm (a 10 mm jump asks 60 % duty: no saturation)
N_ID = 6000         # identification samples (60 s at 0.01 s)
ORDER = (2, 0)      # plant model order (poles, zeros): an integrator and a lag
STEP = (20.0, 120.0)
T_END = 6.0
SENSOR = Sensor(quantum=0.01, noise_std=0.005, seed=1)
LIMITS = {"u_min": -100.0, "u_max": 100.0, "antiwindup": "conditional"}


def _decimate_mean(x: np.ndarray, k: int) -> np.ndarray:
    """Block means of k samples: the ZOH-equivalent of a command held over each block."""
    n = x.size // k
    return x[: n * k].reshape(n, k).mean(axis=1)


def open_loop_around(plant: object, u: np.ndarray, dt: float, y0: float) -> np.ndarray:
    """Position samples (0.01 mm encoder) of the physics plant resting at y0 (mm) for valve commands u held over dt."""
    return open_loop(plant, u, dt, 0.01, y0=y0)


def data_open_step(plant: object) -> tuple[ident.IOData, str]:
    u = ident.step_signal(2000, DT_ID, 62.0)
    y = open_loop_around(plant, u, DT_ID, 0.0)
    return ident.IOData(np.arange(u.size) * DT_ID, u, y, source="open-loop step 62 %"), \
        f"position {y.min():.1f}..{y.max():.1f} mm"


def data_open_prbs(plant: object, amp: float) -> tuple[ident.IOData, str]:
    u = ident.prbs_signal(N_ID, DT_ID, amp, order=7, clock_period=20, seed=1)
    y = open_loop_around(plant, u, DT_ID, Y_OP) - Y_OP
    stroke = 1000.0 * plant.params.stroke  # type: ignore[attr-defined]
    at_stop = float(np.mean((y + Y_OP <= 0.5) | (y + Y_OP >= stroke - 0.5)))
    return ident.IOData(np.arange(u.size) * DT_ID, u, y, source=f"open-loop PRBS +-{amp:g} % at {Y_OP:g} mm"), \
        f"position {y.min() + Y_OP:.1f}..{y.max() + Y_OP:.1f} mm, {100 * at_stop:.0f} % of the time at an end stop"


def data_closed_prbs(plant: object, kp: float = KP_ID) -> tuple[ident.IOData, np.ndarray, str]:
    k = round(DT_ID / DT_CTRL)
    r_id = ident.prbs_signal(N_ID, DT_ID, R_AMP, order=7, clock_period=50, seed=1)
    t = np.arange(N_ID) * DT_ID
    ref = ArrayReference(t, Y_OP + r_id, source="PRBS reference")
    resp = simulate(plant, PID(kp=kp, ki=0.0, kd=0.0, **LIMITS), ref, t_end=N_ID * DT_ID - DT_CTRL, dt=DT_CTRL,
                    sensor=SENSOR, hunting=False)
    u = _decimate_mean(np.asarray(resp.u)[: N_ID * k], k)  # the command held over each log interval, averaged
    ym = np.asarray(resp.ym)[: N_ID * k : k]                 # the measurement at each log instant
    y0 = float(resp.y[0])                                    # the loop starts at rest at r[0]
    ym, r_id = ym - y0, Y_OP + r_id - y0                     # deviations from that rest point
    # the sample convention of IOData: y_k is measured at t_k, u_k is held over [t_k, t_k+dt)
    data = ident.IOData(t[: u.size], u, ym[: u.size], source=f"closed loop, P {kp:g} %/mm, PRBS reference")
    sat = float(np.mean(np.abs(np.asarray(resp.u)) >= 99.9))
    return data, r_id[: u.size], (f"position {ym.min() + y0:.1f}..{ym.max() + y0:.1f} mm, command "
                                  f"{np.min(resp.u):.0f}..{np.max(resp.u):.0f} %, saturated {100 * sat:.1f} % of the time")


def tune_pid(plant: object, options: PSOOptions, *, linear: bool) -> tuple[PID, float]:
    base = PID(kp=27.0, ki=3.5, kd=0.01, d_filter_tau=1e-3, **LIMITS)
    ref = Step(final=STEP[1] - STEP[0]) if linear else Step(initial=STEP[0], final=STEP[1])
    res = tune(plant, base, None, "itae", reference=ref, t_end=T_END, dt=DT_CTRL,
               sensor=None if linear else SENSOR, options=options, seed=1)
    return res.best, float(res.best_cost)


def deploy(plant: object, c: PID) -> dict[str, float]:
    resp = simulate(plant, c, Step(initial=STEP[0], final=STEP[1]), t_end=T_END, dt=DT_CTRL, sensor=SENSOR,
                    ess_window=1.0)
    m = resp.metrics()
    s = resp.summary
    return {"itae": float(m.itae), "overshoot": float(m.overshoot), "ts": float(m.settling_time),
            "ess": float(abs(np.mean(np.asarray(resp.r)[-1000:] - np.asarray(resp.y)[-1000:]))),
            "hunt_pp": float(s.get("hunt_pp", math.nan))}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="PSO 8 particles x 6 iterations (smoke run)")
    ap.add_argument("--json", default=None, help="write the figures here")
    ap.add_argument("--tune", action="store_true", help="re-tune experiments/identified-tuned/ and exit")
    args = ap.parse_args(argv)
    if args.tune:
        exp = load_experiment(Path(__file__).resolve().parents[1] / "experiments" / "paper" / "table1-identified.toml")
        for p in retune(exp, progress=lambda fam, i, b: print(f"{fam}: iteration {i}, cost {b:.4g}", file=sys.stderr,
                                                              flush=True)):
            print(p)
        return 0
    opts = PSOOptions(n_particles=8, n_iterations=6) if args.quick else PSOOptions(n_particles=16, n_iterations=20)
    plant = pneumatic_plant("default")
    t0 = time.perf_counter()
    rows: list[dict[str, object]] = []
    models: list[tuple[str, object, str]] = []

    d, note = data_open_step(plant)
    m = ident.fit_tf(d, 3, 2)
    models.append(("open-loop step (paper's way), 3 poles 2 zeros", m, note))
    d, note = data_open_prbs(plant, 30.0)
    m = ident.fit_tf(d, *ORDER, initial_condition="estimate")
    models.append((f"open-loop PRBS +-30 % at {Y_OP:g} mm", m, note))
    d, r, note = data_closed_prbs(plant)
    models.append(("closed-loop PRBS, indirect", ident.fit_closed_loop(d, r, *ORDER, kp=KP_ID), note))
    models.append(("closed-loop PRBS, direct u->y", ident.fit_closed_loop(d, r, *ORDER, kp=KP_ID, method="direct"),
                   note))
    print(f"identification done ({time.perf_counter() - t0:.0f} s)", file=sys.stderr, flush=True)

    direct_pid, direct_cost = tune_pid(plant, opts, linear=False)
    ref_row = deploy(plant, direct_pid)
    for label, model, note in models:
        tf = TransferFunction(tuple(float(v) for v in model.num), tuple(float(v) for v in model.den),  # type: ignore
                              name=label)
        try:
            pid, promised = tune_pid(tf, opts, linear=True)
            got = deploy(plant, pid)
        except Exception as exc:  # noqa: BLE001 - a model too wrong to tune on is a result here
            print(f"{label}: tuning or deployment failed: {exc}", file=sys.stderr)
            pid, promised = None, math.nan
            got = {"itae": math.nan, "overshoot": math.nan, "ts": math.nan, "ess": math.nan, "hunt_pp": math.nan}
        rows.append({"data": label, "experiment": note, "poles": [str(complex(p)) for p in model.poles],  # type: ignore
                     "dc_gain": float(model.dc_gain), "fit_est": float(model.fit_est),  # type: ignore
                     "determined": bool(model.identifiability.determined) if model.identifiability else None,  # type: ignore
                     "pid": {"kp": pid.kp, "ki": pid.ki, "kd": pid.kd} if pid is not None else
                     {"kp": math.nan, "ki": math.nan, "kd": math.nan}, "itae_model": promised, **got})
        print(f"{label}: done ({time.perf_counter() - t0:.0f} s)", file=sys.stderr, flush=True)
    rows.append({"data": "PID tuned on the physics plant itself (reference)", "experiment": "-", "poles": [],
                 "dc_gain": math.nan, "fit_est": math.nan, "determined": None,
                 "pid": {"kp": direct_pid.kp, "ki": direct_pid.ki, "kd": direct_pid.kd}, "itae_model": direct_cost,
                 **ref_row})

    print(f"PSO {opts.n_particles} x {opts.n_iterations}, ITAE over {T_END:g} s, step {STEP[0]:g} -> {STEP[1]:g} mm; "
          f"deployed on {plant.describe()} with the encoder")
    print("| identification data | the experiment | poles | fit_est % | determined | PID kp / ki / kd | ITAE on the "
          "model | ITAE on the physics plant | OS % | Ts (s) | mean e last 1 s (mm) | hunting p-p (mm) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r_ in rows:
        pid = r_["pid"]
        print(f"| {r_['data']} | {r_['experiment']} | {', '.join(f'{complex(p).real:.3g}' for p in r_['poles'])} | "  # type: ignore
              f"{r_['fit_est']:.2f} | {r_['determined']} | {pid['kp']:.3g} / {pid['ki']:.3g} / {pid['kd']:.3g} | "  # type: ignore
              f"{r_['itae_model']:.4g} | {r_['itae']:.4g} | {r_['overshoot']:.2f} | {r_['ts']:.3g} | "
              f"{r_['ess']:.3g} | {r_['hunt_pp']:.3g} |")
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(rows, indent=1, default=float) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
