"""Model structures and estimators: continuous-time OE (SRIVC start), ARX, OE."""

from __future__ import annotations

import json
import math
import warnings
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import logm
from scipy.optimize import least_squares, minimize_scalar
from scipy.signal import BadCoefficients, lfilter, ss2tf, tf2ss

from ._ctsim import compute_basis, foh_filter, time_scale
from ._data import DataError, IOData, default_n_est

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

__all__ = [
    "DiscreteModel",
    "TFModel",
    "d2c",
    "fit_arx",
    "fit_oe",
    "fit_percent",
    "fit_tf",
    "simulate_model",
]

# ---------------------------------------------------------------------------
# small helpers
# ---------------------------------------------------------------------------


def fit_percent(y: ArrayLike, yhat: ArrayLike) -> float:
    """Normalised-RMSE fit in percent, as MATLAB ``compare`` reports it.

    ``fit = 100 * (1 - ||y - yhat|| / ||y - mean(y)||)`` (2-norms).  100 is
    a perfect match, 0 is no better than the mean of ``y``, and the value can
    be negative.

    Raises
    ------
    ValueError
        If the shapes differ, the arrays are empty or non-finite, or ``y`` is
        constant (the fit is then undefined).
    """
    y_a = np.asarray(y, dtype=float).reshape(-1)
    h_a = np.asarray(yhat, dtype=float).reshape(-1)
    if y_a.shape != h_a.shape or y_a.size == 0:
        raise ValueError(f"y and yhat must be non-empty and equally long, got {y_a.size} and {h_a.size}")
    if not (np.all(np.isfinite(y_a)) and np.all(np.isfinite(h_a))):
        raise ValueError("y and yhat must be finite to compute a fit percentage")
    den = float(np.linalg.norm(y_a - y_a.mean()))
    if den == 0.0:
        raise ValueError("y is constant, so the fit percentage (normalised by its spread) is undefined")
    return 100.0 * (1.0 - float(np.linalg.norm(y_a - h_a)) / den)


def _group_roots(roots: ArrayLike) -> FloatArray:
    """Real factor coefficients of a monic polynomial with the given roots.

    Returns ``[alpha_1, beta_1, ..., alpha_q, beta_q, (gamma)]`` for the
    factorisation ``prod (x^2 + alpha_i x + beta_i) * (x + gamma)`` (the
    linear factor only for odd degree).  Complex roots are paired with their
    conjugates; real roots are sorted and paired neighbour by neighbour, the
    most negative one going to the linear factor.
    """
    r = np.asarray(roots, dtype=complex)
    tol = 1e-9 * max(1.0, float(np.max(np.abs(r)))) if r.size else 0.0
    cplx = sorted((z for z in r if z.imag > tol), key=lambda z: (z.real, z.imag))
    n_cplx_neg = sum(1 for z in r if z.imag < -tol)
    reals = sorted(float(z.real) for z in r if abs(z.imag) <= tol)
    # unmatched complex roots (should not happen for real polynomials): treat as real
    if n_cplx_neg != len(cplx):
        reals = sorted(float(z.real) for z in r)
        cplx = []
    theta: list[float] = []
    for z in cplx:
        theta += [-2.0 * z.real, abs(z) ** 2]
    gamma: list[float] = []
    if len(reals) % 2 == 1:
        gamma = [-reals.pop(0)]
    for i in range(0, len(reals), 2):
        p1, p2 = reals[i], reals[i + 1]
        theta += [-(p1 + p2), p1 * p2]
    return np.asarray(theta + gamma, dtype=float)


def _theta_to_poly(theta: FloatArray, n: int) -> FloatArray:
    """Monic polynomial (descending) from :func:`_group_roots` coefficients."""
    poly = np.ones(1)
    q = n // 2
    for i in range(q):
        poly = np.convolve(poly, [1.0, theta[2 * i], theta[2 * i + 1]])
    if n % 2:
        poly = np.convolve(poly, [1.0, theta[2 * q]])
    return poly


def _stabilise(roots: ArrayLike) -> ComplexArray:
    """Mirror right-half-plane roots into the left half plane."""
    r = np.asarray(roots, dtype=complex).copy()
    r.real = -np.abs(r.real)
    r.real[r.real == 0] = -1e-6
    return r


