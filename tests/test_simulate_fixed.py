"""simulate(..., fixed=True): the C core's fixed-point controller in the C closed loop (aia_sim_run_fx)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aiactl import PI, PID, ipa_paper, simulate, simulate_batch
from aiactl._core import load
from aiactl.errors import ConfigError
from aiactl.pneumatic import pneumatic_plant
from aiactl.references import Step
from aiactl.sensor import Sensor
from aiactl.simulate import _PlantRows

CTRL = PI(kp=27.0, ki=3.5, u_min=-100.0, u_max=100.0, antiwindup="conditional")


def _stepped(plant, ctrl, r_final, n, dt):
    """The loop stepped here through the public C calls (no sensor): plant output, aia_fx_step, advance."""
    core = load("double")
    ffi, lib = core.ffi, core.lib
    pbuf = np.zeros((1, ffi.sizeof("aia_plant")), dtype=np.uint8)
    _PlantRows(core, [plant], dt, 1).fill(0, 1, np.array([0.0]), pbuf)
    p = ffi.new("aia_plant *")
    ffi.memmove(p, pbuf.tobytes(), pbuf.size)
    fcfg = ffi.new("aia_fx_config *")
    assert lib.aia_fx_config_from_real(fcfg, ctrl.c_config(dt, core)) == 0
    c = ffi.new("aia_fx_ctrl *")
    assert lib.aia_fx_init(c, fcfg) == 0
    yb, uq = ffi.new("double *"), ffi.new("int32_t *")
    ys, us, u = np.empty(n), np.empty(n), 0.0
    for k in range(n):
        lib.aia_plant_output(p, u, yb)
        lib.aia_fx_step(c, lib.aia_fx_from_real(r_final), lib.aia_fx_from_real(yb[0]), uq)
        u = float(lib.aia_fx_to_real(uq[0]))
        ys[k], us[k] = yb[0], u
        assert lib.aia_plant_advance(p, u, dt) == 0
    return ys, us


@pytest.mark.parametrize("plant", [ipa_paper(), pneumatic_plant()], ids=["tf", "pneumatic"])
def test_fixed_equals_the_loop_stepped_by_hand(plant):
    r = 10.0
    resp = simulate(plant, CTRL, r, t_end=0.5, dt=1e-3, fixed=True)
    y, u = _stepped(plant, CTRL, r, resp.t.size, 1e-3)
    assert np.array_equal(resp.y, y)
    assert np.array_equal(resp.u, u)
    # the output is on the Q16.16 grid, the float loop's is not
    assert np.all(resp.u * 65536 == np.round(resp.u * 65536))


def test_fixed_close_to_double_and_summary_from_its_trace():
    sens = Sensor(quantum=0.01, noise_std=0.005, seed=3)
    fx = simulate(ipa_paper(), CTRL, 10.0, t_end=5.0, dt=1e-3, sensor=sens, fixed=True)
    db = simulate(ipa_paper(), CTRL, 10.0, t_end=5.0, dt=1e-3, sensor=sens)
    assert abs(fx.summary["iae"] - db.summary["iae"]) < 1e-3 * db.summary["iae"]
    assert abs(fx.metrics().overshoot - db.metrics().overshoot) < 0.01
    # the C summary of the fixed run is the one of its own trace
    e = np.abs(fx.r - fx.y)
    iae = float(np.sum((e[1:] + e[:-1]) * 0.5e-3))
    assert fx.summary["iae"] == pytest.approx(iae, rel=1e-12)
    assert fx.summary["final_error"] == pytest.approx(abs(fx.r[-1] - fx.y[-1]), abs=1e-15)
    assert fx.summary["final_kp"] == pytest.approx(27.0, abs=2 ** -16)
    assert np.all(fx.kd == 0)


def test_fixed_batch_without_traces_gives_the_same_summary():
    ctrls = [CTRL, CTRL.replace(kp=10.0)]
    a = simulate_batch(ipa_paper(), ctrls, 10.0, t_end=1.0, fixed=True, traces=True, hunting=True)
    b = simulate_batch(ipa_paper(), ctrls, 10.0, t_end=1.0, fixed=True)
    c = simulate(ipa_paper(), ctrls[1], 10.0, t_end=1.0, fixed=True)
    assert a.summary["iae"][1] == b.summary["iae"][1] == c.summary["iae"]
    assert np.array_equal(a.traces["u"][1], c.u)
    assert b.traces is None


def test_fixed_refuses_what_it_does_not_implement():
    with pytest.raises(ConfigError, match="fixed-point"):
        simulate(ipa_paper(), PID(kp=27.0, ki=3.5, kd=1.0), 10.0, t_end=0.1, fixed=True)
    with pytest.raises(ConfigError, match="slew_rate"):
        simulate(ipa_paper(), CTRL.replace(slew_rate=10.0), 10.0, t_end=0.1, fixed=True)
    with pytest.raises(ConfigError, match="bumpless"):
        simulate(ipa_paper(), CTRL, Step(final=10.0, initial=5.0), t_end=0.1, fixed=True)


def test_fixed_divergence_stops_the_run():
    resp = simulate(ipa_paper(), PI(kp=-50.0, ki=0.0), 10.0, t_end=2.0, dt=1e-3, fixed=True, diverge_limit=50.0)
    k = int(resp.summary["diverged_at"])
    assert 0 < k < resp.t.size
    assert np.all(np.isnan(resp.y[k:])) and np.all(np.isfinite(resp.y[:k]))
    assert math.isnan(resp.summary["iae"])
