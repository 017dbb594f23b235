"""Golden vectors: step-by-step expected outputs of the C core, for target tests.

Each case is a controller configuration, a sample period and an input
sequence (r_k, y_k).  The host library steps it in float (the precision the
firmware runs) and in double; the expected u_k, K_p, K_i, K_d (gains after
step k), eta_k, flags and status of every step are written into a C header
(``static const`` arrays with exact hexadecimal literals, the configuration
as an ``aia_ctrl_config`` initialiser) that the test firmware
(embedded/golden/golden_main.c) replays on a Cortex-M3 under QEMU.

The y sequences come from the paper's closed loop (IPA plant, Eq. 1,
simulated in double with the encoder's 0.01 mm quantisation), and from
synthetic edge cases (random signals over a wide dynamic range, e exactly at
+-e_max, subnormal errors, float overflow, NaN and infinities).  The inputs
are rounded to float once; the float and the double controllers see the
same values.

Comparisons (docs/embedded.md):

- target float against host float: bit for bit (0 ulp), flags and status equal;
- host or target float against double, for cases with ``cmp_double``:
  ``max_k |x_f - x_d| <= DOUBLE_REL_BOUND * max_k |x_d| + DOUBLE_ABS_BOUND``
  per channel (u, kp, ki, kd), see :func:`double_bound_ok`;
- the fixed-point controller (cases with ``fixed``), converted from the float
  configuration by ``aia_fx_config_from_real`` on the host float build and on
  the target: u (Q16.16), K_p, K_i (Q32.32) and the flags of every step bit
  for bit against the host (integer arithmetic: no tolerance), and its
  deviation from double reported.

``python -m aiactl.embedded.golden --out golden_vectors.h [--json cases.json]``
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Collection, Sequence

import numpy as np

from .._core import Core, load
from ..controllers import AIA, PI, PID, NonlinearAIA
from .export import c_real_literal, config_initializer
from ..plants import ipa_paper
from ..simulate import Sensor, simulate
from .._toml import atomic_write_text

__all__ = [
    "GoldenCase",
    "GoldenVector",
    "default_cases",
    "closed_loop_inputs",
    "run_case",
    "run_fixed_case",
    "generate",
    "render_header",
    "write_header",
    "cases_json",
    "double_bound_ok",
    "DOUBLE_REL_BOUND",
    "DOUBLE_ABS_BOUND",
    "GV_CMP_DOUBLE",
    "GV_FIXED",
    "GV_PID",
    "GV_ADAPT",
    "main",
]

#: Relative part of the float-vs-double bound (of the channel's largest |value|).
DOUBLE_REL_BOUND = 1e-4
#: Absolute part of the float-vs-double bound.
DOUBLE_ABS_BOUND = 1e-6

GV_CMP_DOUBLE = 1
GV_FIXED = 2
GV_PID = 4
GV_ADAPT = 8

CHANNELS = ("u", "kp", "ki", "kd", "eta")


def double_bound_ok(dmax: float, scale: float) -> bool:
    """The stated float-vs-double bound: dmax <= 1e-4 scale + 1e-6."""
    return dmax <= DOUBLE_REL_BOUND * scale + DOUBLE_ABS_BOUND


@dataclass(frozen=True, eq=False)
class GoldenCase:
    """One golden vector: a controller, dt and the inputs (float32 arrays)."""

    name: str
    controller: Any
    dt: float
    r: np.ndarray
    y: np.ndarray
    description: str = ""
    cmp_double: bool = True
    fixed: bool = False

    def __post_init__(self) -> None:
        r = np.ascontiguousarray(self.r, dtype=np.float32)
        y = np.ascontiguousarray(self.y, dtype=np.float32)
        if r.shape != y.shape or r.ndim != 1 or r.size == 0:
            raise ValueError(f"{self.name}: r and y must be 1-D of the same length")
        object.__setattr__(self, "r", r)
        object.__setattr__(self, "y", y)

    @property
    def n(self) -> int:
        return int(self.r.size)

    @property
    def opts(self) -> int:
        o = GV_CMP_DOUBLE if self.cmp_double else 0
        o |= GV_FIXED if self.fixed else 0
        o |= GV_PID if self.controller.is_pid else 0
        o |= GV_ADAPT if self.controller.TYPE in ("aia", "nonlinear_aia") else 0
        return o


@dataclass(eq=False)
class GoldenVector:
    """A case with its expected outputs: ``out['float']`` and ``out['double']``
    hold arrays u, kp, ki, kd, eta, flags, status (one entry per step)."""

    case: GoldenCase
    out: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    # out['fixed'] (cases with ``fixed``): u (int32, Q16.16), kp, ki (int64, Q32.32), flags

    def float_vs_double(self) -> dict[str, dict[str, float]]:
        """Per channel: max |float - double| and max |double| over the steps."""
        f, d = self.out["float"], self.out["double"]
        res = {}
        for ch in CHANNELS:
            a = f[ch].astype(np.float64)
            b = d[ch]
            ok = np.isfinite(a) & np.isfinite(b)
            res[ch] = {
                "dmax": float(np.max(np.abs(a[ok] - b[ok]))) if ok.any() else 0.0,
                "scale": float(np.max(np.abs(b[ok]))) if ok.any() else 0.0,
            }
        return res


# ------------------------------------------------------------------ inputs

def closed_loop_inputs(controller: Any, ref: float, t_end: float, dt: float, *,
                       quantum: float = 0.01) -> tuple[np.ndarray, np.ndarray]:
    """(r, y) of the paper's closed loop: IPA plant, step to `ref`, encoder quantum (double sim)."""

    resp = simulate(ipa_paper(), controller, float(ref), t_end=t_end, dt=dt,
                    sensor=Sensor(quantum=quantum), precision="double")
    if resp.diverged:
        raise ValueError(f"closed loop diverged for {controller!r}")
    return resp.r.astype(np.float32), resp.ym.astype(np.float32)


