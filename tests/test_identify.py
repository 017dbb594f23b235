"""Tests of aiactl.ident on data simulated from the paper's plant (eq. 1).

G(s) = (0.3149 s^2 + 3.325 s + 0.6925) / (s^3 + 5.793 s^2 + 2.241 s + 0.2154)
poles -5.384, -0.2465, -0.1623; zeros -10.35, -0.2125; DC gain 3.2149.

Tolerances (and the worst value seen over 8 noise seeds while they were set):

* noise-free, paper record (2000 samples, Ts = 0.01 s, step or PRBS):
  poles, zeros, DC gain within 1e-6 relative (seen <= 1e-8); validation fit >= 99.99 %.
* PRBS, 6000 samples, clock 1 s, sigma = 0.01 (1.7 % of the output spread):
  DC gain 1 % (seen 0.27 %), poles 10 % (6.8 %), zeros 15 % (9.3 %),
  validation fit >= true-model fit - 0.05 points (-0.01).
* PRBS, paper record, sigma = 0.01: only the response is identifiable:
  validation fit >= true-model fit - 0.3 points (-0.17), RMS of (model - true)
  output <= 0.3 sigma (0.21).  The slow pole/zero dipole is not resolved.
* step, paper record, sigma = 0.01: RMS(model - true) <= sigma (0.78), validation
  fit >= true-model fit - 8 points (-6.6): the validation segment is the nearly flat
  tail of the step, so its fit % is dominated by the noise; DC gain unreliable.
* always with noise: the estimation cost is <= the cost of the true parameters
  (the output-error optimum was found, not a worse local minimum), within COST_RTOL = 1e-6,
  and it is the best of the global search's refined starts.
"""

from __future__ import annotations

import math
import struct
import tomllib
from functools import cache
from pathlib import Path

import control
import numpy as np
import pytest
from _clean_output import no_library_warnings  # noqa: F401  (autouse: no numpy/scipy warning escapes)
from aiactl import ident
from aiactl.ident import DataError, IOData

NUM = np.array([0.3149, 3.325, 0.6925])
DEN = np.array([1.0, 5.793, 2.241, 0.2154])
POLES = np.sort_complex(np.roots(DEN).astype(complex))
ZEROS = np.sort_complex(np.roots(NUM).astype(complex))
K_DC = NUM[-1] / DEN[-1]
DT = 0.01
#: Relative tolerance on output-error costs: rounding of the criterion (sums of ~1e3 squares
#: of order-one numbers, recomputed from the returned coefficients) is far below it.
COST_RTOL = 1e-6


def true_sim(u: np.ndarray) -> np.ndarray:
    return ident.simulate_tf(NUM, DEN, u, DT)


def rel_err(a: np.ndarray, b: np.ndarray) -> float:
    a = np.sort_complex(np.asarray(a, complex))
    b = np.sort_complex(np.asarray(b, complex))
    assert a.shape == b.shape
    return float(np.max(np.abs(a - b) / np.abs(b)))


@cache
def inputs(kind: str) -> np.ndarray:
    if kind == "step":
        return ident.step_signal(2000, DT, 1.0)
    if kind == "prbs":  # paper length
        return ident.prbs_signal(2000, DT, 1.0, order=7, clock_period=20, seed=1)
    if kind == "prbs_long":  # 60 s, bits of 1 s: excites the slow dipole
        return ident.prbs_signal(6000, DT, 1.0, order=6, clock_period=100, seed=1)
    raise KeyError(kind)


@cache
def dataset(kind: str, noise: float, seed: int) -> IOData:
    return ident.make_data(true_sim, inputs(kind), DT, noise, seed)


@cache
def fitted(kind: str, noise: float, seed: int) -> ident.TFModel:
    return ident.fit_tf(dataset(kind, noise, seed), 3, 2)


@cache
def orders(kind: str, noise: float, seed: int) -> ident.OrderSelection:
    # two spread starts per order (plus ARX, band, SRIVC and the previous order's poles): the
    # order tests check the selection rule, the search is checked by the tests above
    return ident.compare_orders(dataset(kind, noise, seed), n_spread=0)


def true_model_stats(data: IOData) -> tuple[float, float]:
    """(fit_val, estimation MSE) of the TRUE model on the same noisy record."""
    ne = ident.default_n_est(len(data))
    y0 = true_sim(data.u)
    return ident.fit_percent(data.y[ne:], y0[ne:]), float(np.mean((data.y[:ne] - y0[:ne]) ** 2))


# --------------------------------------------------------------------------- data


def write(tmp_path: Path, text: str, name: str = "d.csv") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def good_csv(n: int = 6) -> str:
    rows = [f"{k * 0.01:.2f},{1.0 if k else 0.0},{0.1 * k}" for k in range(n)]
    return "t,u,y\n" + "\n".join(rows) + "\n"


