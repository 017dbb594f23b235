"""Tuning rules against published values, model fits, ultimate gain, relay autotuning, linear spreads."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aiactl import PI, TransferFunction
from aiactl.analysis import margins
from aiactl.pneumatic import pneumatic_plant
from aiactl.rules import (FOPDT, SOPDT, amigo, fit_sopdt, fit_step, relay_autotune, rule_gains, simc, ultimate,
                          with_gains, ziegler_nichols)
from aiactl.tune.robust import ScenarioSpread

WALK = TransferFunction([3.0], [0.05, 0.6, 1.0], delay=0.08)


def test_simc_integrating_published_margins() -> None:
    """Skogestad (2003): SIMC PI with tau_c = theta on k e^{-theta s}/s gives GM 2.96, PM 46.9 deg, Ms 1.70."""
    g = simc(FOPDT(K=1.0, T=1e9, L=1.0))  # the integrating limit: Kc = 1/(k' (tau_c + theta)), Ti = 8 theta
    # with k' = K/T: the rule on the FOPDT as T -> inf is the integrating rule
    kc, ti = g.kp * 1e-9, g.kp / g.ki  # Kc k' with k' = K / T = 1e-9
    assert abs(kc - 0.5) < 1e-6 and abs(ti - 8.0) < 1e-9
    m = margins(TransferFunction([1.0], [1.0, 0.0], delay=1.0), PI(kp=0.5, ki=0.5 / 8.0))
    assert round(m.gm, 2) == 2.96 and round(m.pm, 1) == 46.9 and round(m.ms, 2) == 1.70


def test_simc_amigo_zn_formulas() -> None:
    assert simc(FOPDT(1.0, 1.0, 1.0)).as_dict() == {"kp": 0.5, "ki": 0.5}
    g = simc(SOPDT(2.0, 4.0, 1.0, 0.5))  # Kc = 4/(2 (0.5+0.5)) = 2, Ti = min(4, 4) = 4, Td = 1 (series)
    assert math.isclose(g.kp, 2 * (1 + 1 / 4)) and math.isclose(g.ki, 0.5) and math.isclose(g.kd, 2.0)
    a = amigo(FOPDT(1.0, 1.0, 1.0))  # Åström-Hägglund: Kp = 0.15 + (0.35 - 1/4), Ti = 0.35 + 13/20
    assert math.isclose(a.kp, 0.25) and math.isclose(a.kp / a.ki, 1.0)
    p = amigo(FOPDT(1.0, 1.0, 1.0), pid=True)  # Kp = 0.65, Ti = 1.2/1.1, Td = 0.5/1.3
    assert math.isclose(p.kp, 0.65) and math.isclose(p.kp / p.ki, 1.2 / 1.1) and math.isclose(p.kd / p.kp, 0.5 / 1.3)
    z = ziegler_nichols(8.0, 2.0, pid=True)
    assert math.isclose(z.kp, 4.8) and math.isclose(z.ki, 4.8) and math.isclose(z.kd, 1.2)


def test_fits_and_ultimate() -> None:
    m = fit_sopdt(WALK)  # the model's own step response: the SOPDT is the plant
    assert all(math.isclose(a, b, rel_tol=1e-6) for a, b in zip((m.K, m.T1, m.T2, m.L), (3.0, 0.5, 0.1, 0.08)))
    t = np.linspace(0, 10, 1001)
    y = 1.0 + 2 * 0.5 * (1 - np.exp(-np.clip(t - 0.7, 0, None) / 1.3))
    f = fit_step(t, y, du=0.5)
    assert math.isclose(f.K, 2.0, rel_tol=1e-6) and math.isclose(f.T, 1.3, rel_tol=1e-6)
    assert math.isclose(f.L, 0.7, rel_tol=1e-6)
    ku, pu = ultimate(TransferFunction([1.0], [1.0, 3.0, 3.0, 1.0]))  # 1/(s+1)^3: Ku = 8, wu = sqrt(3)
    assert math.isclose(ku, 8.0, rel_tol=1e-9) and math.isclose(pu, 2 * math.pi / math.sqrt(3), rel_tol=1e-9)


def test_relay() -> None:
    G = TransferFunction([1.0], [1.0, 3.0, 3.0, 1.0])
    r = relay_autotune(G, d=1.0, t_end=40.0, dt=0.01)
    # the describing function's estimate: within a few percent of the exact ultimate point
    assert abs(r.ku / 8.0 - 1) < 0.05 and abs(r.pu / (2 * math.pi / math.sqrt(3)) - 1) < 0.03
    h = relay_autotune(G, d=1.0, hysteresis=0.02, t_end=40.0, dt=0.01)
    assert math.isclose(h.ku, 4 / (math.pi * math.sqrt(h.amplitude ** 2 - 0.02 ** 2)))
    assert h.pu > r.pu  # hysteresis adds phase lag: a slower cycle
    p = relay_autotune(pneumatic_plant("default"), d=60.0, hysteresis=0.05, t_end=3.0)  # the valves as the relay
    assert p.ku > 0 and 0 < p.pu < 1.0 and set(np.unique(p.u)) <= {-60.0, 60.0}
    g = rule_gains("relay", G, d=1.0, t_end=40.0, dt=0.01)
    assert math.isclose(g.kp, 0.45 * r.ku)
    with pytest.raises(Exception, match="rule"):
        rule_gains("magic", G)


def test_with_gains_widens_adaptive_bounds() -> None:
    from aiactl import AIA
    a = with_gains(AIA(), 1e4, 2e4)
    assert a.kp == 1e4 and a.kp_max >= 1e4 and a.ki == 2e4


def test_linear_spread() -> None:
    sp = ScenarioSpread(n=6, seed=5, step_min=1.0, step_max=2.0, gain=0.3, time_constants=0.2, delay=0.5,
                        quantum=0.0, noise_std=0.0)
    a, b = sp.draw(WALK), sp.draw(WALK)
    assert a == b  # reproducible
    for s in a:
        f = s.factors
        assert 0.7 <= f["gain"] <= 1.3 and 0.8 <= f["time_constants"] <= 1.2 and 0.5 <= f["delay"] <= 1.5
        assert math.isclose(s.plant.dc_gain(), 3.0 * f["gain"]) and math.isclose(s.plant.delay, 0.08 * f["delay"])
        assert np.allclose(np.sort(s.plant.poles().real), np.sort(WALK.poles().real) / f["time_constants"])
        assert s.reference.initial == 0.0 and 1.0 <= abs(s.step) <= 2.0
    ss = sp.draw(WALK.as_state_space())
    assert [math.isclose(x.plant.dc_gain(), y.plant.dc_gain()) for x, y in zip(ss, a)] == [True] * 6
