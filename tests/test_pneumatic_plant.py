"""The physics-based pneumatic plant through the Python API and the CLI."""

from __future__ import annotations

import numpy as np
import pytest

from aiactl import PI, NonlinearAIA, Sensor, Step, load_plant, plant_from_toml, simulate, simulate_batch
from aiactl.cli import main
from aiactl.errors import ConfigError
from aiactl.pneumatic import PneumaticPlant, pneumatic_plant
from aiactl.pneumatic_params import C_FIELDS, PneumaticParams
from aiactl._core import load

PI_LIM = PI(kp=2.0, ki=0.5, u_min=-100, u_max=100)


def test_python_mirror_matches_c_defaults_and_field_order():
    core = load("double")
    prm = core.ffi.new("aia_pneu_params *")
    core.lib.aia_pneu_params_default(prm)
    names = [f for f, _ in core.ffi.typeof("aia_pneu_params").fields]
    assert tuple(names) == C_FIELDS
    d = PneumaticParams()
    for n in C_FIELDS:
        assert getattr(prm, n) == pytest.approx(getattr(d, n), rel=1e-15), n


def test_closed_loop_on_physics_plant_stays_physical():
    P = pneumatic_plant()
    r = simulate(P, PI_LIM, 100.0, 5.0, 1e-3, sensor=P.recommended_sensor)
    assert not r.diverged
    assert np.all((r.y >= 0) & (r.y <= P.params.stroke * 1e3 + 1e-9))
    assert np.all(np.abs(r.u) <= 100)
    assert abs(r.y[-1] - 100.0) < 2.0
    np.testing.assert_allclose(r.ym / 0.01, np.round(r.ym / 0.01), atol=1e-6)


def test_batch_of_physics_plants_equals_single_runs():
    plants = [pneumatic_plant(n) for n in ("default", "light", "heavy")]
    res = simulate_batch(plants, PI_LIM, 60.0, 2.0, 1e-3, traces=True)
    for i, pl in enumerate(plants):
        single = simulate(pl, PI_LIM, 60.0, 2.0, 1e-3)
        np.testing.assert_array_equal(single.y, res.response(i).y)


def test_start_at_rest_away_from_zero():
    P = pneumatic_plant()
    r = simulate(P, PI_LIM, Step(initial=50.0, final=80.0), 3.0, 1e-2)
    assert r.y[0] == pytest.approx(50.0, abs=1e-9)
    with pytest.raises(ConfigError, match="outside the stroke"):
        simulate(P, PI_LIM, Step(initial=500.0, final=80.0), 1.0, 1e-2)


def test_toml_and_presets():
    p = plant_from_toml({"type": "pneumatic", "preset": "heavy", "params": {"c_leak": 0.0}})
    assert isinstance(p, PneumaticPlant) and p.params.mass == 2.0 and p.params.c_leak == 0.0
    assert load_plant("pneumatic:light").params.mass == 0.2
    with pytest.raises(ConfigError, match="unknown key"):
        plant_from_toml({"type": "pneumatic", "params": {"bor": 0.02}})
    with pytest.raises(ConfigError, match="preset"):
        plant_from_toml({"type": "pneumatic", "preset": "huge"})


def test_cli_accepts_plant_pneumatic(tmp_path, capsys):
    code = main(["simulate", "--plant", "pneumatic", "--u-min", "-100", "--u-max", "100", "--kp", "2",
                 "--ki", "0.5", "--t-end", "2", "--quantum", "0.01", "--out", str(tmp_path)])
    assert code == 0, capsys.readouterr().err
    assert (tmp_path / "response.csv").exists()


def test_adaptive_gain_runs_away_on_the_physics_plant_without_safeguards():
    """The paper's unbounded nonlinear AIA: on stick-slip friction the error never vanishes,
    so Kp keeps growing; gain bounds stop it (the reason for the safeguards)."""
    P = pneumatic_plant()
    free = simulate(P, NonlinearAIA(k_n=0.02, e_max=50, u_min=-100, u_max=100), 100.0, 5.0, 1e-3,
                    sensor=Sensor(quantum=0.01))
    bounded = simulate(P, NonlinearAIA(k_n=0.02, e_max=50, u_min=-100, u_max=100, kp_max=200.0, ki_max=50.0),
                       100.0, 5.0, 1e-3, sensor=Sensor(quantum=0.01))
    assert free.kp[-1] > 1e6
    assert bounded.kp.max() <= 200.0


@pytest.mark.parametrize("precision", ["double", "float"])
def test_error_controlled_plant_batch_equals_single_runs(precision):
    """Integration by error (rk_tol > 0, the default) is a field of the plant: a batch of such plants
    (and of fixed-step ones, rk_tol = 0, among them) gives each run's bits alone, in both precisions,
    and stays within 0.05 mm of the fixed-step RK4 run on the same closed loop."""
    import dataclasses
    plants = [pneumatic_plant(n) for n in ("default", "light", "heavy")]
    plants.append(PneumaticPlant(dataclasses.replace(plants[0].params, rk_tol=0.0)))
    s = Sensor(quantum=0.01, noise_std=0.005, seed=3)
    pi = PI(kp=27.0, ki=3.5, u_min=-100, u_max=100)
    res = simulate_batch(plants, pi, 100.0, 2.0, 1e-3, sensor=s, traces=True, precision=precision)
    for i, pl in enumerate(plants):
        single = simulate(pl, pi, 100.0, 2.0, 1e-3, sensor=s, precision=precision)
        np.testing.assert_array_equal(single.y, res.response(i).y)
        np.testing.assert_array_equal(single.u, res.response(i).u)
    # the first 0.3 s (the stroke, before the quantiser's chatter can part the runs): same motion
    np.testing.assert_allclose(res.response(0).y[:300], res.response(3).y[:300], atol=0.05)


def test_rk_tol_is_a_checked_field():
    assert "rk_tol" in C_FIELDS and PneumaticParams().rk_tol == 1e-6
    assert PneumaticParams(rk_tol=0.0).rk_tol == 0.0
    with pytest.raises(ConfigError, match="rk_tol"):
        PneumaticParams(rk_tol=-1.0)
    p = plant_from_toml({"type": "pneumatic", "params": {"rk_tol": 1e-6}})
    assert p.params.rk_tol == 1e-6


def test_params_replace_is_dataclasses_replace():
    """PneumaticParams.replace (the sweep's copy per run) gives what dataclasses.replace gives, and
    refuses what it refuses with the same message."""
    import dataclasses
    base = PneumaticParams(mass=0.7)
    for ch in ({"mass": 0.9}, {"f_static": 10, "f_coulomb": 6.0, "c_viscous": 12.5}, {}, {"rk_tol": 0}):
        a, b = base.replace(**ch), dataclasses.replace(base, **ch)
        assert a == b and a is not base
        assert all(type(getattr(a, n)) is float and getattr(a, n) == getattr(b, n) for n in C_FIELDS)
    for ch in ({"mass": "1"}, {"mass": True}, {"mass": -1.0}, {"f_coulomb": 9.0}, {"b_out": 0.4, "mass": None}):
        with pytest.raises(ConfigError) as e1:
            base.replace(**ch)
        with pytest.raises(ConfigError) as e2:
            dataclasses.replace(base, **ch)
        assert str(e1.value) == str(e2.value)
    with pytest.raises(ConfigError, match="unknown field"):
        base.replace(bore_x=1.0)
