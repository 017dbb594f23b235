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
import contextlib
import ctypes
import hashlib
import io
import itertools
import json
import math
import multiprocessing
import os
import shutil
import signal
import tempfile
import threading
import time
from pathlib import Path
from typing import Any, Callable, Generator, Iterable, Iterator, Mapping, Sequence

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from .._atomic import _Lock, lock_target
from .._core import load as load_core
from ..controllers import _C_ENUMS, _PID_ONLY, AIA, C_FIELD, NonlinearAIA, _choice, _num
from ..errors import ConfigError
from ..simulate import (_RefTable, _batch_grid, _check_memory, _check_reference, _limits, _ref_absmax, _ref_table,
                        _run_batch, _struct_dtype, memory_budget, memory_estimate)
from .spec import RunBatch, SweepSpec

__all__ = ["METRIC_COLUMNS", "FAILURES", "MAX_RUNS", "run_chunk", "run", "load", "failure_causes", "Progress",
           "estimate", "verify_chunk"]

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
_CHUNKS = "chunks"

#: A progress callback: (runs done, runs in total, chunk index just finished, its wall time in s).
Progress = Callable[[int, int, int, float], None]
#: Runs a sweep may have unless the caller raises the limit (``max_runs``, ``aiactl sweep --max-runs``).
MAX_RUNS = 10_000_000
#: Key of a chunk file's Parquet key-value metadata: the sweep's digest, the chunk, its runs, its checksum.
_META_KEY = b"aiactl.sweep.chunk"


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
    table = _ref_table(core, [ref], dt, t)
    if b.varies_step:
        # one C step per run (start and target of the run, the base reference's instant): generated
        # sample by sample in the C core, no row of samples
        rows = np.repeat(table.rows, n)
        rows["initial"] = b.r_initial
        rows["final"] = b.r_final
        table = _RefTable(rows, table.keep)
    absmax = _ref_absmax(core, table.rows, n_steps)
    bad = np.flatnonzero(~np.isfinite(absmax))
    if bad.size:
        j = int(bad[0])
        _check_reference(core, absmax[bad], lambda: max(abs(float(b.r_initial[j])), abs(float(b.r_final[j])))
                         if b.varies_step else float(np.max(np.abs(ref.values(t)))))
    cfgs, ki, kp_max, ki_max = _configs(spec, b, core, dt)

    def rejected(j: int, st: int) -> None:  # the message of the run's configuration, else the C core's
        ci = int(b.ctrl[j])
        spec.config(int(b.index[j]), ci, b.ctrl_changes(j)).c_config(dt, core)
        raise ConfigError(f"run {int(b.index[j])}: controller {spec.labels[ci]!r} rejected: {core.message(st)}")

    # one thread: the sweep spreads its chunks over the workers itself
    s, _ = _run_batch(core, b.plants, cfgs, ki, rejected, b.r_initial, table, _limits(core, absmax, n, _limit(spec)),
                      b.sensor, n_steps, dt, substeps, base.settle_band, w0, True, False, workers=1)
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
    pq.write_table(table, buf, compression="zstd", write_page_checksum=True)
    return buf.getvalue()


def _checksum(table: pa.Table) -> str:
    """SHA-256 (first 32 hex digits) of a table's values: column names, types and every value, bit
    for bit (NaN payloads included), independent of how the table is split in memory or on disk."""
    h = hashlib.sha256()
    for name in table.column_names:
        col = table.column(name)
        h.update(f"{name}\0{col.type}\0{len(col)}\0".encode())
        x = col.to_numpy(zero_copy_only=False)
        if x.dtype == object:
            h.update(json.dumps(x.tolist()).encode())
        else:
            h.update(np.ascontiguousarray(x).tobytes())
    return h.hexdigest()[:32]


def _chunk_meta(spec: SweepSpec, k: int, table: pa.Table) -> dict[str, Any]:
    r = spec.chunk_range(k)
    return {"digest": spec.digest, "chunk": k, "runs": [r.start, r.stop], "rows": table.num_rows,
            "checksum": _checksum(table)}