def _z_to_s(zp: ArrayLike, dt: float) -> ComplexArray:
    """Continuous poles ``log(z)/dt`` for discrete poles; robust for z <= 0."""
    out = []
    for z in np.asarray(zp, dtype=complex):
        mag = abs(z)
        if mag < 1e-6:
            out.append(complex(math.log(1e-6) / dt, 0.0))
        elif abs(z.imag) <= 1e-9 * max(mag, 1.0) and z.real < 0:
            # no real continuous equivalent: keep the decay rate, drop the oscillation
            out.append(complex(math.log(mag) / dt, 0.0))
        else:
            out.append(np.log(z) / dt)
    s = np.asarray(out, dtype=complex)
    # keep conjugate symmetry exact
    return np.sort_complex(s)


def _fmt_float(x: float) -> str:
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return repr(float(x))


def _toml_str(s: str) -> str:
    return json.dumps(s, ensure_ascii=False)


# ---------------------------------------------------------------------------
# result types
# ---------------------------------------------------------------------------


def _readonly(x: ArrayLike) -> FloatArray:
    a = np.array(x, dtype=float, copy=True).reshape(-1)
    a.flags.writeable = False
    return a


@dataclass(frozen=True, eq=False)
class TFModel:
    """A continuous-time transfer function identified from sampled data.

    ``G(s) = num(s)/den(s)`` with ``den`` monic, coefficients in descending
    powers of ``s``, plus an optional input delay.  The model describes the
    response to an input held constant between samples (ZOH).

    Attributes
    ----------
    num, den : ndarray
        Numerator (length ``n_zeros + 1``) and monic denominator (length
        ``n_poles + 1``).
    dt : float
        Sample time (s) of the data the model was fitted to.
    delay : float
        Input delay (s), 0 unless estimated or given.
    n_poles, n_zeros : int
        Model order.
    initial_condition : {"zero", "estimate"}
        How the initial state at the first estimation sample was treated.
    free_ic : ndarray, shape (n_poles,)
        The free (initial-condition) response added to the forced response
        is the solution of ``den(d/dt) y = 0`` with ``y(0), y'(0), ...,
        y^(n-1)(0)`` equal to ``free_ic``.  All zeros when
        ``initial_condition == "zero"``.
    fit_est, fit_val : float
        Fit in percent (:func:`fit_percent`) of the simulated output on the
        estimation and validation samples; ``fit_val`` is NaN when there is
        no validation data.  The validation output is the continuation of the
        simulation from the start of the record (no re-initialisation).
    cost : float
        Mean squared output error on the estimation samples.
    method : str
        Estimator description.
    n_est, n_val : int
        Estimation and validation sample counts.
    source : str
        Data source (file path or description).
    warnings : tuple of str
        Anything the user must know: instability, no convergence, near
        pole-zero cancellations.  Never empty for an unstable model.
    nfev : int
        Number of output-error evaluations spent by the optimiser.
    delay_estimated : bool
        Whether ``delay`` was estimated (it then counts as a parameter).
    """

    num: FloatArray
    den: FloatArray
    dt: float
    delay: float
    n_poles: int
    n_zeros: int
    initial_condition: str
    free_ic: FloatArray
    fit_est: float
    fit_val: float
    cost: float
    method: str
    n_est: int
    n_val: int
    source: str = ""
    warnings: tuple[str, ...] = ()
    nfev: int = 0
    delay_estimated: bool = False

    @property
    def poles(self) -> ComplexArray:
        """Poles (roots of ``den``), sorted."""
        return np.sort_complex(np.roots(self.den).astype(complex))

    @property
    def zeros(self) -> ComplexArray:
        """Finite zeros (roots of ``num``), sorted."""
        nz = np.trim_zeros(self.num, "f")
        return np.sort_complex(np.roots(nz).astype(complex)) if nz.size > 1 else np.zeros(0, complex)

    @property
    def dc_gain(self) -> float:
        """Static gain ``num(0)/den(0)`` (inf for a pole at the origin)."""
        d0 = float(self.den[-1])
        n0 = float(self.num[-1])
        if d0 == 0.0:
            return math.copysign(math.inf, n0) if n0 else math.nan
        return n0 / d0

    @property
    def stable(self) -> bool:
        """True when every pole has real part < ``-1e-9*max(1, max|p|)``.

        Poles on the imaginary axis to that tolerance (integrators, e.g. from
        an active stability constraint) count as not stable.
        """
        p = self.poles
        tol = 1e-9 * max(1.0, float(np.max(np.abs(p)))) if p.size else 0.0
        return bool(np.all(p.real < -tol))

    @property
    def n_params(self) -> int:
        """Number of estimated parameters (coefficients, initial state, delay)."""
        d = self.n_poles + self.n_zeros + 1
        if self.initial_condition == "estimate":
            d += self.n_poles
        if self.delay_estimated:
            d += 1
        return d

    def simulate(
        self, u: ArrayLike, *, initial_condition: Literal["model", "zero"] = "model"
    ) -> FloatArray:
        """Simulated output for input samples ``u`` at this model's ``dt``.

        Exact for an input held constant between samples.  ``"model"`` adds
        this model's free response (``free_ic``), which is right when ``u``
        starts at the first estimation sample; ``"zero"`` starts at rest.
        """
        u_a = np.asarray(u, dtype=float).reshape(-1)
        ic = self.free_ic if initial_condition == "model" else None
        if initial_condition not in ("model", "zero"):
            raise ValueError(f"initial_condition must be 'model' or 'zero', got {initial_condition!r}")
        return simulate_model(self.num, self.den, u_a, self.dt, delay=self.delay, free_ic=ic)

    def to_toml(
        self,
        *,
        name: str = "identified",
        input_unit: str = "command",
        output_unit: str = "mm",
    ) -> str:
        """Plant TOML (``[plant]`` kind "tf") with identification provenance."""
        lines = [
            "# Plant identified by aiactl.identify (continuous-time output-error fit).",
        ]
        if self.delay > 0:
            lines.append(
                f"# NOTE: the fitted input delay of {self.delay:g} s is NOT part of the tf plant below."
            )
        for w in self.warnings:
            lines.append(f"# WARNING: {w}")
        lines += [
            "[plant]",
            'kind = "tf"',
            f"name = {_toml_str(name)}",
            "num = [" + ", ".join(_fmt_float(c) for c in self.num) + "]",
            "den = [" + ", ".join(_fmt_float(c) for c in self.den) + "]",
            f"input_unit = {_toml_str(input_unit)}",
            f"output_unit = {_toml_str(output_unit)}",
            "",
            "[plant.identification]",
            f"data = {_toml_str(self.source)}",
            f"method = {_toml_str(self.method)}",
            f"fit_est = {_fmt_float(self.fit_est)}",
            f"fit_val = {_fmt_float(self.fit_val)}",
            f"n_poles = {self.n_poles}",
            f"n_zeros = {self.n_zeros}",
            f"dt = {_fmt_float(self.dt)}",
            f"delay = {_fmt_float(self.delay)}",
            f"initial_condition = {_toml_str(self.initial_condition)}",
            f"n_est = {self.n_est}",
            f"n_val = {self.n_val}",
            f"cost = {_fmt_float(self.cost)}",
            f"stable = {'true' if self.stable else 'false'}",
            "warnings = [" + ", ".join(_toml_str(w) for w in self.warnings) + "]",
        ]
        return "\n".join(lines) + "\n"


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


