"""The whole-stroke spreads and figures (aiactl.tune.robust, aiactl.tune.physics) and the whole-stroke
controller fields seen from Python (usable stroke, braking, hold retry) on the physics plant."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aiactl import PI
from aiactl.errors import ConfigError
from aiactl.pneumatic import pneumatic_plant
from aiactl.tune import physics
from aiactl.tune.robust import RobustObjective, ScenarioSpread, check_disjoint, evaluate

PLANT = pneumatic_plant()


def test_default_spread_is_unchanged_by_the_new_kinds() -> None:
    # the fractions at 0 draw what the spread drew before they existed (same draws, same table)
    a = ScenarioSpread(n=6, seed=2).draw(PLANT)
    b = ScenarioSpread(n=6, seed=2, small_min=0.5, cap_max=8.0, load_time=3.0).draw(PLANT)
    assert [(s.reference.initial, s.reference.final, s.sensor.seed) for s in a] == \
        [(s.reference.initial, s.reference.final, s.sensor.seed) for s in b]
    assert all(s.load_step == 0 and not s.has_load_step for s in a)
    assert set(ScenarioSpread().to_toml_table()) == {"n", "seed", "step_min", "step_max", "directions", "margin",
                                                      "mass", "supply", "friction", "quantum", "noise_std"}


def test_whole_stroke_spread_covers_caps_small_steps_and_load_steps() -> None:
    sp = ScenarioSpread(n=400, seed=5, small_fraction=0.4, cap_fraction=0.4, load_fraction=0.3, load_time=6.0)
    scen = sp.draw(PLANT)
    stroke = PLANT.params.stroke * 1e3
    r1 = np.array([s.reference.final for s in scen])
    r0 = np.array([s.reference.initial for s in scen])
    size = np.abs(r1 - r0)
    cap_d = np.minimum(r1, stroke - r1)
    near = cap_d <= 10.0
    assert 0.3 < near.mean() < 0.55 and cap_d.min() >= 2.0
    assert (near & (r1 < 100)).any() and (near & (r1 > 100)).any()          # both ends
    assert 0.3 < (size <= 10).mean() < 0.55 and size.min() >= 0.1 and size.max() <= 150
    assert ((size < 1.0) & near).any()                                      # small steps at a cap
    assert r0.min() >= 2.0 and r0.max() <= stroke - 2.0
    loads = np.array([s.load_step for s in scen])
    has = loads != 0
    assert 0.2 < has.mean() < 0.4
    assert np.all((np.abs(loads[has]) >= 5) & (np.abs(loads[has]) <= 20)) and (loads > 0).any() and (loads < 0).any()
    for s in scen:
        assert s.plant.params.f_step == s.load_step
        assert (s.plant.params.t_step == 6.0) if s.has_load_step else (s.load_time == math.inf)
    # same seed, same draw; another seed, disjoint
    again = sp.draw(PLANT)
    assert [s.reference for s in again] == [s.reference for s in scen]
    check_disjoint(scen, ScenarioSpread(n=400, seed=6, small_fraction=0.4, cap_fraction=0.4,
                                        load_fraction=0.3).draw(PLANT))
    tab = sp.to_toml_table()
    assert ScenarioSpread.from_toml(tab) == sp and tab["load_time"] == 6.0


def test_the_study_spreads_are_disjoint_and_large_enough() -> None:
    held = physics.STROKE_HELDOUT_SPREAD.draw(PLANT)
    assert len(held) >= 128
    check_disjoint(held, physics.STROKE_TUNING_SPREAD.draw(PLANT))
    check_disjoint(held, physics.STROKE_DESIGN_SPREAD.draw(PLANT))


@pytest.mark.parametrize("bad", [dict(small_fraction=1.5), dict(cap_min=11.0), dict(load_min=-1.0),
                                 dict(small_fraction=0.5, small_min=0.0)])
def test_bad_spread_values_are_refused(bad: dict) -> None:
    with pytest.raises(ConfigError):
        ScenarioSpread(**bad)


def test_stroke_objective_charges_contacts_and_load_errors() -> None:
    m = {k: np.zeros(2) for k in ("hunt_mean_abs_e", "hunt_pp", "overshoot_excess", "settling_time",
                                  "settle_ratio", "settle_ratio_w", "overshoot", "max_abs_u", "time_saturated")}
    m.update(load_err=np.array([np.nan, 0.3]), stop_contact=np.array([True, False]),
             diverged=np.array([False, False]))
    c = RobustObjective(metric="stroke", max_overshoot=None, max_settle_ratio=None, stop_cost=5.0).per_run(m)
    assert c.tolist() == [5.0, pytest.approx(0.3)]


def test_usable_stroke_and_braking_keep_the_piston_off_the_stop() -> None:
    # a stiff P controller sent to 1 mm from the cap end (inside the 2 mm margin) hits the stop at 0;
    # with the usable stroke [2, 198] and braking 20 mm before its end it stops short of it
    sp = ScenarioSpread(n=1, seed=3, step_min=60.0, step_max=60.0, directions="down", margin=2.0)
    (s,) = sp.draw(PLANT)
    from dataclasses import replace
    from aiactl.references import Step
    s = replace(s, reference=Step(initial=61.0, final=1.0))
    plain = PI(kp=200.0, ki=0.0, u_min=-100.0, u_max=100.0)
    safe = plain.replace(r_min=2.0, r_max=198.0, cap_zone=20.0, cap_u=30.0)
    m_plain, m_safe = evaluate([plain, safe], [s], t_end=3.0, ess_window=1.0)
    assert m_plain["stop_contact"][0]
    assert not m_safe["stop_contact"][0]
    # the same fields in the TOML table of the controller
    tab = safe.to_toml_table()
    assert (tab["r_min"], tab["r_max"], tab["cap_zone"], tab["cap_u"], tab["band_retry"]) == (2.0, 198.0, 20.0, 30.0, 0.0)


def test_the_final_heldout_set_is_new() -> None:
    # drawn after the scheduled families were frozen: disjoint from the tuning, design and first held-out sets
    final = physics.STROKE_FINAL_SPREAD.draw(PLANT)
    assert len(final) >= 128 and physics.STROKE_FINAL_SPREAD.seed not in (11, 12, 13)
    for other in (physics.STROKE_TUNING_SPREAD, physics.STROKE_DESIGN_SPREAD, physics.STROKE_HELDOUT_SPREAD):
        check_disjoint(other.draw(PLANT), final)
    assert physics.stroke_plant().params.rk_tol == physics.STROKE_RK_TOL > 0


def test_schedule_and_feed_forward_in_every_arithmetic() -> None:
    # a PI with Kp scheduled on the position and a Coulomb feed-forward on the physics plant: the double,
    # float and fixed-point loops agree, and each field changes the run (it acts)
    from aiactl import Step, simulate_batch
    plant = physics.stroke_plant()
    base = PI(kp=4.0, ki=1.0, u_min=-100.0, u_max=100.0, r_min=2.0, r_max=198.0, band=0.05, band_exit=0.5)
    cfgs = [base, base.replace(kp_far=0.4), base.replace(u_ff=15.0), base.replace(kp_far=0.4, u_ff=15.0)]
    refs = [Step(initial=150.0, final=185.0)] * len(cfgs)
    out = {}
    for prec, fixed in (("double", False), ("float", False), ("double", True)):
        res = simulate_batch([plant] * len(cfgs), cfgs, refs, 1.5, 1e-3, traces=True, precision=prec, fixed=fixed)
        out[(prec, fixed)] = np.asarray(res.traces["y"], dtype=float)
    d = out[("double", False)]
    for k in (("float", False), ("double", True)):
        assert np.max(np.abs(out[k] - d)) < 0.05, k
    for i in (1, 2, 3):
        assert np.max(np.abs(d[i] - d[0])) > 0.1
    tab = cfgs[3].to_toml_table()
    assert (tab["kp_far"], tab["u_ff"]) == (0.4, 15.0)
    with pytest.raises(ConfigError, match="kp_far"):
        PI(kp_far=2.0)  # no stroke to schedule on
