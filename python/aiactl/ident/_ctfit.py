"""Continuous-time output-error estimator :func:`fit_tf` (SRIVC and spread starts, global search)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import LinAlgError, qr, solve_triangular
from scipy.optimize import minimize_scalar
from scipy.stats import chi2

from ._ctsim import compute_basis, foh_filter, time_scale
from ._data import DataError, IOData
from ._diagnostics import LR_REGION, Identifiability, assess, experiment_suggestion, with_alternatives
from ._models import (
    TFModel,
    _arx_ls,
    _check_orders,
    _group_roots,
    fit_val_reason,
    _readonly,
    _sim_fits,
    _split_counts,
    _stabilise,
    _theta_to_poly,
    _z_to_s,
    discrete_sim,
    simulate_model,
)
from ._search import SearchReport, Start, global_search, refine_lsq, spread_poles

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

__all__ = ["fit_tf"]

#: Relative resolution of the decay-rate bound of a bounded refit (see ``_test_cancellations``).
BOUND_RTOL = 0.1

#: Largest magnitude of a data value accepted: squares of larger values overflow the criterion.
MAX_ABS_VALUE = 1e150


class _CTProblem:
    """Separable output-error problem in scaled time ``s' = s/omega``."""

    def __init__(self, u: FloatArray, y: FloatArray, dt: float, omega: float,
                 n: int, m: int, estimate_ic: bool) -> None:
        self.u, self.y, self.dt, self.omega = u, y, dt, omega
        self.h = omega * dt
        self.n, self.m, self.estimate_ic = n, m, estimate_ic

    _last: tuple[bytes, FloatArray] | None = None

    def regressors(self, a_s: FloatArray, delay: float) -> FloatArray:
        key = a_s.tobytes() + np.float64(delay).tobytes()
        if self._last is not None and self._last[0] == key:  # the Jacobian right after the residual
            return self._last[1]
        basis = compute_basis(a_s, self.h, self.u, delay * self.omega, free=self.estimate_ic)
        cols = basis.forced[:, : self.m + 1]
        if self.estimate_ic:
            cols = np.hstack([cols, basis.free])
        self._last = (key, cols)
        return cols

    def solve(self, a_s: FloatArray, delay: float) -> tuple[FloatArray, FloatArray]:
        """Linear parameters ``[b'_0..b'_m, c'_0..]`` and residual."""
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            return self._solve(a_s, delay)

    def _solve(self, a_s: FloatArray, delay: float) -> tuple[FloatArray, FloatArray]:
        X = self.regressors(a_s, delay)
        if not np.all(np.isfinite(X)):
            return np.full(X.shape[1], np.nan), np.full(self.y.size, 1e100)
        s = np.linalg.norm(X, axis=0)
        s[s == 0] = 1.0
        c, *_ = np.linalg.lstsq(X / s, self.y, rcond=None)
        lin = c / s
        return lin, self.y - X @ lin

    def cost(self, a_s: FloatArray, delay: float) -> float:
        return float(np.sum(self.solve(a_s, delay)[1] ** 2))

    def jacobian(self, theta: FloatArray, delay: float) -> FloatArray:
        """Exact Jacobian of the variable-projection residual w.r.t. the factor coefficients.

        ``r = y - X(theta) c`` with ``c = X^+ y``; ``dr = -(P_perp dX c + X^+T dX^T r)``
        (Golub and Pereyra).  ``dX`` follows from ``d(s^j/A u) = -(dA) s^j/A^2 u``, so one
        sampled response of ``1/A^2`` (order 2n) gives every column.  Only for a known delay
        and zero initial state.
        """
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            return self._jacobian(theta, delay)

    def _jacobian(self, theta: FloatArray, delay: float) -> FloatArray:
        n, m = self.n, self.m
        a_s = _theta_to_poly(theta, n)
        X = self.regressors(a_s, delay)
        bad = np.zeros((self.y.size, theta.size))
        if not np.all(np.isfinite(X)):
            return bad
        s = np.linalg.norm(X, axis=0)
        s[s == 0] = 1.0
        Q, R = qr(X / s, mode="economic")
        d = np.abs(np.diag(R))
        if d.size == 0 or d.min() <= 1e-13 * d.max():
            full = False
            c, *_ = np.linalg.lstsq(X / s, self.y, rcond=None)
        else:
            full = True
            c = solve_triangular(R, Q.T @ self.y)
        lin = c / s
        r = self.y - X @ lin
        U2 = compute_basis(np.convolve(a_s, a_s), self.h, self.u, delay * self.omega).forced
        if not np.all(np.isfinite(U2)):
            return bad
        g = U2.T @ r
        J = np.empty((self.y.size, theta.size))
        for k, D in enumerate(_factor_gradients(theta, n)):
            w = np.convolve(D, lin)
            dxc = -(U2[:, : w.size] @ w)
            col = dxc - Q @ (Q.T @ dxc)
            if full:
                dxtr = -np.array([float(D @ g[j : j + D.size]) for j in range(m + 1)])
                col = col + Q @ solve_triangular(R, dxtr / s, trans="T")
            J[:, k] = -col
        return J


