"""Step-response metrics for closed-loop experiments.

The central function is :func:`step_metrics`. It takes a sampled response
``y(t)`` to a reference step from ``r_initial`` to ``r_final`` and returns
a frozen :class:`StepMetrics` record: overshoot, undershoot, rise time,
settling time, peak, steady-state error, the integral error criteria
(IAE, ISE, ITAE, ITSE) and control-effort figures.
:func:`metrics_table` formats several records as an aligned text table.

Conventions, in brief (``docs/metrics.md`` has the full definitions):

* The step happens at ``t[0]``. Every time metric is measured from ``t[0]``.
* ``delta = r_final - r_initial`` is the step size. Percentages and the
  settling band are relative to ``|delta|``, not to the final value. This
  differs from ``control.step_info`` (band relative to the final value)
  and from MATLAB ``stepinfo`` (band relative to the peak error).
* Crossing times (rise and settling) are interpolated linearly between
  samples. Integrals use the trapezoidal rule on the sample grid.
* A metric that cannot be defined is NaN, and ``StepMetrics.reasons`` says
  why. A diverged response makes every response metric NaN.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

__all__ = [
    "count_reversals",
    "DEFAULT_TABLE_FIELDS",
    "DIVERGENCE_FACTOR",
    "METRIC_FIELDS",
    "StepMetrics",
    "metrics_table",
    "step_metrics",
]

#: A response is declared diverged when ``|y - r_final|`` exceeds this many
#: step sizes anywhere (or when ``y`` holds a non-finite value).
DIVERGENCE_FACTOR: float = 1e3

#: Relative tolerance used to decide that ``u`` sits at a limit.
_SAT_RTOL: float = 1e-12

#: Names of the float-valued metric fields of :class:`StepMetrics`, in order.
METRIC_FIELDS: tuple[str, ...] = (
    "overshoot",
    "undershoot",
    "rise_time",
    "settling_time",
    "peak",
    "peak_time",
    "final_error",
    "ess_mean",
    "iae",
    "ise",
    "itae",
    "itse",
    "effort",
    "max_abs_u",
    "time_saturated",
    "final_value",
    "horizon",
    "hunt_pp",
    "hunt_mean_abs_e",
    "reversal_rate",
)

#: Columns printed by :func:`metrics_table` when ``fields`` is not given.
DEFAULT_TABLE_FIELDS: tuple[str, ...] = (
    "overshoot",
    "rise_time",
    "settling_time",
    "final_error",
    "ess_mean",
    "iae",
    "itae",
    "effort",
    "time_saturated",
)

_RESPONSE_FIELDS: tuple[str, ...] = tuple(f for f in METRIC_FIELDS if f != "horizon")
_U_FIELDS: tuple[str, ...] = ("effort", "max_abs_u", "time_saturated", "reversal_rate")

_NAN = math.nan


@dataclass(frozen=True)
class StepMetrics:
    """Metrics of one step response (see :func:`step_metrics`).

    All metric fields are floats; a field that cannot be defined is NaN and
    ``reasons[name]`` explains why. Times are in the unit of ``t`` and are
    measured from ``t[0]``; percentages are relative to ``|r_final - r_initial|``.

    Attributes
    ----------
    overshoot : float
        ``100 * max(sgn*(y - r_final)) / |delta|`` clipped at 0, in %.
    undershoot : float
        Largest excursion in the wrong direction, below the starting level
        ``y_initial``, in % of ``|delta|`` (0 if there is none).
    rise_time : float
        Time from the lower to the upper rise limit (default 10 % to 90 %),
        crossings interpolated linearly between samples.
    settling_time : float
        Time after which ``|y - r_final| <= settle_band*|delta|`` holds up
        to the last sample, interpolated at the last exit from the band.
    peak : float
        Extreme value of ``y`` in the step direction.
    peak_time : float
        Time of the first sample at which ``peak`` occurs.
    final_error : float
        ``|r_final - y[-1]|`` (the C summary's ``final_error``).
    ess_mean : float
        Time-average of ``|r - y|`` over the final window.
    iae, ise, itae, itse : float
        Integral of ``|e|``, ``e**2``, ``t*|e|``, ``t*e**2`` (trapezoidal
        rule, ``t`` measured from ``t[0]``).
    effort : float
        Integral of ``|u|`` (trapezoidal rule).
    max_abs_u : float
        ``max |u|``.
    time_saturated : float
        Total time during which ``u`` is at or beyond a limit.
    final_value : float
        ``y[-1]``.
    horizon : float
        ``t[-1] - t[0]``.
    hunt_pp : float
        Hunting amplitude: ``max(e) - min(e)`` over the final window
        (``ess_window``), peak to peak of the error.
    hunt_mean_abs_e : float
        Sample mean of ``|e|`` over the final window (``ess_mean`` is the
        trapezoidal time-average of the same samples).
    reversal_rate : float
        Command reversals per unit of time: the number of samples at which
        ``u[k] - u[k-1]`` is non-zero and of the other sign than the last
        non-zero difference before it, divided by ``horizon`` (valve wear).
    diverged : bool
        True when the response diverged; every response metric is then NaN.
    reasons : Mapping[str, str]
        Read-only map from the name of each NaN field to an explanation
        (``"diverged"`` is also a key when the response diverged).

    Notes
    -----
    Equality compares every field, so two records that contain NaN compare
    unequal (as ``nan != nan``); compare fields with
    ``numpy.testing.assert_allclose`` or ``math.isnan`` instead. The hash
    ignores ``reasons``.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0.0, 5.0, 501)
    >>> m = step_metrics(t, 1.0 - np.exp(-t), r_initial=0.0, r_final=1.0)
    >>> round(m.rise_time, 3), round(m.settling_time, 3), m.overshoot   # ln 9, ln 50
    (2.197, 3.912, 0.0)
    >>> m.reasons["time_saturated"]
    'no control signal u was given'
    """

    overshoot: float
    undershoot: float
    rise_time: float
    settling_time: float
    peak: float
    peak_time: float
    final_error: float
    ess_mean: float
    iae: float
    ise: float
    itae: float
    itse: float
    effort: float
    max_abs_u: float
    time_saturated: float
    final_value: float
    horizon: float
    hunt_pp: float = _NAN
    hunt_mean_abs_e: float = _NAN
    reversal_rate: float = _NAN
    diverged: bool = False
    reasons: Mapping[str, str] = field(
        default_factory=lambda: MappingProxyType({}), hash=False
    )

    def __post_init__(self) -> None:
        # Store a private read-only copy, so neither the caller nor the
        # record's users can mutate it afterwards.
        object.__setattr__(self, "reasons", MappingProxyType(dict(self.reasons)))
        for name in METRIC_FIELDS:
            object.__setattr__(self, name, float(getattr(self, name)))
        object.__setattr__(self, "diverged", bool(self.diverged))

    def as_dict(self, *, nan_to_none: bool = False) -> dict[str, Any]:
        """Return the metrics as a plain ``dict`` (for JSON).

        Parameters
        ----------
        nan_to_none : bool, default False
            Replace NaN by ``None``. Use this for strict JSON, which has no
            NaN literal (``json.dumps`` writes ``NaN`` by default).

        Returns
        -------
        dict
            One ``float`` (or ``None``) per name in :data:`METRIC_FIELDS`,
            plus ``"diverged"`` (bool) and ``"reasons"`` (a plain dict of
            str to str).
        """
        out: dict[str, Any] = {}
        for name in METRIC_FIELDS:
            value = float(getattr(self, name))
            out[name] = None if (nan_to_none and math.isnan(value)) else value
        out["diverged"] = self.diverged
        out["reasons"] = dict(self.reasons)
        return out


def _trapz(f: NDArray[np.float64], t: NDArray[np.float64]) -> float:
    """Trapezoidal integral of samples ``f`` on the grid ``t``."""
    if f.size < 2:
        return 0.0
    return float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(t)))


def _as_1d(name: str, value: ArrayLike, n: int | None = None) -> NDArray[np.float64]:
    """Convert to a 1-D float array, checking the length against ``n``."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be a 1-D array of real numbers ({exc}).") from exc
    if arr.ndim != 1:
        raise ValueError(
            f"{name} must be 1-D, got shape {arr.shape}; pass a single channel "
            f"(e.g. {name}[:, k] or np.ravel({name}))."
        )
    if n is not None and arr.size != n:
        raise ValueError(
            f"{name} has {arr.size} samples but t has {n}; both must be sampled "
            "on the same time grid."
        )
    return arr


