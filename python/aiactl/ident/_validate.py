"""Model validation: simulation comparison, residual tests and order selection."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from scipy.signal import lfilter
from scipy.stats import chi2

from ._ctsim import compute_basis, time_scale
from ._data import DataError, IOData
from ._ctfit import fit_tf
from ._models import DiscreteModel, TFModel, fit_percent

FloatArray = NDArray[np.float64]

__all__ = [
    "DEFAULT_ORDERS",
    "OrderRow",
    "OrderSelection",
    "ResidualAnalysis",
    "compare",
    "compare_orders",
    "residual_analysis",
]

#: Orders ``(n_poles, n_zeros)`` tried by :func:`compare_orders` by default.
DEFAULT_ORDERS: tuple[tuple[int, int], ...] = ((1, 0), (2, 1), (3, 2), (4, 3), (5, 4))

#: Two-sided 99 % point of the standard normal distribution.
Z99 = 2.5758293035489004

IC = Literal["model", "zero", "estimate"]


def _tf_free_columns(model: TFModel, n_samples: int) -> FloatArray:
    """Free responses of ``den(d/dt) y = 0`` with unit initial derivatives."""
    n = model.n_poles
    omega = time_scale(model.poles, model.dt, n_samples)
    a_s = model.den / omega ** np.arange(n + 1)
    basis = compute_basis(a_s, omega * model.dt, np.zeros(n_samples), 0.0, free=True)
    return basis.free / omega ** np.arange(n)


def compare(model: TFModel | DiscreteModel, data: IOData, *, initial_condition: IC = "model"
            ) -> tuple[FloatArray, float]:
    """Simulated output of ``model`` for ``data.u`` and its fit to ``data.y``.

    Parameters
    ----------
    model : TFModel or DiscreteModel
        The model to simulate.
    data : IOData
        Must have the model's sample time.
    initial_condition : {"model", "zero", "estimate"}
        ``"model"``: the model's own fitted initial state (right when
        ``data`` starts where the estimation data started; zero for models
        fitted with zero initial conditions).  ``"zero"``: start at rest.
        ``"estimate"``: fit the free response (initial state) to this data
        by linear least squares, as MATLAB ``compare`` does by default;
        use it for a validation segment that does not start at rest.

    Returns
    -------
    yhat : ndarray
        Simulated output, one sample per sample of ``data``, in the unit of ``data.y``.
    fit : float
        :func:`fit_percent` of ``yhat`` against ``data.y`` (%).

    Raises
    ------
    DataError
        If the sample times differ (relative tolerance 1e-6).
    ValueError
        If ``initial_condition`` is not one of the three choices, or ``data.y`` is
        constant (:func:`fit_percent`).

    Examples
    --------
    The validation segment continues the estimation record, so it does not start at
    rest: simulating it from rest is unfair, estimating its initial state is not.

    >>> from aiactl import ident
    >>> u = ident.prbs_signal(200, 0.05, order=5, clock_period=2)
    >>> data = ident.make_data(lambda v: ident.simulate_tf([2], [1, 1], v, 0.05), u, 0.05, noise_std=0.01, seed=1)
    >>> model = ident.fit_tf(data, 1, 0, n_spread=0)
    >>> est, val = data.split()
    >>> yhat, fit = ident.compare(model, data)          # the whole record, from its start
    >>> yhat.shape, round(fit)
    ((200,), 97)
    >>> round(ident.compare(model, val, initial_condition="zero")[1])
    91
    >>> round(ident.compare(model, val, initial_condition="estimate")[1])
    96
    """
    if not math.isclose(model.dt, data.dt, rel_tol=1e-6):
        raise DataError(
            f"model sample time {model.dt!r} s differs from the data's {data.dt!r} s; "
            "resample the data or refit the model"
        )
    if initial_condition not in ("model", "zero", "estimate"):
        raise ValueError(f"initial_condition must be 'model', 'zero' or 'estimate', got {initial_condition!r}")
    N = len(data)
    if isinstance(model, TFModel):
        if initial_condition == "estimate":
            yf = model.simulate(data.u, initial_condition="zero")
            F = _tf_free_columns(model, N)
        else:
            yhat = model.simulate(data.u, initial_condition=initial_condition)
            return yhat, fit_percent(data.y, yhat)
    else:
        yf = model.simulate(data.u)
        if initial_condition != "estimate":
            return yf, fit_percent(data.y, yf)
        na = model.a.size - 1
        F = np.column_stack([lfilter([1.0], model.a, np.eye(N, 1, -i).ravel()) for i in range(na)])
    s = np.linalg.norm(F, axis=0)
    s[s == 0] = 1.0
    c, *_ = np.linalg.lstsq(F / s, data.y - yf, rcond=None)
    yhat = yf + (F / s) @ c
    return yhat, fit_percent(data.y, yhat)


@dataclass(frozen=True, eq=False)
class ResidualAnalysis:
    """Residual correlation tests of a model on a data record.

    Attributes
    ----------
    residuals : ndarray
        ``y - yhat`` (simulation error).
    lags : ndarray
        ``0 .. max_lag`` for the autocorrelation.
    autocorr : ndarray
        Normalised autocorrelation ``r_ee(tau)`` (``r_ee(0) = 1``).
    bound : float
        99 % confidence bound ``2.58/sqrt(N)`` for ``r_ee(tau)``, tau >= 1,
        when the residuals are white.
    cross_lags : ndarray
        ``-max_lag .. max_lag``; positive lags correlate the residual with
        *past* inputs (unmodelled dynamics show up there).
    crosscorr : ndarray
        Normalised cross-correlation ``r_ue(tau)`` (NaN if ``u`` is constant).
    cross_bound : float
        99 % bound ``2.58*sqrt(P/N)``, ``P = sum_k r_ee(k) r_uu(k)``
        (Ljung, eq. 16.71); equal to ``2.58/sqrt(N)`` when either signal is white.
    ljung_box, ljung_box_threshold : float
        Portmanteau statistic ``N(N+2) sum r_ee(tau)^2/(N-tau)`` over
        ``tau = 1..max_lag`` and its chi-square(max_lag) 99 % point.
    cross_stat, cross_threshold : float
        ``N/P * sum r_ue(tau)^2`` over all ``2*max_lag+1`` lags and its
        chi-square(2*max_lag+1) 99 % point.
    white : bool
        ``ljung_box <= ljung_box_threshold``: residuals are consistent with
        white noise at the 1 % level.
    independent : bool or None
        ``cross_stat <= cross_threshold``: residuals are uncorrelated with
        past/future inputs.  None when the input is constant (e.g. a step
        from t = 0), where the test has no meaning.
    n_outside, n_cross_outside : int
        Lags (tau >= 1, resp. all cross lags) outside the bounds.

    Notes
    -----
    Built by :func:`residual_analysis`; ``passed`` is True when both tests pass (the
    cross test counts as passed when it does not apply).

    Examples
    --------
    The correlations of a first-order fit to first-order data, up to lag 10:

    >>> from aiactl import ident
    >>> u = ident.prbs_signal(200, 0.05, order=5, clock_period=2)
    >>> data = ident.make_data(lambda v: ident.simulate_tf([2], [1, 1], v, 0.05), u, 0.05, noise_std=0.01, seed=1)
    >>> model = ident.fit_tf(data, 1, 0, n_spread=0)
    >>> ra = ident.residual_analysis(model, data, max_lag=10)
    >>> ra.lags.tolist() == list(range(11)), ra.cross_lags.size, float(ra.autocorr[0])
    (True, 21, 1.0)
    >>> round(ra.bound, 3)   # 2.576 / sqrt(200)
    0.182
    >>> ra.white, ra.independent, ra.passed
    (True, True, True)
    """

    residuals: FloatArray
    lags: NDArray[np.int_]
    autocorr: FloatArray
    bound: float
    cross_lags: NDArray[np.int_]
    crosscorr: FloatArray
    cross_bound: float
    ljung_box: float
    ljung_box_threshold: float
    cross_stat: float
    cross_threshold: float
    white: bool
    independent: bool | None
    n_outside: int
    n_cross_outside: int

    @property
    def passed(self) -> bool:
        """Both tests pass (the cross test counts as passed if not applicable)."""
        return self.white and self.independent is not False


def _xcov(a: FloatArray, b: FloatArray, lag: int) -> float:
    """``(1/N) sum_k a[k] b[k+lag]``."""
    N = a.size
    if lag >= 0:
        return float(np.dot(a[: N - lag], b[lag:])) / N
    return float(np.dot(a[-lag:], b[: N + lag])) / N


def residual_analysis(
    model: TFModel | DiscreteModel,
    data: IOData,
    max_lag: int = 25,
    *,
    initial_condition: IC = "model",
) -> ResidualAnalysis:
    """Whiteness and input-independence tests of the output-error residuals.

    Parameters
    ----------
    model : TFModel or DiscreteModel
        The model to test.
    data : IOData
        Typically the validation segment (with ``initial_condition=
        "estimate"``) or the whole record (``"model"``).
    max_lag : int
        Largest lag tested (samples), ``1 <= max_lag < len(data) // 2``.
    initial_condition : {"model", "zero", "estimate"}
        See :func:`compare`.

    Returns
    -------
    ResidualAnalysis

    Raises
    ------
    ValueError
        If ``max_lag`` is not an integer in ``1..len(data)//2 - 1``, or as
        :func:`compare`.
    DataError
        If the residuals are identically zero (a perfect fit: the correlations are
        undefined), or as :func:`compare`.

    Notes
    -----
    For an output-error model the residuals are white only if the output
    disturbance is white; coloured sensor noise fails the whiteness test
    even with the right plant model, while the cross-correlation test
    still checks the plant model.

    Examples
    --------
    The right model on data with white noise passes both tests; a model of the
    wrong gain leaves input-correlated residuals:

    >>> from aiactl import ident
    >>> u = ident.prbs_signal(200, 0.05, order=5, clock_period=2)
    >>> data = ident.make_data(lambda v: ident.simulate_tf([2], [1, 1], v, 0.05), u, 0.05, noise_std=0.01, seed=1)
    >>> model = ident.fit_tf(data, 1, 0, n_spread=0)
    >>> ra = ident.residual_analysis(model, data, max_lag=10)
    >>> ra.white, ra.independent, ra.ljung_box < ra.ljung_box_threshold
    (True, True, True)
    >>> wrong = ident.fit_arx(data, 1, 1)
    >>> wrong = ident.DiscreteModel(wrong.a, 1.2 * wrong.b, 1, wrong.dt, "arx", 0.0, 0.0, 0.0, 120, 80)
    >>> ident.residual_analysis(wrong, data, max_lag=10).independent
    False
    """
    N = len(data)
    if int(max_lag) != max_lag or not (1 <= max_lag < N // 2):
        raise ValueError(f"max_lag must be an integer in 1..{N // 2 - 1} for {N} samples, got {max_lag!r}")
    M = int(max_lag)
    yhat, _ = compare(model, data, initial_condition=initial_condition)
    e = data.y - yhat
    e0 = e - e.mean()
    u0 = data.u - data.u.mean()
    cee0 = _xcov(e0, e0, 0)
    if cee0 == 0.0:
        raise DataError("residuals are identically zero; correlation tests are undefined (a perfect fit)")
    lags = np.arange(M + 1)
    r_ee = np.array([_xcov(e0, e0, int(k)) for k in lags]) / cee0
    bound = Z99 / math.sqrt(N)
    q = N * (N + 2) * float(np.sum(r_ee[1:] ** 2 / (N - lags[1:])))
    q_thr = float(chi2.ppf(0.99, M))
    cross_lags = np.arange(-M, M + 1)
    cuu0 = _xcov(u0, u0, 0)
    if cuu0 > 0:
        r_ue = np.array([_xcov(u0, e0, int(k)) for k in cross_lags]) / math.sqrt(cuu0 * cee0)
        r_uu = np.array([_xcov(u0, u0, abs(int(k))) for k in cross_lags]) / cuu0
        r_ee_sym = r_ee[np.abs(cross_lags)]
        P = float(np.sum(r_ee_sym * r_uu))
        P = P if P > 0 else 1.0
        cross_bound = Z99 * math.sqrt(P / N)
        s_stat = N / P * float(np.sum(r_ue**2))
        s_thr = float(chi2.ppf(0.99, 2 * M + 1))
        independent: bool | None = s_stat <= s_thr
        n_cross = int(np.sum(np.abs(r_ue) > cross_bound))
    else:
        r_ue = np.full(cross_lags.size, np.nan)
        cross_bound = math.nan
        s_stat = s_thr = math.nan
        independent = None
        n_cross = 0
    return ResidualAnalysis(
        residuals=e, lags=lags, autocorr=r_ee, bound=bound, cross_lags=cross_lags,
        crosscorr=r_ue, cross_bound=cross_bound, ljung_box=q, ljung_box_threshold=q_thr,
        cross_stat=s_stat, cross_threshold=s_thr, white=bool(q <= q_thr), independent=independent,
        n_outside=int(np.sum(np.abs(r_ee[1:]) > bound)), n_cross_outside=n_cross,
    )


@dataclass(frozen=True, eq=False)
class OrderRow:
    """One candidate order in :class:`OrderSelection`.

    ``cost`` and ``cost_val`` are mean squared output errors on the
    estimation and validation samples.  ``aic = N ln V + 2d``,
    ``bic = N ln V + d ln N`` and ``fpe = V (1 + d/N)/(1 - d/N)`` use the
    estimation cost ``V`` (floored, see :func:`compare_orders`), ``N``
    estimation samples and ``d = n_params`` estimated parameters.

    Attributes
    ----------
    n_poles, n_zeros : int
        The order.
    n_params : int
        Estimated parameters ``d`` (:attr:`TFModel.n_params`: coefficients, initial
        state and delay when estimated).
    fit_est, fit_val : float
        Fits (%) on the estimation and validation samples (``fit_val`` NaN without
        validation data).
    cost, cost_val : float
        Mean squared output errors on the estimation and validation samples (squared
        unit of the output; ``cost_val`` NaN without validation data).
    aic, bic, fpe : float
        Akaike and Bayesian information criteria and final prediction error (``fpe``
        is inf when ``d >= N``).
    stable : bool
        Whether the model is stable (only stable models are recommended, if any).
    model : TFModel
        The fitted model.

    Examples
    --------
    >>> from aiactl import ident
    >>> u = ident.prbs_signal(200, 0.05, order=5, clock_period=2)
    >>> data = ident.make_data(lambda v: ident.simulate_tf([2], [1, 1], v, 0.05), u, 0.05, noise_std=0.01, seed=1)
    >>> row = ident.compare_orders(data, orders=[(1, 0)], n_spread=0).rows[0]
    >>> row.n_poles, row.n_zeros, row.n_params, row.stable, round(row.fit_val)
    (1, 0, 2, True, 96)
    >>> round(row.bic - row.aic, 3)   # d (ln N - 2), N = 120 estimation samples
    5.575
    """

    n_poles: int
    n_zeros: int
    n_params: int
    fit_est: float
    fit_val: float
    cost: float
    cost_val: float
    aic: float
    bic: float
    fpe: float
    stable: bool
    model: TFModel


@dataclass(frozen=True, eq=False)
class OrderSelection:
    """Result of :func:`compare_orders`: the table and the recommendation.

    Attributes
    ----------
    rows : tuple of OrderRow
        One row per order tried, in increasing order.
    recommended : tuple of (int, int)
        ``(n_poles, n_zeros)`` of the recommended model (:attr:`OrderSelection.best`).
    criterion : {"val", "fit", "aic", "bic"}
        The criterion actually used ("bic" when "val" or "fit" was asked for without
        validation data; ``rule`` then says so).
    tolerance : float
        The tolerance used: relative for "val", percentage points for "fit", criterion
        units for "aic" and "bic" (0 by default there: the minimum itself).
    rule : str
        The selection rule in words, with any fallback.
    n_val : int
        Validation samples.
    y_val_std : float
        Standard deviation of the validation output (sets the floor of the mean
        squared errors); NaN without validation data.

    Examples
    --------
    >>> from aiactl import ident
    >>> u = ident.prbs_signal(200, 0.05, order=5, clock_period=2)
    >>> data = ident.make_data(lambda v: ident.simulate_tf([2], [1, 1], v, 0.05), u, 0.05, noise_std=0.01, seed=1)
    >>> sel = ident.compare_orders(data, orders=[(1, 0), (2, 0)], n_spread=0, init="arx")
    >>> sel.recommended, sel.criterion, sel.n_val, [r.n_params for r in sel.rows]
    ((1, 0), 'val', 80, [2, 3])
    >>> sel.best.n_poles, sel.reselect("bic").recommended
    (1, (1, 0))
    >>> print(sel.table())  # doctest: +ELLIPSIS
     poles zeros  fit_est%  fit_val%     mse_val         AIC         BIC stable
    *    1     0    97.174    96.414  1.0863e-04     -1141.4     -1135.9   True
         2     0    97.185    96.385  1.1038e-04     -1140.4     -1132.0   True
    recommended: 1 poles, 0 zeros (fewest parameters with validation MSE within x(1 + 0.4073) ...)
    """

    rows: tuple[OrderRow, ...]
    recommended: tuple[int, int]
    criterion: str
    tolerance: float
    rule: str
    n_val: int = 0
    y_val_std: float = math.nan

    def reselect(
        self, criterion: Literal["val", "fit", "aic", "bic"], tolerance: float | None = None
    ) -> OrderSelection:
        """The same table with the recommendation made by another rule (no refitting).

        Parameters
        ----------
        criterion : {"val", "fit", "aic", "bic"}
            The rule, as in :func:`compare_orders`.
        tolerance : float, optional
            As in :func:`compare_orders` (default: that criterion's default).

        Returns
        -------
        OrderSelection
            The same rows, a new recommendation.

        Raises
        ------
        ValueError
            If ``criterion`` is not one of the four choices, or ``tolerance`` is negative or not finite.
        """
        return _select(self.rows, criterion, tolerance, self.n_val, self.y_val_std)

    @property
    def best(self) -> TFModel:
        """The recommended model."""
        for r in self.rows:
            if (r.n_poles, r.n_zeros) == self.recommended:
                return r.model
        raise LookupError("recommended order not among rows")  # pragma: no cover

    def table(self) -> str:
        """Plain-text table, one line per order, the recommendation marked ``*``."""
        head = (f" {'poles':>5} {'zeros':>5} {'fit_est%':>9} {'fit_val%':>9} {'mse_val':>11} "
                f"{'AIC':>11} {'BIC':>11} {'stable':>6}")
        out = [head]
        reasons: list[str] = []
        for r in self.rows:
            mark = "*" if (r.n_poles, r.n_zeros) == self.recommended else " "
            fv = f"{r.fit_val:9.3f}" if math.isfinite(r.fit_val) else f"{'n/a':>9}"
            cv = f"{r.cost_val:11.4e}" if math.isfinite(r.cost_val) else f"{'n/a':>11}"
            out.append(
                f"{mark}{r.n_poles:5d} {r.n_zeros:5d} {r.fit_est:9.3f} {fv} "
                f"{cv} {r.aic:11.1f} {r.bic:11.1f} {r.stable!s:>6}"
            )
            why = r.model.fit_val_reason
            if not math.isfinite(r.fit_val) and why and why not in reasons:
                reasons.append(why)
        out += [f"validation n/a: {why}" for why in reasons]
        out.append(f"recommended: {self.recommended[0]} poles, {self.recommended[1]} zeros ({self.rule})")
        return "\n".join(out)


def compare_orders(
    data: IOData,
    orders: Sequence[tuple[int, int]] = DEFAULT_ORDERS,
    *,
    n_est: int | None = None,
    criterion: Literal["val", "fit", "aic", "bic"] = "val",
    tolerance: float | None = None,
    **fit_kwargs: Any,
) -> OrderSelection:
    """Fit several orders with :func:`fit_tf` and recommend one.

    Parameters
    ----------
    data : IOData
        The record: the first ``n_est`` samples estimate, the rest validate.
    orders : sequence of (n_poles, n_zeros)
        The orders to fit (duplicates are fitted once, in increasing order); default
        :data:`DEFAULT_ORDERS`.
    n_est : int, optional
        Estimation samples (default first 60 %); the rest validate.
    criterion : {"val", "fit", "aic", "bic"}
        Among *stable* models (all, if none is stable):

        ``"val"`` (default): the fewest parameters whose validation mean
        squared error is within a factor ``1 + tolerance`` of the smallest
        one.  Default ``tolerance = 2.58*sqrt(2/N_val)``, the 99 % sampling
        spread of a mean square of ``N_val`` white-noise samples, so models
        the validation data cannot tell apart count as equal.
        ``"fit"``: the fewest parameters whose validation fit is within
        ``tolerance`` percentage points (default 0.5) of the best.
        ``"aic"``/``"bic"``: the fewest parameters whose criterion is within
        ``tolerance`` (default 0: the minimum itself; e.g. 2 for "AIC differences
        below 2 are not evidence", Burnham and Anderson) of the minimum.
        Ties go to the better validation error.  Mean squared errors are
        floored at ``(1e-6 * std(y))**2`` so that the rounding-level errors
        of exact fits to noise-free data tie instead of favouring an order.
    tolerance : float, optional
        See ``criterion``; a finite number >= 0.
    **fit_kwargs
        Passed to :func:`fit_tf` (``init``, ``delay``, ``initial_condition``...).

    Returns
    -------
    OrderSelection

    Raises
    ------
    ValueError
        If ``criterion`` is unknown, ``tolerance`` negative or not finite, or ``orders`` is empty, or as
        :func:`fit_tf`.
    DataError
        As :func:`fit_tf` (e.g. a record too short for the highest order).

    Notes
    -----
    Each order is also started from the poles of the previous (lower)
    order plus poles spread over the data's band, besides
    :func:`fit_tf`'s own starts, so that a higher order is rarely worse
    than a lower one because of a local minimum.

    Examples
    --------
    On data from a first-order plant, a second pole does not improve the validation
    error beyond its sampling spread, so the first order is recommended
    (``n_spread=0, init="arx"`` only keep the example fast):

    >>> from aiactl import ident
    >>> u = ident.prbs_signal(200, 0.05, order=5, clock_period=2)
    >>> data = ident.make_data(lambda v: ident.simulate_tf([2], [1, 1], v, 0.05), u, 0.05, noise_std=0.01, seed=1)
    >>> sel = ident.compare_orders(data, orders=[(1, 0), (2, 1)], n_spread=0, init="arx")
    >>> sel.recommended, round(sel.tolerance, 3), [r.stable for r in sel.rows]
    ((1, 0), 0.407, [True, True])
    >>> print(sel.rule)
    fewest parameters with validation MSE within x(1 + 0.4073) of the best 0.0001086, among stable models
    >>> sel.best.den.round(2).tolist()
    [1.0, 1.0]
    """
    if criterion not in ("val", "fit", "aic", "bic"):
        raise ValueError(f"criterion must be 'val', 'fit', 'aic' or 'bic', got {criterion!r}")
    if not orders:
        raise ValueError("orders must list at least one (n_poles, n_zeros) pair")
    n_all = len(data)
    rows: list[OrderRow] = []
    prev: TFModel | None = None
    user_start = "start_poles" in fit_kwargs
    for np_, nz in sorted({(int(a), int(b)) for a, b in orders}):
        kw = dict(fit_kwargs)
        if not user_start and prev is not None and prev.n_poles < np_:
            ne_ = prev.n_est
            extra = -np.geomspace(1.0 / (ne_ * data.dt), math.pi / (10.0 * data.dt), np_ - prev.n_poles + 2)[1:-1]
            kw["start_poles"] = np.concatenate([prev.poles, extra])
        elif not user_start and prev is not None and prev.n_poles == np_:
            kw["start_poles"] = prev.poles  # same poles, one zero more: the previous optimum is a start
        model = fit_tf(data, np_, nz, n_est=n_est, **kw)
        ne = model.n_est
        y_est, y_val = data.y[:ne], data.y[ne:]
        floor_e = (1e-6 * float(np.std(y_est))) ** 2
        yhat = model.simulate(data.u)
        cost_val = float(np.mean((y_val - yhat[ne:]) ** 2)) if y_val.size else math.nan
        V = max(model.cost, floor_e)
        d = model.n_params
        aic = ne * math.log(V) + 2 * d
        bic = ne * math.log(V) + d * math.log(ne)
        fpe = V * (1 + d / ne) / (1 - d / ne) if d < ne else math.inf
        rows.append(OrderRow(np_, nz, d, model.fit_est, model.fit_val, model.cost, cost_val,
                             aic, bic, fpe, model.stable, model))
        prev = model
    n_val = n_all - rows[0].model.n_est
    y_val_std = float(np.std(data.y[rows[0].model.n_est :])) if n_val else math.nan
    return _select(tuple(rows), criterion, tolerance, n_val, y_val_std)


def _select(rows: tuple[OrderRow, ...], criterion: str, tolerance: float | None,
            n_val: int, y_val_std: float) -> OrderSelection:
    if criterion not in ("val", "fit", "aic", "bic"):
        raise ValueError(f"criterion must be 'val', 'fit', 'aic' or 'bic', got {criterion!r}")
    if tolerance is not None and not (math.isfinite(float(tolerance)) and float(tolerance) >= 0.0):
        raise ValueError(f"tolerance must be a finite number >= 0, got {tolerance!r}")
    pool = [r for r in rows if r.stable] or rows
    note = "" if any(r.stable for r in rows) else " (no stable model: chosen among unstable ones)"
    has_val = n_val > 0 and all(math.isfinite(r.cost_val) for r in pool)
    crit = criterion
    if crit in ("val", "fit") and not has_val:
        crit = "bic"
        note += f" (no validation data: fell back from '{criterion}' to 'bic')"
    if crit == "val":
        tol = Z99 * math.sqrt(2.0 / n_val) if tolerance is None else float(tolerance)
        floor_v = (1e-6 * y_val_std) ** 2
        best = min(max(r.cost_val, floor_v) for r in pool)
        ok = [r for r in pool if max(r.cost_val, floor_v) <= (1.0 + tol) * best]
        pick = min(ok, key=lambda r: (r.n_params, r.cost_val))
        rule = (f"fewest parameters with validation MSE within x(1 + {tol:.4g}) of the best "
                f"{best:.4g}, among stable models")
    elif crit == "fit":
        tol = 0.5 if tolerance is None else float(tolerance)
        best_fit = max(r.fit_val for r in pool)
        ok = [r for r in pool if r.fit_val >= best_fit - tol]
        pick = min(ok, key=lambda r: (r.n_params, -r.fit_val))
        rule = (f"fewest parameters with validation fit within {tol:g} points of the best "
                f"{best_fit:.3f} %, among stable models")
    else:
        tol = 0.0 if tolerance is None else float(tolerance)
        key = (lambda r: r.aic) if crit == "aic" else (lambda r: r.bic)
        low = min(key(r) for r in pool)
        ok = [r for r in pool if key(r) <= low + tol]
        pick = min(ok, key=lambda r: (r.n_params, key(r), r.cost_val if math.isfinite(r.cost_val) else 0.0))
        rule = (f"minimum {crit.upper()} among stable models" if tol == 0.0 else
                f"fewest parameters with {crit.upper()} within {tol:g} of the minimum {low:.1f}, among stable models")
    return OrderSelection(rows, (pick.n_poles, pick.n_zeros), crit, tol, rule + note, n_val, y_val_std)
