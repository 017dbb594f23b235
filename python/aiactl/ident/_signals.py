"""Test-signal generators and simulated data."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.signal import cont2discrete, dlsim, tf2ss

from ._data import DataError, IOData

FloatArray = NDArray[np.float64]

__all__ = [
    "PRBS_TAPS",
    "make_data",
    "multistep_signal",
    "prbs_signal",
    "simulate_tf",
    "step_signal",
]

#: Feedback taps (1-based register positions) of maximal-length Fibonacci LFSRs.
#: Each gives period ``2**order - 1`` (checked for every order listed).
PRBS_TAPS: dict[int, tuple[int, ...]] = {
    2: (2, 1), 3: (3, 2), 4: (4, 3), 5: (5, 3), 6: (6, 5), 7: (7, 6), 8: (8, 6, 5, 4),
    9: (9, 5), 10: (10, 7), 11: (11, 9), 12: (12, 11, 10, 4), 13: (13, 12, 11, 8),
    14: (14, 13, 12, 2), 15: (15, 14), 16: (16, 15, 13, 4), 17: (17, 14), 18: (18, 11),
    19: (19, 18, 17, 14), 20: (20, 17), 21: (21, 19), 22: (22, 21), 23: (23, 18),
    24: (24, 23, 22, 17),
}  # fmt: skip


def _check_n_dt(n: int, dt: float) -> None:
    if int(n) != n or n < 1:
        raise ValueError(f"n must be a positive integer number of samples, got {n!r}")
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a positive sample time in seconds, got {dt!r}")


def _first_index(t_event: float, dt: float) -> int:
    """First sample index ``k`` with ``k*dt >= t_event`` (robust to rounding)."""
    return max(0, int(np.ceil(t_event / dt - 1e-9)))


def step_signal(n: int, dt: float, amplitude: float = 1.0, t_step: float = 0.0) -> FloatArray:
    """A step: ``0`` before ``t_step`` and ``amplitude`` from ``t_step`` on.

    Parameters
    ----------
    n : int
        Number of samples.
    dt : float
        Sample time (s); sample ``k`` is at ``t = k*dt``.
    amplitude : float
        Step height.
    t_step : float
        Step time (s).  The default 0 means the input is ``amplitude`` from
        the first sample (the plant starts at rest).

    Returns
    -------
    ndarray, shape (n,)

    Raises
    ------
    ValueError
        If ``n`` is not a positive integer or ``dt`` is not a positive finite number.

    Examples
    --------
    >>> from aiactl.ident import step_signal
    >>> step_signal(6, 0.1, 2.0, t_step=0.2).tolist()
    [0.0, 0.0, 2.0, 2.0, 2.0, 2.0]
    """
    _check_n_dt(n, dt)
    u = np.zeros(int(n))
    u[_first_index(t_step, dt) :] = amplitude
    return u


def multistep_signal(
    n: int, dt: float, levels: Sequence[float], step_times: Sequence[float]
) -> FloatArray:
    """A staircase: ``levels[i]`` from ``step_times[i]`` until the next step.

    The signal is 0 before ``step_times[0]``.  ``step_times`` must be
    non-decreasing and have the same length as ``levels``.

    Parameters
    ----------
    n, dt : int, float
        Number of samples and sample time (s); sample ``k`` is at ``t = k*dt``.
    levels : sequence of float
        Input level of each stair, in the unit of the input.
    step_times : sequence of float
        Time (s) at which each level starts: the first sample ``k`` with
        ``k*dt >= step_times[i]``.  A time beyond the record is allowed (that
        level never appears).

    Returns
    -------
    ndarray, shape (n,)

    Raises
    ------
    ValueError
        If ``levels`` and ``step_times`` are empty or of different lengths, the
        times decrease, ``n`` is not a positive integer or ``dt`` is not positive.

    Examples
    --------
    >>> from aiactl.ident import multistep_signal
    >>> multistep_signal(8, 0.5, levels=[1.0, 3.0, -1.0], step_times=[0.5, 1.5, 3.0]).tolist()
    [0.0, 1.0, 1.0, 3.0, 3.0, 3.0, -1.0, -1.0]
    """
    _check_n_dt(n, dt)
    if len(levels) != len(step_times) or len(levels) == 0:
        raise ValueError(
            f"levels and step_times must be non-empty and equally long, got "
            f"{len(levels)} and {len(step_times)}"
        )
    if np.any(np.diff(np.asarray(step_times, dtype=float)) < 0):
        raise ValueError(f"step_times must be non-decreasing, got {list(step_times)}")
    u = np.zeros(int(n))
    for level, ts in zip(levels, step_times, strict=True):
        u[_first_index(ts, dt) :] = level
    return u


def prbs_signal(
    n: int,
    dt: float,
    amplitude: float = 1.0,
    *,
    order: int = 7,
    clock_period: int = 1,
    seed: int | None = 0,
    levels: Literal["bipolar", "unipolar"] = "bipolar",
    t_start: float = 0.0,
) -> FloatArray:
    """Pseudo-random binary sequence from a maximal-length LFSR.

    Parameters
    ----------
    n : int
        Number of samples.
    dt : float
        Sample time (s).
    amplitude : float
        Signal level: ``+-amplitude`` (``levels="bipolar"``) or
        ``0/amplitude`` (``levels="unipolar"``).
    order : int
        Register length ``r`` (2..24) of the Fibonacci linear-feedback shift
        register, with taps from :data:`PRBS_TAPS`.  The bit sequence has
        the maximal period ``2**r - 1``.
    clock_period : int
        Samples each bit is held for.  The sequence period is
        ``(2**r - 1)*clock_period`` samples and its power spectrum is
        essentially flat up to about ``0.44/(clock_period*dt)`` Hz; choose
        ``clock_period*dt`` around the fastest time constant of interest and
        ``(2**r - 1)*clock_period*dt`` longer than the slowest settling time.
    seed : int or None
        Selects the non-zero initial register state, i.e. the phase of the
        sequence (``numpy.random.default_rng(seed)``).
    levels : {"bipolar", "unipolar"}
        Output levels, see ``amplitude``.
    t_start : float
        The sequence starts at ``t_start`` (s); before it the signal is 0.

    Returns
    -------
    ndarray, shape (n,)

    Raises
    ------
    ValueError
        If ``order`` is not a key of :data:`PRBS_TAPS`, ``clock_period`` is not a
        positive integer, ``levels`` is not one of the two choices, ``n`` is not a
        positive integer or ``dt`` is not positive.

    Examples
    --------
    A register of order 3 repeats every 7 bits; each bit is held for 2 samples:

    >>> import numpy as np
    >>> from aiactl.ident import prbs_signal
    >>> u = prbs_signal(28, 0.01, 0.5, order=3, clock_period=2, seed=1)
    >>> sorted(set(u.tolist()))
    [-0.5, 0.5]
    >>> bool(np.array_equal(u[:14], u[14:])), bool(np.all(u[0::2] == u[1::2]))
    (True, True)
    """
    _check_n_dt(n, dt)
    if order not in PRBS_TAPS:
        raise ValueError(f"order must be one of {min(PRBS_TAPS)}..{max(PRBS_TAPS)}, got {order!r}")
    if int(clock_period) != clock_period or clock_period < 1:
        raise ValueError(f"clock_period must be a positive integer (samples), got {clock_period!r}")
    if levels not in ("bipolar", "unipolar"):
        raise ValueError(f"levels must be 'bipolar' or 'unipolar', got {levels!r}")
    mask = 0
    for tap in PRBS_TAPS[order]:
        mask |= 1 << (tap - 1)
    full = (1 << order) - 1
    state = int(np.random.default_rng(seed).integers(1, full + 1))
    k0 = _first_index(t_start, dt)
    n_bits = -(-(int(n) - k0) // int(clock_period)) if k0 < n else 0
    bits = np.empty(n_bits)
    for i in range(n_bits):
        fb = (state & mask).bit_count() & 1
        state = ((state << 1) | fb) & full
        bits[i] = fb
    lo, hi = (-amplitude, amplitude) if levels == "bipolar" else (0.0, amplitude)
    u = np.zeros(int(n))
    if n_bits:
        u[k0:] = np.where(np.repeat(bits, int(clock_period)), hi, lo)[: int(n) - k0]
    return u


def simulate_tf(num: ArrayLike, den: ArrayLike, u: ArrayLike, dt: float) -> FloatArray:
    """Sampled response of a continuous transfer function to a ZOH input.

    Exact zero-order-hold discretisation (``scipy.signal.cont2discrete``)
    followed by ``scipy.signal.dlsim``, starting at rest.

    Parameters
    ----------
    num, den : array_like
        Coefficients in descending powers of ``s``; ``len(num) <= len(den)``.
    u : array_like
        Input samples, held constant over each sample interval.
    dt : float
        Sample time (s).

    Returns
    -------
    ndarray
        Output samples at ``t_k = k*dt``, same length as ``u``.

    Raises
    ------
    ValueError
        If ``u`` is not 1-D, the transfer function is improper or ``den[0] == 0``,
        or ``dt`` is not positive.

    Examples
    --------
    The unit-step response of ``1/(s + 1)`` sampled at 0.5 s is ``1 - exp(-t)``
    exactly at the samples:

    >>> import numpy as np
    >>> from aiactl.ident import simulate_tf
    >>> y = simulate_tf([1.0], [1.0, 1.0], np.ones(5), 0.5)
    >>> np.round(y, 4).tolist()
    [0.0, 0.3935, 0.6321, 0.7769, 0.8647]
    """
    num_a = np.atleast_1d(np.asarray(num, dtype=float))
    den_a = np.atleast_1d(np.asarray(den, dtype=float))
    u_a = np.asarray(u, dtype=float)
    if u_a.ndim != 1:
        raise ValueError(f"u must be 1-D, got shape {u_a.shape}")
    if num_a.size > den_a.size or den_a[0] == 0:
        raise ValueError(
            f"need a proper transfer function with den[0] != 0, got num {num_a} and den {den_a}"
        )
    _check_n_dt(max(u_a.size, 1), dt)
    A, B, C, D = tf2ss(num_a, den_a)
    Ad, Bd, Cd, Dd, _ = cont2discrete((A, B, C, D), dt, method="zoh")
    _, y, _ = dlsim((Ad, Bd, Cd, Dd, dt), u_a)
    return np.asarray(y, dtype=float).reshape(-1)


def make_data(
    simulate_fn: Callable[[FloatArray], ArrayLike],
    u: ArrayLike,
    dt: float,
    noise_std: float = 0.0,
    seed: int | None = None,
    *,
    source: str = "simulated",
    input_name: str = "u",
    output_name: str = "y",
) -> IOData:
    """Build an :class:`IOData` record by simulating a plant and adding noise.

    Parameters
    ----------
    simulate_fn : callable
        Maps the input array (shape ``(n,)``) to the noise-free output array
        of the same shape, sampled at ``k*dt``.  Any plant model can be
        plugged in, e.g. ``lambda u: simulate_tf(num, den, u, dt)``.
    u : array_like
        Input samples.
    dt : float
        Sample time (s).
    noise_std : float
        Standard deviation of white Gaussian measurement noise added to the
        output.
    seed : int or None
        Seed of ``numpy.random.default_rng`` for the noise (None: a fresh seed,
        not reproducible).
    source : str
        Description stored in the record's ``source``.
    input_name, output_name : str
        Signal names stored in the record (shown in plots).

    Returns
    -------
    IOData
        ``t = k*dt``, ``u`` and the noisy ``y``.

    Raises
    ------
    ValueError
        If ``u`` is not 1-D, ``dt`` is not positive or ``noise_std`` is negative.
    DataError
        If ``simulate_fn`` returns an array of another shape than ``u``.

    Examples
    --------
    >>> import numpy as np
    >>> from aiactl.ident import make_data, simulate_tf, step_signal
    >>> u = step_signal(100, 0.05)
    >>> def plant(v):  # 2/(s + 1)
    ...     return simulate_tf([2.0], [1.0, 1.0], v, 0.05)
    >>> data = make_data(plant, u, 0.05, noise_std=0.01, seed=0, output_name="position")
    >>> len(data), round(data.dt, 6), data.output_name, round(float(data.y[-1]), 1)
    (100, 0.05, 'position', 2.0)
    >>> bool(np.array_equal(make_data(plant, u, 0.05, noise_std=0.01, seed=0).y, data.y))
    True
    """
    u_a: FloatArray = np.asarray(u, dtype=np.float64)
    if u_a.ndim != 1:
        raise ValueError(f"u must be 1-D, got shape {u_a.shape}")
    _check_n_dt(u_a.size, dt)
    if not (np.isfinite(noise_std) and noise_std >= 0):
        raise ValueError(f"noise_std must be >= 0, got {noise_std!r}")
    y: FloatArray = np.asarray(simulate_fn(u_a.copy()), dtype=np.float64)
    if y.shape != u_a.shape:
        raise DataError(
            f"simulate_fn returned an array of shape {y.shape} for an input of shape "
            f"{u_a.shape}; it must return one output sample per input sample"
        )
    if noise_std > 0:
        y = np.asarray(y + np.random.default_rng(seed).normal(0.0, noise_std, y.shape), dtype=np.float64)
    t = np.arange(u_a.size, dtype=np.float64) * float(dt)
    return IOData(t, u_a, y, "t", input_name, output_name, source)