@dataclass(frozen=True, eq=False)
class DiscreteModel:
    """A discrete-time polynomial model ``A(q) y = B(q) u + e`` (ARX) or
    ``y = B(q)/F(q) u + e`` (OE), in powers of ``q^-1``.

    Attributes
    ----------
    a : ndarray
        ``[1, a_1, ..., a_na]`` (the ``F`` polynomial for OE).
    b : ndarray
        ``[0]*nk + [b_1, ..., b_nb]``: input coefficients including the
        ``nk`` samples of input delay.
    nk : int
        Input delay in samples.
    dt : float
        Sample time (s).
    kind : {"arx", "oe"}
    fit_est, fit_val : float
        Simulation fit in percent on the estimation and validation samples
        (NaN when there is no validation data).
    cost : float
        Mean squared criterion on the estimation samples: one-step
        prediction error for ARX, output (simulation) error for OE.
    n_est, n_val : int
    source : str
    warnings : tuple of str
    """

    a: FloatArray
    b: FloatArray
    nk: int
    dt: float
    kind: str
    fit_est: float
    fit_val: float
    cost: float
    n_est: int
    n_val: int
    source: str = ""
    warnings: tuple[str, ...] = ()

    @property
    def poles(self) -> ComplexArray:
        """Discrete poles (roots of ``z^na A(z)``)."""
        return np.sort_complex(np.roots(self.a).astype(complex)) if self.a.size > 1 else np.zeros(0, complex)

    @property
    def stable(self) -> bool:
        """True when every pole is strictly inside the unit circle."""
        return bool(np.all(np.abs(self.poles) < 1))

    @property
    def dc_gain(self) -> float:
        """Static gain ``B(1)/A(1)``."""
        s = float(np.sum(self.a))
        return float(np.sum(self.b)) / s if s != 0 else math.inf

    def simulate(self, u: ArrayLike) -> FloatArray:
        """Noise-free simulated output ``B(q)/A(q) u`` from rest."""
        return lfilter(self.b, self.a, np.asarray(u, dtype=float).reshape(-1))

    def to_continuous(self) -> tuple[FloatArray, FloatArray, float]:
        """ZOH-equivalent continuous model ``(num, den, delay)``, see :func:`d2c`."""
        return d2c(self.b, self.a, self.dt)