def _chunk_bytes(spec: SweepSpec, k: int, table: pa.Table) -> bytes:
    """A chunk's Parquet file: the table, and in its key-value metadata the sweep's digest, the chunk,
    its run range and the checksum of its values (:func:`verify_chunk` checks them on resume)."""
    meta = json.dumps(_chunk_meta(spec, k, table)).encode()
    return _parquet_bytes(table.replace_schema_metadata({_META_KEY: meta}))


def verify_chunk(spec: SweepSpec, k: int, source: Any) -> tuple[pa.Table | None, str]:
    """Read a chunk file and check that it is chunk `k` of this sweep, whole and unchanged.

    Parameters
    ----------
    spec : SweepSpec
        The sweep the chunk must belong to.
    k : int
        The chunk it must be.
    source : path or file-like
        The chunk file.

    Returns
    -------
    table : pyarrow.Table or None
        The chunk's table (without the metadata) when it passes, else None.
    reason : str
        "" when it passes, else why not (unreadable, another sweep, another chunk, wrong runs,
        checksum mismatch).

    Examples
    --------
    >>> import io
    >>> import aiactl.sweep as sw
    >>> from aiactl.sweep.engine import _chunk_bytes
    >>> spec = sw.parse_spec(sw.EXAMPLE_SWEEP)      # 4 runs of 2 s, see EXAMPLE_SWEEP
    >>> data = _chunk_bytes(spec, 0, sw.run_chunk(spec, 0))
    >>> sw.verify_chunk(spec, 0, io.BytesIO(data))[1]
    ''
    >>> bad = bytearray(data); bad[len(bad) // 3] ^= 0x10
    >>> sw.verify_chunk(spec, 0, io.BytesIO(bytes(bad)))[1] != ''
    True
    """
    try:
        table = pq.read_table(source, page_checksum_verification=True)
    except Exception as exc:  # noqa: BLE001 - any failure to read is a damaged file
        return None, f"unreadable ({type(exc).__name__})"
    raw = (table.schema.metadata or {}).get(_META_KEY)
    if raw is None:
        return None, "has no aiactl chunk record (not written by this version, or not a chunk)"
    try:
        meta = json.loads(raw)
        table = table.replace_schema_metadata(None)
        if meta.get("digest") != spec.digest:
            return None, f"belongs to another sweep (digest {meta.get('digest')}, this one {spec.digest})"
        if meta.get("chunk") != k:
            return None, f"is chunk {meta.get('chunk')}, not {k}"
        r = spec.chunk_range(k)
        if meta.get("runs") != [r.start, r.stop] or table.num_rows != len(r) or meta.get("rows") != len(r):
            return None, f"holds runs {meta.get('runs')} ({table.num_rows} rows), not [{r.start}, {r.stop}]"
        runs = table.column("run").to_numpy()
        if not np.array_equal(runs, np.arange(r.start, r.stop)):
            return None, "its run column is not the chunk's runs"
        if meta.get("checksum") != _checksum(table):
            return None, "checksum mismatch (the file was changed or damaged)"
    except Exception as exc:  # noqa: BLE001 - a damaged record
        return None, f"damaged chunk record ({type(exc).__name__})"
    return table, ""


def _chunk_path(out: Path, k: int) -> Path:
    return out / _CHUNKS / f"chunk-{k:06d}.parquet"


def _manifest(spec: SweepSpec) -> dict[str, Any]:
    return {"name": spec.name, "digest": spec.digest, "n_runs": spec.n_runs, "chunk": spec.chunk,
            "n_chunks": spec.n_chunks, "source": spec.source}


def _read_manifest(man: Path) -> dict[str, Any] | None:
    """The manifest, or None when it is damaged (truncated, not JSON, not an object)."""
    try:
        old = json.loads(man.read_bytes())
    except (ValueError, UnicodeDecodeError):
        return None
    return old if isinstance(old, dict) else None


