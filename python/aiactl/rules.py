"""Starting points for tuning: SIMC, AMIGO and Ziegler-Nichols rules, and relay autotuning.

A rule needs a simple model of the plant: a first-order plus dead time model
(FOPDT, ``K e^{-L s} / (T s + 1)``) or a second-order one (SOPDT,
``K e^{-L s} / ((T1 s + 1)(T2 s + 1))``), fitted by least squares to the step
response of the user's model (:func:`fit_fopdt`, :func:`fit_sopdt`) or to
measured step data (:func:`fit_step`); or the ultimate gain and period, from the
model's phase crossover (:func:`ultimate`) or from a relay experiment
(:func:`relay_autotune`, Åström-Hägglund: a relay with hysteresis closes the
loop, the limit cycle's amplitude and period give ``Ku = 4 d / (pi sqrt(a^2 -
eps^2))`` and ``Pu``).

Rules (gains in the parallel form ``kp + ki / s + kd s`` of aiactl's controllers):

- SIMC (Skogestad 2003), tau_c = L by default: PI on a FOPDT ``Kc = T / (K (tau_c + L))``,
  ``Ti = min(T, 4 (tau_c + L))``; PID on a SOPDT, series form with ``Td = T2``.
- AMIGO (Åström and Hägglund 2004): PI ``Kp = 0.15/K + (0.35 - L T / (L + T)^2) T / (K L)``,
  ``Ti = 0.35 L + 13 L T^2 / (T^2 + 12 L T + 7 L^2)``; PID ``Kp = (0.2 + 0.45 T / L) / K``,
  ``Ti = (0.4 L + 0.8 T) L / (L + 0.1 T)``, ``Td = 0.5 L T / (0.3 L + T)``.
- Ziegler-Nichols, frequency response: PI ``0.45 Ku, Ti = Pu / 1.2``; PID ``0.6 Ku, Ti = Pu / 2,
  Td = Pu / 8``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import ConfigError

__all__ = ["FOPDT", "SOPDT", "Gains", "RelayResult", "fit_step", "fit_fopdt", "fit_sopdt", "ultimate",
           "simc", "amigo", "ziegler_nichols", "relay_autotune", "rule_gains", "with_gains", "RULES"]

#: names accepted by :func:`rule_gains` (``aiactl tune --start``)
RULES = ("simc", "amigo", "zn", "relay")


@dataclass(frozen=True)
class FOPDT:
    """First order plus dead time, K e^{-L s} / (T s + 1).

    Parameters
    ----------
    K : float
        Static gain.
    T : float
        Time constant, s.
    L : float
        Dead time, s.

    Examples
    --------
    >>> simc(FOPDT(K=2.0, T=1.0, L=0.5)).kp
    0.5
    """

    K: float
    T: float
    L: float


@dataclass(frozen=True)
class SOPDT:
    """Second order plus dead time, K e^{-L s} / ((T1 s + 1)(T2 s + 1)).

    Parameters
    ----------
    K : float
        Static gain.
    T1, T2 : float
        Time constants, s, T1 >= T2 >= 0.
    L : float
        Dead time, s.

    Examples
    --------
    >>> g = simc(SOPDT(K=1.0, T1=2.0, T2=0.5, L=0.5))
    >>> g.kp, g.ki, g.kd
    (2.5, 1.0, 1.0)
    """

    K: float
    T1: float
    T2: float
    L: float


@dataclass(frozen=True)
class Gains:
    """Parallel-form gains of a rule: u = kp e + ki int e + kd de/dt.

    Parameters
    ----------
    kp, ki, kd : float
        Proportional, integral (1/s) and derivative (s) gains.
    rule : str
        The rule that gave them.

    Examples
    --------
    >>> Gains(2.0, 1.0, rule="simc").as_dict()
    {'kp': 2.0, 'ki': 1.0}
    """

    kp: float
    ki: float
    kd: float = 0.0
    rule: str = ""

    def as_dict(self) -> dict[str, float]:
        """kp, ki and, for a PID, kd."""
        return {"kp": self.kp, "ki": self.ki, **({"kd": self.kd} if self.kd else {})}


def _step_of(plant: Any, t_end: float | None = None, n: int = 1000) -> tuple[np.ndarray, np.ndarray]:
    from .plants import StateSpace, TransferFunction
    from .simulate import open_loop
    if not isinstance(plant, (TransferFunction, StateSpace)):
        raise ConfigError("a model rule needs a linear plant (TF/SS); for another plant use the relay "
                          "(aiactl tune --start relay)")
    p = np.asarray(plant.poles())
    if p.size and np.max(p.real) >= 0:
        raise ConfigError("the plant is not stable (a pole with Re >= 0): fit a model rule to a stable plant, "
                          "or use the relay")
    slow = 1.0 / np.min(np.abs(p.real)) if p.size else 1.0
    if t_end is None:
        t_end = 8 * slow + 2 * float(plant.delay)
    dt = t_end / n
    return np.arange(n + 1) * dt, open_loop(plant, np.ones(n + 1), dt)


def _fit(t: np.ndarray, y: np.ndarray, du: float, order: int) -> Any:
    from scipy.optimize import least_squares
    y = (np.asarray(y, dtype=float) - float(y[0])) / du
    t = np.asarray(t, dtype=float) - float(t[0])
    K0 = float(np.mean(y[-max(3, y.size // 20):]))
    if not (math.isfinite(K0) and K0 != 0):
        raise ConfigError("the step data show no response: cannot fit a model")
    frac = y / K0
    t63 = float(t[np.argmax(frac >= 0.632)]) if np.any(frac >= 0.632) else float(t[-1]) / 3
    L0 = float(t[np.argmax(frac >= 0.05)]) * 0.5 if np.any(frac >= 0.05) else 0.0
    T0 = max(t63 - L0, (t[1] - t[0]) * 2)

    def model(x: np.ndarray) -> np.ndarray:
        K, L = x[0], x[1]
        s = np.clip(t - L, 0.0, None)
        if order == 1:
            T = x[2]
            return K * (1 - np.exp(-s / T))
        T1, T2 = x[2], x[3]
        if abs(T1 - T2) < 1e-9 * T1:
            return K * (1 - (1 + s / T1) * np.exp(-s / T1))
        return K * (1 - (T1 * np.exp(-s / T1) - T2 * np.exp(-s / T2)) / (T1 - T2))

    x0 = [K0, L0, T0] if order == 1 else [K0, L0, T0 * 0.7, T0 * 0.3]
    lo = [-np.inf, 0.0, 1e-9] + ([1e-9] if order == 2 else [])
    res = least_squares(lambda x: model(x) - y, x0, bounds=(lo, np.inf), x_scale="jac")
    return res.x


def fit_step(t: Any, y: Any, du: float = 1.0, *, order: int = 1) -> FOPDT | SOPDT:
    """FOPDT (order 1) or SOPDT (order 2) fitted by least squares to step data.

    Parameters
    ----------
    t, y : array_like
        Times (s) and output samples of a step of size `du` applied at ``t[0]`` from rest at ``y[0]``.
    du : float
        Size of the input step.
    order : {1, 2}
        Model order.

    Returns
    -------
    FOPDT or SOPDT

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0, 10, 501)
    >>> y = 2 * (1 - np.exp(-np.clip(t - 0.5, 0, None) / 1.5))
    >>> m = fit_step(t, y)
    >>> round(m.K, 6), round(m.T, 6), round(m.L, 6)
    (2.0, 1.5, 0.5)
    """
    if order not in (1, 2):
        raise ConfigError(f"order must be 1 or 2, got {order!r}")
    x = _fit(np.asarray(t), np.asarray(y), float(du), order)
    if order == 1:
        return FOPDT(float(x[0]), float(x[2]), float(x[1]))
    T1, T2 = sorted((float(x[2]), float(x[3])), reverse=True)
    return SOPDT(float(x[0]), T1, T2, float(x[1]))


def fit_fopdt(plant: Any) -> FOPDT:
    """FOPDT fitted by least squares to the step response of a linear plant (its delay included).

    Parameters
    ----------
    plant : TransferFunction or StateSpace
        A stable linear plant.

    Returns
    -------
    FOPDT

    Examples
    --------
    >>> from aiactl import TransferFunction
    >>> m = fit_fopdt(TransferFunction([2.0], [1.5, 1.0], delay=0.3))
    >>> round(m.K, 4), round(m.T, 4), round(m.L, 4)
    (2.0, 1.5, 0.3)
    """
    t, y = _step_of(plant)
    m = fit_step(t, y, 1.0, order=1)
    assert isinstance(m, FOPDT)
    return m


def fit_sopdt(plant: Any) -> SOPDT:
    """SOPDT fitted by least squares to the step response of a linear plant (its delay included).

    Parameters
    ----------
    plant : TransferFunction or StateSpace
        A stable linear plant.

    Returns
    -------
    SOPDT

    Examples
    --------
    >>> from aiactl import TransferFunction
    >>> m = fit_sopdt(TransferFunction([3.0], [0.05, 0.6, 1.0], delay=0.08))
    >>> round(m.T1, 4), round(m.T2, 4), round(m.L, 4)
    (0.5, 0.1, 0.08)
    """
    t, y = _step_of(plant)
    m = fit_step(t, y, 1.0, order=2)
    assert isinstance(m, SOPDT)
    return m


def ultimate(plant: Any) -> tuple[float, float]:
    """(Ku, Pu): the gain that brings a proportional loop to the stability limit, and the period there.

    From the phase crossover of the plant (:func:`aiactl.analysis.margins` of ``kp = 1``).

    Parameters
    ----------
    plant : TransferFunction or StateSpace
        A linear plant whose phase crosses -180 deg.

    Returns
    -------
    ku, pu : float
        Ultimate gain and period (s).

    Examples
    --------
    >>> from aiactl import TransferFunction
    >>> ku, pu = ultimate(TransferFunction([1.0], [1.0, 3.0, 3.0, 1.0]))
    >>> round(ku, 9), round(pu, 6)
    (8.0, 3.627599)
    """
    from .analysis import margins
    from .controllers import PI
    m = margins(plant, PI(kp=1.0, ki=0.0))
    if not (math.isfinite(m.gm) and math.isfinite(m.wcg)):
        raise ConfigError("the plant's phase never crosses -180 deg: it has no ultimate gain (Ziegler-Nichols "
                          "needs one); use simc or amigo")
    return float(m.gm), 2 * math.pi / float(m.wcg)


def simc(model: FOPDT | SOPDT, tau_c: float | None = None) -> Gains:
    """SIMC rule (Skogestad 2003): PI for a FOPDT, PID (series, Td = T2) for a SOPDT.

    Parameters
    ----------
    model : FOPDT or SOPDT
    tau_c : float, optional
        Closed-loop time constant, s (default: the dead time L, the "tight" choice;
        a small positive value when L = 0).

    Examples
    --------
    >>> g = simc(FOPDT(K=1.0, T=1.0, L=1.0))
    >>> g.kp, g.ki
    (0.5, 0.5)
    """
    L = model.L
    tc = L if tau_c is None else float(tau_c)
    if tc <= 0:
        T = model.T if isinstance(model, FOPDT) else model.T1
        tc = 0.1 * T
    if isinstance(model, FOPDT):
        Kc = model.T / (model.K * (tc + L))
        Ti = min(model.T, 4 * (tc + L))
        return Gains(Kc, Kc / Ti, 0.0, "simc")
    Kc = model.T1 / (model.K * (tc + L))
    Ti = min(model.T1, 4 * (tc + L))
    Td = model.T2
    return Gains(Kc * (1 + Td / Ti), Kc / Ti, Kc * Td, "simc")


def amigo(model: FOPDT, pid: bool = False) -> Gains:
    """AMIGO rule (Åström and Hägglund 2004) for a FOPDT (L > 0), PI or PID.

    Parameters
    ----------
    model : FOPDT
        The model (L > 0).
    pid : bool
        PID gains instead of PI.

    Examples
    --------
    >>> g = amigo(FOPDT(K=1.0, T=1.0, L=1.0))
    >>> round(g.kp, 12), round(g.kp / g.ki, 12)
    (0.25, 1.0)
    """
    K, T, L = model.K, model.T, model.L
    if not L > 0:
        raise ConfigError("AMIGO needs a dead time L > 0 in the FOPDT model")
    if not pid:
        kp = 0.15 / K + (0.35 - L * T / (L + T) ** 2) * T / (K * L)
        Ti = 0.35 * L + 13 * L * T ** 2 / (T ** 2 + 12 * L * T + 7 * L ** 2)
        return Gains(kp, kp / Ti, 0.0, "amigo")
    kp = (0.2 + 0.45 * T / L) / K
    Ti = (0.4 * L + 0.8 * T) * L / (L + 0.1 * T)
    Td = 0.5 * L * T / (0.3 * L + T)
    return Gains(kp, kp / Ti, kp * Td, "amigo")


def ziegler_nichols(ku: float, pu: float, pid: bool = False) -> Gains:
    """Ziegler-Nichols frequency-response rule from the ultimate gain and period.

    Parameters
    ----------
    ku, pu : float
        Ultimate gain and period (s).
    pid : bool
        PID gains instead of PI.

    Examples
    --------
    >>> g = ziegler_nichols(10.0, 2.0)
    >>> round(g.kp, 12), round(g.ki, 12)
    (4.5, 2.7)
    """
    if pid:
        kp = 0.6 * ku
        return Gains(kp, kp / (pu / 2), kp * pu / 8, "zn")
    kp = 0.45 * ku
    return Gains(kp, kp / (pu / 1.2), 0.0, "zn")


@dataclass(frozen=True)
class RelayResult:
    """The limit cycle of a relay experiment.

    Attributes
    ----------
    ku, pu : float
        Ultimate gain estimate ``4 d / (pi sqrt(a^2 - eps^2))`` and the period, s.
    amplitude : float
        a, half the peak-to-peak of the output over the measured periods.
    periods : int
        Periods measured.
    t, y, u : ndarray
        The experiment's samples.

    Examples
    --------
    >>> from aiactl import TransferFunction
    >>> r = relay_autotune(TransferFunction([1.0], [1.0, 2.0, 1.0], delay=0.2), dt=0.01, t_end=30.0)
    >>> r.periods, r.y.size == r.t.size
    (4, True)
    """

    ku: float
    pu: float
    amplitude: float
    periods: int
    t: np.ndarray
    y: np.ndarray
    u: np.ndarray


def relay_autotune(plant: Any, *, d: float = 1.0, hysteresis: float = 0.0, setpoint: float | None = None,
                   bias: float = 0.0, dt: float = 0.001, t_end: float = 20.0, periods: int = 4,
                   substeps: int | None = None) -> RelayResult:
    """Relay feedback experiment (Åström-Hägglund) on any plant, run through the C plant model.

    The relay ``u = bias + d`` while ``e = r - y > hysteresis``, ``bias - d`` while
    ``e < -hysteresis``, unchanged between, closes the loop from rest; the last
    `periods` full periods of the limit cycle give Pu (mean time between upward
    crossings of e) and the amplitude a; ``Ku = 4 d / (pi sqrt(a^2 - eps^2))``.  On
    the pneumatic plant the relay is the valves: ``u = +-d`` opens charge or exhaust.

    Parameters
    ----------
    plant : TransferFunction, StateSpace or PneumaticPlant
    d : float
        Relay amplitude (command units).
    hysteresis : float
        eps, in output units (against noise).
    setpoint : float, optional
        r; default 0 for a linear plant (at rest at 0), mid-stroke for the pneumatic plant (at rest there).
    bias : float
        Command around which the relay switches.
    dt, t_end : float
        Sample period and longest experiment, s.
    periods : int
        Periods measured at the end.
    substeps : int, optional
        Plant sub-steps (default: the plant's own).

    Returns
    -------
    RelayResult

    Raises
    ------
    ConfigError
        When no limit cycle of `periods` + 2 periods appears within t_end.

    Examples
    --------
    >>> from aiactl import TransferFunction
    >>> r = relay_autotune(TransferFunction([1.0], [1.0, 3.0, 3.0, 1.0]), d=1.0, dt=0.01, t_end=40.0)
    >>> round(r.ku, 2), round(r.pu, 2)          # the exact ultimate point is 8, 3.63 s
    (7.71, 3.7)
    """
    from .simulate import _plant_struct, load
    core = load("double")
    sub = int(substeps or getattr(plant, "default_substeps", 1))
    if hasattr(plant, "c_plant"):  # the pneumatic plant: at rest at the set point (default mid-stroke)
        params = getattr(plant, "params", None)
        r = float(setpoint) if setpoint is not None else (0.5e3 * params.stroke if params is not None else 0.0)
        p, _ = _plant_struct(core, plant, dt, sub, r)
    else:
        r = 0.0 if setpoint is None else float(setpoint)
        p, _ = _plant_struct(core, plant, dt, sub, 0.0)
    n = int(round(t_end / dt)) + 1
    y = np.empty(n)
    u = np.empty(n)
    out = core.ffi.new("double *")
    lib = core.lib
    held = bias
    state = 1.0
    for k in range(n):
        lib.aia_plant_output(p, held, out)
        y[k] = out[0]
        e = r - y[k]
        if e > hysteresis:
            state = 1.0
        elif e < -hysteresis:
            state = -1.0
        u[k] = bias + state * d
        st = lib.aia_plant_advance(p, float(u[k]), dt)
        if st != 0 or not math.isfinite(y[k]):
            raise ConfigError(f"the relay experiment failed at t = {k * dt:g} s ({core.message(st)})")
        held = float(u[k])
    t = np.arange(n) * dt
    e = r - y
    up = np.nonzero((e[:-1] <= 0) & (e[1:] > 0))[0]
    if up.size < periods + 2:
        raise ConfigError(f"no relay limit cycle of {periods + 2} periods within t_end = {t_end:g} s "
                          f"({max(up.size - 1, 0)} seen); raise t_end or d")
    last = up[-(periods + 1):]
    pu = float(np.mean(np.diff(last))) * dt
    seg = y[last[0]:last[-1] + 1]
    a = 0.5 * float(np.max(seg) - np.min(seg))
    if not a > hysteresis:
        raise ConfigError(f"the relay's limit cycle (amplitude {a:g}) is within the hysteresis {hysteresis:g}")
    ku = 4 * d / (math.pi * math.sqrt(a * a - hysteresis * hysteresis))
    return RelayResult(ku, pu, a, periods, t, y, u)


def rule_gains(rule: str, plant: Any, *, pid: bool = False, **relay: Any) -> Gains:
    """The gains of a named rule on a plant (``aiactl tune --start``).

    Parameters
    ----------
    rule : {"simc", "amigo", "zn", "relay"}
        simc/amigo: a FOPDT (SOPDT for a SIMC PID) fitted to the model's step response;
        zn: the model's ultimate gain and period; relay: Ziegler-Nichols on the relay experiment
        (any plant).
    plant
        The plant (linear for simc, amigo and zn).
    pid : bool
        PID gains instead of PI.
    **relay
        Options of :func:`relay_autotune`.

    Returns
    -------
    Gains

    Examples
    --------
    >>> from aiactl import TransferFunction
    >>> round(rule_gains("zn", TransferFunction([1.0], [1.0, 3.0, 3.0, 1.0])).kp, 9)
    3.6
    """
    if rule == "simc":
        return simc(fit_sopdt(plant) if pid else fit_fopdt(plant))
    if rule == "amigo":
        return amigo(fit_fopdt(plant), pid)
    if rule == "zn":
        return ziegler_nichols(*ultimate(plant), pid=pid)
    if rule == "relay":
        r = relay_autotune(plant, **relay)
        g = ziegler_nichols(r.ku, r.pu, pid=pid)
        return Gains(g.kp, g.ki, g.kd, "relay")
    raise ConfigError(f"unknown rule {rule!r}; accepted: {', '.join(RULES)}")


def with_gains(controller: Any, kp: float, ki: float, kd: float = 0.0) -> Any:
    """`controller` with these initial gains (an adaptive law's bounds widened to hold them; kd kept
    out of a PI structure).

    Parameters
    ----------
    controller : PI, PID, AIA or NonlinearAIA
        The configuration.
    kp, ki, kd : float
        The gains.

    Returns
    -------
    ControllerConfig

    Examples
    --------
    >>> from aiactl import PI
    >>> with_gains(PI(), 2.0, 0.5).kp
    2.0
    """
    kw: dict[str, float] = {"kp": kp, "ki": ki}
    adaptive = hasattr(controller, "structure")
    if adaptive:
        for g, v in (("kp", kp), ("ki", ki)):
            kw[f"{g}_min"] = min(v, getattr(controller, f"{g}_min"))
            kw[f"{g}_max"] = max(v, getattr(controller, f"{g}_max"))
    if (adaptive and controller.structure == "pid") or (not adaptive and hasattr(controller, "kd")):
        kw["kd"] = kd
        if adaptive:
            kw.update(kd_min=min(kd, controller.kd_min), kd_max=max(kd, controller.kd_max))
    return controller.replace(**kw)
