"""Identification from closed-loop data: the plant under a known P or PI controller.

A record taken under feedback (``u = C(s) (r - y)``, reference ``r`` external) cannot be fitted
like open-loop data without care: the input ``u`` depends on the output noise through the
loop, so an output-error fit of ``u -> y`` (the *direct* method) is biased, by an amount that
grows with the noise-to-excitation ratio (Ljung, *System Identification*, 13.4).  The
reference is independent of the noise, so a fit of ``r -> y`` is not.

:func:`fit_closed_loop` therefore fits the plant ``G = B/A`` through the closed loop it forms
with the known controller (the *indirect* method, parameterised in the plant):

    y = T(G) r + e,   T = B Nc / (A Dc + B Nc),   C = Nc/Dc = kp + ki/s

minimising the output error of ``T(G) r`` over the plant's coefficients, from several starts
(the direct fit of ``u -> y``, and for a P controller the division ``G = T/(kp (1 - T))`` of a
fitted closed loop).  It is consistent for white (or any) output noise as long as the
controller is known and linear over the record (no saturation), because only ``r`` enters the
prediction.  Its price: the controller must be known exactly (a gain error ``dkp/kp`` biases
the plant's gain by about the same fraction, where the loop gain is high), and the plant is
only seen through ``T``: frequencies where the loop gain is large tell little about ``G``.
"""

from __future__ import annotations

import math
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import least_squares

from ._ctfit import fit_tf
from ._ctsim import simulate_model
from ._data import DataError, IOData
from ._diagnostics import assess
from ._models import TFModel, _group_roots, _readonly, _sim_fits, _theta_to_poly, fit_val_reason
from ._search import SearchReport

FloatArray = NDArray[np.float64]

__all__ = ["closed_loop_tf", "fit_closed_loop"]


def closed_loop_tf(num: ArrayLike, den: ArrayLike, kp: float, ki: float = 0.0
                   ) -> tuple[FloatArray, FloatArray]:
    """The reference-to-output transfer function of ``num/den`` under ``C = kp + ki/s``.

    Parameters
    ----------
    num, den : array_like
        Plant numerator and denominator, descending powers of s.
    kp, ki : float
        Controller gains (``u = kp e + ki * integral of e``, ``e = r - y``).

    Returns
    -------
    tuple of ndarray
        ``(num_T, den_T)`` of ``T = G C / (1 + G C)`` (``den_T`` monic).

    Examples
    --------
    >>> n, d = closed_loop_tf([1.0], [1.0, 0.0], kp=2.0)
    >>> [float(v) for v in n], [float(v) for v in d]
    ([2.0], [1.0, 2.0])
    """
    b = np.atleast_1d(np.asarray(num, dtype=float))
    a = np.atleast_1d(np.asarray(den, dtype=float))
    nc, dc = (np.array([kp, ki]), np.array([1.0, 0.0])) if ki != 0.0 else (np.array([float(kp)]), np.ones(1))
    bt = np.polymul(b, nc)
    at = np.polyadd(np.polymul(a, dc), bt)
    lead = at[0]
    return bt / lead, at / lead