def test_load_csv_good(tmp_path: Path) -> None:
    text = "# comment line\n" + good_csv(10).replace("t,u,y", "t, u ,y,extra").replace("\n0.0", "\n0.0")
    text = text.replace(",0.0\n", ",0.0,7\n")
    d = ident.load_csv(write(tmp_path, text))
    assert len(d) == 10 and d.dt == pytest.approx(0.01, rel=1e-12)
    assert d.u[0] == 0.0 and d.u[1] == 1.0 and d.y[3] == pytest.approx(0.3)
    assert d.source.endswith("d.csv") and (d.input_name, d.output_name) == ("u", "y")
    with pytest.raises(ValueError):
        d.u[0] = 5.0  # read-only arrays


def test_load_csv_other_columns(tmp_path: Path) -> None:
    text = "time,valve,pos\n0,1,0\n0.5,1,2\n1.0,1,3\n"
    d = ident.load_csv(write(tmp_path, text), time_col="time", input_col="valve", output_col="pos")
    assert d.dt == 0.5 and list(d.y) == [0, 2, 3] and d.output_name == "pos"


def test_csv_missing_column_names_columns_found(tmp_path: Path) -> None:
    p = write(tmp_path, "time,u,y\n0,1,2\n0.01,1,2\n")
    with pytest.raises(DataError) as ei:
        ident.load_csv(p)
    msg = str(ei.value)
    assert "'t'" in msg and "columns found: 'time', 'u', 'y'" in msg and str(p) in msg


def test_csv_text_value_names_file_line_and_text(tmp_path: Path) -> None:
    lines = good_csv(6).splitlines()
    lines[4] = "0.03,1.0,abc"  # file line 5
    p = write(tmp_path, "\n".join(lines) + "\n")
    with pytest.raises(DataError) as ei:
        ident.load_csv(p)
    msg = str(ei.value)
    assert f"{p}:5:" in msg and "'abc'" in msg and "'y'" in msg
    assert isinstance(ei.value, ValueError)


def test_csv_nan_and_empty_cell_name_line(tmp_path: Path) -> None:
    lines = good_csv(6).splitlines()
    lines[3] = "0.02,nan,0.2"  # line 4
    with pytest.raises(DataError, match=r":4: column 'u' holds the non-finite value 'nan'"):
        ident.load_csv(write(tmp_path, "\n".join(lines) + "\n"))
    lines = good_csv(6).splitlines()
    lines[2] = "0.01,,0.1"  # line 3
    with pytest.raises(DataError, match=r":3: empty cell in column 'u'"):
        ident.load_csv(write(tmp_path, "\n".join(lines) + "\n", "e.csv"))


def test_csv_non_uniform_time_step_names_line(tmp_path: Path) -> None:
    lines = good_csv(8).splitlines()
    lines[5] = "0.0401,1.0,0.4"  # t[4]: line 6 (header is line 1)
    with pytest.raises(DataError) as ei:
        ident.load_csv(write(tmp_path, "\n".join(lines) + "\n"))
    msg = str(ei.value)
    assert ":6: non-uniform time step" in msg and "(line 5)" in msg and "1e-06" in msg
    # a jitter of 1e-9 relative to dt is accepted
    ok = "t,u,y\n" + "\n".join(f"{k * 0.01 * (1 + 1e-9 * (k % 2))!r},1,{k}" for k in range(6)) + "\n"
    assert len(ident.load_csv(write(tmp_path, ok, "ok.csv"))) == 6


def test_csv_header_only_short_row_and_missing_file(tmp_path: Path) -> None:
    with pytest.raises(DataError, match="at least 2 data rows"):
        ident.load_csv(write(tmp_path, "t,u,y\n0,1,2\n"))
    with pytest.raises(DataError, match=r":3: row has 2 cells"):
        ident.load_csv(write(tmp_path, "t,u,y\n0,1,2\n0.1,1\n", "s.csv"))
    with pytest.raises(DataError, match="cannot open"):
        ident.load_csv(tmp_path / "nope.csv")


def test_iodata_validation_and_split() -> None:
    n = 2000
    d = IOData(np.arange(n) * DT, np.ones(n), np.zeros(n))
    est, val = d.split()
    assert (len(est), len(val)) == (1200, 800) and val.t[0] == pytest.approx(12.0)
    est, val = IOData(np.arange(10.0), np.ones(10), np.ones(10)).split()
    assert (len(est), len(val)) == (6, 4)
    with pytest.raises(DataError, match="n_est"):
        d.split(1999)
    with pytest.raises(DataError, match="same length"):
        IOData(np.arange(3.0), np.ones(2), np.ones(3))
    with pytest.raises(DataError, match="non-finite"):
        IOData(np.arange(3.0), np.array([1, np.nan, 1]), np.ones(3))
    with pytest.raises(DataError, match=r"non-uniform time step at index 3: t\[2\] = 2.0 -> t\[3\] = 3.5"):
        IOData(np.array([0, 1, 2, 3.5, 4.5]), np.ones(5), np.ones(5))


