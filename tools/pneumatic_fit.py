#!/usr/bin/env python3
"""Identify a 3-pole/2-zero transfer function from step responses of the
physics-based pneumatic model and compare it with the paper's G(s).

Reproduces the paper's experiment (section 2.1): a step on the valve command,
2000 samples at Ts = 0.01 s, the first 1200 for estimation and the last 800 for
validation, fit reported as the NRMSE "fit %" of MATLAB's compare().

The C model is called through ctypes on the shared library of a CMake build
(default build/double/libaiactl_core.so); parameters come from
aiactl.pneumatic_params.  Usage:

    .venv/bin/python tools/pneumatic_fit.py [--lib PATH] [--preset NAME] [--amps 30,50]
"""
from __future__ import annotations

import argparse
import warnings
import ctypes
import math
import sys
from pathlib import Path

import numpy as np
from scipy import optimize, signal

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "python"))
from aiactl.pneumatic_params import C_FIELDS, PneumaticParams, preset  # noqa: E402

PAPER_NUM = (0.3149, 3.325, 0.6925)
PAPER_DEN = (1.0, 5.793, 2.241, 0.2154)
TS = 0.01
N = 2000
N_EST = 1200


class CParams(ctypes.Structure):
    _fields_ = [(n, ctypes.c_double) for n in C_FIELDS]


class Model:
    """ctypes access to aia_pneu_* (double build only)."""

    def __init__(self, lib: Path):
        self.lib = ctypes.CDLL(str(lib))
        if self.lib.aia_real_size() != 8:
            raise SystemExit("use the double build of the library")
        self.lib.aia_pneu_output.restype = ctypes.c_double
        self.lib.aia_pneu_advance.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double]
        self.buf = ctypes.create_string_buffer(8192)

    def init(self, p: PneumaticParams) -> None:
        cp = CParams(*p.as_tuple())
        st = self.lib.aia_pneu_init(self.buf, ctypes.byref(cp))
        if st != 0:
            raise RuntimeError(f"aia_pneu_init -> {st}")

    def run(self, u: np.ndarray, dt: float = TS) -> np.ndarray:
        """y_k = output at t_k, then advance dt with u_k held (aia_plant timing)."""
        y = np.empty(len(u))
        for k, uk in enumerate(u):
            y[k] = self.lib.aia_pneu_output(self.buf)
            st = self.lib.aia_pneu_advance(self.buf, ctypes.c_double(uk), ctypes.c_double(dt))
            if st < 0:
                raise RuntimeError(f"aia_pneu_advance -> {st}")
        return y


def check_mirror(model: Model) -> int:
    """Compare the C presets and parameter checks with aiactl.pneumatic_params."""
    from aiactl.errors import ConfigError
    from aiactl.pneumatic_params import presets
    lib = model.lib
    bad = 0
    for idx, name in enumerate(("default", "light", "heavy")):
        cp = CParams()
        lib.aia_pneu_params_preset(ctypes.byref(cp), idx)
        py = presets()[name]
        for f in C_FIELDS:
            if getattr(cp, f) != getattr(py, f):
                print(f"preset {name}: {f} C={getattr(cp, f)!r} Python={getattr(py, f)!r}")
                bad += 1
    lib.aia_pneu_params_check.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_char_p)]
    probes = [("n_poly", 1.5), ("rod", 0.03), ("f_static", 1.0), ("b_in", 0.999), ("t_open", 0.02),
              ("dt_int", 0.5), ("x_init", -0.01), ("p2_init", -1.0), ("p_supply", 5e4), ("v_stick", 0.0)]
    for f, v in probes:
        cp = CParams(*presets()["default"].as_tuple())
        setattr(cp, f, v)
        name = ctypes.c_char_p()
        st = lib.aia_pneu_params_check(ctypes.byref(cp), ctypes.byref(name))
        try:
            presets()["default"].replace(**{f: v})
            py_bad = None
        except ConfigError as exc:
            py_bad = exc.source
        c_bad = name.value.decode() if name.value else None
        if st == 0 or c_bad != f or py_bad != f:
            print(f"check {f}={v}: C status {st} field {c_bad}, Python field {py_bad}")
            bad += 1
    print("mirror check:", "OK" if bad == 0 else f"{bad} mismatches")
    return 1 if bad else 0


def fit_percent(y: np.ndarray, yhat: np.ndarray) -> float:
    return 100.0 * (1.0 - np.linalg.norm(y - yhat) / np.linalg.norm(y - np.mean(y)))