def _float_pair(name: str, value: Any, what: str = "a pair") -> tuple[float, float]:
    """Two floats (lo, hi) from `value`; TypeError naming `name` if it is not a pair of numbers."""
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be {what} (lo, hi), got {value!r}.") from exc
    return lo, hi


def _check_scalar(name: str, value: float) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be a real number, got {value!r}.") from exc
    if not math.isfinite(out):
        raise ValueError(f"{name} must be finite, got {out}.")
    return out


def _first_crossing(
    t: NDArray[np.float64], s: NDArray[np.float64]
) -> float:
    """First time the linear interpolant of ``s`` reaches 0 from below.

    ``s`` is a signed distance that is negative before the crossing. Returns
    NaN if ``s`` never reaches 0 and ``t[0]`` if it is already >= 0.
    """
    reached = s >= 0.0
    if not reached.any():
        return _NAN
    i = int(np.argmax(reached))
    if i == 0:
        return float(t[0])
    s0, s1 = s[i - 1], s[i]
    frac = -s0 / (s1 - s0)  # s0 < 0 <= s1, so the denominator is > 0
    return float(t[i - 1] + frac * (t[i] - t[i - 1]))


def _time_beyond(
    t: NDArray[np.float64], s: NDArray[np.float64]
) -> float:
    """Total time during which the linear interpolant of ``s`` is >= 0."""
    a, b = s[:-1], s[1:]
    dt = np.diff(t)
    frac = np.zeros_like(a)
    both = (a >= 0) & (b >= 0)
    frac[both] = 1.0
    down = (a >= 0) & (b < 0)  # leaves the region inside the interval
    frac[down] = a[down] / (a[down] - b[down])
    up = (a < 0) & (b >= 0)  # enters the region inside the interval
    frac[up] = b[up] / (b[up] - a[up])
    return float(np.sum(frac * dt))