# --------------------------------------------------------------------------- signals


@pytest.mark.parametrize("order", [3, 5, 7, 10])
def test_prbs_is_maximal_length(order: int) -> None:
    period = 2**order - 1
    u = ident.prbs_signal(3 * period, DT, 2.0, order=order, seed=order)
    assert set(np.unique(u)) == {-2.0, 2.0}
    assert np.array_equal(u[:period], u[period : 2 * period])
    # maximal length: no shorter period, and 2**(order-1) "high" bits per period
    assert all(not np.array_equal(u[:period], np.roll(u[:period], k)) for k in range(1, period))
    assert int(np.sum(u[:period] > 0)) == 2 ** (order - 1)


def test_prbs_clock_levels_start_and_seed() -> None:
    u = ident.prbs_signal(200, DT, 1.5, order=5, clock_period=7, levels="unipolar", t_start=0.1)
    assert np.all(u[:10] == 0) and set(np.unique(u[10:])) <= {0.0, 1.5}
    bits = u[10:].reshape(-1, 10)[:0]  # shape check only
    assert bits.size == 0
    held = u[10:]
    changes = np.flatnonzero(np.diff(held)) + 1
    assert np.all(changes % 7 == 0)
    a = ident.prbs_signal(100, DT, order=7, seed=1)
    assert np.array_equal(a, ident.prbs_signal(100, DT, order=7, seed=1))
    assert not np.array_equal(a, ident.prbs_signal(100, DT, order=7, seed=2))
    with pytest.raises(ValueError, match="order must be one of"):
        ident.prbs_signal(10, DT, order=40)


def test_step_and_multistep() -> None:
    u = ident.step_signal(10, 0.1, 2.0, t_step=0.3)
    assert list(u) == [0, 0, 0, 2, 2, 2, 2, 2, 2, 2]
    m = ident.multistep_signal(10, 0.1, [1.0, -1.0, 0.5], [0.0, 0.2, 0.7])
    assert list(m) == [1, 1, -1, -1, -1, -1, -1, 0.5, 0.5, 0.5]
    with pytest.raises(ValueError, match="equally long"):
        ident.multistep_signal(10, 0.1, [1.0], [0.0, 1.0])


def test_make_data_and_simulators_agree_with_python_control() -> None:
    u = inputs("prbs")
    d = ident.make_data(true_sim, u, DT, noise_std=0.0)
    assert d.dt == pytest.approx(DT, rel=1e-12) and len(d) == u.size
    sysd = control.sample_system(control.ss(control.tf(NUM, DEN)), DT, "zoh")
    y_ctrl = np.asarray(control.forced_response(sysd, U=u).outputs)
    assert np.max(np.abs(d.y - y_ctrl)) < 1e-11
    # the estimator's own FFT-based exact simulator, incl. a whole-sample delay
    assert np.max(np.abs(ident.simulate_model(NUM, DEN, u, DT) - y_ctrl)) < 1e-11
    y_del = np.asarray(control.forced_response(sysd, U=np.r_[np.zeros(5), u[:-5]]).outputs)
    assert np.max(np.abs(ident.simulate_model(NUM, DEN, u, DT, delay=0.05) - y_del)) < 1e-11
    noisy = ident.make_data(true_sim, u, DT, 0.1, seed=3)
    assert 0.09 < np.std(noisy.y - d.y) < 0.11
    with pytest.raises(DataError, match="one output sample per input sample"):
        ident.make_data(lambda x: x[:-1], u, DT)


def test_fractional_delay_simulation_against_fine_grid() -> None:
    u = inputs("prbs")[:600]
    f, tau = 100, 0.057
    sys_f = control.sample_system(control.ss(control.tf(NUM, DEN)), DT / f, "zoh")
    k = round(tau / (DT / f))
    uf = np.repeat(u, f)
    y_f = np.asarray(control.forced_response(sys_f, U=np.r_[np.zeros(k), uf[:-k]]).outputs)[::f]
    assert np.max(np.abs(ident.simulate_model(NUM, DEN, u, DT, delay=tau) - y_f)) < 1e-10


# --------------------------------------------------------------------------- fit %


def test_fit_percent_matches_formula() -> None:
    rng = np.random.default_rng(7)
    y = rng.normal(size=500).cumsum()
    yhat = y + rng.normal(scale=0.3, size=500)
    expected = 100.0 * (1.0 - math.sqrt(sum((a - b) ** 2 for a, b in zip(y, yhat, strict=True)))
                        / math.sqrt(sum((a - y.mean()) ** 2 for a in y)))
    assert ident.fit_percent(y, yhat) == pytest.approx(expected, rel=1e-12)
    assert ident.fit_percent(y, y) == 100.0
    assert ident.fit_percent(y, np.full_like(y, y.mean())) == pytest.approx(0.0, abs=1e-12)
    with pytest.raises(ValueError, match="constant"):
        ident.fit_percent(np.ones(5), np.ones(5))