def d2c(b: ArrayLike, a: ArrayLike, dt: float) -> tuple[FloatArray, FloatArray, float]:
    """Continuous-time equivalent of a ZOH-discretised model (matrix logarithm).

    Parameters
    ----------
    b, a : array_like
        Discrete numerator and denominator in powers of ``q^-1``, ``a[0] = 1``.
        Leading zeros of ``b`` beyond the first are returned as ``delay``.
    dt : float
        Sample time (s).

    Returns
    -------
    num, den, delay : ndarray, ndarray, float
        Continuous transfer function (monic ``den``) and input delay (s).

    Raises
    ------
    ValueError
        If a discrete pole is at the origin or on the negative real axis
        (no real continuous equivalent exists), or the numerator is longer
        than the denominator allows.
    """
    b_a = np.asarray(b, dtype=float).reshape(-1)
    a_a = np.asarray(a, dtype=float).reshape(-1)
    a_a = a_a / a_a[0]
    b_a = b_a / 1.0
    lead = 0
    while lead < b_a.size - 1 and b_a[lead] == 0.0:
        lead += 1
    extra = max(lead - 1, 0)
    b_a = b_a[extra:]
    n = a_a.size - 1
    if n < 1:
        raise ValueError("d2c needs a denominator of degree >= 1")
    if b_a.size > n + 1:
        raise ValueError(
            f"numerator has {b_a.size} coefficients but a degree-{n} denominator allows at most "
            f"{n + 1}; a ZOH-equivalent continuous model does not exist, increase na"
        )
    b_a = np.concatenate([b_a, np.zeros(n + 1 - b_a.size)])
    zp = np.roots(a_a)
    for z in zp:
        if abs(z) < 1e-12 or (abs(z.imag) <= 1e-12 and z.real < 0):
            raise ValueError(
                f"discrete pole z = {z:.6g} is at the origin or on the negative real axis; "
                "it has no real continuous-time ZOH equivalent (reduce the order or the sample rate)"
            )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BadCoefficients)  # exact leading zeros are fine here
        Phi, Gam, C, D = tf2ss(b_a, a_a)
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = Phi
    M[:n, n:] = Gam
    M[n, n] = 1.0
    L = logm(M)
    L = np.real_if_close(L, tol=1e6)
    if np.iscomplexobj(L):
        raise ValueError("matrix logarithm is not real; the model has no continuous ZOH equivalent")
    L = np.asarray(L, dtype=float) / dt
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BadCoefficients)
        num, den = ss2tf(L[:n, :n], L[:n, n:], C, D)
    num = np.asarray(num, dtype=float).reshape(-1)
    num[0] = float(np.asarray(D).reshape(-1)[0])  # the s^n coefficient is exactly D
    num = np.trim_zeros(num, "f")
    if num.size == 0:
        num = np.zeros(1)
    den = np.asarray(den, dtype=float).reshape(-1)
    return num / den[0], den / den[0], extra * dt


# ---------------------------------------------------------------------------
# discrete estimators
# ---------------------------------------------------------------------------


def _split_counts(data: IOData, n_est: int | None) -> tuple[int, int]:
    n = len(data)
    ne = default_n_est(n) if n_est is None else int(n_est)
    if not (2 <= ne <= n):
        raise DataError(f"n_est = {ne} is not in 2..{n} (the number of samples)")
    return ne, n - ne


def _sim_fits(y: FloatArray, yhat: FloatArray, ne: int) -> tuple[float, float]:
    def safe(a: FloatArray, b: FloatArray) -> float:
        if a.size < 2 or np.ptp(a) == 0 or not np.all(np.isfinite(b)):
            return math.nan
        return fit_percent(a, b)

    fe = safe(y[:ne], yhat[:ne])
    fv = safe(y[ne:], yhat[ne:]) if y.size > ne else math.nan
    return fe, fv


