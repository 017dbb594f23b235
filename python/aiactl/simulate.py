"""Closed-loop simulation through the C core: one run, or a batch in one call.

Timing (identical in the C core, :class:`~aiactl.controllers.Controller`,
:func:`simulate` and :func:`simulate_batch`): at t_k = k dt the plant output
y_k is measured with the input held at u_{k-1}; the sensor (delay, noise,
quantisation) gives ym_k; the controller computes u_k from (r_k, ym_k); the
plant advances over dt with u_k held.  The grid runs from 0 to t_end
inclusive, n = round(t_end / dt) + 1 samples.
"""

from __future__ import annotations

import csv
import functools
import io
import math
import numbers
import os
import queue
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from ._core import Core, check, load
from ._schema import flags
from .controllers import ControllerConfig
from .errors import ConfigError
from .metrics import step_metrics
from .plants import StateSpace, TransferFunction, as_plant
from .references import ArrayReference, MultiStep, Ramp, Reference, Sine, Step, as_reference
from .sensor import Sensor
from ._toml import atomic_write_text
from .plotting import plot_response

__all__ = ["Sensor", "Response", "BatchResult", "simulate", "simulate_batch", "SUMMARY_FIELDS", "FLAGS",
           "POSITIONING_FIELDS", "Positioning", "TRACE_NAMES", "Traces", "BatchRunner",
           "MAX_SAMPLES", "MEMORY_BUDGET", "memory_budget", "memory_estimate", "open_loop"]

#: Bits of :attr:`Response.flags` (the C core's ``AIA_FLAG_*``): what limited or changed
#: the controller at each sample (saturation, slew, held integration, gain bounds, faults, ...).
FLAGS: dict[str, int] = flags()  # read from the C enum aia_flag: {"sat_high": 0x0001, ...}

#: Keys of the C core's summary of a run (:attr:`Response.summary`, :attr:`BatchResult.summary`):
#: integral criteria, step figures, final error and gains, faults, and ``diverged_at`` (the sample
#: at which the run stopped, -1 if it did not).
SUMMARY_FIELDS = ("iae", "ise", "itae", "itse", "overshoot", "rise_time", "settling_time",
                  "final_error", "max_abs_u", "time_saturated", "final_kp", "final_ki",
                  "final_kd", "n_faults", "diverged_at", "hunt_pp", "hunt_mean_abs_e",
                  "max_kp", "max_ki", "max_kd", "n_reversals")

#: The C summary's positioning figures (``AIA_SUMMARY_POS_FIELDS`` of ``aia_sim.h``), in
#: :attr:`BatchResult.summary` when :func:`simulate_batch` is given ``positioning``.
POSITIONING_FIELDS = ("overshoot_abs", "overshoot_excess", "settling_time_w", "t_arrive", "load_err",
                      "load_recovery", "n_valve_reversals", "n_stop")

#: Integer-valued summary fields.
_INT_SUMMARY = ("n_faults", "diverged_at", "n_reversals", "n_valve_reversals", "n_stop")


@dataclass(frozen=True)
class Positioning:
    """What the C summary's positioning figures of a run need (``aia_sim_opts``, ``opts.pos``).

    With it, :func:`simulate_batch` adds :data:`POSITIONING_FIELDS` to the summary and the hunting
    window (``hunt_pp``, ``hunt_mean_abs_e``) ends at the load step.  Definitions: ``aia_sim.h``,
    "Positioning figures".

    Parameters
    ----------
    window : float
        Length of the hunting window, s: the last `window` seconds before the load step (before the
        end of the run without one), samples with ``t >= t_end' - window + 1e-9``.
    load_time : float
        Time of a load step, s (``inf``: none); the positioning part is ``t < load_time``.
    settle_floor : float
        Floor of the band of ``settling_time_w`` (units of y); the band is
        ``max(settle_band |step|, settle_floor)``.
    os_fraction, os_floor : float
        Overshoot allowance ``max(os_fraction |step|, os_floor)`` of ``overshoot_excess``.
    u_open : float
        ``|u|`` from which a command opens a valve (``n_valve_reversals``).
    stop_lo, stop_hi : float
        End stops: a sample with ``y <= stop_lo`` or ``y >= stop_hi`` counts in ``n_stop``.
    load_tol : float
        Band of ``load_recovery`` (units of y).
    load_settle : float
        ``load_err`` is the max ``|e|`` from ``load_settle`` s after the load step.

    Examples
    --------
    >>> from aiactl import PI, ipa_paper, simulate_batch
    >>> from aiactl.simulate import Positioning
    >>> res = simulate_batch(ipa_paper(), PI(kp=27, ki=3.5), 100.0, t_end=5.0,
    ...                      positioning=Positioning(window=1.0, settle_floor=0.05))
    >>> round(float(res.summary["overshoot_abs"][0]), 3), int(res.summary["n_stop"][0])
    (6.679, 0)
    """

    window: float = 1.0
    load_time: float = math.inf
    settle_floor: float = 0.0
    os_fraction: float = 0.01
    os_floor: float = 0.0
    u_open: float = 0.0
    stop_lo: float = -math.inf
    stop_hi: float = math.inf
    load_tol: float = 0.0
    load_settle: float = 0.0


def _pos_columns(pos: Sequence[Positioning], t: np.ndarray) -> dict[str, np.ndarray]:
    """The per-run ``aia_sim_opts`` columns of the positioning figures (sample indices on grid t)."""
    n = len(pos)
    last = float(t[-1])
    cols: dict[str, np.ndarray] = {"pos": np.ones(n, dtype=np.int64)}
    load_at = np.full(n, -1, dtype=np.int64)
    w0 = np.zeros(n, dtype=np.int64)
    settle = np.zeros(n, dtype=np.int64)
    for i, p in enumerate(pos):
        if not (math.isfinite(p.window) and p.window > 0):
            raise ConfigError(f"positioning window must be a number > 0 s, got {p.window!r}")
        for name in ("settle_floor", "os_fraction", "os_floor", "u_open", "load_tol", "load_settle"):
            v = getattr(p, name)
            if not (math.isfinite(v) and v >= 0):
                raise ConfigError(f"positioning {name} must be a finite number >= 0, got {v!r}")
        if math.isnan(p.stop_lo) or math.isnan(p.stop_hi) or math.isnan(p.load_time):
            raise ConfigError("positioning stop_lo, stop_hi and load_time must be numbers (inf for none)")
        end = last
        if math.isfinite(p.load_time) and p.load_time < last:
            load_at[i] = int(np.searchsorted(t, p.load_time - 1e-9))
            settle[i] = int(np.searchsorted(t, p.load_time + p.load_settle - 1e-9)) - load_at[i]
            end = p.load_time - 1e-9
        w0[i] = int(np.searchsorted(t, end - p.window + 1e-9))
    cols.update(load_at=load_at, win_start=w0, load_settle=settle)
    for name in ("settle_floor", "os_fraction", "os_floor", "u_open", "stop_lo", "stop_hi", "load_tol"):
        cols[name] = np.fromiter((getattr(p, name) for p in pos), dtype=float, count=n)
    return cols


@functools.lru_cache(maxsize=64)
def window_start(n: int, dt: float, ess_window: float | None) -> int:
    """First sample of the hunting window: the samples :func:`aiactl.metrics.step_metrics`
    puts in its final window (``t >= horizon - ess_window``, default 10 % of the horizon)."""
    t = np.arange(n) * dt
    horizon = float(t[-1])
    w = 0.1 * horizon if ess_window is None else float(ess_window)
    if not (math.isfinite(w) and 0 < w <= horizon):
        raise ConfigError(f"the hunting window must be in (0, t_end] = (0, {horizon:g}] s, got {w!r}")
    in_win = t >= (horizon - w) - 1e-12 * max(horizon, 1.0)
    return int(np.argmax(in_win))

_TRACE_FIELDS = ("y", "ym", "u", "kp", "ki", "kd", "eta", "i_term")

#: The traces a run can record (``aia_trace`` of ``aia_sim.h``), the names ``outputs=`` of
#: :func:`simulate` and :func:`simulate_batch` chooses from: true output, measurement, control
#: output, gains after each step, eta, integral term, and the ``AIA_FLAG_*`` bits of each step.
TRACE_NAMES = _TRACE_FIELDS + ("flags",)


def _outputs(outputs: Any) -> tuple[str, ...]:
    """The trace names of ``outputs=`` in :data:`TRACE_NAMES` order (None: all), checked."""
    if outputs is None or outputs is TRACE_NAMES:
        return TRACE_NAMES
    if type(outputs) is tuple:
        try:
            return _outputs_cached(outputs)
        except TypeError:  # an unhashable item: the checks below
            pass
    return _outputs_checked(outputs)


def _outputs_checked(outputs: Any) -> tuple[str, ...]:
    names = (outputs,) if isinstance(outputs, str) else outputs
    try:
        wanted = list(names)
    except TypeError:
        raise ConfigError(f"outputs must be trace names from {', '.join(TRACE_NAMES)}, got {outputs!r}") from None
    bad = [n for n in wanted if not isinstance(n, str) or n not in TRACE_NAMES]
    if bad:
        raise ConfigError(f"unknown trace name(s) {', '.join(map(repr, bad))} in outputs; the traces are "
                          f"{', '.join(TRACE_NAMES)}")
    return tuple(n for n in TRACE_NAMES if n in wanted)


_outputs_cached = functools.lru_cache(maxsize=64)(_outputs_checked)


def _trace_list(traces: Any) -> tuple[str, ...] | None:
    """The traces argument of the C runners: names, or a bool (True: every trace; False: none)."""
    if traces is None or traces is False:
        return None
    return TRACE_NAMES if traces is True else tuple(traces)


class Traces(dict[str, np.ndarray]):
    """The traces of a :class:`BatchResult` by name: the ones ``outputs=`` asked for.

    A dict of (n_runs, n_steps) arrays; reading a trace that was not recorded raises a
    ``KeyError`` that names the recorded ones and how to ask for it.

    Examples
    --------
    >>> from aiactl import PI, ipa_paper, simulate_batch
    >>> res = simulate_batch(ipa_paper(), PI(), 100.0, t_end=1.0, outputs=["y", "u"])
    >>> sorted(res.traces), res.traces["y"].shape
    (['u', 'y'], (1, 1001))
    """

    def __missing__(self, name: str) -> np.ndarray:
        raise KeyError(_absent(name, tuple(self)))


def _absent(name: str, have: tuple[str, ...]) -> str:
    """The message of a trace that was not recorded."""
    if name not in TRACE_NAMES:
        return f"no trace named {name!r}; the traces are {', '.join(TRACE_NAMES)}"
    return (f"the {name!r} trace was not recorded: this run has {', '.join(have) or 'no traces'} "
            f"(outputs={list(have)!r}); add {name!r} to outputs= (the default records every trace)")

#: Largest number of samples of one run (the trace arrays of a run are held in memory).
MAX_SAMPLES = 50_000_000
#: Memory one :func:`simulate_batch` call may allocate, bytes (environment variable
#: ``AIACTL_MEMORY_BUDGET`` overrides it: bytes, or a number with K, M, G, T).
MEMORY_BUDGET = 4 * 2**30
#: Work (runs x samples x sub-steps) above which the C call runs in a worker thread so that
#: Ctrl-C interrupts it (cffi releases the GIL during the call); below it the call is direct.
_THREAD_WORK = 2_000_000