def _prepare(spec: SweepSpec, out: Path, resume: bool, notice: Callable[[str], None]) -> list[int]:
    """Check or create the output folder; the chunks still to run (a damaged or foreign chunk is
    removed and run again, with a notice)."""
    man = out / _MANIFEST
    if man.exists():
        old = _read_manifest(man)
        if not resume:
            raise ConfigError("already holds a sweep; pass --resume to continue it or choose another --out", str(out))
        if old is None:
            notice(f"{man} is damaged; written again from the sweep file (every chunk is checked against it)")
            write_atomic(man, (json.dumps(_manifest(spec), indent=2) + "\n").encode())
        elif old.get("digest") != spec.digest or old.get("n_runs") != spec.n_runs or old.get("chunk") != spec.chunk:
            raise ConfigError(f"holds another sweep ({old.get('name')!r}, digest {old.get('digest')}); "
                              f"this file has digest {spec.digest}: --resume needs the same sweep file", str(out))
    else:
        if out.exists() and any(out.iterdir()):
            raise ConfigError("exists and is not empty (and holds no sweep); choose another --out", str(out))
        out.mkdir(parents=True, exist_ok=True)
        if spec.text:
            write_atomic(out / "sweep.toml", spec.text.encode())
        write_atomic(man, (json.dumps(_manifest(spec), indent=2) + "\n").encode())
    chunks = out / _CHUNKS
    if chunks.is_dir():  # temporary files of writes a kill interrupted (we hold the lock)
        for tmp in chunks.glob(".chunk-*"):
            tmp.unlink(missing_ok=True)
    pending = []
    bad = 0
    for k in range(spec.n_chunks):
        path = _chunk_path(out, k)
        if not path.exists():
            pending.append(k)
            continue
        if resume:
            _, why = verify_chunk(spec, k, path)
            if why:
                bad += 1
                notice(f"chunk {k} ({path.name}) {why}: removed, it runs again")
                path.unlink()
                pending.append(k)
    if resume:
        notice(f"resuming: {spec.n_chunks - len(pending)} of {spec.n_chunks} chunks on disk pass their checks"
               + (f", {bad} failed" if bad else "") + f"; {len(pending)} to run")
    return pending


def estimate(spec: SweepSpec, workers: int = 1) -> dict[str, int]:
    """Sizes of a sweep before it runs: runs, chunks, and the memory it needs.

    Parameters
    ----------
    spec : SweepSpec
        The sweep.
    workers : int
        Parallel workers (each holds one chunk's batch).

    Returns
    -------
    dict
        ``runs``, ``chunks``, ``table_bytes`` (the result table the main process assembles at
        the end: about 8 bytes per column per run), ``chunk_bytes`` (one chunk's C batch, in each
        worker) and ``bytes`` (the table plus one chunk per worker).

    Examples
    --------
    >>> import aiactl.sweep as sw
    >>> e = sw.estimate(sw.parse_spec(sw.EXAMPLE_SWEEP))
    >>> e["runs"], e["chunks"], e["bytes"] > 0
    (4, 1, True)
    """
    core = load_core(spec.base.precision)  # type: ignore[arg-type]
    n_steps = int(round(spec.base.t_end / spec.base.dt)) + 1
    n_cols = 7 + len(spec.input_columns()) + len(METRIC_COLUMNS)
    table = spec.n_runs * (n_cols * 8 + 16)
    per_chunk = memory_estimate(core, min(spec.chunk, spec.n_runs), n_steps, traces=False,
                                shared_reference=not spec.step_axes)
    chunk = per_chunk + min(spec.chunk, spec.n_runs) * n_cols * 8 * 3
    return {"runs": spec.n_runs, "chunks": spec.n_chunks, "table_bytes": table, "chunk_bytes": chunk,
            "bytes": table + max(1, workers) * chunk}


