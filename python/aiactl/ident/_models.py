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
from scipy.signal import BadCoefficients, lfilter, sosfilt, ss2tf, tf2ss

from ._ctsim import simulate_model
from ._data import DataError, IOData, default_n_est
from ._diagnostics import Identifiability, ResponseBand, response_band
from ._search import SearchReport


FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

__all__ = [
    "DiscreteModel",
    "TFModel",
    "allpole_sos",
    "d2c",
    "discrete_sim",
    "fit_arx",
    "fit_percent",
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

    Parameters
    ----------
    y : array_like
        Measured output (any unit); flattened.
    yhat : array_like
        Model output, same number of samples and unit as ``y``.

    Returns
    -------
    float
        The fit (%), at most 100.

    Raises
    ------
    ValueError
        If the sizes differ, the arrays are empty or non-finite, or ``y`` is
        constant (the fit is then undefined).

    Examples
    --------
    >>> from aiactl.ident import fit_percent
    >>> fit_percent([0.0, 1.0, 2.0, 3.0], [0.0, 1.0, 2.0, 3.0])
    100.0
    >>> round(fit_percent([0.0, 1.0, 2.0, 3.0], [0.5, 1.0, 2.0, 2.5]), 3)
    68.377
    >>> fit_percent([0.0, 1.0, 2.0, 3.0], [1.5, 1.5, 1.5, 1.5])  # the mean of y
    0.0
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


def _static_gain(g: float, den_asc: FloatArray, *, at_one: bool = False) -> float:
    """``g / D(p)`` at ``p = 0`` (``at_one=False``: ``den_asc`` ascending in s) or at
    ``x = 1`` (``den_asc`` ascending in x = q^-1), signed infinity for a root there.

    For a root of multiplicity ``k`` the result is ``+-inf`` with the sign of ``g/C(p)``,
    where ``D = (s - 0)^k C`` (continuous) or ``D = (1 - x)^k C`` (discrete); NaN when
    ``g`` is 0 too, or when no derivative of ``D`` is non-zero there.
    """
    d = np.asarray(den_asc, dtype=float)
    if not at_one:
        if d[0] != 0.0:
            return g / float(d[0])
        if g == 0.0:
            return math.nan
        nz = np.flatnonzero(d)
        return math.copysign(math.inf, g * float(d[nz[0]])) if nz.size else math.nan
    if g == 0.0:
        return math.nan
    P = d[::-1]  # descending in x
    scale = float(np.sum(np.abs(d)))
    for k in range(1, d.size):
        P = np.polyder(P)
        v = float(np.polyval(P, 1.0))
        if abs(v) > 1e-12 * scale * math.factorial(k) * d.size**k:
            return math.copysign(math.inf, g * v * (-1.0) ** k)
    return math.nan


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
        Number of output-error evaluations spent by the optimiser (all starts).
    delay_estimated : bool
        Whether ``delay`` was estimated (it then counts as a parameter).
    search : SearchReport or None
        The multi-start search: number of starts, their refined costs, the best start and
        the simple reference model the fit was checked against.
    fit_val_reason : str
        Why ``fit_val`` is NaN ("" when it is defined).
    identifiability : Identifiability or None
        What the data determine: persistence of excitation, parameter, pole, zero and DC-gain
        standard deviations, warnings and a suggested experiment.

    See Also
    --------
    fit_tf : the estimator that returns a TFModel.

    Examples
    --------
    A first-order plant ``2/(s + 1)`` (valve command to position, mm) excited by a PRBS
    and measured with 0.01 mm of noise (``n_spread=0`` keeps the example fast):

    >>> from aiactl import ident
    >>> u = ident.prbs_signal(200, 0.05, order=5, clock_period=2)
    >>> data = ident.make_data(lambda v: ident.simulate_tf([2], [1, 1], v, 0.05), u, 0.05, noise_std=0.01, seed=1)
    >>> model = ident.fit_tf(data, n_poles=1, n_zeros=0, n_spread=0)
    >>> model.num.round(2).tolist(), model.den.round(2).tolist(), round(model.dc_gain, 2)
    ([2.0], [1.0, 1.0], 2.01)
    >>> model.n_est, model.n_val, model.stable, model.n_params, model.warnings
    (120, 80, True, 2, ())
    >>> round(model.fit_est), round(model.fit_val)
    (97, 96)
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
    search: SearchReport | None = None
    fit_val_reason: str = ""
    identifiability: Identifiability | None = None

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
        """Static gain ``num(0)/den(0)``.

        For a pole at the origin (``den(0) = 0``) the gain is infinite, signed like the
        ramp term of the step response: ``den = s^k D(s)`` gives a term
        ``num(0)/D(0) t^k/k!``, so ``+inf`` or ``-inf`` by the sign of ``num(0)/D(0)`` (the
        direction the response drifts when the other poles are stable); NaN when
        ``num(0)`` is 0 too (a zero at the origin cancels the pole).

        Examples
        --------
        >>> from aiactl.ident import TFModel
        >>> def m(num, den):
        ...     return TFModel(num, den, 0.01, 0.0, len(den) - 1, len(num) - 1, "zero", [0.0] * (len(den) - 1),
        ...                    100.0, 100.0, 0.0, "given", 1, 0)
        >>> m([2.0], [1.0, 4.0]).dc_gain, m([2.0], [1.0, 1.0, 0.0]).dc_gain, m([-2.0], [1.0, 1.0, 0.0]).dc_gain
        (0.5, inf, -inf)
        >>> m([2.0], [1.0, 3.0, 0.0]).dc_gain, m([1.0, 0.0], [1.0, 1.0, 0.0]).dc_gain
        (inf, nan)
        """
        return _static_gain(float(self.num[-1]), np.asarray(self.den, dtype=float)[::-1])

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

    @property
    def param_std(self) -> FloatArray | None:
        """Standard deviations of ``[den[1:], num]`` (None without diagnostics)."""
        if self.identifiability is None:
            return None
        return self.identifiability.param_std[: self.n_poles + self.n_zeros + 1]

    @property
    def recommended(self) -> TFModel:
        """The model the data support: the lower-order refit without a near pole-zero
        cancellation the data do not need (``identifiability.reduced``), else the refit with
        every pole behind the fastest decay-rate bound the data accept, when they need a pair
        slower than the record resolves but not that slow (``identifiability.bounded``), else
        this model.

        Examples
        --------
        >>> import numpy as np
        >>> from aiactl import ident
        >>> u = ident.prbs_signal(600, 0.01, 1.0, clock_period=10)
        >>> d = ident.IOData(np.arange(600) * 0.01, u, ident.simulate_tf([2.0], [1.0, 2.0], u, 0.01))
        >>> m = ident.fit_tf(d, 1, 0)
        >>> m.recommended is m
        True
        """
        idf = self.identifiability
        if idf is None:
            return self
        return idf.reduced if idf.reduced is not None else idf.bounded if idf.bounded is not None else self

    def response_band(self, n_samples: int | None = None) -> ResponseBand | None:
        """Step and frequency responses with their 99 % band.

        The bands propagate the covariance of ``[den[1:], num]`` from
        :attr:`identifiability` to first order (see :class:`ResponseBand`).

        Parameters
        ----------
        n_samples : int, optional
            Length of the unit-step response in samples of ``dt``; default twice the
            fitted record (``2 * (n_est + n_val)``).

        Returns
        -------
        ResponseBand or None
            None when the model has no diagnostics (``fit_tf(..., diagnose=False)``) or
            the data do not determine its parameters (rank-deficient Jacobian).

        Examples
        --------
        >>> from aiactl import ident
        >>> u = ident.prbs_signal(200, 0.05, order=5, clock_period=2)
        >>> data = ident.make_data(lambda v: ident.simulate_tf([2], [1, 1], v, 0.05), u, 0.05, noise_std=0.01, seed=1)
        >>> band = ident.fit_tf(data, 1, 0, n_spread=0).response_band(n_samples=100)
        >>> band.t.size, round(float(band.t[-1]), 2), round(float(band.step[-1]), 1)
        (100, 4.95, 2.0)
        >>> bool(0 < band.step_std[-1] < 0.05)
        True
        """
        idf = self.identifiability
        if idf is None or idf.rank < idf.params.size:
            return None
        k = self.n_poles + self.n_zeros + 1
        ns = 2 * (self.n_est + self.n_val) if n_samples is None else int(n_samples)
        return response_band(np.asarray(self.num), np.asarray(self.den), idf.cov[:k, :k], self.dt, ns)

    def simulate(
        self, u: ArrayLike, *, initial_condition: Literal["model", "zero"] = "model"
    ) -> FloatArray:
        """Simulated output for input samples ``u`` at this model's ``dt``.

        Exact for an input held constant between samples, including the input
        delay (:func:`simulate_model`).

        Parameters
        ----------
        u : array_like
            Input samples at the model's sample time ``dt`` (s), zero before the
            first one; flattened.
        initial_condition : {"model", "zero"}
            ``"model"`` adds this model's free response (``free_ic``), which is right
            when ``u`` starts at the first estimation sample; ``"zero"`` starts at
            rest.  The two agree for a model fitted with ``initial_condition="zero"``.

        Returns
        -------
        ndarray
            Output samples at ``k*dt``, one per input sample, in the unit of the
            fitted output.

        Raises
        ------
        ValueError
            If ``initial_condition`` is not one of the two choices.

        Examples
        --------
        >>> import numpy as np
        >>> from aiactl import ident
        >>> u = ident.step_signal(100, 0.05)
        >>> data = ident.make_data(lambda v: ident.simulate_tf([2.0], [1.0, 1.0], v, 0.05), u, 0.05)
        >>> model = ident.fit_tf(data, 1, 0, n_spread=0)
        >>> np.round(model.simulate(np.ones(4)), 4).tolist()   # 2 (1 - exp(-t))
        [0.0, 0.0975, 0.1903, 0.2786]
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
        """Plant TOML (``[plant]`` type "tf") with identification provenance.

        The text can be saved as a plant file of the simulator, the tuner and the CLI.
        A ``[plant.identification]`` table records the data source, method, fits,
        order, sample time, split and warnings (the warnings also as comments); a fitted input
        delay is the plant's transport delay (``delay``, s).

        Parameters
        ----------
        name : str
            Plant name written to ``name``.
        input_unit, output_unit : str
            Units of the plant's input and output, written to the TOML as they are
            (the model is in the units of the fitted data).

        Returns
        -------
        str
            The TOML document, ending with a newline.

        Examples
        --------
        >>> from aiactl import ident
        >>> u = ident.step_signal(100, 0.05)
        >>> data = ident.make_data(lambda v: ident.simulate_tf([2.0], [1.0, 1.0], v, 0.05), u, 0.05)
        >>> text = ident.fit_tf(data, 1, 0, n_spread=0).to_toml(name="valve", output_unit="mm")
        >>> print(text)  # doctest: +ELLIPSIS
        # Plant identified by aiactl.ident (continuous-time output-error fit).
        [plant]
        type = "tf"
        name = "valve"
        num = [...]
        den = [1.0, ...]
        input_unit = "command"
        output_unit = "mm"
        <BLANKLINE>
        [plant.identification]
        data = "simulated"
        ...
        stable = true
        warnings = []
        <BLANKLINE>
        """
        lines = [
            "# Plant identified by aiactl.ident (continuous-time output-error fit).",
        ]
        for w in self.warnings:
            lines.append(f"# WARNING: {w}")
        lines += [
            "[plant]",
            'type = "tf"',
            f"name = {_toml_str(name)}",
            "num = [" + ", ".join(_fmt_float(c) for c in self.num) + "]",
            "den = [" + ", ".join(_fmt_float(c) for c in self.den) + "]",
            f"input_unit = {_toml_str(input_unit)}",
            f"output_unit = {_toml_str(output_unit)}",
        ] + ([f"delay = {_fmt_float(self.delay)}"] if self.delay > 0 else []) + [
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
        The estimator: :func:`fit_arx` or :func:`fit_oe`.
    fit_est, fit_val : float
        Simulation fit in percent on the estimation and validation samples
        (NaN when there is no validation data).
    cost : float
        Mean squared criterion on the estimation samples: one-step
        prediction error for ARX, output (simulation) error for OE.
    n_est, n_val : int
        Estimation and validation sample counts.
    source : str
        Data source (file path or description).
    warnings : tuple of str
        Anything the user must know (e.g. an unstable model).
    search : SearchReport or None
        The multi-start search of an OE fit (None for ARX).

    Examples
    --------
    >>> from aiactl import ident
    >>> u = ident.prbs_signal(200, 0.05, order=5, clock_period=2)
    >>> data = ident.make_data(lambda v: ident.simulate_tf([2], [1, 1], v, 0.05), u, 0.05, noise_std=0.01, seed=1)
    >>> m = ident.fit_arx(data, na=1, nb=1)
    >>> m.kind, m.nk, m.a.round(3).tolist(), m.b.round(3).tolist()
    ('arx', 1, [1.0, -0.951], [0.0, 0.098])
    >>> m.stable, round(m.dc_gain, 2), m.poles.real.round(3).tolist()
    (True, 2.01, [0.951])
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
    search: SearchReport | None = None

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
        """Static gain ``B(1)/A(1)``.

        For a pole at ``z = 1`` (``A(1) = 0`` exactly) the gain is infinite, signed like the
        ramp term of the step response: ``A(q^-1) = (1 - q^-1)^k C(q^-1)`` gives a term
        ``B(1)/C(1) t^k/k!``, so ``+inf`` or ``-inf`` by the sign of ``B(1)/C(1)`` (the
        direction the response drifts when the other poles are stable); NaN when ``B(1)``
        is 0 too.

        Examples
        --------
        >>> from aiactl.ident import DiscreteModel
        >>> def m(b, a):
        ...     return DiscreteModel(a, b, 1, 0.01, "arx", 100.0, 100.0, 0.0, 1, 0)
        >>> m([0.0, 0.5], [1.0, -0.5]).dc_gain, m([0.0, 0.5], [1.0, -1.0]).dc_gain, m([0.0, -0.5], [1.0, -1.0]).dc_gain
        (1.0, inf, -inf)
        """
        a = np.asarray(self.a, dtype=float)
        s = float(np.sum(a))
        if s != 0.0:
            return float(np.sum(self.b)) / s
        return _static_gain(float(np.sum(self.b)), a, at_one=True)

    def simulate(self, u: ArrayLike) -> FloatArray:
        """Noise-free simulated output ``B(q)/A(q) u`` from rest (:func:`discrete_sim`).

        Parameters
        ----------
        u : array_like
            Input samples at the model's sample time ``dt``; flattened.

        Returns
        -------
        ndarray
            Output samples, one per input sample.

        Examples
        --------
        >>> import numpy as np
        >>> from aiactl.ident import DiscreteModel
        >>> m = DiscreteModel(a=np.array([1.0, -0.5]), b=np.array([0.0, 1.0]), nk=1, dt=0.1,
        ...                   kind="arx", fit_est=100.0, fit_val=100.0, cost=0.0, n_est=10, n_val=0)
        >>> m.simulate(np.ones(4)).tolist()   # y[k] = 0.5 y[k-1] + u[k-1]
        [0.0, 1.0, 1.5, 1.75]
        """
        return discrete_sim(self.b, self.a, u)

    def to_continuous(self) -> tuple[FloatArray, FloatArray, float]:
        """ZOH-equivalent continuous model ``(num, den, delay)``, see :func:`d2c`."""
        return d2c(self.b, self.a, self.dt)


def allpole_sos(theta: ArrayLike, n: int) -> FloatArray:
    """Second-order sections of ``1/F(q)`` for the factored ``F`` of :func:`_group_roots`
    coefficients (factors ``1 + alpha q^-1 + beta q^-2`` and ``1 + gamma q^-1``)."""
    th = np.asarray(theta, dtype=float)
    q = n // 2
    rows = [[1.0, 0.0, 0.0, 1.0, th[2 * i], th[2 * i + 1]] for i in range(q)]
    if n % 2:
        rows.append([1.0, 0.0, 0.0, 1.0, th[2 * q], 0.0])
    return np.asarray(rows, dtype=float).reshape(-1, 6)


def discrete_sim(b: ArrayLike, a: ArrayLike, u: ArrayLike) -> FloatArray:
    """``B(q)/A(q) u`` from rest, as an FIR filter followed by a cascade of all-pole sections.

    The cascade is built from the roots of ``A`` so that poles crowding near ``z = 1`` (fast
    sampling) do not lose the digits the expanded polynomial form of ``lfilter`` loses.

    Parameters
    ----------
    b : array_like
        Numerator in powers of ``q^-1`` (leading zeros are the input delay in samples).
    a : array_like
        Denominator in powers of ``q^-1``, ``a[0] != 0`` (both are divided by ``a[0]``).
    u : array_like
        Input samples; flattened.

    Returns
    -------
    ndarray
        Output samples, one per input sample; an unstable ``A`` gives growing (possibly
        inf or NaN) values, without a warning.

    Examples
    --------
    >>> import numpy as np
    >>> from aiactl.ident import discrete_sim
    >>> discrete_sim([0.0, 1.0], [1.0, -0.5], np.ones(5)).tolist()
    [0.0, 1.0, 1.5, 1.75, 1.875]
    """
    b_a = np.asarray(b, dtype=float).reshape(-1)
    a_a = np.asarray(a, dtype=float).reshape(-1)
    u_a = np.asarray(u, dtype=float).reshape(-1)
    with np.errstate(over="ignore", invalid="ignore"):
        v = lfilter(b_a / a_a[0], [1.0], u_a)
        n = a_a.size - 1
        if n < 1:
            return v
        sos = allpole_sos(_group_roots(np.roots(a_a / a_a[0])), n)
        return np.asarray(sosfilt(sos, v), dtype=float)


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

    Examples
    --------
    The ZOH discretisation of ``2/(s + 1)`` at 0.1 s is ``b = [0, 2 (1 - e^-0.1)]``,
    ``a = [1, -e^-0.1]``; d2c inverts it:

    >>> import numpy as np
    >>> from aiactl.ident import d2c
    >>> p = np.exp(-0.1)
    >>> num, den, delay = d2c([0.0, 2.0 * (1.0 - p)], [1.0, -p], 0.1)
    >>> num.round(9).tolist(), den.round(9).tolist(), delay
    ([2.0], [1.0, 1.0], 0.0)
    >>> d2c([0.0, 0.0, 0.0, 2.0 * (1.0 - p)], [1.0, -p], 0.1)[2]   # two extra samples of delay
    0.2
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


def _split_counts(data: IOData, n_est: int | None, *, need: int = 2, what: str = "the model"
                  ) -> tuple[int, int]:
    """``(n_est, n_val)``; a record too short for ``need`` estimation samples is refused with
    a message that says so (rather than one about the split)."""
    n = len(data)
    if n < need:
        raise DataError(f"the record has {n} samples, too few: {what} need at least {need} estimation samples "
                        f"(default split: the first 60 %, so at least {-(-need * 5 // 3)} samples in all)")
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


def fit_val_reason(y: FloatArray, yhat: FloatArray, ne: int) -> str:
    """Why the validation fit of :func:`_sim_fits` is undefined ("" when it is defined)."""
    yv = y[ne:]
    if yv.size == 0:
        return "no validation samples (n_est = all samples)"
    if yv.size < 2:
        return "only 1 validation sample"
    if np.ptp(yv) == 0:
        return "the validation output is constant, and fit % is normalised by its spread"
    if not np.all(np.isfinite(yhat[ne:])):
        return "the simulated validation output is not finite (unstable model)"
    return ""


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
        The record: the first ``n_est`` samples estimate, the rest validate.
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
        ``kind = "arx"``; ``cost`` is the one-step prediction MSE; the fits are
        simulation fits.  An unstable model carries a warning.

    Raises
    ------
    ValueError
        If an order is not a non-negative integer, or ``na < 1`` or ``nb < 1``.
    DataError
        If ``n_est`` is not in ``2..len(data)`` or the estimation samples are too
        few for the order.

    Examples
    --------
    ``2/(s + 1)`` sampled at 0.05 s is ``0.0975 q^-1 / (1 - 0.951 q^-1)``:

    >>> from aiactl import ident
    >>> u = ident.prbs_signal(200, 0.05, order=5, clock_period=2)
    >>> data = ident.make_data(lambda v: ident.simulate_tf([2], [1, 1], v, 0.05), u, 0.05, noise_std=0.01, seed=1)
    >>> m = ident.fit_arx(data, na=1, nb=1, nk=1)
    >>> m.a.round(3).tolist(), m.b.round(3).tolist(), round(m.fit_val)
    ([1.0, -0.951], [0.0, 0.098], 96)
    >>> num, den, delay = m.to_continuous()
    >>> num.round(1).tolist(), den.round(1).tolist(), delay
    ([2.0], [1.0, 1.0], 0.0)
    """
    _check_orders(na=na, nb=nb, nk=nk)
    if na < 1 or nb < 1:
        raise ValueError(f"need na >= 1 and nb >= 1, got na={na}, nb={nb}")
    ne, nv = _split_counts(data, n_est)
    a, b, cost = _arx_ls(data.u[:ne], data.y[:ne], na, nb, nk)
    yhat = discrete_sim(b, a, data.u)
    fe, fv = _sim_fits(data.y, yhat, ne)
    m = DiscreteModel(_readonly(a), _readonly(b), nk, data.dt, "arx", fe, fv, cost, ne, nv, data.source)
    warns = [] if m.stable else [
        f"ARX model is unstable: poles {np.round(m.poles, 6).tolist()} are on or outside the unit circle"
    ]
    return DiscreteModel(m.a, m.b, nk, data.dt, "arx", fe, fv, cost, ne, nv, data.source, tuple(warns))
