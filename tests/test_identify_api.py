"""Argument checks and edge cases of the identification API (issue 13, API follow-ups)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from _clean_output import no_library_warnings  # noqa: F401  (autouse: no numpy/scipy warning escapes)
from aiactl import ident
from aiactl.ident._diagnostics import LR_REGION, RESPONSE_REL_LIMIT, with_alternatives

DT = 0.05


def _first_order(seed: int = 1) -> ident.IOData:
    u = ident.prbs_signal(200, DT, order=5, clock_period=2)
    return ident.make_data(lambda v: ident.simulate_tf([2], [1, 1], v, DT), u, DT, noise_std=0.01, seed=seed)


def _tf(num: list[float], den: list[float]) -> ident.TFModel:
    n = len(den) - 1
    return ident.TFModel(np.array(num), np.array(den), 0.01, 0.0, n, len(num) - 1, "zero", np.zeros(n),
                         100.0, 100.0, 0.0, "given", 1, 0)


def _dm(b: list[float], a: list[float]) -> ident.DiscreteModel:
    return ident.DiscreteModel(np.array(a), np.array(b), 1, 0.01, "arx", 100.0, 100.0, 0.0, 1, 0)


# ------------------------------------------------------------------------- plot_residuals


def test_plot_residuals_checks_a_given_analysis_against_its_arguments(tmp_path: Path) -> None:
    d = _first_order()
    m = ident.fit_tf(d, 1, 0, n_spread=0, init="arx")
    ra = ident.residual_analysis(m, d, 10)
    assert ident.plot_residuals(m, d, tmp_path / "a.png", analysis=ra).stat().st_size > 0
    assert ident.plot_residuals(m, d, tmp_path / "b.png", max_lag=10, analysis=ra).exists()  # consistent
    with pytest.raises(ValueError, match="max_lag = 25 does not match the analysis, computed up to lag 10"):
        ident.plot_residuals(m, d, tmp_path / "c.png", max_lag=25, analysis=ra)
    with pytest.raises(ValueError, match="initial_condition cannot be given with analysis="):
        ident.plot_residuals(m, d, tmp_path / "c.png", initial_condition="zero", analysis=ra)
    short = ident.IOData(d.t[:150], d.u[:150], d.y[:150])
    with pytest.raises(ValueError, match="holds 200 residuals but the data have 150 samples"):
        ident.plot_residuals(m, short, tmp_path / "c.png", analysis=ra)
    assert not (tmp_path / "c.png").exists()  # nothing written on bad arguments
    assert ident.plot_residuals(m, d, tmp_path / "d.png", max_lag=5, initial_condition="zero").exists()


# ------------------------------------------------------------------------- compare_orders tolerance


def test_order_selection_tolerance_applies_to_aic_and_bic() -> None:
    sel = ident.compare_orders(_first_order(), orders=[(1, 0), (2, 1), (3, 2)], n_spread=0, init="arx")
    for crit in ("aic", "bic"):
        vals = {(r.n_poles, r.n_zeros): (r.aic if crit == "aic" else r.bic) for r in sel.rows}
        low = min(vals.values())
        s0 = sel.reselect(crit)  # type: ignore[arg-type]
        assert s0.tolerance == 0.0 and vals[s0.recommended] == low
        # a tolerance: the fewest parameters within it of the minimum
        for tol in (0.5, 5.0, 1e6):
            s = sel.reselect(crit, tol)  # type: ignore[arg-type]
            ok = [k for k, v in vals.items() if v <= low + tol]
            assert s.tolerance == tol and s.recommended == min(ok, key=lambda k: k[0] + k[1])
        assert sel.reselect(crit, 1e6).recommended == (1, 0)  # type: ignore[arg-type]
        assert "within 1e+06 of the minimum" in sel.reselect(crit, 1e6).rule  # type: ignore[arg-type]
    for bad in (-1.0, math.nan, math.inf):
        with pytest.raises(ValueError, match="tolerance must be a finite number >= 0"):
            sel.reselect("aic", bad)


# ------------------------------------------------------------------------- dc_gain at a pole at s = 0 / z = 1


def test_dc_gain_of_an_integrator_is_signed_infinity_or_nan() -> None:
    assert _tf([2.0], [1.0, 4.0]).dc_gain == 0.5
    assert _tf([2.0], [1.0, 1.0, 0.0]).dc_gain == math.inf
    assert _tf([-2.0], [1.0, 1.0, 0.0]).dc_gain == -math.inf
    assert _tf([2.0], [1.0, -1.0, 0.0]).dc_gain == -math.inf   # s(s - 1): the ramp term is -2t
    assert _tf([2.0], [1.0, 0.0, 0.0]).dc_gain == math.inf     # double integrator
    assert math.isnan(_tf([1.0, 0.0], [1.0, 1.0, 0.0]).dc_gain)  # zero at the origin too
    assert _dm([0.0, 0.5], [1.0, -0.5]).dc_gain == 1.0
    assert _dm([0.0, 0.5], [1.0, -1.0]).dc_gain == math.inf
    assert _dm([0.0, -0.5], [1.0, -1.0]).dc_gain == -math.inf
    assert _dm([0.0, 0.5], [1.0, -2.0, 1.0]).dc_gain == math.inf  # double pole at z = 1
    assert _dm([0.0, 0.5], [1.0, -2.5, 1.5]).dc_gain == -math.inf  # (1 - q^-1)(1 - 1.5 q^-1): C(1) < 0,
    # the ramp term is negative (the unstable mode then dominates: documented)
    assert math.isnan(_dm([0.0, 0.5, -0.5], [1.0, -1.0]).dc_gain)


@pytest.mark.parametrize("b", [[0.0, 0.5], [0.0, -0.5]])
@pytest.mark.parametrize("a", [[1.0, -1.0], [1.0, -2.0, 1.0], [1.0, -1.5, 0.5], [1.0, -0.5, -0.5]])
def test_dc_gain_sign_is_the_direction_the_step_response_drifts(a: list[float], b: list[float]) -> None:
    m = _dm(b, a)
    y = ident.discrete_sim(np.array(b), np.array(a), np.ones(400))
    assert math.isinf(m.dc_gain) and math.copysign(1.0, m.dc_gain) == math.copysign(1.0, y[-1])
    assert abs(y[-1]) > 5 * abs(y[40])  # it drifts: no finite static gain


# ------------------------------------------------------------------------- steiglitz_mcbride arguments


def test_steiglitz_mcbride_validates_its_start() -> None:
    u = ident.prbs_signal(100, 0.1, order=5)
    y = ident.discrete_sim(np.array([0.0, 0.5]), np.array([1.0, -0.8]), u)
    f, b, _ = ident.steiglitz_mcbride(u, y, 1, 1, 1, [1.0, -0.3])
    assert np.allclose(f, [1.0, -0.8], atol=1e-9) and np.allclose(b, [0.0, 0.5], atol=1e-9)
    cases = [([1.0, -0.3, 0.1], "f0 must hold nf \\+ 1 = 2 coefficients"),
             ([1.0, math.nan], "f0 must be finite"),
             ([2.0, -0.3], "f0 must be monic"),
             ([1.0, -1.0], "f0 must be stable .* largest root magnitude is 1"),
             ([1.0, -1.2], "f0 must be stable")]
    for f0, msg in cases:
        with pytest.raises(ValueError, match=msg):
            ident.steiglitz_mcbride(u, y, 1, 1, 1, f0)
    with pytest.raises(ValueError, match="same length"):
        ident.steiglitz_mcbride(u, y[:-1], 1, 1, 1, [1.0, -0.3])
    with pytest.raises(ValueError, match="nf must be an integer >= 1"):
        ident.steiglitz_mcbride(u, y, 1, 0, 1, [1.0])


# ------------------------------------------------------------------------- stability_margin


def test_stability_margin_bounds_every_pole_exactly() -> None:
    dt = 0.01
    u = ident.prbs_signal(1500, dt, order=7, clock_period=10, seed=1)
    num, den = [3.0], [1.0, 4.0, 3.0]  # poles -1, -3
    d = ident.IOData(np.arange(1500) * dt, u, ident.simulate_tf(num, den, u, dt))
    free = ident.fit_tf(d, 2, 0, n_spread=0, diagnose=False)
    inactive = ident.fit_tf(d, 2, 0, n_spread=0, diagnose=False, stability_margin=0.5)
    assert np.allclose(np.sort(inactive.poles.real), [-3.0, -1.0], rtol=1e-6)
    assert inactive.cost <= free.cost * (1 + 1e-6) + 1e-20
    bound = ident.fit_tf(d, 2, 0, n_spread=0, diagnose=False, stability_margin=2.0)
    assert np.all(bound.poles.real <= -2.0 * (1 - 1e-9))
    assert any("stability margin is active" in w for w in bound.warnings)
    assert bound.cost > free.cost  # the truth is outside the bound: the fit is worse
    for bad, msg in ((-1.0, "stability_margin must be a finite number"), (math.nan, "stability_margin")):
        with pytest.raises(ValueError, match=msg):
            ident.fit_tf(d, 2, 0, stability_margin=bad)
    with pytest.raises(ValueError, match="stability_margin needs stability='enforce'"):
        ident.fit_tf(d, 2, 0, stability="free", stability_margin=1.0)


# ------------------------------------------------------------------------- response spread


def test_a_second_fit_in_the_likelihood_region_that_extrapolates_differently_undetermines_the_response() -> None:
    d = _first_order()
    m = ident.fit_tf(d, 1, 0, n_spread=0, init="arx")
    idf = m.identifiability
    assert idf is not None and idf.determined and idf.response_spread <= RESPONSE_REL_LIMIT
    num, den = np.asarray(m.num), np.asarray(m.den)
    close = with_alternatives(idf, num, den, m.dt, [(num * 1.005, den)], m.poles, m.n_est)
    assert close.determined and close.response_spread == pytest.approx(0.005, rel=1e-6)
    far = with_alternatives(idf, num, den, m.dt, [(num * 1.05, den)], m.poles, m.n_est)
    assert not far.determined and not far.response_determined
    assert far.response_spread == pytest.approx(0.05, rel=1e-6)
    assert any("another fit as good on the estimation data" in w for w in far.warnings) and far.suggestion
    assert LR_REGION == pytest.approx(6.6349, abs=1e-4)  # chi-square(1) 99 %