def _fmt_t(x: float) -> str:
    return f"{x:.6g}"


def count_reversals(u: ArrayLike, u_before: float | None = None) -> int:
    """Number of command reversals of ``u``.

    A reversal is a sample ``k`` whose step ``u[k] - u[k-1]`` is non-zero and
    of the other sign than the last non-zero step before it (zero steps are
    skipped).  With ``u_before`` (the command before ``u[0]``), the step into
    ``u[0]`` counts too, as in the C summary's ``n_reversals``.

    Parameters
    ----------
    u : array_like
        Command samples.
    u_before : float, optional
        The command before ``u[0]``.

    Returns
    -------
    int
        The number of reversals.

    Examples
    --------
    >>> count_reversals([0, 1, 3, 2, 2, 5, 1, 1, 4])
    4
    """
    arr = np.asarray(u, dtype=float).ravel()
    if u_before is not None:
        arr = np.concatenate(([float(u_before)], arr))
    du = np.diff(arr)
    sg = np.sign(du[du != 0])
    sg = sg[~np.isnan(sg)]
    return int(np.count_nonzero(sg[1:] != sg[:-1]))


class _StepInputs(NamedTuple):
    """The checked inputs of :func:`step_metrics`."""

    t: FloatArray
    y: FloatArray
    r: FloatArray
    u: FloatArray | None
    r_final: float
    y0: float
    sgn: float
    mag: float
    band_frac: float
    lo_frac: float
    hi_frac: float
    window: float
    limits: tuple[float, float] | None