def check_size(spec: SweepSpec, workers: int, max_runs: int | None) -> dict[str, int]:
    """:func:`estimate`, refusing a sweep of more than `max_runs` runs (default :data:`MAX_RUNS`) or whose
    memory exceeds the budget (``AIACTL_MEMORY_BUDGET``)."""
    limit = MAX_RUNS if max_runs is None else int(max_runs)
    n = spec.n_runs
    if n > limit:
        raise ConfigError(f"this sweep has {n:,} runs ({spec.n_scenarios:,} scenarios x {spec.block} runs each), "
                          f"more than the limit of {limit:,}; lower samples or the grid, or raise the limit "
                          "with --max-runs", spec.source)
    est = estimate(spec, workers)
    budget = memory_budget()
    if est["bytes"] > budget:
        raise ConfigError(f"this sweep needs about {est['bytes'] / 2**30:.3g} GiB ({n:,} runs: a table of "
                          f"{est['table_bytes'] / 2**30:.3g} GiB, {est['chunk_bytes'] / 2**20:.3g} MiB per worker), "
                          f"more than the memory budget of {budget / 2**30:.3g} GiB; run fewer runs, smaller "
                          "chunks, or raise AIACTL_MEMORY_BUDGET", spec.source)
    return est


# ----------------------------------------------------------------------------- executors

_WORKER_SPEC: SweepSpec | None = None
_PR_SET_PDEATHSIG = 1


def _watch_parent(parent: int) -> None:
    """In a worker process: exit when the sweep's process is gone (killed with kill -9 included).

    Linux: the kernel sends SIGKILL when the parent dies (PR_SET_PDEATHSIG); everywhere: a daemon
    thread polls the parent pid twice a second.  Ctrl-C is the parent's to handle: the worker
    ignores SIGINT (the terminal sends it to the whole process group) and dies on SIGTERM.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    if os.getppid() != parent:  # the parent died before the request took effect
        os._exit(1)

    def poll() -> None:
        while True:
            time.sleep(0.5)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=poll, name="aiactl-parent-watch", daemon=True).start()


def _init_worker(spec: SweepSpec, parent: int) -> None:
    global _WORKER_SPEC
    _watch_parent(parent)
    _WORKER_SPEC = spec


def _work(k: int) -> tuple[int, bytes, float]:
    t0 = time.perf_counter()
    assert _WORKER_SPEC is not None
    return k, _chunk_bytes(_WORKER_SPEC, k, run_chunk(_WORKER_SPEC, k)), time.perf_counter() - t0


def _work_spec(spec: SweepSpec, k: int) -> tuple[int, bytes, float]:
    t0 = time.perf_counter()
    return k, _chunk_bytes(spec, k, run_chunk(spec, k)), time.perf_counter() - t0


def _warm(spec: SweepSpec) -> None:
    """Load once, in this process, what every chunk needs: the C core (its cffi declarations are
    parsed on first use) and pyarrow's pandas shim (pyarrow imports pandas on its first array).
    Forked workers then start with both instead of each loading them (seconds on a loaded
    machine); this process needs them anyway for the final table."""
    load_core(spec.base.precision)  # type: ignore[arg-type]
    pa.array(np.zeros(1))


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """SIGINT and SIGTERM ignored while a stop is cleaned up (a second Ctrl-C must not interrupt the
    clean-up halfway, nor print a traceback); the handlers are restored afterwards."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {s: signal.signal(s, signal.SIG_IGN) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def _windowed(submit: Callable[[int], cf.Future], pending: Sequence[int], depth: int
              ) -> Iterable[tuple[int, bytes, float]]:
    """Results of ``submit(k)`` for every pending chunk, at most `depth` in flight: a finished
    future is dropped once its result is taken, so memory does not grow with the chunk count."""
    it = iter(pending)
    live: set[cf.Future] = set()
    for k in it:
        live.add(submit(k))
        if len(live) >= depth:
            break
    while live:
        done, _ = cf.wait(live, return_when=cf.FIRST_COMPLETED)
        for f in done:
            live.discard(f)
            res = f.result()
            del f
            for k in it:
                live.add(submit(k))
                break
            yield res
        del done


def _stop_pool(ex: cf.Executor) -> None:
    """End a process pool at once: kill its workers (they hold nothing: chunks are written by this
    process), then let the executor's threads finish."""
    procs = list(getattr(ex, "_processes", {}).values())
    for p in procs:
        with contextlib.suppress(Exception):
            p.kill()
    ex.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        with contextlib.suppress(Exception):
            p.join(2.0)