def fit_closed_loop(
    data: IOData,
    reference: ArrayLike,
    n_poles: int,
    n_zeros: int,
    *,
    kp: float,
    ki: float = 0.0,
    method: Literal["indirect", "direct"] = "indirect",
    n_est: int | None = None,
    stability: Literal["enforce", "free"] = "enforce",
    max_nfev: int | None = None,
) -> TFModel:
    """Fit the plant's transfer function from data taken under a known P or PI controller.

    ``data`` holds the plant input ``u`` (the controller output) and the measured output
    ``y``; ``reference`` the reference ``r`` of the loop, with ``u = kp e + ki * int e``,
    ``e = r - y``.  All three are deviations from the operating point (subtract the values
    at the first sample when the loop starts at rest there).

    * ``method="indirect"`` (default): minimise ``sum (y - T(G) r)^2`` over the plant's
      coefficients (module notes).  Consistent whatever the output noise, since only the
      external ``r`` enters the prediction; the controller must be the one that ran.
    * ``method="direct"``: the open-loop output-error fit :func:`fit_tf` of ``u -> y``,
      ignoring the loop.  It needs no knowledge of the controller, but it is biased under
      feedback (the noise reaches ``u``): use it when the noise is small against the
      excitation, and compare with the indirect fit.

    Parameters
    ----------
    data : IOData
        The closed-loop record (``u`` the plant input, ``y`` the measured output).
    reference : array_like
        The loop's reference, one value per sample of ``data``.
    n_poles, n_zeros : int
        Plant order, ``1 <= n_poles``, ``0 <= n_zeros < n_poles``.
    kp, ki : float
        The controller that ran (continuous PI; a sampled controller much faster than the
        plant is that to within half its sample time).
    method : {"indirect", "direct"}
        See above.
    n_est : int, optional
        Estimation samples (default first 60 %).
    stability : {"enforce", "free"}
        As :func:`fit_tf`, for the plant (an integrating plant sits on the bound, with a
        warning); ``"free"`` lets an unstable plant be fitted (the loop stabilises it).
    max_nfev : int, optional
        Evaluation limit of each indirect refinement (default ``200*(params+1)``).

    Returns
    -------
    TFModel
        The plant ``G``.  For ``"indirect"``, ``fit_est``/``fit_val`` and ``cost`` are those
        of the closed-loop simulation ``T(G) r`` against ``y`` (what is minimised), ``search``
        lists the starts, and ``identifiability`` is computed through the loop (persistence
        of excitation of ``r``, the plant's parameter covariance).

    Raises
    ------
    DataError
        If the reference has the wrong length or is not finite, or the record is too short.
    ValueError
        For bad orders, gains or options.

    Examples
    --------
    >>> import numpy as np
    >>> from aiactl import ident
    >>> dt, n = 0.01, 2000
    >>> r = ident.prbs_signal(n, dt, 1.0, order=7, clock_period=30, seed=1)
    >>> num_t, den_t = closed_loop_tf([2.0], [1.0, 3.0, 0.0], kp=1.5)
    >>> y = ident.simulate_model(num_t, den_t, r, dt)
    >>> u = 1.5 * (r - y)
    >>> m = fit_closed_loop(ident.IOData(np.arange(n) * dt, u, y), r, 2, 0, kp=1.5)
    >>> [round(float(v), 4) for v in m.den], round(float(m.num[-1]), 4)
    ([1.0, 3.0, 0.0], 2.0)
    """
    n, m, r = _checked_closed_loop(data, reference, n_poles, n_zeros, kp, ki, method)
    direct = fit_tf(data, n, m, n_est=n_est, stability=stability, diagnose=method == "direct")
    if method == "direct":
        return direct
    if not np.any(r[: direct.n_est] != r[0]):
        raise DataError("the reference is constant on the estimation samples: the indirect fit needs an "
                        "external excitation (a PRBS or multistep reference)")
    ne, dt = direct.n_est, data.dt
    y_raw = data.y
    fit = _IndirectFit(y_raw, r, ne, dt, n, m, kp, ki, stability)
    labels, start_costs, refined, results = [], [], [], []
    nfev = direct.nfev
    for label, num0, den0 in _closed_loop_starts(data, r, direct, n, m, ne, kp, ki):
        c0, sol, omega = fit.refine(num0, den0, max_nfev)
        nfev += int(sol.nfev)
        labels.append(label)
        start_costs.append(c0 * fit.sy * fit.sy)
        refined.append(float(np.mean(sol.fun**2)) * fit.sy * fit.sy)
        results.append((sol, omega))
    best = int(np.argmin(refined))
    sol, omega = results[best]
    num, den = fit.split(sol.x, omega)
    yhat = fit.closed(num, den, r)
    fe, fv = _sim_fits(y_raw, yhat, ne)
    cost = float(np.mean((y_raw[:ne] - yhat[:ne]) ** 2))
    report = SearchReport(labels=tuple(labels), start_costs=tuple(start_costs), refined_costs=tuple(refined),
                          best=labels[best], n_polished=len(labels), reference="direct u->y fit simulated in the loop",
                          reference_cost=start_costs[0])
    model = TFModel(_readonly(num), _readonly(den), dt, 0.0, n, m, "zero", _readonly(np.zeros(n)), fe, fv, cost,
                    f"closed-loop indirect (C = {kp:g} + {ki:g}/s), {len(labels)} starts (best: {labels[best]})",
                    ne, len(data) - ne, data.source, (), nfev, False, report, fit_val_reason(y_raw, yhat, ne))

    def sim(p: FloatArray, rr: FloatArray) -> FloatArray:
        return fit.closed(p[n:], np.concatenate([[1.0], p[:n]]), rr)

    with np.errstate(all="ignore"):
        idf = assess(sim, num, den, np.zeros(0), (), fit.r_e, y_raw[:ne], dt, model.poles, model.zeros)
    warns = list(idf.warnings)
    if not model.stable:
        warns.insert(0, f"the plant model is not stable (poles {', '.join(f'{complex(p):.4g}' for p in model.poles)}): "
                        "an integrating or unstable plant, stabilised by the loop; tune and simulate it in closed loop only")
    if idf.suggestion:
        warns.append(f"for a better determined model, try {idf.suggestion} as the reference")
    return TFModel(model.num, model.den, dt, 0.0, n, m, "zero", model.free_ic, fe, fv, cost, model.method, ne,
                   model.n_val, data.source, tuple(warns), nfev, False, report, model.fit_val_reason, idf)


