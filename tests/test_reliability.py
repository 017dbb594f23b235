"""Sweeps under signals, kills and damaged folders: nothing lost, nothing hung, nothing misleading.

* Ctrl-C (SIGINT to the whole process group, as a terminal sends it), SIGTERM and a second Ctrl-C
  at random moments of a busy physics sweep: exit 130/143 within seconds, no traceback, no process
  left, and the message states exactly the chunks on disk;
* kill -9 of the sweep's main process: the workers exit by themselves, the folder lock is free
  (or recognised as stale), ``--resume`` completes the table bit for bit;
* a kill/corrupt suite: random damage to a finished sweep folder (bit flips, truncation, chunks
  copied over others or from another sweep, a damaged manifest), then ``resume``: the table equals
  the uninterrupted one, NaN-aware and bit-exact.  ``AIACTL_SOAK=1`` (``make soak``) runs more.
"""

from __future__ import annotations

import glob
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
import weakref
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest

import aiactl.sweep as sw
from aiactl.errors import ConfigError
from aiactl.sweep import engine

SOAK = bool(os.environ.get("AIACTL_SOAK"))
AIACTL = [sys.executable, "-m", "aiactl"]

PHYSICS = """
[sweep]
name = "busy"
seed = {seed}
samples = {samples}
chunk = {chunk}
dt = 0.001
t_end = {t_end}
diverge_limit = 1e4

[plant]
type = "pneumatic"
preset = "default"

[reference]
type = "step"
initial = 0.0
final = 50.0

[sensor]
quantum = 0.01
noise_std = 0.005

[[controllers]]
label = "PI"
type = "pi"
kp = 27.0
ki = 3.5

[[controllers]]
label = "NonL"
type = "nonlinear_aia"
kp = 27.0
ki = 3.5
k_n = 0.02
e_max = 50.0
kp_max = 60.0

[vary.plant]
mass = {{ dist = "uniform", rel = 0.2 }}

[vary.step]
size = {{ dist = "uniform", low = 10.0, high = 100.0 }}
start = {{ dist = "uniform", low = 0.0, high = 200.0 }}
"""


def physics(tmp: Path, name: str = "p.toml", **kw: object) -> Path:
    p = dict(seed=1, samples=200, chunk=8, t_end=5.0)
    p.update(kw)
    f = tmp / name
    f.write_text(PHYSICS.format(**p))
    return f


def same(a: pa.Table, b: pa.Table) -> None:
    """Equal schemas and bit-identical columns (NaNs included)."""
    assert a.schema.equals(b.schema)
    assert a.num_rows == b.num_rows
    for name in a.column_names:
        x = a.column(name).to_numpy(zero_copy_only=False)
        y = b.column(name).to_numpy(zero_copy_only=False)
        if x.dtype.kind == "f":
            assert np.array_equal(x.view(np.uint64), y.view(np.uint64)), name
        else:
            assert (x == y).all(), name


def group_members(pgid: int) -> list[int]:
    """Live processes (not zombies) of a process group."""
    out = []
    for stat in glob.glob("/proc/[0-9]*/stat"):
        try:
            text = open(stat).read()
        except OSError:
            continue
        f = text.rsplit(")", 1)[1].split()
        if int(f[2]) == pgid and f[0] != "Z":
            out.append(int(stat.split("/")[2]))
    return out


def wait_gone(pgid: int, timeout: float) -> list[int]:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        left = group_members(pgid)
        if not left:
            return []
        time.sleep(0.05)
    return group_members(pgid)


def start_sweep(cwd: Path, *extra: str, out: str = "o") -> subprocess.Popen:
    env = dict(os.environ, AIACTL_NO_PROGRESS="1")
    return subprocess.Popen([*AIACTL, "sweep", "p.toml", "--out", out, "--no-figures", *extra], cwd=cwd, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)


def wait_started(proc: subprocess.Popen, folder: Path, timeout: float = 120.0) -> None:
    deadline = time.monotonic() + timeout
    while not (folder / "sweep.json").exists():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the sweep did not start"
        time.sleep(0.01)


_STATED = re.compile(r"(\d+) of (\d+) chunks \(([\d,]+) of ([\d,]+) runs\) are in (\S+); continue with: (.+)$")