def _inject(y: np.ndarray, at: dict[int, float]) -> np.ndarray:
    y = y.copy()
    for k, v in at.items():
        y[k] = v
    return y


def default_cases(only: Collection[str] | None = None) -> list[GoldenCase]:
    """Every controller type and safeguard, on the paper's closed loop and on edge cases.

    Parameters
    ----------
    only : collection of str, optional
        Build only the cases of these names (the closed loops of the others are not simulated).

    Returns
    -------
    list of GoldenCase

    Examples
    --------
    >>> from aiactl.embedded.golden import default_cases
    >>> [c.name for c in default_cases(only={"fx_positioning", "edge_fx_ramp"})]
    ['fx_positioning', 'edge_fx_ramp']
    """
    dt = 0.01
    T = 4.0
    base: dict[str, Any] = dict(kp=27.0, ki=3.5)
    cases: list[GoldenCase] = []

    def cl(name: str, ctrl: Any, ref: float = 10.0, *, t_end: float = T, step_dt: float = dt,
           desc: str = "", fixed: bool = False, cmp_double: bool = True,
           faults: dict[int, float] | None = None, r_faults: dict[int, float] | None = None) -> None:
        if only is not None and name not in only:
            return
        r, y = closed_loop_inputs(ctrl, ref, t_end, step_dt)
        if faults:
            y = _inject(y, faults)
        if r_faults:
            r = _inject(r, r_faults)
        cases.append(GoldenCase(name, ctrl, step_dt, r, y, desc or name, cmp_double, fixed))

    _type_cases(cl, base)

    # safeguards
    lim: dict[str, Any] = dict(u_min=-100.0, u_max=100.0)
    cl("sat_aw_none", PI(**base, **lim, antiwindup="none"), desc="output limits, no anti-windup", fixed=True)
    cl("sat_aw_cond", PI(**base, **lim, antiwindup="conditional"),
       desc="output limits, conditional integration", fixed=True)
    cl("sat_aw_backcalc", PI(**base, **lim, antiwindup="backcalc", aw_tt=0.05),
       desc="output limits, back-calculation T_t = 0.05 s")
    cl("sat_aw_backcalc_tt0", AIA(**base, **lim, antiwindup="backcalc", eta=0.01),
       desc="AIA, output limits, back-calculation T_t = dt")
    cl("slew", PI(**base, slew_rate=2000.0), desc="slew limit 2000 /s")
    cl("int_limit", PI(**base, i_term_max=2.0), desc="integral term limit 2")
    cl("gain_bounds", AIA(**base, eta=0.01, kp_max=27.5, ki_max=3.505), desc="AIA, K_p and K_i bounds hit",
       fixed=True)
    cl("leakage", AIA(**base, eta=0.01, leakage=2.0), desc="AIA, sigma-leakage 2 /s", fixed=True)
    cl("deadzone", AIA(**base, eta=0.01, adapt_deadzone=0.5), desc="AIA, adaptation dead-zone 0.5 mm",
       fixed=True)
    nan, inf = float("nan"), float("inf")
    cl("nonfinite_hold", AIA(**base, eta=0.01, fault_policy="hold"),
       faults={0: nan, 37: nan, 38: inf, 120: -inf, 121: nan, 300: inf},
       desc="AIA, NaN/+Inf/-Inf measurements (first sample too), hold policy")
    cl("nonfinite_safe", PI(**base, **lim, fault_policy="safe", u_safe=5.0),
       faults={10: inf, 11: -inf, 250: nan}, r_faults={60: nan, 61: inf},
       desc="PI with limits, non-finite r and y, safe policy u_safe = 5")
    cl("positioning", PID(**base, **lim, kd=0.8, d_filter_tau=0.02, r_rate=50.0, band=0.05, band_exit=0.2,
                          u_dz=5.0),
       desc="positioning PID: reference rate limit, dead-band with hysteresis, dead-zone compensation")
    cl("positioning_aia", AIA(**base, **lim, eta=0.01, kp_max=60.0, ki_max=10.0, band=0.05, band_exit=0.1,
                              u_dz=2.0),
       desc="AIA PI in a dead-band (adaptation held) with dead-zone compensation")
    # positioning features in fixed point too (thresholds off the 0.01 mm grid of e, see docs/embedded.md)
    pos: dict[str, Any] = dict(r_rate=20.0, band=0.055, band_exit=0.155, u_dz=2.0)
    cl("fx_positioning", PI(**base, **lim, **pos), fixed=True,
       desc="PI, rate limit, dead-band with hysteresis and dead-zone compensation (also fixed point)")
    cl("fx_positioning_aia", AIA(**base, **lim, **pos, eta=0.01, kp_max=60.0, ki_max=10.0), fixed=True,
       desc="AIA PI with every positioning feature (also fixed point)")
    cl("fx_positioning_nlaia", NonlinearAIA(**base, **lim, **pos, k_n=0.05, e_max=10.0, kp_max=150.0,
                                            ki_max=10.0, leakage=0.05), fixed=True,
       desc="nonlinear AIA PI with every positioning feature and leakage (also fixed point)")
    # the whole-stroke features: the 10 mm target beyond the usable stroke [-1, 8] (clipped to 8), braking
    # within 3 mm of its high end (|u| <= 20 towards it, held when short of the target by <= 0.5 mm there),
    # a hold that retries after 0.05 s
    stroke: dict[str, Any] = dict(r_min=-1.0, r_max=8.0, cap_zone=3.0, cap_u=20.0, band=0.055, band_exit=1.5,
                                    band_retry=0.05, cap_band=0.5)
    cl("fx_stroke", PI(**base, **lim, **stroke), fixed=True,
       desc="PI, usable stroke, braking near its end, dead-band hold with retry (also fixed point)")
    # gains scheduled on the position over the usable stroke [-1, 8] (Kp x 1 at -1 .. x 2.5 at 8) and the
    # Coulomb feed-forward sign(e) 4; the PID also schedules Kd (x 1 .. x 0.4)
    sched: dict[str, Any] = dict(r_min=-1.0, r_max=8.0, kp_far=2.5, u_ff=4.0, band=0.055, band_exit=0.305)
    cl("fx_schedule", PI(**base, **lim, **sched), fixed=True,
       desc="PI, Kp scheduled on the position, Coulomb feed-forward, dead-band (also fixed point)")
    cl("schedule_pid", PID(**base, **lim, **sched, kd=0.8, d_filter_tau=0.02, kd_far=0.4),
       desc="PID, Kp and Kd scheduled on the position, Coulomb feed-forward, dead-band")
    # the landing law (step 5d) on the usable stroke [-1, 12]: the 10 mm step is shorter than land_back, so
    # it backs off first, then approaches at the full command, slides inside 2 mm and cuts at a PWM period
    # start (4 samples); float and double may cut at different samples (a threshold), so no float-double
    # bound; not in fixed point (the fixed-point core has no landing law)
    land: dict[str, Any] = dict(r_min=-1.0, r_max=12.0, band_exit=0.2, land_zone=2.0, land_u_pos=40.0,
                                land_u_neg=35.0, land_tau_pos=0.05, land_tau_neg=0.04, land_taux_pos=0.001,
                                land_taux_neg=0.002, land_pulse_pos=0.02, land_pulse_neg=0.03, land_pwm=0.04,
                                land_tau_v=0.02, land_back=12.0, land_retry=1.0, land_stay=0.5, land_still=1.0,
                                land_wait=0.05)
    cl("landing", PI(**base, **lim, **land), cmp_double=False,
       desc="the landing law: back-off, full approach, slide, cut at a PWM period start")
    cl("slew_hold_initial", PI(**base, slew_rate=500.0, u_initial=3.0),
       faults={0: nan, 1: nan, 50: inf},
       desc="slew limit from u_initial = 3, hold on NaN at the first samples")

    cases.extend(_synthetic_cases(base, dt))
    return cases if only is None else [c for c in cases if c.name in only]