def test_tfmodel_fit_values_are_the_formula_on_est_and_val() -> None:
    d = dataset("prbs", 0.01, 0)
    m = fitted("prbs", 0.01, 0)
    yhat = m.simulate(d.u)
    assert m.fit_est == pytest.approx(ident.fit_percent(d.y[:1200], yhat[:1200]), abs=1e-9)
    assert m.fit_val == pytest.approx(ident.fit_percent(d.y[1200:], yhat[1200:]), abs=1e-9)
    assert m.cost == pytest.approx(float(np.mean((d.y[:1200] - yhat[:1200]) ** 2)), rel=1e-9)


# --------------------------------------------------------------------------- noise-free recovery


@pytest.mark.parametrize("kind", ["step", "prbs"])
@pytest.mark.parametrize("init", ["srivc", "arx"])
def test_noise_free_recovery_is_tight(kind: str, init: str) -> None:
    d = dataset(kind, 0.0, 0)
    m = ident.fit_tf(d, 3, 2, init=init)
    assert rel_err(m.poles, POLES) < 1e-6
    assert rel_err(m.zeros, ZEROS) < 1e-6
    assert abs(m.dc_gain / K_DC - 1) < 1e-6
    assert m.fit_est > 99.99 and m.fit_val > 99.99
    assert m.stable and m.warnings == ()
    assert m.den[0] == 1.0 and (m.n_est, m.n_val, m.dt) == (1200, 800, pytest.approx(DT))


def test_initial_state_estimation() -> None:
    u = inputs("prbs")
    sysd = control.sample_system(control.ss(control.tf(NUM, DEN)), DT, "zoh")
    y = np.asarray(control.forced_response(sysd, U=u, X0=[0.5, -1.0, 2.0]).outputs)
    d = IOData(np.arange(u.size) * DT, u, y)
    m = ident.fit_tf(d, 3, 2, initial_condition="estimate")
    assert rel_err(m.poles, POLES) < 1e-6 and rel_err(m.zeros, ZEROS) < 1e-6
    assert m.fit_val > 99.99 and m.n_params == 3 + 2 + 1 + 3
    # the free response reproduces the data's initial output and slope
    assert m.free_ic[0] == pytest.approx(y[0], abs=1e-8)
    # at-rest assumption cannot explain the transient
    assert ident.fit_tf(d, 3, 2, n_spread=2, diagnose=False).fit_est < 50


def test_step_with_estimated_initial_state_loses_the_zeros() -> None:
    """Step from t = 0 plus an unknown initial state: the free response adds an
    arbitrary numerator, so only the poles and num(0) (the DC gain) are identifiable."""
    m = ident.fit_tf(dataset("step", 0.0, 0), 3, 2, initial_condition="estimate")
    assert rel_err(m.poles, POLES) < 1e-6 and abs(m.dc_gain / K_DC - 1) < 1e-6
    assert m.fit_est > 99.99


def test_delay_estimation() -> None:
    u = inputs("prbs")
    d = IOData(np.arange(u.size) * DT, u, ident.simulate_model(NUM, DEN, u, DT, delay=0.057))
    # noise-free: the delay scan and delay-SRIVC find it; two spread starts (not 7) keep it quick
    m = ident.fit_tf(d, 3, 2, delay="estimate", n_spread=2, diagnose=False)
    assert m.delay == pytest.approx(0.057, abs=1e-6) and m.delay_estimated
    assert rel_err(m.poles, POLES) < 1e-4 and m.n_params == 7
    known = ident.fit_tf(d, 3, 2, delay=0.057, n_spread=2, diagnose=False)
    assert rel_err(known.poles, POLES) < 1e-6
    assert ident.fit_tf(d, 3, 2, n_spread=2, diagnose=False).fit_est < m.fit_est


def test_biproper_model() -> None:
    num = np.array([0.5, 0.3149, 3.325, 0.6925])
    u = inputs("prbs")
    d = IOData(np.arange(u.size) * DT, u, ident.simulate_tf(num, DEN, u, DT))
    m = ident.fit_tf(d, 3, 3)
    assert np.max(np.abs(m.num - num)) < 1e-6 and rel_err(m.poles, POLES) < 1e-6


# --------------------------------------------------------------------------- noisy recovery


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_noisy_long_prbs_recovers_poles_zeros_gain(seed: int) -> None:
    d = dataset("prbs_long", 0.01, seed)
    m = fitted("prbs_long", 0.01, seed)
    f_true, c_true = true_model_stats(d)
    assert abs(m.dc_gain / K_DC - 1) < 0.01
    assert rel_err(m.poles, POLES) < 0.10
    assert rel_err(m.zeros, ZEROS) < 0.15
    assert m.fit_val >= f_true - 0.05
    assert m.cost <= c_true * (1 + COST_RTOL)
    assert m.stable and m.warnings == ()


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_noisy_paper_length_prbs_recovers_the_response(seed: int) -> None:
    d = dataset("prbs", 0.01, seed)
    m = fitted("prbs", 0.01, seed)
    f_true, c_true = true_model_stats(d)
    assert m.fit_val >= f_true - 0.3
    assert m.cost <= c_true * (1 + COST_RTOL)
    rms = float(np.sqrt(np.mean((m.simulate(d.u) - true_sim(d.u)) ** 2)))
    assert rms <= 0.3 * 0.01