def check_statement(err: str, folder: Path) -> None:
    """The last line says exactly what is on disk.

    multiprocessing's resource tracker (a process of its own, used by Dask's local cluster) may
    still warn about the semaphores of the stopped workers after that line: its two lines are
    Python's, not the sweep's, and are skipped here.
    """
    lines = err.strip().splitlines()
    while len(lines) > 1 and ("resource_tracker" in lines[-1] or "warnings.warn(" in lines[-1]):
        lines.pop()
    last = lines[-1]
    files = sorted((folder / "chunks").glob("chunk-*.parquet")) if (folder / "chunks").is_dir() else []
    m = _STATED.search(last)
    if m is None:
        assert not files, last
        assert re.search(r"(nothing was written|no chunk was written)", last), last
        return
    assert int(m.group(1)) == len(files), (last, len(files))
    assert "--resume" in m.group(6)


# ----------------------------------------------------------------------------- signals

def _trial(tmp: Path, rng: random.Random, executor: str, sig: int, second: bool) -> tuple[float, str]:
    proc = start_sweep(tmp, "--workers", "2", "--executor", executor)
    wait_started(proc, tmp / "o")
    time.sleep(rng.uniform(0.0, 1.5))           # pool start-up, busy workers, writing chunks
    t0 = time.monotonic()
    try:
        os.killpg(proc.pid, sig)
        if second:
            time.sleep(rng.uniform(0.0, 0.3))
            os.killpg(proc.pid, signal.SIGINT)
    except ProcessLookupError:
        pass
    try:
        _, err = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        pytest.fail("the sweep did not stop")
    secs = time.monotonic() - t0
    left = wait_gone(proc.pid, 5.0)
    for pid in left:
        os.kill(pid, signal.SIGKILL)
    assert not left, f"processes left running: {left}"
    if proc.returncode == 0:  # finished before the signal arrived
        return secs, err
    assert proc.returncode == (143 if sig == signal.SIGTERM and not second else 130) or (
        second and proc.returncode in (130, 143)), err
    assert "Traceback" not in err and "Error" not in err, err
    check_statement(err, tmp / "o")
    return secs, err


def test_ctrl_c_to_the_process_group_of_a_busy_sweep_20_of_20(tmp_path):
    """SIGINT to the process group at random moments (a quarter of them followed by a second one),
    four trials at a time: 20 of 20 stop with exit 130, no traceback, nothing left running, and the
    chunks the message names are the chunks on disk.  Beside them, in the same batches: SIGTERM to
    a process pool, and SIGINT, a second SIGINT and SIGTERM to a thread pool."""
    n = 60 if SOAK else 20
    rng = random.Random(26)
    plans = [("process", signal.SIGINT, rng.random() < 0.25) for _ in range(n)]
    plans += [("process", signal.SIGTERM, False), ("thread", signal.SIGINT, False), ("thread", signal.SIGINT, True),
              ("thread", signal.SIGTERM, False)]
    results: list[tuple[str, float, str]] = []
    errors: list[BaseException] = []

    def one(i: int, executor: str, sig: int, second: bool) -> None:
        d = tmp_path / f"t{i}"
        d.mkdir()
        physics(d)
        try:
            results.append((executor, *_trial(d, random.Random(i), executor, sig, second)))
        except BaseException as exc:  # noqa: BLE001 - reported below
            errors.append(exc)

    for k in range(0, len(plans), 4):
        ts = [threading.Thread(target=one, args=(i, *plans[i])) for i in range(k, min(k + 4, len(plans)))]
        for t in ts:
            t.start()
        for t in ts:
            t.join()
    if errors:
        raise errors[0]
    assert len(results) == len(plans)
    stopped = [s for ex, s, err in results if ex == "process" and "interrupted" in err]
    assert len(stopped) >= n // 2, "most trials must interrupt a running sweep"
    assert max(stopped) < 15.0  # 2 s on a quiet machine; the margin is for a loaded one


def test_dask_local_stops_on_ctrl_c(tmp_path):
    pytest.importorskip("distributed")
    physics(tmp_path, samples=4000)  # minutes of work: still busy when the signal comes, on any machine
    proc = start_sweep(tmp_path, "--workers", "2", "--dask", "local")
    wait_started(proc, tmp_path / "o")
    deadline = time.monotonic() + 120
    while not list((tmp_path / "o" / "chunks").glob("chunk-*.parquet")):  # the workers are busy
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.01)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    left = wait_gone(proc.pid, 10.0)
    for pid in left:
        os.kill(pid, signal.SIGKILL)
    assert not left and proc.returncode == 130 and "Traceback" not in err, err
    check_statement(err, tmp_path / "o")


