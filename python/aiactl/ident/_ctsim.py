"""Exact sampled-data simulation of continuous-time transfer functions.

Everything the estimators need is built from one primitive: the response,
sampled at ``t_k = k*h``, of the states of the controllable canonical
realisation of ``1/a(s)`` to an input that is piecewise constant (zero-order
hold, ZOH) or piecewise linear (first-order hold, FOH) between samples.

The state recursion ``x[k+1] = Phi x[k] + Gamma w[k]`` is *not* run through
an IIR filter in polynomial form (for high orders and fast sampling the
discrete denominator has nearly repeated roots close to ``z = 1`` and the
polynomial coefficients lose most of their significant digits).  Instead the
matrix powers ``Phi**k`` are formed by doubling and the forced response is
computed as an exact FIR convolution with the sampled impulse response
``Phi**(k-1) Gamma`` (FFT based).  This is accurate to rounding for any pole
configuration, including repeated poles, and costs O(N log N).

All functions here work in *scaled time* ``s' = s / omega``; callers choose
``omega`` so that the poles are of order one (see :func:`time_scale`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.fft import irfft, next_fast_len, rfft

FloatArray = NDArray[np.float64]

__all__ = [
    "Basis",
    "companion",
    "compute_basis",
    "delay_split",
    "foh_filter",
    "matrix_powers",
    "simulate_model",
    "power_sequence",
    "shift",
    "time_scale",
]


def time_scale(poles: ArrayLike, dt: float, n_samples: int) -> float:
    """Return a time-scaling frequency ``omega`` for a set of poles.

    The geometric mean of the pole magnitudes, clipped to the band that the
    data can resolve, ``[1/(10 T), 1/dt]`` with ``T = n_samples*dt``.
    """
    lo = 1.0 / (10.0 * n_samples * dt)
    hi = 1.0 / dt
    mags = np.abs(np.asarray(poles, dtype=complex))
    mags = mags[np.isfinite(mags) & (mags > 0)]
    if mags.size == 0:
        return float(np.sqrt(lo * hi))
    omega = float(np.exp(np.mean(np.log(mags))))
    return float(min(max(omega, lo), hi))


def companion(a: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Controllable canonical realisation of ``1/a(s)`` for monic ``a``.

    The states are ``z, z', ..., z^(n-1)`` where ``z = u/a(s)``, so the
    output ``s^j/a(s) u`` is state ``j`` for ``j < n``.
    """
    n = a.size - 1
    A = np.zeros((n, n))
    if n > 1:
        A[:-1, 1:] = np.eye(n - 1)
    A[-1, :] = -a[:0:-1]
    B = np.zeros(n)
    B[-1] = 1.0
    return A, B


def expm(M: FloatArray) -> FloatArray:
    """Matrix exponential by scaling and squaring of a degree-16 Taylor series.

    Matrix products only (no LAPACK solves): for the tiny matrices used here
    this is as accurate as :func:`scipy.linalg.expm` (relative error ~1e-15
    for the scaled matrix, |M/2^s|_1 <= 1/2) and avoids thread-pool
    stalls of the LAPACK path when the machine is busy.
    """
    n = M.shape[0]
    nrm = float(np.max(np.sum(np.abs(M), axis=0))) if n else 0.0
    if not np.isfinite(nrm):
        return np.full_like(M, np.nan)
    s = int(np.ceil(np.log2(nrm / 0.5))) if nrm > 0.5 else 0
    X = M / (2.0**s)
    E = np.eye(n)
    T = np.eye(n)
    for k in range(1, 17):
        T = (T @ X) / k
        E = E + T
    for _ in range(s):
        E = E @ E
    return E


def _zoh_pair(A: FloatArray, B: FloatArray, h: float) -> tuple[FloatArray, FloatArray]:
    """``(expm(A h), int_0^h expm(A s) ds B)`` via one augmented exponential."""
    n = A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = A
    M[:n, n] = B
    E = expm(M * h)
    return E[:n, :n], E[:n, n]


def matrix_powers(Phi: FloatArray, n_steps: int) -> FloatArray:
    """Return ``P`` with ``P[k] = Phi**k`` for ``k = 0 .. n_steps-1`` (doubling)."""
    n = Phi.shape[0]
    P = np.empty((n_steps, n, n))
    P[0] = np.eye(n)
    length = 1
    with np.errstate(over="ignore", invalid="ignore"):
        while length < n_steps:
            step = P[length - 1] @ Phi  # Phi**length
            m = min(length, n_steps - length)
            np.matmul(step, P[:m], out=P[length : length + m])
            length += m
    return P