def _unshift_theta(x: FloatArray, n: int, c: float) -> FloatArray:
    """Factor coefficients of ``A(s)`` from those ``x`` of ``A(s - c)`` (scaled time).

    ``s^2 + a s + b`` with ``a = a~ + 2c``, ``b = b~ + a~ c + c^2``; ``s + g`` with
    ``g = g~ + c``.  ``x >= 0`` is then exactly "every root of A has real part <= -c".
    """
    if c == 0.0:
        return x
    th = np.array(x, dtype=float, copy=True)
    q = n // 2
    for i in range(q):
        th[2 * i] = x[2 * i] + 2.0 * c
        th[2 * i + 1] = x[2 * i + 1] + x[2 * i] * c + c * c
    if n % 2:
        th[2 * q] = x[2 * q] + c
    return th


def _shift_jacobian(n: int, c: float) -> FloatArray:
    """``d theta / d x`` of :func:`_unshift_theta` (constant)."""
    M = np.eye(n // 2 * 2 + n % 2)
    for i in range(n // 2):
        M[2 * i + 1, 2 * i] = c
    return M


def _factor_gradients(theta: FloatArray, n: int) -> list[FloatArray]:
    """``dA/dtheta_k`` (ascending powers, length ``n``) for the factored denominator."""
    q = n // 2
    factors = [np.array([1.0, theta[2 * i], theta[2 * i + 1]]) for i in range(q)]
    if n % 2:
        factors.append(np.array([1.0, theta[2 * q]]))

    def rest(skip: int) -> FloatArray:
        p = np.ones(1)
        for i, f in enumerate(factors):
            if i != skip:
                p = np.convolve(p, f)
        return p

    out: list[FloatArray] = []
    for i in range(q):
        r = rest(i)
        d_alpha = np.concatenate([r, [0.0]])  # s * rest
        for dpoly in (d_alpha, r):
            asc = dpoly[::-1]
            out.append(np.concatenate([asc, np.zeros(n - asc.size)]))
    if n % 2:
        asc = rest(q)[::-1]
        out.append(np.concatenate([asc, np.zeros(n - asc.size)]))
    return out


def _srivc(prob: _CTProblem, a_s: FloatArray, delay: float, max_iter: int = 30, tol: float = 1e-9
           ) -> tuple[FloatArray, int]:
    """Simplified refined instrumental variable iterations (Young; Garnier).

    Prefilters ``u`` and ``y`` by ``1/A(s)`` of the current estimate,
    builds instruments from the noise-free auxiliary model output and solves
    the IV normal equations for the continuous coefficients; repeats.
    Returns the scaled denominator and the number of iterations done.
    """
    n, m, h = prob.n, prob.m, prob.h
    u, y = prob.u, prob.y
    b, _ = prob.solve(a_s, delay)
    b = b[: m + 1]
    theta_old = np.concatenate([a_s[1:], b])
    it = 0
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        while it < max_iter:
            it += 1
            Uf = compute_basis(a_s, h, u, delay * prob.omega).forced  # s^j/A u
            Yf = foh_filter(a_s, h, y)  # s^j/A y
            A2 = np.convolve(a_s, a_s)
            U2 = compute_basis(A2, h, u, delay * prob.omega).forced  # s^k/A^2 u, k=0..2n
            # auxiliary-model instruments: s^j/A * (B/A u) = sum_i b_i s^(i+j)/A^2 u
            Xf = np.column_stack([U2[:, j : j + m + 1] @ b for j in range(n)])
            phi = np.hstack([-Yf[:, n - 1 :: -1], Uf[:, m::-1]])
            zeta = np.hstack([-Xf[:, ::-1], Uf[:, m::-1]])
            target = Yf[:, n]
            if not (np.all(np.isfinite(phi)) and np.all(np.isfinite(zeta))):
                break
            sc = np.linalg.norm(phi, axis=0)
            sc[sc == 0] = 1.0
            Mzp = zeta.T @ (phi / sc)
            try:
                th = np.linalg.solve(Mzp, zeta.T @ target) / sc
            except np.linalg.LinAlgError:
                th, *_ = np.linalg.lstsq(Mzp, zeta.T @ target, rcond=None)
                th = th / sc
            if not np.all(np.isfinite(th)):
                break
            a_new = np.concatenate([[1.0], th[:n]])
            b = th[n:][::-1]  # ascending powers
            roots = np.roots(a_new)
            if np.any(roots.real >= 0):
                a_new = np.real(np.poly(_stabilise(roots)))
            a_s = a_new
            theta = np.concatenate([a_s[1:], b])
            if float(np.linalg.norm(theta - theta_old)) <= tol * max(float(np.linalg.norm(theta)), 1e-300):
                break
            theta_old = theta
    return a_s, it


def check_record(data: IOData, n_est: int | None, need: int, what: str) -> tuple[int, int, float, float]:
    """``(n_est, n_val, su, sy)`` for a record that can be fitted, else :class:`DataError`.

    Refuses a record too short for ``need`` estimation samples, an input identically zero or
    an output constant on the estimation samples, and values whose squares overflow the
    criterion.  ``su, sy`` scale the input and output to order one (the fits are invariant
    to the scaling, their rounding is not).
    """
    ne, nv = _split_counts(data, n_est, need=need, what=what)
    if ne < need:
        raise DataError(f"{ne} estimation samples are too few for {what}; use at least {need}")
    u, y = data.u[:ne], data.y[:ne]
    if not np.any(u):
        raise DataError("the input is identically zero on the estimation samples; nothing to identify")
    if np.ptp(y) == 0:
        raise DataError(f"the output is constant (y = {float(y[0]):g}) on the {ne} estimation samples: "
                        "the input had no visible effect, so there is nothing to identify")
    su = float(np.max(np.abs(data.u)))
    sy = float(np.max(np.abs(data.y)))
    for name, v in (("input", su), ("output", sy)):
        if v > MAX_ABS_VALUE:
            raise DataError(f"the {name} reaches {v:.3g}; values above {MAX_ABS_VALUE:g} overflow the "
                            "squared-error criterion: rescale the data (other units)")
        if v < 1.0 / MAX_ABS_VALUE:
            raise DataError(f"the {name} is at most {v:.3g} in magnitude, too small to fit: "
                            "rescale the data (other units)")
    return ne, nv, su, sy


def _check_fit_options(n_poles: int, n_zeros: int, init: str, initial_condition: str, stability: str,
                       stability_margin: float, delay: float | str, n_spread: int | None) -> float:
    """Refuse invalid orders and options of :func:`fit_tf` (``ValueError``); the stability margin."""
    _check_orders(n_poles=n_poles, n_zeros=n_zeros)
    if n_poles < 1 or n_zeros > n_poles:
        raise ValueError(f"need n_poles >= 1 and 0 <= n_zeros <= n_poles, got {n_poles} and {n_zeros}")
    if init not in ("srivc", "arx"):
        raise ValueError(f"init must be 'srivc' or 'arx', got {init!r}")
    if initial_condition not in ("zero", "estimate"):
        raise ValueError(f"initial_condition must be 'zero' or 'estimate', got {initial_condition!r}")
    if stability not in ("enforce", "free"):
        raise ValueError(f"stability must be 'enforce' or 'free', got {stability!r}")
    margin = float(stability_margin)
    if not (math.isfinite(margin) and margin >= 0.0):
        raise ValueError(f"stability_margin must be a finite number >= 0 (rad/s), got {stability_margin!r}")
    if margin > 0.0 and stability != "enforce":
        raise ValueError("stability_margin needs stability='enforce'")
    estimate_delay = isinstance(delay, str)
    if estimate_delay and delay != "estimate":
        raise ValueError(f"delay must be a number of seconds >= 0 or 'estimate', got {delay!r}")
    if not estimate_delay and not (float(delay) >= 0 and math.isfinite(float(delay))):
        raise ValueError(f"delay must be >= 0 s, got {delay!r}")
    if n_spread is not None and (int(n_spread) != n_spread or n_spread < 0):
        raise ValueError(f"n_spread must be a non-negative integer, got {n_spread!r}")
    return margin


class _OESearch:
    """The output-error search of :func:`fit_tf` on scaled data.

    Holds the bounds of the optimised vector (the denominator's factor coefficients, plus
    the delay in samples when estimated) and builds, scans and refines the starts.
    """

    def __init__(self, u: FloatArray, y: FloatArray, dt: float, ne: int, n: int, m: int, *,
                 estimate_ic: bool, estimate_delay: bool, tau: float, tau_max: float, margin: float,
                 stability: str) -> None:
        self.u, self.y, self.dt, self.ne, self.n, self.m = u, y, dt, ne, n, m
        self.estimate_ic, self.estimate_delay = estimate_ic, estimate_delay
        self.tau, self.tau_max, self.margin = tau, tau_max, margin
        self.analytic = not estimate_delay and not estimate_ic
        self.m_max = max(int(tau_max / dt), 0)
        self.theta_size = n // 2 * 2 + n % 2
        th_lb = np.zeros(self.theta_size) if stability == "enforce" else np.full(self.theta_size, -np.inf)
        if estimate_delay:
            self.lb = np.concatenate([th_lb, [0.0]])
            self.ub = np.concatenate([np.full(self.theta_size, np.inf), [max(tau_max / dt, 1e-9)]])
        else:
            self.lb, self.ub = th_lb, np.full(self.theta_size, np.inf)
        self.tau_scan: list[float] = []  # the whole-sample delay scan, done once (from the ARX start)

    def problem(self, p: ComplexArray) -> _CTProblem:
        return _CTProblem(self.u, self.y, self.dt, time_scale(p, self.dt, self.ne), self.n, self.m,
                          self.estimate_ic)

    def scan_delay(self, pr: _CTProblem, a_s: FloatArray, centre: float | None) -> float:
        """Whole-sample scan (centre None) or 1-D refinement around ``centre``."""
        dt, tau_max = self.dt, self.tau_max
        if centre is None:
            grid = np.arange(self.m_max + 1) * dt
            return float(grid[int(np.argmin([pr.cost(a_s, float(g)) for g in grid]))])
        lo_, hi_ = max(0.0, centre - dt), min(tau_max, centre + dt)
        if hi_ <= lo_:
            return centre
        r = minimize_scalar(lambda t_: pr.cost(a_s, float(t_)), bounds=(lo_, hi_), method="bounded",
                            options={"xatol": 1e-6 * dt})
        return float(r.x) if r.fun <= pr.cost(a_s, centre) else centre

    def unpack(self, x: FloatArray, omega: float) -> tuple[FloatArray, float]:
        th = _unshift_theta(x[:self.theta_size], self.n, self.margin / omega)
        return _theta_to_poly(th, self.n), (float(x[-1]) * self.dt if self.estimate_delay else self.tau)

    def make_start(self, label: str, p: ComplexArray, tau_c: float | None = None) -> Start:
        p = _stabilise(p)
        if self.margin > 0.0:  # start strictly inside the margin
            p.real = np.minimum(p.real, -1.1 * self.margin)
        pr = self.problem(p)
        a0 = np.real(np.poly(p / pr.omega))
        if tau_c is None and self.estimate_delay:
            if not self.tau_scan:
                self.tau_scan.append(self.scan_delay(pr, a0, None))
            tau_c = self.tau_scan[0]
        elif tau_c is None:
            tau_c = self.tau
        theta0 = _group_roots(np.roots(a0) + self.margin / pr.omega)
        x0 = np.concatenate([theta0, [tau_c / self.dt]]) if self.estimate_delay else theta0
        x0 = np.minimum(np.maximum(x0, self.lb), self.ub)
        return Start(label, x0, pr.cost(a0, tau_c) / self.ne, pr)

    def refine(self, st: Start, budget: int, tol: float) -> None:
        pr: _CTProblem = st.payload
        n, tau = self.n, self.tau

        def resid(x: FloatArray) -> FloatArray:
            a_s, d = self.unpack(x, pr.omega)
            return pr.solve(a_s, d)[1]

        c = self.margin / pr.omega
        M = _shift_jacobian(n, c)
        jac: Callable[[FloatArray], FloatArray] | str = "2-point"
        if self.analytic and c == 0.0:
            jac = lambda x: pr.jacobian(x, tau)  # noqa: E731
        elif self.analytic:
            jac = lambda x: pr.jacobian(_unshift_theta(x, n, c), tau) @ M  # noqa: E731
        refine_lsq(st, resid, jac, (self.lb, self.ub), budget, tol)

    def key(self, st: Start) -> FloatArray:
        return np.sort_complex(np.roots(self.unpack(st.x, st.payload.omega)[0]) * st.payload.omega).view(float)


def _raw_starts(a_arx: FloatArray, dt: float, ne: int, n: int, n_spread: int | None,
                start_poles: ArrayLike | None) -> list[tuple[str, ComplexArray]]:
    """The starting pole sets: the ARX poles, band poles, spread sets and the given poles."""
    p_arx = _stabilise(_z_to_s(np.roots(a_arx), dt))
    band = (1.0 / (ne * dt), math.pi / (10.0 * dt))
    p_band = -np.geomspace(band[0], band[1], n + 2)[1:-1].astype(complex)
    raw_starts: list[tuple[str, ComplexArray]] = [("arx poles", p_arx), ("band poles", p_band)]
    n_sp = 4 + n if n_spread is None else int(n_spread)
    raw_starts += [(f"spread {k + 1}", p) for k, p in enumerate(spread_poles(n, band[0], band[1], n_sp))]
    if start_poles is not None:
        p_user = np.asarray(start_poles, dtype=complex).reshape(-1)
        if p_user.size != n or not np.all(np.isfinite(p_user)):
            raise ValueError(f"start_poles must hold {n} finite poles, got {p_user.size}")
        if not np.allclose(np.sort_complex(p_user), np.sort_complex(p_user.conj()), rtol=1e-9, atol=1e-12):
            raise ValueError("start_poles must be closed under complex conjugation")
        raw_starts.append(("given poles", _stabilise(p_user)))
    return raw_starts


def _refined_starts(search: _OESearch, raw_starts: list[tuple[str, ComplexArray]], init: str) -> list[Start]:
    """A start per pole set, plus SRIVC (and delay-SRIVC) from the ARX and band poles."""
    dt, estimate_delay = search.dt, search.estimate_delay
    starts: list[Start] = []
    for label, p in raw_starts:
        st = search.make_start(label, p)
        starts.append(st)
        if init != "srivc" or label not in ("arx poles", "band poles"):
            continue
        pr = st.payload
        a0 = np.real(np.poly(_stabilise(p) / pr.omega))
        tau_c = float(st.x[-1]) * dt if estimate_delay else search.tau
        try:
            a_sr, iters = _srivc(pr, a0, tau_c, max_iter=15)
            # alternate SRIVC and a 1-D delay refinement (delay-SRIVC)
            for _ in range(3 if estimate_delay else 0):
                tau_new = search.scan_delay(pr, a_sr, None)
                tau_new = search.scan_delay(pr, a_sr, tau_new)
                if abs(tau_new - tau_c) <= 1e-9 * dt:
                    break
                tau_c = tau_new
                a_sr, it2 = _srivc(pr, a_sr, tau_c)
                iters += it2
            p_sr = np.asarray(np.roots(a_sr) * pr.omega, dtype=np.complex128)
            if np.all(np.isfinite(p_sr)):
                starts.append(search.make_start(f"srivc from {label}, {iters} it", p_sr, tau_c))
        except (np.linalg.LinAlgError, LinAlgError, ValueError):
            pass
    return starts


def _search_report(starts: list[Start], best: Start, n_polished: int, u: FloatArray, y_raw: FloatArray,
                   sy: float, a_arx: FloatArray, b_arx: FloatArray, nk0: int, n: int, m: int, cost: float,
                   warns: list[str]) -> SearchReport:
    """The search's report, with the ARX model of the same order simulated from rest as the
    simple reference; warns (into *warns*) when that reference simulates the data better."""
    y_arx = discrete_sim(b_arx, a_arx, u) * sy
    arx_stable = bool(np.all(np.abs(np.roots(a_arx)) < 1)) if a_arx.size > 1 else True
    ref_cost = float(np.mean((y_raw - y_arx) ** 2)) if arx_stable and np.all(np.isfinite(y_arx)) else math.nan
    ref_label = f"ARX({n},{n},{nk0}) simulated"
    report = SearchReport(
        labels=tuple(st.label for st in starts),
        start_costs=tuple(st.start_cost * sy * sy for st in starts),
        refined_costs=tuple(st.cost * sy * sy for st in starts),
        best=best.label, n_polished=n_polished, reference=ref_label, reference_cost=ref_cost)
    if math.isfinite(ref_cost) and cost > ref_cost * (1 + 1e-6):
        warns.append(f"the simple reference model {ref_label} simulates the estimation data better than "
                     f"this fit (MSE {ref_cost:.4g} < {cost:.4g}): the structure ({n} poles, {m} zeros) is "
                     "too restrictive for the data, or the search missed the optimum; try other orders")
    return report


def _add_model_warnings(warns: list[str], model: TFModel, th_opt: FloatArray, stability: str, margin: float,
                        tau: float, tau_max: float, estimate_delay: bool) -> None:
    """Add to *warns* what the fitted model shows: instability, an active stability bound, poles or
    zeros beyond Nyquist, near cancellations, a delay at its bound."""
    poles, zeros = model.poles, model.zeros
    if not model.stable:
        tol = 1e-9 * max(1.0, float(np.max(np.abs(poles))))
        bad = [complex(round(p.real, 6), round(p.imag, 6)) for p in poles if p.real >= -tol]
        warns.insert(0, f"model is UNSTABLE (or marginally stable): pole(s) {bad} have real part >= "
                        f"{-tol:.1e}; "
                        "do not use it for simulation or tuning without care (try another order, "
                        "a longer record or a richer input)")
    th_active = stability == "enforce" and np.any(th_opt <= 1e-10 * max(1.0, float(np.max(np.abs(th_opt)))))
    if th_active and margin > 0.0:
        warns.append(f"the stability margin is active: a pole sits at real part -{margin:.4g} rad/s "
                     "(stability_margin); the data may want a slower pole")
    elif th_active:
        warns.append("the stability constraint is active: a pole sits on the imaginary axis "
                     "(an integrator or undamped mode); the data may want an unstable model, "
                     "try stability='free' to see it")
    nyq = math.pi / model.dt
    fast = [complex(p) for p in poles if abs(p) > nyq] + [complex(z) for z in zeros if abs(z) > nyq]
    if fast:
        warns.append(f"pole/zero magnitudes above the Nyquist frequency pi/dt = {nyq:.4g} rad/s "
                     f"({', '.join(f'{c:.4g}' for c in fast)}) are not resolved by the data; "
                     "the model acts like a lower-order one there")
    for p in poles:
        for z in zeros:
            if abs(p - z) < 1e-2 * max(abs(p), abs(z), 1e-12):
                warns.append(f"pole {p:.6g} and zero {z:.6g} nearly cancel: the order is probably "
                             "higher than the data support")
    if estimate_delay and tau_max > 0 and tau >= 0.999 * tau_max:
        warns.append(f"estimated delay {tau:g} s is at the upper bound max_delay = {tau_max:g} s; raise max_delay")


def _with_alternative_fits(ident: Identifiability, search: _OESearch, starts: list[Start], best: Start,
                           cost: float, num: FloatArray, den: FloatArray, gain: float,
                           poles: ComplexArray) -> Identifiability:
    """*ident* with the other fits inside the likelihood region: refined starts, and the refits
    without a pair."""
    ne, m = search.ne, search.m
    alts = []
    for st in starts:
        if st is not best and math.isfinite(st.cost) and ne * math.log(max(st.cost, 1e-300) / max(best.cost, 1e-300)) <= LR_REGION:
            a_i, tau_i = search.unpack(st.x, st.payload.omega)
            alts.append(_unscale(a_i, st.payload.solve(a_i, tau_i)[0][: m + 1], st.payload.omega, gain))
    for alt in (ident.reduced, ident.bounded):
        if alt is not None and ne * math.log(max(alt.cost, 1e-300) / max(cost, 1e-300)) <= LR_REGION:
            alts.append((np.asarray(alt.num), np.asarray(alt.den)))
    return with_alternatives(ident, num, den, search.dt, [a for a in alts if np.all(np.isfinite(a[0]))],
                             poles, ne)


def fit_tf(
    data: IOData,
    n_poles: int,
    n_zeros: int,
    *,
    n_est: int | None = None,
    delay: float | Literal["estimate"] = 0.0,
    init: Literal["srivc", "arx"] = "srivc",
    initial_condition: Literal["zero", "estimate"] = "zero",
    stability: Literal["enforce", "free"] = "enforce",
    start_poles: ArrayLike | None = None,
    max_delay: float | None = None,
    max_nfev: int | None = None,
    n_spread: int | None = None,
    diagnose: bool = True,
    stability_margin: float = 0.0,
) -> TFModel:
    """Fit a continuous-time transfer function by output-error minimisation (global search).

    The model output is simulated exactly for an input held constant between
    samples (ZOH) at the data's sample time, and the sum of squared output
    errors on the estimation samples is minimised with
    ``scipy.optimize.least_squares``.  The numerator coefficients (and the
    initial state, if estimated) enter linearly and are eliminated by linear
    least squares at every evaluation (variable projection), so the
    optimiser only sees the denominator: the coefficients of its real
    quadratic/linear factors in time scaled by ``omega`` (the geometric mean
    of the starting pole magnitudes), plus the delay when estimated.

    Output error is not convex, so the fit is a **multi-start search**: the
    ARX poles, SRIVC iterated from the ARX and band poles, ``n_spread`` pole
    sets spread over the band the record resolves (real and complex), and
    ``start_poles`` (e.g. the previous order's model) are each refined
    locally; the distinct best few are refined to convergence and the best
    one is returned.  ``model.search`` reports the number of starts and the
    spread of their refined costs.  The returned cost is never above the
    refined cost of any start; if a simple ARX model of the same order
    simulates the data better, a warning says so.

    Parameters
    ----------
    data : IOData
        The record.  The first ``n_est`` samples are used for estimation,
        the rest for validation.
    n_poles, n_zeros : int
        Model order, ``1 <= n_poles``, ``0 <= n_zeros <= n_poles``.
    n_est : int, optional
        Estimation samples; default first 60 % (1200 of 2000, as the paper).
        ``n_est = len(data)`` uses everything and leaves ``fit_val`` NaN.
    delay : float or "estimate"
        Known input delay (s), or ``"estimate"``: scan whole-sample delays
        up to ``max_delay`` and refine a fractional delay jointly.
    init : {"srivc", "arx"}
        ``"srivc"``: the starts include SRIVC (continuous instrumental
        variable iterations) from the ARX and band poles.  ``"arx"``: no
        SRIVC; the ARX poles and the spread starts only.
    initial_condition : {"zero", "estimate"}
        ``"zero"``: the plant is at rest at the first sample and the input
        was zero before it.  ``"estimate"``: additionally fit the free
        response (initial state) at the first sample.
    stability : {"enforce", "free"}
        ``"enforce"`` (default) bounds every factor coefficient of the
        denominator at >= 0, which is exactly the set of models with no pole
        in the open right half plane (a pole may reach the imaginary axis:
        integrators stay representable; a warning says so).  ``"free"``
        lets the fit go unstable; the result then carries a warning.
    start_poles : array_like, optional
        Extra starting poles (``n_poles`` values, conjugate pairs complete),
        refined alongside the automatic starts; e.g. a lower-order model's
        poles plus one more.
    max_delay : float, optional
        Upper bound for the estimated delay (s); default 10 % of the
        estimation record.
    max_nfev : int, optional
        Evaluation limit of the final refinement (default ``100*(params+1)``).
    n_spread : int, optional
        Number of spread pole sets among the starts (default ``4 + n_poles``;
        0 disables them).
    diagnose : bool
        Compute :attr:`TFModel.identifiability` (parameter standard deviations, persistence
        of excitation, separability of the poles, near cancellations tested by a refit
        without the pair) and add its warnings (default True).
    stability_margin : float
        With ``stability="enforce"``: every pole is constrained to a real part of at most
        ``-stability_margin`` (rad/s; default 0, the imaginary axis).  Exact, as a bound on
        the factor coefficients of ``A(s - stability_margin)``.  A warning says when the
        bound is active.  :func:`fit_tf` uses it itself for the bounded refit of a pole-zero
        pair slower than the record resolves (``Identifiability.bounded``).

    Returns
    -------
    TFModel

    Raises
    ------
    ValueError
        On invalid orders or options.
    DataError
        If the record is too short for the requested order, the input is
        identically zero, the output is constant, or the values are too large
        to square.

    See Also
    --------
    compare_orders : fit several orders and pick one.
    compare, residual_analysis, plot_fit : check the model.

    Examples
    --------
    A first-order plant ``2/(s + 1)`` (valve command to position, mm) sampled at 0.05 s
    under a PRBS, with 0.01 mm of measurement noise:

    >>> from aiactl import ident
    >>> u = ident.prbs_signal(200, 0.05, order=5, clock_period=2)
    >>> data = ident.make_data(lambda v: ident.simulate_tf([2], [1, 1], v, 0.05), u, 0.05, noise_std=0.01, seed=1)
    >>> model = ident.fit_tf(data, n_poles=1, n_zeros=0)
    >>> model.num.round(2).tolist(), model.den.round(2).tolist(), model.poles.real.round(2).tolist()
    ([2.0], [1.0, 1.0], [-1.0])
    >>> round(model.fit_est), round(model.fit_val), model.warnings
    (97, 96, ())
    >>> model.search.n_at_best > 1, model.identifiability.determined   # several starts agree
    (True, True)
    """
    margin = _check_fit_options(n_poles, n_zeros, init, initial_condition, stability, stability_margin,
                                delay, n_spread)
    estimate_delay = isinstance(delay, str)
    n, m = int(n_poles), int(n_zeros)
    n_lin = m + 1 + (n if initial_condition == "estimate" else 0)
    ne, nv, su, sy = check_record(data, n_est, 4 * (n + n_lin) + 10, f"{n} poles and {m} zeros")
    u_raw, y_raw, dt = data.u[:ne], data.y[:ne], data.dt
    u, y = u_raw / su, y_raw / sy
    warns: list[str] = []
    tau_max = (0.1 * ne * dt if max_delay is None else float(max_delay)) if estimate_delay else 0.0
    tau = 0.0 if estimate_delay else float(delay)
    estimate_ic = initial_condition == "estimate"
    search = _OESearch(u, y, dt, ne, n, m, estimate_ic=estimate_ic, estimate_delay=estimate_delay,
                       tau=tau, tau_max=tau_max, margin=margin, stability=stability)

    # --- the starts ---------------------------------------------------------------------
    nk0 = 1 + round(tau / dt)
    a_arx, b_arx, _ = _arx_ls(u, y, n, n, nk0)
    raw_starts = _raw_starts(a_arx, dt, ne, n, n_spread, start_poles)
    starts = _refined_starts(search, raw_starts, init)

    # --- local refinement of every start, then polish the distinct best ----------------
    n_x = search.theta_size + (1 if estimate_delay else 0)
    scout = 5 * (n_x + 1) if search.analytic else 4 * (n_x + 1)
    final_budget = max_nfev or 100 * (n_x + 1)
    best_i, polished = global_search(starts, search.refine, search.key, scout, final_budget)
    best = starts[best_i]
    prob: _CTProblem = best.payload
    omega = prob.omega
    a_s, tau = search.unpack(best.x, omega)
    lin, _ = prob.solve(a_s, tau)
    if best_i in polished and best.status == 0:
        warns.append(f"optimiser stopped at the evaluation limit ({final_budget} evaluations) before converging")
    if not np.all(np.isfinite(lin)):
        raise DataError("the output-error fit broke down (non-finite model output); check the data")
    num, den = _unscale(a_s, lin[: m + 1], omega, sy / su)
    powers = omega ** np.arange(n + 1)
    free_ic = lin[m + 1 :] * powers[:n] * sy if estimate_ic else np.zeros(n)
    if num.size > 1 and num[0] == 0.0:
        warns.append("leading numerator coefficient is exactly zero: a zero went to infinity")

    yhat = simulate_model(num, den, data.u, dt, delay=tau, free_ic=free_ic if estimate_ic else None)
    fe, fv = _sim_fits(data.y, yhat, ne)
    fv_reason = fit_val_reason(data.y, yhat, ne)
    cost = float(np.mean((y_raw - yhat[:ne]) ** 2))

    # --- the simple reference: the ARX model of the same order, simulated from rest ---------
    report = _search_report(starts, best, len(polished), u, y_raw, sy, a_arx, b_arx, nk0, n, m, cost, warns)

    method = f"oe-ct, {report.n_starts} starts (best: {best.label})"
    if margin > 0.0:
        method += f", poles at real part <= -{margin:.4g} rad/s"
    if estimate_delay:
        method += ", delay estimated"
    model = TFModel(_readonly(num), _readonly(den), dt, tau, n, m, initial_condition,
                    _readonly(free_ic), fe, fv, cost, method, ne, nv, data.source, (),
                    sum(st.nfev for st in starts), estimate_delay, report)
    _add_model_warnings(warns, model, best.x[:search.theta_size], stability, margin, tau, tau_max, estimate_delay)
    ident = _assess(model, u_raw, y_raw, 2 * len(data)) if diagnose else None
    if ident is not None and ident.cancel_candidates:
        ident = _test_cancellations(ident, model, data, n_est, delay, initial_condition, stability, margin)
    if ident is not None:
        ident = _with_alternative_fits(ident, search, starts, best, cost, num, den, sy / su, model.poles)
    if ident is None:
        return TFModel(model.num, model.den, dt, tau, n, m, initial_condition, model.free_ic, fe, fv,
                       cost, method, ne, nv, data.source, tuple(warns), model.nfev, estimate_delay, report,
                       fv_reason, None)
    warns += ident.warnings
    if ident.suggestion:
        warns.append(f"for a better determined model, try {ident.suggestion}")
    return TFModel(model.num, model.den, dt, tau, n, m, initial_condition, model.free_ic, fe, fv,
                   cost, method, ne, nv, data.source, tuple(warns), model.nfev, estimate_delay, report,
                   fv_reason, ident)


def _test_cancellations(ident: Identifiability, model: TFModel, data: IOData, n_est: int | None,
                        delay: float | str, initial_condition: str, stability: str,
                        margin: float) -> Identifiability:
    """Refit without each pole-zero pair the uncertainty cannot separate (or both slower than
    the record resolves); warn when the likelihood ratio ``N ln(V_reduced / V)`` is below the
    larger of its chi-square(2) 99 % point and the BIC price of the pair's two parameters
    (``2 ln N``), i.e. the data do not need the pair; the reduced fit is kept as
    ``Identifiability.reduced``.

    When the data need the pair but it is slower than the record resolves, refit the same
    order with every pole at least ``1/T_est`` fast (``stability_margin``); when that is as
    good by the same test, the data do not need the pair *that slow*: the bound is raised to
    the fastest one the data accept (bisection to ``BOUND_RTOL``) and that fit is kept as
    ``Identifiability.bounded``."""
    ne = model.n_est
    thr = max(float(chi2.ppf(0.99, 2)), 2.0 * math.log(ne))
    poles, zeros = model.poles, model.zeros
    warns = list(ident.warnings)
    reduced = bounded = None
    slow = 1.0 / (ne * model.dt)
    slow_pairs = []
    for i, j in ident.cancel_candidates:
        keep = np.delete(poles, [i] + ([k for k in range(poles.size) if k != i and poles[k] == np.conj(poles[i])
                                        and poles[i].imag != 0][:1]))
        n_red = keep.size
        m_red = model.n_zeros - (model.n_poles - n_red)
        if n_red < 1 or m_red < 0:
            continue
        red = fit_tf(data, n_red, m_red, n_est=n_est, delay=delay, initial_condition=initial_condition,  # type: ignore[arg-type]
                     stability=stability, start_poles=keep, n_spread=0, init="arx", diagnose=False,  # type: ignore[arg-type]
                     stability_margin=margin)
        lr = ne * math.log(max(red.cost, 1e-300) / max(model.cost, 1e-300))
        if abs(poles[i]) < slow and abs(zeros[j]) < slow:
            slow_pairs.append((i, j, lr))
        if lr < thr:
            warns.append(f"pole {_fmt_c(poles[i])} and zero {_fmt_c(zeros[j])} nearly cancel and the data do not "
                         f"need the pair: without it ({n_red} poles, {m_red} zeros) the fit is as good "
                         f"(likelihood ratio {lr:.3g} < {thr:.3g}, the larger of chi-square 99 % and BIC's "
                         "2 ln N); the order is probably "
                         "higher than the data support (TFModel.recommended is that model)")
            reduced = red
            break
    if reduced is None and slow_pairs and stability == "enforce" and margin < slow:
        i, j, lr_red = slow_pairs[0]

        def bounded_fit(rate: float, start: ComplexArray, quick: bool) -> tuple[TFModel, float]:
            fit = fit_tf(data, model.n_poles, model.n_zeros, n_est=n_est, delay=delay,  # type: ignore[arg-type]
                         initial_condition=initial_condition, stability="enforce",  # type: ignore[arg-type]
                         stability_margin=rate, start_poles=start, diagnose=False,
                         **({"n_spread": 0, "init": "arx"} if quick else {}))  # type: ignore[arg-type]
            return fit, ne * math.log(max(fit.cost, 1e-300) / max(model.cost, 1e-300))

        bnd, lr = bounded_fit(slow, poles, False)
        keep_txt = (f"pole {_fmt_c(poles[i])} and zero {_fmt_c(zeros[j])} are both slower than the record resolves "
                    f"(1/T_est = {slow:.3g} rad/s) and the data need the pair (without it the likelihood ratio is "
                    f"{lr_red:.3g} >= {thr:.3g})")
        if lr < thr:
            # the discrepancy principle: the fastest decay-rate bound the data accept (the cost rises
            # with the bound, so bisect it on a log scale to within BOUND_RTOL)
            lo, hi = slow, math.pi / (10.0 * model.dt)
            while hi > lo * (1.0 + BOUND_RTOL):
                mid = math.sqrt(lo * hi)
                fit, lr_mid = bounded_fit(mid, bnd.poles, True)
                if lr_mid < thr:
                    lo, bnd, lr = mid, fit, lr_mid
                else:
                    hi = mid
            warns.append(f"{keep_txt}, but not that slow: with every pole at least {lo:.3g} rad/s fast (the fastest "
                         f"such bound the data accept) the fit is as good (likelihood ratio {lr:.3g} < {thr:.3g}); the "
                         "record cannot place the slow pole, so its response beyond the record is a guess either way: "
                         "TFModel.recommended is the bounded fit, whose slow mode settles as fast as the data allow "
                         "instead of drifting")
            bounded = bnd
        else:
            warns.append(f"{keep_txt}, and a pole slower than {slow:.3g} rad/s (likelihood ratio {lr:.3g} >= "
                         f"{thr:.3g} with every pole at least that fast): the response beyond the record is an "
                         "extrapolation of a pole the record cannot place")
    suggestion = ident.suggestion
    if len(warns) > len(ident.warnings) and not suggestion:
        suggestion = experiment_suggestion(poles, model.dt, ne, 0.0)
    return replace(ident, warnings=tuple(warns), suggestion=suggestion, reduced=reduced, bounded=bounded)


def _unscale(a_s: FloatArray, b_s: FloatArray, omega: float, gain: float) -> tuple[FloatArray, FloatArray]:
    """``(num, den)`` in seconds from the scaled-time ``a_s`` and numerator ``b_s``
    (ascending, of the scaled output per scaled input; ``gain = sy/su``)."""
    n, m = a_s.size - 1, b_s.size - 1
    den = a_s * omega ** np.arange(n + 1)
    num = (b_s * omega ** (n - np.arange(m + 1)))[::-1] * gain
    return num, den


def _fmt_c(z: complex) -> str:
    z = complex(z)
    return f"{z.real:.4g}" if abs(z.imag) < 1e-12 else f"{z.real:.4g}{z.imag:+.4g}j"


def _assess(model: TFModel, u: FloatArray, y: FloatArray, horizon: int | None = None) -> Identifiability:
    """:func:`~._diagnostics.assess` for a fitted :class:`TFModel` on its estimation data."""
    n, m = model.n_poles, model.n_zeros
    est_ic = model.initial_condition == "estimate"
    extra = np.concatenate([model.free_ic if est_ic else np.zeros(0),
                            [model.delay] if model.delay_estimated else np.zeros(0)])
    names = tuple(f"x{i}" for i in range(n if est_ic else 0)) + (("delay",) if model.delay_estimated else ())

    def sim(p: FloatArray, uu: FloatArray) -> FloatArray:
        den = np.concatenate([[1.0], p[:n]])
        num = p[n : n + m + 1]
        ic = p[n + m + 1 : 2 * n + m + 1] if est_ic else None
        d = float(p[-1]) if model.delay_estimated else model.delay
        return simulate_model(num, den, uu, model.dt, delay=max(d, 0.0), free_ic=ic)

    return assess(sim, np.asarray(model.num), np.asarray(model.den), extra, names, u, y, model.dt,
                  model.poles, model.zeros, horizon)