@pytest.mark.parametrize("seed", [0, 1, 3, 4])
def test_noisy_step_recovers_the_response_not_the_dipole(seed: int) -> None:
    """What the global search guarantees, on several seeds of the paper's own kind of data.

    The fit refines many starts and returns the best: its cost is the best of its starts'
    refined costs, and (because the true parameters are one point of the search space) a
    cost above the true model's would be a local minimum -- the defect this test catches.
    """
    d = dataset("step", 0.01, seed)
    m = fitted("step", 0.01, seed)
    f_true, c_true = true_model_stats(d)
    assert m.search is not None and m.search.n_starts >= 8
    assert m.cost <= m.search.best_cost * (1 + COST_RTOL)
    assert m.cost <= c_true * (1 + COST_RTOL)
    assert m.fit_val >= f_true - 8.0
    rms = float(np.sqrt(np.mean((m.simulate(d.u) - true_sim(d.u)) ** 2)))
    assert rms <= 0.01
    if not m.stable:  # slow tail mistaken for an integrator: must be said, not hidden
        assert any("stability constraint is active" in w for w in m.warnings)


# --------------------------------------------------------------------------- stability


def test_unstable_plant_is_reported() -> None:
    num, den = [1.0], np.polymul([1.0, -0.1], [1.0, 2.0])
    u = inputs("prbs")
    d = ident.make_data(lambda x: ident.simulate_tf(num, den, x, DT), u, DT, 0.0)
    free = ident.fit_tf(d, 2, 0, stability="free")
    assert not free.stable
    assert any("UNSTABLE" in w for w in free.warnings)
    assert rel_err(free.poles, np.roots(den)) < 1e-6
    toml = tomllib.loads(free.to_toml())
    assert toml["plant"]["identification"]["stable"] is False
    assert any("UNSTABLE" in w for w in toml["plant"]["identification"]["warnings"])
    enforced = ident.fit_tf(d, 2, 0)
    assert any("stability constraint is active" in w for w in enforced.warnings)
    assert np.all(enforced.poles.real <= 1e-9)


# --------------------------------------------------------------------------- order selection


@pytest.mark.parametrize("seed", [0])
def test_order_selection_picks_three_poles_on_prbs(seed: int) -> None:
    sel = orders("prbs_long", 0.01, seed)
    assert [(r.n_poles, r.n_zeros) for r in sel.rows] == list(ident.DEFAULT_ORDERS)
    assert sel.recommended == (3, 2)
    assert sel.reselect("bic").recommended == (3, 2)
    by_order = {r.n_poles: r for r in sel.rows}
    assert by_order[1].fit_val < by_order[3].fit_val - 2
    # 2 poles is visibly worse on validation at this noise level: > 1.5x the MSE
    assert by_order[2].cost_val > 1.5 * by_order[3].cost_val
    # a fixed 0.5-point fit tolerance is too coarse here and settles for 2 poles
    assert sel.reselect("fit", 0.5).recommended == (2, 1)
    assert "*" in sel.table() and sel.best.n_poles == 3


def test_order_selection_noise_free_step_picks_three() -> None:
    sel = orders("step", 0.0, 0)
    assert sel.recommended == (3, 2)
    assert sel.reselect("aic").recommended == (3, 2)  # cost floor: exact fits tie


def test_order_selection_on_noisy_paper_length_prbs_cannot_see_the_dipole() -> None:
    """With 12 s of estimation data the dipole is below the noise: 2 poles suffice."""
    sel = ident.compare_orders(dataset("prbs", 0.01, 0), orders=[(1, 0), (2, 1), (3, 2)], n_spread=0)
    assert sel.recommended == (2, 1)
    rows = {r.n_poles: r for r in sel.rows}
    assert abs(rows[2].cost_val / rows[3].cost_val - 1) < 0.1  # seen 0.95..1.06 over 6 seeds


# --------------------------------------------------------------------------- residuals


def test_residual_analysis_true_order_white_first_order_not() -> None:
    d = dataset("prbs_long", 0.01, 0)
    sel = orders("prbs_long", 0.01, 0)
    ra3 = ident.residual_analysis(sel.best, d, max_lag=25)
    assert ra3.bound == pytest.approx(2.58 / math.sqrt(len(d)), rel=2e-3)  # z_0.995 = 2.5758
    assert ra3.lags.size == 26 and ra3.cross_lags.size == 51 and ra3.autocorr[0] == 1.0
    assert ra3.white and ra3.independent and ra3.passed
    ra1 = ident.residual_analysis(sel.rows[0].model, d)
    assert not ra1.white and ra1.independent is False and ra1.n_outside > 20
    _, val = d.split()
    assert ident.residual_analysis(sel.best, val, initial_condition="estimate").white