def _local(spec: SweepSpec, pending: Sequence[int], workers: int, executor: str) -> Generator[tuple[int, bytes, float], None, None]:
    if pending:
        _warm(spec)
    if workers <= 1 or len(pending) <= 1:
        for k in pending:
            yield _work_spec(spec, k)
        return
    depth = 2 * workers
    if executor == "thread":
        tex = cf.ThreadPoolExecutor(max_workers=workers, thread_name_prefix="aiactl-sweep")
        try:
            yield from _windowed(lambda k: tex.submit(_work_spec, spec, k), pending, depth)
        except BaseException:
            with _signals_held():  # the running C calls end by themselves; nothing more is started
                tex.shutdown(wait=False, cancel_futures=True)
            raise
        tex.shutdown(wait=True)
        return
    # fork where there is one: the workers start with the C core and every module loaded (spawned
    # workers import numpy, scipy and pyarrow again: seconds on a loaded machine)
    ctx = multiprocessing.get_context("fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn")
    pex = cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_init_worker,
                                 initargs=(spec, os.getpid()))
    try:
        yield from _windowed(lambda k: pex.submit(_work, k), pending, depth)
    except BaseException:
        with _signals_held():
            _stop_pool(pex)
        raise
    pex.shutdown(wait=True)


def _dask_client(address: str, workers: int, processes: bool) -> tuple[Any, Any]:
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise ConfigError("--dask needs Dask, an optional extra: pip install 'aiactl[dask]'") from None
    cluster = None
    if address == "local":
        # The cluster's processes are started with SIGINT ignored (inherited through exec; Python
        # keeps an ignored SIGINT): a Ctrl-C to the terminal's process group reaches this process
        # only, which closes the cluster, instead of every worker printing its own traceback.
        main = threading.current_thread() is threading.main_thread()
        old = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
        try:
            cluster = LocalCluster(n_workers=max(1, workers), threads_per_worker=1, processes=processes,
                                   protocol="tcp", host="127.0.0.1", dashboard_address=None, silence_logs=40)
        finally:
            if main:
                signal.signal(signal.SIGINT, old)
        client = Client(cluster)
    else:
        client = Client(address)
    return client, cluster


def _dask(spec: SweepSpec, pending: Sequence[int], address: str, workers: int,
          processes: bool = True) -> Generator[tuple[int, bytes, float], None, None]:
    # dask is an optional, heavy dependency: imported only for --dask
    from dask.distributed import as_completed

    client, cluster = _dask_client(address, workers, processes)
    try:
        sfut = client.scatter(spec, broadcast=True)
        it = iter(pending)
        first = [client.submit(_work_spec, sfut, k, pure=False) for k in itertools.islice(it, 2 * max(1, workers))]
        ac = as_completed(first)
        del first
        for f in ac:
            res = f.result()
            f.release()
            del f
            for k in it:
                ac.add(client.submit(_work_spec, sfut, k, pure=False))
                break
            yield res
    finally:
        with _signals_held():
            with contextlib.suppress(Exception):
                client.close(timeout=2)
            if cluster is not None:
                with contextlib.suppress(Exception):
                    cluster.close(timeout=2)


def _need_dask() -> None:
    import importlib.util

    if importlib.util.find_spec("dask") is None or importlib.util.find_spec("distributed") is None:
        raise ConfigError("--dask needs Dask, an optional extra: pip install 'aiactl[dask]'")