def _checked_step_inputs(t: ArrayLike, y: ArrayLike, r_initial: float, r_final: float,
                         u: ArrayLike | None, r: ArrayLike | None, y_initial: float | None,
                         settle_band: float, rise_limits: tuple[float, float], ess_window: float | None,
                         u_limits: tuple[float, float] | None) -> _StepInputs:
    """The arguments of :func:`step_metrics` as arrays and numbers, or the ``ValueError`` it states."""
    t_arr = _as_1d("t", t)
    n = t_arr.size
    if n < 2:
        raise ValueError(f"t must have at least 2 samples, got {n}.")
    if not np.all(np.isfinite(t_arr)):
        raise ValueError("t contains non-finite values; pass finite sample times.")
    dt = np.diff(t_arr)
    if not np.all(dt > 0):
        i = int(np.argmax(~(dt > 0)))
        raise ValueError(
            f"t must be strictly increasing, but t[{i}]={t_arr[i]!r} >= "
            f"t[{i + 1}]={t_arr[i + 1]!r}; sort the data or drop duplicate samples."
        )
    y_arr = _as_1d("y", y, n)
    r0 = _check_scalar("r_initial", r_initial)
    r1 = _check_scalar("r_final", r_final)
    delta = r1 - r0
    if delta == 0.0:
        raise ValueError(
            f"r_initial and r_final are both {r0!r}, so the step size "
            "r_final - r_initial is zero and the step metrics (which are "
            "relative to the step size) are undefined; pass the reference "
            "values before and after the step."
        )
    sgn = 1.0 if delta > 0 else -1.0
    mag = abs(delta)

    y0 = r0 if y_initial is None else _check_scalar("y_initial", y_initial)
    if sgn * (r1 - y0) <= 0:
        raise ValueError(
            f"y_initial={y0!r} is not on the r_initial side of r_final={r1!r} "
            f"(step from {r0!r}); the rise from y_initial to r_final must have "
            "the same direction as the step. Omit y_initial to use r_initial."
        )

    band_frac = _check_scalar("settle_band", settle_band)
    if band_frac <= 0:
        raise ValueError(
            f"settle_band must be > 0 (a fraction of the step size, e.g. "
            f"0.02 for 2 %), got {band_frac!r}."
        )
    lo_frac, hi_frac = _float_pair("rise_limits", rise_limits, "a pair of fractions")
    if not (0.0 <= lo_frac < hi_frac <= 1.0):
        raise ValueError(
            f"rise_limits must satisfy 0 <= lo < hi <= 1 (fractions of the "
            f"rise, e.g. (0.1, 0.9)), got {rise_limits!r}."
        )

    horizon = float(t_arr[-1] - t_arr[0])
    if ess_window is None:
        window = 0.1 * horizon
    else:
        window = _check_scalar("ess_window", ess_window)
        if not (0.0 < window <= horizon):
            raise ValueError(
                f"ess_window must be in (0, horizon] = (0, {horizon!r}] (seconds "
                f"at the end of the record), got {window!r}."
            )

    if r is None:
        r_arr = np.full(n, r1)
    else:
        r_arr = _as_1d("r", r, n)
        if not np.all(np.isfinite(r_arr)):
            raise ValueError("r contains non-finite values; pass a finite reference trace.")

    u_arr = None if u is None else _as_1d("u", u, n)
    limits: tuple[float, float] | None = None
    if u_limits is not None:
        u_lo, u_hi = _float_pair("u_limits", u_limits)
        if math.isnan(u_lo) or math.isnan(u_hi) or not u_lo < u_hi or (math.isinf(u_lo) and math.isinf(u_hi)):
            raise ValueError(
                f"u_limits must satisfy lo < hi with at least one finite side "
                f"(use -inf or inf for a one-sided limit), got {u_limits!r}."
            )
        limits = (u_lo, u_hi)
    return _StepInputs(t_arr, y_arr, r_arr, u_arr, r1, y0, sgn, mag, band_frac, lo_frac, hi_frac,
                       window, limits)