def test_kill_9_of_the_main_process_workers_exit_and_resume_completes(tmp_path):
    """kill -9 of the main process only: its forked workers watch it and exit; the lock they inherited
    is not kept; --resume (a new process) then completes the table bit for bit."""
    f = physics(tmp_path, samples=60)
    proc = start_sweep(tmp_path, "--workers", "2")
    out = tmp_path / "o"
    deadline = time.monotonic() + 120
    while len(list((out / "chunks").glob("chunk-*.parquet"))) < 2 if (out / "chunks").is_dir() else True:
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.01)
    os.kill(proc.pid, signal.SIGKILL)
    proc.communicate()
    left = wait_gone(proc.pid, 10.0)
    for pid in left:
        os.kill(pid, signal.SIGKILL)
    assert not left, f"workers outlived their parent: {left}"
    spec = sw.load_spec(f)
    notes: list[str] = []
    resumed = sw.run(spec, out, workers=1, resume=True, notice=notes.append)
    assert any("resuming" in n for n in notes)
    same(sw.run(spec, workers=1, executor="thread"), resumed)


def test_a_stale_lock_is_recognised(tmp_path):
    """The lock file names a process that is gone while another process (an orphan of it) keeps the
    flock: the lock is stale, taken afresh, and the sweep runs."""
    f = physics(tmp_path, samples=2, t_end=1.0)
    out = tmp_path / "o"
    lock = tmp_path / ".o.lock"
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    holder = subprocess.Popen([sys.executable, "-c", (
        "import fcntl, os, sys, time\n"
        f"fd = os.open({str(lock)!r}, os.O_RDWR | os.O_CREAT)\n"
        "fcntl.flock(fd, fcntl.LOCK_EX)\n"
        f"os.write(fd, b'{dead.pid} 1\\n')\n"
        "print('held', flush=True)\n"
        "time.sleep(60)\n")], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        table = sw.run(sw.load_spec(f), out, workers=1)
        assert table.num_rows == sw.load_spec(f).n_runs
    finally:
        holder.kill()
        holder.wait()


def test_a_live_holder_is_named_and_symlinks_share_the_lock(tmp_path):
    """Two names of one folder (a symbolic link, a path through '..') take the same lock: while one
    sweep writes, the other is refused naming the process, and the first one's table stands."""
    f = physics(tmp_path, samples=4, t_end=1.0, chunk=2)
    spec = sw.load_spec(f)
    (tmp_path / "real").mkdir()
    os.symlink(tmp_path / "real", tmp_path / "L")
    gate = threading.Event()
    release = threading.Event()

    def hold(done: int, total: int, k: int, secs: float) -> None:
        gate.set()
        release.wait(30)

    res: list[object] = []
    t = threading.Thread(target=lambda: res.append(sw.run(spec, tmp_path / "real" / "X", workers=1, progress=hold)))
    t.start()
    try:
        assert gate.wait(60)
        for other in (tmp_path / "L" / "X", tmp_path / "L" / ".." / "real" / "X"):
            with pytest.raises(ConfigError, match=rf"another aiactl \(process {os.getpid()}\)"):
                sw.run(spec, other, workers=1)
    finally:
        release.set()
        t.join()
    same(res[0], sw.load(tmp_path / "L" / "X"))


# ----------------------------------------------------------------------------- integrity


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A finished sweep folder, its spec and table, and a chunk of another sweep."""
    tmp = tmp_path_factory.mktemp("finished")
    spec = sw.load_spec(physics(tmp, samples=6, chunk=3, t_end=1.0))
    other = sw.load_spec(physics(tmp, "q.toml", seed=2, samples=6, chunk=3, t_end=1.0))
    table = sw.run(spec, tmp / "ref", workers=1)
    sw.run(other, tmp / "other", workers=1)
    return tmp, spec, table


def _damage(rng: random.Random, folder: Path, base: Path, spec: sw.SweepSpec) -> str:
    chunks = sorted((folder / "chunks").glob("chunk-*.parquet"))
    k = rng.randrange(len(chunks))
    c = chunks[k]
    kind = rng.choice(["bitflip", "bitflip", "truncate", "copy", "foreign", "delete", "manifest", "garbage",
                       "results", "tmpfile"])
    if kind == "bitflip":
        data = bytearray(c.read_bytes())
        i = rng.randrange(len(data))
        data[i] ^= 1 << rng.randrange(8)
        c.write_bytes(bytes(data))
    elif kind == "truncate":
        data = c.read_bytes()
        c.write_bytes(data[:rng.randrange(len(data))])
    elif kind == "copy":
        src = chunks[(k + 1 + rng.randrange(len(chunks) - 1)) % len(chunks)]
        shutil.copyfile(src, c)
    elif kind == "foreign":
        shutil.copyfile(base / "other" / "chunks" / c.name, c)
    elif kind == "delete":
        c.unlink()
    elif kind == "manifest":
        m = folder / "sweep.json"
        text = m.read_bytes()
        m.write_bytes(text[:rng.randrange(len(text))])
    elif kind == "garbage":
        c.write_bytes(bytes(rng.randrange(256) for _ in range(rng.randrange(1, 2000))))
    elif kind == "results":
        (folder / "results.parquet").write_bytes(b"PAR1 broken")
    else:  # a temporary file a killed write left
        (folder / "chunks" / f".{c.name}.abc123").write_bytes(b"partial")
    (folder / "results.parquet").unlink(missing_ok=True) if kind != "results" else None
    return kind


def test_kill_corrupt_suite_resume_gives_the_same_table(finished, tmp_path):
    """50 random damages of a finished folder (200 with AIACTL_SOAK=1): resume detects each damaged or
    foreign chunk, says so, runs it again, and the table is bit-identical to the uninterrupted one."""
    base, spec, ref = finished
    rng = random.Random(2612)
    n = 200 if SOAK else 50
    kinds: dict[str, int] = {}
    for trial in range(n):
        folder = tmp_path / f"d{trial}"
        shutil.copytree(base / "ref", folder)
        kind = _damage(rng, folder, base, spec)
        kinds[kind] = kinds.get(kind, 0) + 1
        notes: list[str] = []
        table = sw.run(spec, folder, workers=1, resume=True, notice=notes.append)
        same(ref, table)
        same(ref, sw.load(folder))
        if kind in ("truncate", "copy", "foreign", "garbage"):
            assert any("runs again" in x for x in notes), (kind, notes)
        assert not list((folder / "chunks").glob(".chunk-*"))
        shutil.rmtree(folder)
    assert len(kinds) >= 8, kinds


def test_a_bit_flip_anywhere_in_a_chunk_never_passes_silently(finished):
    """Every single-bit flip of a chunk file is either caught by the checks or leaves the values
    (and so the checksum) unchanged: a changed value is never accepted."""
    base, spec, ref = finished
    path = base / "ref" / "chunks" / "chunk-000001.parquet"
    data = path.read_bytes()
    good, why = sw.verify_chunk(spec, 1, path)
    assert why == ""
    rng = random.Random(5)
    for _ in range(400 if SOAK else 120):
        bad = bytearray(data)
        i = rng.randrange(len(bad))
        bad[i] ^= 1 << rng.randrange(8)
        import io
        table, why = sw.verify_chunk(spec, 1, io.BytesIO(bytes(bad)))
        if table is not None:
            same(good, table)


def test_chunks_record_their_sweep_range_and_checksum(finished):
    base, spec, _ = finished
    import json

    import pyarrow.parquet as pq
    meta = json.loads(pq.read_schema(base / "ref" / "chunks" / "chunk-000002.parquet").metadata[engine._META_KEY])
    r = spec.chunk_range(2)
    assert meta["digest"] == spec.digest and meta["chunk"] == 2 and meta["runs"] == [r.start, r.stop]
    assert len(meta["checksum"]) == 32
    # a copy of chunk 1 over chunk 0: refused by its record (the old code gave 600 rows of 400 runs)
    assert "is chunk 1, not 0" in sw.verify_chunk(spec, 0, base / "ref" / "chunks" / "chunk-000001.parquet")[1]
    assert "another sweep" in sw.verify_chunk(spec, 2, base / "other" / "chunks" / "chunk-000002.parquet")[1]


def test_damaged_manifest_without_resume_is_exit_2(finished, tmp_path, capsys):
    base, spec, _ = finished
    folder = tmp_path / "d"
    shutil.copytree(base / "ref", folder)
    (folder / "sweep.json").write_text('{"name": "busy", "dig')
    from aiactl.cli import main
    code = main(["sweep", spec.source, "--out", str(folder), "--no-figures"])
    err = capsys.readouterr().err
    assert code == 2 and "--resume" in err and "Traceback" not in err, err


# ----------------------------------------------------------------------------- sizes


def test_run_count_and_memory_are_stated_and_huge_sweeps_refused(tmp_path, capsys):
    from aiactl.cli import main
    f = physics(tmp_path, samples=10**15)
    t0 = time.monotonic()
    assert main(["sweep", str(f), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "2,000,000,000,000,000 runs" in err and "--max-runs" in err, err
    assert time.monotonic() - t0 < 30 and not (tmp_path / "o").exists()
    g = physics(tmp_path, "g.toml", samples=3, t_end=0.5)
    assert main(["sweep", str(g), "--max-runs", "5"]) == 2
    assert "more than the limit of 5" in capsys.readouterr().err
    assert main(["sweep", str(g), "--no-figures"]) == 0
    err = capsys.readouterr().err
    assert re.search(r"6 runs in 1 chunk\(s\) of 8; memory about [\d.]+ MiB", err), err


GRID = """
[sweep]
name = "huge-grid"
dt = 0.001
t_end = 1.0

[plant]
type = "preset"
preset = "ipa-paper"

[reference]
type = "step"
final = 10.0

[[controllers]]
label = "PI"
type = "pi"
kp = 27.0
ki = 3.5

[vary.controllers."PI"]
kp = {{ values = [{kp}] }}
ki = {{ values = [{ki}] }}
i_term_max = {{ values = [{it}] }}
"""


def test_grids_are_indexed_not_built(tmp_path):
    """Three grid axes of 1,000 values (10^9 runs): sizes and any chunk's inputs without building the
    grid (the old code held 4 GB while loading); the indexing equals itertools.product's order."""
    import itertools
    import tracemalloc
    vals = ", ".join(str(1.0 + i) for i in range(1000))
    f = tmp_path / "g.toml"
    f.write_text(GRID.format(kp=vals, ki=vals, it=vals))
    tracemalloc.start()
    spec = sw.load_spec(f)
    assert spec.n_runs == 10**9
    b = spec.batch(spec.chunk_range(spec.n_chunks - 1))
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 200 * 2**20, peak
    assert b.ctrl_changes(len(b) - 1) == {"kp": 1000.0, "ki": 1000.0, "i_term_max": 1000.0}
    with pytest.raises(ConfigError, match="--max-runs"):
        engine.check_size(spec, 1, None)
    small = tmp_path / "s.toml"
    small.write_text(GRID.format(kp="1, 2, 3", ki="4, 5", it="6, 7, 8, 9"))
    s = sw.load_spec(small)
    expect = list(itertools.product([1, 2, 3], [4, 5], [6, 7, 8, 9]))
    got = [tuple(r.inputs[f"ctrl.{k}"] for k in ("kp", "ki", "i_term_max")) for r in s.runs(range(s.n_runs))]
    assert got == expect


def test_futures_are_dropped_once_taken():
    """The main process keeps at most `depth` futures (and their Parquet bytes) alive, whatever the
    number of chunks (the old code kept every finished chunk's bytes in its futures)."""
    import concurrent.futures as cf
    alive: weakref.WeakSet = weakref.WeakSet()
    most = 0
    with cf.ThreadPoolExecutor(2) as ex:
        def submit(k: int) -> cf.Future:
            f = ex.submit(lambda: (k, b"x" * 1000, 0.0))
            alive.add(f)
            return f
        n = 0
        for _ in engine._windowed(submit, range(300), 4):
            n += 1
            most = max(most, len(alive))
    assert n == 300 and most <= 2 * 4 + 1  # bounded by the window, not by the 300 chunks


# ----------------------------------------------------------------------------- validation and messages

_AXIS_CASES = {
    "size_text": ('[vary.step]\nsize = { values = ["abc"] }\n', "every value must be a finite number"),
    "delay_inf": ('[vary.sensor]\ndelay = { values = [inf] }\n', "whole number of samples"),
    "delay_fraction": ('[vary.sensor]\ndelay = { values = [2.5] }\n', "a fractional delay is refused"),
    "antiwindup_dist": ('[vary.controllers."PI"]\nantiwindup = { dist = "uniform", rel = 0.1 }\n',
                        'give values = [...] or dist = "choice"'),
    "kp_text": ('[vary.controllers."PI"]\nkp = { values = [1.0, "x"] }\n', "every value must be a finite number"),
    "float_range": ('[vary.controllers."PI"]\nkp = { values = [1e39] }\n', "beyond the range of the float build"),
}


@pytest.mark.parametrize("case", sorted(_AXIS_CASES))
def test_bad_sweep_axes_exit_2_naming_file_line_and_key(tmp_path, capsys, case):
    from aiactl.cli import main
    extra, expect = _AXIS_CASES[case]
    text = PHYSICS.format(seed=1, samples=2, chunk=8, t_end=0.5).replace("[vary.step]", "[vary.stepx]") \
        .replace("[vary.stepx]\n", "").replace('size = { dist = "uniform", low = 10.0, high = 100.0 }\n', "") \
        .replace('start = { dist = "uniform", low = 0.0, high = 200.0 }\n', "")
    if case == "float_range":
        text = text.replace("diverge_limit = 1e4", 'diverge_limit = 1e4\nprecision = "float"')
    f = tmp_path / "s.toml"
    f.write_text(text + extra)
    line = (text + extra).splitlines().index(extra.splitlines()[1]) + 1
    assert main(["sweep", str(f), "--no-figures"]) == 2
    err = capsys.readouterr().err
    assert f"{f}:{line}:" in err and expect in err and "Traceback" not in err, err


def test_sweep_delay_axis_records_whole_samples(tmp_path):
    """A whole delay is run and recorded as given (the old code ran 2.5 as 2 and recorded 2.0)."""
    text = PHYSICS.format(seed=1, samples=1, chunk=8, t_end=0.3) + '[vary.sensor]\ndelay = { values = [0, 3] }\n'
    f = tmp_path / "s.toml"
    f.write_text(text)
    t = sw.run(sw.load_spec(f), workers=1)
    assert sorted(set(t.column("sensor.delay").to_pylist())) == [0.0, 3.0]


@pytest.mark.parametrize("key,value", [("t_unsettled", -1), ("t_unsettled", float("nan")), ("t_unsettled", float("inf")),
                                       ("t_unsettled", [1]), ("ratio_unsettled", -1), ("ratio_unsettled", float("nan")),
                                       ("ratio_unsettled", [1]), ("worst_cost", 1e-320), ("penalty_weight", float("inf")),
                                       ("penalty_weight", "x"), ("alpha", 0), ("max_overshoot", -1), ("worst_cost", True)])
def test_robust_objective_keys_are_range_checked(key, value):
    from aiactl.tune.robust import ROBUST_RANGES, RobustObjective
    assert key in ROBUST_RANGES
    with pytest.raises(ConfigError, match=key):
        RobustObjective(**{key: value})


def test_robust_cli_refuses_rewarding_unsettled_runs_and_names_the_file(tmp_path, capsys):
    """t_unsettled below the horizon rewarded runs that never settle (cost -0.57 instead of 0.818 with
    metric = "settling_time"); now exit 2 naming the file and [tune.robust]."""
    from aiactl.cli import main
    from test_robust import _ROBUST_TOML
    cfg = tmp_path / "r.toml"
    for bad in ('t_unsettled = -1', 't_unsettled = 0.5', 'penalty_weight = "x"', 'worst_cost = 1e-320'):
        cfg.write_text(_ROBUST_TOML.replace('aggregate = "worst"', f'aggregate = "worst"\n{bad}'))
        assert main(["tune", "--config", str(cfg)]) == 2, bad
        err = capsys.readouterr().err
        assert str(cfg) in err and "[tune.robust]" in err and "Traceback" not in err and "done (0/" not in err, err


def test_held_out_check_compares_the_drawn_scenarios():
    """The same seed with step_min = 10.000001: every held-out scenario shares the tuning set's noise
    seeds and spread factors (the old check compared exact copies only)."""
    from aiactl.pneumatic import PneumaticPlant
    from aiactl.tune.robust import ScenarioSpread, check_disjoint
    plant = PneumaticPlant()
    tune_set = ScenarioSpread(n=16, seed=3).draw(plant)
    with pytest.raises(ValueError, match="16 of 16 held-out"):
        check_disjoint(tune_set, ScenarioSpread(n=16, seed=3, step_min=10.000001).draw(plant))
    with pytest.raises(ValueError, match="repeat tuning scenarios"):  # noise-free: the factors and the steps
        check_disjoint(ScenarioSpread(n=4, seed=3, noise_std=0.0).draw(plant),
                       ScenarioSpread(n=4, seed=3, noise_std=0.0, step_max=150.00001).draw(plant))
    check_disjoint(tune_set, ScenarioSpread(n=16, seed=4).draw(plant))


def test_scenario_keys_are_range_checked():
    from aiactl.tune.robust import SCENARIO_RANGES, ScenarioSpread
    for key, value in (("n", 10**9), ("seed", -1), ("step_max", 1e300), ("quantum", float("inf")), ("mass", 2.0)):
        assert key in SCENARIO_RANGES
        with pytest.raises(ConfigError, match=key):
            ScenarioSpread(**{key: value})


def test_controller_steps_from_two_threads_get_their_own_outputs():
    """Two threads stepping one controller (u = kp e, stateless with ki = 0): every output is the one of
    the caller's own (r, y) (the old code sent 6,891 of 300,000 outputs to the wrong thread)."""
    from aiactl import PI, Controller
    ctl = Controller(PI(kp=1.0, ki=0.0), dt=0.001)
    wrong = [0, 0]

    def work(i: int, r: float) -> None:
        for _ in range(30_000):
            if ctl.step(r, 0.0) != r:
                wrong[i] += 1

    ts = [threading.Thread(target=work, args=(0, 1.0)), threading.Thread(target=work, args=(1, 2.0))]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    assert wrong == [0, 0]


def test_dask_without_the_extra_names_it_and_leaves_no_folder(tmp_path, capsys, monkeypatch):
    import importlib.util

    from aiactl.cli import main
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name.split(".")[0] in ("dask", "distributed") else real(name, *a))
    f = physics(tmp_path, samples=2, t_end=0.3)
    out = tmp_path / "o"
    assert main(["sweep", str(f), "--out", str(out), "--dask", "local", "--no-figures"]) == 2
    err = capsys.readouterr().err
    assert "pip install 'aiactl[dask]'" in err and "Traceback" not in err, err
    assert not out.exists()
    monkeypatch.undo()
    assert main(["sweep", str(f), "--out", str(out), "--no-figures", "--workers", "1"]) == 0


