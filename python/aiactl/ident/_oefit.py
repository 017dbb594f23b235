"""Discrete output-error estimator :func:`fit_oe`: Steiglitz-McBride starts, prediction-error
(output-error) refinement, global multi-start search."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.signal import sosfilt

from ._ctfit import check_record
from ._data import IOData
from ._models import DiscreteModel, _arx_ls, _check_orders, _group_roots, _readonly, _sim_fits, _theta_to_poly
from ._models import allpole_sos, discrete_sim
from ._search import SearchReport, Start, global_search, refine_lsq, spread_poles

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

__all__ = ["fit_oe", "steiglitz_mcbride"]


def _mirror(z: ArrayLike) -> ComplexArray:
    """Reflect discrete poles outside the unit circle to ``1/conj(z)`` (inside)."""
    r = np.asarray(z, dtype=complex).copy()
    mag = np.abs(r)
    out = mag > 1.0
    r[out] = 1.0 / np.conj(r[out])
    r[mag == 1.0] *= 0.999
    return r


def _shifted(base: FloatArray, nk: int, nb: int) -> FloatArray:
    """Columns ``q^-(nk+j) base``, ``j = 0..nb-1`` (zero before the record)."""
    N = base.size
    X = np.zeros((N, nb))
    for j in range(nb):
        d = nk + j
        if d < N:
            X[d:, j] = base[: N - d]
    return X


def _ls(X: FloatArray, y: FloatArray) -> FloatArray:
    s = np.linalg.norm(X, axis=0)
    s[s == 0] = 1.0
    c, *_ = np.linalg.lstsq(X / s, y, rcond=None)
    return c / s


def steiglitz_mcbride(u: ArrayLike, y: ArrayLike, nb: int, nf: int, nk: int, f0: ArrayLike,
                      max_iter: int = 30, tol: float = 1e-10) -> tuple[FloatArray, FloatArray, int]:
    """Steiglitz-McBride iterations for ``y = B/F q^-nk u`` from rest.

    Each iteration prefilters ``u`` and ``y`` by ``1/F`` of the current estimate (an all-pole
    cascade) and solves the linear least-squares problem ``F yf = B q^-nk uf`` for new ``F``
    and ``B`` (poles outside the unit circle are mirrored in).  At a fixed point the
    equation error of the filtered data is the output error, so the iterations approach the
    output-error estimate; on noise-free data they are exact after one step.

    Parameters
    ----------
    u, y : array_like
        Input and output samples of a record that starts at rest; flattened.
    nb, nf : int
        Numbers of ``B`` and ``F`` coefficients (``F`` monic).
    nk : int
        Input delay in samples.
    f0 : array_like
        Starting ``F``: ``[1, f_1..f_nf]`` (``nf + 1`` finite values, monic, every root
        strictly inside the unit circle; e.g. the ARX poles mirrored in).
    max_iter : int
        Iteration limit.
    tol : float
        Stop when the change of ``f`` is at most ``tol`` relative to its norm.

    Returns
    -------
    f, b, iterations : ndarray, ndarray, int
        ``f = [1, f_1..f_nf]``, ``b = [0]*nk + [b_1..b_nb]``, and the number of
        iterations done (fewer than ``max_iter`` when converged or when the filtered
        data stopped being finite).

    Raises
    ------
    ValueError
        If the orders are not integers (``nb, nf >= 1``, ``nk >= 0``), ``u`` and ``y``
        differ in length or are not finite, or ``f0`` is not a finite, monic, stable
        polynomial of ``nf + 1`` coefficients.

    Examples
    --------
    On noise-free data from ``y = 0.5 q^-1 / (1 - 0.8 q^-1) u`` the first iteration is
    exact and the second confirms it:

    >>> from aiactl.ident import discrete_sim, prbs_signal, steiglitz_mcbride
    >>> u = prbs_signal(100, 0.1, order=5)
    >>> y = discrete_sim([0.0, 0.5], [1.0, -0.8], u)
    >>> f, b, iterations = steiglitz_mcbride(u, y, nb=1, nf=1, nk=1, f0=[1.0, 0.0])
    >>> f.round(9).tolist(), b.round(9).tolist(), iterations
    ([1.0, -0.8], [0.0, 0.5], 2)
    """
    u_a = np.asarray(u, dtype=float).reshape(-1)
    y_a = np.asarray(y, dtype=float).reshape(-1)
    return _sm_iterate(u_a, y_a, nb, nf, nk, _check_sm_args(u_a, y_a, nb, nf, nk, f0), max_iter, tol)


def _sm_iterate(u_a: FloatArray, y_a: FloatArray, nb: int, nf: int, nk: int, f: FloatArray,
                max_iter: int, tol: float) -> tuple[FloatArray, FloatArray, int]:
    """The iterations of :func:`steiglitz_mcbride` on checked arguments (a start ``f`` on or
    just outside the unit circle by rounding is mirrored in)."""
    b = np.zeros(nk + nb)
    it = 0
    with np.errstate(over="ignore", invalid="ignore"):
        while it < max_iter:
            it += 1
            sos = allpole_sos(_group_roots(_mirror(np.roots(f))), nf)
            uf, yf = sosfilt(sos, u_a), sosfilt(sos, y_a)
            cols = [-_shifted(yf, i, 1)[:, 0] for i in range(1, nf + 1)] + [_shifted(uf, nk, nb)]
            Phi = np.column_stack(cols)
            if not np.all(np.isfinite(Phi)):
                break
            th = _ls(Phi, yf)
            f_new = np.real(np.poly(_mirror(np.roots(np.concatenate([[1.0], th[:nf]])))))
            b = np.concatenate([np.zeros(nk), th[nf:]])
            done = float(np.linalg.norm(f_new - f)) <= tol * max(float(np.linalg.norm(f_new)), 1e-300)
            f = f_new
            if done:
                break
    return f, b, it


def _check_sm_args(u: FloatArray, y: FloatArray, nb: int, nf: int, nk: int, f0: ArrayLike) -> FloatArray:
    """The starting ``F`` of :func:`steiglitz_mcbride` as floats, after checking every argument."""
    for name, v, low in (("nb", nb, 1), ("nf", nf, 1), ("nk", nk, 0)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < low:
            raise ValueError(f"{name} must be an integer >= {low}, got {v!r}")
    if u.size != y.size:
        raise ValueError(f"u and y must have the same length, got {u.size} and {y.size}")
    if not (np.all(np.isfinite(u)) and np.all(np.isfinite(y))):
        raise ValueError("u and y must be finite")
    f = np.asarray(f0, dtype=float).reshape(-1)
    if f.size != nf + 1:
        raise ValueError(f"f0 must hold nf + 1 = {nf + 1} coefficients [1, f_1..f_{nf}], got {f.size}")
    if not np.all(np.isfinite(f)):
        raise ValueError(f"f0 must be finite, got {f.tolist()}")
    if f[0] != 1.0:
        raise ValueError(f"f0 must be monic (f0[0] = 1), got f0[0] = {f[0]!r}")
    r = np.abs(np.roots(f))
    if r.size and not float(np.max(r)) < 1.0:
        raise ValueError(f"f0 must be stable (every root strictly inside the unit circle); its largest root "
                         f"magnitude is {float(np.max(r)):.6g}")
    return f


def fit_oe(
    data: IOData,
    nb: int,
    nf: int,
    nk: int = 1,
    *,
    n_est: int | None = None,
    max_nfev: int | None = None,
    start_poles: ArrayLike | None = None,
    n_spread: int | None = None,
) -> DiscreteModel:
    """Discrete output-error model ``y = B(q)/F(q) q^-nk u + e`` (global search).

    Minimises the simulation error from rest (the prediction error of an OE model) on the
    estimation samples with ``scipy.optimize.least_squares`` over the factored coefficients
    of ``F``; ``B`` enters linearly and is eliminated (variable projection).  The model is
    simulated as an FIR filter and a cascade of all-pole sections, never as an expanded
    polynomial IIR filter.

    Starts: the ARX(nf, nb, nk) poles (unstable ones mirrored), ``n_spread`` pole sets spread
    over the band the record resolves (``z = exp(s dt)``), ``start_poles``, and
    Steiglitz-McBride iterations from each of them.  Every start is refined locally, the
    distinct best two to convergence; ``model.search`` reports the starts and their costs.

    Parameters
    ----------
    data : IOData
        The record: the first ``n_est`` samples estimate (from rest), the rest validate.
    nb, nf : int
        Numbers of ``B`` and ``F`` coefficients (``F`` monic).
    nk : int
        Input delay in samples (1 for a ZOH-sampled strictly proper plant).
    n_est : int, optional
        Estimation samples (default: first 60 %).
    max_nfev : int, optional
        Evaluation limit of the final refinement (default ``100*(nf+1)``).
    start_poles : array_like, optional
        Extra starting discrete poles (``nf`` values, conjugate pairs complete).
    n_spread : int, optional
        Number of spread starts (default ``4 + nf``; 0 disables them).

    Returns
    -------
    DiscreteModel
        ``kind = "oe"``; ``cost`` is the output-error mean square on the estimation samples.
        Warnings: an unstable model, the evaluation limit reached, or the ARX reference
        simulating the data better (the search missed the optimum).

    Raises
    ------
    ValueError
        On invalid orders, ``n_spread`` or ``start_poles``.
    DataError
        If the record is too short for the order (at least ``3*(nb + nf) + nk + 10``
        estimation samples), the input is identically zero, the output is constant or
        the values are too large to square.

    Examples
    --------
    >>> from aiactl import ident
    >>> u = ident.prbs_signal(200, 0.05, order=5, clock_period=2)
    >>> data = ident.make_data(lambda v: ident.simulate_tf([2], [1, 1], v, 0.05), u, 0.05, noise_std=0.01, seed=1)
    >>> m = ident.fit_oe(data, nb=1, nf=1, n_spread=0)
    >>> print(m.kind, m.warnings, round(m.fit_val))
    oe () 96
    >>> m.a.round(3).tolist(), m.b.round(3).tolist()
    ([1.0, -0.951], [0.0, 0.098])
    >>> num, den, delay = m.to_continuous()   # the ZOH equivalent of 2/(s + 1)
    >>> num.round(1).tolist(), den.round(1).tolist()
    ([2.0], [1.0, 1.0])
    """
    _check_orders(nb=nb, nf=nf, nk=nk)
    if nb < 1 or nf < 1:
        raise ValueError(f"need nb >= 1 and nf >= 1, got nb={nb}, nf={nf}")
    if n_spread is not None and (int(n_spread) != n_spread or n_spread < 0):
        raise ValueError(f"n_spread must be a non-negative integer, got {n_spread!r}")
    ne, nv, su, sy = check_record(data, n_est, 3 * (nb + nf) + nk + 10, f"an OE model with nb={nb}, nf={nf}")
    dt = data.dt
    u, y = data.u[:ne] / su, data.y[:ne] / sy
    a_arx, b_arx, _ = _arx_ls(u, y, nf, nb, nk)
    band = (1.0 / (ne * dt), math.pi / (10.0 * dt))
    raw: list[tuple[str, ComplexArray]] = [("arx poles", _mirror(np.roots(a_arx)))]
    n_sp = 4 + nf if n_spread is None else int(n_spread)
    raw += [(f"spread {k + 1}", np.exp(p * dt)) for k, p in enumerate(spread_poles(nf, band[0], band[1], n_sp))]
    if start_poles is not None:
        zp = np.asarray(start_poles, dtype=complex).reshape(-1)
        if zp.size != nf or not np.all(np.isfinite(zp)):
            raise ValueError(f"start_poles must hold {nf} finite discrete poles, got {zp.size}")
        raw.append(("given poles", _mirror(zp)))

    def regress(theta: FloatArray) -> FloatArray:
        with np.errstate(over="ignore", invalid="ignore"):
            return _shifted(sosfilt(allpole_sos(theta, nf), u), nk, nb)

    def resid(theta: FloatArray) -> FloatArray:
        X = regress(theta)
        if not np.all(np.isfinite(X)):
            return np.full(ne, 1e100)
        with np.errstate(over="ignore", invalid="ignore"):
            r = y - X @ _ls(X, y)
        return r if np.all(np.isfinite(r)) else np.full(ne, 1e100)

    def make(label: str, zp: ComplexArray) -> Start:
        th = _group_roots(zp)
        return Start(label, th, float(np.mean(resid(th) ** 2)))

    starts: list[Start] = []
    for label, zp in raw:
        starts.append(make(label, zp))
        f_sm, _, it = _sm_iterate(u, y, nb, nf, nk, np.real(np.poly(zp)), 30, 1e-10)
        if np.all(np.isfinite(f_sm)):
            starts.append(make(f"steiglitz-mcbride from {label}, {it} it", _mirror(np.roots(f_sm))))

    def refine(st: Start, budget: int, tol: float) -> None:
        refine_lsq(st, resid, "2-point", (-np.inf, np.inf), budget, tol)  # type: ignore[arg-type]

    def key(st: Start) -> FloatArray:
        return np.sort_complex(np.roots(_theta_to_poly(st.x, nf))).view(float)

    final_budget = max_nfev or 100 * (nf + 1)
    best_i, polished = global_search(starts, refine, key, 10 * (nf + 1), final_budget)
    best = starts[best_i]
    f = _theta_to_poly(best.x, nf)
    X = regress(best.x)
    bcoef = np.concatenate([np.zeros(nk), _ls(X, y) * (sy / su)])
    yhat = discrete_sim(bcoef, f, data.u)
    fe, fv = _sim_fits(data.y, yhat, ne)
    cost = float(np.mean((data.y[:ne] - yhat[:ne]) ** 2))
    y_arx = discrete_sim(b_arx, a_arx, u) * sy
    arx_stable = bool(np.all(np.abs(np.roots(a_arx)) < 1))
    ref_cost = float(np.mean((data.y[:ne] - y_arx) ** 2)) if arx_stable and np.all(np.isfinite(y_arx)) else math.nan
    ref_label = f"ARX({nf},{nb},{nk}) simulated"
    report = SearchReport(tuple(st.label for st in starts), tuple(st.start_cost * sy * sy for st in starts),
                          tuple(st.cost * sy * sy for st in starts), best.label, len(polished), ref_label, ref_cost)
    m = DiscreteModel(_readonly(f), _readonly(bcoef), nk, dt, "oe", fe, fv, cost, ne, nv, data.source)
    warns = []
    if not m.stable:
        warns.append(f"OE model is unstable: poles {np.round(m.poles, 6).tolist()} are on or outside the unit circle")
    if best_i in polished and best.status == 0:
        warns.append(f"optimiser stopped at the evaluation limit ({final_budget}) before converging")
    if math.isfinite(ref_cost) and cost > ref_cost * (1 + 1e-6):
        warns.append(f"the simple reference model {ref_label} simulates the estimation data better than this "
                     f"OE fit (MSE {ref_cost:.4g} < {cost:.4g}); the search missed the optimum")
    return DiscreteModel(m.a, m.b, nk, dt, "oe", fe, fv, cost, ne, nv, data.source, tuple(warns), report)
