"""Running a sweep: chunks of runs through the C core, one Parquet file per chunk.

A chunk is a fixed range of run indices (``SweepSpec.chunk_range``); its
table depends on the spec alone, so chunks can run in any order, in any
process or on any Dask worker, and the concatenated table is the same.  Each
chunk is written atomically (temporary file, fsync, rename, fsync of the
folder): an interrupted sweep keeps every chunk it finished, and
``resume=True`` runs only the missing ones.
"""

from __future__ import annotations

import concurrent.futures as cf
import io
import json
import math
import multiprocessing
import os
import tempfile
import time
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from .._atomic import _Lock
from .._core import load as load_core
from ..controllers import _C_ENUMS, _PID_ONLY, AIA, C_FIELD, NonlinearAIA, _choice, _num
from ..errors import ConfigError
from ..simulate import _batch_grid, _check_memory, _check_reference, _fill_steps, _run_batch, _run_limits, _struct_dtype
from .spec import RunBatch, SweepSpec

__all__ = ["METRIC_COLUMNS", "FAILURES", "run_chunk", "run", "load", "failure_causes", "Progress"]

#: Metric columns of the result table (the C summary's figures; see docs/sweeps.md).
METRIC_COLUMNS: tuple[str, ...] = (
    "overshoot", "rise_time", "settling_time", "final_error", "iae", "ise", "itae", "itse",
    "max_abs_u", "time_saturated", "hunt_pp", "hunt_mean_abs_e", "n_reversals", "reversal_rate",
    "final_kp", "final_ki", "final_kd", "max_kp", "max_ki", "max_kd", "n_faults", "diverged_at",
)
#: Failure causes, in the order they are tested ("" = none).
FAILURES: tuple[str, ...] = ("diverged", "non_finite", "saturated", "never_settled", "gain_bound")

_INT_COLS = ("n_reversals", "n_faults", "diverged_at")
_MANIFEST = "sweep.json"
#: Reference rows per C call of a chunk: about this many bytes (a buffer that stays in the cache).
_R_BLOCK_BYTES = 4 << 20
_CHUNKS = "chunks"

#: A progress callback: (runs done, runs in total, chunk index just finished, its wall time in s).
Progress = Callable[[int, int, int, float], None]


def _gain_bounds(cfg: Any) -> tuple[float, float]:
    """(kp_max, ki_max) of an adaptive configuration; (inf, inf) for a fixed-gain one."""
    if not isinstance(cfg, (AIA, NonlinearAIA)):
        return math.inf, math.inf
    return float(cfg.kp_max), float(cfg.ki_max)


def failure_causes(summary: dict[str, np.ndarray], controllers: Sequence[Any], horizon: float,
                   dt: float) -> list[str]:
    """Failure cause of each run from its C summary ("" if none; see :data:`FAILURES`).

    diverged: the run stopped (non-finite output or ``|r - y|`` above the limit);
    non_finite: a non-finite input reached the controller, or a gain is not finite;
    saturated: the output sat at a limit for the whole run;
    never_settled: outside the settling band at the end (settling time NaN);
    gain_bound: an adaptive gain reached its upper bound (kp_max or ki_max).
    The first that applies is the cause.

    Parameters
    ----------
    summary : dict of str to numpy.ndarray
        The C summary of the runs, one value per run (``BatchResult.summary``): at least
        ``diverged_at``, ``n_faults``, ``final_kp``, ``final_ki``, ``time_saturated``,
        ``settling_time``, ``max_kp`` and ``max_ki``.
    controllers : sequence
        The controller configuration of each run (for the gain bounds).
    horizon : float
        Length of the runs in s.
    dt : float
        Control period in s.

    Returns
    -------
    list of str
        One cause per run, "" for a run that did not fail.

    Examples
    --------
    >>> import numpy as np
    >>> from aiactl import PI
    >>> from aiactl.sweep import failure_causes
    >>> summary = {"diverged_at": np.array([-1, 120, -1]), "n_faults": np.zeros(3, int),
    ...            "final_kp": np.full(3, 27.0), "final_ki": np.full(3, 3.5),
    ...            "time_saturated": np.zeros(3), "settling_time": np.array([0.8, np.nan, np.nan]),
    ...            "max_kp": np.full(3, 27.0), "max_ki": np.full(3, 3.5)}
    >>> failure_causes(summary, [PI(kp=27.0, ki=3.5)] * 3, horizon=2.0, dt=0.001)
    ['', 'diverged', 'never_settled']
    """
    n = len(controllers)
    bounds: dict[Any, Any] = {}
    kp_max = np.empty(n)
    ki_max = np.empty(n)
    for i, cfg in enumerate(controllers):
        b = bounds.get(id(cfg))
        if b is None:
            b = bounds[id(cfg)] = _gain_bounds(cfg)
        kp_max[i], ki_max[i] = b
    return _causes(summary, kp_max, ki_max, horizon, dt)