def test_a_misspelled_flag_prints_the_verbs_usage(capsys):
    from aiactl.cli import main
    with pytest.raises(SystemExit) as exc:
        main(["sweep", "x.toml", "--wrokers", "2"])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and "usage: aiactl sweep" in err and "--wrokers" in err, err


def test_sweep_percentiles_count_failed_runs_as_inf():
    """135 of 200 runs diverged with small partial ITAEs: the median is +inf, not the median of the 65
    that finished (the old summary gave ITAE p50 0.17 against PI's 6.04)."""
    rng = np.random.default_rng(1)
    n = 200
    fail = np.array(["diverged"] * 135 + [""] * 65, dtype=object)
    itae = np.where(fail == "diverged", rng.uniform(0.01, 0.2, n), rng.uniform(5, 7, n))
    ts = np.where(fail == "diverged", np.nan, rng.uniform(1, 2, n))
    cols = {"controller": pa.array(["AIA"] * n), "failure": pa.array(list(fail))}
    for m in sw.SUMMARY_METRICS:
        cols[m] = pa.array(itae if m == "itae" else ts if m == "settling_time" else rng.uniform(0, 1, n))
    s = sw.summarize(pa.table(cols))["AIA"]
    assert s["failures"]["diverged"] == 135
    it = s["metrics"]["itae"]
    assert it["failed"] == 135 and it["n"] == 65
    assert it["median"] == np.inf and it["p95"] == np.inf
    assert 5 <= it["p5"] <= 7