def _check_orders(**kw: int) -> None:
    for k, v in kw.items():
        if int(v) != v or v < 0:
            raise ValueError(f"{k} must be a non-negative integer, got {v!r}")


def _arx_ls(u: FloatArray, y: FloatArray, na: int, nb: int, nk: int) -> tuple[FloatArray, FloatArray, float]:
    N = y.size
    k0 = max(na, nb + nk - 1, 1)
    if N - k0 < na + nb + 1:
        raise DataError(f"{N} samples are too few for an ARX model with na={na}, nb={nb}, nk={nk}")
    cols = [-y[k0 - i : N - i] for i in range(1, na + 1)]
    cols += [u[k0 - nk - j : N - nk - j] for j in range(nb)]
    Phi = np.column_stack(cols)
    target = y[k0:]
    scale = np.linalg.norm(Phi, axis=0)
    scale[scale == 0] = 1.0
    th, *_ = np.linalg.lstsq(Phi / scale, target, rcond=None)
    th = th / scale
    e = target - Phi @ th
    a = np.concatenate([[1.0], th[:na]])
    b = np.concatenate([np.zeros(nk), th[na:]])
    return a, b, float(np.mean(e**2))


def fit_arx(data: IOData, na: int, nb: int, nk: int = 1, *, n_est: int | None = None) -> DiscreteModel:
    """Least-squares ARX model ``A(q) y = B(q) q^-nk u + e``.

    Parameters
    ----------
    data : IOData
    na, nb : int
        Numbers of ``a`` and ``b`` coefficients.
    nk : int
        Input delay in samples (``nk = 1`` for a ZOH-sampled strictly proper
        plant).
    n_est : int, optional
        Estimation samples (default: first 60 %); the rest validate.

    Returns
    -------
    DiscreteModel
        ``cost`` is the one-step prediction MSE; the fits are simulation fits.
    """
    _check_orders(na=na, nb=nb, nk=nk)
    if na < 1 or nb < 1:
        raise ValueError(f"need na >= 1 and nb >= 1, got na={na}, nb={nb}")
    ne, nv = _split_counts(data, n_est)
    a, b, cost = _arx_ls(data.u[:ne], data.y[:ne], na, nb, nk)
    yhat = lfilter(b, a, data.u)
    fe, fv = _sim_fits(data.y, yhat, ne)
    m = DiscreteModel(_readonly(a), _readonly(b), nk, data.dt, "arx", fe, fv, cost, ne, nv, data.source)
    warns = [] if m.stable else [
        f"ARX model is unstable: poles {np.round(m.poles, 6).tolist()} are on or outside the unit circle"
    ]
    return DiscreteModel(m.a, m.b, nk, data.dt, "arx", fe, fv, cost, ne, nv, data.source, tuple(warns))


def fit_oe(
    data: IOData, nb: int, nf: int, nk: int = 1, *, n_est: int | None = None, max_nfev: int | None = None
) -> DiscreteModel:
    """Discrete output-error model ``y = B(q)/F(q) q^-nk u + e``.

    Minimises the simulation error (zero initial conditions) with
    ``scipy.optimize.least_squares`` over the factored coefficients of
    ``F``; ``B`` enters linearly and is eliminated (variable projection).
    Started from an ARX(nf, nb, nk) estimate with unstable poles mirrored.
    """
    _check_orders(nb=nb, nf=nf, nk=nk)
    if nb < 1 or nf < 1:
        raise ValueError(f"need nb >= 1 and nf >= 1, got nb={nb}, nf={nf}")
    ne, nv = _split_counts(data, n_est)
    u, y = data.u[:ne], data.y[:ne]
    a0, _, _ = _arx_ls(u, y, nf, nb, nk)
    zp = np.roots(a0).astype(complex)
    mag = np.abs(zp)
    zp = np.where(mag >= 0.999, zp / np.maximum(mag, 1e-12) * 0.99, zp)
    theta0 = _group_roots(zp)

    def regress(theta: FloatArray) -> tuple[FloatArray, FloatArray]:
        f = _theta_to_poly(theta, nf)
        with np.errstate(over="ignore", invalid="ignore"):
            base = lfilter([1.0], f, u)
            X = np.column_stack([np.concatenate([np.zeros(nk + j), base[: ne - nk - j]]) for j in range(nb)])
        return f, X

    def resid(theta: FloatArray) -> FloatArray:
        _, X = regress(theta)
        if not np.all(np.isfinite(X)):
            return np.full(ne, 1e100)
        s = np.linalg.norm(X, axis=0)
        s[s == 0] = 1.0
        c, *_ = np.linalg.lstsq(X / s, y, rcond=None)
        return y - (X / s) @ c

    res = least_squares(resid, theta0, method="trf", x_scale="jac", ftol=1e-12, xtol=1e-12,
                        gtol=1e-12, max_nfev=max_nfev or 200 * (nf + 1))
    f, X = regress(res.x)
    s = np.linalg.norm(X, axis=0)
    s[s == 0] = 1.0
    c, *_ = np.linalg.lstsq(X / s, y, rcond=None)
    bcoef = np.concatenate([np.zeros(nk), c / s])
    yhat = lfilter(bcoef, f, data.u)
    fe, fv = _sim_fits(data.y, yhat, ne)
    cost = float(np.mean((y - yhat[:ne]) ** 2))
    m = DiscreteModel(_readonly(f), _readonly(bcoef), nk, data.dt, "oe", fe, fv, cost, ne, nv, data.source)
    warns = []
    if not m.stable:
        warns.append(f"OE model is unstable: poles {np.round(m.poles, 6).tolist()} are on or outside the unit circle")
    if res.status == 0:
        warns.append(f"optimiser stopped at the evaluation limit ({res.nfev}) before converging")
    return DiscreteModel(m.a, m.b, nk, data.dt, "oe", fe, fv, cost, ne, nv, data.source, tuple(warns))


