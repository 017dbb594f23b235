"""Identifiability and excitation diagnostics of a fitted transfer function.

* persistence of excitation (PE) of the input against what the model structure needs;
* parameter standard deviations from the Jacobian of the simulated output at the optimum
  (``cov = sigma^2 (J^T J)^-1``, ``sigma^2 = SSE/(N - d)``), propagated to the poles, zeros
  and DC gain (first-order, "delta method");
* a pointwise confidence band on the step and frequency responses;
* warnings when the data do not determine the requested poles, or a pole and a zero cannot
  be told apart, and a suggestion for a better experiment.

The covariance is the asymptotic one of an output-error fit with white output noise: it
describes how much the estimate would move from one noise realisation to the next.  It says
nothing about model-structure error.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._ctsim import simulate_model

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

__all__ = ["Identifiability", "ResponseBand", "experiment_suggestion", "pe_order"]

#: Two-sided 99 % point of the standard normal distribution (bands are +-Z99 sigma).
Z99 = 2.5758293035489004

#: A pole counts as determined when its 99 % half-width is at most this fraction of |p|.
POLE_REL_LIMIT = 0.5

#: The step response counts as determined when its 99 % band over the response horizon
#: (twice the estimation record) is at most this fraction of its peak.
RESPONSE_REL_LIMIT = 0.02

#: The response horizon, in estimation records: the model is used (simulated, tuned on) over
#: longer runs than the record, so "determined" is asked of twice the record.
RESPONSE_HORIZON = 2


def pe_order(u: ArrayLike, n_max: int, rtol: float = 1e-9) -> int:
    """Order of persistence of excitation of ``u`` (Ljung, *System Identification*, 13.2).

    The largest ``n <= n_max`` for which ``R_n = (1/N) sum phi(t) phi(t)^T`` with
    ``phi(t) = [u(t-1) .. u(t-n)]`` (stationary part, no zero padding, mean not removed) is
    non-singular: eigenvalues above ``rtol`` times the largest.  A constant (a step from
    t = 0) is of order 1, a sum of k sinusoids of order 2k, white noise or a PRBS of period
    P of order >= min(P, n_max).

    Parameters
    ----------
    u : array_like
        Input samples; flattened.
    n_max : int
        Largest order tested; capped at ``len(u) // 2``.
    rtol : float
        Relative eigenvalue threshold below which ``R_n`` counts as singular.

    Returns
    -------
    int
        The order, between 0 (an input identically zero) and ``n_max``.  The test stops
        at the first singular ``R_n``.

    Notes
    -----
    The test is meant for stationary inputs: a step that starts inside the record is
    not stationary and comes out of a high order (its switching instant is seen at
    every lag), so read the result of a non-stationary input with care.

    Examples
    --------
    >>> import numpy as np
    >>> from aiactl.ident import pe_order, prbs_signal
    >>> k = np.arange(400)
    >>> pe_order(np.ones(400), 6), pe_order(np.sin(0.3 * k), 6), pe_order(np.sin(0.3 * k) + np.sin(1.1 * k), 6)
    (1, 2, 4)
    >>> pe_order(prbs_signal(400, 0.01, order=3), 10)   # period 7
    7
    """
    x = np.asarray(u, dtype=float).reshape(-1)
    n_max = int(min(n_max, max(x.size // 2, 1)))
    if n_max < 1 or not np.any(x):
        return 0
    N = x.size
    Phi = np.column_stack([x[n_max - i : N - i] for i in range(1, n_max + 1)])
    best = 0
    for n in range(1, n_max + 1):
        ev = np.linalg.eigvalsh(Phi[:, :n].T @ Phi[:, :n] / Phi.shape[0])
        if ev[0] > rtol * ev[-1]:
            best = n
        else:
            break
    return best


def _root_gradients(coeffs: FloatArray, roots: ComplexArray) -> ComplexArray:
    """``d root_k / d coeff_i`` for a polynomial in descending powers (simple roots).

    ``sum_i c_i r^(deg-i) = 0``  ->  ``dr/dc_i = -r^(deg-i) / p'(r)``; infinite for a
    repeated root (the first-order propagation breaks down there).
    """
    deg = coeffs.size - 1
    dp = np.polyder(coeffs) if deg >= 1 else np.zeros(1)
    G = np.empty((roots.size, coeffs.size), dtype=complex)
    for k, r in enumerate(roots):
        d = np.polyval(dp, r)
        powers = r ** np.arange(deg, -1, -1)
        G[k] = -powers / d if d != 0 else np.full(coeffs.size, np.inf + 0j)
    return G


def _prop_std(G: ComplexArray, cov: FloatArray) -> FloatArray:
    """``sqrt(g C g^H)`` for each row ``g`` (standard deviation of a complex quantity)."""
    out = np.empty(G.shape[0])
    for k, g in enumerate(G):
        if not np.all(np.isfinite(g)):
            out[k] = math.inf
            continue
        v = float(np.real(g @ cov @ np.conj(g)))
        out[k] = math.sqrt(max(v, 0.0))
    return out


def fd_jacobian(f: Callable[[FloatArray], FloatArray], p: FloatArray, rel: float = 1e-6) -> FloatArray:
    """Central-difference Jacobian of ``f`` at ``p`` with relative steps."""
    scale = max(float(np.max(np.abs(p))), 1e-300)
    cols = []
    for i in range(p.size):
        h = rel * max(abs(float(p[i])), 1e-6 * scale)
        e = np.zeros_like(p)
        e[i] = h
        cols.append((f(p + e) - f(p - e)) / (2.0 * h))
    return np.column_stack(cols)


@dataclass(frozen=True, eq=False)
class ResponseBand:
    """A response with its pointwise 99 % band (``value +- Z99 * std``).

    Attributes
    ----------
    t, step, step_std : ndarray
        Unit-step response of the model and its standard deviation.
    w, mag_db, mag_db_std, phase_deg, phase_deg_std : ndarray
        Frequency response (rad/s, dB, degrees) and standard deviations.
    z : float
        Band half-width in standard deviations (2.576, 99 %).

    Notes
    -----
    Built by :meth:`TFModel.response_band`.  The standard deviations propagate the
    parameter covariance of :class:`Identifiability` to first order (finite-difference
    Jacobian of the step response, analytic derivatives of ``G(jw)``).  The frequencies
    are 120 points log-spaced from a thirtieth of the slowest pole magnitude to the
    Nyquist frequency ``pi/dt``.  The step is in the units of the fitted output per unit
    of input.

    Examples
    --------
    The band of a first-order fit holds the true plant's DC gain:

    >>> from aiactl import ident
    >>> u = ident.prbs_signal(200, 0.05, order=5, clock_period=2)
    >>> data = ident.make_data(lambda v: ident.simulate_tf([2], [1, 1], v, 0.05), u, 0.05, noise_std=0.01, seed=1)
    >>> model = ident.fit_tf(data, 1, 0, n_spread=0)
    >>> band = model.response_band(n_samples=100)
    >>> band.t.size, band.w.size, round(band.z, 3), round(float(band.w[-1]), 2)  # w ends at pi/dt
    (100, 120, 2.576, 62.83)
    >>> lo = band.step - band.z * band.step_std
    >>> hi = band.step + band.z * band.step_std
    >>> bool(lo[-1] < 2.0 < hi[-1]), round(float(band.mag_db[0]), 1)   # true DC gain 2 = 6.0 dB
    (True, 6.0)
    """

    t: FloatArray
    step: FloatArray
    step_std: FloatArray
    w: FloatArray
    mag_db: FloatArray
    mag_db_std: FloatArray
    phase_deg: FloatArray
    phase_deg_std: FloatArray
    z: float = Z99

    def to_dict(self, max_points: int = 200) -> dict[str, object]:
        """JSON-ready form, the step response thinned to at most ``max_points`` samples.

        Parameters
        ----------
        max_points : int
            Largest number of step-response samples kept (every ``k``-th sample,
            ``k = ceil(len(t) / max_points)``); the frequency response is not thinned.

        Returns
        -------
        dict
            ``{"z", "level", "step": {"t", "y", "std"}, "frequency": {"w", "mag_db",
            "mag_db_std", "phase_deg", "phase_deg_std"}}`` with lists of floats
            (None for a non-finite value).

        Examples
        --------
        >>> import numpy as np
        >>> from aiactl.ident import ResponseBand
        >>> t = np.arange(10) * 0.1
        >>> w = np.array([1.0, 10.0])
        >>> band = ResponseBand(t, 1 - np.exp(-t), np.full(10, 0.01), w, np.zeros(2),
        ...                     np.zeros(2), np.zeros(2), np.array([0.0, np.inf]))
        >>> d = band.to_dict(max_points=4)
        >>> d["level"], d["step"]["t"], d["frequency"]["phase_deg_std"]
        (0.99, [0.0, 0.30000000000000004, 0.6000000000000001, 0.9], [0.0, None])
        """
        k = max(1, -(-self.t.size // max_points))

        def lst(a: FloatArray) -> list[float | None]:
            return [float(v) if math.isfinite(v) else None for v in a]

        return {"z": self.z, "level": 0.99,
                "step": {"t": lst(self.t[::k]), "y": lst(self.step[::k]), "std": lst(self.step_std[::k])},
                "frequency": {"w": lst(self.w), "mag_db": lst(self.mag_db), "mag_db_std": lst(self.mag_db_std),
                              "phase_deg": lst(self.phase_deg), "phase_deg_std": lst(self.phase_deg_std)}}


@dataclass(frozen=True, eq=False)
class Identifiability:
    """What the data determine about a fitted model (see the module notes).

    Attributes
    ----------
    pe_order : int
        Order of persistence of excitation of the estimation input (:func:`pe_order`,
        tested up to ``pe_required``).
    pe_required : int
        Order a stationary input needs for the model structure: its number of
        transfer-function parameters, ``n_poles + n_zeros + 1``.
    sigma : float
        Residual standard deviation ``sqrt(SSE/(N - d))``.
    param_names : tuple of str
        ``a1..an`` (denominator ``s^(n-1)..s^0`` coefficients), ``b0..bm`` (numerator,
        descending), then ``x0..`` (initial state) and ``delay`` when estimated.
    params, param_std : ndarray
        Values and standard deviations.
    cov : ndarray
        Covariance of ``params`` (``inf`` entries when the Jacobian is rank deficient).
    rank : int
        Numerical rank of the (column-scaled) Jacobian, out of ``len(params)``.
    condition : float
        Its condition number.
    pole_std, zero_std : ndarray
        Standard deviations of ``model.poles`` and ``model.zeros`` (same order).
    dc_gain_std : float
    determined : bool
        Full rank, every pole's 99 % half-width at most half its magnitude
        (``POLE_REL_LIMIT``), and the step response determined over the horizon
        (``response_determined``).
    warnings : tuple of str
    suggestion : str
        The experiment that would determine the model better ("" when it is determined).
    cancel_candidates : tuple of (int, int)
        ``(pole index, zero index)`` pairs whose difference is within its 99 % uncertainty;
        :func:`fit_tf` tests each by refitting without the pair (likelihood ratio) and warns
        when the data do not need it.
    response_horizon : float
        The horizon (s) over which the step response is assessed: ``RESPONSE_HORIZON``
        (2) times the estimation record.
    response_halfwidth : float
        The largest 99 % half-width of the unit-step response over that horizon, as a
        fraction of the response's peak magnitude (first-order, from ``cov``).
    response_determined : bool
        ``response_halfwidth <= RESPONSE_REL_LIMIT`` (2 %).  A step on a slow plant (a
        near-integrator, a slow dipole) can determine the poles well enough and still leave
        the response beyond the record an extrapolation: this says whether it does.
    reduced : TFModel or None
        When a near pole-zero cancellation is not needed by the data (likelihood-ratio test
        of :func:`fit_tf`), the lower-order model fitted without the pair: the model the data
        support (``TFModel.recommended``).  None otherwise.
    bounded : TFModel or None
        When the pair is needed but is slower than the record resolves (both magnitudes below
        ``1/T_est``) and a fit of the same order with every pole at least that fast
        (``stability_margin = 1/T_est``) is as good (same likelihood-ratio test): the fit
        with the fastest such bound the data accept (the discrepancy principle, bisected to
        10 %), whose response settles instead of extrapolating a pole the record cannot
        place (``TFModel.recommended`` when ``reduced`` is None).  None otherwise.
    response_spread : float
        The largest difference, over the response horizon and as a fraction of the peak,
        between this model's unit-step response and that of any other fit found on the same
        data (refined starts of the search, ``reduced``, ``bounded``) whose estimation cost
        is inside the 99 % likelihood region of the response (``N ln(V_i/V) <= 6.63``, the
        chi-square(1) 99 % point).  0 when there is none.  Unlike ``response_halfwidth`` it
        is not a linearisation: two fits the data cannot tell apart that extrapolate
        differently show the response is not determined, whatever the local band says.
        ``response_determined`` requires it to be at most ``RESPONSE_REL_LIMIT`` too.

    Notes
    -----
    Built by :func:`fit_tf` (``diagnose=True``) and attached as ``model.identifiability``.
    Standard deviations are in the units of the quantity (poles and zeros in rad/s,
    ``sigma`` in the unit of the output); the 99 % half-width is ``2.576`` times them.

    Examples
    --------
    >>> from aiactl import ident
    >>> u = ident.prbs_signal(200, 0.05, order=5, clock_period=2)
    >>> data = ident.make_data(lambda v: ident.simulate_tf([2], [1, 1], v, 0.05), u, 0.05, noise_std=0.01, seed=1)
    >>> idf = ident.fit_tf(data, 1, 0, n_spread=0).identifiability
    >>> idf.param_names, idf.params.round(2).tolist(), idf.rank, idf.determined
    (('a1', 'b0'), [1.0, 2.0], 2, True)
    >>> idf.pe_order, idf.pe_required, round(idf.sigma, 2)     # sigma: about the noise, 0.01
    (2, 2, 0.01)
    >>> bool(idf.pole_std[0] < 0.02), idf.warnings, idf.suggestion
    (True, (), '')
    """

    pe_order: int
    pe_required: int
    sigma: float
    param_names: tuple[str, ...]
    params: FloatArray
    param_std: FloatArray
    cov: FloatArray
    rank: int
    condition: float
    pole_std: FloatArray
    zero_std: FloatArray
    dc_gain_std: float
    determined: bool
    warnings: tuple[str, ...]
    suggestion: str
    cancel_candidates: tuple[tuple[int, int], ...] = ()
    response_horizon: float = math.nan
    response_halfwidth: float = math.nan
    response_determined: bool = False
    reduced: Any = None
    bounded: Any = None
    response_spread: float = 0.0

    def to_dict(self) -> dict[str, object]:
        """JSON-ready form (the response band is :meth:`TFModel.response_band`)."""
        def f(v: float) -> float | None:
            return float(v) if math.isfinite(v) else None
        return {"pe_order": self.pe_order, "pe_required": self.pe_required, "sigma": f(self.sigma),
                "rank": self.rank, "n_params": len(self.params), "condition": f(self.condition),
                "params": {n: {"value": f(v), "std": f(s)}
                           for n, v, s in zip(self.param_names, self.params, self.param_std, strict=True)},
                "pole_std": [f(v) for v in self.pole_std], "zero_std": [f(v) for v in self.zero_std],
                "dc_gain_std": f(self.dc_gain_std), "determined": self.determined,
                "response": {"horizon_s": f(self.response_horizon), "halfwidth_rel": f(self.response_halfwidth),
                             "spread_rel": f(self.response_spread), "determined": self.response_determined},
                "reduced": _model_dict(self.reduced), "bounded": _model_dict(self.bounded),
                "warnings": list(self.warnings), "suggestion": self.suggestion}


def _model_dict(m: Any) -> dict[str, object] | None:
    if m is None:
        return None
    return {"n_poles": m.n_poles, "n_zeros": m.n_zeros, "num": [float(v) for v in m.num],
            "den": [float(v) for v in m.den]}


#: Likelihood-ratio radius of the 99 % region of one function of the parameters (the step
#: response at one instant): the chi-square(1) 99 % point.
LR_REGION = 6.634896601021214


def with_alternatives(ident: Identifiability, num: FloatArray, den: FloatArray, dt: float,
                      alternatives: list[tuple[FloatArray, FloatArray]], poles: ComplexArray,
                      n_est: int) -> Identifiability:
    """``ident`` with ``response_spread`` over ``alternatives`` (``(num, den)`` of other fits
    inside the likelihood region) and the verdicts and warnings it implies."""
    if not alternatives:
        return ident
    n_h = int(round(ident.response_horizon / dt)) if math.isfinite(ident.response_horizon) else 0
    if n_h < 1:
        return ident
    u = np.ones(n_h)
    with np.errstate(over="ignore", invalid="ignore"):
        y = simulate_model(num, den, u, dt)
        peak = float(np.max(np.abs(y)))
        spread = 0.0
        for nm, dn in alternatives:
            ya = simulate_model(nm, dn, u, dt)
            d = float(np.max(np.abs(ya - y))) / peak if peak > 0 else math.inf
            spread = max(spread, d if math.isfinite(d) else math.inf)
    if spread <= RESPONSE_REL_LIMIT:
        return replace(ident, response_spread=spread)
    warns = list(ident.warnings)
    if ident.response_determined:
        warns.append(f"the data do not determine the response beyond the record: another fit as good on the "
                     f"estimation data (likelihood ratio <= {LR_REGION:.3g}, chi-square(1) 99 %) differs from this "
                     f"one by {100 * spread:.3g} % of the peak over {ident.response_horizon:g} s (more than "
                     f"{100 * RESPONSE_REL_LIMIT:g} %); the first-order band (+-{100 * ident.response_halfwidth:.3g} %) "
                     "is too optimistic here; a longer record or a richer input would determine it")
    suggestion = ident.suggestion or experiment_suggestion(poles, dt, n_est, 0.0)
    return replace(ident, response_spread=spread, response_determined=False, determined=False,
                   warnings=tuple(warns), suggestion=suggestion)


def experiment_suggestion(poles: ArrayLike, dt: float, n_samples: int, worst_rel: float) -> str:
    """A PRBS experiment (bit time, register order, length, amplitude) for the given poles.

    Bits of about twice the fastest resolved time constant, a period of at least five of the
    slowest time constants, a record of two periods (so the 60 % estimation part holds one);
    parameter standard deviations scale like ``noise / (amplitude * sqrt(samples))``.

    Parameters
    ----------
    poles : array_like
        Poles of the fitted model (rad/s); only their magnitudes are used, clipped to
        the band the record resolves, ``[3/T, pi/(10 dt)]`` with ``T = n_samples*dt``
        (the fastest one from ``1/(10 T)``).
    dt : float
        Sample time (s) of the experiment; the suggested bit time is a whole number of
        samples.
    n_samples : int
        Length of the current record (samples).
    worst_rel : float
        99 % half-width of the worst pole relative to its magnitude (0.5:
        +-50 %).  Above 0.1 the text says how much more amplitude or data would reach
        +-10 %; above 10 it says the input must be richer instead.

    Returns
    -------
    str
        One sentence, to follow "try" (``fit_tf`` adds it to the model's warnings).

    Examples
    --------
    >>> from aiactl.ident import experiment_suggestion
    >>> text = experiment_suggestion([-1.0, -10.0], 0.01, 2000, 0.5)
    >>> print(text[:83])
    a PRBS with bits of 0.2 s (clock_period=20 samples, about twice the fastest time co
    >>> print(text[text.index("register"):text.index(", around")])
    register order 5 (period 6.2 s, five times the slowest time constant 1 s), at least 1240 samples (12.4 s, two periods)
    >>> print(text[text.index("so reaching"):])
    so reaching +-10 % with the same input needs 5x the amplitude or 25x the samples
    """
    p = np.abs(np.asarray(poles, dtype=complex))
    T = n_samples * dt
    hi = math.pi / (10.0 * dt)
    lo = 1.0 / (10.0 * T)
    p = p[np.isfinite(p)]
    fast = float(min(max(p.max(), lo), hi)) if p.size else hi
    # a slow pole the data do not determine (an integrator, say) is taken at a third of the
    # record: the suggestion then at least covers the dynamics this record has seen
    slow = float(min(max(p.min(), 3.0 / T), hi)) if p.size else 3.0 / T
    clock = max(1, round(2.0 / fast / dt))
    bit = clock * dt
    order = 3
    while (2**order - 1) * bit < 5.0 / slow and order < 20:
        order += 1
    period = (2**order - 1) * bit
    samples = int(math.ceil(2.0 * period / dt))
    text = (f"a PRBS with bits of {bit:g} s (clock_period={clock} samples, about twice the fastest time "
            f"constant {1 / fast:.3g} s), register order {order} (period {period:.4g} s, five times the "
            f"slowest time constant {1 / slow:.3g} s), at least {samples} samples ({samples * dt:.4g} s, two "
            "periods), around the operating point and as large as the actuator allows in its linear range")
    if worst_rel > 10.0:
        text += ("; the worst pole is not determined at all by this record (its 99 % interval is many times "
                 "its magnitude): a richer input matters more than amplitude or length")
    elif math.isfinite(worst_rel) and worst_rel > 0.1:
        k = worst_rel / 0.1
        text += (f"; standard deviations scale like noise/(amplitude*sqrt(samples)): the worst pole is "
                 f"+-{100 * worst_rel:.0f} % (99 %) now, so reaching +-10 % with the same input needs "
                 f"{k:.2g}x the amplitude or {k * k:.2g}x the samples")
    return text


def assess(
    simulate: Callable[[FloatArray, FloatArray], FloatArray],
    num: FloatArray, den: FloatArray, extra: FloatArray, extra_names: tuple[str, ...],
    u_est: FloatArray, y_est: FloatArray, dt: float, poles: ComplexArray, zeros: ComplexArray,
    horizon: int | None = None,
) -> Identifiability:
    """Diagnostics of a fitted ``num/den`` (see :class:`Identifiability`).

    ``simulate(params, u)`` returns the model output for the parameter vector
    ``[den[1:], num, extra]`` on input ``u`` (``extra``: initial state, delay).
    ``horizon`` (samples) is where the step response is assessed, default
    ``RESPONSE_HORIZON`` times the estimation samples (:func:`fit_tf` passes twice the
    whole record).
    """
    n, m = den.size - 1, num.size - 1
    names = tuple(f"a{i}" for i in range(1, n + 1)) + tuple(f"b{j}" for j in range(m + 1)) + extra_names
    p0 = np.concatenate([den[1:], num, extra]).astype(float)
    N = y_est.size
    d = p0.size
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        J = fd_jacobian(lambda p: simulate(p, u_est), p0)
        r = y_est - simulate(p0, u_est)
    sse = float(r @ r)
    sigma = math.sqrt(sse / max(N - d, 1))
    sc = np.linalg.norm(J, axis=0)
    sc[~(sc > 0)] = 1.0
    finite = bool(np.all(np.isfinite(J)))
    if finite:
        _, sv, Vt = np.linalg.svd(J / sc, full_matrices=False)
    else:
        sv, Vt = np.zeros(d), np.eye(d)
    tol = 1e-10 * (sv[0] if sv.size and sv[0] > 0 else 1.0)
    rank = int(np.sum(sv > tol))
    condition = float(sv[0] / sv[-1]) if sv.size and sv[-1] > 0 else math.inf
    if rank == d:
        cov = (Vt.T / sv**2) @ Vt * sigma**2 / np.outer(sc, sc)
    else:
        cov = np.full((d, d), math.inf)
    std = np.sqrt(np.maximum(np.diag(cov), 0.0))
    Ca = cov[:n, :n]
    Cb = cov[n : n + m + 1, n : n + m + 1]
    pole_std = _prop_std(_root_gradients(den, poles)[:, 1:], Ca) if rank == d else np.full(poles.size, math.inf)
    zero_std = (_prop_std(_root_gradients(num, zeros), Cb) if rank == d and zeros.size
                else np.full(zeros.size, math.inf if rank < d else 0.0))
    dc_std = math.inf
    if rank == d and den[-1] != 0:
        with np.errstate(all="ignore"):
            g = np.zeros(d)
            g[n - 1] = -num[-1] / den[-1] ** 2
            g[n + m] = 1.0 / den[-1]
            v = float(g @ cov @ g)
        if math.isfinite(v):
            dc_std = math.sqrt(max(v, 0.0))

    pe_req = n + m + 1
    pe = pe_order(u_est, pe_req)
    warns: list[str] = []
    rel = np.array([Z99 * s / abs(p) if abs(p) > 0 else math.inf for p, s in zip(poles, pole_std, strict=True)])
    worst = float(np.max(rel)) if rel.size else 0.0
    bad = [k for k in range(poles.size) if not rel[k] <= POLE_REL_LIMIT]
    horizon = RESPONSE_HORIZON * N if horizon is None else int(horizon)
    if rank == d:
        band = response_band(num, den, cov[: n + m + 1, : n + m + 1], dt, horizon, w=np.ones(1))
        peak = float(np.max(np.abs(band.step)))
        resp_hw = Z99 * float(np.max(band.step_std)) / peak if peak > 0 else math.inf
    else:
        resp_hw = math.inf
    resp_ok = bool(resp_hw <= RESPONSE_REL_LIMIT)
    determined = rank == d and not bad and resp_ok
    pe_note = (f"; the input is persistently exciting of order {pe} only (a stationary input needs "
               f"order {pe_req} for {n} poles and {m} zeros{', a step is of order 1' if pe <= 1 else ''})"
               if pe < pe_req else "")
    if rank < d:
        warns.append(f"the data do not determine the {d} parameters: the Jacobian of the simulated output has "
                     f"rank {rank} (condition {condition:.3g}){pe_note}; a lower order or a richer input is "
                     "needed")
    elif bad:
        lst = ", ".join(f"{_fmt(poles[k])} +- {Z99 * pole_std[k]:.3g}" for k in bad)
        warns.append(f"the data cannot separate the {n} requested poles: 99 % intervals {lst} are wider than "
                     f"half the pole magnitude{pe_note}; the response on this record may still be right, but "
                     "the poles (and the model outside the record) are not")
    if rank == d and not bad and not resp_ok:
        warns.append(f"the data determine the poles but not the response beyond the record: over "
                     f"{horizon * dt:g} s (twice the estimation record) the 99 % band of the step response is "
                     f"+-{100 * resp_hw:.3g} % of its peak (more than {100 * RESPONSE_REL_LIMIT:g} %); the slowest "
                     f"pole ({_fmt(poles[int(np.argmin(np.abs(poles)))])}) is extrapolated; a longer record or a "
                     "richer input at low frequency would determine it")
    cancel: list[tuple[int, int]] = []
    slow = 1.0 / (N * dt)  # slower than this, the record cannot tell a pole (or zero) from DC
    if rank == d:
        for i, p in enumerate(poles):
            for j, z in enumerate(zeros):
                both_slow = abs(p) < slow and abs(z) < slow
                close = (i not in bad and abs(p - z) <= Z99 * math.hypot(pole_std[i], zero_std[j])
                         and abs(p - z) < 0.5 * max(abs(p), abs(z)))
                if (close or both_slow) and p.imag >= 0:
                    cancel.append((i, j))
    suggestion = experiment_suggestion(poles, dt, N, worst) if warns else ""
    return Identifiability(pe, pe_req, sigma, names, p0, std, cov, rank, condition, pole_std, zero_std,
                           dc_std, determined, tuple(warns), suggestion, tuple(cancel), horizon * dt, resp_hw,
                           resp_ok)


def response_band(num: FloatArray, den: FloatArray, cov: FloatArray, dt: float, n_samples: int,
                  w: FloatArray | None = None) -> ResponseBand:
    """Step and frequency responses of ``num/den`` with first-order standard deviations.

    ``cov`` is the covariance of ``[den[1:], num]``.
    """
    n, m = den.size - 1, num.size - 1
    p0 = np.concatenate([den[1:], num])
    u = np.ones(n_samples)

    def step(p: FloatArray) -> FloatArray:
        return simulate_model(p[n:], np.concatenate([[1.0], p[:n]]), u, dt)

    with np.errstate(over="ignore", invalid="ignore"):
        y = step(p0)
        J = fd_jacobian(step, p0)
    s_std = np.sqrt(np.maximum(np.einsum("ij,jk,ik->i", J, cov, J), 0.0))
    if w is None:
        pm = np.abs(np.roots(den))
        pm = pm[pm > 0]
        lo = max(float(pm.min()) / 30.0 if pm.size else 1e-3, 1e-3 / (n_samples * dt))
        w = np.geomspace(lo, math.pi / dt, 120)
    jw = 1j * w
    A = np.polyval(den, jw)
    B = np.polyval(num, jw)
    G = B / A
    dG = np.empty((w.size, n + m + 1), dtype=complex)
    for i in range(1, n + 1):
        dG[:, i - 1] = -G * jw ** (n - i) / A
    for j in range(m + 1):
        dG[:, n + j] = jw ** (m - j) / A
    rel = dG / G[:, None]  # d ln G = d ln|G| + j d arg G
    var_ln_mag = np.einsum("ij,jk,ik->i", rel.real, cov, rel.real)
    var_arg = np.einsum("ij,jk,ik->i", rel.imag, cov, rel.imag)
    mag_db = 20.0 * np.log10(np.abs(G))
    phase = np.degrees(np.unwrap(np.angle(G)))
    return ResponseBand(np.arange(n_samples) * dt, y, s_std, w, mag_db,  # type: ignore[arg-type]
                        20.0 / math.log(10.0) * np.sqrt(np.maximum(var_ln_mag, 0.0)),
                        phase, np.degrees(np.sqrt(np.maximum(var_arg, 0.0))))


def _fmt(z: complex) -> str:
    z = complex(z)
    return f"{z.real:.4g}" if abs(z.imag) < 1e-12 else f"{z.real:.4g}{z.imag:+.4g}j"
