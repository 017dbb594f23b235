"""Frequency-domain analysis of a loop with the controller's gains frozen, on python-control.

The open loop is ``L = C G``: ``G`` a linear plant of aiactl (its transport delay
included), ``C`` the controller with its gains frozen: the initial gains (the
configuration's ``kp``, ``ki``, ``kd``), or, for the adaptive laws, the gains
reached at a time ``t_freeze`` of a step run (or at its end, ``"final"``).

Continuous time (``dt=None``)::

    C(s) = kp + ki / s + kd s / (tau s + 1)

with ``tau`` the derivative filter (``d_filter_tau``, or ``kd / (kp N)`` for
``d_filter_n = N``).  Discrete time (``dt`` given) is the loop as the C core
runs it: the plant discretised by zero-order hold with its delay exact (whole
samples and the fraction by the modified z-transform, the direct term one
sample late, as in the simulator), and the controller's own discretisation
(rectangle-rule integral including the current sample, backward-Euler
derivative filter)::

    C(z) = kp + ki dt z / (z - 1) + kd (z - 1) / ((tau + dt) z - tau)

:func:`margins` gives the gain and phase margins with their frequencies
(python-control's ``stability_margins`` for a continuous loop without delay;
its definitions evaluated by root-finding on the exact frequency response for a
loop with a delay, ``e^{-j w tau}``, and for a sampled loop, ``L(e^{j w dt})``), the delay margin, the peak sensitivities Ms and
Mt and the closed-loop bandwidth.  :func:`frozen_loop` returns the loop as a
``control.TransferFunction`` (a continuous delay as a Pade approximant; a
discrete delay exactly, as ``z^-d``).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from .errors import ConfigError

__all__ = ["Margins", "frozen_gains", "frozen_loop", "margins", "bode_data", "frequency_response",
           "plot_bode", "plot_nyquist", "plot_sensitivity", "margins_table"]

#: order of the Pade approximant of a continuous delay in :func:`frozen_loop`
PADE_ORDER = 10


def _control() -> Any:
    try:
        import control
    except ImportError:  # pragma: no cover - a runtime dependency
        raise ConfigError("aiactl.analysis needs python-control: pip install 'control>=0.10'") from None
    return control


@dataclass(frozen=True)
class Margins:
    """Stability margins and loop shape figures of a frozen loop.

    Attributes
    ----------
    gm : float
        Gain margin, a factor (inf when the phase never crosses -180 deg); the
        crossing whose margin is closest to 1 (python-control's choice).
        Crossings where ``|L| < 1e-8`` (``GM_IGNORE``) are not counted.
    pm : float
        Phase margin, degrees (inf when ``|L|`` never crosses 1); the smallest in magnitude.
    wcg : float
        Frequency of the gain margin (phase crossover), rad/s (nan if none).
    wcp : float
        Frequency of the phase margin (gain crossover), rad/s (nan if none).
    delay_margin : float
        Extra loop delay that makes the loop unstable, s: the smallest
        ``pm_i / wcp_i`` over the gain crossovers (0 if a phase margin is
        negative, inf without crossover).
    ms : float
        Peak sensitivity ``max |1 / (1 + L)|``.
    mt : float
        Peak complementary sensitivity ``max |L / (1 + L)|``.
    bandwidth : float
        Closed-loop bandwidth, rad/s: the first frequency where ``|T|`` falls
        3 dB below ``|T(0)|`` (python-control's and MATLAB's ``bandwidth``; nan if it never does).

    Examples
    --------
    >>> m = Margins(gm=2.0, pm=45.0, wcg=3.0, wcp=1.0, delay_margin=0.785, ms=1.8, mt=1.3, bandwidth=1.6)
    >>> round(m.gm_db, 3), m.as_dict()["pm"]
    (6.021, 45.0)
    """

    gm: float
    pm: float
    wcg: float
    wcp: float
    delay_margin: float
    ms: float
    mt: float
    bandwidth: float

    @property
    def gm_db(self) -> float:
        """Gain margin in dB."""
        return 20 * math.log10(self.gm) if self.gm > 0 else -math.inf

    def as_dict(self) -> dict[str, float]:
        """The figures by name (``gm_db`` included)."""
        d = {k: float(getattr(self, k)) for k in ("gm", "pm", "wcg", "wcp", "delay_margin", "ms", "mt",
                                                  "bandwidth")}
        d["gm_db"] = self.gm_db
        return d


def _linear(plant: Any) -> Any:
    from .plants import StateSpace, TransferFunction, as_plant
    plant = as_plant(plant)
    if not isinstance(plant, (TransferFunction, StateSpace)):
        raise ConfigError(f"frequency analysis needs a linear plant (TF or SS), got {type(plant).__name__}; "
                          "identify a model of it first (aiactl identify) and analyse that")
    return plant


def frozen_gains(plant: Any, controller: Any, *, dt: float | None = None, t_freeze: Any = None,
                 reference: float = 100.0) -> tuple[float, float, float]:
    """The gains (kp, ki, kd) the analysis freezes.

    Parameters
    ----------
    plant, controller
        The loop; the plant is only simulated for an adaptive law frozen later than t = 0.
    dt : float, optional
        Control period of that run (default 0.001 s).
    t_freeze : None, float or {"initial", "final"}
        None or "initial": the configured gains; a time (s): the gains after the
        sample at that time of a step run to `reference`; "final": after the
        run's last sample (10 s).  Fixed-gain controllers ignore it.
    reference : float
        Step of that run (from 0).

    Returns
    -------
    kp, ki, kd : float
        kd is 0 for a PI structure.

    Examples
    --------
    >>> from aiactl import AIA, TransferFunction
    >>> frozen_gains(TransferFunction([1.0], [1.0, 1.0]), AIA(kp=0.5, ki=1.0))
    (0.5, 1.0, 0.0)
    """
    has_d = getattr(controller, "structure", "pid" if hasattr(controller, "kd") else "pi") == "pid"
    kp, ki = float(controller.kp), float(controller.ki)
    kd = float(getattr(controller, "kd", 0.0)) if has_d else 0.0
    adaptive = hasattr(controller, "structure")
    if not adaptive or t_freeze is None or t_freeze == "initial":
        return kp, ki, kd
    from .simulate import simulate
    h = 0.001 if dt is None else float(dt)
    if t_freeze == "final":
        t_end = 10.0
    else:
        try:
            t_end = float(t_freeze)
        except (TypeError, ValueError):
            raise ConfigError(f"t_freeze must be a time in s, 'initial' or 'final', got {t_freeze!r}") from None
        if not (math.isfinite(t_end) and t_end >= 0):
            raise ConfigError(f"t_freeze must be finite and >= 0 s, got {t_end}")
        if t_end == 0:
            return kp, ki, kd
    resp = simulate(plant, controller, reference, t_end=max(t_end, 2 * h), dt=h)
    k = min(resp.t.size - 1, int(round(t_end / h)))
    gains = float(resp.kp[k]), float(resp.ki[k]), float(resp.kd[k]) if has_d else 0.0
    if not all(math.isfinite(g) for g in gains):
        raise ConfigError(f"the gains at t_freeze = {t_freeze} are not finite (the step run to {reference:g} "
                          f"diverged at sample {int(resp.summary['diverged_at'])}); freeze them earlier "
                          "or at their initial values")
    return gains


def _tau(controller: Any, kp: float, kd: float) -> float:
    tau = float(getattr(controller, "d_filter_tau", 0.0) or 0.0)
    n = float(getattr(controller, "d_filter_n", 0.0) or 0.0)
    if n > 0 and kp != 0:
        tau = abs(kd / (kp * n))
    return tau


def _parts(plant: Any, controller: Any, dt: float | None, t_freeze: Any
           ) -> tuple[Any, float, float | None, Callable[[np.ndarray], np.ndarray] | None]:
    """(rational loop as a control.TransferFunction, continuous delay in s to apply exactly, dt,
    the rational part's frequency response or None).

    Discrete: the delay is whole samples z^-d times the fraction inside the rational part; the
    continuous delay returned is d dt (applied as e^{-j w d dt} = z^-d on the unit circle).  The
    frequency response of a sampled loop is evaluated from its state space and the controller's
    terms in delta = z - 1 (expm1, exact near z = 1), not from the transfer function's
    coefficients: at a short period those lose every digit near z = 1 (poles at 1 - p h).
    """
    ct = _control()
    G = _linear(plant)
    ss = G.as_state_space()
    kp, ki, kd = frozen_gains(G, controller, dt=dt, t_freeze=t_freeze)
    A, B, Cm, D = ss.matrices()
    if dt is None:
        Gr = ct.ss2tf(ct.ss(A, B.reshape(-1, 1), Cm.reshape(1, -1), [[D]]))
        s = ct.tf("s")
        C = ct.tf([kp], [1]) + ct.tf([ki], [1, 0])
        if kd:
            C = C + kd * s / (_tau(controller, kp, kd) * s + 1)
        return C * Gr, ss.delay, None, None
    h = float(dt)
    if not (math.isfinite(h) and h > 0):
        raise ConfigError(f"dt must be finite and > 0, got {dt}")
    Ad, Bd, _, _ = ss.discretize(h, 1)
    d, _m, Bn, Bo = ss.delay_parts(h, 1)
    n = Ad.shape[0]
    if Bn is None:
        Bn, Bo = Bd, np.zeros(n)
    # x_{k+1} = Ad x_k + Bn u_{k-d} + Bo u_{k-d-1};  y_k = C x_k + D u_{k-d-1}; state [x; u_{k-d-1}]
    Aa = np.zeros((n + 1, n + 1))
    Aa[:n, :n] = Ad
    Aa[:n, n] = Bo
    Ba = np.concatenate([Bn, [1.0]]).reshape(-1, 1)
    Ca = np.concatenate([Cm, [D]]).reshape(1, -1)
    Gr = ct.ss2tf(ct.ss(Aa, Ba, Ca, [[0.0]], h))
    z = ct.tf([1.0, 0.0], [1.0], h)
    C = kp + ki * h * z / (z - 1)
    tau = _tau(controller, kp, kd) if kd else 0.0
    if kd:
        C = C + kd * (z - 1) / ((tau + h) * z - tau)
    ImA = np.eye(n + 1) - Aa

    def ev(w: np.ndarray) -> np.ndarray:
        dz = np.expm1(1j * np.asarray(w, dtype=float) * h)  # z - 1 on the unit circle, exact near z = 1
        with np.errstate(all="ignore"):
            M = dz[:, None, None] * np.eye(n + 1)[None] + ImA[None]
            g = (Ca[None] @ np.linalg.solve(M, np.broadcast_to(Ba, (dz.size, n + 1, 1))))[:, 0, 0]
            c = kp + ki * h * (1.0 + dz) / dz
            if kd:
                c = c + kd * dz / (h + (tau + h) * dz)
        return np.asarray(c * g)
    return C * Gr, d * h, h, ev


def frozen_loop(plant: Any, controller: Any, *, dt: float | None = None, t_freeze: Any = None) -> Any:
    """The open loop L = C G with the controller's gains frozen.

    Parameters
    ----------
    plant : TransferFunction, StateSpace or python-control SISO system
        A linear plant (its ``delay`` included).
    controller : PI, PID, AIA or NonlinearAIA
        The controller; its derivative filter is kept.
    dt : float, optional
        None: continuous time; a period (s): the sampled loop as the C core runs it.
    t_freeze : None, float or {"initial", "final"}
        Where the gains of an adaptive law are frozen (see :func:`frozen_gains`).

    Returns
    -------
    control.TransferFunction
        Continuous: a delay as a Pade approximant of order ``PADE_ORDER``
        (:func:`margins` and :func:`bode_data` use the exact delay); discrete:
        exact, the whole samples as ``z^-d``.

    Examples
    --------
    >>> from aiactl import PI, TransferFunction
    >>> L = frozen_loop(TransferFunction([1.0], [1.0, 1.0]), PI(kp=2.0, ki=1.0))
    >>> [float(v) for v in L.num[0][0]], [float(v) for v in L.den[0][0]]
    ([2.0, 1.0], [1.0, 1.0, 0.0])
    """
    ct = _control()
    L, delay, h, _ev = _parts(plant, controller, dt, t_freeze)
    if delay == 0:
        return L
    if h is None:
        num, den = ct.pade(delay, PADE_ORDER)
        return L * ct.tf(num, den)
    d = int(round(delay / h))
    return L * ct.tf([1.0], [1.0] + [0.0] * d, h)


def _fr(L: Any, delay: float, h: float | None,
        ev: Callable[[np.ndarray], np.ndarray] | None = None) -> Callable[[np.ndarray], np.ndarray]:
    num = np.asarray(L.num[0][0], dtype=float)
    den = np.asarray(L.den[0][0], dtype=float)

    def f(w: np.ndarray) -> np.ndarray:
        w = np.atleast_1d(np.asarray(w, dtype=float))
        with np.errstate(all="ignore"):
            if ev is not None:
                return ev(w) * np.exp(-1j * w * delay)
            x = 1j * w if h is None else np.exp(1j * w * h)
            return np.polyval(num, x) / np.polyval(den, x) * np.exp(-1j * w * delay)
    return f


def _grid(L: Any, delay: float, h: float | None, n: int = 4000) -> np.ndarray:
    """Frequencies that cover the loop's dynamics (rad/s)."""
    roots = np.concatenate([np.roots(np.asarray(L.num[0][0], dtype=float)),
                            np.roots(np.asarray(L.den[0][0], dtype=float))])
    if h is not None:
        with np.errstate(all="ignore"):
            roots = np.log(roots[np.abs(roots) > 0].astype(complex)) / h
    mags = np.abs(roots[np.isfinite(roots)])
    mags = mags[mags > 1e-9]
    lo = (mags.min() if mags.size else 1.0) / 1e3
    hi = (mags.max() if mags.size else 1.0) * 1e3
    if delay > 0:
        hi = max(hi, 1e3 / delay)
        lo = min(lo, 1e-3 / delay)
    if h is not None:
        hi = math.pi / h
        lo = min(lo, hi / 1e6)
    return np.logspace(math.log10(lo), math.log10(hi), n)


def _roots(g: Callable[[np.ndarray], np.ndarray], w: np.ndarray, where: np.ndarray | None = None) -> list[float]:
    """The roots of g on the grid w (sign changes refined by brentq), only in the intervals where `where`."""
    from scipy.optimize import brentq
    v = g(w)
    change = np.sign(v[:-1]) * np.sign(v[1:]) < 0
    if where is not None:
        change &= where[:-1] | where[1:]
    out = []
    for i in np.nonzero(change)[0]:
        out.append(float(brentq(lambda x: float(g(np.array([x]))[0]), w[i], w[i + 1], xtol=1e-14, rtol=1e-13)))
    return out


def _peak(f: Callable[[np.ndarray], np.ndarray], w: np.ndarray) -> tuple[float, float]:
    """(max f, its frequency), the grid's best refined by a bounded search."""
    from scipy.optimize import minimize_scalar
    v = f(w)
    i = int(np.nanargmax(v))
    a, b = w[max(i - 1, 0)], w[min(i + 1, w.size - 1)]
    if a < b:
        res = minimize_scalar(lambda x: -float(f(np.array([x]))[0]), bounds=(a, b), method="bounded",
                              options={"xatol": 1e-12 * b})
        if -res.fun > v[i]:
            return float(-res.fun), float(res.x)
    return float(v[i]), float(w[i])


#: phase crossings where |L| is below this are ignored (a gain margin above 160 dB: the
#: asymptote of a loop whose phase tends to -180 deg, or a delay's phase wrapping where |L| is nil)
GM_IGNORE = 1e8


def _select(gms: np.ndarray, w180: np.ndarray, pms: np.ndarray, wc: np.ndarray) -> tuple[float, float, float, float]:
    """python-control's choice among the crossings: the gain margin closest to 1 (in log), the
    smallest phase margin in magnitude; phase crossings with a gain margin above GM_IGNORE dropped."""
    gms, w180 = np.asarray(gms, dtype=float), np.asarray(w180, dtype=float)
    keep = np.isfinite(gms) & (gms < GM_IGNORE)
    gms, w180 = gms[keep], w180[keep]
    gm, wcg = math.inf, math.nan
    if gms.size:
        i = int(np.argmin(np.abs(np.log(gms))))
        gm, wcg = float(gms[i]), float(w180[i])
    pm, wcp = math.inf, math.nan
    pms, wc = np.asarray(pms, dtype=float), np.asarray(wc, dtype=float)
    if pms.size:
        i = int(np.argmin(np.abs(pms)))
        pm, wcp = float(pms[i]), float(wc[i])
    return gm, pm, wcg, wcp


def _margins_exact(fr: Callable[[np.ndarray], np.ndarray], w: np.ndarray) -> tuple[float, float, float, float]:
    """gm, pm, wcg, wcp of the response fr by root-finding on w (python-control's definitions)."""
    v = fr(w)
    big = np.abs(v) * GM_IGNORE > 1.0
    # phase crossover: Im L = 0 with Re L < 0 (real-axis crossings, as python-control), |L| not nil
    w180 = [x for x in _roots(lambda x: np.imag(fr(x)), w, big) if np.real(fr(np.array([x]))[0]) <= 0]
    wc = _roots(lambda x: np.abs(fr(x)) - 1.0, w)
    gms = 1.0 / np.abs(fr(np.array(w180))) if w180 else np.array([])
    pms = np.remainder(np.angle(fr(np.array(wc)), deg=True), 360.0) - 180.0 if wc else np.array([])
    return _select(gms, np.array(w180), pms, np.array(wc))


def margins(plant: Any, controller: Any, *, dt: float | None = None, t_freeze: Any = None) -> Margins:
    """Margins and loop shape figures of the frozen loop (see :class:`Margins`).

    Parameters
    ----------
    plant, controller, dt, t_freeze
        As :func:`frozen_loop`.

    Returns
    -------
    Margins

    Examples
    --------
    >>> from aiactl import PI, TransferFunction
    >>> m = margins(TransferFunction([1.0], [1.0, 1.0]), PI(kp=2.0, ki=1.0))
    >>> round(m.pm, 3), m.gm, round(m.wcp, 4)
    (103.439, inf, 1.8174)
    """
    ct = _control()
    L, delay, h, ev = _parts(plant, controller, dt, t_freeze)
    fr = _fr(L, delay, h, ev)
    w = _grid(L, delay, h)
    gm = math.nan
    if delay == 0 and h is None:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            gms, pms, _sm, w180, wc, _ws = ct.stability_margins(L, returnall=True)
        gm, pm, wcg, wcp = _select(gms, w180, pms, wc)
        if caught:  # python-control fell back to its interpolated frequency-response method
            gm = math.nan
    if math.isnan(gm):
        gm, pm, wcg, wcp = _margins_exact(fr, w)
    # delay margin over every gain crossover
    wc = _roots(lambda x: np.abs(fr(x)) - 1.0, w)
    dm = math.inf
    for x in wc:
        p = float(np.remainder(np.angle(fr(np.array([x]))[0], deg=True), 360.0) - 180.0)
        dm = min(dm, max(p, 0.0) * math.pi / 180.0 / x)
    ms, _ = _peak(lambda x: 1.0 / np.abs(1.0 + fr(x)), w)
    mt, _ = _peak(lambda x: np.abs(fr(x) / (1.0 + fr(x))), w)
    t0 = _t_at_zero(L, h)
    bw = math.nan
    if math.isfinite(t0) and t0 > 0:
        roots = _roots(lambda x: np.abs(fr(x) / (1.0 + fr(x))) - t0 * 10 ** (-3 / 20), w)
        if roots:
            bw = roots[0]
    return Margins(gm=gm, pm=pm, wcg=wcg, wcp=wcp, delay_margin=dm, ms=ms, mt=mt, bandwidth=bw)


def _t_at_zero(L: Any, h: float | None) -> float:
    """``|T|`` at zero frequency (1 with an integrator in the loop)."""
    num = np.asarray(L.num[0][0], dtype=float)
    den = np.asarray(L.den[0][0], dtype=float)
    x = 0.0 if h is None else 1.0
    n0, d0 = np.polyval(num, x), np.polyval(den, x)
    if abs(d0) <= 1e-14 * max(np.max(np.abs(den)), 1e-300):
        return 1.0
    l0 = n0 / d0
    return float(abs(l0 / (1 + l0))) if l0 != -1 else math.inf


def frequency_response(plant: Any, controller: Any, omega: Any = None, *, dt: float | None = None,
                       t_freeze: Any = None) -> tuple[np.ndarray, np.ndarray]:
    """(omega, L(j omega)) of the frozen loop, the delay exact.

    Parameters
    ----------
    plant, controller, dt, t_freeze
        As :func:`frozen_loop`.
    omega : array_like, optional
        Frequencies, rad/s (default: 1000 points covering the loop's dynamics, up to pi/dt).

    Returns
    -------
    omega, L : ndarray
        Frequencies and the complex loop response there.

    Examples
    --------
    >>> from aiactl import PI, TransferFunction
    >>> w, L = frequency_response(TransferFunction([1.0], [1.0, 0.0], delay=0.5), PI(kp=1.0, ki=0.0), [1.0])
    >>> round(float(abs(L[0])), 12), round(float(np.angle(L[0], deg=True)), 6)
    (1.0, -118.64789)
    """
    L, delay, h, ev = _parts(plant, controller, dt, t_freeze)
    w = _grid(L, delay, h, 1000) if omega is None else np.asarray(omega, dtype=float).ravel()
    return w, _fr(L, delay, h, ev)(w)


def bode_data(plant: Any, controller: Any, omega: Any = None, *, dt: float | None = None,
              t_freeze: Any = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bode data of the frozen loop: (omega, magnitude, phase in degrees), the delay exact.

    Parameters
    ----------
    plant, controller, dt, t_freeze
        As :func:`frozen_loop`.
    omega : array_like, optional
        Frequencies, rad/s (default as :func:`frequency_response`).

    Returns
    -------
    omega, mag, phase_deg : ndarray
        ``|L|`` (absolute, not dB) and the unwrapped phase, degrees.

    Examples
    --------
    >>> from aiactl import PI, TransferFunction
    >>> w, mag, ph = bode_data(TransferFunction([1.0], [1.0, 1.0]), PI(kp=1.0, ki=0.0), [1.0])
    >>> round(float(mag[0]), 6), round(float(ph[0]), 6)
    (0.707107, -45.0)
    """
    w, Lw = frequency_response(plant, controller, omega, dt=dt, t_freeze=t_freeze)
    return w, np.abs(Lw), np.degrees(np.unwrap(np.angle(Lw)))


def margins_table(m: Margins) -> str:
    """The margins as aligned text lines (``aiactl analyze``).

    Parameters
    ----------
    m : Margins
        The figures.

    Returns
    -------
    str
        One line per figure.

    Examples
    --------
    >>> print(margins_table(Margins(2.0, 45.0, 3.0, 1.0, 0.785, 1.8, 1.3, 1.6)).splitlines()[1])
    phase margin    45 deg at 1 rad/s
    """
    def f(v: float, unit: str = "") -> str:
        return ("inf" if math.isinf(v) else "nan" if math.isnan(v) else f"{v:.4g}") + unit
    rows = [("gain margin", f"{f(m.gm)} ({f(m.gm_db, ' dB')}) at {f(m.wcg, ' rad/s')}"),
            ("phase margin", f"{f(m.pm, ' deg')} at {f(m.wcp, ' rad/s')}"),
            ("delay margin", f(m.delay_margin, " s")),
            ("Ms (peak |S|)", f(m.ms)), ("Mt (peak |T|)", f(m.mt)),
            ("bandwidth", f(m.bandwidth, " rad/s"))]
    return "\n".join(f"{k:<15} {v}" for k, v in rows)


def _axes(path: Any, n: int = 1) -> tuple[Any, Any]:
    """A new figure: a pyplot one when it is not saved (shown by the caller), else a standalone one."""
    from .plotting import new_figure
    return new_figure(n, 1, figsize=(6.4, 3.2 * n), interactive=path is None)


def _plot_inputs(plant: Any, controller: Any, path: Any, dt: float | None, t_freeze: Any) -> tuple[Any, ...]:
    """(omega, L, margins, figure, axes) of a one-panel plot of the frozen loop."""
    w, Lw = frequency_response(plant, controller, dt=dt, t_freeze=t_freeze)
    m = margins(plant, controller, dt=dt, t_freeze=t_freeze)
    fig, ax = _axes(path, 1)
    return w, Lw, m, fig, ax


def _done(fig: Any, path: Any) -> Any:
    """The figure, saved to `path` if given."""
    from .plotting import save_figure
    if path is not None:
        save_figure(fig, path)
    return fig


def plot_bode(plant: Any, controller: Any, path: Any = None, *, dt: float | None = None,
              t_freeze: Any = None) -> Any:
    """Bode plot of the frozen loop with the margins marked; saved to `path` if given.

    Parameters
    ----------
    plant, controller
        The loop (as :func:`frozen_loop`).
    path : str or Path, optional
        The image to write (format from the suffix); None: a pyplot figure, not saved.
    dt, t_freeze
        As :func:`frozen_loop`.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> from aiactl import PI, TransferFunction
    >>> fig = plot_bode(TransferFunction([3.0], [0.05, 0.6, 1.0], delay=0.08), PI(kp=0.5, ki=2.0), "bode.png")
    >>> len(fig.axes) >= 1
    True
    """
    w, mag, ph = bode_data(plant, controller, dt=dt, t_freeze=t_freeze)
    m = margins(plant, controller, dt=dt, t_freeze=t_freeze)
    fig, (a1, a2) = _axes(path, 2)
    a1.semilogx(w, 20 * np.log10(mag))
    a1.axhline(0, color="0.6", lw=0.8)
    a1.set_ylabel("|L| (dB)")
    a2.semilogx(w, ph)
    a2.axhline(-180, color="0.6", lw=0.8)
    a2.set_ylabel("phase (deg)")
    a2.set_xlabel("frequency (rad/s)")
    if math.isfinite(m.wcp):
        a2.axvline(m.wcp, color="C1", ls="--", lw=0.8, label=f"PM {m.pm:.3g} deg")
    if math.isfinite(m.wcg):
        a1.axvline(m.wcg, color="C2", ls="--", lw=0.8, label=f"GM {m.gm_db:.3g} dB")
        a1.legend(loc="best")
    if math.isfinite(m.wcp):
        a2.legend(loc="best")
    a1.set_title("open loop L = C G (gains frozen)")
    return _done(fig, path)


def plot_nyquist(plant: Any, controller: Any, path: Any = None, *, dt: float | None = None,
                 t_freeze: Any = None) -> Any:
    """Nyquist plot of the frozen loop (positive frequencies and their mirror) with the Ms circle.

    Parameters
    ----------
    plant, controller
        The loop (as :func:`frozen_loop`).
    path : str or Path, optional
        The image to write (format from the suffix); None: a pyplot figure, not saved.
    dt, t_freeze
        As :func:`frozen_loop`.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> from aiactl import PI, TransferFunction
    >>> fig = plot_nyquist(TransferFunction([3.0], [0.05, 0.6, 1.0], delay=0.08), PI(kp=0.5, ki=2.0), "nyquist.png")
    >>> len(fig.axes) >= 1
    True
    """
    w, Lw, m, fig, ax = _plot_inputs(plant, controller, path, dt, t_freeze)
    keep = np.abs(Lw) < 20  # the integrator's branch to infinity is clipped
    ax.plot(Lw.real[keep], Lw.imag[keep], "C0")
    ax.plot(Lw.real[keep], -Lw.imag[keep], "C0", ls=":")
    ax.plot([-1], [0], "r+", ms=10)
    th = np.linspace(0, 2 * np.pi, 200)
    ax.plot(-1 + np.cos(th) / m.ms, np.sin(th) / m.ms, "C3", lw=0.8, label=f"1/Ms, Ms = {m.ms:.3g}")
    ax.set_xlim(-3, 1.5)
    ax.set_ylim(-2.5, 2.5)
    ax.set_aspect("equal")
    ax.set_xlabel("Re L")
    ax.set_ylabel("Im L")
    ax.legend(loc="best")
    return _done(fig, path)


def plot_sensitivity(plant: Any, controller: Any, path: Any = None, *, dt: float | None = None,
                     t_freeze: Any = None) -> Any:
    """``|S|`` and ``|T|`` of the frozen loop against frequency, the peaks Ms and Mt marked.

    Parameters
    ----------
    plant, controller
        The loop (as :func:`frozen_loop`).
    path : str or Path, optional
        The image to write (format from the suffix); None: a pyplot figure, not saved.
    dt, t_freeze
        As :func:`frozen_loop`.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> from aiactl import PI, TransferFunction
    >>> fig = plot_sensitivity(TransferFunction([3.0], [0.05, 0.6, 1.0], delay=0.08), PI(kp=0.5, ki=2.0), "sensitivity.png")
    >>> len(fig.axes) >= 1
    True
    """
    w, Lw, m, fig, ax = _plot_inputs(plant, controller, path, dt, t_freeze)
    with np.errstate(all="ignore"):
        ax.semilogx(w, 20 * np.log10(np.abs(1 / (1 + Lw))), label=f"|S|, Ms = {m.ms:.3g}")
        ax.semilogx(w, 20 * np.log10(np.abs(Lw / (1 + Lw))), label=f"|T|, Mt = {m.mt:.3g}")
    ax.axhline(0, color="0.6", lw=0.8)
    ax.set_xlabel("frequency (rad/s)")
    ax.set_ylabel("dB")
    ax.legend(loc="best")
    return _done(fig, path)