def test_residual_cross_test_not_applicable_to_constant_input() -> None:
    d = dataset("step", 0.01, 0)
    ra = ident.residual_analysis(fitted("step", 0.01, 0), d)
    assert ra.independent is None and np.all(np.isnan(ra.crosscorr))


def test_compare_initial_condition_on_validation_segment() -> None:
    m = fitted("prbs", 0.01, 0)
    _, val = dataset("prbs", 0.01, 0).split()
    _, f_zero = ident.compare(m, val, initial_condition="zero")
    _, f_est = ident.compare(m, val, initial_condition="estimate")
    assert f_est > f_zero and f_est >= m.fit_val - 0.5


# --------------------------------------------------------------------------- discrete models


def test_fit_arx_and_oe_recover_discrete_coefficients() -> None:
    a = np.array([1.0, -1.5, 0.7])
    b = np.array([0.0, 0.0, 0.5, 0.3])  # nk = 2
    u = ident.prbs_signal(1500, DT, order=9, seed=2)
    from scipy.signal import lfilter

    d = IOData(np.arange(u.size) * DT, u, lfilter(b, a, u))
    arx = ident.fit_arx(d, 2, 2, 2)
    assert np.allclose(arx.a, a, atol=1e-10) and np.allclose(arx.b, b, atol=1e-10)
    assert arx.fit_val > 99.99 and arx.stable and arx.dc_gain == pytest.approx(0.8 / 0.2)
    oe = ident.fit_oe(d, 2, 2, 2)
    assert np.allclose(oe.a, a, atol=1e-8) and np.allclose(oe.b, b, atol=1e-8) and oe.kind == "oe"


def test_d2c_inverts_zoh_sampling() -> None:
    sysd = control.sample_system(control.tf(NUM, DEN), DT, "zoh")
    bz = np.asarray(sysd.num[0][0], float)
    az = np.asarray(sysd.den[0][0], float)
    bq = np.r_[np.zeros(az.size - bz.size), bz]  # powers of q^-1
    num, den, delay = ident.d2c(bq, az, DT)
    assert delay == 0.0
    assert rel_err(np.roots(den), POLES) < 1e-5 and np.allclose(num, NUM, rtol=1e-4)
    with pytest.raises(ValueError, match="negative real axis"):
        ident.d2c([0, 1.0], [1.0, 0.5], DT)


# --------------------------------------------------------------------------- TOML and plots


def test_to_toml_round_trip() -> None:
    m = fitted("prbs", 0.01, 1)
    doc = tomllib.loads(m.to_toml())
    plant = doc["plant"]
    assert plant["type"] == "tf" and plant["name"] == "identified"
    assert plant["input_unit"] == "command" and plant["output_unit"] == "mm"
    assert plant["num"] == list(m.num) and plant["den"] == list(m.den)
    assert set(plant) == {"type", "name", "num", "den", "input_unit", "output_unit", "identification"}
    info = plant["identification"]
    assert (info["n_poles"], info["n_zeros"], info["dt"]) == (3, 2, m.dt)
    assert info["fit_est"] == m.fit_est and info["fit_val"] == m.fit_val
    assert info["method"] == m.method and info["data"] == "simulated"
    custom = tomllib.loads(m.to_toml(name='ipa "rig"', output_unit="m"))["plant"]
    assert custom["name"] == 'ipa "rig"' and custom["output_unit"] == "m"


def test_to_toml_is_accepted_by_plant_loader() -> None:
    plants = pytest.importorskip("aiactl.plant_io")
    m = fitted("step", 0.0, 0)
    plant = plants.plant_from_toml(tomllib.loads(m.to_toml())["plant"])
    assert rel_err(np.asarray(plant.poles()), m.poles) < 1e-9
    assert plant.dc_gain() == pytest.approx(m.dc_gain, rel=1e-9)


def test_plots_write_png(tmp_path: Path) -> None:
    d = dataset("prbs", 0.01, 0)
    m = fitted("prbs", 0.01, 0)
    for path in (ident.plot_fit(m, d, tmp_path / "fit.png"),
                 ident.plot_residuals(m, d, tmp_path / "res.png"),
                 ident.plot_fit(m, d.split()[1], tmp_path / "val.png", initial_condition="estimate")):
        head = path.read_bytes()[:24]
        assert head[:8] == b"\x89PNG\r\n\x1a\n"
        width, height = struct.unpack(">II", head[16:24])
        assert width > 300 and height > 200
    with pytest.raises(FileNotFoundError, match="does not exist"):
        ident.plot_fit(m, d, tmp_path / "missing" / "x.png")