def _divergence(t_arr: FloatArray, y_arr: FloatArray, r1: float, mag: float) -> str | None:
    """Why the response counts as diverged (non-finite, or too far from r_final), else None."""
    finite = np.isfinite(y_arr)
    with np.errstate(invalid="ignore"):
        bad = ~finite | (np.abs(y_arr - r1) > DIVERGENCE_FACTOR * mag)
    if not bad.any():
        return None
    i = int(np.argmax(bad))
    if not finite[i]:
        what = f"y is {y_arr[i]} (non-finite)"
    else:
        what = (
            f"|y - r_final| = {abs(y_arr[i] - r1):.6g} exceeds "
            f"{DIVERGENCE_FACTOR:g}*|step| = {DIVERGENCE_FACTOR * mag:.6g}"
        )
    return (
        f"response diverged at t={_fmt_t(t_arr[i] - t_arr[0])} "
        f"(sample {i}): {what}; no metric is reported"
    )


def _rise_time(values: dict[str, float], reasons: dict[str, str], tt: FloatArray, y_arr: FloatArray,
               c: _StepInputs) -> None:
    """``rise_time`` into *values*, or its reason."""
    sgn, r1, y0 = c.sgn, c.r_final, c.y0
    rise = r1 - y0
    lvl_lo = y0 + c.lo_frac * rise
    lvl_hi = y0 + c.hi_frac * rise
    t_lo = _first_crossing(tt, sgn * (y_arr - lvl_lo))
    t_hi = _first_crossing(tt, sgn * (y_arr - lvl_hi))
    if math.isnan(t_hi):
        reached = 100.0 * float(np.max(sgn * (y_arr - y0))) / abs(rise)
        which = f"{100 * c.hi_frac:g} %" if not math.isnan(t_lo) else f"{100 * c.lo_frac:g} %"
        reasons["rise_time"] = (
            f"response never reaches the {which} level of the rise "
            f"(it gets to {reached:.3g} % of r_final - y_initial)"
        )
    else:
        values["rise_time"] = t_hi - t_lo


def _settling_time(values: dict[str, float], reasons: dict[str, str], tt: FloatArray, dev: FloatArray,
                   c: _StepInputs, horizon: float) -> None:
    """``settling_time`` into *values*, or its reason."""
    band_frac, window = c.band_frac, c.window
    band = band_frac * c.mag
    outside = np.abs(dev) > band
    band_txt = f"the ±{100 * band_frac:g} % band (|y - r_final| <= {band:.6g})"
    if not outside.any():
        values["settling_time"] = 0.0
    elif outside.all():
        reasons["settling_time"] = f"response never enters {band_txt}"
    elif outside[-1]:
        k_in = int(np.flatnonzero(~outside)[-1])
        reasons["settling_time"] = (
            f"response is outside {band_txt} at the last sample "
            f"(t={_fmt_t(tt[-1])}, last inside at t={_fmt_t(tt[k_in])}); "
            "it has not settled within the horizon, extend the simulation"
        )
    else:
        k = int(np.flatnonzero(outside)[-1])
        edge = band if dev[k] > 0 else -band
        frac = (dev[k] - edge) / (dev[k] - dev[k + 1])
        t_set = float(tt[k] + frac * (tt[k + 1] - tt[k]))
        t_win = horizon - window
        if t_set > t_win:
            reasons["settling_time"] = (
                f"response last leaves {band_txt} at t={_fmt_t(t_set)}, inside "
                f"the final window t >= {_fmt_t(t_win)} (ess_window="
                f"{window:.6g}); it has not been shown to settle: extend the "
                "simulation or pass a shorter ess_window"
            )
        else:
            values["settling_time"] = t_set


def _error_metrics(values: dict[str, float], tt: FloatArray, y_arr: FloatArray, c: _StepInputs,
                   horizon: float) -> None:
    """The steady-state error figures and the integral criteria into *values*."""
    # ---- steady-state error ---------------------------------------------
    r1, window = c.r_final, c.window
    e = c.r - y_arr
    ae = np.abs(e)
    values["final_value"] = float(y_arr[-1])
    values["final_error"] = abs(r1 - float(y_arr[-1]))
    in_win = tt >= (horizon - window) - 1e-12 * max(horizon, 1.0)
    tw = tt[in_win]
    if tw.size >= 2:
        values["ess_mean"] = _trapz(ae[in_win], tw) / float(tw[-1] - tw[0])
    else:
        values["ess_mean"] = float(ae[-1])
    values["hunt_pp"] = float(np.max(e[in_win]) - np.min(e[in_win]))
    values["hunt_mean_abs_e"] = float(np.mean(ae[in_win]))

    # ---- integral criteria ----------------------------------------------
    e2 = e * e
    values["iae"] = _trapz(ae, tt)
    values["ise"] = _trapz(e2, tt)
    values["itae"] = _trapz(tt * ae, tt)
    values["itse"] = _trapz(tt * e2, tt)


