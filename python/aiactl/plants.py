"""Plants: SISO transfer functions, state-space models and the paper's IPA model.

Linear plants are converted to state space and discretised exactly with a
zero-order hold (matrix exponential of the augmented matrix) at the plant
sub-step ``h = dt / substeps``; the C core then advances them exactly for a
piecewise-constant input.
"""

from __future__ import annotations

import functools
import math
import warnings
from dataclasses import dataclass, field
from typing import Any, Union

import numpy as np

from ._toml import dumps
from .errors import ConfigError

__all__ = [
    "TransferFunction",
    "StateSpace",
    "LinearPlant",
    "ipa_paper",
    "PRESETS",
    "plant_to_toml",
    "as_plant",
]


def _coeffs(values: Any, what: str, source: str | None) -> tuple[float, ...]:
    try:
        arr = np.atleast_1d(np.asarray(values, dtype=float))
    except (TypeError, ValueError):
        raise ConfigError(f"{what} must be a list of numbers, got {values!r}", source) from None
    if arr.ndim != 1 or arr.size == 0:
        raise ConfigError(f"{what} must be a non-empty list of numbers, got {values!r}", source)
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{what} has a non-finite coefficient: {arr.tolist()}", source)
    return tuple(float(v) for v in arr)


@dataclass(frozen=True)
class StateSpace:
    """Continuous-time SISO state-space model dx/dt = A x + B u, y = C x + D u.

    Parameters
    ----------
    A, B, C, D : array_like
        n x n, n, n and scalar; finite.
    name, input_unit, output_unit : str
        Labels used in reports and plots.
    source : str, optional
        Where the model came from (a file and table), named in error messages.
    delay : float
        Transport delay of the input, s (>= 0): the plant sees u(t - delay).
        Simulated exactly (whole samples plus the fraction by the modified
        z-transform, :meth:`delay_parts`), any length.

    Raises
    ------
    ConfigError
        For non-numeric or non-finite matrices, mismatched shapes or a
        negative or non-finite delay.

    Examples
    --------
    >>> G = StateSpace(A=[[-1.0]], B=[1.0], C=[2.0])
    >>> G.dc_gain(), G.order
    (2.0, 1)
    """

    A: tuple[tuple[float, ...], ...]
    B: tuple[float, ...]
    C: tuple[float, ...]
    D: float = 0.0
    name: str = "plant"
    input_unit: str = "command"
    output_unit: str = "mm"
    source: str | None = field(default=None, compare=False)
    delay: float = 0.0

    def __post_init__(self) -> None:
        src = self.source
        object.__setattr__(self, "delay", _delay_value(self.delay, src))
        try:
            A = np.asarray(self.A, dtype=float)
            B = np.asarray(self.B, dtype=float).reshape(-1)
            C = np.asarray(self.C, dtype=float).reshape(-1)
            D = float(np.asarray(self.D, dtype=float).reshape(()))
        except (TypeError, ValueError):
            raise ConfigError("A, B, C, D must be numeric (A a list of rows)", src) from None
        if A.ndim != 2 or A.shape[0] != A.shape[1] or A.shape[0] == 0:
            raise ConfigError(f"A must be a square n x n matrix with n >= 1, got shape {A.shape}", src)
        n = A.shape[0]
        if B.size != n or C.size != n:
            raise ConfigError(f"B and C must have n = {n} entries, got {B.size} and {C.size}", src)
        if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B)) and np.all(np.isfinite(C)) and math.isfinite(D)):
            raise ConfigError("A, B, C, D must be finite", src)
        object.__setattr__(self, "A", tuple(tuple(float(v) for v in row) for row in A))
        object.__setattr__(self, "B", tuple(float(v) for v in B))
        object.__setattr__(self, "C", tuple(float(v) for v in C))
        object.__setattr__(self, "D", D)

    @property
    def order(self) -> int:
        """State dimension n."""
        return len(self.B)

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """(A, B, C, D) as NumPy arrays (A n x n, B and C length n)."""
        return np.array(self.A), np.array(self.B), np.array(self.C), float(self.D)

    def as_state_space(self) -> "StateSpace":
        """This model."""
        return self

    def dc_gain(self) -> float:
        """Static gain -C A^-1 B + D (inf for a plant with an integrator)."""
        A, B, C, D = self.matrices()
        try:
            return float(-C @ np.linalg.solve(A, B) + D)
        except np.linalg.LinAlgError:
            return math.inf

    def poles(self) -> np.ndarray:
        """Eigenvalues of A."""
        return np.linalg.eigvals(np.array(self.A))

    def delay_parts(self, dt: float, substeps: int = 1) -> tuple[int, int, np.ndarray | None, np.ndarray | None]:
        """The transport delay as the C core takes it (``aia_lss_set_delay``).

        ``delay = d dt + m h + phi`` with ``h = dt / substeps``, ``0 <= phi < h``.

        Parameters
        ----------
        dt : float
            Control period, s (as :meth:`discretize`).
        substeps : int
            Plant sub-steps per control period (as :meth:`discretize`).

        Returns
        -------
        d, m : int
            Whole control samples and whole sub-steps of the delay.
        B_new, B_old : ndarray or None
            The split sub-step's input vectors of the newer and the older input
            (``Gamma(h - phi)`` and ``Bd - Gamma(h - phi)``, ``Gamma(t) = int_0^t e^{A s} ds B``),
            None when phi = 0.

        Examples
        --------
        >>> G = StateSpace(A=[[-1.0]], B=[1.0], C=[1.0], delay=0.025)
        >>> d, m, Bn, Bo = G.delay_parts(0.01)
        >>> d, m, round(float(Bn[0] + Bo[0]), 12) == round(1 - math.exp(-0.01), 12)
        (2, 0, True)
        """
        return _delay_parts(self.A, self.B, float(dt), int(substeps), self.delay)

    def discretize(self, dt: float, substeps: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """Exact ZOH discretisation at h = dt / substeps (without the delay: see :meth:`delay_parts`).

        Parameters
        ----------
        dt : float
            Control period, s.
        substeps : int
            Plant sub-steps per control period.

        Returns
        -------
        Ad, Bd, C, D
            x[j+1] = Ad x[j] + Bd u, y = C x + D u.
        """
        return _zoh(self, float(dt), int(substeps))


#: theta_m of Al-Mohy and Higham (2009), Table 3.1: the largest eta for which the degree-m Padé
#: approximant of exp is accurate to double's unit roundoff.
_EXPM_THETA = {3: 1.495585217958292e-2, 5: 2.539398330063230e-1, 7: 9.504178996162932e-1,
               9: 2.097847961257068e0, 13: 4.25}
_EXPM_PADE = {
    3: (120.0, 60.0, 12.0, 1.0),
    5: (30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0),
    7: (17297280.0, 8648640.0, 1995840.0, 277200.0, 25200.0, 1512.0, 56.0, 1.0),
    9: (17643225600.0, 8821612800.0, 2075673600.0, 302702400.0, 30270240.0, 2162160.0, 110880.0, 3960.0,
        90.0, 1.0),
    13: (64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0, 129060195264000.0,
         10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0, 40840800.0, 960960.0, 16380.0, 182.0,
         1.0),
}


def _expm(A: np.ndarray) -> np.ndarray:
    """exp(A) of a small square matrix: scaling and squaring with a Padé approximant.

    A. H. Al-Mohy and N. J. Higham, "A new scaling and squaring algorithm for the matrix
    exponential", SIAM J. Matrix Anal. Appl. 31(3), 2009, Algorithm 5.1 (the algorithm of
    ``scipy.linalg.expm``), with the norms computed exactly (the matrices are small): the
    degree m in {3, 5, 7, 9, 13} and the scaling 2^-s from the norms of the powers of A,
    corrected by the backward-error bound ell; U and V from the even powers,
    (V - U) R = V + U, R squared s times.  The discretisations of the linear plants use it
    instead of SciPy's because importing scipy.linalg takes a quarter of a second, more than a
    batch of a thousand runs; the two agree to a few units of the last place on well-scaled
    plants (``tests/test_first_call.py`` compares both with an extended-precision reference).

    Parameters
    ----------
    A : ndarray
        Square matrix of finite values.

    Returns
    -------
    ndarray
        exp(A).
    """
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    if n == 1:
        return np.exp(A)
    eye = np.eye(n)
    A2 = A @ A
    A4 = A2 @ A2
    A6 = A4 @ A2
    d4, d6 = _norm1(A4) ** 0.25, _norm1(A6) ** (1 / 6)
    eta1 = max(d4, d6)
    absA = np.abs(A)
    for m in (3, 5):
        if eta1 <= _EXPM_THETA[m] and _expm_ell(absA, m) == 0:
            return _pade(A, [eye, A2, A4, A6], m)
    A8 = A4 @ A4
    d8 = _norm1(A8) ** 0.125
    eta3 = max(d6, d8)
    for m in (7, 9):
        if eta3 <= _EXPM_THETA[m] and _expm_ell(absA, m) == 0:
            return _pade(A, [eye, A2, A4, A6, A8], m)
    d10 = _norm1(A4 @ A6) ** 0.1
    eta5 = min(eta3, max(d8, d10))
    if not math.isfinite(eta5):  # the powers overflowed: exp(A) is beyond double (reported by the caller)
        return np.full_like(A, math.nan)
    s = max(0, int(math.ceil(math.log2(eta5 / _EXPM_THETA[13])))) if eta5 > 0 else 0
    s += _expm_ell(absA / 2.0 ** s, 13)
    if s:
        A, A2, A4, A6 = A / 2.0 ** s, A2 / 4.0 ** s, A4 / 16.0 ** s, A6 / 64.0 ** s
    b = _EXPM_PADE[13]
    U = A @ (A6 @ (b[13] * A6 + b[11] * A4 + b[9] * A2) + b[7] * A6 + b[5] * A4 + b[3] * A2 + b[1] * eye)
    V = A6 @ (b[12] * A6 + b[10] * A4 + b[8] * A2) + b[6] * A6 + b[4] * A4 + b[2] * A2 + b[0] * eye
    R = _pade_solve(U, V)
    for _ in range(s):
        R = R @ R
    return R


def _norm1(A: np.ndarray) -> float:
    return float(np.max(np.sum(np.abs(A), axis=0)))


def _expm_ell(absA: np.ndarray, m: int) -> int:
    """Al-Mohy and Higham's ell(A, m): the extra squarings the backward-error bound of degree m asks for."""
    p = 2 * m + 1
    c = math.factorial(m) ** 2 / (math.factorial(2 * m) * math.factorial(p))  # |c_{2m+1}|
    v = np.ones(absA.shape[0])
    for _ in range(p):  # ||(|A|)^p||_1 of a non-negative matrix: the largest column sum
        v = v @ absA
    nrm = _norm1(absA)
    if nrm == 0.0:
        return 0
    alpha = c * float(np.max(v)) / nrm
    if alpha <= 0.0:
        return 0
    return max(0, int(math.ceil(math.log2(alpha / 2.0 ** -53) / (2 * m))))


def _pade(A: np.ndarray, powers: list[np.ndarray], m: int) -> np.ndarray:
    """The [m/m] Padé approximant of exp(A) from the even powers I, A^2, A^4, ..."""
    b = _EXPM_PADE[m]
    U = A @ np.sum([b[2 * k + 1] * powers[k] for k in range(m // 2 + 1)], axis=0)
    V = np.sum([b[2 * k] * powers[k] for k in range(m // 2 + 1)], axis=0)
    return _pade_solve(U, V)


def _pade_solve(U: np.ndarray, V: np.ndarray) -> np.ndarray:
    """R of (V - U) R = V + U; NaN when V - U is singular (an overflowed input: reported by the caller)."""
    try:
        return np.linalg.solve(V - U, V + U)
    except np.linalg.LinAlgError:
        return np.full_like(U, math.nan)


@functools.lru_cache(maxsize=256)
def _zoh_cached(A: tuple, B: tuple, dt: float, substeps: int) -> tuple[np.ndarray, np.ndarray]:
    A_ = np.array(A)
    B_ = np.array(B)
    n = A_.shape[0]
    h = dt / substeps
    M = np.zeros((n + 1, n + 1))
    with np.errstate(all="ignore"):
        M[:n, :n] = A_ * h
        M[:n, n] = B_ * h
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")  # overflow is reported below, in our words
        E = _expm(M) if np.all(np.isfinite(M)) else M
    Ad = E[:n, :n].copy()
    Bd = E[:n, n].copy()
    if not (np.all(np.isfinite(Ad)) and np.all(np.isfinite(Bd))):
        with np.errstate(all="ignore"):
            poles = np.linalg.eigvals(A_) if np.all(np.isfinite(A_)) else np.array([np.inf])
        fast = float(np.max(np.real(poles))) if poles.size and np.all(np.isfinite(poles)) else math.inf
        if fast * h > 700:
            why = (f"the largest pole real part is {fast:.4g} 1/s, so the state would grow by exp({fast * h:.4g}) "
                   "per sub-step: the plant is too unstable for this step; use a smaller dt or more substeps")
        else:
            mags = np.abs(np.concatenate([A_.ravel(), B_]))
            mags = mags[(mags > 0) & np.isfinite(mags)]
            span = math.log10(float(mags.max())) - math.log10(float(mags.min())) if mags.size else math.inf
            why = (f"the coefficients span {span:.0f} orders of magnitude and exp(A h) overflows in double: the "
                   "plant is too badly scaled; rescale its coefficients (or its time unit)")
        raise ConfigError(f"the plant cannot be discretised at the sub-step h = {h:g} s: {why}")
    Ad.setflags(write=False)
    Bd.setflags(write=False)
    return Ad, Bd


def _zoh(ss: StateSpace, dt: float, substeps: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    if not (math.isfinite(dt) and dt > 0):
        raise ConfigError(f"dt must be finite and > 0, got {dt}")
    if substeps < 1:
        raise ConfigError(f"substeps must be >= 1, got {substeps}")
    try:
        Ad, Bd = _zoh_cached(ss.A, ss.B, dt, substeps)
    except ConfigError as exc:
        raise ConfigError(str(exc), ss.source or f"plant {ss.name!r}") from None
    return Ad, Bd, np.array(ss.C), float(ss.D)


def _delay_value(v: Any, source: str | None) -> float:
    try:
        d = float(v)
    except (TypeError, ValueError):
        raise ConfigError(f"delay must be a number of seconds, got {v!r}", source) from None
    if not (math.isfinite(d) and d >= 0):
        raise ConfigError(f"delay must be finite and >= 0 s, got {d}", source)
    return d


def _whole(q: float) -> tuple[int, float]:
    """(floor q, q - floor q), a q within rounding of an integer taken as that integer."""
    n = round(q)
    if abs(q - n) <= 1e-9 * max(1.0, abs(q)):
        return int(n), 0.0
    f = math.floor(q)
    return int(f), q - f


@functools.lru_cache(maxsize=256)
def _delay_parts(A: tuple, B: tuple, dt: float, substeps: int,
                 delay: float) -> tuple[int, int, np.ndarray | None, np.ndarray | None]:
    if delay == 0.0:
        return 0, 0, None, None
    if not (math.isfinite(dt) and dt > 0) or substeps < 1:
        raise ConfigError(f"dt must be finite and > 0 and substeps >= 1, got {dt}, {substeps}")
    h = dt / substeps
    d, frac = _whole(delay / dt)
    m, phi_h = _whole(frac * substeps)
    if m >= substeps:  # frac within rounding of 1
        d, m, phi_h = d + 1, 0, 0.0
    if phi_h == 0.0:
        return d, m, None, None
    A_ = np.array(A)
    B_ = np.array(B)
    n = A_.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = A_ * (h * (1.0 - phi_h))
    M[:n, n] = B_ * (h * (1.0 - phi_h))
    Bn = _expm(M)[:n, n].copy()
    _, Bd = _zoh_cached(A, B, dt, substeps)
    Bo = Bd - Bn
    Bn.setflags(write=False)
    Bo.setflags(write=False)
    return d, m, Bn, Bo


@dataclass(frozen=True)
class TransferFunction:
    """Continuous-time SISO transfer function num(s)/den(s).

    Parameters
    ----------
    num, den : sequence of float
        Coefficients in descending powers of s.  Finite; the leading
        denominator coefficient must be non-zero and the function proper
        (deg num <= deg den).
    name, input_unit, output_unit : str
        Labels used in reports and plots.
    source : str, optional
        Where the model came from (a file and table), named in error messages.
    delay : float
        Transport delay, s (>= 0): G(s) = num(s)/den(s) e^{-delay s}, simulated
        exactly (see :meth:`StateSpace.delay_parts`).

    Raises
    ------
    ConfigError
        For non-finite coefficients, a zero leading denominator coefficient, a
        zero numerator, an improper function or a negative delay.

    Examples
    --------
    >>> G = TransferFunction([1.0], [1.0, 1.0])
    >>> G.dc_gain()
    1.0
    """

    num: tuple[float, ...]
    den: tuple[float, ...]
    name: str = "plant"
    input_unit: str = "command"
    output_unit: str = "mm"
    source: str | None = field(default=None, compare=False)
    delay: float = 0.0

    def __post_init__(self) -> None:
        src = self.source
        object.__setattr__(self, "delay", _delay_value(self.delay, src))
        num = list(_coeffs(self.num, "num", src))
        den = list(_coeffs(self.den, "den", src))
        if den[0] == 0.0:
            raise ConfigError(
                f"the leading denominator coefficient is zero (den = {den}); "
                "give den in descending powers of s starting with a non-zero coefficient",
                src,
            )
        while len(num) > 1 and num[0] == 0.0:
            num.pop(0)
        if all(v == 0.0 for v in num):
            raise ConfigError("num is identically zero: the plant would have no effect", src)
        if len(num) > len(den):
            raise ConfigError(
                f"improper transfer function: numerator degree {len(num) - 1} > "
                f"denominator degree {len(den) - 1}; a physical plant needs deg num <= deg den",
                src,
            )
        object.__setattr__(self, "num", tuple(num))
        object.__setattr__(self, "den", tuple(den))

    @property
    def order(self) -> int:
        """Denominator degree."""
        return len(self.den) - 1

    def as_state_space(self) -> StateSpace:
        """Controllable-canonical state-space realisation (order >= 1)."""
        return _tf2ss_cached(self.num, self.den, self.name, self.input_unit, self.output_unit, self.source,
                             self.delay)

    def _as_state_space(self) -> StateSpace:
        if self.order == 0:
            # a static gain: one decoupled stable state keeps the C plant's n >= 1
            k = self.num[-1] / self.den[0]
            return StateSpace(((-1.0,),), (0.0,), (0.0,), k, self.name, self.input_unit, self.output_unit,
                              source=self.source, delay=self.delay)
        with np.errstate(all="ignore"):
            # a realisation that overflows is refused below, in our words
            A, B, C, D = _tf2ss(self.num, self.den)
        if not all(np.all(np.isfinite(m)) for m in (A, B, C, D)):
            raise ConfigError(
                f"the transfer function is too badly scaled for a state-space realisation (den[0] = "
                f"{self.den[0]:g} against coefficients up to {max(map(abs, self.den)):g}: dividing by den[0] "
                "overflows); rescale num and den", self.source)
        return StateSpace(
            tuple(map(tuple, A)), tuple(B.ravel()), tuple(C.ravel()), float(D.ravel()[0]),
            self.name, self.input_unit, self.output_unit, source=self.source, delay=self.delay,
        )

    def dc_gain(self) -> float:
        """num(0)/den(0) (inf for a plant with an integrator)."""
        if self.den[-1] == 0.0:
            return math.inf
        return self.num[-1] / self.den[-1]

    def poles(self) -> np.ndarray:
        """Roots of den."""
        return np.roots(self.den)

    def zeros(self) -> np.ndarray:
        """Roots of num."""
        return np.roots(self.num)

    def discretize(self, dt: float, substeps: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """Exact ZOH discretisation of the state-space realisation at h = dt / substeps.

        Parameters
        ----------
        dt : float
            Control period, s.
        substeps : int
            Plant sub-steps per control period.

        Returns
        -------
        Ad, Bd, C, D
            x[j+1] = Ad x[j] + Bd u, y = C x + D u (see :meth:`StateSpace.discretize`).
        """
        return self.as_state_space().discretize(dt, substeps)

    def __str__(self) -> str:
        def poly(c: tuple[float, ...]) -> str:
            n = len(c) - 1
            terms = []
            for i, v in enumerate(c):
                p = n - i
                s = f"{v:.6g}" + ("" if p == 0 else (" s" if p == 1 else f" s^{p}"))
                terms.append(s)
            return " + ".join(terms).replace("+ -", "- ")
        text = f"({poly(self.num)}) / ({poly(self.den)})"
        return text + (f" exp(-{self.delay:.6g} s)" if self.delay else "")


def _tf2ss(num: tuple, den: tuple) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``scipy.signal.tf2ss`` of a SISO transfer function: the same operations, so the same bits
    (tests/test_batch_refs.py checks it against SciPy), without importing scipy.signal (seconds on a
    busy machine, in the first simulation of a process).

    Normalised by den[0]; leading numerator coefficients of magnitude <= 1e-14 are dropped (at least
    one is kept); controllable canonical form A = [-den[1:]; I 0], B = e_1, C = num[1:] - num[0] den[1:],
    D = num[0] (num padded to the length of den).
    """
    d = np.asarray(den, dtype=float)
    d = d[int(np.flatnonzero(d != 0)[0]):] if np.any(d != 0) else d
    n = np.asarray(num, dtype=float) / d[0]
    d = d / d[0]
    lead = 0
    while lead < n.size and abs(n[lead]) <= 1e-14:
        lead += 1
    n = n[min(lead, n.size - 1):]
    k = d.size
    n = np.concatenate((np.zeros(k - n.size), n))
    A = np.vstack((-d[1:][None, :], np.eye(k - 2, k - 1)))
    B = np.eye(k - 1, 1)
    C = (n[1:] - n[0] * d[1:])[None, :]
    return A, B, C, np.array([[n[0]]])


@functools.lru_cache(maxsize=256)
def _tf2ss_cached(num: tuple, den: tuple, name: str, iu: str, ou: str, source: str | None = None,
                  delay: float = 0.0) -> StateSpace:
    return TransferFunction(num, den, name, iu, ou, source=source, delay=delay)._as_state_space()


LinearPlant = Union[TransferFunction, StateSpace]


def as_plant(obj: Any) -> Any:
    """A plant of aiactl from ours or from a python-control SISO system (continuous time).

    Raises
    ------
    ConfigError
        For anything else, or a discrete-time / MIMO python-control system.
    """
    if isinstance(obj, (TransferFunction, StateSpace)) or hasattr(obj, "c_plant"):
        return obj
    if type(obj).__module__.split(".")[0] == "control":
        if getattr(obj, "dt", 0) not in (0, None):
            raise ConfigError("a discrete-time python-control system was given; aiactl discretises "
                              "the continuous model itself: pass the continuous-time system")
        if getattr(obj, "ninputs", 1) != 1 or getattr(obj, "noutputs", 1) != 1:
            raise ConfigError("only SISO python-control systems are supported")
        name = str(getattr(obj, "name", "plant") or "plant")
        if hasattr(obj, "A"):
            return StateSpace(np.asarray(obj.A, dtype=float), np.asarray(obj.B, dtype=float).ravel(),  # type: ignore[arg-type]
                              np.asarray(obj.C, dtype=float).ravel(), float(np.asarray(obj.D).ravel()[0]), name=name)  # type: ignore[arg-type]
        num, den = obj.num[0][0], obj.den[0][0]  # SISO: one polynomial each
        return TransferFunction(np.asarray(num, dtype=float).ravel(), np.asarray(den, dtype=float).ravel(), name=name)  # type: ignore[arg-type]
    raise ConfigError(f"unsupported plant {type(obj).__name__}: give a TransferFunction, StateSpace, "
                      "a python-control SISO system or a PneumaticPlant")


def ipa_paper() -> TransferFunction:
    """The paper's identified IPA model, Eq. (1).

    G(s) = (0.3149 s^2 + 3.325 s + 0.6925) / (s^3 + 5.793 s^2 + 2.241 s + 0.2154),
    identified with MATLAB's System Identification Toolbox from a step on the
    valve (2000 samples at 0.01 s, 1200 estimation / 800 validation, 91.84 %
    fit).  Input: valve command (the paper's units, here "command"); output:
    cylinder position in mm.  DC gain 3.215 mm per command unit; poles
    -5.384, -0.2465, -0.1623; zeros -10.35, -0.2125.

    Returns
    -------
    TransferFunction

    Examples
    --------
    >>> G = ipa_paper()
    >>> round(G.dc_gain(), 3), G.order
    (3.215, 3)
    """
    return TransferFunction(
        (0.3149, 3.325, 0.6925), (1.0, 5.793, 2.241, 0.2154),
        name="ipa-paper", input_unit="command", output_unit="mm",
    )


PRESETS: dict[str, Any] = {"ipa-paper": ipa_paper}


def plant_to_toml(plant: Any) -> str:
    """TOML text of a ``[plant]`` table that :func:`aiactl.plant_io.plant_from_toml` reads back."""
    t: dict[str, Any]
    if isinstance(plant, TransferFunction):
        t = {"type": "tf", "name": plant.name, "num": list(plant.num), "den": list(plant.den),
             "input_unit": plant.input_unit, "output_unit": plant.output_unit}
        if plant.delay:
            t["delay"] = plant.delay
    elif isinstance(plant, StateSpace):
        t = {"type": "ss", "name": plant.name, "A": [list(r) for r in plant.A], "B": list(plant.B),
             "C": list(plant.C), "D": plant.D, "input_unit": plant.input_unit, "output_unit": plant.output_unit}
        if plant.delay:
            t["delay"] = plant.delay
    elif hasattr(plant, "to_toml_table"):
        t = plant.to_toml_table()
    else:
        raise ConfigError(f"cannot write a plant of type {type(plant).__name__} as TOML")
    return dumps({"plant": t})