def memory_budget() -> int:
    """The memory budget of a batch, bytes: ``AIACTL_MEMORY_BUDGET`` if set, else :data:`MEMORY_BUDGET`."""
    text = os.environ.get("AIACTL_MEMORY_BUDGET", "").strip()
    if not text:
        return MEMORY_BUDGET
    mult = {"K": 2**10, "M": 2**20, "G": 2**30, "T": 2**40}.get(text[-1].upper(), 1)
    try:
        v = float(text[:-1] if mult > 1 else text) * mult
    except ValueError:
        raise ConfigError(f"AIACTL_MEMORY_BUDGET must be bytes or a number with K, M, G or T, got {text!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise ConfigError(f"AIACTL_MEMORY_BUDGET must be > 0, got {text!r}")
    return int(v)


def memory_estimate(core: Core, n_runs: int, n_steps: int, *, traces: bool, shared_reference: bool,
                    outputs: Sequence[str] | None = None) -> int:
    """Bytes :func:`simulate_batch` allocates for `n_runs` runs of `n_steps` samples (before it does).

    Without traces the memory grows with the runs only: the summary arrays,
    the per-run columns (start, limit, gains, seeds) and the Python objects
    of a run, plus the C structs of the chunks in flight (plant, controller,
    options, reference, summary: :data:`_CHUNK_MAX` runs per worker).  The
    references are generated in the C core sample by sample.  With traces it
    adds the trace arrays of `outputs` (default: the eight traces and the flags, :data:`TRACE_NAMES`)
    and the reference samples (``BatchResult.r``: one row per run unless the reference is shared).
    """
    item = core.dtype.itemsize
    per_run = 8 * (len(SUMMARY_FIELDS) + 8) + 256  # summary arrays, per-run columns, Python objects of the run
    in_flight = (n_runs if n_runs <= _CHUNK_MAX else min(n_runs, _CHUNK_MAX * _default_workers())) * \
        _c_bytes_per_run(core)
    tr = 0
    if traces:
        names = _outputs(outputs)
        tr = n_runs * n_steps * (sum(k != "flags" for k in names) * item + 4 * ("flags" in names))
        tr += n_steps * 8 if shared_reference else n_runs * n_steps * (item + 8)  # BatchResult.r
    return n_runs * per_run + in_flight + tr + 8 * n_steps


@functools.lru_cache(maxsize=None)
def _c_bytes_per_run(core: Core) -> int:
    """Bytes of the C structs of one run in flight (plant, controller, options, summary, trace, reference, config)."""
    return sum(core.ffi.sizeof(t) for t in ("aia_plant", "aia_ctrl", "aia_sim_opts", "aia_summary", "aia_trace",
                                            "aia_ref", "aia_ctrl_config"))


#: Most runs of one C call (a chunk): its structs stay small (about 2 KB a run) whatever the batch.
_CHUNK_MAX = 4096


def _check_workers(workers: Any) -> int | None:
    """Threads of the C batches: `workers` (checked: an integer >= 1), or None (every core)."""
    if workers is None:
        return None
    if isinstance(workers, bool) or not isinstance(workers, numbers.Integral) or workers < 1:
        raise ConfigError(f"workers must be an integer >= 1 or None, got {workers!r}")
    return int(workers)


def _default_workers() -> int:
    """Every core this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def _check_memory(core: Core, n_runs: int, n_steps: int, traces: bool, shared: bool,
                  outputs: Sequence[str] | None = None) -> None:
    need = memory_estimate(core, n_runs, n_steps, traces=traces, shared_reference=shared, outputs=outputs)
    budget = memory_budget()
    if need > budget:
        raise ConfigError(
            f"this batch needs about {need / 2**30:.3g} GiB ({n_runs} run(s) x {n_steps} samples"
            f"{', with traces' if traces else ''}), more than the memory budget of {budget / 2**30:.3g} GiB; "
            "run fewer configurations at once, shorten t_end, enlarge dt"
            f"{', drop traces' if traces else ''} or raise AIACTL_MEMORY_BUDGET")


def _call_interruptibly(work: int, keep: Any, fn: Any, *args: Any) -> Any:
    """fn(*args) for a long C call: in a worker thread, waited for interruptibly (Ctrl-C raises here).

    cffi releases the GIL during the call, so the main thread can take the
    KeyboardInterrupt; the call itself runs on to its end in the background
    and its result is dropped.  `keep` holds every buffer the call writes
    (pointers made by ``ffi.cast`` do not keep their memory alive): the
    worker references it until the call returns.  Short calls, and calls
    from other threads, are made directly.
    """
    if work < _THREAD_WORK or threading.current_thread() is not threading.main_thread():
        return fn(*args)
    out: list[Any] = []

    def run(buffers: Any = keep) -> None:
        out.append(fn(*args))
        del buffers

    worker = threading.Thread(target=run, name="aiactl-core", daemon=True)
    worker.start()
    worker.join()  # interruptible: a KeyboardInterrupt leaves the worker running detached
    return out[0]


@functools.lru_cache(maxsize=None)
def _struct_dtype(core: Core, cname: str) -> np.dtype:
    """NumPy structured dtype with the exact layout of a C struct of primitive fields."""
    ffi = core.ffi
    ct = ffi.typeof(cname)
    prim = {"double": "f8", "float": "f4", "long": f"i{ffi.sizeof('long')}", "int": "i4",
            "unsigned int": "u4", "uint64_t": "u8", "size_t": f"u{ffi.sizeof('size_t')}"}
    names, formats, offsets = [], [], []
    for name, f in ct.fields:
        if f.type.kind == "pointer":  # an address (numpy's ctypes.data)
            names.append(name)
            formats.append(f"u{ffi.sizeof('void *')}")
            offsets.append(f.offset)
            continue
        if f.type.kind != "primitive":
            raise TypeError(f"{cname}.{name} is not primitive")
        names.append(name)
        formats.append(prim[f.type.cname])
        offsets.append(f.offset)
    return np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": ffi.sizeof(ct)})


def _grid(t_end: float, dt: float) -> tuple[int, np.ndarray]:
    if not (math.isfinite(dt) and dt > 0):
        raise ConfigError(f"dt must be finite and > 0, got {dt}")
    if not (math.isfinite(t_end) and t_end > 0):
        raise ConfigError(f"t_end must be finite and > 0, got {t_end}")
    steps = t_end / dt
    if not steps < MAX_SAMPLES:
        raise ConfigError(f"t_end / dt = {steps:.3g} samples is more than {MAX_SAMPLES:.0e} per run; "
                          "shorten t_end or enlarge dt")
    n = int(round(steps)) + 1
    if n < 2:
        raise ConfigError(f"t_end = {t_end} s is shorter than one step dt = {dt} s")
    return n, np.arange(n) * dt


def _lss_matrices(core: Core, plant: Any, dt: float, substeps: int) -> tuple[np.ndarray, ...]:
    """(Ad, Bd, C, D) of a linear plant discretised (ZOH) at dt / substeps."""
    if not isinstance(plant, (TransferFunction, StateSpace)):
        raise ConfigError(f"unsupported plant {plant!r}: give a TransferFunction, StateSpace or PneumaticPlant")
    # the order is checked before any conversion (a realisation of order n costs O(n^2) memory, O(n^3) time)
    if max(plant.order, 1) > core.max_order:
        raise ConfigError(f"plant order {plant.order} exceeds the C core's AIA_MAX_ORDER = {core.max_order}")
    return tuple(plant.as_state_space().discretize(dt, substeps))  # type: ignore[arg-type]


def _rest_gain(Ad: np.ndarray, Bd: np.ndarray, C: np.ndarray, D: Any) -> tuple[np.ndarray, float]:
    """(g, dc): the state at rest under a unit input, and the static gain (a plant at rest at y0 has
    input u0 = y0 / dc and state g * u0)."""
    # equilibrium of the sub-step map: x = Ad x + Bd u  ->  y = (C (I-Ad)^-1 Bd + D) u
    try:
        g = np.linalg.solve(np.eye(Ad.shape[0]) - Ad, Bd)
    except np.linalg.LinAlgError:
        raise ConfigError("the plant has an integrator: it cannot start at rest at a non-zero output; "
                          "use a reference starting at 0") from None
    dc = float(C @ g + D)
    if not math.isfinite(dc) or abs(dc) < 1e-300:
        raise ConfigError("the plant's static gain is zero or infinite: it cannot rest at a non-zero output")
    return g, dc


def _plant_struct(core: Core, plant: Any, dt: float, substeps: int, y0: float) -> tuple[Any, float]:
    """An initialised ``aia_plant *`` at rest with output y0, and the input that holds it there."""
    if hasattr(plant, "c_plant"):
        return plant.c_plant(core, dt, substeps, y0)
    Ad, Bd, C, D = _lss_matrices(core, plant, dt, substeps)
    n = Ad.shape[0]
    x0 = np.zeros(n)
    u0 = 0.0
    if y0 != 0.0:
        g, dc = _rest_gain(Ad, Bd, C, D)
        u0 = y0 / dc
        x0 = g * u0
    p = _lss_plant(core, Ad, Bd, C, D, x0, substeps)
    parts = _delay_of(plant, dt, substeps)
    if parts is not None:
        p = _with_delay(core, p, parts, u0)
    return p, u0


def _delay_of(plant: Any, dt: float, substeps: int) -> tuple[int, int, Any, Any] | None:
    """(d, m, B_new, B_old) of a linear plant with a transport delay (see ``aia_lss_set_delay``), else None."""
    if not getattr(plant, "delay", 0.0):
        return None
    parts = plant.as_state_space().delay_parts(dt, substeps)
    return parts if parts[:2] != (0, 0) or parts[2] is not None else None


def _with_delay(core: Core, p: Any, parts: tuple[int, int, Any, Any], u_before: float) -> Any:
    """p with its transport delay set on a ring of its own (kept alive with the returned pointer)."""
    ffi = core.ffi
    d, m, Bn, Bo = parts
    buf = ffi.new(f"{core.real}[]", d + 1)
    Bn_ = ffi.NULL if Bn is None else ffi.new(f"{core.real}[]", [float(v) for v in Bn])
    Bo_ = ffi.NULL if Bo is None else ffi.new(f"{core.real}[]", [float(v) for v in Bo])
    check(core, core.lib.aia_lss_set_delay(ffi.addressof(p[0].m.lss), d, m, Bn_, Bo_, buf, d + 1, u_before),
          "aia_lss_set_delay")
    return ffi.gc(p, lambda _q, _keep=(p, buf): None)  # the ring lives as long as the plant


def _lss_plant(core: Core, Ad: np.ndarray, Bd: np.ndarray, C: np.ndarray, D: Any, x0: np.ndarray,
               substeps: int) -> Any:
    """``aia_plant *`` of a discretised linear plant with state x0 (aia_lss_init checks the values)."""
    n = Ad.shape[0]
    ffi = core.ffi
    lss = ffi.new("aia_lss *")
    A_ = ffi.new(f"{core.real}[]", [float(v) for v in Ad.ravel()])
    B_ = ffi.new(f"{core.real}[]", [float(v) for v in Bd])
    C_ = ffi.new(f"{core.real}[]", [float(v) for v in C])
    X_ = ffi.new(f"{core.real}[]", [float(v) for v in x0])
    check(core, core.lib.aia_lss_init(lss, n, A_, B_, C_, D, X_, substeps), "aia_lss_init")
    p = ffi.new("aia_plant *")
    check(core, core.lib.aia_plant_from_lss(p, lss), "aia_plant_from_lss")
    return p


def _linear_row(core: Core, pl: Any, dt: float, substeps: int) -> tuple[np.ndarray, Any]:
    """The ``aia_plant`` of a linear plant at rest at 0 (bytes), and its rest gain (g, dc) or the
    ConfigError of a plant that cannot rest away from 0 (raised only if a run starts there)."""
    Ad, Bd, C, D = _lss_matrices(core, pl, dt, substeps)
    n = Ad.shape[0]
    row = np.frombuffer(bytes(core.ffi.buffer(_lss_plant(core, Ad, Bd, C, D, np.zeros(n), substeps))),
                        dtype=np.uint8)
    rest: Any
    try:
        rest = _rest_gain(Ad, Bd, C, D)
    except ConfigError as exc:
        rest = exc
    return row, rest


def _delay_rings(core: Core, plants: Sequence[Any], u0s: np.ndarray, dt: float, substeps: int,
                 pbuf: np.ndarray) -> list[np.ndarray]:
    """Set the transport delay of every delayed linear plant in the rows of pbuf (bytes), each on a
    ring of its own filled with the run's equilibrium input (the arrays returned must outlive the runs)."""
    ffi = core.ffi
    rings: list[np.ndarray] = []
    groups: dict[int, list[int]] = {}
    for i, pl in enumerate(plants):
        if getattr(pl, "delay", 0.0):
            groups.setdefault(id(pl), []).append(i)
    for rows in groups.values():
        parts = _delay_of(plants[rows[0]], dt, substeps)
        if parts is None:
            continue
        # one run through the C function gives the bytes of the delay fields; the ring pointer and
        # u_before are then written per run
        proto = ffi.new("aia_plant *")
        ffi.memmove(proto, pbuf[rows[0]].tobytes(), ffi.sizeof("aia_plant"))
        _with_delay(core, proto, parts, 0.0)
        row = np.frombuffer(bytes(ffi.buffer(proto)), dtype=np.uint8)
        base = ffi.offsetof("aia_plant", "m")
        lo = base + ffi.offsetof("aia_lss", "delay_len")
        hi = base + ffi.offsetof("aia_lss", "magic")
        idx = np.asarray(rows)
        pbuf[idx, lo:hi] = row[lo:hi]
        ring = np.empty((idx.size, parts[0] + 1), dtype=core.dtype)
        ring[:] = u0s[idx, None].astype(core.dtype)
        rings.append(ring)
        addr = int(ffi.cast("uintptr_t", ffi.from_buffer(ring)))
        off_buf = base + ffi.offsetof("aia_lss", "delay_buf")
        off_ub = base + ffi.offsetof("aia_lss", "u_before")
        ptrs = (addr + np.arange(idx.size, dtype=np.uint64) * np.uint64(ring.strides[0])).astype(np.uintp)
        pbuf[idx, off_buf:off_buf + ptrs.itemsize] = ptrs.view(np.uint8).reshape(idx.size, ptrs.itemsize)
        ub = u0s[idx].astype(core.dtype)
        pbuf[idx, off_ub:off_ub + ub.itemsize] = ub.view(np.uint8).reshape(idx.size, ub.itemsize)
    return rings


_linear_row_cached = functools.lru_cache(maxsize=256)(_linear_row)


def _lss_offsets(core: Core) -> tuple[int, int]:
    """Byte offsets of the state x and the initial state x0 of a linear plant in ``aia_plant``."""
    ffi = core.ffi
    base = ffi.offsetof("aia_plant", "m")
    return base + ffi.offsetof("aia_lss", "x"), base + ffi.offsetof("aia_lss", "x0")


class _Offsets(dict[str, tuple[int, int]]):
    """Precision -> :func:`_lss_offsets`, computed on first use."""

    def __missing__(self, precision: str) -> tuple[int, int]:
        v = self[precision] = _lss_offsets(load(precision))  # type: ignore[arg-type]
        return v


_OFF: dict[str, tuple[int, int]] = _Offsets()


class _PlantRows:
    """Writes the ``aia_plant`` of runs into rows of bytes, chunk by chunk (any thread).

    Each distinct plant object is discretised once for the whole batch.  A
    linear plant's struct is built once (at rest at 0) and its state written
    per run: g * (y0 / dc), the same operations as :func:`_plant_struct` (so
    the same bits).  Any other plant is built once per distinct y0.
    """

    def __init__(self, core: Core, plants: Sequence[Any], dt: float, substeps: int) -> None:
        self.core, self.plants, self.dt, self.substeps = core, plants, dt, substeps
        self._lss: dict[int, tuple[np.ndarray, Any]] = {}
        self._other: dict[tuple[int, float], tuple[np.ndarray, float]] = {}
        self._lock = threading.Lock()

    def _linear(self, pl: Any) -> tuple[np.ndarray, Any]:
        got = self._lss.get(id(pl))
        if got is None:
            try:
                got = _linear_row_cached(self.core, pl, self.dt, self.substeps)
            except TypeError:  # an unhashable plant
                got = _linear_row(self.core, pl, self.dt, self.substeps)
            with self._lock:
                self._lss[id(pl)] = got
        return got

    def fill(self, lo: int, hi: int, y0s: np.ndarray, pbuf: np.ndarray) -> np.ndarray:
        """Rows of runs lo..hi-1 into pbuf (hi - lo rows of bytes); their equilibrium inputs."""
        core = self.core
        ffi = core.ffi
        item = core.dtype.itemsize
        off_x = ffi.offsetof("aia_plant", "m") + ffi.offsetof("aia_lss", "x")
        off_x0 = ffi.offsetof("aia_plant", "m") + ffi.offsetof("aia_lss", "x0")
        u0s = np.zeros(hi - lo)
        groups: dict[int, list[int]] = {}
        plants = self.plants
        for j in range(hi - lo):
            groups.setdefault(id(plants[lo + j]), []).append(j)
        for rows in groups.values():
            pl = plants[lo + rows[0]]
            if hasattr(pl, "c_plant"):
                for j in rows:
                    y0 = float(y0s[j])
                    key = (id(pl), y0)
                    got = self._other.get(key)
                    if got is None:
                        p, u0 = pl.c_plant(core, self.dt, self.substeps, y0)
                        got = (np.frombuffer(bytes(ffi.buffer(p)), dtype=np.uint8), u0)
                        with self._lock:
                            self._other[key] = got
                    pbuf[j], u0s[j] = got
                continue
            row, rest = self._linear(pl)
            pbuf[rows] = row
            idx = np.asarray(rows)
            idx = idx[y0s[idx] != 0.0]
            if idx.size == 0:
                continue
            if isinstance(rest, ConfigError):
                raise rest
            g, dc = rest
            n = g.size
            u0 = y0s[idx] / dc
            with np.errstate(over="ignore", invalid="ignore"):
                x0 = g[None, :] * u0[:, None]
                xr = x0.astype(core.dtype)
            bad = ~np.all(np.isfinite(xr), axis=1)
            if bad.any():  # aia_lss_init refuses it: the error of the one-run path
                _plant_struct(core, pl, self.dt, self.substeps, float(y0s[idx[bad][0]]))
            xb = np.ascontiguousarray(xr).view(np.uint8).reshape(idx.size, n * item)
            pbuf[idx, off_x:off_x + n * item] = xb
            pbuf[idx, off_x0:off_x0 + n * item] = xb
            u0s[idx] = u0
        return u0s


@dataclass(frozen=True, eq=False)
class _RefTable:
    """The references of a batch as C ``aia_ref`` rows (one per run, or one shared) and the arrays
    they point into (kept alive with the rows)."""

    rows: np.ndarray
    keep: tuple[Any, ...]

    @property
    def shared(self) -> bool:
        return self.rows.size == 1

    def chunk(self, lo: int, hi: int) -> np.ndarray:
        """The rows of runs lo..hi-1 (the shared row for a shared reference)."""
        return self.rows if self.shared else self.rows[lo:hi]


def _ref_table(core: Core, refs: Sequence[Reference], dt: float, t: np.ndarray) -> _RefTable:
    """The C references of `refs` on the grid of period dt (``aia_ref.h``): the parameters of each kind.

    A step, multi-step, ramp or sine is generated by the C core from its parameters, an
    :class:`~aiactl.references.ArrayReference` is held between its own samples there (its arrays,
    not the grid); any other reference type (a subclass) gives its ``values`` on the grid `t`.
    """
    lib = core.lib
    rows = np.zeros(len(refs), dtype=_struct_dtype(core, "aia_ref"))
    rows["dt"] = dt
    keep: list[Any] = []
    kinds: dict[type, list[int]] = {}
    for i, r in enumerate(refs):
        kinds.setdefault(type(r), []).append(i)

    def col(idx: list[int], attr: str) -> np.ndarray:
        return np.fromiter((getattr(refs[i], attr) for i in idx), dtype=float, count=len(idx))

    for typ, idx in kinds.items():
        sel = np.asarray(idx)
        if typ is Step:
            rows["kind"][sel] = lib.AIA_REF_STEP
            rows["initial"][sel], rows["final"][sel], rows["t0"][sel] = (col(idx, a) for a in ("initial", "final",
                                                                                               "t_step"))
        elif typ is Ramp:
            rows["kind"][sel] = lib.AIA_REF_RAMP
            rows["initial"][sel], rows["slope"][sel], rows["t0"][sel] = (col(idx, a) for a in ("initial", "slope",
                                                                                               "t_start"))
            fin = [refs[i].final for i in idx]  # type: ignore[union-attr]
            rows["has_final"][sel] = [f is not None for f in fin]
            rows["final"][sel] = [0.0 if f is None else f for f in fin]
        elif typ is Sine:
            rows["kind"][sel] = lib.AIA_REF_SINE
            for field, attr in (("initial", "offset"), ("slope", "amplitude"), ("frequency", "frequency"),
                                ("phase", "phase")):
                rows[field][sel] = col(idx, attr)
        elif typ is MultiStep or typ is ArrayReference:
            # piecewise constant: a multi-step's levels, or an array's samples held between its instants
            for i in idx:
                r = refs[i]
                if isinstance(r, MultiStep):
                    tm, vl, ini = np.array(r.times, dtype=float), np.array(r.levels, dtype=float), r.initial
                else:
                    assert isinstance(r, ArrayReference)
                    tm, vl = np.ascontiguousarray(r.t, dtype=float), np.ascontiguousarray(r.r, dtype=float)
                    ini = float(vl[0])
                keep += [tm, vl]
                rows["kind"][i] = lib.AIA_REF_PIECEWISE
                rows["initial"][i] = ini
                rows["n_points"][i] = tm.size
                rows["times"][i] = tm.ctypes.data
                rows["values"][i] = vl.ctypes.data
        else:
            for i in idx:  # a type of the user's: its samples on the grid
                with np.errstate(over="ignore"):  # beyond float's range: inf, refused by the range check
                    v = np.ascontiguousarray(refs[i].values(t), dtype=core.dtype)
                keep.append(v)
                rows["kind"][i] = lib.AIA_REF_SAMPLES
                rows["samples"][i] = v.ctypes.data
    return _RefTable(rows, tuple(keep))


def _config_row(core: Core, cfg: Any, dt: float) -> bytes:
    """The validated ``aia_ctrl_config`` of a configuration at dt as bytes, cached on the object
    (as its filled configuration is, ``_c_fills``), else by value: a small batch, such as one run or
    a PSO swarm around the same few configurations, converts each once."""
    own = getattr(cfg, "__dict__", None)
    if own is not None:
        rows = own.setdefault("_c_rows", {})
        key = (dt, core.precision)
        got = rows.get(key)
        if got is None:
            got = rows[key] = _config_row_of(core, cfg, dt)
        return got
    try:
        return _config_row_cached(core, cfg, dt)
    except TypeError:  # an unhashable configuration
        return _config_row_of(core, cfg, dt)


def _config_row_of(core: Core, cfg: Any, dt: float) -> bytes:
    return bytes(core.ffi.buffer(cfg.c_config(dt, core)))


_config_row_cached = functools.lru_cache(maxsize=1024)(_config_row_of)


def _ref_ptr(core: Core, rows: np.ndarray) -> Any:
    rows = np.ascontiguousarray(rows)
    return core.ffi.cast("aia_ref *", core.ffi.from_buffer(rows)), rows


def _ref_absmax(core: Core, rows: np.ndarray, n_steps: int) -> np.ndarray:
    """max |r_k| of each reference over the run (the C core's samples, in its type; inf if one is not finite)."""
    out = np.empty(rows.size)
    ptr, keep = _ref_ptr(core, rows)
    check(core, core.lib.aia_ref_absmax_batch(rows.size, ptr, 1, n_steps,
                                              core.ffi.cast("double *", core.ffi.from_buffer(out))),
          "aia_ref_absmax_batch")
    del keep
    return out


def _ref_samples(core: Core, rows: np.ndarray, n_steps: int) -> np.ndarray:
    """The samples of each reference on the grid, (len(rows), n_steps) in the core's type (aia_ref_fill)."""
    out = np.empty((rows.size, n_steps), dtype=core.dtype)
    ptr, keep = _ref_ptr(core, rows)
    cur = core.ffi.new("long *")
    for i in range(rows.size):
        cur[0] = 0
        check(core, core.lib.aia_ref_fill(ptr + i, cur, 0, n_steps, core.ptr(out[i]), 1), "aia_ref_fill")
    del keep
    return out


def _init_ctrl(core: Core, dst: Any, cfg: ControllerConfig, dt: float, u0: float) -> None:
    st = core.lib.aia_ctrl_init(dst, cfg.c_config(dt, core))
    if st != 0:
        raise ConfigError(f"controller rejected: {core.message(st)}")
    if u0 != 0.0:
        # bumpless start at the equilibrium: the integral term carries u0
        if cfg.ki == 0:
            raise ConfigError("a reference starting away from 0 needs ki != 0 to hold the plant there")
        check(core, core.lib.aia_ctrl_set_integral_term(dst, u0), "aia_ctrl_set_integral_term")
        check(core, core.lib.aia_ctrl_set_last_output(dst, u0), "aia_ctrl_set_last_output")


def _opts(core: Core, n: int, dt: float, sensor: Sensor, y0: float, band: float, limit: float,
          win_start: int = 0, hunt: bool = False) -> dict[str, Any]:
    if not (math.isfinite(band) and band > 0):
        raise ConfigError(f"settling band must be > 0 (a fraction such as 0.02), got {band}")
    if not limit > 0:
        raise ConfigError(f"diverge_limit must be > 0, got {limit}")
    return {"n_steps": n, "dt": dt, "y_quantum": sensor.quantum, "noise_std": sensor.noise_std,
            "noise_seed": sensor.seed, "delay_samples": sensor.delay, "diverge_limit": limit,
            "y_initial": y0, "settle_band": band, "win_start": win_start, "hunt": int(hunt)}


@dataclass(frozen=True, eq=False)
class Response:
    """Result of one closed-loop run (named fields, like python-control's TimeResponseData).

    Attributes
    ----------
    t, r, y, ym, u, e : ndarray
        Time (s), reference, true plant output, measurement, control output, error r - y.
    kp, ki, kd, eta, i_term : ndarray
        Gains after each step, eta used by each step, integral term.
    flags : ndarray of uint32
        AIA_FLAG_* bits of each step (see :data:`FLAGS`); the ``flags`` column of
        :meth:`to_csv` and the ``flags`` trace of :class:`BatchResult`.
    outputs : tuple of str
        The traces this run recorded (``outputs=`` of :func:`simulate`; default all of
        :data:`TRACE_NAMES`).  Reading another one (``y``, ``u``, ... ``flags``) raises a
        ``ConfigError`` that says how to record it; ``e`` needs ``y``.
    The constructor takes each trace or None for one not recorded, and ``r`` or a function
    that gives the reference samples (called when ``r`` is first read).
    summary : dict
        The C core's summary figures (see :data:`SUMMARY_FIELDS`).
    reference, controller, plant
        What was simulated.
    dt : float
        Control period, s.
    label : str
        Name of the run.
    settle_band : float
        Settling band used by the summary and :meth:`metrics`.

    Examples
    --------
    >>> from aiactl import PI, ipa_paper, simulate
    >>> resp = simulate(ipa_paper(), PI(kp=27, ki=3.5), 100.0, t_end=5.0, dt=1e-3)
    >>> float(resp.t[-1]), resp.y.shape, float(resp.e[0])
    (5.0, (5001,), 100.0)
    >>> fast = simulate(ipa_paper(), PI(kp=27, ki=3.5), 100.0, t_end=5.0, outputs=["y", "u"])
    >>> fast.outputs
    ('y', 'u')
    """

    t: np.ndarray
    r: np.ndarray  # or a function that generates the samples (when first read)
    # the traces: an array, or None if the run did not record it (reading it raises, __getattribute__)
    y: np.ndarray
    ym: np.ndarray
    u: np.ndarray
    kp: np.ndarray
    ki: np.ndarray
    kd: np.ndarray
    eta: np.ndarray
    i_term: np.ndarray
    flags: np.ndarray
    summary: Mapping[str, float]
    reference: Any
    controller: Any
    plant: Any
    dt: float
    label: str = ""
    settle_band: float = 0.02

    def __repr__(self) -> str:
        # shapes, not arrays (the arrays are thousands of samples)
        ctrl = getattr(self.controller, "TYPE", type(self.controller).__name__)
        plant = getattr(self.plant, "name", type(self.plant).__name__)
        state = f", diverged at t = {self.t[int(self.summary['diverged_at'])]:g} s" if self.diverged else ""
        return (f"Response(label={self.label!r}, controller={ctrl!r}, plant={plant!r}, n={self.t.size}, "
                f"dt={self.dt:g}, t_end={float(self.t[-1]) if self.t.size else 0.0:g}{state})")

    def __getattribute__(self, name: str) -> Any:
        v = object.__getattribute__(self, name)
        if name in _LAZY_FIELDS:
            if v is None:  # a trace the run did not record
                raise ConfigError(_absent(name, object.__getattribute__(self, "outputs")))
            if name == "r" and callable(v):  # the reference samples, generated when first read
                v = v()
                object.__setattr__(self, "r", v)
        return v

    @property
    def outputs(self) -> tuple[str, ...]:
        """The traces this run recorded, in :data:`TRACE_NAMES` order."""
        d = object.__getattribute__(self, "__dict__")
        return tuple(k for k in TRACE_NAMES if d[k] is not None)

    @property
    def e(self) -> np.ndarray:
        """Error r - y (true output)."""
        return self.r - self.y

    @property
    def diverged(self) -> bool:
        """True if the run stopped early (non-finite output or divergence limit)."""
        return int(self.summary["diverged_at"]) >= 0

    def flag_count(self, name: str) -> int:
        """Number of samples with a flag set.

        Parameters
        ----------
        name : str
            A key of :data:`FLAGS`, e.g. ``"sat_high"``.

        Returns
        -------
        int
        """
        return int(np.count_nonzero(self.flags & FLAGS[name]))

    def metrics(self, **kwargs: Any) -> Any:
        """Step metrics of this response (:func:`aiactl.metrics.step_metrics`).

        The step is the reference's initial -> final value, and times are measured
        from the step instant (``t_step``); the settling band defaults to the one
        given to :func:`simulate`; u limits come from the controller.

        Parameters
        ----------
        **kwargs
            Passed on to :func:`~aiactl.metrics.step_metrics` (``settle_band``,
            ``rise_limits``, ``ess_window``, ``u_limits``).

        Returns
        -------
        StepMetrics

        Raises
        ------
        ConfigError
            If the reference is not a step, or steps at or after the end.
        """
        ref = self.reference
        if not ref.is_step:
            raise ConfigError(f"step metrics need a step reference, this run used {ref.describe()}")
        c = self.controller
        lims = (c.u_min, c.u_max) if (math.isfinite(c.u_min) or math.isfinite(c.u_max)) else None
        kwargs.setdefault("u_limits", lims)
        kwargs.setdefault("settle_band", self.settle_band)
        t_step = float(getattr(ref, "t_step", 0.0) or getattr(ref, "times", (0.0,))[0])
        k0 = int(np.searchsorted(self.t, t_step - 1e-9 * self.dt))
        if k0 >= self.t.size - 1:
            raise ConfigError(f"the step at t = {t_step:g} s is at or after the end of the run")
        sl = slice(k0, None)
        u = self.u[sl] if "u" in self.outputs else None  # without the u trace: no max |u|, no saturation
        return step_metrics(self.t[sl] - self.t[k0], self.y[sl], r_initial=ref.r_initial, r_final=ref.r_final,
                            u=u, r=self.r[sl], **kwargs)

    def to_csv(self, path: str | Path) -> Path:
        """Write t, r, y, ym, u, e, kp, ki, kd, eta, i_term, flags as CSV (atomically).

        A run that recorded only some traces (``outputs=``) writes t, r, those traces and
        e (with y), in that order.

        Parameters
        ----------
        path : str or Path
            The file.

        Returns
        -------
        Path
        """
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        have = self.outputs
        cols = [c for c in ("t", "r", "y", "ym", "u", "e", "kp", "ki", "kd", "eta", "i_term")
                if c in ("t", "r") or c in have or (c == "e" and "y" in have)]
        w.writerow(cols + (["flags"] if "flags" in have else []))
        data = np.column_stack([getattr(self, c) for c in cols])
        if "flags" in have:
            for row, fl in zip(data, self.flags):
                w.writerow([repr(float(v)) for v in row] + [int(fl)])
        else:
            for row in data:
                w.writerow([repr(float(v)) for v in row])
        return atomic_write_text(path, buf.getvalue())

    def plot(self, path: str | Path | None = None, *, title: str | None = None) -> Any:
        """Output, control and gains against time.

        Parameters
        ----------
        path : str or Path, optional
            Save the figure there.
        title : str, optional
            Figure title.

        Returns
        -------
        matplotlib.figure.Figure
        """
        return plot_response(self, path, title=title)


@dataclass(frozen=True, eq=False)
class BatchResult:
    """Result of :func:`simulate_batch`: summary figures per run and, on request, traces.

    Attributes
    ----------
    summary : dict of ndarray
        One array of length n_runs per entry of :data:`SUMMARY_FIELDS`.
    t : ndarray
        Time grid.
    traces : Traces or None
        (n_runs, n_steps) arrays by name: y, ym, u, kp, ki, kd, eta, i_term, flags, or the
        ones ``outputs=`` named (:attr:`outputs`); None without traces.
    labels : list of str
        Name of each run.
    r_source : ndarray or callable
        What :attr:`r` is read from: the samples, or a function that generates them.
    r : ndarray
        The reference on the grid: (n_steps,) if shared, else (n_runs, n_steps).  Without
        traces it is generated (by the C core, the samples the runs saw) when first read.
    references, controllers, plants : list
        What each run simulated.
    dt : float
        Control period, s.
    settle_band : float
        Settling band of the summary figures.

    Examples
    --------
    >>> from aiactl import AIA, PI, ipa_paper, simulate_batch
    >>> res = simulate_batch(ipa_paper(), [PI(), AIA(eta=0.1)], 100.0, t_end=5.0, dt=1e-3,
    ...                      labels=["PI", "AIA"])
    >>> len(res), sorted(res.summary)[:3]
    (2, ['diverged_at', 'final_error', 'final_kd'])
    >>> bool(res.summary["overshoot"][1] < res.summary["overshoot"][0])
    True
    """

    summary: dict[str, np.ndarray]
    t: np.ndarray
    traces: Traces | None
    labels: list[str]
    r_source: Any  # the samples, or a function giving them (BatchResult.r)
    references: list[Any]
    controllers: list[Any]
    plants: list[Any]
    dt: float
    settle_band: float = 0.02

    @property
    def r(self) -> np.ndarray:
        """The reference on the grid: (n_steps,) if shared, else (n_runs, n_steps), float64."""
        if callable(self.r_source):
            object.__setattr__(self, "r_source", self.r_source())
        r: np.ndarray = self.r_source
        return r

    def __len__(self) -> int:
        return len(self.labels)

    @property
    def outputs(self) -> tuple[str, ...]:
        """The traces the runs recorded, in :data:`TRACE_NAMES` order (empty without traces)."""
        return tuple(k for k in TRACE_NAMES if k in self.traces) if self.traces is not None else ()

    def __repr__(self) -> str:
        # shapes, not arrays
        n_div = int(np.sum(np.asarray(self.summary["diverged_at"]) >= 0)) if "diverged_at" in self.summary else 0
        traces = f"traces {sorted(self.traces)}" if self.traces is not None else "no traces"
        return (f"BatchResult(n_runs={len(self)}, n_steps={self.t.size}, dt={self.dt:g}, {traces}, "
                f"diverged={n_div})")

    def response(self, i: int) -> Response:
        """Run i as a :class:`Response` (needs ``traces=True``).

        Parameters
        ----------
        i : int
            Index of the run.

        Returns
        -------
        Response
        """
        if self.traces is None:
            raise ConfigError("this batch was run without traces; use simulate_batch(..., traces=True)")
        tr = self.traces

        def r() -> np.ndarray:
            return self.r[i] if self.r.ndim == 2 else self.r

        summ = {k: float(v[i]) for k, v in self.summary.items()}
        row: dict[str, Any] = {k: tr[k][i] for k in TRACE_NAMES if k in tr}

        def g(name: str) -> Any:  # a trace not recorded: None
            return row.get(name)

        r_lazy: Any = r
        return Response(self.t, r_lazy, g("y"), g("ym"), g("u"), g("kp"), g("ki"), g("kd"), g("eta"), g("i_term"),
                        g("flags"), summ, self.references[i], self.controllers[i], self.plants[i], self.dt,
                        self.labels[i], self.settle_band)

    def table(self, fields: Sequence[str] = ("overshoot", "settling_time", "final_error", "iae", "itae", "max_abs_u")) -> str:
        """Aligned text table of summary figures, one row per run.

        Parameters
        ----------
        fields : sequence of str
            Keys of ``summary`` to show.

        Returns
        -------
        str
        """
        w = max([len(s) for s in self.labels] + [5])
        lines = ["run".ljust(w) + "".join(f"{f:>15}" for f in fields)]
        for i, lab in enumerate(self.labels):
            lines.append(lab.ljust(w) + "".join(f"{self.summary[f][i]:>15.6g}" for f in fields))
        return "\n".join(lines)


def _broadcast(x: Any, n: int, what: str) -> list[Any]:
    if isinstance(x, (list, tuple)):
        if len(x) == n:
            return list(x)
        if len(x) == 1:
            return list(x) * n
        raise ConfigError(f"{what}: got {len(x)} items for {n} runs; give 1 or {n}")
    return [x] * n


_CONTROLLER_HINT = ("give a controller configuration such as PI(kp=27, ki=3.5), PID, AIA or NonlinearAIA "
                    "(from a TOML table: aiactl.controllers.controller_from_toml)")


def _is_controller(c: Any) -> bool:
    return isinstance(c, ControllerConfig) or hasattr(c, "c_config")


def _not_controller(c: Any, what: str) -> TypeError:
    return TypeError(f"{what} must be a controller configuration, got {type(c).__name__} {c!r:.60}; "
                     f"{_CONTROLLER_HINT}")


def _controller_list(controllers: Any) -> list[ControllerConfig]:
    """The controllers of a batch as a list; anything that is not a configuration is a TypeError."""
    if _is_controller(controllers):
        items: list[Any] = [controllers]
    elif isinstance(controllers, (str, bytes, dict)) or not hasattr(controllers, "__iter__"):
        raise _not_controller(controllers, "controllers")
    else:
        items = list(controllers)
    if not items:
        raise ConfigError("no controllers given")
    for i, c in enumerate(items):
        if not _is_controller(c):
            raise _not_controller(c, f"controller {i}")
    return items


def simulate(plant: Any, controller: ControllerConfig, reference: Any = 100.0, t_end: float = 10.0,
             dt: float = 0.001, *, substeps: int = 1, sensor: Sensor | None = None,
             settle_band: float = 0.02, diverge_limit: float | None = None,
             precision: str = "double", label: str = "", ess_window: float | None = None,
             hunting: bool = True, fixed: bool = False, outputs: Sequence[str] | None = None) -> Response:
    """Simulate one closed loop in the C core.

    Parameters
    ----------
    plant : TransferFunction | StateSpace | PneumaticPlant
        The plant; linear plants are discretised exactly (ZOH) at dt / substeps.
    controller : PI | PID | AIA | NonlinearAIA
        The controller configuration.
    reference : float or Reference
        A number is a step from 0 to it at t = 0.  A step starting away from 0
        starts the plant at rest there (equilibrium input carried by the integral).
    t_end, dt : float
        Horizon and control period, s.
    substeps : int
        Plant sub-steps per control sample.
    sensor : Sensor, optional
        Quantisation, noise and delay of the measurement.
    settle_band : float
        Settling band of the summary, fraction of the step size.
    diverge_limit : float, optional
        Stop the run (and report it diverged) when ``|r - y|`` exceeds this;
        default 1000 * max(1, max ``|r|``).  ``math.inf`` never stops.
    precision : {"double", "float"}
        Build of the C core to run.
    label : str
        Name of the run (default: the controller type).
    ess_window : float, optional
        Length (s) of the last part of the run over which the summary's hunting
        figures (``hunt_pp``, ``hunt_mean_abs_e``) are taken; default 10 % of
        t_end, the default final window of :func:`aiactl.metrics.step_metrics`.
    hunting : bool
        Compute the summary's hunting figures, command reversals and max gains
        (``hunt_pp``, ``hunt_mean_abs_e``, ``n_reversals``, ``max_kp`` ...); off,
        they are NaN (``n_reversals`` -1) and the C loop does none of that work.
    fixed : bool
        Run the fixed-point controller of the C core (``aia_fixed.h``, what
        ``aiactl export --fixed`` puts on a target) instead of the floating-point
        one: ``aia_sim_run_fx``, bit for bit what the fixed-point firmware computes
        from the same measurements (``aiactl pil --fixed`` checks it on the target).
    outputs : sequence of str, optional
        The traces to record, names from :data:`TRACE_NAMES` (default: every one).  The C
        run writes only these (the others get no buffer), so a run asked for ``y`` and ``u``
        costs less than one with all nine; :attr:`Response.outputs` lists them and reading
        another raises a ``ConfigError``.  The summary is complete either way.

    Returns
    -------
    Response

    Raises
    ------
    TypeError
        If `controller` is not a controller configuration (None, a number, a string, a dict).
    ConfigError
        For bad input, including a run beyond the memory budget (see :func:`simulate_batch`)
        and a name in `outputs` that is not a trace.

    Notes
    -----
    A long run honours Ctrl-C: the C call runs in a worker thread while the
    calling (main) thread waits interruptibly, so KeyboardInterrupt is raised
    at once (the abandoned C call finishes in the background).

    Examples
    --------
    >>> from aiactl import PI, ipa_paper, simulate
    >>> resp = simulate(ipa_paper(), PI(kp=27, ki=3.5), 100.0, t_end=5.0, dt=1e-4)
    >>> round(resp.metrics().overshoot, 2)
    6.62
    >>> lean = simulate(ipa_paper(), PI(kp=27, ki=3.5), 100.0, t_end=5.0, outputs=["y", "u", "kp", "ki"])
    >>> lean.outputs, bool((lean.y == simulate(ipa_paper(), PI(kp=27, ki=3.5), 100.0, t_end=5.0).y).all())
    (('y', 'u', 'kp', 'ki'), True)
    """
    if not _is_controller(controller):
        raise _not_controller(controller, "controller")
    res = simulate_batch(plant, [controller], reference, t_end, dt, substeps=substeps, sensor=sensor,
                         settle_band=settle_band, diverge_limit=diverge_limit, precision=precision,
                         traces=True, labels=[label or getattr(controller, "TYPE", "run")], ess_window=ess_window,
                         hunting=hunting, fixed=fixed, outputs=outputs)
    return res.response(0)


def simulate_batch(plants: Any, controllers: Sequence[ControllerConfig] | ControllerConfig,
                   references: Any = 100.0, t_end: float = 10.0, dt: float = 0.001, *,
                   substeps: int = 1, sensor: Sensor | Sequence[Sensor] | None = None,
                   settle_band: float = 0.02, diverge_limit: float | None = None,
                   precision: str = "double", traces: bool = False,
                   labels: Sequence[str] | None = None, ess_window: float | None = None,
                   hunting: bool = False, workers: int | None = None, fixed: bool = False,
                   positioning: Positioning | Sequence[Positioning] | None = None,
                   outputs: Sequence[str] | None = None) -> BatchResult:
    """Run many closed loops in one call into the C core.

    Each of `plants`, `controllers`, `references` and `sensor` is one item
    (shared by every run) or a sequence with one item per run.  Every run
    gives exactly (bit for bit) what :func:`simulate` gives it.  ``ess_window``
    and ``hunting`` are the summary's hunting figures (see :func:`simulate`;
    off by default here: a batch of PSO evaluations does not need them and
    runs faster without).

    The references are generated by the C core sample by sample from their
    parameters (step, multi-step, ramp, sine; an ``ArrayReference`` is held
    between its own samples there), and the runs go to C in chunks of at most
    a few thousand, spread over `workers` threads (the C core releases the
    GIL): without traces the memory grows with the number of runs only, never
    with runs x samples, and each run gives the same bits in any split.
    The default divergence limit of each run is computed from that run's own
    reference, as :func:`simulate` does.  Before anything is allocated the
    memory the batch needs is estimated (``aiactl.simulate.memory_estimate``) and a batch
    beyond ``aiactl.simulate.memory_budget()`` (4 GiB unless ``AIACTL_MEMORY_BUDGET`` says
    otherwise) is refused.  In the float build a reference beyond float's
    range is refused.

    Parameters
    ----------
    plants : plant or sequence of plants
        TransferFunction, StateSpace, PneumaticPlant or python-control systems.
    controllers : configuration or sequence of configurations
        PI, PID, AIA or NonlinearAIA.
    references : float, Reference or sequence of them
        A number is a step from 0 to it.
    t_end, dt : float
        Horizon and control period, s (the same for every run).
    substeps : int
        Plant sub-steps per control sample.
    sensor : Sensor or sequence of Sensor, optional
        Measurement model per run.
    settle_band : float
        Settling band of the summary, fraction of the step size.
    diverge_limit : float, optional
        As in :func:`simulate`.
    precision : {"double", "float"}
        Build of the C core to run.
    traces : bool
        Also return every run's traces (memory: 9 arrays of n_runs x n_steps, or those of
        `outputs`).
    labels : sequence of str, optional
        Name of each run (default run0, run1, ...).
    ess_window : float, optional
        Length (s) of the last part of the runs over which the hunting figures are taken;
        default 10 % of t_end (as in :func:`simulate`).
    hunting : bool
        Compute the hunting figures, command reversals and max gains of the summary (off by
        default here, so that large batches such as PSO swarms keep their speed).
    workers : int, optional
        Threads the runs are spread over; default every core of the process.  The
        results do not depend on it.
    fixed : bool
        Run the C core's fixed-point controller (see :func:`simulate`); the runs are
        stepped one after the other (``aia_sim_run_fx``), a configuration the
        fixed-point controller does not implement (a PID, a slew limit ...) is refused
        naming the field.

    positioning : Positioning or sequence of Positioning, optional
        The C summary's positioning figures (:data:`POSITIONING_FIELDS`, per run): the summary
        gains those keys and its hunting window is the positioning one (see :class:`Positioning`).
        The linear batch kernel leaves such runs to the C core's single-run loop.
    outputs : sequence of str, optional
        The traces to record (names from :data:`TRACE_NAMES`; default every one); giving
        it records traces (``traces=True`` implied).  The C core writes only these, the
        memory estimate counts only these, and :attr:`BatchResult.traces` holds only these
        (reading another raises a ``KeyError`` that names the recorded ones).

    Returns
    -------
    BatchResult
        Summary figures per run, and traces if ``traces=True``.

    Raises
    ------
    TypeError
        If a controller is not a controller configuration.
    ConfigError
        For bad input (grid, substeps, references, plants, sensors, memory budget).

    Examples
    --------
    >>> from aiactl import PI, ipa_paper, simulate_batch
    >>> res = simulate_batch(ipa_paper(), [PI(kp=k) for k in (10, 27, 50)], 100.0, t_end=5.0)
    >>> res.summary["iae"].shape
    (3,)
    >>> simulate_batch(ipa_paper(), PI(), [50.0, 100.0], t_end=1.0, outputs=["y"]).outputs
    ('y',)
    """
    names = _outputs(outputs)
    traces = bool(traces) or outputs is not None
    core = load(precision)  # type: ignore[arg-type]
    n_steps, t, dt, w0, substeps = _batch_grid(core, t_end, dt, ess_window, substeps)
    ctrls_list = _controller_list(controllers)
    sizes = {len(x) for x in (plants, references, sensor) if isinstance(x, (list, tuple))}
    n_runs = max([len(ctrls_list)] + list(sizes))
    workers = _check_workers(workers)
    if n_runs == 1 and not fixed and positioning is None:
        one = _single_run(core, _one(plants), ctrls_list[0], _one(references), _one(sensor),
                          labels[0] if labels is not None and len(labels) == 1 else "run0" if labels is None else None,
                          n_steps, t, dt, substeps, w0, settle_band, diverge_limit, hunting,
                          names if traces else None)
        if one is not None:
            return one
    shared_guess = not isinstance(references, (list, tuple)) or len(set(map(id, references))) <= 1
    _check_memory(core, n_runs, n_steps, traces, shared_guess, names)
    ctrls_list = _broadcast(ctrls_list if len(ctrls_list) > 1 else ctrls_list[0], n_runs, "controllers")
    inp = _run_inputs(core, plants, references, sensor, n_runs, n_steps, t, dt, diverge_limit)
    labels = list(labels) if labels is not None else [f"run{i}" for i in range(n_runs)]
    if len(labels) != n_runs:
        raise ConfigError(f"{len(labels)} labels for {n_runs} runs")
    cfg_rows, cfg_index = _config_table(core, ctrls_list, dt)

    def rejected(i: int, st: int) -> None:
        raise ConfigError(f"controller {labels[i]} rejected: {core.message(st)}")

    ki = np.fromiter((c.ki for c in ctrls_list), dtype=float, count=n_runs)
    run = _run_batch_fixed if fixed else _run_batch
    pos = None
    if positioning is not None:
        plist = _broadcast(positioning, n_runs, "positioning")
        if not all(isinstance(p, Positioning) for p in plist):
            raise ConfigError("positioning must be a Positioning or a sequence of them, one per run")
        pos = _pos_columns(plist, t)
    table = inp.table
    summary, trace_arrays = run(core, inp.plants, (cfg_rows, cfg_index), ki, rejected, inp.y0s, table, inp.limits,
                                inp.sens, n_steps, dt, substeps, settle_band, w0, hunting,
                                names if traces else None, workers, pos=pos)
    for k in ("overshoot", "rise_time", "settling_time"):  # the C core's step figures: for a step only
        summary[k][inp.not_step] = math.nan

    def r_samples() -> np.ndarray:
        r = _ref_samples(core, table.rows, n_steps).astype(float)
        return r[0] if table.shared else r

    return BatchResult(summary, t, trace_arrays, labels, r_samples() if traces else r_samples, inp.refs, ctrls_list,
                       inp.plants, dt, float(settle_band))


@dataclass(frozen=True, eq=False)
class _RunInputs:
    """What the runs of a batch take besides their controllers (:func:`_run_inputs`)."""

    plants: list[Any]
    refs: list[Any]
    table: _RefTable
    limits: np.ndarray
    y0s: np.ndarray
    sens: dict[str, np.ndarray]
    not_step: np.ndarray


def _run_inputs(core: Core, plants: Any, references: Any, sensor: Any, n_runs: int, n_steps: int, t: np.ndarray,
                dt: float, diverge_limit: float | None) -> _RunInputs:
    """The plants, references (C parameters, shared when identical), divergence limits, start values
    and sensor columns of `n_runs` runs, checked (the part of :func:`simulate_batch` before the controllers)."""
    plants_list = [as_plant(p) for p in _broadcast(plants, n_runs, "plants")]
    refs = [as_reference(r) for r in _broadcast(references, n_runs, "references")]
    no_sensor = Sensor()
    sensors = [s or no_sensor for s in _broadcast(sensor, n_runs, "sensor")]
    shared_ref = all(r is refs[0] or r == refs[0] for r in refs) if not any(
        isinstance(r, np.ndarray) for r in refs) else False
    table = _ref_table(core, refs[:1] if shared_ref else refs, dt, t)
    absmax = _ref_absmax(core, table.rows, n_steps)
    bad = np.flatnonzero(~np.isfinite(absmax))
    if bad.size:
        _check_reference(core, np.array([math.inf]), lambda: float(np.max(np.abs(refs[int(bad[0])].values(t)))))
    sens = {"quantum": np.fromiter((s.quantum for s in sensors), float, n_runs),
            "noise_std": np.fromiter((s.noise_std for s in sensors), float, n_runs),
            "delay": np.fromiter((s.delay for s in sensors), np.int64, n_runs),
            "seed": np.fromiter((s.seed for s in sensors), np.uint64, n_runs)}
    return _RunInputs(plants_list, refs, table, _limits(core, absmax, n_runs, diverge_limit),
                      np.fromiter((ref.r_initial for ref in refs), dtype=float, count=n_runs), sens,
                      np.fromiter((not ref.is_step for ref in refs), dtype=bool, count=n_runs))


def _config_table(core: Core, ctrls_list: Sequence[Any], dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(rows, index): a validated C config per distinct configuration, and the row of each run's.

    Each configuration object is converted (or looked up) once; configurations with the same C
    configuration share a row (a million equal ones take one).
    """
    cfg_index = np.empty(len(ctrls_list), dtype=np.int64)
    by_obj: dict[int, int] = {}
    by_row: dict[bytes, int] = {}
    rows: list[bytes] = []
    for i, cfg in enumerate(ctrls_list):
        g = by_obj.get(id(cfg))
        if g is None:
            row = _config_row(core, cfg, dt)
            g = by_row.setdefault(row, len(rows))
            if g == len(rows):
                rows.append(row)
            by_obj[id(cfg)] = g
        cfg_index[i] = g
    return np.frombuffer(b"".join(rows), dtype=_struct_dtype(core, "aia_ctrl_config")), cfg_index


class BatchRunner:
    """:func:`simulate_batch` called again and again on the same runs with new controllers.

    The plants, references, sensors and options are checked and converted once (the C
    references, divergence limits, start values, sensor columns, plant structs); each call
    converts the controllers and runs the batch.  A call gives the summary
    :func:`simulate_batch` gives for the same arguments, bit for bit (tested).  The PSO of
    :func:`aiactl.tune.tune` evaluates its swarms with it.

    Parameters
    ----------
    plants, references, t_end, dt
        As in :func:`simulate_batch` (one item, or one per run).
    n_runs : int
        Runs of every call (the controllers given to a call: one per run, or one for all).
    substeps, sensor, settle_band, diverge_limit, precision, ess_window, hunting, workers
        As in :func:`simulate_batch`.

    Examples
    --------
    >>> from aiactl import PI, ipa_paper, simulate_batch
    >>> from aiactl.simulate import BatchRunner
    >>> run = BatchRunner(ipa_paper(), 100.0, 5.0, 1e-3, n_runs=3)
    >>> summ = run([PI(kp=k, ki=3.5) for k in (10.0, 27.0, 50.0)])
    >>> ref = simulate_batch(ipa_paper(), [PI(kp=k, ki=3.5) for k in (10.0, 27.0, 50.0)], 100.0, 5.0)
    >>> bool((summ["itae"] == ref.summary["itae"]).all())
    True
    """

    def __init__(self, plants: Any, references: Any, t_end: float, dt: float = 0.001, *, n_runs: int,
                 substeps: int = 1, sensor: Sensor | Sequence[Sensor] | None = None, settle_band: float = 0.02,
                 diverge_limit: float | None = None, precision: str = "double", ess_window: float | None = None,
                 hunting: bool = False, workers: int | None = None) -> None:
        core = self.core = load(precision)  # type: ignore[arg-type]
        t: np.ndarray
        self.n_steps, t, self.dt, self.w0, self.substeps = _batch_grid(core, t_end, dt, ess_window, substeps)
        if not (isinstance(n_runs, numbers.Integral) and n_runs >= 1):
            raise ConfigError(f"n_runs must be an integer >= 1, got {n_runs!r}")
        workers = _check_workers(workers)
        self.n_runs: int = int(n_runs)
        _check_memory(core, self.n_runs, self.n_steps, False, True)
        self.inputs: _RunInputs = _run_inputs(core, plants, references, sensor, self.n_runs, self.n_steps, t,
                                              self.dt, diverge_limit)
        self.settle_band: float = float(settle_band)
        self.hunting: bool = bool(hunting)
        self.workers: int | None = workers

    def __call__(self, controllers: Sequence[ControllerConfig] | ControllerConfig) -> dict[str, np.ndarray]:
        """The summary of the runs with these controllers (:attr:`BatchResult.summary`).

        Parameters
        ----------
        controllers : configuration or sequence of configurations
            One per run, or one for every run.

        Returns
        -------
        dict of ndarray
            One array of length n_runs per entry of :data:`SUMMARY_FIELDS`.

        Raises
        ------
        ConfigError
            A configuration the C core refuses (naming the run), or a count of controllers
            that is neither 1 nor n_runs.
        """
        ctrls_list = _broadcast(_controller_list(controllers), self.n_runs, "controllers")
        cfg_rows, cfg_index = _config_table(self.core, ctrls_list, self.dt)
        ki = np.fromiter((float(c.ki) for c in ctrls_list), dtype=np.float64, count=self.n_runs)
        return self._run(cfg_rows, cfg_index, ki)

    def _run_rows(self, rows: np.ndarray) -> dict[str, np.ndarray]:
        """The summary of the runs with these ``aia_ctrl_config`` rows (one per run, :func:`_struct_dtype`)."""
        if rows.shape != (self.n_runs,):
            raise ConfigError(f"{rows.shape} configuration rows for {self.n_runs} runs")
        return self._run(rows, None, rows["ki"].astype(np.float64))

    def _run(self, cfg_rows: np.ndarray, cfg_index: np.ndarray | None, ki: np.ndarray) -> dict[str, np.ndarray]:
        core, inp = self.core, self.inputs

        def rejected(i: int, st: int) -> None:
            raise ConfigError(f"controller of run {i} rejected: {core.message(st)}")

        summary, _ = _run_batch(core, inp.plants, (cfg_rows, cfg_index) if cfg_index is not None else cfg_rows, ki,
                                rejected, inp.y0s, inp.table, inp.limits, inp.sens, self.n_steps, self.dt,
                                self.substeps, self.settle_band, self.w0, self.hunting, None, self.workers)
        for k in ("overshoot", "rise_time", "settling_time"):
            summary[k][inp.not_step] = math.nan
        return summary


def _one(x: Any) -> Any:
    """The item of a one-run argument (a sequence of one, or the item itself)."""
    return x[0] if isinstance(x, (list, tuple)) and len(x) == 1 else x


def _ref_one(core: Core, ref: Reference, dt: float, n_steps: int) -> tuple[_RefTable, float]:
    """The C reference of one run and its largest |r_k| over the run (as in :func:`simulate_batch`)."""
    table = _ref_table(core, [ref], dt, np.arange(n_steps) * dt)
    return table, float(_ref_absmax(core, table.rows, n_steps)[0])


_ref_one_cached = functools.lru_cache(maxsize=256)(_ref_one)


def _single_run(core: Core, plant: Any, cfg: Any, reference: Any, sensor: Any, label: str | None, n_steps: int,
                t: np.ndarray, dt: float, substeps: int, w0: int, settle_band: float,
                diverge_limit: float | None, hunting: bool, traces: Sequence[str] | None) -> BatchResult | None:
    """One run of a linear plant straight into ``aia_sim_run_ref``, or None for the batch path.

    The structs are those the batch path builds for the run (the plant's cached ``aia_plant`` at
    rest with the same state written, the cached validated configuration, the options, the C
    reference), so the result has the same bits (``tests/test_batch_refs.py``); what the batch
    path spends on columns, chunks and threads is not spent.  Anything out of the ordinary (a
    pneumatic or delayed plant, a reference beyond the build's range, a sequence of plants or
    references given for one run with a shape the batch path checks) takes the batch path.
    """
    if label is None or not isinstance(plant, (TransferFunction, StateSpace)) or plant.delay:
        return None
    if not _is_controller(cfg):
        return None
    ref = _step_of(float(reference)) if type(reference) in (float, int) else as_reference(reference)
    sens = sensor or _NO_SENSOR
    if not isinstance(sens, Sensor):
        return None
    _check_memory(core, 1, n_steps, traces is not None, True, traces)
    ffi, lib = core.ffi, core.lib
    try:
        table, absmax = _ref_one_cached(core, ref, dt, n_steps)
    except TypeError:  # an unhashable reference (an ArrayReference's arrays)
        table, absmax = _ref_one(core, ref, dt, n_steps)
    if not math.isfinite(absmax):
        return None  # refused by the batch path, with its message
    limit = 1000.0 * max(1.0, absmax) if diverge_limit is None else float(diverge_limit)  # as _limits
    if limit > _BIG[core.precision]:
        limit = math.inf
    opts = _opts(core, n_steps, dt, sens, 0.0, settle_band, limit, w0, hunting)
    try:
        row, rest = _linear_row_cached(core, plant, dt, substeps)
    except TypeError:  # an unhashable plant
        row, rest = _linear_row(core, plant, dt, substeps)
    p = ffi.new("aia_plant *")
    ffi.memmove(p, row, row.size)
    y0 = float(ref.r_initial)
    u0 = 0.0
    if y0 != 0.0:  # at rest at y0: the state and input of _PlantRows.fill
        if isinstance(rest, ConfigError):
            raise rest
        g, dc = rest
        u0a = np.array([y0]) / dc
        with np.errstate(over="ignore", invalid="ignore"):
            xr = (g[None, :] * u0a[:, None]).astype(core.dtype)
        if not np.all(np.isfinite(xr)):
            return None  # aia_lss_init's error, through the batch path
        xb = xr.tobytes()
        base = ffi.cast("char *", p)
        ffi.memmove(base + _OFF[core.precision][0], xb, len(xb))
        ffi.memmove(base + _OFF[core.precision][1], xb, len(xb))
        u0 = float(u0a[0])
    ccfg = ffi.new("aia_ctrl_config *")
    ffi.memmove(ccfg, _config_row(core, cfg, dt), ffi.sizeof("aia_ctrl_config"))
    ctrl = ffi.new("aia_ctrl *")
    st = lib.aia_ctrl_init(ctrl, ccfg)
    if st != 0:
        raise ConfigError(f"controller {label} rejected: {core.message(st)}")
    if u0 != 0.0:
        if cfg.ki == 0:
            raise ConfigError("a reference starting away from 0 needs ki != 0 to hold the plant there")
        check(core, lib.aia_ctrl_set_integral_term(ctrl, u0), "aia_ctrl_set_integral_term")
        check(core, lib.aia_ctrl_set_last_output(ctrl, u0), "aia_ctrl_set_last_output")
    o = ffi.new("aia_sim_opts *")
    opts["y_initial"] = y0
    for k, v in opts.items():
        setattr(o, k, v)
    trace_arrays: Traces | None = None
    tr = ffi.NULL
    if traces is not None:  # one block of the real traces asked for (each a (1, n_steps) view), and the flags
        real_names = [k for k in traces if k != "flags"]
        block = np.empty((len(real_names), 1, n_steps), dtype=core.dtype)
        trace_arrays = Traces((k, block[i]) for i, k in enumerate(real_names))
        tr = ffi.new("aia_trace *")  # the traces not asked for stay NULL: the C run does not write them
        base_p = ffi.cast(_REAL_PTR[core.precision], ffi.from_buffer(block))
        for i, k in enumerate(real_names):
            setattr(tr, k, base_p + i * n_steps)
        if "flags" in traces:
            trace_arrays["flags"] = np.zeros((1, n_steps), dtype=np.uint32)
            tr.flags = ffi.cast("unsigned int *", ffi.from_buffer(trace_arrays["flags"]))
    ref_ptr, ref_rows = _ref_ptr(core, table.rows)
    sm = ffi.new("aia_summary *")
    keep = (ref_rows, table, trace_arrays, p, ctrl, o, tr, sm)
    if n_steps * substeps < _THREAD_WORK:
        st = lib.aia_sim_run_ref(ctrl, p, o, ref_ptr, tr, sm)
    else:
        st = _call_interruptibly(n_steps * substeps, keep, lib.aia_sim_run_ref, ctrl, p, o, ref_ptr, tr, sm)
    if st < 0:
        check(core, st, "aia_sim_run_ref")
    # one array of the real figures and one of the counts, each field a one-element view
    reals = np.array([getattr(sm, k) for k in _REAL_SUMMARY], dtype=float)
    if not ref.is_step:  # the C core's step figures only mean something for a step reference
        reals[_STEP_FIGURES] = math.nan
    ints = np.array([getattr(sm, k) for k in _INT_SUMMARY], dtype=np.int64)
    summary = {k: reals[i:i + 1] for i, k in enumerate(_REAL_SUMMARY)}
    summary.update((k, ints[i:i + 1]) for i, k in enumerate(_INT_SUMMARY))
    summary = {k: summary[k] for k in SUMMARY_FIELDS}

    def r_samples() -> np.ndarray:
        r: np.ndarray = _ref_samples(core, table.rows, n_steps).astype(float, copy=False)[0]
        return r

    return BatchResult(summary, t, trace_arrays, [label], r_samples, [ref], [cfg], [plant], dt, float(settle_band))


_NO_SENSOR = Sensor()
#: The fields of a Response read through its __getattribute__: the traces (None: not recorded), r (lazy).
_LAZY_FIELDS = frozenset(TRACE_NAMES + ("r",))
_REAL_PTR = {"double": "double *", "float": "float *"}


@functools.lru_cache(maxsize=64)
def _step_of(final: float) -> Step:
    """``as_reference(final)``: the step from 0 to a number (one frozen object per value)."""
    return Step(final=final)


_REAL_SUMMARY = tuple(k for k in SUMMARY_FIELDS if k not in _INT_SUMMARY)
_STEP_FIGURES = [_REAL_SUMMARY.index(k) for k in ("overshoot", "rise_time", "settling_time")]
#: Largest finite value of each build (a divergence limit beyond it is no limit).
_BIG = {"double": float(np.finfo(np.float64).max), "float": float(np.finfo(np.float32).max)}


def _batch_grid(core: Core, t_end: float, dt: float, ess_window: float | None,
                substeps: Any) -> tuple[int, np.ndarray, float, int, int]:
    """(n_steps, t, dt, first sample of the hunting window, substeps) of a batch, checked."""
    if type(t_end) is float and type(dt) is float and type(substeps) is int and (
            ess_window is None or type(ess_window) is float):
        got = _grid_cached(core.precision, t_end, dt, ess_window, substeps)  # a repeated call: checked before
        if got is not None:
            n_steps, t0, w0 = got
            return n_steps, t0.copy(), dt, w0, substeps
    n_steps, t = _grid(float(t_end), float(dt))
    dt = float(dt)
    w0 = window_start(n_steps, dt, ess_window)
    max_sub = int(core.lib.AIA_MAX_SUBSTEPS)  # the C core's bound (aia_plant.h)
    if isinstance(substeps, bool) or not isinstance(substeps, numbers.Integral) or not 1 <= substeps <= max_sub:  # type: ignore[operator]
        raise ConfigError(f"substeps must be an integer in 1..{max_sub} (AIA_MAX_SUBSTEPS), got {substeps!r}")
    return n_steps, t, dt, w0, int(substeps)


@functools.lru_cache(maxsize=64)
def _grid_cached(precision: str, t_end: float, dt: float, ess_window: float | None,
                 substeps: int) -> tuple[int, np.ndarray, int] | None:
    """(n_steps, t, first sample of the hunting window) of valid arguments, else None (the error is
    raised by the checks of :func:`_batch_grid`).  Its t is never handed out: callers copy it."""
    try:
        # substeps as a NumPy integer: the checks of _batch_grid, not this cache again
        n_steps, t, _, w0, _ = _batch_grid(load(precision), float(t_end), float(dt), ess_window,  # type: ignore[arg-type]
                                           np.int64(substeps))
    except ConfigError:
        return None
    return n_steps, t, w0


def _check_reference(core: Core, r_arr: np.ndarray, largest: Any) -> None:
    """Refuse a reference beyond the build's range (`largest()`: its largest |value|, for the message)."""
    if not np.all(np.isfinite(r_arr)):
        raise ConfigError(f"the reference reaches {largest():g}, beyond the range of the {core.precision} build of "
                          f"the C core (largest finite {float(np.finfo(core.dtype).max):.4g}); scale the problem or "
                          "use precision 'double'")


def _limits(core: Core, absmax: np.ndarray, n_runs: int, diverge_limit: float | None) -> np.ndarray:
    """The divergence limit of each run: the given one, or 1000 max(1, max |r|) of the run's own reference
    (`absmax`: one value per run, or one shared)."""
    if diverge_limit is None:
        limits = np.broadcast_to(1000.0 * np.maximum(1.0, absmax), (n_runs,)).astype(float)
    else:
        limits = np.full(n_runs, diverge_limit, dtype=float)
    big = float(np.finfo(core.dtype).max)
    limits[limits > big] = math.inf  # beyond the build's range: no limit
    return limits


def _summary_arrays(core: Core, sums_c: Any, pos: bool = False) -> dict[str, np.ndarray]:
    """The summary figures of an ``aia_summary[]``, one array per field (ints for the counts;
    `pos`: with :data:`POSITIONING_FIELDS`)."""
    sarr = np.frombuffer(core.ffi.buffer(sums_c), dtype=_struct_dtype(core, "aia_summary"))
    return {k: (sarr[k].astype(float) if k not in _INT_SUMMARY else sarr[k].astype(np.int64))
            for k in SUMMARY_FIELDS + (POSITIONING_FIELDS if pos else ())}


def _run_batch_fixed(core: Core, plants_list: Sequence[Any], cfgs: Any, ki: np.ndarray, rejected: Any,
                     y0s: np.ndarray, refs: _RefTable, limits: np.ndarray, sensors: Mapping[str, Any], n_steps: int,
                     dt: float, substeps: int, settle_band: float, w0: int, hunting: bool,
                     traces: Sequence[str] | bool | None, workers: int | None = None,
                     pos: Mapping[str, np.ndarray] | None = None) -> tuple[dict[str, np.ndarray], Traces | None]:
    """:func:`_run_batch` with the fixed-point controller: ``aia_sim_run_fx`` run by run.

    Each run's ``aia_ctrl_config`` is converted by ``aia_fx_config_from_real_check`` (a
    feature the fixed-point controller does not implement is refused, naming the field).
    Without ``traces`` one scratch trace is reused (the C summary is computed from it).  The runs
    are stepped one after the other in this thread (`workers` is not used).
    """
    del ki, workers  # the fixed-point controller has no bumpless start: refused below
    traces = _trace_list(traces)
    ffi, lib = core.ffi, core.lib
    cfg_rows, cfg_index = cfgs if isinstance(cfgs, tuple) else (cfgs, None)
    cfg_all = np.ascontiguousarray(cfg_rows[cfg_index] if cfg_index is not None else cfg_rows)
    n_runs = len(cfg_all)
    plants_c = ffi.new("aia_plant[]", n_runs)
    pbuf = np.frombuffer(ffi.buffer(plants_c), dtype=np.uint8).reshape(n_runs, ffi.sizeof("aia_plant"))
    u0s = _PlantRows(core, plants_list, dt, substeps).fill(0, n_runs, y0s, pbuf)
    rings = _delay_rings(core, plants_list, u0s, dt, substeps, pbuf)
    cfg_p = ffi.cast("aia_ctrl_config *", ffi.from_buffer(cfg_all))
    fxs = ffi.new("aia_fx_ctrl[]", n_runs)
    fcfg = ffi.new("aia_fx_config *")
    bad = ffi.new("const char **")
    for i in range(n_runs):
        st = lib.aia_fx_config_from_real_check(fcfg, cfg_p + i, bad)
        if st != 0:
            field = ffi.string(bad[0]).decode() if bad[0] != ffi.NULL else None
            raise ConfigError(f"controller run {i}: not for the fixed-point controller: {core.message(st)}"
                              + (f" (field {field})" if field else ""))
        st = lib.aia_fx_init(fxs + i, fcfg)
        if st != 0:
            rejected(i, st)
        if u0s[i] != 0.0:
            raise ConfigError(f"run {i}: the plant's rest input at the reference's start is {u0s[i]:g}; the "
                              "fixed-point controller has no bumpless start: start the reference at the plant's "
                              "rest position (0 for a linear plant)")
    opts_c = ffi.new("aia_sim_opts *")
    cols: dict[str, Any] = _opts(core, n_steps, dt, Sensor(), 0.0, settle_band, 1.0, w0, hunting)
    names = ("quantum", "noise_std", "delay", "seed")
    keys = ("y_quantum", "noise_std", "delay_samples", "noise_seed")
    out_tr = (Traces((k, np.empty((n_runs, n_steps), dtype=core.dtype)) for k in traces if k != "flags")
              if traces is not None else None)
    if out_tr is not None and traces is not None and "flags" in traces:
        out_tr["flags"] = np.zeros((n_runs, n_steps), dtype=np.uint32)
    scratch = {k: np.empty(n_steps, dtype=core.dtype) for k in _TRACE_FIELDS}
    scratch["flags"] = np.zeros(n_steps, dtype=np.uint32)
    tr = ffi.new("aia_trace *")
    sums_c = ffi.new("aia_summary[]", n_runs)
    for i in range(n_runs):
        for name, key in zip(names, keys):
            cols[key] = sensors[name][i]
        cols["diverge_limit"], cols["y_initial"] = float(limits[i]), float(y0s[i])
        if not cols["diverge_limit"] > 0:
            _opts(core, n_steps, dt, Sensor(), 0.0, settle_band, cols["diverge_limit"], w0, hunting)
        for k, v in cols.items():
            setattr(opts_c, k, int(v) if k in ("noise_seed", "delay_samples", "n_steps", "win_start", "hunt")
                    else v)
        for k, a in (pos or {}).items():
            setattr(opts_c, k, int(a[i]) if a.dtype.kind == "i" else float(a[i]))
        # the traces asked for, the scratch rows for the others (aia_sim_run_fx needs y, u, the gains, flags)
        arrs = {**scratch, **{k: a[i] for k, a in out_tr.items()}} if out_tr is not None else scratch
        for k in _TRACE_FIELDS:
            setattr(tr, k, ffi.cast(f"{core.real} *", ffi.from_buffer(arrs[k])))
        tr.flags = ffi.cast("unsigned int *", ffi.from_buffer(arrs["flags"]))
        r_row = np.ascontiguousarray(_ref_samples(core, refs.chunk(i, i + 1), n_steps)[0])
        st = lib.aia_sim_run_fx(fxs + i, plants_c + i, opts_c, ffi.cast(f"{core.real} *", ffi.from_buffer(r_row)),
                                tr, sums_c + i)
        if st == lib.AIA_ERR_PNEU_STEPS:
            raise ConfigError(f"{core.message(st)}: use a shorter dt (or a larger dt_int); dt = {dt:g} s")
        check(core, st, "aia_sim_run_fx")
    del rings  # alive until here: the plants' delay lines
    return _summary_arrays(core, sums_c, pos is not None), out_tr


def _chunk_runs(core: Core, n_runs: int, work_per_run: int, workers: int) -> int:
    """Runs per C call: about four chunks per worker (load balance), each worth at least ~1 ms of C
    work, whole kernel blocks, at most :data:`_CHUNK_MAX`."""
    if workers <= 1:
        return min(n_runs, _CHUNK_MAX) or 1
    lanes = 32 if core.precision == "float" else 16  # AIA_BLK: a chunk of whole blocks
    size = max(-(-n_runs // (4 * workers)), -(-60_000 // max(work_per_run, 1)))
    size = -(-size // lanes) * lanes
    return max(1, min(size, _CHUNK_MAX, n_runs))


class _Workers:
    """The batch threads of the process: daemon threads started on first need and kept, fed
    from one queue (a PSO's hundreds of small batches do not start two threads each)."""

    def __init__(self) -> None:
        self._reset()
        if hasattr(os, "register_at_fork"):  # a forked child has none of the parent's threads
            os.register_at_fork(after_in_child=self._reset)

    def _reset(self) -> None:
        self._jobs: queue.SimpleQueue[Any] = queue.SimpleQueue()
        self._lock = threading.Lock()
        self._threads: list[threading.Thread] = []
        self.idents: set[int] = set()

    def ensure(self, n: int) -> None:
        """At least n threads."""
        with self._lock:
            while len(self._threads) < n:
                th = threading.Thread(target=self._loop, name=f"aiactl-batch-{len(self._threads)}", daemon=True)
                th.start()
                self._threads.append(th)

    def submit(self, job: Any) -> None:
        self._jobs.put(job)

    def _loop(self) -> None:
        self.idents.add(threading.get_ident())
        while True:
            self._jobs.get()()


_WORKERS = _Workers()


def _run_chunks(n_chunks: int, workers: int, fn: Any) -> None:
    """fn(c) for c in 0 .. n_chunks - 1 on up to `workers` threads, in index order per thread.

    The first error in index order is raised (no chunk after a failed one is started), after every
    started chunk is finished.  Ctrl-C in the calling thread starts no further chunk and raises at
    once (the C calls in progress finish in the background, on buffers their threads hold).  The
    threads are the process's batch threads (:class:`_Workers`); a batch started from one of them
    runs in that thread.
    """
    if workers <= 1 or n_chunks <= 1 or threading.get_ident() in _WORKERS.idents:
        for c in range(n_chunks):
            fn(c)
        return
    lock = threading.Lock()
    n_threads = min(workers, n_chunks)
    state = {"next": 0, "stop": n_chunks, "active": n_threads}
    errors: dict[int, BaseException] = {}
    done = threading.Event()

    def worker() -> None:
        try:
            while True:
                with lock:
                    c = state["next"]
                    if c >= state["stop"]:
                        return
                    state["next"] = c + 1
                try:
                    fn(c)
                except BaseException as exc:  # handed to the calling thread
                    with lock:
                        errors[c] = exc
                        state["stop"] = min(state["stop"], c)
                    return
        finally:
            with lock:
                state["active"] -= 1
                if state["active"] == 0:
                    done.set()

    _WORKERS.ensure(n_threads)
    for _ in range(n_threads):
        _WORKERS.submit(worker)
    try:
        done.wait()  # interruptible
    except BaseException:
        with lock:
            state["stop"] = 0
        raise
    if errors:
        raise errors[min(errors)]


def _run_batch(core: Core, plants_list: Sequence[Any], cfgs: Any, ki: np.ndarray, rejected: Any,
               y0s: np.ndarray, refs: _RefTable, limits: np.ndarray, sensors: Mapping[str, Any], n_steps: int,
               dt: float, substeps: int, settle_band: float, w0: int, hunting: bool,
               traces: Sequence[str] | bool | None, workers: int | None = None,
               pos: Mapping[str, np.ndarray] | None = None) -> tuple[dict[str, np.ndarray], Traces | None]:
    """The C batch of runs given as arrays: (summary, the traces named in `traces` or None).

    cfgs holds one ``aia_ctrl_config`` per run (rows of :func:`_struct_dtype`), or (rows, index):
    run i takes ``rows[index[i]]``; each is validated by ``aia_ctrl_init`` (`rejected(i, status)`
    raises for run i); ki their integral gains (a run starting away from 0 needs one); refs the C
    references (:func:`_ref_table`: one per run, or one shared); sensors the columns ``quantum``,
    ``noise_std``, ``delay`` and ``seed``.  The runs go to C in chunks (:func:`_chunk_runs`) on
    `workers` threads (default every core): the C structs exist for the chunks in flight only, and
    every run gives the same bits in any split.
    """
    ffi, lib = core.ffi, core.lib
    traces = _trace_list(traces)
    n_runs = len(ki)
    workers = _check_workers(workers) or _default_workers()
    cfg_rows, cfg_index = cfgs if isinstance(cfgs, tuple) else (cfgs, None)
    cfg_rows = np.ascontiguousarray(cfg_rows)
    plant_rows = _PlantRows(core, plants_list, dt, substeps)
    psize = ffi.sizeof("aia_plant")
    init, set_i, set_u = lib.aia_ctrl_init, lib.aia_ctrl_set_integral_term, lib.aia_ctrl_set_last_output

    # options: checked once, then one column per field
    odt = _struct_dtype(core, "aia_sim_opts")
    cols: dict[str, Any] = _opts(core, n_steps, dt, Sensor(), 0.0, settle_band, 1.0, w0, hunting)
    if not np.all(limits > 0):
        _opts(core, n_steps, dt, Sensor(), 0.0, settle_band, float(limits[~(limits > 0)][0]), w0, hunting)
    per_run = {"y_quantum": sensors["quantum"], "noise_std": sensors["noise_std"],
               "delay_samples": sensors["delay"], "diverge_limit": limits, "y_initial": y0s,
               "noise_seed": sensors["seed"], **(pos or {})}
    for k in per_run:
        cols.pop(k, None)
    fields = SUMMARY_FIELDS + (POSITIONING_FIELDS if pos is not None else ())

    # results: the summary columns (and the traces, on request) of the whole batch
    summary = {k: np.empty(n_runs, dtype=np.int64 if k in _INT_SUMMARY else float) for k in fields}
    sdt = _struct_dtype(core, "aia_summary")
    trace_arrays: Traces | None = None
    if traces is not None:  # the traces not asked for stay NULL in every aia_trace: C does not write them
        trace_arrays = Traces((k, np.empty((n_runs, n_steps), dtype=core.dtype)) for k in traces if k != "flags")
        if "flags" in traces:
            trace_arrays["flags"] = np.zeros((n_runs, n_steps), dtype=np.uint32)
    sub = max(substeps, int(getattr(plants_list[0], "default_substeps", 1)))
    chunk = _chunk_runs(core, n_runs, n_steps * sub, workers)
    n_chunks = -(-n_runs // chunk)

    def run_chunk(c: int) -> None:
        lo, hi = c * chunk, min(n_runs, (c + 1) * chunk)
        m = hi - lo
        plants_c = ffi.new("aia_plant[]", m)
        ctrls_c = ffi.new("aia_ctrl[]", m)
        pbuf = np.frombuffer(ffi.buffer(plants_c), dtype=np.uint8).reshape(m, psize)
        u0s = plant_rows.fill(lo, hi, y0s[lo:hi], pbuf)
        rings = _delay_rings(core, plants_list[lo:hi], u0s, dt, substeps, pbuf)
        cf = cfg_rows[cfg_index[lo:hi]] if cfg_index is not None else cfg_rows[lo:hi]
        cfg_p = ffi.cast("aia_ctrl_config *", ffi.from_buffer(cf))
        for j in range(m):
            st = init(ctrls_c + j, cfg_p + j)
            if st != 0:
                rejected(lo + j, st)
            u0 = u0s[j]
            if u0 != 0.0:
                # bumpless start at the equilibrium: the integral term carries u0
                if ki[lo + j] == 0:
                    raise ConfigError("a reference starting away from 0 needs ki != 0 to hold the plant there")
                check(core, set_i(ctrls_c + j, u0), "aia_ctrl_set_integral_term")
                check(core, set_u(ctrls_c + j, u0), "aia_ctrl_set_last_output")
        opts_c = ffi.new("aia_sim_opts[]", m)
        oarr = np.frombuffer(ffi.buffer(opts_c), dtype=odt)
        for k, v in cols.items():  # the keys of _opts, one column each (the per-run assignment's casts)
            oarr[k] = v
        for k, v in per_run.items():
            oarr[k] = v[lo:hi]
        traces_c = ffi.NULL
        if trace_arrays is not None:
            traces_c = ffi.new("aia_trace[]", m)
            base = {k: ffi.cast(f"{core.real} *", ffi.from_buffer(a)) for k, a in trace_arrays.items() if k != "flags"}
            fbase = (ffi.cast("unsigned int *", ffi.from_buffer(trace_arrays["flags"])) if "flags" in trace_arrays
                     else None)
            for j in range(m):
                tr = traces_c[j]
                off = (lo + j) * n_steps
                for k, b in base.items():
                    setattr(tr, k, b + off)
                if fbase is not None:
                    tr.flags = fbase + off
        ref_ptr, ref_rows = _ref_ptr(core, refs.chunk(lo, hi))
        sums_c = ffi.new("aia_summary[]", m)
        keep = (ref_rows, refs, trace_arrays, plants_c, ctrls_c, opts_c, traces_c, sums_c, cf, rings)
        st = _call_interruptibly(m * n_steps * sub, keep, lib.aia_sim_batch_ref, m, ctrls_c, plants_c, opts_c, 1,
                                 ref_ptr, 0 if refs.shared else 1, traces_c, sums_c)
        if st == lib.AIA_ERR_PNEU_STEPS:  # an input the plant cannot take: bad input, not a failure of the run
            raise ConfigError(f"{core.message(st)}: use a shorter dt (or a larger dt_int); dt = {dt:g} s")
        check(core, st, "aia_sim_batch_ref")
        sarr = np.frombuffer(ffi.buffer(sums_c), dtype=sdt)
        for k in fields:
            summary[k][lo:hi] = sarr[k]

    _run_chunks(n_chunks, workers, run_chunk)
    return summary, trace_arrays


def open_loop(plant: Any, u: np.ndarray, dt: float, quantum: float = 0.0, substeps: int = 1, *,
              y0: float = 0.0) -> np.ndarray:
    """Open-loop response: output samples of a plant for input samples held over each period.

    Parameters
    ----------
    plant : TransferFunction, StateSpace or PneumaticPlant
        The plant, at rest at t = 0.
    u : ndarray
        Input samples u_k, each held over [t_k, t_k + dt).
    dt : float
        Sample period, s.
    quantum : float
        Output quantisation (round to nearest); 0 = none.
    substeps : int
        Plant sub-steps per sample (a linear plant: exact at any; a delay's fraction is split there).
    y0 : float
        Output the plant rests at before the first input (the pneumatic plant: its position, mm;
        a linear plant: the steady state of the input y0 / dc gain); default 0.

    Returns
    -------
    ndarray
        y_k, measured at t_k = k dt with u_{k-1} held (y_0 at rest).

    Raises
    ------
    ConfigError
        When the output is not finite (unstable plant or too large an input).

    Examples
    --------
    >>> import numpy as np
    >>> from aiactl import TransferFunction
    >>> y = open_loop(TransferFunction([1.0], [1.0, 1.0]), np.ones(3), 1.0)
    >>> [round(float(v), 6) for v in y]
    [0.0, 0.632121, 0.864665]
    """
    core = load("double")
    p, _ = _plant_struct(core, plant, dt, substeps, float(y0))
    y = np.empty(u.size)
    out = core.ffi.new("double *")
    lib = core.lib
    held = 0.0
    for k in range(u.size):
        lib.aia_plant_output(p, held, out)
        y[k] = out[0]
        lib.aia_plant_advance(p, float(u[k]), dt)
        held = float(u[k])
    if quantum > 0:
        y = quantum * np.round(y / quantum)
    if not np.all(np.isfinite(y)):
        k = int(np.flatnonzero(~np.isfinite(y))[0])
        raise ConfigError(f"the plant's output is not finite from sample {k} (t = {k * dt:g} s) on: "
                          "the plant is unstable or the amplitude too large for it")
    return y