def shift(w: FloatArray, m: int) -> FloatArray:
    """Delay a sequence by ``m >= 0`` samples, padding with zeros (rest)."""
    if m == 0:
        return w
    out = np.zeros_like(w)
    if m < w.size:
        out[m:] = w[: w.size - m]
    return out


def delay_split(delay: float, h: float) -> tuple[int, float]:
    """Split a delay into whole samples ``m`` and a fraction ``eps`` in [0, h)."""
    m = int(np.floor(delay / h + 1e-12))
    eps = delay - m * h
    if eps < 1e-12 * h:
        eps = 0.0
    if eps >= h * (1 - 1e-12):
        m, eps = m + 1, 0.0
    return m, eps


def power_sequence(Phi: FloatArray, V: FloatArray, n_steps: int) -> FloatArray:
    """Return ``S`` with ``S[k] = Phi**k @ V`` for ``k = 0 .. n_steps-1`` (doubling).

    ``S[L:2L] = Phi**L @ S[0:L]`` with ``Phi**L`` formed by repeated squaring: the same
    rounding behaviour as :func:`matrix_powers` at a fraction of its cost when ``V`` has
    fewer columns than ``Phi``.
    """
    n, r = V.shape
    S = np.empty((n_steps, n, r))
    S[0] = V
    length = 1
    PhiL = Phi
    with np.errstate(over="ignore", invalid="ignore"):
        while length < n_steps:
            m = min(length, n_steps - length)
            np.matmul(PhiL, S[:m], out=S[length : length + m])
            length += m
            if length < n_steps:
                PhiL = PhiL @ PhiL
    return S