def test_a_diverged_run_is_reported_with_its_time_not_nan():
    """The C summary's figures are NaN from divergence on by design: the warning says "diverged at t = ...",
    never "the command reached |u| = nan"."""
    from aiactl import PI, TransferFunction, simulate
    from aiactl.guards import response_warnings
    resp = simulate(TransferFunction([1.0], [1.0, -1.0]), PI(kp=0.5, ki=0.0), 1.0, 20.0, 1e-3)
    k = int(resp.summary["diverged_at"])
    assert k >= 0
    ws = response_warnings([resp])
    assert any(f"diverged at t = {k * 1e-3:.6g} s" in w for w in ws), ws
    assert not any("nan" in w for w in ws), ws


def _step_csv(path: Path, t_scale: float = 1.0, v_scale: float = 1.0, header: str = "t,u,y") -> Path:
    t = np.arange(600) * 0.001
    u = np.where(t > 0.05, 1.0, 0.0)
    y = np.zeros_like(t)
    for k in range(1, t.size):
        y[k] = y[k - 1] + 0.001 * 5.0 * (u[k - 1] - y[k - 1])
    rows = "\n".join(f"{a * t_scale!r},{b * v_scale!r},{c * v_scale!r}" for a, b, c in
                     zip(t.tolist(), u.tolist(), y.tolist()))
    path.write_text(f"{header}\n{rows}\n")
    return path