def _causes(summary: dict[str, np.ndarray], kp_max: np.ndarray, ki_max: np.ndarray, horizon: float,
            dt: float) -> list[str]:
    """:func:`failure_causes` with the gain bounds of each run as arrays."""
    n = kp_max.size
    with np.errstate(invalid="ignore"):
        tests = [
            np.asarray(summary["diverged_at"][:n]) >= 0,
            (np.asarray(summary["n_faults"][:n]) > 0)
            | ~(np.isfinite(summary["final_kp"][:n]) & np.isfinite(summary["final_ki"][:n])),
            np.asarray(summary["time_saturated"][:n]) >= horizon + dt * (1 - 1e-9),
            np.isnan(summary["settling_time"][:n]),
            (np.isfinite(kp_max) & (summary["max_kp"][:n] >= kp_max * (1 - 1e-12)))
            | (np.isfinite(ki_max) & (summary["max_ki"][:n] >= ki_max * (1 - 1e-12))),
        ]
    cause = np.full(n, len(FAILURES))
    for j in range(len(FAILURES) - 1, -1, -1):  # the first test that holds wins
        cause[tests[j]] = j
    names = (*FAILURES, "")
    return [names[c] for c in cause]


def run_chunk(spec: SweepSpec, k: int) -> pa.Table:
    """The result table of one chunk (any process; depends on the spec and k only).

    Parameters
    ----------
    spec : SweepSpec
        The sweep.
    k : int
        Chunk index, 0 … ``spec.n_chunks`` − 1.

    Returns
    -------
    pyarrow.Table
        One row per run of the chunk, the same rows :func:`run` gives for them.

    Examples
    --------
    >>> import aiactl.sweep as sw
    >>> spec = sw.parse_spec(sw.EXAMPLE_SWEEP)      # 4 runs of 2 s, see EXAMPLE_SWEEP
    >>> sw.run_chunk(spec, 0).num_rows
    4
    """
    return _table(spec, spec.batch(spec.chunk_range(k)))


