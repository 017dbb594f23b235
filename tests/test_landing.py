"""The landing law (``land_zone`` and the ``land_*`` fields, step 5d of aia_controller.h) on the physics plant:
the C core against an independent transcription of the header's text (tools/stroke_landing.py), and the
C batch against the single run."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from aiactl import PI, simulate_batch
from aiactl.errors import ConfigError
from aiactl.tune import physics
from aiactl.tune.robust import positioning_of

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))
import stroke_landing  # noqa: E402

LAND = physics.STROKE_FAMILIES["land"][0]


@pytest.fixture(scope="module")
def scenarios():
    # design scenarios: a large move from the far end (0), a short move near the far cap that backs off
    # first (3), a small step that backs off (5), a run with a load step (12)
    sc = physics.STROKE_DESIGN_SPREAD.draw(physics.stroke_plant())
    return [sc[i] for i in (0, 3, 5, 12)]


def test_c_landing_equals_the_transcription(scenarios):
    """The C controller and the Python transcription of step 5d give the same commands and positions,
    bit for bit, in the closed loop with the C plant and sensor; and the law does land."""
    for s in scenarios:
        s_c, tr_c, _ = stroke_landing.run(LAND, s, law=False)
        s_py, tr_py, _ = stroke_landing.run(LAND, s, law=True)
        assert np.array_equal(tr_c["u"], tr_py["u"])
        assert np.array_equal(tr_c["y"], tr_py["y"])
        assert s_c["hunt_mean_abs_e"] == s_py["hunt_mean_abs_e"]
        # every cut is a partial pulse set at a PWM period start (every 10 samples) and held for that period
        u = tr_c["u"]
        mid = np.flatnonzero((np.abs(u) > 0) & (np.abs(u) < min(LAND.land_u_pos, LAND.land_u_neg)))
        starts = mid[np.diff(mid, prepend=-2) != 1]
        assert starts.size >= 1 and np.all(starts % 10 == 0)
        assert all(np.all(u[k:k + 10] == u[k]) and u[k + 10] == 0 for k in starts)
    # the large move lands within 0.1 mm (steady mean |e| over the last 3 s before the load step)
    assert stroke_landing.run(LAND, scenarios[0], law=False)[0]["hunt_mean_abs_e"] < 0.1


def test_batch_equals_single_run(scenarios):
    """The pneumatic batch of the C core runs the landing law as the single run does (the same summary)."""
    res = simulate_batch([s.plant for s in scenarios], [LAND] * len(scenarios), [s.reference for s in scenarios],
                         physics.EVAL_T_END, physics.DT, sensor=[s.sensor for s in scenarios], diverge_limit=1e4,
                         positioning=[positioning_of(s, 3.0) for s in scenarios], traces=True)
    for i, s in enumerate(scenarios):
        one, tr, _ = stroke_landing.run(LAND, s, law=False)
        assert np.array_equal(res.traces["u"][i], tr["u"])
        for k in ("hunt_mean_abs_e", "overshoot_excess", "n_stop", "load_err"):
            a, b = float(res.summary[k][i]), float(one[k])
            assert a == b or (np.isnan(a) and np.isnan(b)), k


def test_landing_off_is_the_old_law():
    """land_zone 0: the other land_* fields change nothing (a PI on the default plant, bit for bit)."""
    s = physics.STROKE_DESIGN_SPREAD.draw(physics.stroke_plant())[1]
    a = PI(kp=5.0, ki=2.0, u_min=-100.0, u_max=100.0, r_min=2.0, r_max=198.0)
    b = a.replace(land_u_pos=90.0, land_tau_pos=0.02, land_back=30.0, land_pwm=0.02)
    ra, rb = (simulate_batch(s.plant, c, s.reference, 2.0, physics.DT, sensor=s.sensor, traces=True) for c in (a, b))
    assert np.array_equal(ra.traces["u"], rb.traces["u"])


def test_landing_refused_in_fixed_point():
    """The fixed-point core has no landing law: its conversion refuses land_zone > 0, and takes the same
    controller with the landing off."""
    from aiactl import _core
    from aiactl.embedded.export import fixed_config_fields

    core = _core.load("double")
    with pytest.raises(ConfigError, match="fixed point"):
        fixed_config_fields(LAND.c_config(physics.DT, core), core)
    assert fixed_config_fields(LAND.replace(land_zone=0.0, land_back=0.0, land_retry=0.0, land_stay=0.0)
                               .c_config(physics.DT, core), core)


def test_landing_validation():
    with pytest.raises(ConfigError, match="land_zone"):
        PI(land_zone=5.0)  # no finite usable stroke / output limits
    with pytest.raises(ConfigError, match="land_pulse_pos"):
        LAND.replace(land_pulse_pos=0.0)


def test_the_landing_heldout_set_is_new() -> None:
    """Drawn after the landing family was frozen: disjoint from the tuning, design and earlier held-out sets."""
    from aiactl.tune.robust import check_disjoint

    plant = physics.stroke_plant()
    new = physics.STROKE_LANDING_SPREAD.draw(plant)
    assert len(new) >= 128
    for other in (physics.STROKE_TUNING_SPREAD, physics.STROKE_DESIGN_SPREAD, physics.STROKE_DESIGN2_SPREAD,
                  physics.STROKE_HELDOUT_SPREAD, physics.STROKE_FINAL_SPREAD):
        check_disjoint(other.draw(plant), new)
