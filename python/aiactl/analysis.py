"""Loop analysis on python-control: the frozen open loop, its margins and its Bode data.

The open loop is L = C G with the controller's gains frozen (an adaptive
controller at its initial gains, or at the gains it had at ``t_freeze`` in a
step response through the C core).  With ``dt`` the loop is the sampled one the
C core runs: the plant discretised by zero-order hold, the integral by the
rectangle rule including the current sample (Ki dt z / (z - 1)) and the
derivative as the backward difference through the first-order filter of the
core (``docs/core.md``); without ``dt`` it is the continuous loop.

Needs python-control (``pip install control``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import ConfigError

__all__ = ["Margins", "frozen_loop", "margins", "bode_data"]


def _control() -> Any:
    try:
        import control
    except ImportError:  # pragma: no cover - python-control is in the test and bench extras
        raise ConfigError("loop analysis needs python-control: pip install control") from None
    return control


@dataclass(frozen=True)
class Margins:
    """Stability margins of the frozen loop L = C G.

    Attributes
    ----------
    gm : float
        Gain margin, a factor (``inf``: the phase never crosses -180 degrees).
    pm : float
        Phase margin, degrees.
    wcg, wcp : float
        Phase crossover (where gm is read) and gain crossover (where pm is read), rad/s.
    delay_margin : float
        Extra loop delay that makes the loop unstable, s (pm / wcp).
    ms, mt : float
        Peaks of the sensitivity |1 / (1 + L)| and of the complementary sensitivity |L / (1 + L)|.
    bandwidth : float
        Frequency where |T| first falls 3 dB below its value at low frequency, rad/s.
    """

    gm: float
    pm: float
    wcg: float
    wcp: float
    delay_margin: float
    ms: float
    mt: float
    bandwidth: float


def _plant_tf(plant: Any) -> Any:
    control = _control()
    if hasattr(plant, "num") and hasattr(plant, "den"):
        return control.tf(list(plant.num), list(plant.den))
    if hasattr(plant, "A") and hasattr(plant, "B"):
        A, B, C, D = plant.matrices()
        return control.ss2tf(control.ss(A, np.reshape(B, (-1, 1)), np.reshape(C, (1, -1)), [[D]]))
    raise ConfigError(f"loop analysis needs a linear plant (transfer function or state space), got "
                      f"{getattr(plant, 'name', type(plant).__name__)}")


def _gains(plant: Any, controller: Any, dt: float | None, t_freeze: float | None) -> tuple[float, float, float]:
    kp, ki = float(controller.kp), float(controller.ki)
    kd = float(getattr(controller, "kd", 0.0)) if controller.is_pid else 0.0
    if t_freeze is None:
        return kp, ki, kd
    from .simulate import simulate
    step = dt or 1e-3
    resp = simulate(plant, controller, 100.0, t_end=max(float(t_freeze), step), dt=step, hunting=False)
    k = int(np.searchsorted(resp.t, float(t_freeze) - 1e-9 * step))
    k = min(k, resp.t.size - 1)
    return float(resp.kp[k]), float(resp.ki[k]), float(resp.kd[k])


def _loop(plant: Any, controller: Any, dt: float | None, t_freeze: float | None, *, as_ss: bool) -> Any:
    control = _control()
    kp, ki, kd = _gains(plant, controller, dt, t_freeze)
    G = _plant_tf(plant)
    tau = float(getattr(controller, "d_filter_tau", 0.0)) if kd else 0.0
    n = float(getattr(controller, "d_filter_n", 0.0)) if kd else 0.0
    if kd and tau == 0.0 and n > 0 and kp != 0:
        tau = kd / (kp * n)
    if dt is None:
        s = control.tf("s")
        C = kp + ki / s
        if kd:
            C = C + kd * s / (tau * s + 1)
        return control.ss(C) * control.ss(G) if as_ss else C * G
    dt = float(dt)
    if not (math.isfinite(dt) and dt > 0):
        raise ConfigError(f"dt must be finite and > 0, got {dt}")
    z = control.tf([1, 0], [1], dt)
    C = kp + ki * dt * z / (z - 1)
    if kd:
        C = C + kd * (z - 1) / ((tau + dt) * z - tau)
    if as_ss:  # the plant sampled in state space: exact ZOH, no polynomial in z near 1
        return control.ss(C) * control.sample_system(control.ss(G), dt, "zoh")
    return C * control.sample_system(G, dt, "zoh")


def frozen_loop(plant: Any, controller: Any, *, dt: float | None = None, t_freeze: float | None = None) -> Any:
    """The open loop L = C G with the controller's gains frozen.

    Parameters
    ----------
    plant : TransferFunction or StateSpace
        A linear plant.
    controller : PI | PID | AIA | NonlinearAIA
        Its kp, ki (kd for a PID structure) are used.
    dt : float, optional
        Sample period: the sampled loop the C core runs (default: the continuous loop).
    t_freeze : float, optional
        Freeze the gains where a step of 100 through the C core has them at this time
        (default: the initial gains).

    Returns
    -------
    control.TransferFunction

    Examples
    --------
    >>> from aiactl import PI, ipa_paper
    >>> L = frozen_loop(ipa_paper(), PI(kp=27, ki=3.5))
    >>> L.isctime()
    True
    """
    return _loop(plant, controller, dt, t_freeze, as_ss=False)


def _response(L: Any, w: np.ndarray) -> np.ndarray:
    """L at the frequencies w (rad/s), on the unit circle for a sampled loop: one batched solve of
    (x I - A) X = B over every frequency (python-control's ``StateSpace.__call__`` solves them one by one)."""
    x = np.exp(1j * w * L.dt) if L.isdtime(strict=True) else 1j * w
    A, B, C, D = (np.asarray(m, dtype=float) for m in (L.A, L.B, L.C, L.D))
    n = A.shape[0]
    if n == 0:
        return np.full(w.shape, complex(D[0, 0]))
    M = x[:, None, None] * np.eye(n)[None] - A[None]
    X = np.linalg.solve(M, np.broadcast_to(B[None].astype(complex), (x.size, n, B.shape[1])))
    return (C[None] @ X)[:, 0, 0] + D[0, 0]


def _crossings(w: np.ndarray, f: np.ndarray, level: float) -> list[tuple[int, float]]:
    """(index, log-interpolated frequency) where f crosses `level` between two grid points."""
    out = []
    d = f - level
    for k in np.nonzero(np.sign(d[:-1]) * np.sign(d[1:]) < 0)[0]:
        a = d[k] / (d[k] - d[k + 1])
        out.append((int(k), float(np.exp(np.log(w[k]) + a * (np.log(w[k + 1]) - np.log(w[k]))))))
    return out


def _interp(w: np.ndarray, f: np.ndarray, at: float) -> float:
    return float(np.interp(np.log(at), np.log(w), f))


def _freqs(L: Any, omega: Any) -> np.ndarray:
    if omega is not None:
        return np.asarray(omega, dtype=float)
    hi = math.pi / L.dt if L.isdtime(strict=True) else 1e3
    return np.logspace(-3, math.log10(hi) - 1e-9, 2000)


def margins(plant: Any, controller: Any, *, dt: float | None = None, t_freeze: float | None = None) -> Margins:
    """Gain and phase margins, delay margin, sensitivity peaks and bandwidth of the frozen loop.

    Parameters
    ----------
    plant, controller, dt, t_freeze
        As for :func:`frozen_loop`.

    Returns
    -------
    Margins

    Examples
    --------
    >>> from aiactl import PI, ipa_paper
    >>> m = margins(ipa_paper(), PI(kp=27, ki=3.5))
    >>> bool(m.pm > 0)
    True
    """
    L = _loop(plant, controller, dt, t_freeze, as_ss=True)
    w = _freqs(L, None)
    resp = _response(L, w)
    mag, ph = np.abs(resp), np.degrees(np.unwrap(np.angle(resp)))
    pm, wcp = math.inf, math.nan                  # the smallest margin over the gain crossovers
    for _, wc in _crossings(w, np.log(mag), 0.0):
        p = (_interp(w, ph, wc) + 180.0) % 360.0
        p = p - 360.0 if p > 180.0 else p
        if abs(p) < abs(pm):
            pm, wcp = p, wc
    gm, wcg = math.inf, math.nan                  # the smallest over the phase crossovers (-180 - 360 k)
    for k in range(int(np.floor((ph.min() + 180.0) / 360.0)), int(np.ceil((ph.max() + 180.0) / 360.0)) + 1):
        for _, wc in _crossings(w, ph, -180.0 + 360.0 * k):
            g = 1.0 / math.exp(_interp(w, np.log(mag), wc))
            if g < gm:
                gm, wcg = g, wc
    S = 1.0 / (1.0 + resp)
    T = resp / (1.0 + resp)
    ms, mt = float(np.max(np.abs(S))), float(np.max(np.abs(T)))
    t0 = abs(T[0])
    below = np.nonzero(np.abs(T) < t0 / math.sqrt(2))[0]
    bw = float(w[below[0]]) if below.size else math.inf
    dm = math.radians(pm) / wcp if math.isfinite(pm) and wcp > 0 and pm > 0 else (0.0 if pm <= 0 else math.inf)
    return Margins(gm=gm, pm=pm, wcg=wcg, wcp=wcp, delay_margin=dm, ms=ms, mt=mt, bandwidth=bw)


def bode_data(plant: Any, controller: Any, omega: Any = None, *, dt: float | None = None,
              t_freeze: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bode data of the frozen loop: (omega rad/s, |L| as a factor, phase in degrees, unwrapped).

    Parameters
    ----------
    plant, controller, dt, t_freeze
        As for :func:`frozen_loop`.
    omega : array_like, optional
        Frequencies, rad/s (default 600 points from 1e-3 to 1e3 rad/s, or to Nyquist when sampled).

    Returns
    -------
    tuple of ndarray

    Examples
    --------
    >>> from aiactl import PI, ipa_paper
    >>> w, mag, ph = bode_data(ipa_paper(), PI(kp=27, ki=3.5), [0.1, 1.0])
    >>> mag.shape
    (2,)
    """
    L = _loop(plant, controller, dt, t_freeze, as_ss=True)
    w = _freqs(L, omega)
    resp = _response(L, w)
    return w, np.abs(resp), np.degrees(np.unwrap(np.angle(resp)))
