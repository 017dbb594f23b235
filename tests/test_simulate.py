"""Closed-loop simulation: independent cross-checks, bit-for-bit agreement of the three paths."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal

from aiactl import (AIA, PI, PID, Controller, MultiStep, NonlinearAIA, Ramp, Sensor, Sine, Step,
                    StateSpace, TransferFunction, ipa_paper, simulate, simulate_batch)
from aiactl.cli import main
from aiactl.errors import ConfigError

G = ipa_paper()


def independent_pi_loop(kp: float, ki: float, dt: float, n: int, r: float) -> np.ndarray:
    """PI (rectangle rule incl. the current sample) on the ZOH plant, as one LTI system via dlsim."""
    A, B, C, D = scipy.signal.tf2ss(G.num, G.den)
    Ad, Bd, Cd, _, _ = scipy.signal.cont2discrete((A, B, C, D), dt, method="zoh")
    nx = Ad.shape[0]
    k = kp + ki * dt
    Acl = np.zeros((nx + 1, nx + 1))
    Acl[:nx, :nx] = Ad - k * Bd @ Cd
    Acl[:nx, nx:] = ki * Bd
    Acl[nx:, :nx] = -dt * Cd
    Acl[nx, nx] = 1.0
    Bcl = np.vstack([k * Bd, [[dt]]])
    Ccl = np.hstack([Cd, [[0.0]]])
    _, y, _ = scipy.signal.dlsim((Acl, Bcl, Ccl, np.zeros((1, 1)), dt), np.full(n, r))
    return y.ravel()


def test_pi_loop_matches_independent_discrete_closed_loop():
    dt, n = 1e-3, 5001
    resp = simulate(G, PI(kp=27, ki=3.5), 100.0, t_end=(n - 1) * dt, dt=dt)
    ref = independent_pi_loop(27.0, 3.5, dt, n, 100.0)
    np.testing.assert_allclose(resp.y, ref, rtol=1e-9, atol=1e-9 * 100)


def test_pi_overshoot_matches_exact_continuous_loop():
    # continuous closed loop T = C G / (1 + C G), C = (Kp s + Ki) / s
    num = np.polymul([27.0, 3.5], G.num)
    den = np.polyadd(np.polymul([1.0, 0.0], G.den), num)
    t = np.linspace(0, 5, 500001)
    _, y = scipy.signal.step((num, den), T=t)
    final = 100.0  # integral action: zero steady-state error
    os_exact = 100 * (100 * y.max() - final) / final
    assert os_exact == pytest.approx(6.61, abs=0.01)
    resp = simulate(G, PI(kp=27, ki=3.5), 100.0, t_end=5.0, dt=1e-4)
    assert abs(resp.metrics().overshoot - os_exact) < 0.05


CONTROLLERS = [
    PI(kp=27, ki=3.5),
    PID(kp=27, ki=3.5, kd=0.5, d_filter_tau=0.005),
    AIA(eta=0.01, reading="branch"),
    AIA(eta=0.01, reading="signal", structure="pid", kd=0.1, d_filter_tau=0.01),
    NonlinearAIA(k_n=0.02, e_max=50, reading="signal"),
    NonlinearAIA(k_n=0.05, e_max=30, clip="sqrt_emax", reading="signal", u_min=-100, u_max=100,
                 kp_max=200, leakage=0.1, adapt_deadzone=0.05),
    PI(kp=27, ki=3.5, u_min=-100, u_max=100, antiwindup="backcalc", slew_rate=5000),
]


@pytest.mark.parametrize("cfg", CONTROLLERS, ids=lambda c: c.TYPE)
@pytest.mark.parametrize("precision", ["double", "float"])
def test_stepping_object_simulate_and_batch_agree_bit_for_bit(cfg, precision):
    dt, t_end = 1e-3, 2.0
    sensor = Sensor(quantum=0.01, noise_std=0.005, seed=7)
    resp = simulate(G, cfg, 100.0, t_end, dt, sensor=sensor, precision=precision)
    assert not resp.diverged
    batch = simulate_batch(G, [PI(), cfg, PI(kp=5, ki=1)], 100.0, t_end, dt, sensor=sensor,
                           precision=precision, traces=True)
    b = batch.response(1)
    for name in ("y", "ym", "u", "kp", "ki", "kd", "eta", "i_term", "flags"):
        np.testing.assert_array_equal(getattr(resp, name), getattr(b, name), err_msg=name)
    # the stepping object, fed the same measurements, gives the same outputs
    ctl = Controller(cfg, dt, precision=precision)
    u = np.array([ctl.step(r, ym) for r, ym in zip(resp.r, resp.ym)], dtype=resp.u.dtype)
    np.testing.assert_array_equal(u, resp.u)
    assert ctl.gains == (float(resp.kp[-1]), float(resp.ki[-1]), float(resp.kd[-1]))


def test_float_build_close_to_double():
    cfg = NonlinearAIA(k_n=0.02, e_max=50, reading="signal")
    d = simulate(G, cfg, 100.0, 2.0, 1e-3)
    f = simulate(G, cfg, 100.0, 2.0, 1e-3, precision="float")
    assert not d.diverged
    assert f.y.dtype == np.float32
    np.testing.assert_allclose(f.y, d.y, atol=1e-2)


def test_aia_eta_zero_is_pi_and_nonlinear_kn_zero_is_eta_one():
    a = simulate(G, AIA(eta=0.0), 100.0, 3.0, 1e-3)
    p = simulate(G, PI(), 100.0, 3.0, 1e-3)
    np.testing.assert_array_equal(a.u, p.u)
    n = simulate(G, NonlinearAIA(k_n=0.0, e_max=5.0), 100.0, 3.0, 1e-4)
    e = simulate(G, AIA(eta=1.0), 100.0, 3.0, 1e-4)
    np.testing.assert_array_equal(n.u, e.u)
    np.testing.assert_array_equal(n.kp, e.kp)


def test_step_from_nonzero_start_is_shifted_step_from_zero():
    up = simulate(G, PI(), Step(final=100.0), 3.0, 1e-3)
    shifted = simulate(G, PI(), Step(initial=50.0, final=150.0), 3.0, 1e-3)
    # the plant starts at rest at 50 (equilibrium input carried by the integral term)
    assert shifted.y[0] == pytest.approx(50.0, abs=1e-9)
    np.testing.assert_allclose(shifted.y - 50.0, up.y, atol=1e-7)
    down = simulate(G, PI(), Step(initial=100.0, final=0.0), 3.0, 1e-3)
    np.testing.assert_allclose(100.0 - down.y, up.y, atol=1e-7)
    assert down.metrics().overshoot == pytest.approx(up.metrics().overshoot, abs=1e-6)


def test_summary_figures_match_trace_integrals():
    resp = simulate(G, PI(), 100.0, 3.0, 1e-3)
    e = np.abs(resp.r - resp.y)
    assert resp.summary["iae"] == pytest.approx(np.trapezoid(e, resp.t), rel=1e-9)
    assert resp.summary["itae"] == pytest.approx(np.trapezoid(resp.t * e, resp.t), rel=1e-9)
    m = resp.metrics()
    assert m.iae == pytest.approx(resp.summary["iae"], rel=1e-9)
    assert m.overshoot == pytest.approx(resp.summary["overshoot"], rel=1e-9)


def test_references_and_sensor():
    t_end, dt = 2.0, 1e-3
    ms = simulate(G, PI(), MultiStep((0.0, 1.0), (20.0, 40.0)), t_end, dt)
    assert ms.r[0] == 20.0 and ms.r[-1] == 40.0
    ramp = simulate(G, PI(), Ramp(slope=10.0), t_end, dt)
    np.testing.assert_allclose(ramp.r, 10.0 * ramp.t)
    sine = simulate(G, PI(), Sine(amplitude=5.0, frequency=1.0), t_end, dt)
    np.testing.assert_allclose(sine.r, 5.0 * np.sin(2 * np.pi * sine.t), atol=1e-12)
    q = simulate(G, PI(), 100.0, t_end, dt, sensor=Sensor(quantum=0.01))
    np.testing.assert_allclose(q.ym / 0.01, np.round(q.ym / 0.01), atol=1e-6)
    with pytest.raises(ConfigError, match="step metrics need a step"):
        sine.metrics()


def test_substeps_are_exact_for_zoh():
    a = simulate(G, PI(), 100.0, 1.0, 1e-3, substeps=1)
    b = simulate(G, PI(), 100.0, 1.0, 1e-3, substeps=10)
    np.testing.assert_allclose(a.y, b.y, rtol=1e-9, atol=1e-9)


def test_diverging_run_is_reported_not_crashed():
    unstable = TransferFunction([1.0], [1.0, -1.0])
    resp = simulate(unstable, PI(kp=0.1, ki=0.0), 1.0, 50.0, 1e-2, diverge_limit=1e3)
    assert resp.diverged
    assert math.isnan(resp.summary["iae"])
    assert np.isnan(resp.y[-1])


def test_batch_with_many_plants_and_references():
    plants = [G, TransferFunction([2.0], [1.0, 3.0]), StateSpace(((-1.0,),), (1.0,), (1.0,))]
    res = simulate_batch(plants, PI(kp=2, ki=1), [Step(1.0), Step(2.0), Step(3.0)], 2.0, 1e-3)
    assert len(res) == 3
    for i, pl in enumerate(plants):
        single = simulate(pl, PI(kp=2, ki=1), Step(float(i + 1)), 2.0, 1e-3)
        assert single.summary["iae"] == res.summary["iae"][i]


# ---- regressions found in review (formerly tests/test_review_fixes.py)

def test_one_sided_output_limit_gives_metrics():
    r = simulate(G, PI(u_min=0.0), 100.0, 2.0, 1e-3)
    m = r.metrics()
    assert m.time_saturated > 0 and math.isfinite(m.overshoot)
    assert main(["simulate", "--u-min", "0", "--t-end", "1"]) == 0


def test_metrics_are_measured_from_the_step_instant():
    at0 = simulate(G, PI(), Step(100.0), 6.0, 1e-3).metrics()
    late = simulate(G, PI(), Step(100.0, 0.0, 1.0), 7.0, 1e-3).metrics()
    assert late.settling_time == pytest.approx(at0.settling_time, abs=1e-9)
    assert late.peak_time == pytest.approx(at0.peak_time, abs=1e-9)
    assert late.itae == pytest.approx(at0.itae, rel=1e-9)


def test_metrics_default_to_the_simulation_band():
    r = simulate(G, PI(), 100.0, 10.0, 1e-3, settle_band=0.05)
    assert r.metrics().settling_time == pytest.approx(r.summary["settling_time"], abs=1e-3)


def test_summary_step_figures_are_nan_for_a_non_step_reference():
    res = simulate_batch(G, PI(), Sine(5.0, 0.5, offset=50.0), 4.0, 1e-3)
    assert math.isnan(res.summary["overshoot"][0]) and math.isnan(res.summary["rise_time"][0])
    assert math.isfinite(res.summary["iae"][0])


def test_python_control_systems_and_static_gains_are_plants():
    control = pytest.importorskip("control")
    sys_tf = control.tf(list(G.num), list(G.den))
    a = simulate(sys_tf, PI(), 100.0, 1.0, 1e-3)
    b = simulate(G, PI(), 100.0, 1.0, 1e-3)
    np.testing.assert_allclose(a.y, b.y, rtol=1e-12, atol=1e-12)
    c = simulate(control.tf2ss(sys_tf), PI(), 100.0, 1.0, 1e-3)
    np.testing.assert_allclose(c.y, b.y, rtol=1e-9, atol=1e-9)
    k = TransferFunction([2.0], [1.0])
    assert k.as_state_space().dc_gain() == 2.0
    r = simulate(k, PI(kp=0.1, ki=5.0), Step(initial=1.0, final=2.0), 2.0, 1e-3)
    assert r.y[0] == pytest.approx(1.0)
    assert r.y[-1] == pytest.approx(2.0, abs=1e-3)


def test_numpy_numbers_and_iterables_are_accepted():
    r = simulate(G, PI(), np.float64(50.0), 1.0, 1e-3, substeps=np.int64(2))
    assert r.reference.r_final == 50.0
    res = simulate_batch(G, (PI(kp=k) for k in (1.0, 2.0)), 10.0, 0.5, 1e-3)
    assert len(res) == 2


def test_saved_plot_leaves_pyplot_alone(tmp_path):
    import matplotlib
    import matplotlib.pyplot as plt
    backend = matplotlib.get_backend()
    before = plt.get_fignums()
    simulate(G, PI(), 100.0, 1.0, 1e-3).plot(tmp_path / "r.png")
    assert plt.get_fignums() == before and matplotlib.get_backend() == backend
    assert (tmp_path / "r.png").stat().st_size > 0


# ---- one vocabulary: one name for each concept (docs/architecture.md, glossary)

def test_short_reprs_show_shapes_not_arrays():
    resp = simulate(G, PI(), 100.0, 1.0, 1e-3, label="pi")
    text = repr(resp)
    assert text.startswith("Response(") and "n=1001" in text and "'pi'" in text and "array" not in text
    res = simulate_batch(G, [PI(), PI(kp=10.0)], 100.0, 0.5, 1e-3, traces=True)
    text = repr(res)
    assert "n_runs=2" in text and "n_steps=501" in text and "array" not in text and len(text) < 300


def test_flags_is_the_one_name_of_the_flag_trace():
    resp = simulate(G, PI(u_max=1.0), 100.0, 0.5, 1e-3)
    assert resp.flag_count("sat_high") > 0
    assert not hasattr(resp, "faults")


def test_multistep_takes_values_kept_as_levels():
    ms = MultiStep(times=(0.0, 1.0), values=(20.0, 40.0))
    assert ms.levels == (20.0, 40.0) and ms.r_final == 40.0
    with pytest.raises(TypeError):
        MultiStep(times=(0.0,), values_=(1.0,))  # type: ignore[call-arg]
    with pytest.raises(TypeError):
        MultiStep(times=(0.0,))


@pytest.mark.parametrize("precision", ["double", "float"])
def test_batch_of_steps_from_many_starts_equals_each_run_alone(precision):
    """The batch builds the references per switching instant and each linear plant once (its state
    at rest written per start): every run, and its plant's final state, as simulate gives it."""
    g2 = TransferFunction([2.0], [1.0, 3.0])
    refs = [Step(final=f, initial=s, t_step=ts) for f, s, ts in
            [(150.0, 20.0, 0.0), (10.0, 190.0, 0.0), (80.0, -5.0, 0.1), (60.0, 0.0, 0.1), (-30.0, 40.0, 0.0),
             (5.0, 100.0, 0.25)]]
    plants = [G, G, g2, G, g2, G]
    cfgs = [NonlinearAIA(kp=27, ki=3.5, reading="signal", k_n=0.02 * i, e_max=50) for i in range(len(refs))]
    res = simulate_batch(plants, cfgs, refs, 0.5, 1e-3, precision=precision, traces=True, hunting=True,
                         diverge_limit=None)
    for i in range(len(refs)):
        one = simulate(plants[i], cfgs[i], refs[i], 0.5, 1e-3, precision=precision)
        assert np.array_equal(res.r[i], one.r)
        # at rest at the start: y_0 is the initial value (the state written per run is the equilibrium)
        assert res.traces["y"][i][0] == pytest.approx(refs[i].initial, rel=1e-5, abs=1e-5)
        assert np.array_equal(res.traces["y"][i].view(np.uint8), one.y.astype(res.traces["y"].dtype).view(np.uint8))
        for k, v in one.summary.items():
            assert np.array_equal(np.float64(res.summary[k][i]), np.float64(v), equal_nan=True), (i, k)