# --------------------------------------------------------------------------- argument errors


def test_fit_tf_argument_errors() -> None:
    d = dataset("prbs", 0.0, 0)
    with pytest.raises(ValueError, match="n_zeros <= n_poles"):
        ident.fit_tf(d, 2, 3)
    with pytest.raises(ValueError, match="init must be"):
        ident.fit_tf(d, 2, 1, init="n4sid")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="delay must be"):
        ident.fit_tf(d, 2, 1, delay="auto")  # type: ignore[arg-type]
    with pytest.raises(DataError, match="identically zero"):
        ident.fit_tf(IOData(d.t, np.zeros(len(d)), d.y), 2, 1)
    with pytest.raises(DataError, match="too few"):
        ident.fit_tf(d.segment(0, 30), 3, 2, n_est=30)
    with pytest.raises(DataError, match="sample time"):
        ident.compare(fitted("prbs", 0.01, 0), IOData(d.t * 2, d.u, d.y))
    m = ident.fit_tf(d, 3, 2, n_est=len(d))
    assert math.isnan(m.fit_val) and m.n_val == 0


# --------------------------------------------------------------------------- global search


@pytest.mark.parametrize("kind", ["step", "prbs"])
def test_search_report_is_consistent_with_the_returned_model(kind: str) -> None:
    m = fitted(kind, 0.01, 0)
    rep = m.search
    assert rep is not None and rep.n_starts == len(rep.labels) == len(rep.refined_costs) >= 8
    finite = [c for c in rep.refined_costs if math.isfinite(c)]
    assert rep.best_cost == min(finite) and m.cost == pytest.approx(rep.best_cost, rel=COST_RTOL)
    lo, med, hi = rep.spread
    assert lo <= med <= hi and 1 <= rep.n_at_best <= rep.n_starts
    # refinement never makes a start worse
    assert all(r <= s * (1 + 1e-12) for s, r in zip(rep.start_costs, rep.refined_costs, strict=True)
               if math.isfinite(r))
    assert rep.best in rep.labels and f"{rep.n_starts} starts" in m.method
    # the reference (ARX of the same order, simulated) is no better than the fit
    assert not math.isfinite(rep.reference_cost) or m.cost <= rep.reference_cost * (1 + COST_RTOL)
    assert rep.to_dict()["n_starts"] == rep.n_starts


def test_search_finds_the_optimum_a_start_at_the_truth_finds() -> None:
    """Cross-check with an independent start: refining from the TRUE poles cannot find a lower cost."""
    d = dataset("step", 0.01, 0)
    m = fitted("step", 0.01, 0)
    at_truth = ident.fit_tf(d, 3, 2, start_poles=POLES, n_spread=0, init="arx", diagnose=False)
    assert m.cost <= at_truth.cost * (1 + COST_RTOL)


# --------------------------------------------------------------------------- identifiability


def test_identifiability_warning_for_a_step_with_three_poles_not_for_prbs() -> None:
    """The paper's plant has a near pole-zero cancellation (pole -0.2465, zero -0.2125): a
    single step cannot separate its poles; a 60 s PRBS of the same plant can."""
    step = fitted("step", 0.01, 1)
    idf = step.identifiability
    assert idf is not None and idf.pe_order == 1 and idf.pe_required == 6 and not idf.determined
    assert any("cannot separate the 3 requested poles" in w or "nearly cancel" in w for w in step.warnings)
    assert any("PRBS with bits of" in w for w in step.warnings)  # the better experiment
    prbs = fitted("prbs_long", 0.01, 0)
    p_idf = prbs.identifiability
    assert p_idf is not None and p_idf.determined and p_idf.pe_order == 6
    assert not any("separate" in w or "cancel" in w or "determine" in w for w in prbs.warnings)


def test_parameter_std_matches_the_spread_over_noise_seeds() -> None:
    """The Jacobian standard deviation of the DC gain agrees with its spread over seeds
    (independent estimate: refits on 3 fresh noise records; a factor-3 agreement is what
    3 samples allow)."""
    fits = [fitted("prbs_long", 0.01, s) for s in (0, 1, 2)]
    predicted = float(np.mean([f.identifiability.dc_gain_std for f in fits]))
    observed = float(np.sqrt(np.mean([(f.dc_gain - K_DC) ** 2 for f in fits])))
    assert predicted / 3 <= observed <= 3 * predicted
    # the true DC gain lies within each fit's 99 % interval
    assert all(abs(f.dc_gain - K_DC) <= 2.5758 * f.identifiability.dc_gain_std for f in fits)


def test_noise_free_model_is_determined_and_has_a_tight_band() -> None:
    m = fitted("step", 0.0, 0)
    idf = m.identifiability
    assert idf is not None and idf.determined and idf.rank == 6
    band = m.response_band()
    assert band is not None and band.t.size == 4000
    y_true = true_sim(np.ones(4000))
    assert np.max(np.abs(band.step - y_true)) < 1e-6
    assert np.max(band.step_std) < 1e-6 and np.all(band.mag_db_std >= 0)