@pytest.mark.parametrize("case,args,expect", [
    ("dt_tiny", dict(t_scale=1e-297), "the time step is 1e-300 s"),
    ("dt_huge", dict(t_scale=1e303), "the time step is 1e+300 s"),
    ("scaled", dict(v_scale=1e306), "rescale it"),
    ("columns", dict(header="time,u,y"), "pass --time-col/--input-col/--output-col"),
])
def test_identify_bad_data_exits_2_naming_the_file_and_the_flags(tmp_path, capsys, case, args, expect):
    """Time steps of 1e-300 or 1e300 s gave LinAlgError (exit 1), a reference scaled by 1e306 exit 0 with
    'fit: estimation nan %', a missing column named the Python argument time_col."""
    from aiactl.cli import main
    f = _step_csv(tmp_path / "d.csv", **args)
    assert main(["identify", str(f)]) == 2
    err = capsys.readouterr().err
    assert str(f) in err and expect in err and "Traceback" not in err and "time_col" not in err, err


def test_identify_refuses_gains_and_row_counts_beyond_the_limits(tmp_path, capsys):
    from aiactl.cli import main
    f = _step_csv(tmp_path / "d.csv", header="t,r,y")
    assert main(["identify", str(f), "--closed-loop", "1e308", "--reference-col", "r", "--input-col", "r"]) == 2
    assert "within +-1e+12" in capsys.readouterr().err
    g = _step_csv(tmp_path / "e.csv")
    t0 = time.monotonic()
    assert main(["identify", str(g), "--max-rows", "100"]) == 2
    err = capsys.readouterr().err
    assert "more than 100 rows (the limit of --max-rows)" in err and str(g) in err, err
    assert time.monotonic() - t0 < 10


