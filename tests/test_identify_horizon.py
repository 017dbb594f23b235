"""What the data determine beyond the record (issue 13, benchmark items a and b)."""

from __future__ import annotations

import numpy as np

from _clean_output import no_library_warnings  # noqa: F401  (autouse: no numpy/scipy warning escapes)
from aiactl import ident
from aiactl.ident._diagnostics import RESPONSE_REL_LIMIT

DT, N = 0.01, 2000


def _data(num: list[float], den: list[float], u: np.ndarray, seed: int) -> tuple[ident.IOData, np.ndarray]:
    y0 = ident.simulate_tf(np.array(num), np.array(den), u, DT)
    y = y0 + np.random.default_rng(1000 * seed + 17).normal(0.0, 0.01 * np.max(np.abs(y0)), N)
    return ident.IOData(np.arange(N) * DT, u, y), y0


def test_a_step_on_a_near_integrator_does_not_determine_the_response_over_twice_the_record() -> None:
    num, den = [0.04], [1.0, 2.02, 0.04]  # 0.04/((s+0.02)(s+2)): tau = 50 s against a 20 s record
    d, _ = _data(num, den, ident.step_signal(N, DT), 0)
    m = ident.fit_tf(d, 2, 0)
    idf = m.identifiability
    assert idf is not None and idf.response_horizon == 2 * N * DT
    assert idf.response_halfwidth > RESPONSE_REL_LIMIT and not idf.response_determined
    assert not idf.determined
    assert any("not the response beyond the record" in w for w in m.warnings)
    # the band is honest: the true 40 s step response lies inside it
    band = m.response_band()
    assert band is not None
    y_true = ident.simulate_tf(np.array(num), np.array(den), np.ones(2 * N), DT)
    assert np.max(np.abs(band.step - y_true)) <= 2.576 * np.max(band.step_std)


def test_a_prbs_on_a_damped_plant_determines_the_response() -> None:
    d, _ = _data([4.0], [1.0, 0.4, 4.0], ident.prbs_signal(N, DT, 1.0, order=7, clock_period=20, seed=1), 0)
    m = ident.fit_tf(d, 2, 0)
    assert m.identifiability is not None and m.identifiability.response_determined and m.identifiability.determined
    assert m.recommended is m


def test_an_undetermined_dipole_is_reduced_to_the_model_the_data_support() -> None:
    """The paper's plant, 12 s of a 0.2 s-bit PRBS: the OE optimum puts a pole on the stability
    bound with a zero next to it; the pair is not needed, and the reduced model extrapolates."""
    num, den = [0.3149, 3.325, 0.6925], [1.0, 5.793, 2.241, 0.2154]
    d, y0 = _data(num, den, ident.prbs_signal(N, DT, 1.0, order=7, clock_period=20, seed=1), 0)
    m = ident.fit_tf(d, 3, 2)
    c_true = float(np.mean((d.y[: m.n_est] - y0[: m.n_est]) ** 2))
    assert m.cost <= c_true  # the optimum, not a local minimum
    rec = m.recommended
    assert (rec.n_poles, rec.n_zeros) == (2, 1) and m.identifiability is not None
    assert m.identifiability.reduced is rec
    assert any("do not need the pair" in w for w in m.warnings)
    step = np.ones(2 * N)
    y_true = ident.simulate_tf(np.array(num), np.array(den), step, DT)

    def err(model: ident.TFModel) -> float:
        return float(np.max(np.abs(model.simulate(step, initial_condition="zero") - y_true)) / np.max(y_true))

    assert err(rec) < 0.5 * err(m)


def test_a_slow_pair_the_data_need_but_cannot_place_is_bounded_not_extrapolated() -> None:
    """The same data set, noise seed 51: the integrator/zero pair passes the reduction test (the
    data need the slow creep), but not its slowness: the fit with every pole at least as fast as
    the fastest bound the data accept is as good, and it is the recommended model."""
    num, den = [0.3149, 3.325, 0.6925], [1.0, 5.793, 2.241, 0.2154]
    d, _ = _data(num, den, ident.prbs_signal(N, DT, 1.0, order=7, clock_period=20, seed=1), 51)
    m = ident.fit_tf(d, 3, 2)
    idf = m.identifiability
    assert idf is not None and idf.reduced is None and idf.bounded is not None
    bnd = m.recommended
    assert bnd is idf.bounded and (bnd.n_poles, bnd.n_zeros) == (3, 2)
    t_est = m.n_est * DT
    # what the method guarantees: a bound of at least 1/T_est holds exactly, and the fit is as good
    # by the same likelihood-ratio test as the reduction (chi-square(2) 99 % / BIC's 2 ln N)
    rate = -float(np.max(bnd.poles.real))
    assert rate >= (1.0 / t_est) * (1 - 1e-9)
    thr = max(9.2103, 2.0 * np.log(m.n_est))
    assert m.n_est * np.log(bnd.cost / m.cost) < thr
    assert any("but not that slow" in w for w in m.warnings)
    assert not idf.determined
    step = np.ones(2 * N)
    y_true = ident.simulate_tf(np.array(num), np.array(den), step, DT)

    def err(model: ident.TFModel) -> float:
        return float(np.max(np.abs(model.simulate(step, initial_condition="zero") - y_true)) / np.max(y_true))

    assert err(bnd) < 0.5 * err(m)  # on this record: 0.5 % against 18 %