def _type_cases(cl: Callable[..., None], base: dict[str, Any]) -> None:
    """Every controller type on the paper's closed loop, added through *cl* (``default_cases``)."""
    # controller types, paper's closed loop (100 Hz, 10 mm step, 0.01 mm encoder)
    cl("pi", PI(**base), desc="PI, paper's gains", fixed=True)
    cl("pid_meas", PID(**base, kd=0.8, derivative="measurement", d_filter_tau=0.02),
       desc="PID, derivative on measurement, filter tau = 0.02 s")
    cl("pid_err_n", PID(**base, kd=0.8, derivative="error", d_filter_n=10.0),
       desc="PID, derivative on error, filter N = 10")
    cl("aia_signal", AIA(**base, reading="signal", eta=0.05), desc="AIA PI, signal reading", fixed=True)
    cl("aia_branch", AIA(**base, reading="branch", eta=0.01), desc="AIA PI, branch reading", fixed=True)
    cl("aia_pid", AIA(**base, structure="pid", kd=0.8, d_filter_tau=0.02, eta=0.01),
       desc="AIA PID, branch reading")
    cl("nlaia_emax", NonlinearAIA(**base, k_n=0.05, e_max=5.0, clip="emax"),
       desc="nonlinear AIA PI, clip rule emax (eta clipped while |e| > 5)", fixed=True)
    cl("nlaia_sqrt_emax", NonlinearAIA(**base, k_n=0.05, e_max=4.0, clip="sqrt_emax"),
       desc="nonlinear AIA PI, the paper's sqrt(e_max) clip rule", fixed=True)
    cl("nlaia_pid", NonlinearAIA(**base, k_n=0.05, e_max=10.0, structure="pid", kd=0.8, d_filter_tau=0.02,
                                 reading="signal", kd_min=0.0, kd_max=2.0),
       desc="nonlinear AIA PID, signal reading, K_d bounded to [0, 2]")
    cl("pi_dt_1ms", PI(**base), t_end=1.0, step_dt=0.001, desc="PI at 1 kHz", fixed=True)
    cl("nlaia_large_error", NonlinearAIA(**base, k_n=0.05, e_max=10.0, u_min=-1000.0, u_max=1000.0,
                                         kp_max=200.0, ki_max=20.0),
       ref=100.0, desc="nonlinear AIA, 100 mm step: eta clipped, output and gain bounds hit", fixed=True)


