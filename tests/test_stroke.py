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