def _effort_metrics(values: dict[str, float], reasons: dict[str, str], tt: FloatArray,
                    u_arr: FloatArray | None, limits: tuple[float, float] | None, horizon: float) -> None:
    """The control-effort figures into *values*, or their reasons."""
    if u_arr is None:
        for name in _U_FIELDS:
            reasons[name] = "no control signal u was given"
    elif not np.all(np.isfinite(u_arr)):
        i = int(np.argmax(~np.isfinite(u_arr)))
        for name in _U_FIELDS:
            reasons[name] = (
                f"u is {u_arr[i]} (non-finite) at t={_fmt_t(tt[i])} (sample {i})"
            )
    else:
        au = np.abs(u_arr)
        values["effort"] = _trapz(au, tt)
        values["max_abs_u"] = float(np.max(au))
        values["reversal_rate"] = count_reversals(u_arr) / horizon
        if limits is None:
            reasons["time_saturated"] = "no u_limits were given"
        else:
            u_lo, u_hi = limits
            tol = _SAT_RTOL * max(abs(v) for v in limits if math.isfinite(v))
            total = 0.0
            if math.isfinite(u_hi):
                total += _time_beyond(tt, u_arr - (u_hi - tol))
            if math.isfinite(u_lo):
                total += _time_beyond(tt, (u_lo + tol) - u_arr)
            values["time_saturated"] = total