def _synthetic_cases(base: dict[str, Any], dt: float) -> list[GoldenCase]:
    """Synthetic edge cases: random r and y over six decades, e around e_max, the positioning
    thresholds, subnormal and overflowing values."""
    cases: list[GoldenCase] = []
    rng = np.random.default_rng(20240611)
    n = 400
    mag = 10.0 ** rng.uniform(-3, 3, n)
    r = (np.round(rng.uniform(-1, 1, n)) * mag).astype(np.float32)
    y = (rng.standard_normal(n) * 10.0 ** rng.uniform(-3, 2, n)).astype(np.float32)
    r[::17] = y[::17]  # e exactly 0
    cases.append(GoldenCase(
        "edge_random_all", AIA(**base, structure="pid", kd=0.3, d_filter_tau=0.05, eta=1e-4,
                               u_min=-500.0, u_max=800.0, slew_rate=5e4, i_term_max=300.0,
                               kp_min=20.0, kp_max=40.0, ki_min=3.0, ki_max=4.0, kd_min=0.0,
                               kd_max=1.0, leakage=0.3, adapt_deadzone=0.05),
        dt, r, y, "AIA PID with every safeguard, random r and y over six decades"))
    for clip, emax in (("emax", 2.0), ("sqrt_emax", 2.0)):
        e32 = np.float32(emax)
        es = [0.0, emax, -emax, float(np.nextafter(e32, np.float32(10))), float(np.nextafter(e32, np.float32(0))),
              -float(np.nextafter(e32, np.float32(10))), 1e-7, -1e-7, 3.9, -3.9, 50.0, -50.0]
        e = np.array([es[k % len(es)] for k in range(240)], dtype=np.float32)
        rr = np.full(e.size, 5.0, dtype=np.float32)
        yy = (rr - e).astype(np.float32)
        # r - y must give e exactly in float: choose y = r - e only where exact, else r = e, y = 0
        bad = (rr.astype(np.float32) - yy) != e
        rr[bad], yy[bad] = e[bad], 0.0
        cases.append(GoldenCase(
            f"edge_emax_{clip}", NonlinearAIA(**base, k_n=0.4, e_max=emax, clip=clip, kp_min=0.0, kp_max=100.0,
                                              ki_min=0.0, ki_max=10.0),
            dt, rr, yy, f"nonlinear AIA, e at and around +-e_max, clip rule {clip}", cmp_double=True, fixed=True))
    cases.extend(_positioning_edge_cases(base))
    tiny = np.array([1e-38, -1e-38, 1e-40, -1e-42, 1.4e-45, 0.0, 3e-39, -2e-44], dtype=np.float32)
    yt = np.tile(tiny, 30)
    cases.append(GoldenCase("edge_subnormal", AIA(kp=1e-3, ki=1e-3, eta=1e-3, reading="signal"), dt,
                            np.zeros_like(yt), yt, "AIA with subnormal errors and products"))
    big = np.array([1e18, -1e18, 3e30, -3e30, 1e37, 1e38, -1e38, 2e38], dtype=np.float32)
    yb = np.tile(big, 12)
    cases.append(GoldenCase("edge_overflow", AIA(kp=1e3, ki=1e4, eta=1e6, reading="branch"), dt,
                            np.zeros_like(yb), yb, "AIA overflowing float: rejected gain updates, internal overflow "
                            "handled as a fault", cmp_double=False))
    return cases