def test_no_numpy_runtime_warning_reaches_the_terminal(tmp_path, capsys):
    """An overflowing sweep run: NumPy's RuntimeWarnings stay off the terminal (AIACTL_DEBUG shows them)."""
    import warnings as _w

    from aiactl.cli import main
    with _w.catch_warnings():
        _w.simplefilter("default")
        f = physics(tmp_path, samples=1, t_end=0.2)
        f.write_text(f.read_text().replace("kp = 27.0\nki = 3.5\n\n[[controllers]]", "kp = -1e6\nki = 3.5\n\n[[controllers]]"))
        assert main(["sweep", str(f), "--no-figures"]) == 0
        err = capsys.readouterr().err
    assert "RuntimeWarning" not in err and "Warning:" not in err, err


def test_accepted_key_lists_are_complete_and_name_the_bad_key(tmp_path):
    from aiactl.plant_io import plant_from_toml
    from aiactl.runfile import load_run_config
    with pytest.raises(ConfigError) as exc:
        plant_from_toml({"type": "tf", "num": [1.0], "den": [1.0, 1.0], "nmae": "x"})
    for key in ("'name'", "'input_unit'", "'output_unit'", "'num'", "'den'", "'nmae'"):
        assert key in str(exc.value), str(exc.value)
    f = tmp_path / "r.toml"
    f.write_text('[controller]\ntype = "pi"\nkp = 1.0\nki = 1.0\n[sensor]\nquantun = 0.01\n')
    with pytest.raises(ConfigError, match=r"unknown key\(s\) \['quantun'\]; accepted: \['delay'"):
        load_run_config(f)