# ---------------------------------------------------------------------------
# continuous-time output-error estimator
# ---------------------------------------------------------------------------


class _CTProblem:
    """Separable output-error problem in scaled time ``s' = s/omega``."""

    def __init__(self, u: FloatArray, y: FloatArray, dt: float, omega: float,
                 n: int, m: int, estimate_ic: bool) -> None:
        self.u, self.y, self.dt, self.omega = u, y, dt, omega
        self.h = omega * dt
        self.n, self.m, self.estimate_ic = n, m, estimate_ic

    def regressors(self, a_s: FloatArray, delay: float) -> FloatArray:
        basis = compute_basis(a_s, self.h, self.u, delay * self.omega, free=self.estimate_ic)
        cols = basis.forced[:, : self.m + 1]
        if self.estimate_ic:
            cols = np.hstack([cols, basis.free])
        return cols

    def solve(self, a_s: FloatArray, delay: float) -> tuple[FloatArray, FloatArray]:
        """Linear parameters ``[b'_0..b'_m, c'_0..]`` and residual."""
        with np.errstate(over="ignore", invalid="ignore"):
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
) -> TFModel:
    """Fit a continuous-time transfer function by output-error minimisation.

    The model output is simulated exactly for an input held constant between
    samples (ZOH) at the data's sample time, and the sum of squared output
    errors on the estimation samples is minimised with
    ``scipy.optimize.least_squares``.  The numerator coefficients (and the
    initial state, if estimated) enter linearly and are eliminated by linear
    least squares at every evaluation (variable projection), so the
    optimiser only sees the denominator: the coefficients of its real
    quadratic/linear factors in time scaled by ``omega`` (the geometric mean
    of the starting pole magnitudes), plus the delay when estimated.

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
        Starting estimate: SRIVC (continuous instrumental variable
        iterations, started from ARX poles) or just the ARX least-squares
        poles mapped by ``s = log(z)/dt``.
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
        tried alongside the automatic starts; e.g. a lower-order model's
        poles plus one more.
    max_delay : float, optional
        Upper bound for the estimated delay (s); default 10 % of the
        estimation record.
    max_nfev : int, optional
        Evaluation limit for the optimiser (default ``300*(params+1)``).

    Returns
    -------
    TFModel

    Raises
    ------
    ValueError
        On invalid orders or options.
    DataError
        If the record is too short for the requested order or the input is
        identically zero.
    """
    _check_orders(n_poles=n_poles, n_zeros=n_zeros)
    if n_poles < 1 or n_zeros > n_poles:
        raise ValueError(f"need n_poles >= 1 and 0 <= n_zeros <= n_poles, got {n_poles} and {n_zeros}")
    if init not in ("srivc", "arx"):
        raise ValueError(f"init must be 'srivc' or 'arx', got {init!r}")
    if initial_condition not in ("zero", "estimate"):
        raise ValueError(f"initial_condition must be 'zero' or 'estimate', got {initial_condition!r}")
    if stability not in ("enforce", "free"):
        raise ValueError(f"stability must be 'enforce' or 'free', got {stability!r}")
    estimate_delay = isinstance(delay, str)
    if estimate_delay and delay != "estimate":
        raise ValueError(f"delay must be a number of seconds >= 0 or 'estimate', got {delay!r}")
    if not estimate_delay and not (float(delay) >= 0 and math.isfinite(float(delay))):  # type: ignore[arg-type]
        raise ValueError(f"delay must be >= 0 s, got {delay!r}")
    n, m = int(n_poles), int(n_zeros)
    ne, nv = _split_counts(data, n_est)
    n_lin = m + 1 + (n if initial_condition == "estimate" else 0)
    if ne < 4 * (n + n_lin) + 10:
        raise DataError(
            f"{ne} estimation samples are too few for {n} poles and {m} zeros; "
            f"use at least {4 * (n + n_lin) + 10}"
        )
    u, y, dt = data.u[:ne], data.y[:ne], data.dt
    if not np.any(u):
        raise DataError("the input is identically zero on the estimation samples; nothing to identify")
    warns: list[str] = []
    tau_max = (0.1 * ne * dt if max_delay is None else float(max_delay)) if estimate_delay else 0.0
    tau = 0.0 if estimate_delay else float(delay)  # type: ignore[arg-type]

    # --- starting poles: ARX (na = nb = n, the ZOH-sampled structure) mapped
    # by s = log(z)/dt, and poles spread log-uniformly over the band the
    # record resolves; SRIVC from each, keep the lowest output-error cost ---
    estimate_ic = initial_condition == "estimate"
    nk0 = 1 + round(tau / dt)
    a_arx, _, _ = _arx_ls(u, y, n, n, nk0)
    p_arx = _stabilise(_z_to_s(np.roots(a_arx), dt))
    band = (1.0 / (ne * dt), math.pi / (10.0 * dt))
    p_band = -np.geomspace(band[0], band[1], n + 2)[1:-1].astype(complex)
    starts = [("arx", p_arx)] + ([("band", p_band)] if init == "srivc" else [])
    if start_poles is not None:
        p_user = np.asarray(start_poles, dtype=complex).reshape(-1)
        if p_user.size != n or not np.all(np.isfinite(p_user)):
            raise ValueError(f"start_poles must hold {n} finite poles, got {p_user.size}")
        if not np.allclose(np.sort_complex(p_user), np.sort_complex(p_user.conj()), rtol=1e-9, atol=1e-12):
            raise ValueError("start_poles must be closed under complex conjugation")
        starts.append(("given", _stabilise(p_user)))

    def problem(p: ComplexArray) -> _CTProblem:
        return _CTProblem(u, y, dt, time_scale(p, dt, ne), n, m, estimate_ic)

    m_max = max(int(tau_max / dt), 0)

    def scan_delay(pr: _CTProblem, a_s: FloatArray, centre: float | None) -> float:
        """Whole-sample scan (centre None) or 1-D refinement around ``centre``."""
        if centre is None:
            grid = np.arange(m_max + 1) * dt
            return float(grid[int(np.argmin([pr.cost(a_s, float(g)) for g in grid]))])
        lo_, hi_ = max(0.0, centre - dt), min(tau_max, centre + dt)
        if hi_ <= lo_:
            return centre
        r = minimize_scalar(lambda t_: pr.cost(a_s, float(t_)), bounds=(lo_, hi_), method="bounded",
                            options={"xatol": 1e-6 * dt})
        return float(r.x) if r.fun <= pr.cost(a_s, centre) else centre

    candidates: list[tuple[float, str, ComplexArray, float]] = []
    for label, p in starts:
        pr = problem(p)
        a0 = np.real(np.poly(p / pr.omega))
        tau_c = scan_delay(pr, a0, None) if estimate_delay else tau
        candidates.append((pr.cost(a0, tau_c), f"{label} poles", p, tau_c))
        if init != "srivc":
            continue
        try:
            a_sr, iters = _srivc(pr, a0, tau_c)
            # alternate SRIVC and a 1-D delay refinement (delay-SRIVC)
            for _ in range(3 if estimate_delay else 0):
                tau_new = scan_delay(pr, a_sr, None)
                tau_new = scan_delay(pr, a_sr, tau_new)
                if abs(tau_new - tau_c) <= 1e-9 * dt:
                    break
                tau_c = tau_new
                a_sr, it2 = _srivc(pr, a_sr, tau_c)
                iters += it2
            c = pr.cost(a_sr, tau_c)
            if np.isfinite(c):
                candidates.append((c, f"srivc from {label} poles, {iters} it",
                                   np.asarray(np.roots(a_sr) * pr.omega, dtype=np.complex128), tau_c))
        except (np.linalg.LinAlgError, ValueError):
            pass
    candidates.sort(key=lambda c: c[0])
    _, start_note, p_start, tau = candidates[0]
    if init == "srivc" and not start_note.startswith("srivc"):
        warns.append(f"SRIVC did not improve on the plain starting poles; started from {start_note}")
    p_start = _stabilise(p_start)
    prob = problem(p_start)
    omega = prob.omega
    a_start = np.real(np.poly(p_start / omega))
    method = f"oe-ct (start: {start_note})"
    if estimate_delay:
        method += ", delay estimated"

    theta0 = _group_roots(np.roots(a_start))
    th_lb = np.zeros(theta0.size) if stability == "enforce" else np.full(theta0.size, -np.inf)
    if estimate_delay:
        x0 = np.concatenate([theta0, [tau / dt]])
        lb = np.concatenate([th_lb, [0.0]])
        ub = np.concatenate([np.full(theta0.size, np.inf), [max(tau_max / dt, 1e-9)]])
        x0[-1] = min(max(x0[-1], lb[-1]), ub[-1])
    else:
        x0, lb, ub = theta0, th_lb, np.full(theta0.size, np.inf)

    def unpack(x: FloatArray) -> tuple[FloatArray, float]:
        if estimate_delay:
            return _theta_to_poly(x[:-1], n), float(x[-1]) * dt
        return _theta_to_poly(x, n), tau

    def resid(x: FloatArray) -> FloatArray:
        a_s, d = unpack(x)
        return prob.solve(a_s, d)[1]

    res = least_squares(
        resid, x0, bounds=(lb, ub), method="trf", x_scale="jac",
        ftol=1e-13, xtol=1e-13, gtol=1e-13, max_nfev=max_nfev or 300 * (x0.size + 1),
    )
    a_s, tau = unpack(res.x)
    lin, _ = prob.solve(a_s, tau)
    if res.status == 0:
        warns.append(f"optimiser stopped at the evaluation limit ({res.nfev} evaluations) before converging")
    if not np.all(np.isfinite(lin)):
        raise DataError("the output-error fit broke down (non-finite model output); check the data")
    powers = omega ** np.arange(n + 1)
    den = a_s * powers
    b_s = lin[: m + 1]
    num = (b_s * omega ** (n - np.arange(m + 1)))[::-1]
    free_ic = lin[m + 1 :] * powers[:n] if initial_condition == "estimate" else np.zeros(n)
    if num.size > 1 and num[0] == 0.0:
        warns.append("leading numerator coefficient is exactly zero: a zero went to infinity")

    yhat = simulate_model(num, den, data.u, dt, delay=tau, free_ic=free_ic if initial_condition == "estimate" else None)
    fe, fv = _sim_fits(data.y, yhat, ne)
    cost = float(np.mean((y - yhat[:ne]) ** 2))

    model = TFModel(_readonly(num), _readonly(den), dt, tau, n, m, initial_condition,
                    _readonly(free_ic), fe, fv, cost, method, ne, nv, data.source, (), int(res.nfev),
                    estimate_delay)
    poles, zeros = model.poles, model.zeros
    if not model.stable:
        tol = 1e-9 * max(1.0, float(np.max(np.abs(poles))))
        bad = [complex(round(p.real, 6), round(p.imag, 6)) for p in poles if p.real >= -tol]
        warns.insert(0, f"model is UNSTABLE (or marginally stable): pole(s) {bad} have real part >= "
                        f"{-tol:.1e}; "
                        "do not use it for simulation or tuning without care (try another order, "
                        "a longer record or a richer input)")
    th_opt = res.x[: theta0.size]
    if stability == "enforce" and np.any(th_opt <= 1e-10 * max(1.0, float(np.max(np.abs(th_opt))))):
        warns.append("the stability constraint is active: a pole sits on the imaginary axis "
                     "(an integrator or undamped mode); the data may want an unstable model, "
                     "try stability='free' to see it")
    nyq = math.pi / dt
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
    return TFModel(model.num, model.den, dt, tau, n, m, initial_condition, model.free_ic, fe, fv,
                   cost, method, ne, nv, data.source, tuple(warns), int(res.nfev), estimate_delay)