def _positioning_edge_cases(base: dict[str, Any]) -> list[GoldenCase]:
    """The band's thresholds hit exactly, the dead-zone offset at the limits and near 0, and a ramp of
    less than one Q16.16 LSB per sample (decisions at exact thresholds: no double comparison)."""
    dt = 0.01
    band, bexit = 0.125, 0.25
    lsb = 2.0 ** -16
    es = [1.0, band, -band, bexit, -bexit, bexit + lsb, band + lsb, band, 0.0, -bexit - lsb, 0.5, -band,
          30.0, -30.0, lsb, -lsb, 0.0, 2.0]
    e = np.array([es[k % len(es)] for k in range(360)], dtype=np.float32)
    r = np.repeat(np.array([0.0, 7.5, -3.25, 12.0], dtype=np.float32), 90)
    y = (r - e).astype(np.float32)
    band_case = GoldenCase(
        "edge_fx_band", AIA(**base, eta=0.02, u_min=-100.0, u_max=100.0, kp_max=40.0, ki_max=5.0,
                            band=band, band_exit=bexit, u_dz=1.5, adapt_deadzone=0.0625),
        dt, r, y, "AIA PI, e exactly at band and band_exit and one LSB beyond, dead-zone offset at the limits",
        cmp_double=False, fixed=True)
    n = 400
    rr = np.where(np.arange(n) < 150, np.float32(5e-4), np.float32(-5e-4)).astype(np.float32)
    yy = (rr - np.float32(5e-5)).astype(np.float32)  # |e| <= band during the ramps too: held only on arrival
    ramp_case = GoldenCase(
        "edge_fx_ramp", PI(kp=1000.0, ki=0.0, r_rate=5e-4, band=1e-4, band_exit=3e-4), dt, rr, yy,
        "PI, reference ramps of 0.33 Q16.16 LSB per sample (5e-4 /s at 100 Hz), the band entered on arrival",
        cmp_double=False, fixed=True)
    return [band_case, ramp_case]


