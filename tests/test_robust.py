"""Robust tuning over scenario spreads (aiactl.tune.robust) and the physics-tuned study files."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from aiactl import PI
from aiactl.errors import ConfigError
from aiactl.pneumatic import pneumatic_plant
from aiactl.tune import PSOOptions
from aiactl.tune import physics
from aiactl.tune.robust import (RobustObjective, ScenarioSpread, check_disjoint, evaluate,
                                quantiles, robust_tune, travel_time)

ROOT = Path(__file__).resolve().parents[1]


def test_spread_is_reproducible_and_within_the_stroke() -> None:
    plant = pneumatic_plant()
    a = ScenarioSpread(n=12, seed=5).draw(plant)
    b = ScenarioSpread(n=12, seed=5).draw(plant)
    assert a == b
    for s in a:
        lo, hi = sorted((s.reference.initial, s.reference.final))
        assert 5.0 <= lo and hi <= 195.0
        assert 10.0 <= abs(s.step) <= 150.0
        assert 0.7 <= s.factors["mass"] <= 1.3 and 0.9 <= s.factors["supply"] <= 1.1
        assert 0.7 <= s.factors["friction"] <= 1.3
        p = s.plant.params
        assert math.isclose(p.mass, 0.5 * s.factors["mass"])
        assert math.isclose(p.f_static / p.f_coulomb, 8.0 / 5.0)
        assert p.p_chamber1 == p.p_supply
    assert {np.sign(s.step) for s in a} == {-1.0, 1.0}


def test_heldout_draws_differ_from_tuning_draws() -> None:
    plant = pneumatic_plant()
    tune_set = physics.TUNING_SPREAD.draw(plant)
    held = physics.HELDOUT_SPREAD.draw(plant)
    assert physics.TUNING_SPREAD.seed != physics.HELDOUT_SPREAD.seed
    check_disjoint(tune_set, held)
    with pytest.raises(ValueError, match="repeat tuning scenarios"):
        check_disjoint(tune_set, tune_set[:3])


def test_spread_validation_names_the_key() -> None:
    with pytest.raises(ConfigError, match="unknown key"):
        ScenarioSpread.from_toml({"n": 4, "masss": 0.1})
    with pytest.raises(ConfigError, match="mass"):
        ScenarioSpread(mass=1.5)
    with pytest.raises(ConfigError, match="step_max"):
        ScenarioSpread(step_min=20.0, step_max=195.0).draw(pneumatic_plant())
    assert ScenarioSpread.from_toml(ScenarioSpread(n=3).to_toml_table()) == ScenarioSpread(n=3)


def test_objective_aggregates_by_hand() -> None:
    c = np.array([[1.0, 2.0, 3.0, 10.0], [4.0, 4.0, 4.0, 4.0]])
    assert RobustObjective(aggregate="mean").combine(c).tolist() == [4.0, 4.0]
    assert RobustObjective(aggregate="worst").combine(c).tolist() == [10.0, 4.0]
    assert RobustObjective(aggregate="cvar", alpha=0.5).combine(c).tolist() == [6.5, 4.0]
    assert RobustObjective(aggregate="cvar", alpha=0.25).combine(c).tolist() == [10.0, 4.0]
    assert RobustObjective(aggregate="cvar", alpha=1.0).combine(c).tolist() == [4.0, 4.0]


def _m(**kw: float) -> dict[str, np.ndarray]:
    base = dict(hunt_mean_abs_e=0.1, hunt_pp=0.2, valve_reversals=0.0, overshoot=0.0, settling_time=1.0,
                settle_ratio=1.0, itae=3.0, max_abs_u=100.0, time_saturated=0.5, final_error=0.1)
    base.update(kw)
    out = {k: np.array([v]) for k, v in base.items()}
    out["diverged"] = np.array([False])
    return out


def test_objective_penalties_are_monotone_and_diverged_is_worst() -> None:
    ob = RobustObjective(max_overshoot=1.0, max_hunt_pp=0.5, max_settle_ratio=1.2, penalty_weight=2.0)
    assert ob.per_run(_m())[0] == pytest.approx(0.3)
    assert ob.per_run(_m(overshoot=3.0))[0] == pytest.approx(0.3 + 2 * 2.0)
    assert ob.per_run(_m(overshoot=3.0, hunt_pp=1.0))[0] == pytest.approx(1.1 + 2 * (2.0 + 0.5))
    assert ob.per_run(_m(settle_ratio=float("nan")))[0] == pytest.approx(0.3 + 2 * (10.0 - 1.2))
    assert ob.per_run(_m(settle_ratio=1.5))[0] > ob.per_run(_m(settle_ratio=1.3))[0] > ob.per_run(_m())[0]
    d = _m()
    d["diverged"] = np.array([True])
    assert ob.per_run(d)[0] == ob.worst_cost
    assert RobustObjective(metric="itae", max_overshoot=None, max_settle_ratio=None).per_run(_m())[0] == 3.0
    with pytest.raises(ConfigError, match="metric"):
        RobustObjective(metric="diverged")


def test_travel_time_grows_with_the_step() -> None:
    plant = pneumatic_plant()
    short = ScenarioSpread(n=3, seed=4, step_min=20.0, step_max=20.0, directions="up").draw(plant)
    long_ = ScenarioSpread(n=3, seed=4, step_min=120.0, step_max=120.0, directions="up").draw(plant)
    ts, tl = travel_time(short), travel_time(long_)
    assert np.all(ts > 0.05) and np.all(tl > ts)
    # at most the stroke at the slowest plausible full-command speed (40 mm/s) plus the pressure build-up
    assert np.all(tl < 120.0 / 40.0 + 0.5)


def test_robust_tune_same_seed_is_bit_identical_and_improves() -> None:
    plant = pneumatic_plant()
    sc = ScenarioSpread(n=2, seed=11, step_min=20.0, step_max=40.0).draw(plant)
    base = PI(kp=5.0, ki=0.0, u_min=-100.0, u_max=100.0)
    kw = dict(t_end=1.5, ess_window=0.5, options=PSOOptions(n_particles=4, n_iterations=2), seed=3)
    ob = RobustObjective(metric="itae", aggregate="worst", max_settle_ratio=None)
    a = robust_tune(base, ["kp=1:60"], sc, ob, **kw)
    b = robust_tune(base, ["kp=1:60"], sc, ob, **kw)
    assert a.best == b.best and a.best_cost == b.best_cost
    assert np.array_equal(a.pso.history.costs, b.pso.history.costs)
    c = robust_tune(base, ["kp=1:60"], sc, ob, **{**kw, "seed": 4})
    assert not np.array_equal(a.pso.history.costs, c.pso.history.costs)
    assert a.best_cost <= a.start_cost
    # the reported cost is the objective of the best configuration on the same scenarios
    m = evaluate(a.best, sc, t_end=1.5, ess_window=0.5)[0]
    assert ob.combine(ob.per_run(m)[None, :])[0] == a.best_cost


def test_committed_study_files_load_and_simulate() -> None:
    from aiactl.runfile import load_run_config
    configs = physics.load_tuned(ROOT / "experiments" / "physics-tuned")
    assert set(configs) == set(physics.FAMILIES)
    for name, cfg in configs.items():
        assert cfg.u_min == -100.0 and cfg.u_max == 100.0, name
        if name in ("aia", "nonlinear_aia"):
            assert math.isfinite(cfg.kp_max) and math.isfinite(cfg.ki_max), name
    rec = load_run_config(ROOT / "experiments" / "recommended" / "controller.toml")
    c = rec["controller"]  # the landing law of the whole-stroke study (tools/stroke_study.py --recommend land)
    assert c.land_zone > 0 and math.isfinite(c.u_max) and math.isfinite(c.r_min) and math.isfinite(c.r_max)


def test_quantiles_count_unsettled_as_inf() -> None:
    q = quantiles({"settling_time": np.array([1.0, np.nan, 2.0]), "diverged": np.array([False, True, False])})
    assert q["settling_time"]["max"] == math.inf and q["settling_time"]["p50"] == 2.0
    assert q["diverged"]["count"] == 1.0


def test_reproduce_physics_tuned_section() -> None:
    from aiactl.experiment import experiments_dir
    from aiactl.paper.reproduce import physics_tuned_blocks
    blocks, text, js = physics_tuned_blocks(experiments_dir(), quick=True)
    assert "positioning PID" in text and "targets (positioning PID)" in text
    assert set(js["stats"]) == set(physics.FAMILIES)
    assert any("beats" in v for v in js["verdicts"])
    assert js["stats"]["positioning"]["hunt_pp"]["p95"] == 0.0  # the dead-band holds without hunting
    assert js["stats"]["positioning"]["diverged"]["count"] == 0


_ROBUST_TOML = """
[simulation]
dt = 0.001
t_end = 1.5
[plant]
type = "pneumatic"
[reference]
type = "step"
initial = 20.0
final = 40.0
[controller]
type = "pi"
kp = 10.0
ki = 0.0
u_min = -100.0
u_max = 100.0
[tune]
particles = 3
iterations = 1
seed = 3
[tune.params]
kp = [1, 60]
[tune.scenarios]
n = 2
seed = 5
step_min = 10.0
step_max = 30.0
[tune.robust]
metric = "itae"
aggregate = "worst"
[tune.heldout]
n = 2
"""


def test_tune_cli_robust_mode(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from aiactl.cli import main
    from aiactl.runfile import load_run_config
    cfg = tmp_path / "r.toml"
    cfg.write_text(_ROBUST_TOML)
    assert main(["tune", "--config", str(cfg), "--out", str(tmp_path / "o")]) == 0
    out = capsys.readouterr().out
    assert "robust tune: pi, worst" in out and "held-out: 2 scenarios (seed 6)" in out
    assert isinstance(load_run_config(tmp_path / "o" / "best.toml")["controller"], PI)
    cfg.write_text(_ROBUST_TOML.replace("step_min = 10.0", "step_mni = 10.0"))
    assert main(["tune", "--config", str(cfg)]) == 2
    assert "[tune.scenarios]" in capsys.readouterr().err
    cfg.write_text(_ROBUST_TOML.replace("n = 2\n\"\"\"", "").replace("[tune.heldout]\nn = 2", "[tune.heldout]\nseed = 5"))
    assert main(["tune", "--config", str(cfg)]) == 2


def test_robust_tune_threads_give_the_same_result() -> None:
    """workers > 1 runs a swarm iteration's C batches in threads over equal chunks: the same tuning,
    bit for bit, as one thread (here with the error-controlled plant, rk_tol > 0)."""
    import dataclasses
    from aiactl.pneumatic import PneumaticPlant
    plant = PneumaticPlant(dataclasses.replace(pneumatic_plant().params, rk_tol=1e-6))
    kw = dict(plant=plant, spread=ScenarioSpread(n=3, seed=5, step_max=60.0), t_end=0.6, ess_window=0.2,
              options=PSOOptions(n_particles=5, n_iterations=2, seed=2))
    one = robust_tune(PI(kp=20.0, ki=2.0, u_min=-100, u_max=100), ["kp=1:60", "ki=0:10"], workers=1, **kw)
    two = robust_tune(PI(kp=20.0, ki=2.0, u_min=-100, u_max=100), ["kp=1:60", "ki=0:10"], workers=2, **kw)
    assert one.best == two.best and one.best_cost == two.best_cost
    np.testing.assert_array_equal(one.pso.history.costs, two.pso.history.costs)
    with pytest.raises(ConfigError, match="workers"):
        robust_tune(PI(kp=20.0, ki=2.0), ["kp=1:60"], workers=0, **kw)