def step_metrics(
    t: ArrayLike,
    y: ArrayLike,
    *,
    r_initial: float,
    r_final: float,
    u: ArrayLike | None = None,
    r: ArrayLike | None = None,
    y_initial: float | None = None,
    settle_band: float = 0.02,
    rise_limits: tuple[float, float] = (0.1, 0.9),
    ess_window: float | None = None,
    u_limits: tuple[float, float] | None = None,
) -> StepMetrics:
    """Compute step-response metrics from sampled data.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times, finite and strictly increasing (uniform or not),
        ``n >= 2``. The step is taken to happen at ``t[0]``; every reported
        time is measured from ``t[0]``.
    y : array_like, shape (n,)
        Measured response (plant output).
    r_initial, r_final : float
        Reference before and after the step. Any values, upward or
        downward, but ``delta = r_final - r_initial`` must be non-zero.
    u : array_like, shape (n,), optional
        Control signal. Needed for ``effort``, ``max_abs_u`` and
        ``time_saturated``; those are NaN when it is omitted.
    r : array_like, shape (n,), optional
        Reference trace used for the error ``e = r - y`` in the integral
        criteria and in ``ess_mean`` (e.g. a filtered or ramped setpoint).
        If None, ``r = r_final`` at every sample, i.e. the reference is an
        ideal step at ``t[0]``. Overshoot, settling and ``final_error`` always
        use ``r_final``.
    y_initial : float, optional
        Output level the response starts from: the 0 % level of the rise
        time and the baseline for undershoot. Default ``r_initial`` (plant
        at rest on the initial reference). Must lie on the ``r_initial``
        side of ``r_final``.
    settle_band : float, default 0.02
        Half-width of the settling band as a fraction of the step size
        ``|delta|`` (not of the final value); the name :func:`~aiactl.simulate`,
        the experiment files and ``--settle-band`` use.
    rise_limits : (float, float), default (0.1, 0.9)
        Fractions of the rise ``r_final - y_initial`` between which the
        rise time is measured, ``0 <= lo < hi <= 1``.
    ess_window : float, optional
        Length of the final window, in the unit of ``t``, over which
        ``ess_mean`` is averaged and in which the response must not leave
        the settling band for ``settling_time`` to be defined. Default: 10 %
        of the horizon ``t[-1] - t[0]``.
    u_limits : (float, float), optional
        Actuator limits ``(lo, hi)`` with ``lo < hi``; one side may be
        infinite (a one-sided limit). Needed for ``time_saturated``.

    Returns
    -------
    StepMetrics
        The metrics; NaN fields are explained in ``StepMetrics.reasons``.

    Raises
    ------
    ValueError
        If the step size is zero, the arrays have mismatched lengths or are
        not 1-D, ``t`` is not strictly increasing or not finite, ``r`` is
        not finite, or an option is out of range. The message says which.
    TypeError
        If an input cannot be converted to real numbers.

    See Also
    --------
    metrics_table : format several results as a text table.
    control.step_info : python-control's equivalent (zero start assumed,
        band relative to the final value, whole-sample crossing times).

    Notes
    -----
    With ``sgn = sign(delta)`` and ``e = r - y``:

    * overshoot ``= 100 * max(0, max(sgn*(y - r_final))) / |delta|``;
    * undershoot ``= 100 * max(0, max(-sgn*(y - y_initial))) / |delta|``;
    * rise time: first crossings of ``y_initial + lo*(r_final - y_initial)``
      and ``y_initial + hi*(r_final - y_initial)``, each located by linear
      interpolation between the two samples around it
      (``control.step_info`` instead takes the first whole sample at or
      beyond each level);
    * settling time: let ``k`` be the last sample with
      ``|y - r_final| > settle_band*|delta|``; the settling time is the
      interpolated time between ``t[k]`` and ``t[k+1]`` at which the linear
      interpolant re-enters the band. It is NaN if the response is outside
      the band at the last sample, never enters it, or last leaves it
      inside the final window (``ess_window``): a response that has been
      inside the band only briefly has not been shown to settle;
    * peak / peak time: sample values, not interpolated;
    * IAE, ISE, ITAE, ITSE, effort: trapezoidal rule on the sample grid;
    * ``ess_mean``: trapezoidal time-average of ``|e|`` over the samples
      with ``t >= t[-1] - ess_window`` (``|e[-1]|`` if that is one sample);
    * ``hunt_pp``, ``hunt_mean_abs_e``: ``max e - min e`` and the sample mean
      of ``|e|`` over those same samples (the C summary's ``hunt_pp`` and
      ``hunt_mean_abs_e`` with ``win_start`` at the first of them);
    * ``reversal_rate``: sign changes of the non-zero steps of ``u``
      (zero steps skipped), per unit of time of the horizon;
    * ``time_saturated``: time during which the linear interpolant of
      ``u`` is ``>= hi - tol`` or ``<= lo + tol``,
      ``tol = 1e-12*max(|lo|, |hi|)`` over the finite sides (a one-sided
      limit counts only that side).

    If ``y`` has a non-finite value, or ``|y - r_final| > 1e3*|delta|``
    anywhere, the response is marked ``diverged`` and every metric except
    ``horizon`` is NaN.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0.0, 10.0, 10001)
    >>> y = 50.0 + 100.0 * (1.0 - np.exp(-t))
    >>> m = step_metrics(t, y, r_initial=50.0, r_final=150.0)
    >>> round(m.settling_time, 3), round(m.rise_time, 3)  # ln 50, ln 9
    (3.912, 2.197)
    >>> m.overshoot
    0.0
    """
    # ---- validate inputs -------------------------------------------------
    c = _checked_step_inputs(t, y, r_initial, r_final, u, r, y_initial, settle_band, rise_limits,
                             ess_window, u_limits)
    t_arr, y_arr, r1, sgn, mag = c.t, c.y, c.r_final, c.sgn, c.mag
    horizon = float(t_arr[-1] - t_arr[0])

    reasons: dict[str, str] = {}
    values: dict[str, float] = dict.fromkeys(METRIC_FIELDS, _NAN)
    values["horizon"] = horizon

    # ---- divergence ------------------------------------------------------
    msg = _divergence(t_arr, y_arr, r1, mag)
    if msg is not None:
        reasons["diverged"] = msg
        for name in _RESPONSE_FIELDS:
            reasons[name] = msg
        return StepMetrics(**values, diverged=True, reasons=reasons)

    tt = t_arr - t_arr[0]
    dev = y_arr - r1  # deviation from the final reference
    s_dir = sgn * dev  # > 0: beyond r_final in the step direction

    # ---- overshoot, undershoot, peak --------------------------------------
    ipk = int(np.argmax(sgn * y_arr))
    values["peak"] = float(y_arr[ipk])
    values["peak_time"] = float(tt[ipk])
    values["overshoot"] = 100.0 * max(0.0, float(s_dir[ipk])) / mag
    wrong_way = float(np.max(-sgn * (y_arr - c.y0)))
    values["undershoot"] = 100.0 * max(0.0, wrong_way) / mag

    _rise_time(values, reasons, tt, y_arr, c)
    _settling_time(values, reasons, tt, dev, c, horizon)
    _error_metrics(values, tt, y_arr, c, horizon)
    _effort_metrics(values, reasons, tt, c.u, c.limits, horizon)
    return StepMetrics(**values, diverged=False, reasons=reasons)