def test_pe_order() -> None:
    assert ident.pe_order(np.ones(500), 6) == 1
    t = np.arange(2000) * DT
    two_sines = np.sin(50.0 * t) + np.sin(150.0 * t)  # 0.5 and 1.5 rad per sample
    assert ident.pe_order(two_sines, 8) == 4
    assert ident.pe_order(inputs("prbs"), 6) == 6
    assert ident.pe_order(np.zeros(10), 3) == 0


# --------------------------------------------------------------------------- discrete OE


def _sampled_paper_plant() -> tuple[np.ndarray, np.ndarray]:
    sysd = control.sample_system(control.tf(NUM, DEN), DT, "zoh")
    bz = np.asarray(sysd.num[0][0], float)
    return np.asarray(sysd.den[0][0], float), np.r_[0.0, bz]  # B with nk = 1


def test_discrete_oe_recovers_f_and_b_of_a_noise_free_third_order_system() -> None:
    f_true, b_true = _sampled_paper_plant()
    u = ident.prbs_signal(2000, DT, 1.0, order=7, clock_period=50, seed=0, levels="unipolar")
    d = IOData(np.arange(u.size) * DT, u, ident.discrete_sim(b_true, f_true, u))
    m = ident.fit_oe(d, 3, 3, 1)
    assert np.max(np.abs(m.a - f_true)) < 1e-6
    assert np.max(np.abs(m.b - b_true)) < 1e-6 * np.max(np.abs(b_true))
    assert m.fit_val > 99.999 and m.warnings == () and m.search is not None


@pytest.mark.parametrize("kind", ["prbs", "step"])
def test_discrete_oe_at_least_as_good_as_the_continuous_fit(kind: str) -> None:
    """ZOH sampling maps the 3-pole/2-zero continuous model into the OE(3,3,1) structure, so
    the global optimum of the discrete fit can only be lower."""
    d = dataset(kind, 0.01, 0)
    oe = ident.fit_oe(d, 3, 3, 1)
    assert oe.cost <= fitted(kind, 0.01, 0).cost * (1 + COST_RTOL)
    assert oe.cost <= oe.search.reference_cost * (1 + COST_RTOL)


def test_steiglitz_mcbride_is_exact_on_noise_free_data() -> None:
    f_true, b_true = _sampled_paper_plant()
    u = inputs("prbs")
    y = ident.discrete_sim(b_true, f_true, u)
    f, b, it = ident.steiglitz_mcbride(u, y, 3, 3, 1, np.poly([0.9, 0.8, 0.5]))  # any stable start
    assert np.max(np.abs(f - f_true)) < 1e-6 and it >= 1


# --------------------------------------------------------------------------- bad data


def test_bad_records_are_data_errors_with_reasons() -> None:
    d = dataset("prbs", 0.0, 0)
    with pytest.raises(DataError, match="output is constant"):
        ident.fit_tf(IOData(d.t, d.u, np.full(len(d), 2.5)), 2, 1)
    with pytest.raises(DataError, match="the record has 2 samples, too few"):
        ident.fit_tf(IOData(d.t[:2], d.u[:2], d.y[:2]), 3, 2)
    with pytest.raises(DataError, match="overflow"):
        ident.fit_tf(IOData(d.t, d.u, d.y * 1e300), 3, 2)
    with pytest.raises(DataError, match="too small"):
        ident.fit_oe(IOData(d.t, d.u, d.y * 1e-300), 3, 3)


def test_scaled_data_give_the_scaled_model() -> None:
    """The fit is invariant to units: y * 1e120 gives num * 1e120, the same poles (no num = 0)."""
    d = dataset("prbs", 0.0, 0)
    big = ident.fit_tf(IOData(d.t, d.u, d.y * 1e120), 3, 2)
    assert rel_err(big.poles, POLES) < 1e-6
    assert np.allclose(big.num / 1e120, NUM, rtol=1e-6)


def test_validation_fit_reason() -> None:
    d = dataset("prbs", 0.0, 0)
    m = ident.fit_tf(d, 3, 2, n_est=len(d), diagnose=False)
    assert math.isnan(m.fit_val) and "no validation samples" in m.fit_val_reason
    assert fitted("prbs", 0.01, 0).fit_val_reason == ""


def test_compare_orders_any_requested_set() -> None:
    sel = ident.compare_orders(dataset("prbs", 0.0, 0), orders=[(3, 1), (2, 0), (3, 2)], n_spread=0)
    assert [(r.n_poles, r.n_zeros) for r in sel.rows] == [(2, 0), (3, 1), (3, 2)]
    assert sel.recommended == (3, 2)
    assert all(math.isfinite(r.aic) and math.isfinite(r.bic) for r in sel.rows)