def tf_response(num, den, u: np.ndarray, y0: float) -> np.ndarray:
    """Response (ZOH, Ts) of num/den to u, starting at rest; y0 added."""
    dnum, dden, _ = signal.cont2discrete((num, den), TS, method="zoh")
    return y0 + signal.lfilter(np.ravel(dnum), dden, u)


def _unpack(th):
    """theta -> (num, den); den = (s^2 + a1 s + a0)(s + p) with a1, a0, p > 0 (stable)."""
    a1, a0, pp = np.exp(th[3:6])
    den = np.polymul([1.0, a1, a0], [1.0, pp])
    return np.asarray(th[:3], float), den


def fit_tf(u: np.ndarray, y: np.ndarray, y0: float, n_est: int = N_EST):
    """Least-squares 3-pole/2-zero fit of (u, y - y0) on the first n_est samples.

    Output error (simulation) criterion, ZOH at Ts, stable denominator by
    construction, multi-start; returns (num, den) of the best start.
    """
    ue, ye = u[:n_est], y[:n_est]

    def resid(th):
        num, den = _unpack(th)
        return tf_response(num, den, ue, y0) - ye

    starts = []
    for a1, a0 in ((0.4088, 0.04), (0.05, 1e-4), (2.0, 1.0), (0.01, 1e-5)):
        for pp in (5.384, 1.0, 30.0):
            den = np.polymul([1.0, a1, a0], [1.0, pp])
            # numerator scaled so the initial slope matches the data's mean slope
            slope = (ye[100] - ye[0]) / (1.0 * max(abs(ue[0]), 1e-9))
            starts.append(np.r_[0.0, slope * pp, slope * pp * a0 / max(a1, 1e-6), np.log([a1, a0, pp])])
    best = None
    for th0 in starts:
        try:
            r = optimize.least_squares(resid, th0, method="lm", max_nfev=3000)
        except (ValueError, np.linalg.LinAlgError):
            continue
        if best is None or r.cost < best.cost:
            best = r
    return _unpack(best.x)


def describe(num, den) -> dict:
    poles = np.roots(den)
    zeros = np.roots(num) if abs(num[0]) > 1e-12 else np.roots(num[1:])
    dc = num[-1] / den[-1] if den[-1] != 0 else math.inf
    return {"num": np.round(num, 5).tolist(), "den": np.round(den, 5).tolist(),
            "poles": np.round(poles, 4).tolist(), "zeros": np.round(zeros, 4).tolist(),
            "dc_gain": dc}


def experiment(model: Model, p: PneumaticParams, amp: float, label: str) -> dict:
    model.init(p)
    u = np.full(N, amp)
    y = model.run(u)
    y0 = y[0]
    num, den = fit_tf(u, y, y0)
    yhat = tf_response(num, den, u, y0)
    ypaper = tf_response(PAPER_NUM, PAPER_DEN, u, y0)
    d = describe(num, den)
    num_a, den_a = fit_tf(u, y, y0, N)
    d["full"] = describe(num_a, den_a)
    d["full"]["fit"] = fit_percent(y, tf_response(num_a, den_a, u, y0))
    d.update({
        "label": label, "amp": amp,
        "fit_est": fit_percent(y[:N_EST], yhat[:N_EST]),
        "fit_val": (fit_percent(y[N_EST:], yhat[N_EST:]) if np.std(y[N_EST:]) > 1e-3 else math.nan),
        "fit_all": fit_percent(y, yhat),
        "paper_fit_to_data": fit_percent(y, ypaper),
        "y_end": y[-1], "y_at": {t: float(y[int(t / TS)]) for t in (1, 2, 5, 10, 19.99)},
        "paper_at": {t: float(ypaper[int(t / TS)]) for t in (1, 2, 5, 10, 19.99)},
        "slope_0_2s": (y[200] - y[0]) / 2.0 / amp,
    })
    return d


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--lib", default=str(ROOT / "build/double/libaiactl_core.so"))
    ap.add_argument("--preset", default="default")
    ap.add_argument("--amps", default="30,50,70")
    ap.add_argument("--x-init", type=float, default=None, help="start position, m")
    ap.add_argument("--set", action="append", default=[], help="field=value override")
    ap.add_argument("--check-mirror", action="store_true", help="compare C and Python presets and checks, then exit")
    a = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    np.seterr(all="ignore")
    model = Model(Path(a.lib))
    if a.check_mirror:
        return check_mirror(model)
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
        d = experiment(model, p, amp, a.preset)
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