# ------------------------------------------------------------------ running

def run_case(case: GoldenCase, core: Core) -> dict[str, np.ndarray]:
    """Step the case through `core`; arrays u, kp, ki, kd, eta (core's dtype), flags, status."""
    ffi, lib = core.ffi, core.lib
    cfg = case.controller.c_config(case.dt, core)
    c = ffi.new("aia_ctrl *")
    st = lib.aia_ctrl_init(c, cfg)
    if st != 0:
        raise ValueError(f"{case.name}: aia_ctrl_init: {core.message(st)}")
    n = case.n
    out = {ch: np.empty(n, dtype=core.dtype) for ch in CHANNELS}
    out["flags"] = np.empty(n, dtype=np.uint16)
    out["status"] = np.empty(n, dtype=np.int8)
    u = ffi.new(f"{core.real} *")
    r = case.r.astype(core.dtype)
    y = case.y.astype(core.dtype)
    for k in range(n):
        st = lib.aia_ctrl_step(c, float(r[k]), float(y[k]), u)
        out["status"][k] = st
        out["u"][k] = u[0]
        out["kp"][k] = c.kp
        out["ki"][k] = c.ki
        out["kd"][k] = c.kd
        out["eta"][k] = c.eta
        out["flags"][k] = c.flags
    return out


def run_fixed_case(case: GoldenCase, core: Core) -> dict[str, np.ndarray]:
    """Step the case through the fixed-point controller of `core` (configuration converted from
    `core`'s precision by ``aia_fx_config_from_real``, inputs by ``aia_fx_from_real``); arrays u
    (int32, Q16.16), kp, ki (int64, Q32.32), flags (uint16), one entry per step.

    Parameters
    ----------
    case : GoldenCase
        A case the fixed-point core implements (``case.fixed``).
    core : aiactl._core.Core
        The build of the C core (the firmware's: float).

    Returns
    -------
    dict of str to numpy.ndarray

    Examples
    --------
    >>> from aiactl import PI
    >>> from aiactl._core import load
    >>> from aiactl.embedded.golden import GoldenCase, run_fixed_case
    >>> case = GoldenCase("band", PI(kp=2.0, ki=1.0, band=0.125), 0.01, [1.0, 1.0], [0.0, 0.9375])
    >>> out = run_fixed_case(case, load("float"))
    >>> [int(u) for u in out["u"]], [int(f) for f in out["flags"]]   # 2 e + I (Q16.16), then held
    ([131727, 655], [0, 1024])
    """
    ffi, lib = core.ffi, core.lib
    fcfg = ffi.new("aia_fx_config *")
    st = lib.aia_fx_config_from_real(fcfg, case.controller.c_config(case.dt, core))
    if st != 0:
        raise ValueError(f"{case.name}: aia_fx_config_from_real: {core.message(st)}")
    c = ffi.new("aia_fx_ctrl *")
    st = lib.aia_fx_init(c, fcfg)
    if st != 0:
        raise ValueError(f"{case.name}: aia_fx_init: {core.message(st)}")
    n = case.n
    out: dict[str, np.ndarray] = {"u": np.empty(n, dtype=np.int32), "kp": np.empty(n, dtype=np.int64), "ki": np.empty(n, dtype=np.int64),
           "flags": np.empty(n, dtype=np.uint16)}
    u = ffi.new("int32_t *")
    r = case.r.astype(core.dtype)
    y = case.y.astype(core.dtype)
    for k in range(n):
        lib.aia_fx_step(c, lib.aia_fx_from_real(float(r[k])), lib.aia_fx_from_real(float(y[k])), u)
        out["u"][k] = u[0]
        out["kp"][k] = c.kp
        out["ki"][k] = c.ki
        out["flags"][k] = c.flags
    return out