def _table(spec: SweepSpec, b: RunBatch) -> pa.Table:
    """The result table of a batch of runs: the arrays of the batch into the C structs, one C batch."""
    base = spec.base
    core = load_core(base.precision)  # type: ignore[arg-type]
    n_steps, t, dt, w0, substeps = _batch_grid(core, base.t_end, base.dt, spec.ess_window, base.substeps)
    n = len(b)
    _check_memory(core, n, n_steps, False, not b.varies_step)
    ref = b.base_reference
    if b.varies_step:
        # each row holds the start before t_step and the target from it on: its first and last
        # samples are its values (for the range check and the default divergence limits), and the
        # rows go to C a block at a time from one buffer
        ends = t[[0, -1]]

        def steps(r: np.ndarray, lo: int, hi: int, tt: np.ndarray) -> np.ndarray:
            with np.errstate(over="ignore"):  # a value beyond float's range becomes inf: refused below
                _fill_steps(r, slice(None), b.r_initial[lo:hi], b.r_final[lo:hi], ref.t_step, tt)
            return r

        r_chk = steps(np.empty((n, 2), dtype=core.dtype), 0, n, ends)
        block = max(1, _R_BLOCK_BYTES // (n_steps * core.dtype.itemsize))
        buf = np.empty((min(n, block), n_steps), dtype=core.dtype)
        refs: Any = (lambda lo, hi: steps(buf[:hi - lo], lo, hi, t)), block
        _check_reference(core, r_chk, lambda: float(np.max(np.abs(steps(np.empty((n, 2)), 0, n, ends)))))
    else:
        with np.errstate(over="ignore"):
            r_chk = refs = np.ascontiguousarray(ref.values(t), dtype=core.dtype)
        _check_reference(core, r_chk, lambda: float(np.max(np.abs(ref.values(t)))))
    cfgs, ki, kp_max, ki_max = _configs(spec, b, core, dt)

    def rejected(j: int, st: int) -> None:  # the message of the run's configuration, else the C core's
        ci = int(b.ctrl[j])
        spec.config(int(b.index[j]), ci, b.ctrl_changes(j)).c_config(dt, core)
        raise ConfigError(f"run {int(b.index[j])}: controller {spec.labels[ci]!r} rejected: {core.message(st)}")

    s, _ = _run_batch(core, b.plants, cfgs, ki, rejected, b.r_initial, refs, _run_limits(core, r_chk, n, _limit(spec)),
                      b.sensor, n_steps, dt, substeps, base.settle_band, w0, True, False)
    if not (b.varies_step or ref.is_step):  # the C core's step figures only mean something for a step
        for k in ("overshoot", "rise_time", "settling_time"):
            s[k][:] = math.nan
    horizon = float(t[-1])
    cols: dict[str, Any] = {
        "run": pa.array(b.index, pa.int64()),
        "scenario": pa.array(b.scenario, pa.int64()),
        "controller": pa.array(np.array(spec.labels, dtype=object)[b.ctrl], pa.string()),
    }
    for name in spec.input_columns():
        if name == "step.direction":
            cols[name] = pa.array(b.inputs[name], pa.string())
        elif name in b.inputs:
            cols[name] = pa.array(np.asarray(b.inputs[name], dtype=float), pa.float64())
        else:
            cols[name] = _ctrl_column(spec, b, name[len("ctrl."):])
    cols["r_initial"] = pa.array(b.r_initial, pa.float64())
    cols["r_final"] = pa.array(b.r_final, pa.float64())
    cols["sensor.seed"] = pa.array(b.sensor["seed"], pa.uint64())
    for name in METRIC_COLUMNS:
        if name == "reversal_rate":
            cols[name] = pa.array(s["n_reversals"].astype(float) / horizon, pa.float64())
            continue
        v = s[name]
        cols[name] = pa.array(v, pa.int64() if name in _INT_COLS else pa.float64())
    cols["failure"] = pa.array(_causes(s, kp_max, ki_max, horizon, dt), pa.string())
    return pa.table(cols)


def _ctrl_column(spec: SweepSpec, b: RunBatch, field: str) -> pa.Array:
    """The column of a varied controller field: the value of each run whose controller varies it, else
    null (NaN for a number).  Strings when an axis of the field takes strings (an enumerated field)."""
    parts = [(b.ctrl_rows[ci], v[field]) for ci, v in b.ctrl_values.items() if field in v]
    if any(isinstance(x, str) for axes in spec.ctrl_axes.values() for a in axes if a.name == field
           for x in a.values or ()):
        col = np.full(len(b), None, dtype=object)
        for rows, v in parts:
            col[rows] = v
        return pa.array(col, pa.string())
    out = np.full(len(b), math.nan)
    for rows, v in parts:
        out[rows] = np.asarray(v, dtype=float)
    return pa.array(out, pa.float64())


def _configs(spec: SweepSpec, b: RunBatch, core: Any, dt: float
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The C configuration of each run (rows of ``aia_ctrl_config``, validated later by
    ``aia_ctrl_init``), its ki, and the gain bounds kp_max and ki_max (inf: none).

    The base configuration of each controller is converted once; a varied field is written as a
    column.  A field the base configuration does not carry to C as given (``structure``, a PID field
    of a PI structure) or a value the conversion refuses takes the run's configuration object
    instead (:meth:`SweepSpec.config`: the same bytes, and the same message for a bad value).
    """
    n = len(b)
    cfgs = np.empty(n, dtype=_struct_dtype(core, "aia_ctrl_config"))
    ki = np.empty(n)
    kp_max = np.empty(n)
    ki_max = np.empty(n)
    for ci in np.unique(b.ctrl).tolist():
        rows = np.flatnonzero(b.ctrl == ci)
        cfg = spec.base.controllers[ci].config
        cfgs[rows] = np.frombuffer(core.ffi.buffer(cfg.c_config(dt, core)), dtype=cfgs.dtype)[0]
        ki[rows] = cfg.ki
        kp_max[rows], ki_max[rows] = _gain_bounds(cfg)
        changes = b.ctrl_values.get(ci, {})
        cols = _field_columns(cfg, changes)
        if cols is None:  # one configuration object per run
            for j in rows.tolist():
                c = spec.config(int(b.index[j]), ci, b.ctrl_changes(j))
                cfgs[j] = np.frombuffer(core.ffi.buffer(c.c_config(dt, core)), dtype=cfgs.dtype)[0]
                ki[j] = c.ki
                kp_max[j], ki_max[j] = _gain_bounds(c)
            continue
        for name, (c_name, x) in cols.items():
            with np.errstate(over="ignore"):  # beyond float's range: inf, which aia_ctrl_init refuses
                cfgs[c_name][rows] = x
            for tgt, field in ((ki, "ki"), (kp_max, "kp_max"), (ki_max, "ki_max")):
                if name == field:
                    tgt[rows] = x
    return cfgs, ki, kp_max, ki_max


def _field_columns(cfg: Any, changes: Mapping[str, np.ndarray]) -> dict[str, tuple[str, np.ndarray]] | None:
    """Field -> (C field, the values in C's form) of the varied fields; None when a field or a value
    needs the configuration object (see :func:`_configs`)."""
    out = {}
    for name, v in changes.items():
        c_name = C_FIELD.get(name, name)
        if c_name is None or (name in _PID_ONLY and not cfg.is_pid):
            return None
        if v.dtype.kind == "f":
            out[name] = (c_name, v)
            continue
        conv: dict[Any, Any] = {}
        try:
            for x in v.tolist():
                if x not in conv:
                    conv[x] = _C_ENUMS[c_name][_choice(name, x)] if c_name in _C_ENUMS else _num(name, x)
        except (ConfigError, TypeError):
            return None
        out[name] = (c_name, np.array([conv[x] for x in v.tolist()]))
    return out


def _limit(spec: SweepSpec) -> float | None:
    lim = spec.base.diverge_limit
    return None if math.isinf(lim) else lim


# ----------------------------------------------------------------------------- files

def _fsync_dir(d: Path) -> None:
    try:
        fd = os.open(d, os.O_RDONLY)
    except OSError:  # pragma: no cover - platforms without directory fds
        return
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_atomic(path: Path, data: bytes) -> None:
    """Temporary file in the same folder, fsync, rename, fsync the folder (durable on power loss)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fh = tempfile.NamedTemporaryFile(dir=path.parent, prefix=f".{path.name}.", delete=False)
    tmp = Path(fh.name)
    try:
        with fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)  # gone after the rename; left only by a failed write
    _fsync_dir(path.parent)


def _parquet_bytes(table: pa.Table) -> bytes:
    buf = io.BytesIO()
    pq.write_table(table, buf, compression="zstd")
    return buf.getvalue()


def _chunk_path(out: Path, k: int) -> Path:
    return out / _CHUNKS / f"chunk-{k:06d}.parquet"


def _manifest(spec: SweepSpec) -> dict[str, Any]:
    return {"name": spec.name, "digest": spec.digest, "n_runs": spec.n_runs, "chunk": spec.chunk,
            "n_chunks": spec.n_chunks, "source": spec.source}


def _prepare(spec: SweepSpec, out: Path, resume: bool) -> list[int]:
    """Check or create the output folder; the chunks still to run."""
    man = out / _MANIFEST
    if man.exists():
        old = json.loads(man.read_text())
        if not resume:
            raise ConfigError("already holds a sweep; pass --resume to continue it or choose another --out", str(out))
        if old.get("digest") != spec.digest or old.get("n_runs") != spec.n_runs or old.get("chunk") != spec.chunk:
            raise ConfigError(f"holds another sweep ({old.get('name')!r}, digest {old.get('digest')}); "
                              f"this file has digest {spec.digest}: --resume needs the same sweep file", str(out))
    else:
        if out.exists() and any(out.iterdir()):
            raise ConfigError("exists and is not empty (and holds no sweep); choose another --out", str(out))
        out.mkdir(parents=True, exist_ok=True)
        if spec.text:
            write_atomic(out / "sweep.toml", spec.text.encode())
        write_atomic(man, (json.dumps(_manifest(spec), indent=2) + "\n").encode())
    return [k for k in range(spec.n_chunks) if not _chunk_path(out, k).exists()]


# ----------------------------------------------------------------------------- executors

_WORKER_SPEC: SweepSpec | None = None


def _init_worker(spec: SweepSpec) -> None:
    global _WORKER_SPEC
    _WORKER_SPEC = spec


def _work(k: int) -> tuple[int, bytes, float]:
    t0 = time.perf_counter()
    assert _WORKER_SPEC is not None
    tab = run_chunk(_WORKER_SPEC, k)
    return k, _parquet_bytes(tab), time.perf_counter() - t0


def _work_spec(spec: SweepSpec, k: int) -> tuple[int, bytes, float]:
    t0 = time.perf_counter()
    tab = run_chunk(spec, k)
    return k, _parquet_bytes(tab), time.perf_counter() - t0


def _warm(spec: SweepSpec) -> None:
    """Load once, in this process, what every chunk needs: the C core (its cffi declarations are
    parsed on first use) and pyarrow's pandas shim (pyarrow imports pandas on its first array).
    Forked workers then start with both instead of each loading them (seconds on a loaded
    machine); this process needs them anyway for the final table."""
    load_core(spec.base.precision)  # type: ignore[arg-type]
    pa.array(np.zeros(1))


def _local(spec: SweepSpec, pending: Sequence[int], workers: int, executor: str) -> Iterable[tuple[int, bytes, float]]:
    if pending:
        _warm(spec)
    if workers <= 1 or len(pending) <= 1:
        for k in pending:
            yield _work_spec(spec, k)
        return
    if executor == "thread":
        with cf.ThreadPoolExecutor(max_workers=workers) as ex:
            futs = [ex.submit(_work_spec, spec, k) for k in pending]
            for f in cf.as_completed(futs):
                yield f.result()
        return
    # fork where there is one: the workers start with the C core and every module loaded (spawned
    # workers import numpy, scipy and pyarrow again: seconds on a loaded machine)
    ctx = multiprocessing.get_context("fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn")
    with cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_init_worker,
                                initargs=(spec,)) as ex:
        futs = [ex.submit(_work, k) for k in pending]
        try:
            for f in cf.as_completed(futs):
                yield f.result()
        except BaseException:
            for f in futs:
                f.cancel()
            raise


def _dask(spec: SweepSpec, pending: Sequence[int], address: str, workers: int,
          processes: bool = True) -> Iterable[tuple[int, bytes, float]]:
    # dask is an optional, heavy dependency: imported only for --dask
    from dask.distributed import Client, LocalCluster, as_completed

    cluster = None
    if address == "local":
        cluster = LocalCluster(n_workers=max(1, workers), threads_per_worker=1, processes=processes,
                               protocol="tcp", host="127.0.0.1", dashboard_address=None, silence_logs=40)
        client = Client(cluster)
    else:
        client = Client(address)
    try:
        sfut = client.scatter(spec, broadcast=True)
        futs = [client.submit(_work_spec, sfut, k, pure=False) for k in pending]
        for f in as_completed(futs):
            yield f.result()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def run(spec: SweepSpec, out: str | Path | None = None, *, workers: int | None = None, dask: str | None = None,
        resume: bool = False, executor: str = "process", progress: Progress | None = None,
        dask_processes: bool = True) -> pa.Table:
    """Run a sweep and return its table (one row per run, in run order).

    Parameters
    ----------
    spec : SweepSpec or str or Path
        The sweep (a file name is loaded with :func:`~aiactl.sweep.spec.load_spec`).
    out : str or Path, optional
        Folder of the chunk files (``chunks/chunk-NNNNNN.parquet``), the manifest and
        ``results.parquet``; without it the sweep runs in memory.
    workers : int, optional
        Parallel workers; default every core (``os.cpu_count()``).
    dask : str, optional
        ``"local"`` (a LocalCluster on 127.0.0.1 with `workers` processes) or the
        address of a Dask scheduler; the table is the same as a local run.
    resume : bool
        Continue the sweep already in `out` (same file): only missing chunks run.
    executor : {"process", "thread"}
        Local parallelism over chunks (see docs/performance.md for the measurements).
    progress : callable, optional
        Called after each chunk with (runs done, runs in total, chunk index, chunk seconds).
    dask_processes : bool
        With ``dask="local"``: worker processes (default) or worker threads of this process
        (still over TCP on 127.0.0.1; quicker to start, used by the tests).

    Returns
    -------
    pyarrow.Table
        Every varied input, every metric and the failure cause (docs/sweeps.md, Results).

    Raises
    ------
    aiactl.ConfigError
        A bad sweep file, `workers` or `executor`, or an `out` folder another sweep writes.

    Examples
    --------
    >>> import aiactl.sweep as sw
    >>> spec = sw.parse_spec(sw.EXAMPLE_SWEEP)      # 4 runs of 2 s, see EXAMPLE_SWEEP
    >>> table = sw.run(spec, workers=1, executor="thread")
    >>> table.num_rows, table.column("controller").to_pylist()
    (4, ['PI', 'PI', 'PI', 'PI'])
    >>> table = sw.run("experiments/sweeps/paper-spread.toml", out="results/spread")   # doctest: +SKIP
    """
    if not isinstance(spec, SweepSpec):
        from .spec import load_spec
        spec = load_spec(spec)
    if executor not in ("process", "thread"):
        raise ConfigError(f"executor must be 'process' or 'thread', got {executor!r}")
    n_workers = int(workers) if workers is not None else (os.cpu_count() or 1)
    if n_workers < 1:
        raise ConfigError(f"workers must be >= 1, got {workers!r}")
    outp = Path(out) if out is not None else None
    lock = None
    if outp is not None:
        # one writer per folder (the shared lock of the output folders; a killed run's lock is free)
        outp.parent.mkdir(parents=True, exist_ok=True)
        lock = _Lock(outp.parent / f".{outp.name}.lock", "--out")
        lock.acquire()
    try:
        return _run(spec, outp, n_workers, dask, resume, executor, progress, dask_processes)
    finally:
        if lock is not None:
            lock.release()


def _run(spec: SweepSpec, outp: Path | None, n_workers: int, dask: str | None, resume: bool, executor: str,
         progress: Progress | None, dask_processes: bool) -> pa.Table:
    pending = _prepare(spec, outp, resume) if outp is not None else list(range(spec.n_chunks))
    done = spec.n_runs - sum(len(spec.chunk_range(k)) for k in pending)
    tables: dict[int, bytes] = {}
    src = (_dask(spec, pending, dask, n_workers, dask_processes) if dask
           else _local(spec, pending, n_workers, executor))
    for k, data, secs in src:
        if outp is not None:
            write_atomic(_chunk_path(outp, k), data)
        else:
            tables[k] = data
        done += len(spec.chunk_range(k))
        if progress is not None:
            progress(done, spec.n_runs, k, secs)
    if outp is None:
        parts = [pq.read_table(io.BytesIO(tables[k])) for k in range(spec.n_chunks)]
        return pa.concat_tables(parts) if parts else pa.table({})
    table = _gather(outp, spec.n_chunks)
    write_atomic(outp / "results.parquet", _parquet_bytes(table))
    return table


def _read(source: Any) -> pa.Table:
    """A chunk or result table."""
    return pq.read_table(source)


def _gather(out: Path, n_chunks: int) -> pa.Table:
    missing = [k for k in range(n_chunks) if not _chunk_path(out, k).exists()]
    if missing:
        raise ConfigError(f"{len(missing)} of {n_chunks} chunks are missing (first: {missing[0]}); "
                          "run the sweep again with --resume", str(out))
    return pa.concat_tables([_read(_chunk_path(out, k)) for k in range(n_chunks)])


def load(out: str | Path) -> pa.Table:
    """The table of a sweep folder: ``results.parquet``, or the chunks finished so far.

    Parameters
    ----------
    out : str or Path
        The folder given to :func:`run` (``aiactl sweep --out``).

    Returns
    -------
    pyarrow.Table

    Raises
    ------
    aiactl.ConfigError
        The folder is not a sweep folder or holds no finished chunk.

    Examples
    --------
    >>> import aiactl.sweep as sw
    >>> spec = sw.parse_spec(sw.EXAMPLE_SWEEP)      # 4 runs of 2 s, see EXAMPLE_SWEEP
    >>> _ = sw.run(spec, out="demo-sweep", workers=1, executor="thread")
    >>> sw.load("demo-sweep").num_rows
    4
    """
    p = Path(out)
    if (p / "results.parquet").exists():
        return _read(p / "results.parquet")
    man = p / _MANIFEST
    if not man.exists():
        raise ConfigError("is not a sweep folder (no sweep.json)", str(p))
    files = sorted((p / _CHUNKS).glob("chunk-*.parquet"))
    if not files:
        raise ConfigError("holds no finished chunk yet", str(p))
    return pa.concat_tables([_read(f) for f in files])