def _fmt_cell(value: Any, precision: int) -> str:
    if isinstance(value, bool):
        return "yes" if value else "no"
    v = float(value)
    if math.isnan(v):
        return "nan"
    return f"{v:.{precision}g}"


def metrics_table(
    rows: Mapping[str, StepMetrics],
    fields: Sequence[str] = DEFAULT_TABLE_FIELDS,
    *,
    precision: int = 4,
) -> str:
    """Format several :class:`StepMetrics` as an aligned plain-text table.

    Parameters
    ----------
    rows : Mapping[str, StepMetrics]
        Row label (e.g. controller or experiment name) to metrics, printed
        in the mapping's order.
    fields : sequence of str, default :data:`DEFAULT_TABLE_FIELDS`
        Columns to print: names from :data:`METRIC_FIELDS` or ``"diverged"``.
    precision : int, default 4
        Significant digits of each number.

    Returns
    -------
    str
        Header line, a rule, then one line per row, without a trailing
        newline. The label column is left-aligned and the numbers are
        right-aligned; NaN prints as ``nan``.

    Raises
    ------
    ValueError
        If a field name is unknown or ``precision < 1``.
    TypeError
        If ``fields`` is a single string or a row is not a ``StepMetrics``.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0.0, 10.0, 1001)
    >>> m = step_metrics(t, 1.0 - np.exp(-t), r_initial=0.0, r_final=1.0)
    >>> print(metrics_table({"pi": m}, fields=("overshoot", "settling_time")))
    name  overshoot  settling_time
    ----  ---------  -------------
    pi            0          3.912
    """
    if isinstance(fields, str):
        raise TypeError(
            f"fields must be a sequence of field names, not the string {fields!r}; "
            f"write fields=({fields!r},)."
        )
    allowed = (*METRIC_FIELDS, "diverged")
    unknown = [f for f in fields if f not in allowed]
    if unknown:
        raise ValueError(
            f"unknown field(s) {unknown}; choose from {', '.join(allowed)}."
        )
    if precision < 1:
        raise ValueError(f"precision must be >= 1, got {precision!r}.")
    header = ["name", *fields]
    body: list[list[str]] = []
    for label, m in rows.items():
        if not isinstance(m, StepMetrics):
            raise TypeError(
                f"row {label!r} is {type(m).__name__}, expected StepMetrics "
                "(the result of step_metrics)."
            )
        body.append([str(label), *(_fmt_cell(getattr(m, f), precision) for f in fields)])
    widths = [max(len(row[j]) for row in (header, *body)) for j in range(len(header))]

    def line(cells: Sequence[str]) -> str:
        first = cells[0].ljust(widths[0])
        rest = [c.rjust(w) for c, w in zip(cells[1:], widths[1:], strict=True)]
        return "  ".join([first, *rest]).rstrip()

    lines = [line(header), line(["-" * w for w in widths])]
    lines.extend(line(row) for row in body)
    return "\n".join(lines)