@pytest.mark.parametrize("verb,args,sig", [
    ("tune", ["--plant", "pneumatic", "--step", "50", "--t-end", "5", "--particles", "40", "--iterations", "200"],
     signal.SIGINT),
    ("identify", ["--plant", "pneumatic", "--signal", "prbs", "--samples", "400000"], signal.SIGTERM),
])
def test_tune_and_identify_stop_on_a_signal_to_the_group(tmp_path, verb, args, sig):
    """The same stop as the sweep's: exit 130/143 within seconds, no traceback, nothing left running,
    no staging folder, and "nothing was written" is true."""
    env = dict(os.environ, AIACTL_NO_PROGRESS="1")
    proc = subprocess.Popen([*AIACTL, verb, *args, "--out", "o"], cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.monotonic() + 120
    while not list(tmp_path.glob(".o.staging-*")):
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.02)
    time.sleep(1.0)
    t0 = time.monotonic()
    os.killpg(proc.pid, sig)
    _, err = proc.communicate(timeout=60)
    secs = time.monotonic() - t0
    left = wait_gone(proc.pid, 5.0)
    for pid in left:
        os.kill(pid, signal.SIGKILL)
    assert not left and proc.returncode == (130 if sig == signal.SIGINT else 143), err
    assert "nothing was written" in err and "Traceback" not in err, err
    assert not (tmp_path / "o").exists() and not list(tmp_path.glob(".o.*"))
    assert secs < 15.0