def _checked_closed_loop(data: IOData, reference: ArrayLike, n_poles: int, n_zeros: int, kp: float, ki: float,
                         method: str) -> tuple[int, int, FloatArray]:
    """The orders and the reference of :func:`fit_closed_loop`, or its ``ValueError``/``DataError``."""
    if method not in ("indirect", "direct"):
        raise ValueError(f"method must be 'indirect' or 'direct', got {method!r}")
    if not (math.isfinite(kp) and math.isfinite(ki)) or (kp == 0.0 and ki == 0.0):
        raise ValueError(f"need finite controller gains, not both zero, got kp={kp!r}, ki={ki!r}")
    n, m = int(n_poles), int(n_zeros)
    if n < 1 or not 0 <= m < n:
        raise ValueError(f"need n_poles >= 1 and 0 <= n_zeros < n_poles (a strictly proper plant), got {n}, {m}")
    r = np.asarray(reference, dtype=float).reshape(-1)
    if r.size != len(data):
        raise DataError(f"the reference has {r.size} samples, the record {len(data)}")
    if not np.all(np.isfinite(r)):
        raise DataError("the reference holds NaN or inf")
    return n, m, r


def _closed_loop_starts(data: IOData, r: FloatArray, direct: TFModel, n: int, m: int, ne: int, kp: float,
                        ki: float) -> list[tuple[str, FloatArray, FloatArray]]:
    """The starts of the indirect fit: the direct fit, and under a P controller the plant solved
    from a fit of the closed loop ``r -> y``."""
    starts: list[tuple[str, FloatArray, FloatArray]] = [("direct u->y", np.asarray(direct.num), np.asarray(direct.den))]
    if ki == 0.0:
        try:
            t_fit = fit_tf(IOData(data.t, r, data.y, source=data.source), n, m, n_est=ne, diagnose=False)
            nt, dtt = np.asarray(t_fit.num), np.asarray(t_fit.den)
            d_open = np.polysub(dtt, nt)
            if abs(d_open[0]) > 0 and np.all(np.isfinite(d_open)):
                starts.append(("T/(kp(1-T))", nt / (kp * d_open[0]), d_open / d_open[0]))
        except (DataError, ValueError, np.linalg.LinAlgError):
            pass
    return starts


class _IndirectFit:
    """The indirect criterion ``sum (y - T(G) r)^2`` on the estimation samples, in scaled time."""

    def __init__(self, y_raw: FloatArray, r: FloatArray, ne: int, dt: float, n: int, m: int, kp: float,
                 ki: float, stability: str) -> None:
        self.sy = float(np.max(np.abs(y_raw[:ne]))) or 1.0
        self.y = y_raw[:ne] / self.sy
        self.r_e = r[:ne]
        self.ne, self.dt, self.n, self.m, self.kp, self.ki = ne, dt, n, m, kp, ki
        self.lb = np.concatenate([np.zeros(n) if stability == "enforce" else np.full(n, -np.inf),
                                  np.full(m + 1, -np.inf)])

    def split(self, x: FloatArray, omega: float) -> tuple[FloatArray, FloatArray]:
        n, m = self.n, self.m
        den = _theta_to_poly(x[:n], n) * omega ** np.arange(n + 1)
        num = x[n:] * self.sy * omega ** (n - np.arange(m, -1, -1))  # the loop sees the plant's true scale
        return num, den

    def closed(self, num: FloatArray, den: FloatArray, rr: FloatArray) -> FloatArray:
        nt, dtt = closed_loop_tf(num, den, self.kp, self.ki)
        return simulate_model(nt, dtt, rr, self.dt)

    def refine(self, num0: FloatArray, den0: FloatArray, max_nfev: int | None) -> tuple[float, Any, float]:
        """The start's cost, the refined solution and the time scale of a start ``num0/den0``."""
        n, m, sy, lb = self.n, self.m, self.sy, self.lb
        p0 = np.roots(den0)
        mags = np.abs(p0[np.abs(p0) > 1e-12])
        omega = float(np.exp(np.mean(np.log(mags)))) if mags.size else 1.0 / (self.ne * self.dt)
        th0 = _group_roots(np.roots(den0 / omega ** np.arange(n + 1)))
        th0 = np.maximum(th0, lb[:n])
        b0 = np.asarray(num0, dtype=float)[-(m + 1):] / sy / omega ** (n - np.arange(m, -1, -1))
        b0 = np.concatenate([np.zeros(m + 1 - b0.size), b0])
        x0 = np.concatenate([th0, b0])

        def resid(x: FloatArray, omega: float = omega) -> FloatArray:
            num, den = self.split(x, omega)
            with np.errstate(all="ignore"):
                e = self.y - self.closed(num, den, self.r_e) / sy
            return np.where(np.isfinite(e), e, 1e6)

        c0 = float(np.mean(resid(x0) ** 2))
        sol = least_squares(resid, x0, bounds=(lb, np.full(lb.size, np.inf)), method="trf", x_scale="jac",
                            xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=max_nfev or 200 * (x0.size + 1))
        return c0, sol, omega