def generate(cases: Sequence[GoldenCase] | None = None, *, core_float: Core | None = None,
             core_double: Core | None = None) -> list[GoldenVector]:
    """Run every case in float and double (default: the package's C core)."""
    cases = default_cases() if cases is None else list(cases)
    cf = core_float or load("float")
    cd = core_double or load("double")
    if cf.precision != "float" or cd.precision != "double":
        raise ValueError("core_float must be a float build and core_double a double build")
    vecs = [GoldenVector(c, {"float": run_case(c, cf), "double": run_case(c, cd)}) for c in cases]
    for v in vecs:
        if v.case.fixed:
            v.out["fixed"] = run_fixed_case(v.case, cf)
    return vecs


# ------------------------------------------------------------------ header

def _array(ctype: str, name: str, values: Any, fmt: Any, per_line: int = 6) -> str:
    items = [fmt(v) for v in values]
    lines = [", ".join(items[i:i + per_line]) for i in range(0, len(items), per_line)]
    return f"static const {ctype} {name}[{len(items)}] = {{\n    " + ",\n    ".join(lines) + "\n};\n"


def _f32(v: Any) -> str:
    return c_real_literal(float(v), "float")


def _f64(v: Any) -> str:
    return c_real_literal(float(v), "double")


def render_header(vectors: Sequence[GoldenVector], core_float: Core | None = None) -> str:
    """The golden-vector header (needs embedded/golden/golden_types.h and AIA_USE_FLOAT=1)."""
    cf = core_float or load("float")
    parts = [
        "/* Golden vectors generated by aiactl.embedded.golden (python -m aiactl.embedded.golden); do not edit.\n"
        " * Expected outputs of the host C core in float (bit for bit) and double. */\n",
        "#ifndef AIACTL_GOLDEN_VECTORS_H\n#define AIACTL_GOLDEN_VECTORS_H\n\n",
        "#include <math.h>\n#include <stdint.h>\n#include \"golden_types.h\"\n\n",
        "#if !AIA_REAL_IS_FLOAT && !defined(GV_ALLOW_DOUBLE)\n#error \"the golden vectors are for the float build (AIA_USE_FLOAT=1)\"\n#endif\n\n",
    ]
    entries = []
    for i, v in enumerate(vectors):
        c = v.case
        f, d = v.out["float"], v.out["double"]
        p = f"gv{i}_"
        parts.append(f"/* {i}: {c.name}: {c.description} */\n")
        parts.append(_array("float", p + "r", c.r, _f32))
        parts.append(_array("float", p + "y", c.y, _f32))
        for ch in CHANNELS:
            if (ch == "kd" and not c.opts & GV_PID) or (ch == "eta" and not c.opts & GV_ADAPT):
                continue
            parts.append(_array("float", p + ch, f[ch], _f32))
        parts.append(_array("unsigned short", p + "flags", f["flags"], lambda x: f"0x{int(x):04x}", 10))
        parts.append(_array("signed char", p + "status", f["status"], lambda x: str(int(x)), 20))
        for ch in ("u", "kp", "ki", "kd"):
            if ch == "kd" and not c.opts & GV_PID:
                continue
            parts.append(_array("double", p + ch + "_d", d[ch], _f64, 4))
        fx = v.out.get("fixed")
        if fx is not None:
            parts.append(_array("int32_t", p + "fx_u", fx["u"], lambda x: f"INT32_C({int(x)})", 6))
            for ch in ("kp", "ki"):
                parts.append(_array("int64_t", p + "fx_" + ch, fx[ch], lambda x: f"INT64_C({int(x)})", 4))
            parts.append(_array("unsigned short", p + "fx_flags", fx["flags"], lambda x: f"0x{int(x):04x}", 10))
        parts.append("\n")
        cfg = c.controller.c_config(c.dt, cf)
        init = config_initializer(cfg, cf, style="float", indent="        ")

        def ref(ch: str, suffix: str = "") -> str:
            need = {"kd": GV_PID, "eta": GV_ADAPT}.get(ch, 0)
            return "NULL" if need and not c.opts & need else f"{p}{ch}{suffix}"

        entries.append(
            f"    {{ \"{c.name}\", {c.opts}u, {c.n}u,\n      {{\n{init}\n      }},\n"
            f"      {p}r, {p}y, {p}u, {p}kp, {p}ki, {ref('kd')}, {ref('eta')}, {p}flags, {p}status,\n"
            f"      {p}u_d, {p}kp_d, {p}ki_d, {ref('kd', '_d')},\n"
            + (f"      {p}fx_u, {p}fx_kp, {p}fx_ki, {p}fx_flags }}" if fx is not None else
               "      NULL, NULL, NULL, NULL }")
        )
    parts.append("static const gv_case gv_cases[] = {\n" + ",\n".join(entries) + "\n};\n")
    parts.append(f"#define GV_N_CASES {len(vectors)}u\n\n#endif /* AIACTL_GOLDEN_VECTORS_H */\n")
    return "".join(parts)


