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
from .references import Reference, Step, as_reference
from .sensor import Sensor
from ._toml import atomic_write_text
from .plotting import plot_response

__all__ = ["Sensor", "Response", "BatchResult", "simulate", "simulate_batch", "SUMMARY_FIELDS", "FLAGS",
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

#: Integer-valued summary fields.
_INT_SUMMARY = ("n_faults", "diverged_at", "n_reversals")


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


def memory_estimate(core: Core, n_runs: int, n_steps: int, *, traces: bool, shared_reference: bool) -> int:
    """Bytes :func:`simulate_batch` allocates for `n_runs` runs of `n_steps` samples (before it does).

    Counts the C structs of each run (plant, controller, options, summary,
    trace pointers), the reference samples, the summary arrays, the time grid
    and, with traces, the eight trace arrays and the flags.
    """
    ffi = core.ffi
    item = core.dtype.itemsize
    per_run = sum(ffi.sizeof(t) for t in ("aia_plant", "aia_ctrl", "aia_sim_opts", "aia_summary", "aia_trace"))
    per_run += 8 * (len(SUMMARY_FIELDS) + 1) + 512  # summary arrays, Python objects of the run
    ref = n_steps * item if shared_reference else n_runs * n_steps * (item + 8)  # + the float64 copy kept
    tr = n_runs * n_steps * (len(_TRACE_FIELDS) * item + 4) if traces else 0
    return n_runs * per_run + ref + tr + 8 * n_steps


def _check_memory(core: Core, n_runs: int, n_steps: int, traces: bool, shared: bool) -> None:
    need = memory_estimate(core, n_runs, n_steps, traces=traces, shared_reference=shared)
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


def _fill_plants(core: Core, plants: Sequence[Any], y0s: np.ndarray, dt: float, substeps: int,
                 pbuf: np.ndarray) -> np.ndarray:
    """Write the ``aia_plant`` of every run into the rows of pbuf (bytes); the equilibrium inputs.

    Each distinct plant object is discretised once.  A linear plant's struct is
    built once (at rest at 0) and its state written per run: g * (y0 / dc), the
    same operations as :func:`_plant_struct` (so the same bits).  Any other plant
    is built once per distinct y0.
    """
    ffi = core.ffi
    item = core.dtype.itemsize
    off_x = ffi.offsetof("aia_plant", "m") + ffi.offsetof("aia_lss", "x")
    off_x0 = ffi.offsetof("aia_plant", "m") + ffi.offsetof("aia_lss", "x0")
    u0s = np.zeros(len(plants))
    groups: dict[int, list[int]] = {}
    for i, pl in enumerate(plants):
        groups.setdefault(id(pl), []).append(i)
    for rows in groups.values():
        pl = plants[rows[0]]
        if hasattr(pl, "c_plant"):
            cache: dict[float, tuple[np.ndarray, float]] = {}
            for i in rows:
                y0 = float(y0s[i])
                if y0 not in cache:
                    p, u0 = pl.c_plant(core, dt, substeps, y0)
                    cache[y0] = (np.frombuffer(bytes(ffi.buffer(p)), dtype=np.uint8), u0)
                pbuf[i], u0s[i] = cache[y0]
            continue
        Ad, Bd, C, D = _lss_matrices(core, pl, dt, substeps)
        n = Ad.shape[0]
        pbuf[rows] = np.frombuffer(bytes(ffi.buffer(_lss_plant(core, Ad, Bd, C, D, np.zeros(n), substeps))),
                                   dtype=np.uint8)
        idx = np.asarray(rows)
        idx = idx[y0s[idx] != 0.0]
        if idx.size == 0:
            continue
        g, dc = _rest_gain(Ad, Bd, C, D)
        u0 = y0s[idx] / dc
        with np.errstate(over="ignore", invalid="ignore"):
            x0 = g[None, :] * u0[:, None]
            xr = x0.astype(core.dtype)
        bad = ~np.all(np.isfinite(xr), axis=1)
        if bad.any():  # aia_lss_init refuses it: the error of the one-run path
            _plant_struct(core, pl, dt, substeps, float(y0s[idx[bad][0]]))
        xb = np.ascontiguousarray(xr).view(np.uint8).reshape(idx.size, n * item)
        pbuf[idx, off_x:off_x + n * item] = xb
        pbuf[idx, off_x0:off_x0 + n * item] = xb
        u0s[idx] = u0
    return u0s


def _reference_rows(refs: Sequence[Reference], t: np.ndarray, dtype: np.dtype) -> np.ndarray:
    """The references on the grid, one row per run, in the core's type.

    Steps are evaluated together, per switching instant (the expression of
    :meth:`~aiactl.references.Step.values`); any other reference by its own ``values``.
    """
    out = np.empty((len(refs), t.size), dtype=dtype)
    steps: dict[float, list[int]] = {}
    for i, r in enumerate(refs):
        if type(r) is Step:
            steps.setdefault(r.t_step, []).append(i)
        else:
            out[i] = r.values(t)
    for ts, rows in steps.items():
        sel: Any = slice(rows[0], rows[-1] + 1) if rows[-1] - rows[0] + 1 == len(rows) else rows
        _fill_steps(out, sel, np.array([refs[i].initial for i in rows], dtype=float),  # type: ignore[union-attr]
                    np.array([refs[i].final for i in rows], dtype=float), ts, t)  # type: ignore[union-attr]
    return out


def _fill_steps(out: np.ndarray, sel: Any, ini: np.ndarray, fin: np.ndarray, t_step: float, t: np.ndarray) -> None:
    """Rows `sel` of `out`: steps from ini to fin at t_step (the expression of ``Step.values``)."""
    mask = t >= t_step - 1e-12
    fin_ = fin.astype(out.dtype)[:, None]
    ini_ = ini.astype(out.dtype)[:, None]
    k0 = int(np.argmax(mask)) if mask.any() else t.size
    if mask[k0:].all():  # t increases: initial before the step, final from it on (two fills)
        out[sel, :k0] = ini_
        out[sel, k0:] = fin_
    else:
        out[sel] = np.where(mask[None, :], fin_, ini_)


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
    """

    t: np.ndarray
    r: np.ndarray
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
        return step_metrics(self.t[sl] - self.t[k0], self.y[sl], r_initial=ref.r_initial, r_final=ref.r_final,
                            u=self.u[sl], r=self.r[sl], **kwargs)

    def to_csv(self, path: str | Path) -> Path:
        """Write t, r, y, ym, u, e, kp, ki, kd, eta, i_term, flags as CSV (atomically).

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
        cols = ["t", "r", "y", "ym", "u", "e", "kp", "ki", "kd", "eta", "i_term"]
        w.writerow(cols + ["flags"])
        data = np.column_stack([getattr(self, c) for c in cols])
        for row, fl in zip(data, self.flags):
            w.writerow([repr(float(v)) for v in row] + [int(fl)])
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
    traces : dict of ndarray or None
        (n_runs, n_steps) arrays y, ym, u, kp, ki, kd, eta, i_term, flags.
    labels : list of str
        Name of each run.
    r : ndarray
        The reference on the grid: (n_steps,) if shared, else (n_runs, n_steps).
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
    traces: dict[str, np.ndarray] | None
    labels: list[str]
    r: np.ndarray
    references: list[Any]
    controllers: list[Any]
    plants: list[Any]
    dt: float
    settle_band: float = 0.02

    def __len__(self) -> int:
        return len(self.labels)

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
        r = self.r[i] if self.r.ndim == 2 else self.r
        summ = {k: float(v[i]) for k, v in self.summary.items()}
        return Response(self.t, r, tr["y"][i], tr["ym"][i], tr["u"][i], tr["kp"][i], tr["ki"][i],
                        tr["kd"][i], tr["eta"][i], tr["i_term"][i], tr["flags"][i], summ,
                        self.references[i], self.controllers[i], self.plants[i], self.dt, self.labels[i],
                        self.settle_band)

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
             hunting: bool = True) -> Response:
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

    Returns
    -------
    Response

    Raises
    ------
    TypeError
        If `controller` is not a controller configuration (None, a number, a string, a dict).
    ConfigError
        For bad input, including a run beyond the memory budget (see :func:`simulate_batch`).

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
    """
    if not _is_controller(controller):
        raise _not_controller(controller, "controller")
    res = simulate_batch(plant, [controller], reference, t_end, dt, substeps=substeps, sensor=sensor,
                         settle_band=settle_band, diverge_limit=diverge_limit, precision=precision,
                         traces=True, labels=[label or getattr(controller, "TYPE", "run")], ess_window=ess_window,
                         hunting=hunting)
    return res.response(0)


def simulate_batch(plants: Any, controllers: Sequence[ControllerConfig] | ControllerConfig,
                   references: Any = 100.0, t_end: float = 10.0, dt: float = 0.001, *,
                   substeps: int = 1, sensor: Sensor | Sequence[Sensor] | None = None,
                   settle_band: float = 0.02, diverge_limit: float | None = None,
                   precision: str = "double", traces: bool = False,
                   labels: Sequence[str] | None = None, ess_window: float | None = None,
                   hunting: bool = False) -> BatchResult:
    """Run many closed loops in one call into the C core.

    Each of `plants`, `controllers`, `references` and `sensor` is one item
    (shared by every run) or a sequence with one item per run.  Every run
    gives exactly (bit for bit) what :func:`simulate` gives it.  ``ess_window``
    and ``hunting`` are the summary's hunting figures (see :func:`simulate`;
    off by default here: a batch of PSO evaluations does not need them and
    runs faster without).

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
        Also return every run's traces (memory: 9 arrays of n_runs x n_steps).
    labels : sequence of str, optional
        Name of each run (default run0, run1, ...).
    ess_window : float, optional
        Length (s) of the last part of the runs over which the hunting figures are taken;
        default 10 % of t_end (as in :func:`simulate`).
    hunting : bool
        Compute the hunting figures, command reversals and max gains of the summary (off by
        default here, so that large batches such as PSO swarms keep their speed).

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
    """
    core = load(precision)  # type: ignore[arg-type]
    n_steps, t, dt, w0, substeps = _batch_grid(core, t_end, dt, ess_window, substeps)
    ctrls_list = _controller_list(controllers)
    sizes = {len(x) for x in (plants, references, sensor) if isinstance(x, (list, tuple))}
    n_runs = max([len(ctrls_list)] + list(sizes))
    shared_guess = not isinstance(references, (list, tuple)) or len(set(map(id, references))) <= 1
    _check_memory(core, n_runs, n_steps, bool(traces), shared_guess)
    ctrls_list = _broadcast(ctrls_list if len(ctrls_list) > 1 else ctrls_list[0], n_runs, "controllers")
    plants_list = [as_plant(p) for p in _broadcast(plants, n_runs, "plants")]
    refs = [as_reference(r) for r in _broadcast(references, n_runs, "references")]
    sensors = [s or Sensor() for s in _broadcast(sensor, n_runs, "sensor")]
    labels = list(labels) if labels is not None else [f"run{i}" for i in range(n_runs)]
    if len(labels) != n_runs:
        raise ConfigError(f"{len(labels)} labels for {n_runs} runs")

    # references on the grid (shared when identical objects)
    shared_ref = all(r is refs[0] or r == refs[0] for r in refs) if not any(
        isinstance(r, np.ndarray) for r in refs) else False
    with np.errstate(over="ignore"):  # a value beyond float's range becomes inf: refused just below
        if shared_ref:
            r_arr = np.ascontiguousarray(refs[0].values(t), dtype=core.dtype)
        else:
            r_arr = _reference_rows(refs, t, core.dtype)
    _check_reference(core, r_arr, lambda: float(np.max(np.abs(np.stack([r.values(t) for r in
                                                                         refs[:1 if shared_ref else None]])))))
    limits = _run_limits(core, r_arr, n_runs, diverge_limit)
    y0s = np.array([ref.r_initial for ref in refs], dtype=float)

    # controllers: a validated C config per distinct configuration, one row per run
    cfgs = np.empty(n_runs, dtype=_struct_dtype(core, "aia_ctrl_config"))
    groups: dict[Any, list[int]] = {}
    for i, cfg in enumerate(ctrls_list):
        try:
            groups.setdefault(cfg, []).append(i)
        except TypeError:  # an unhashable configuration: a group of its own
            groups.setdefault(id(cfg), []).append(i)
    for rows in groups.values():
        cfgs[rows] = np.frombuffer(core.ffi.buffer(ctrls_list[rows[0]].c_config(dt, core)), dtype=cfgs.dtype)[0]

    def rejected(i: int, st: int) -> None:
        raise ConfigError(f"controller {labels[i]} rejected: {core.message(st)}")

    sens = {"quantum": [s.quantum for s in sensors], "noise_std": [s.noise_std for s in sensors],
            "delay": [s.delay for s in sensors], "seed": np.array([s.seed for s in sensors], dtype=np.uint64)}
    summary, trace_arrays = _run_batch(core, plants_list, cfgs, np.array([c.ki for c in ctrls_list], dtype=float),
                                       rejected, y0s, r_arr, limits, sens, n_steps, dt, substeps, settle_band, w0,
                                       hunting, traces)
    # the C core's step figures only mean something for a step reference
    for i, ref in enumerate(refs):
        if not ref.is_step:
            for k in ("overshoot", "rise_time", "settling_time"):
                summary[k][i] = math.nan
    return BatchResult(summary, t, trace_arrays, labels,
                       np.asarray(r_arr, dtype=float), refs, ctrls_list, plants_list, dt, float(settle_band))


def _batch_grid(core: Core, t_end: float, dt: float, ess_window: float | None,
                substeps: Any) -> tuple[int, np.ndarray, float, int, int]:
    """(n_steps, t, dt, first sample of the hunting window, substeps) of a batch, checked."""
    n_steps, t = _grid(float(t_end), float(dt))
    dt = float(dt)
    w0 = window_start(n_steps, dt, ess_window)
    max_sub = int(core.lib.AIA_MAX_SUBSTEPS)  # the C core's bound (aia_plant.h)
    if isinstance(substeps, bool) or not isinstance(substeps, numbers.Integral) or not 1 <= substeps <= max_sub:  # type: ignore[operator]
        raise ConfigError(f"substeps must be an integer in 1..{max_sub} (AIA_MAX_SUBSTEPS), got {substeps!r}")
    return n_steps, t, dt, w0, int(substeps)


def _check_reference(core: Core, r_arr: np.ndarray, largest: Any) -> None:
    """Refuse a reference beyond the build's range (`largest()`: its largest |value|, for the message)."""
    if not np.all(np.isfinite(r_arr)):
        raise ConfigError(f"the reference reaches {largest():g}, beyond the range of the {core.precision} build of "
                          f"the C core (largest finite {float(np.finfo(core.dtype).max):.4g}); scale the problem or "
                          "use precision 'double'")


