"""The C summary's positioning figures (aia_sim.h, opts.pos): analytic cases, and a cross-check
against the trace-based computation the robust tuning used before (kept here as the reference)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from aiactl import PI, simulate_batch
from aiactl.errors import ConfigError
from aiactl.pneumatic import pneumatic_plant
from aiactl.plants import TransferFunction
from aiactl.references import Step
from aiactl.simulate import POSITIONING_FIELDS, Positioning
from aiactl.tune import physics
from aiactl.tune.robust import (BAND_FLOOR, BAND_FRACTION, LOAD_RECOVER, LOAD_TOL, OS_FLOOR, OS_FRACTION,
                                ScenarioSpread, check_disjoint, positioning_metrics, quantiles, run_scenarios,
                                travel_time)


def _reference_figures(y: np.ndarray, u: np.ndarray, t: np.ndarray, scenarios, t_travel: np.ndarray,
                       ess_window: float, u_open: float = 20.0) -> dict[str, np.ndarray]:
    """The figures from the traces, as aiactl.tune.robust computed them before the C summary did."""
    n_runs = y.shape[0]
    reps = n_runs // len(scenarios)
    r0 = np.tile(np.array([s.reference.initial for s in scenarios]), reps)
    r1 = np.tile(np.array([s.reference.final for s in scenarios]), reps)
    t_load = np.tile(np.array([s.load_time for s in scenarios]), reps)
    strokes = np.tile(np.array([s.plant.params.stroke * 1e3 for s in scenarios]), reps)
    dt = float(t[1] - t[0])
    out = {k: np.full(n_runs, np.nan) for k in ("ss", "pp", "os_mm", "ts_w", "load_err", "load_rec", "rev")}
    opens = np.where(np.abs(u) >= u_open, np.sign(u), 0.0)
    for i in range(n_runs):
        nz = opens[i][opens[i] != 0]
        out["rev"][i] = np.count_nonzero(np.diff(nz)) / max(t[-1], dt)
        t_end_i = min(float(t[-1]), float(t_load[i]) - 1e-9)
        pre = t <= t_end_i + 1e-12
        yl = y[i, pre & (t >= t_end_i - ess_window + 1e-9)]
        out["ss"][i] = np.mean(np.abs(r1[i] - yl))
        out["pp"][i] = np.max(yl) - np.min(yl)
        step = r1[i] - r0[i]
        sgn = 1.0 if step >= 0 else -1.0
        yp = y[i, pre]
        out["os_mm"][i] = max(0.0, float(np.max(sgn * (yp - r1[i]))))
        band = max(BAND_FRACTION * abs(step), BAND_FLOOR)
        out_band = np.abs(yp - r1[i]) > band
        if out_band[-1]:
            out["ts_w"][i] = np.nan
        else:
            j = np.flatnonzero(out_band)
            out["ts_w"][i] = float(t[j[-1] + 1]) if j.size else 0.0
        if np.isfinite(t_load[i]) and t_load[i] < t[-1]:
            post = t >= t_load[i] + LOAD_RECOVER - 1e-9
            e_post = np.abs(y[i, t >= t_load[i] - 1e-9] - r1[i])
            out["load_err"][i] = float(np.max(np.abs(y[i, post] - r1[i])))
            out_tol = e_post > LOAD_TOL
            j = np.flatnonzero(out_tol)
            out["load_rec"][i] = np.inf if out_tol[-1] else (float((j[-1] + 1) * dt) if j.size else 0.0)
    allow = np.maximum(OS_FRACTION * np.abs(r1 - r0), OS_FLOOR)
    out["os_excess"] = np.maximum(0.0, out["os_mm"] - allow)
    out["contact"] = (np.nanmin(y, axis=1) <= 1e-6) | (np.nanmax(y, axis=1) >= strokes - 1e-6)
    return out


@pytest.mark.parametrize("precision", ["double", "float"])
def test_c_positioning_figures_equal_the_trace_computation(precision: str) -> None:
    # whole-stroke scenarios (small steps, near-cap targets, load steps at 2 s), 3 s runs
    plant = pneumatic_plant()
    spread = ScenarioSpread(n=10, seed=2221, small_fraction=0.35, cap_fraction=0.35, load_fraction=0.4,
                            load_time=2.0)
    sc = spread.draw(plant)
    assert any(s.has_load_step for s in sc) and not all(s.has_load_step for s in sc)
    # and a move to 1 mm from the cap end: the stiff P controller below runs into the stop
    plain = next(s for s in sc if not s.has_load_step)
    sc = sc + (dataclasses.replace(plain, reference=Step(initial=61.0, final=1.0)),)
    cfgs = [physics.STROKE_FAMILIES["stroke_pid"][0], PI(kp=200.0, ki=0.0, u_min=-100, u_max=100)]
    summary, y, u, t = run_scenarios(cfgs, sc, 3.0, 1e-3, precision, ess_window=1.0)
    tt = np.linspace(0.2, 0.8, len(sc))
    m = positioning_metrics(summary, t, sc, tt)
    ref = _reference_figures(y.astype(float), u.astype(float), t, sc, tt, 1.0)
    tol = dict(rel=1e-9, abs=1e-9) if precision == "double" else dict(rel=1e-5, abs=2e-5)
    assert m["hunt_mean_abs_e"] == pytest.approx(ref["ss"], **tol)
    assert m["hunt_pp"] == pytest.approx(ref["pp"], **tol)
    assert m["overshoot_mm"] == pytest.approx(ref["os_mm"], **tol)
    assert m["overshoot_excess"] == pytest.approx(ref["os_excess"], **tol)
    assert m["valve_reversals"] == pytest.approx(ref["rev"], **tol)
    assert np.array_equal(np.isnan(m["settling_time_w"]), np.isnan(ref["ts_w"]))
    assert m["settling_time_w"] == pytest.approx(ref["ts_w"], nan_ok=True, **tol)
    assert m["settle_ratio_w"] == pytest.approx(ref["ts_w"] / np.tile(tt, 2), nan_ok=True, **tol)
    assert m["load_err"] == pytest.approx(ref["load_err"], nan_ok=True, **tol)
    assert m["load_recovery"] == pytest.approx(ref["load_rec"], nan_ok=True, **tol)
    assert np.array_equal(m["stop_contact"], ref["contact"])
    assert m["stop_contact"].any() and not m["stop_contact"].all()   # the stiff P finds a stop
    assert np.isfinite(ref["load_err"]).sum() >= 2
    # a run alone (aia_sim_run) gives the bits it gets in the batch (the pneumatic lanes)
    for i in (0, len(sc) - 1):
        alone, _, _, _ = run_scenarios(cfgs[:1], sc[i:i + 1], 3.0, 1e-3, precision, ess_window=1.0, traces=False,
                                       workers=1)
        for k in POSITIONING_FIELDS + ("hunt_pp", "hunt_mean_abs_e"):
            assert np.array_equal(alone[k], summary[k][i:i + 1], equal_nan=True), k
    # the travel time from the C summary's first arrival equals the trace's
    bang = PI(kp=1e9, ki=0.0, u_min=-100.0, u_max=100.0)
    plain = [s for s in sc if not s.has_load_step]
    _, yb, _, tb = run_scenarios([bang], plain, 2.0, 1e-3, precision)
    first = [tb[int(np.argmax(np.sign(s.step) * (yb[i] - s.reference.final) >= 0))] for i, s in enumerate(plain)]
    assert travel_time(plain, t_max=2.0, precision=precision) == pytest.approx(first, abs=1e-12 if precision == "double" else 1e-6)


def _alternating(pos: Positioning, t_end: float = 0.1, r: float = 1.0, precision: str = "double"):
    """y_k = u_{k-1} (a static unit gain: the output at t_k sees the input held since t_{k-1}) under u = r - y: y = 0, r, 0, r, ..."""
    plant = TransferFunction([1.0], [1.0])
    return simulate_batch(plant, PI(kp=1.0, ki=0.0), Step(initial=0.0, final=r), t_end, 1e-3, traces=True,
                          positioning=pos, hunting=True, precision=precision)


@pytest.mark.parametrize("precision", ["double", "float"])
def test_analytic_limit_cycle(precision: str) -> None:
    # y alternates 0, 1, 0, 1 ... (101 samples over 0..0.1 s), e = 1, 0, 1, 0 ..., u = e
    res = _alternating(Positioning(window=0.05, stop_hi=1.0, u_open=0.5, settle_floor=0.05, os_floor=0.05),
                       precision=precision)
    y = res.traces["y"][0]
    assert np.array_equal(y, np.arange(101) % 2)
    s = {k: v[0] for k, v in res.summary.items()}
    assert s["hunt_pp"] == 1.0                       # window 0.05 s: samples 51..100
    assert s["hunt_mean_abs_e"] == 25 / 50           # 25 of them at y = 0
    assert s["overshoot_abs"] == 0.0 and s["overshoot_excess"] == 0.0
    assert math.isnan(s["settling_time_w"])          # out of the band at the last positioning sample
    assert s["t_arrive"] == pytest.approx(1e-3, rel=1e-6)  # y_1 = r
    assert s["n_stop"] == 50                         # y >= stop_hi at the odd samples
    assert s["n_valve_reversals"] == 0               # every opening command is positive
    assert math.isnan(s["load_err"]) and math.isnan(s["load_recovery"])
    # a load step at 0.06 s: the window is the 0.05 s before it (samples 10..59); load figures after it
    res = _alternating(Positioning(window=0.05, load_time=0.06, load_tol=0.5, load_settle=0.01), precision=precision)
    s = {k: v[0] for k, v in res.summary.items()}
    assert s["hunt_mean_abs_e"] == 25 / 50           # samples 10..59: the even ones, 25, at e = 1
    assert s["load_err"] == 1.0                      # |e| = 1 at the even samples from 70 on
    assert math.isinf(s["load_recovery"])            # sample 100 is out of the 0.5 band
    assert s["n_stop"] == 0
    q = quantiles({"load_recovery": res.summary["load_recovery"], "stop_contact": res.summary["n_stop"] > 0})
    assert math.isinf(q["load_recovery"]["max"]) and q["stop_contact"] == {"count": 0.0}


@pytest.mark.parametrize("precision", ["double", "float"])
def test_analytic_overshoot_settling_and_reversals(precision: str) -> None:
    # y_k = 2 u_{k-1}, u = clip(0.75 e, +-0.8), 0 -> 1: y = 0, 1.5, -0.75, 1.6, -0.9, 1.6, -0.9 ...
    plant = TransferFunction([2.0], [1.0])
    res = simulate_batch(plant, PI(kp=0.75, ki=0.0, u_min=-0.8, u_max=0.8), Step(initial=0.0, final=1.0), 0.02,
                         1e-3, traces=True, precision=precision, positioning=Positioning(window=0.01, u_open=0.4, os_fraction=0.1,
                                                                    os_floor=0.05, settle_floor=0.05))
    y = res.traces["y"][0]
    assert y[:5] == pytest.approx([0.0, 1.5, -0.75, 1.6, -0.9])
    s = {k: v[0] for k, v in res.summary.items()}
    assert s["overshoot_abs"] == pytest.approx(0.6)
    assert s["overshoot_excess"] == pytest.approx(0.5)          # beyond max(0.1 x 1, 0.05)
    # opening commands 0.75, (-0.375 below u_open), 0.8, -0.45, 0.8, -0.45 ...: a reversal at every one from k = 3
    assert s["n_valve_reversals"] == 20 - 2
    assert math.isnan(s["settling_time_w"]) and s["t_arrive"] == pytest.approx(1e-3, rel=1e-6)
    # a run that stops short: a slow P loop on the static plant converges to y* = 0.4 (1 - y*)
    res = simulate_batch(plant, PI(kp=0.2, ki=0.0), Step(initial=0.0, final=1.0), 0.05, 1e-3, traces=True,
                         positioning=Positioning(window=0.01, settle_floor=0.05), precision=precision)
    y, s = res.traces["y"][0], {k: v[0] for k, v in res.summary.items()}
    final = 0.4 / 1.4                                           # y* = 0.4 (1 - y*): never reaches r = 1
    assert y[-1] == pytest.approx(final, rel=1e-6)
    assert math.isnan(s["t_arrive"]) and s["overshoot_abs"] == 0.0
    assert s["hunt_mean_abs_e"] == pytest.approx(1 - final, rel=1e-6)
    assert math.isnan(s["settling_time_w"])                     # 0.71 from r, outside any band


def test_positioning_fields_match_the_c_struct_and_are_refused_when_bad() -> None:
    from aiactl._core import load
    names = [n for n, _ in load("double").ffi.typeof("aia_summary").fields]
    assert names[-len(POSITIONING_FIELDS):] == list(POSITIONING_FIELDS)
    res = simulate_batch(pneumatic_plant(), PI(kp=2.0, ki=0.5, u_min=-100, u_max=100), Step(initial=20.0, final=30.0),
                         0.2, 1e-3)
    assert not set(POSITIONING_FIELDS) & set(res.summary)       # only on request
    with pytest.raises(ConfigError, match="positioning"):
        _alternating(Positioning(window=-1.0))
    with pytest.raises(ConfigError, match="u_open"):
        _alternating(Positioning(u_open=math.nan))


def test_heldout_and_tuning_sets_of_the_cross_check_are_disjoint() -> None:
    plant = pneumatic_plant()
    check_disjoint(ScenarioSpread(n=10, seed=2221, small_fraction=0.35, cap_fraction=0.35, load_fraction=0.4,
                                  load_time=2.0).draw(plant), physics.STROKE_TUNING_SPREAD.draw(plant))


def test_fixed_point_runs_have_the_same_figures_from_their_traces() -> None:
    # aia_sim_run_fx (the fixed-point controller) computes the summary from its trace: the same figures
    from aiactl.tune.robust import positioning_of
    plant = pneumatic_plant()
    sc = ScenarioSpread(n=3, seed=2223, small_fraction=0.5, load_fraction=0.5, load_time=1.5).draw(plant)
    pi = physics.STROKE_FAMILIES["stroke_pi"][0]
    res = simulate_batch([s.plant for s in sc], pi, [s.reference for s in sc], 2.5, 1e-3,
                         sensor=[s.sensor for s in sc], traces=True, fixed=True,
                         positioning=[positioning_of(s, 1.0) for s in sc])
    ref = _reference_figures(res.traces["y"].astype(float), res.traces["u"].astype(float), res.t, sc,
                             np.ones(len(sc)), 1.0)
    assert res.summary["hunt_mean_abs_e"] == pytest.approx(ref["ss"], rel=1e-9, abs=1e-12)
    assert res.summary["overshoot_excess"] == pytest.approx(ref["os_excess"], rel=1e-9, abs=1e-12)
    assert res.summary["settling_time_w"] == pytest.approx(ref["ts_w"], nan_ok=True, abs=1e-12)
    assert res.summary["load_err"] == pytest.approx(ref["load_err"], nan_ok=True, rel=1e-9)
    assert res.summary["n_valve_reversals"] / 2.5 == pytest.approx(ref["rev"])
