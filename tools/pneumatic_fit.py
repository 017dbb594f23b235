#!/usr/bin/env python3
"""Identify a 3-pole/2-zero transfer function from step responses of the
physics-based pneumatic model and compare it with the paper's G(s).

Reproduces the paper's experiment (section 2.1): a step on the valve command,
2000 samples at Ts = 0.01 s, the first 1200 for estimation and the last 800 for
validation, fit reported as the NRMSE "fit %" of MATLAB's compare().

Everything goes through the package's public API: the step response is
:func:`aiactl.simulate.open_loop` on :class:`aiactl.pneumatic.PneumaticPlant` (the C
model), the fit :func:`aiactl.ident.fit_tf` (the output-error fit of ``aiactl
identify``), the fit % :func:`aiactl.ident.fit_percent`.  The C and Python presets and
checks are compared by ``tests/test_schema.py``.  Usage:

    .venv/bin/python tools/pneumatic_fit.py [--preset NAME] [--amps 30,50] [--set field=value]
"""
from __future__ import annotations

import argparse
import math
import warnings

import numpy as np

from aiactl import ident
from aiactl.pneumatic import PneumaticPlant
from aiactl.pneumatic_params import PneumaticParams, preset
from aiactl.simulate import open_loop

PAPER_NUM = (0.3149, 3.325, 0.6925)
PAPER_DEN = (1.0, 5.793, 2.241, 0.2154)
TS = 0.01
N = 2000
N_EST = 1200


def tf_response(num, den, u: np.ndarray, y0: float) -> np.ndarray:
    """Response (exact ZOH, Ts) of num/den to u, starting at rest; y0 added."""
    return y0 + ident.simulate_tf(num, den, u, TS)


def describe(num, den) -> dict:
    num, den = np.asarray(num, float), np.asarray(den, float)
    poles = np.roots(den)
    zeros = np.roots(num) if abs(num[0]) > 1e-12 else np.roots(num[1:])
    dc = num[-1] / den[-1] if den[-1] != 0 else math.inf
    return {"num": np.round(num, 5).tolist(), "den": np.round(den, 5).tolist(),
            "poles": np.round(poles, 4).tolist(), "zeros": np.round(zeros, 4).tolist(),
            "dc_gain": dc}


def experiment(p: PneumaticParams, amp: float, label: str) -> dict:
    u = np.full(N, amp)
    y = open_loop(PneumaticPlant(p), u, TS)
    y0 = float(y[0])
    data = ident.IOData(np.arange(N) * TS, u, y - y0, source=f"pneumatic {label}, step {amp:g} %")
    model = ident.fit_tf(data, 3, 2, n_est=N_EST, n_spread=0)
    yhat = tf_response(model.num, model.den, u, y0)
    ypaper = tf_response(PAPER_NUM, PAPER_DEN, u, y0)
    d = describe(model.num, model.den)
    full = ident.fit_tf(data, 3, 2, n_est=N - 2, n_spread=0)
    d["full"] = describe(full.num, full.den)
    d["full"]["fit"] = ident.fit_percent(y, tf_response(full.num, full.den, u, y0))
    d.update({
        "label": label, "amp": amp,
        "fit_est": model.fit_est,
        "fit_val": model.fit_val if np.std(y[N_EST:]) > 1e-3 else math.nan,
        "fit_all": ident.fit_percent(y, yhat),
        "paper_fit_to_data": ident.fit_percent(y, ypaper),
        "y_end": y[-1], "y_at": {t: float(y[int(t / TS)]) for t in (1, 2, 5, 10, 19.99)},
        "paper_at": {t: float(ypaper[int(t / TS)]) for t in (1, 2, 5, 10, 19.99)},
        "slope_0_2s": (y[200] - y[0]) / 2.0 / amp,
    })
    return d


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--preset", default="default")
    ap.add_argument("--amps", default="30,50,70")
    ap.add_argument("--x-init", type=float, default=None, help="start position, m")
    ap.add_argument("--set", action="append", default=[], help="field=value override")
    a = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    np.seterr(all="ignore")
    p = preset(a.preset)
    ch = {}
    for kv in a.set:
        k, v = kv.split("=")
        ch[k] = float(v)
    if a.x_init is not None:
        ch["x_init"] = a.x_init
    if ch:
        p = p.replace(**ch)
    G = describe(np.array(PAPER_NUM), np.array(PAPER_DEN))
    print(f"paper G(s): poles {G['poles']} zeros {G['zeros']} DC gain {G['dc_gain']:.4g}")
    for amp in [float(s) for s in a.amps.split(",")]:
        d = experiment(p, amp, a.preset)
        print(f"\nstep u = {amp:g} %, preset {a.preset}, x_init {p.x_init*1e3:g} mm")
        print(f"  data y(t) mm: {', '.join(f'{t:g}s {v:.2f}' for t, v in d['y_at'].items())}")
        print(f"  paper G*u mm: {', '.join(f'{t:g}s {v:.2f}' for t, v in d['paper_at'].items())}")
        print(f"  mean slope 0-2 s per unit: {d['slope_0_2s']:.4f} mm/s (paper initial ~0.5)")
        print(f"  fitted num {d['num']} den {d['den']}")
        print(f"  poles {d['poles']} zeros {d['zeros']} DC gain {d['dc_gain']:.4g} mm/unit")
        f = d["full"]
        print(f"  full-record fit: poles {f['poles']} zeros {f['zeros']} DC gain {f['dc_gain']:.4g}, fit {f['fit']:.2f} %")
        print(f"  fit est {d['fit_est']:.2f} %  val {d['fit_val']:.2f} %{' (validation data constant: piston at the stop)' if math.isnan(d['fit_val']) else ''}  all {d['fit_all']:.2f} %"
              f"  | paper G*u on this data: {d['paper_fit_to_data']:.1f} %")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