def write_header(vectors: Sequence[GoldenVector], path: str | Path, core_float: Core | None = None) -> Path:
    """Write :func:`render_header` atomically."""
    return atomic_write_text(path, render_header(vectors, core_float))


def cases_json(vectors: Sequence[GoldenVector]) -> dict[str, Any]:
    """Case metadata and the host float-vs-double figures."""
    out = []
    for v in vectors:
        c = v.case
        fvd = v.float_vs_double()
        out.append({
            "name": c.name, "description": c.description, "n": c.n, "dt": c.dt, "type": c.controller.TYPE,
            "cmp_double": c.cmp_double, "fixed": c.fixed, "opts": c.opts,
            "host_float_vs_double": fvd,
            "host_within_bound": all(double_bound_ok(fvd[ch]["dmax"], fvd[ch]["scale"])
                                     for ch in ("u", "kp", "ki", "kd")) if c.cmp_double else None,
            "config": c.controller.to_toml_table(),
        })
    return {"double_bound": {"rel": DOUBLE_REL_BOUND, "abs": DOUBLE_ABS_BOUND,
                             "rule": "max|x_f - x_d| <= rel * max|x_d| + abs, per channel u, kp, ki, kd"},
            "cases": out}


def main(argv: Sequence[str] | None = None, *, core_float: Core | None = None,
         core_double: Core | None = None) -> int:
    """``python -m aiactl.embedded.golden --out golden_vectors.h [--json cases.json]``."""
    ap = argparse.ArgumentParser(prog="python -m aiactl.embedded.golden", description="Write the golden-vector C header.")
    ap.add_argument("--out", required=True, help="header to write")
    ap.add_argument("--json", default=None, help="also write case metadata and float-vs-double figures")
    a = ap.parse_args(argv)
    vecs = generate(core_float=core_float, core_double=core_double)
    write_header(vecs, a.out, core_float)
    if a.json:
        doc = cases_json(vecs)
        text = json.dumps(_clean(doc), indent=1)
        atomic_write_text(a.json, text + "\n")
    print(f"golden: {len(vecs)} cases, {sum(v.case.n for v in vecs)} steps -> {a.out}")
    return 0


def _clean(o: Any) -> Any:
    """JSON-safe copy: non-finite floats as strings."""
    if isinstance(o, dict):
        return {k: _clean(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_clean(v) for v in o]
    if isinstance(o, float) and not math.isfinite(o):
        return "nan" if math.isnan(o) else ("inf" if o > 0 else "-inf")
    if isinstance(o, (np.floating, np.integer)):
        return _clean(o.item())
    return o


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