def _run_limits(core: Core, r_arr: np.ndarray, n_runs: int, diverge_limit: float | None) -> np.ndarray:
    """The divergence limit of each run: the given one, or from the run's own reference (a 1-D r_arr is shared)."""
    if diverge_limit is None:
        rows = r_arr.reshape(1 if r_arr.ndim == 1 else n_runs, -1)
        # max |r| of each row: an element of the row, exact in either type
        run_limits = 1000.0 * np.maximum(1.0, np.max(np.abs(rows), axis=1).astype(float))
        limits = np.broadcast_to(run_limits, (n_runs,)).astype(float)
    else:
        limits = np.full(n_runs, diverge_limit, dtype=float)
    big = float(np.finfo(core.dtype).max)
    limits[limits > big] = math.inf  # beyond the build's range: no limit
    return limits


def _run_batch(core: Core, plants_list: Sequence[Any], cfgs: np.ndarray, ki: np.ndarray, rejected: Any,
               y0s: np.ndarray, refs: Any, limits: np.ndarray, sensors: Mapping[str, Any], n_steps: int,
               dt: float, substeps: int, settle_band: float, w0: int, hunting: bool,
               traces: bool) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray] | None]:
    """The C batch of runs given as arrays: (summary, traces or None).

    cfgs holds one ``aia_ctrl_config`` per run (rows of :func:`_struct_dtype`), validated here
    by ``aia_ctrl_init`` (`rejected(i, status)` raises for run i); ki their integral gains (a
    run starting away from 0 needs one); refs one reference row per run (2-D), one shared row
    (1-D), or ``(rows, block)``: ``rows(lo, hi)`` gives the rows of runs lo..hi-1, and the
    runs go to C `block` at a time (a buffer that stays in the cache instead of one row per run
    of the whole batch in memory; every run gives the same bits in any batch); sensors the
    columns ``quantum``, ``noise_std``, ``delay`` and ``seed``.
    """
    ffi, lib = core.ffi, core.lib
    n_runs = len(cfgs)
    # plants: build each distinct (plant, y0) once, then copy the bytes
    plants_c = ffi.new("aia_plant[]", n_runs)
    ctrls_c = ffi.new("aia_ctrl[]", n_runs)
    psize = ffi.sizeof("aia_plant")
    pbuf = np.frombuffer(ffi.buffer(plants_c), dtype=np.uint8).reshape(n_runs, psize)
    u0s = _fill_plants(core, plants_list, y0s, dt, substeps, pbuf)
    rings = _delay_rings(core, plants_list, u0s, dt, substeps, pbuf)
    cfgs = np.ascontiguousarray(cfgs)
    cfg_p = ffi.cast("aia_ctrl_config *", ffi.from_buffer(cfgs))
    init, set_i, set_u = lib.aia_ctrl_init, lib.aia_ctrl_set_integral_term, lib.aia_ctrl_set_last_output
    for i in range(n_runs):
        st = init(ctrls_c + i, cfg_p + i)
        if st != 0:
            rejected(i, st)
        u0 = u0s[i]
        if u0 != 0.0:
            # bumpless start at the equilibrium: the integral term carries u0
            if ki[i] == 0:
                raise ConfigError("a reference starting away from 0 needs ki != 0 to hold the plant there")
            check(core, set_i(ctrls_c + i, u0), "aia_ctrl_set_integral_term")
            check(core, set_u(ctrls_c + i, u0), "aia_ctrl_set_last_output")

    # options, one per run
    odt = _struct_dtype(core, "aia_sim_opts")
    opts_c = ffi.new("aia_sim_opts[]", n_runs)
    oarr = np.frombuffer(ffi.buffer(opts_c), dtype=odt)
    cols: dict[str, Any] = _opts(core, n_steps, dt, Sensor(), 0.0, settle_band, 1.0, w0, hunting)
    if not np.all(limits > 0):
        _opts(core, n_steps, dt, Sensor(), 0.0, settle_band, float(limits[~(limits > 0)][0]), w0, hunting)
    cols.update({"y_quantum": sensors["quantum"], "noise_std": sensors["noise_std"],
                 "delay_samples": sensors["delay"], "diverge_limit": limits, "y_initial": y0s,
                 "noise_seed": sensors["seed"]})
    for k, v in cols.items():  # the keys of _opts, one column each (the per-run assignment's casts)
        oarr[k] = v

    # traces
    trace_arrays: dict[str, np.ndarray] | None = None
    traces_c = ffi.NULL
    if traces:
        trace_arrays = {k: np.empty((n_runs, n_steps), dtype=core.dtype) for k in _TRACE_FIELDS}
        trace_arrays["flags"] = np.zeros((n_runs, n_steps), dtype=np.uint32)
        traces_c = ffi.new("aia_trace[]", n_runs)
        base = {k: ffi.cast(f"{core.real} *", ffi.from_buffer(a)) for k, a in trace_arrays.items() if k != "flags"}
        fbase = ffi.cast("unsigned int *", ffi.from_buffer(trace_arrays["flags"]))
        for i in range(n_runs):
            tr = traces_c[i]
            off = i * n_steps
            for k in _TRACE_FIELDS:
                setattr(tr, k, base[k] + off)
            tr.flags = fbase + off

    sums_c = ffi.new("aia_summary[]", n_runs)
    rows, block = refs if isinstance(refs, tuple) else ((lambda lo, hi: refs), max(n_runs, 1))
    for lo in range(0, n_runs, block):
        hi = min(n_runs, lo + block)
        r_arr = rows(lo, hi)
        r_ptr = ffi.cast(f"{core.real} *", ffi.from_buffer(r_arr))
        work = (hi - lo) * n_steps * max(substeps, int(getattr(plants_list[0], "default_substeps", 1)))
        keep = (r_arr, trace_arrays, plants_c, ctrls_c, opts_c, traces_c, sums_c, cfgs, rings)
        st = _call_interruptibly(work, keep, lib.aia_sim_batch, hi - lo, ctrls_c + lo, plants_c + lo, opts_c + lo, 1,
                                 r_ptr, 0 if r_arr.ndim == 1 else n_steps, traces_c + lo if traces else traces_c,
                                 sums_c + lo)
        if st == lib.AIA_ERR_PNEU_STEPS:  # an input the plant cannot take: bad input, not a failure of the run
            raise ConfigError(f"{core.message(st)}: use a shorter dt (or a larger dt_int); dt = {dt:g} s")
        check(core, st, "aia_sim_batch")
    sarr = np.frombuffer(ffi.buffer(sums_c), dtype=_struct_dtype(core, "aia_summary"))
    summary = {k: (sarr[k].astype(float) if k not in _INT_SUMMARY else sarr[k].astype(np.int64))
               for k in SUMMARY_FIELDS}
    return summary, trace_arrays


def open_loop(plant: Any, u: np.ndarray, dt: float, quantum: float = 0.0, substeps: int = 1) -> np.ndarray:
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
    p, _ = _plant_struct(core, plant, dt, substeps, 0.0)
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
