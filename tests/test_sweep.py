"""aiactl sweep: reproducible draws, identical tables whatever runs them (1 core, all cores, threads,
Dask, interrupted and resumed), summaries against direct computation, rows re-run through simulate,
the drift study, bad files, and the C summary's hunting figures against the traces."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest

import aiactl.sweep as sw
from aiactl import NonlinearAIA, PI, Sensor, ipa_paper, simulate
from aiactl.cli import main
from aiactl.metrics import count_reversals
from aiactl.pneumatic import pneumatic_plant
from aiactl.simulate import window_start

REPO = Path(__file__).resolve().parents[1]

BASE = """
[sweep]
name = "t"
seed = {seed}
samples = {samples}
chunk = {chunk}
dt = 0.001
t_end = {t_end}
ess_window = 0.5
diverge_limit = 1e4

[plant]
type = "preset"
preset = "ipa-paper"

[reference]
type = "step"
initial = 0.0
final = 100.0

[sensor]
quantum = 0.01
noise_std = {noise}

[[controllers]]
label = "PI"
type = "pi"
kp = 27.0
ki = 3.5

[[controllers]]
label = "NonL"
type = "nonlinear_aia"
reading = "signal"
k_n = 0.02
e_max = 50.0
kp_max = 60.0

[vary.plant]
den = {{ dist = "uniform", rel = 0.1 }}
gain = {{ dist = "normal", rel = 0.05 }}

[vary.step]
bounds = [0.0, 200.0]
size = {{ dist = "uniform", low = 10.0, high = 150.0 }}
start = {{ dist = "uniform", low = 0.0, high = 200.0 }}
direction = {{ values = ["up", "down"] }}