def _forced_states(Phi: FloatArray, gammas: list[FloatArray], inputs: list[FloatArray]) -> FloatArray:
    """States ``x[k] = sum_i<k Phi^(k-1-i) sum_l Gamma_l w_l[i]`` with x[0] = 0."""
    N = inputs[0].size
    n = Phi.shape[0]
    X = np.zeros((N, n))
    used = [(g, w) for g, w in zip(gammas, inputs, strict=True) if np.any(g) and np.any(w)]
    if not used or N < 2:
        return X
    S = power_sequence(Phi, np.column_stack([g for g, _ in used]), N - 1)
    nfft = next_fast_len(2 * N - 1, real=True)
    spec = np.zeros((nfft // 2 + 1, n), dtype=complex)
    for col, (_, w) in enumerate(used):
        # imp[k] = S[k-1]: the one-sample shift is a phase factor on the input's spectrum
        spec += rfft(S[:, :, col], n=nfft, axis=0) * _input_spectrum(w.tobytes(), nfft)[:, None]
    return irfft(spec, n=nfft, axis=0)[:N]


@functools.lru_cache(maxsize=64)
def _input_spectrum(w_bytes: bytes, nfft: int) -> NDArray[np.complex128]:
    """``rfft`` of the input delayed by one sample (cached: an estimator filters the same input
    through many denominators)."""
    w = np.frombuffer(w_bytes, dtype=np.float64)
    W = rfft(w, n=nfft)
    return W * np.exp(-2j * np.pi * np.arange(W.size) / nfft)


@dataclass(frozen=True)
class Basis:
    """Sampled responses of ``s'^j/a(s')`` (forced) and free responses.

    Attributes
    ----------
    forced : ndarray, shape (N, n+1)
        Column ``j`` is the sampled response of ``s'^j / a(s')`` to the
        (delayed) ZOH input, zero initial state.
    free : ndarray, shape (N, n)
        Column ``i`` is the free solution of ``a(d/dt') y = 0`` whose
        ``i``-th scaled-time derivative is one at ``t = 0`` and the others
        zero.
    """

    forced: FloatArray
    free: FloatArray


def compute_basis(a: FloatArray, h: float, u: FloatArray, delay: float = 0.0, *, free: bool = False) -> Basis:
    """Exact ZOH responses of ``s'^j/a(s')``, ``j = 0..n``, to ``u``.

    Parameters
    ----------
    a : ndarray
        Monic denominator in scaled time, descending powers, degree ``n``.
    h : float
        Scaled sample time ``omega*dt``.
    u : ndarray
        Input samples, held constant over each sample interval.  The input
        before ``t = 0`` is zero.
    delay : float
        Input delay in scaled time (any value >= 0, fractional allowed).
    free : bool
        Also compute the free-response columns.
    """
    n = a.size - 1
    N = u.size
    A, B = companion(a)
    m, eps = delay_split(delay, h)
    Phi, g_full = _zoh_pair(A, B, h)
    if eps == 0.0:
        gammas = [g_full]
        ins = [shift(u, m)]
        direct = ins[0]
    else:
        Phi1, g1 = _zoh_pair(A, B, h - eps)
        _, g_eps = _zoh_pair(A, B, eps)
        gammas = [g1, Phi1 @ g_eps]
        ins = [shift(u, m), shift(u, m + 1)]
        direct = ins[1]
    with np.errstate(over="ignore", invalid="ignore"):
        X = _forced_states(Phi, gammas, ins)
        forced = np.empty((N, n + 1))
        forced[:, :n] = X
        forced[:, n] = X @ A[-1, :] + direct
    if free:  # row 0 of Phi**k: the output y = x_0 of the free motion from each unit state
        free_cols = power_sequence(Phi.T, np.eye(n, 1), N)[:, :, 0]
    else:
        free_cols = np.zeros((N, 0))
    return Basis(forced=forced, free=free_cols)


def foh_filter(a: FloatArray, h: float, v: FloatArray) -> FloatArray:
    """Responses of ``s'^j/a(s')``, ``j = 0..n``, to a signal interpolated linearly.

    Used to prefilter *sampled output* data in SRIVC, where the signal is
    smooth rather than piecewise constant.
    """
    n = a.size - 1
    N = v.size
    A, B = companion(a)
    M = np.zeros((n + 2, n + 2))
    M[:n, :n] = A
    M[:n, n] = B
    M[n, n + 1] = 1.0
    E = expm(M * h)
    Phi = E[:n, :n]
    g0 = E[:n, n]
    g1 = E[:n, n + 1]
    v_next = np.empty_like(v)
    v_next[:-1] = v[1:]
    v_next[-1] = v[-1]
    with np.errstate(over="ignore", invalid="ignore"):
        X = _forced_states(Phi, [g0 - g1 / h, g1 / h], [v, v_next])
        out = np.empty((N, n + 1))
        out[:, :n] = X
        out[:, n] = X @ A[-1, :] + v
    return out


def simulate_model(
    num: ArrayLike,
    den: ArrayLike,
    u: ArrayLike,
    dt: float,
    *,
    delay: float = 0.0,
    free_ic: ArrayLike | None = None,
) -> FloatArray:
    """Exact ZOH simulation of ``num/den`` with delay and free response.

    Parameters
    ----------
    num, den : array_like
        Descending coefficients, ``len(num) <= len(den)``, ``den[0] != 0``.
    u : array_like
        Input samples (held between samples; zero before the first).
    dt : float
        Sample time (s).
    delay : float
        Input delay (s), any value >= 0.
    free_ic : array_like, optional
        ``y(0), y'(0), ..., y^(n-1)(0)`` of the added free response.

    Returns
    -------
    ndarray
        Output samples at ``t_k = k*dt``, one per input sample.

    Raises
    ------
    ValueError
        If the transfer function is improper, of order 0 or has ``den[0] == 0``, the
        delay is negative, or ``free_ic`` does not hold ``len(den) - 1`` values.

    Examples
    --------
    The step response of ``1/(s + 1)`` delayed by 0.25 s (half a sample), and the free
    response of the same plant from ``y(0) = 1``:

    >>> import numpy as np
    >>> from aiactl.ident import simulate_model
    >>> np.round(simulate_model([1.0], [1.0, 1.0], np.ones(4), 0.5, delay=0.25), 4).tolist()
    [0.0, 0.2212, 0.5276, 0.7135]
    >>> np.round(simulate_model([1.0], [1.0, 1.0], np.zeros(3), 0.5, free_ic=[1.0]), 4).tolist()
    [1.0, 0.6065, 0.3679]
    """
    den_a = np.asarray(den, dtype=float).reshape(-1)
    num_a = np.asarray(num, dtype=float).reshape(-1)
    u_a = np.asarray(u, dtype=float).reshape(-1)
    if den_a.size < 2 or den_a[0] == 0 or num_a.size > den_a.size:
        raise ValueError(f"need a proper transfer function of order >= 1, got num {num_a}, den {den_a}")
    if delay < 0:
        raise ValueError(f"delay must be >= 0, got {delay!r}")
    n = den_a.size - 1
    num_a = num_a / den_a[0]
    den_a = den_a / den_a[0]
    omega = time_scale(np.roots(den_a), dt, u_a.size)
    powers = omega ** np.arange(n + 1)
    a_s = den_a / powers
    num_pad = np.concatenate([np.zeros(n + 1 - num_a.size), num_a])
    b_s = num_pad[::-1] / omega ** (n - np.arange(n + 1))  # ascending power j
    basis = compute_basis(a_s, omega * dt, u_a, delay * omega, free=free_ic is not None)
    y = basis.forced @ b_s
    if free_ic is not None:
        c = np.asarray(free_ic, dtype=float).reshape(-1)
        if c.size != n:
            raise ValueError(f"free_ic needs {n} values (y and its first {n - 1} derivatives), got {c.size}")
        y = y + basis.free @ (c / powers[:n])
    return y