def run(spec: SweepSpec, out: str | Path | None = None, *, workers: int | None = None, dask: str | None = None,
        resume: bool = False, executor: str = "process", progress: Progress | None = None,
        dask_processes: bool = True, max_runs: int | None = None,
        notice: Callable[[str], None] | None = None) -> pa.Table:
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
        Continue the sweep already in `out` (same file): every chunk on disk is checked
        (:func:`verify_chunk`); missing, damaged and foreign ones run.
    executor : {"process", "thread"}
        Local parallelism over chunks (see docs/performance.md for the measurements).
    progress : callable, optional
        Called after each chunk with (runs done, runs in total, chunk index, chunk seconds).
    dask_processes : bool
        With ``dask="local"``: worker processes (default) or worker threads of this process
        (still over TCP on 127.0.0.1; quicker to start, used by the tests).
    max_runs : int, optional
        Refuse a sweep of more runs (default :data:`MAX_RUNS`).
    notice : callable, optional
        Called with a line of text for what resume finds (chunks that fail their checks).

    Returns
    -------
    pyarrow.Table
        Every varied input, every metric and the failure cause (docs/sweeps.md, Results).

    Raises
    ------
    aiactl.ConfigError
        A bad sweep file, `workers` or `executor`, a sweep beyond `max_runs` or the memory
        budget, Dask missing for `dask`, or an `out` folder another sweep writes.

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
    check_size(spec, n_workers, max_runs)
    if dask:
        _need_dask()
    say = notice if notice is not None else (lambda text: None)
    outp = lock_target(out) if out is not None else None
    lock = None
    created = False
    if outp is not None:
        # one writer per folder (the shared lock of the output folders, on the resolved path; a
        # killed run's lock is free, or recognised as stale)
        outp.parent.mkdir(parents=True, exist_ok=True)
        lock = _Lock(outp.parent / f".{outp.name}.lock", "--out")
        lock.acquire()
        created = not (outp / _MANIFEST).exists() and not (outp.exists() and any(outp.iterdir()))
    try:
        return _run(spec, outp, n_workers, dask, resume, executor, progress, dask_processes, say)
    except BaseException:
        if created and outp is not None and not any((outp / _CHUNKS).glob("chunk-*.parquet")):
            with _signals_held():  # a start that failed leaves no folder to block the next run
                shutil.rmtree(outp, ignore_errors=True)
        raise
    finally:
        if lock is not None:
            lock.release()


def _run(spec: SweepSpec, outp: Path | None, n_workers: int, dask: str | None, resume: bool, executor: str,
         progress: Progress | None, dask_processes: bool, notice: Callable[[str], None]) -> pa.Table:
    pending = _prepare(spec, outp, resume, notice) if outp is not None else list(range(spec.n_chunks))
    done = spec.n_runs - sum(len(spec.chunk_range(k)) for k in pending)
    tables: dict[int, bytes] = {}
    src = (_dask(spec, pending, dask, n_workers, dask_processes) if dask
           else _local(spec, pending, n_workers, executor))
    with contextlib.closing(src):  # an interrupt here stops the workers at once (the generator's clean-up)
        for k, data, secs in src:
            if outp is not None:
                write_atomic(_chunk_path(outp, k), data)
            else:
                tables[k] = data
            done += len(spec.chunk_range(k))
            if progress is not None:
                progress(done, spec.n_runs, k, secs)
    if outp is None:
        parts = [_read(io.BytesIO(tables[k])) for k in range(spec.n_chunks)]
        return pa.concat_tables(parts) if parts else pa.table({})
    table = _gather(spec, outp)
    write_atomic(outp / "results.parquet", _parquet_bytes(table))
    return table


def _read(source: Any) -> pa.Table:
    """A chunk or result table (the chunk's key-value metadata dropped)."""
    return pq.read_table(source).replace_schema_metadata(None)


def _gather(spec: SweepSpec, out: Path) -> pa.Table:
    n_chunks = spec.n_chunks
    missing = [k for k in range(n_chunks) if not _chunk_path(out, k).exists()]
    if missing:
        raise ConfigError(f"{len(missing)} of {n_chunks} chunks are missing (first: {missing[0]}); "
                          "run the sweep again with --resume", str(out))
    parts = []
    for k in range(n_chunks):
        table, why = verify_chunk(spec, k, _chunk_path(out, k))
        if table is None:
            raise ConfigError(f"chunk {k} {why}; run the sweep again with --resume (it runs that chunk again)",
                              str(_chunk_path(out, k)))
        parts.append(table)
    return pa.concat_tables(parts)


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