[vary.controllers."NonL"]
k_n = {{ values = [0.01, 0.03] }}
"""


def write(tmp_path: Path, name: str = "s.toml", **kw: object) -> Path:
    p = dict(seed=3, samples=3, chunk=4, t_end=2.0, noise=0.005)
    p.update(kw)
    f = tmp_path / name
    f.write_text(BASE.format(**p))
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


# ----------------------------------------------------------------------------- spec and draws

def test_sizes_and_reproducible_draws(tmp_path):
    spec = sw.load_spec(write(tmp_path))
    # grid: direction (2) x samples (3) scenarios; runs per scenario: PI (1) + NonL x k_n grid (2)
    assert spec.n_scenarios == 6 and spec.block == 3 and spec.n_runs == 18
    allruns = spec.runs(range(spec.n_runs))
    some = spec.runs([11, 2, 17])
    for r in some:
        full = allruns[r.index]
        assert r.inputs == full.inputs and r.reference == full.reference and r.sensor == full.sensor
        assert r.controller == full.controller and r.plant == full.plant
    # every controller of a scenario sees the same plant, step and noise
    for s in range(spec.n_scenarios):
        rs = [r for r in allruns if r.scenario == s]
        assert len({(r.plant, r.reference, r.sensor) for r in rs}) == 1
        assert [r.label for r in rs] == ["PI", "NonL", "NonL"]
        assert sorted(r.controller.k_n for r in rs[1:]) == [0.01, 0.03]
    # the stroke bounds hold, steps have the drawn size and direction
    for r in allruns:
        assert 0.0 <= min(r.reference.r_initial, r.reference.r_final)
        assert max(r.reference.r_initial, r.reference.r_final) <= 200.0
        d = r.reference.r_final - r.reference.r_initial
        assert abs(abs(d) - r.inputs["step.size"]) < 1e-9 * abs(d)
        assert (d > 0) == (r.inputs["step.direction"] == "up")
    # the draws depend on the seed
    other = sw.load_spec(write(tmp_path, "o.toml", seed=4))
    assert other.runs([0])[0].inputs["step.size"] != allruns[0].inputs["step.size"]


def test_uniform_draws_are_uniform():
    u = sw.spec.uniforms(1, 0, 0, np.arange(200_000))
    assert u.min() >= 0 and u.max() < 1
    hist = np.histogram(u, bins=10, range=(0, 1))[0]
    # 20000 per bin, binomial sd ~ 134: 6 sd
    assert np.all(np.abs(hist - 20000) < 800)
    v = sw.spec.uniforms(1, 0, 1, np.arange(200_000))
    assert abs(np.corrcoef(u, v)[0, 1]) < 0.01


# ----------------------------------------------------------------------------- identical tables

def test_one_core_all_cores_threads_equal(tmp_path):
    spec = sw.load_spec(write(tmp_path))
    one = sw.run(spec, workers=1)
    assert one.num_rows == spec.n_runs
    assert one.column("run").to_pylist() == list(range(spec.n_runs))
    same(one, sw.run(spec, workers=2))
    same(one, sw.run(spec, workers=2, executor="thread"))
    # to a folder: the same table, and load() reads it back
    t = sw.run(spec, tmp_path / "out", workers=2)
    same(one, t)
    same(one, sw.load(tmp_path / "out"))


def test_dask_local_cluster_equals_local(tmp_path):
    pytest.importorskip("distributed")
    spec = sw.load_spec(write(tmp_path, samples=2))
    # worker threads of a LocalCluster on 127.0.0.1, over TCP (the chunks and the spec are serialised)
    same(sw.run(spec, workers=1), sw.run(spec, workers=2, dask="local", dask_processes=False))


def test_kill_9_then_resume_equals_uninterrupted(tmp_path):
    f = write(tmp_path, samples=8, chunk=3, t_end=5.0, noise=0.0)
    spec = sw.load_spec(f)
    out = tmp_path / "out"
    env = dict(os.environ, AIACTL_NO_PROGRESS="1")
    proc = subprocess.Popen([sys.executable, "-m", "aiactl", "sweep", str(f), "--out", str(out), "--workers", "1",
                             "--no-figures"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    chunks = out / "chunks"
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if chunks.is_dir() and len(list(chunks.glob("chunk-*.parquet"))) >= 3:
                break
            time.sleep(0.005)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait()
    done = sorted(chunks.glob("chunk-*.parquet"))
    assert 3 <= len(done) < spec.n_chunks, "the sweep must be killed part-way"
    assert not (out / "results.parquet").exists()
    # a finished chunk is complete (atomic), and no temporary file is taken for a chunk
    partial = sw.load(out)
    assert partial.num_rows == len(done) * spec.chunk
    # without --resume the folder is refused; with it the sweep completes
    with pytest.raises(sw.engine.ConfigError, match="--resume"):
        sw.run(spec, out, workers=1)
    resumed = sw.run(spec, out, workers=2, resume=True)
    same(sw.run(spec, workers=1), resumed)
    same(resumed, sw.load(out))


# ----------------------------------------------------------------------------- summary and re-runs

def test_summary_equals_direct_computation(tmp_path):
    spec = sw.load_spec(write(tmp_path, samples=4))
    table = sw.run(spec, workers=1)
    summ = sw.summarize(table)
    lab = table.column("controller").to_numpy(zero_copy_only=False)
    fail = table.column("failure").to_numpy(zero_copy_only=False)
    assert list(summ) == ["PI", "NonL"]
    for c, s in summ.items():
        sel = lab == c
        assert s["runs"] == int(sel.sum())
        for cause in sw.FAILURES:
            assert s["failures"][cause] == int(np.sum(fail[sel] == cause))
        for m in sw.SUMMARY_METRICS:
            x = table.column(m).to_numpy(zero_copy_only=False)[sel].astype(float)
            bad = ~np.isfinite(x) | np.isin(fail[sel], ["diverged", "non_finite"])
            assert s["metrics"][m]["n"] == np.count_nonzero(~bad)
            assert s["metrics"][m]["failed"] == np.count_nonzero(bad)
            # failed runs are +inf: sorted, the percentile's neighbours decide (inf when one is failed)
            y = np.sort(np.where(bad, np.inf, x))
            for key, q in (("p5", 5), ("median", 50), ("p95", 95)):
                pos = q / 100 * (y.size - 1)
                lo, hi = y[int(np.floor(pos))], y[int(np.ceil(pos))]
                if np.isinf(hi) and (hi != lo or pos != int(pos)) or np.isinf(lo):
                    assert s["metrics"][m][key] == np.inf, (c, m, key)
                elif not bad.any():
                    assert s["metrics"][m][key] == np.percentile(x, q)
                else:
                    assert s["metrics"][m][key] == pytest.approx(lo + (hi - lo) * (pos - np.floor(pos)), rel=1e-12)


def test_gain_bound_and_divergence_failures(tmp_path):
    text = BASE.format(seed=1, samples=1, chunk=8, t_end=2.0, noise=0.0).replace(
        'label = "PI"\ntype = "pi"\nkp = 27.0', 'label = "PI"\ntype = "pi"\nkp = -50.0')
    f = tmp_path / "f.toml"
    f.write_text(text)
    spec = sw.load_spec(f)
    t = sw.run(spec, workers=1)
    fail = dict(zip(t.column("run").to_pylist(), t.column("failure").to_pylist()))
    labels = t.column("controller").to_pylist()
    maxkp = t.column("max_kp").to_pylist()
    for i, lab in enumerate(labels):
        if lab == "PI":  # positive feedback
            assert fail[i] == "diverged"
        elif maxkp[i] >= 60.0:
            assert fail[i] in ("gain_bound", "never_settled")
    assert "gain_bound" in fail.values()


def test_rows_rerun_through_simulate(tmp_path):
    spec = sw.load_spec(write(tmp_path))
    table = sw.run(spec, workers=1)
    rows = table.to_pylist()
    for i in (0, 4, 11, 17):
        resp = sw.rerun(spec, i)
        s = resp.summary
        row = rows[i]
        for col in sw.METRIC_COLUMNS:
            if col == "reversal_rate":
                want = s["n_reversals"] / resp.t[-1]
            else:
                want = s[col]
            got = row[col]
            assert (math.isnan(got) and math.isnan(want)) or got == want, (i, col)


def test_worst_run_toml_reruns_with_the_cli(tmp_path, capsys):
    f = write(tmp_path, samples=2, t_end=1.0)
    out = tmp_path / "out"
    assert main(["sweep", str(f), "--out", str(out), "--workers", "1"]) == 0
    for name in ("results.parquet", "summary.md", "report.html", "summary.json", "figures/box.png",
                 "figures/cdf.png", "figures/worst.png"):
        assert (out / name).is_file(), name
    worst = sorted((out / "worst").glob("*.toml"))
    assert worst
    table = sw.load(out)
    runs = table.column("run").to_pylist()
    import json as _json
    tom = worst[0]
    i = int(tom.stem.rsplit("run", 1)[1])
    capsys.readouterr()
    assert main(["simulate", "--config", str(tom), "--json"]) in (0, 1)
    payload = _json.loads(capsys.readouterr().out)
    row = table.slice(runs.index(i), 1).to_pylist()[0]
    for col in ("itae", "iae", "overshoot", "settling_time", "final_kp", "max_kp"):
        v = payload["summary"][col]
        assert (v is None and math.isnan(row[col])) or v == row[col], col


# ----------------------------------------------------------------------------- drift

def test_drift_study_gains():
    """A shortened drift.toml (60 s): without a safeguard Kp keeps growing under encoder noise;
    the bounds hold it below kp_max, leakage pulls it back to its start value."""
    text = (REPO / "experiments/sweeps/drift.toml").read_text()
    text = text.replace("t_end = 600.0", "t_end = 60.0").replace("ess_window = 60.0", "ess_window = 10.0")
    spec = sw.parse_spec(__import__("tomllib").loads(text), "drift60", text)
    kp = {}
    for i, lab in enumerate(spec.labels):
        r = sw.rerun(spec, i)
        assert not r.diverged, lab
        kp[lab] = r.kp
    n = len(kp[spec.labels[0]])
    q = [n // 3, 2 * n // 3, n - 1]  # 20 s, 40 s, 60 s: after the transient
    for fam in ("AIA PI", "NonL AIA PI"):
        free = kp[f"{fam}, no safeguard"]
        assert free[q[0]] < free[q[1]] < free[q[2]], fam          # keeps growing under noise
        assert np.all(np.diff(free[q[0]:]) >= 0), fam            # dKp/dt = eta e^2 >= 0 (signal reading)
        bounded = kp[f"{fam}, gain bounds"]
        assert np.max(bounded) <= 40.0
        leak = kp[f"{fam}, leakage"]
        assert leak[q[2]] - 27.0 < 0.5 * (free[q[2]] - 27.0), fam  # pulled back toward K0
        assert leak[q[2]] <= leak[q[1]] + 1e-9, fam                 # no growth once settled


# ----------------------------------------------------------------------------- bad files

@pytest.mark.parametrize("edit, key", [
    (("[vary.plant]\n", "[vary.plant]\nbogus = { dist = \"uniform\", rel = 0.1 }\n"), "bogus"),
    (("den = { dist = \"uniform\", rel = 0.1 }", "den = { dist = \"uniform\", rel = 1.0 }"), "den"),
    (("samples = 3", "samples = 0"), "samples"),
    (("k_n = { values = [0.01, 0.03] }", "k_m = { values = [0.01] }"), "k_m"),
    (("k_n = { values = [0.01, 0.03] }", "k_n = { values = [] }"), "k_n"),
    (("[vary.controllers.\"NonL\"]", "[vary.controllers.\"Nope\"]"), "Nope"),
])
def test_bad_sweep_files_exit_2(tmp_path, capsys, edit, key):
    text = BASE.format(seed=3, samples=3, chunk=4, t_end=2.0, noise=0.005)
    assert edit[0] in text
    bad = text.replace(edit[0], edit[1], 1)
    f = tmp_path / "bad.toml"
    f.write_text(bad)
    out = tmp_path / "out"
    assert main(["sweep", str(f), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert key in err and "Traceback" not in err
    pos = bad.index(edit[1])
    line = bad[:pos].count("\n") + 1 + next(i for i, ln in enumerate(edit[1].splitlines()) if key in ln)
    assert f"bad.toml:{line}:" in err, err
    assert not out.exists()


# ----------------------------------------------------------------------------- C summary vs traces

@pytest.mark.parametrize("case", ["paper", "pneumatic"])
def test_hunting_summary_against_traces(case):
    if case == "paper":
        plant, ctrl, ref, sensor = ipa_paper(), NonlinearAIA(kp=27, ki=3.5, reading="signal"), 100.0, Sensor(0.01)
    else:
        plant, ctrl, ref = pneumatic_plant(), PI(kp=27, ki=3.5, u_min=-100, u_max=100), 100.0
        sensor = Sensor(quantum=0.01, noise_std=0.005, seed=5)
    resp = simulate(plant, ctrl, ref, t_end=4.0, dt=1e-3, sensor=sensor, ess_window=1.0)
    s = resp.summary
    k0 = window_start(len(resp.t), 1e-3, 1.0)
    e = resp.r - resp.y
    assert s["hunt_pp"] == pytest.approx(np.max(e[k0:]) - np.min(e[k0:]), rel=1e-12, abs=1e-15)
    assert s["hunt_mean_abs_e"] == pytest.approx(np.mean(np.abs(e[k0:])), rel=1e-12)
    assert s["n_reversals"] == count_reversals(resp.u, u_before=0.0)
    assert s["n_reversals"] > 0
    assert s["max_kp"] == np.max(np.abs(resp.kp)) and s["max_ki"] == np.max(np.abs(resp.ki))
    # step_metrics on the same trace, with the same window
    m = resp.metrics(ess_window=1.0)
    assert m.hunt_pp == pytest.approx(s["hunt_pp"], rel=1e-12, abs=1e-15)
    assert m.hunt_mean_abs_e == pytest.approx(s["hunt_mean_abs_e"], rel=1e-12)
    assert m.reversal_rate == count_reversals(resp.u) / 4.0
