"""simulate_batch on references generated in the C core, in chunks, on several threads.

- The C generator (aia_ref.h) gives, for every reference kind, the bits of the array
  ``Reference.values(t).astype(dtype)`` (sine: the C library's sin, element by element).
- Batch == single run, bit for bit (summaries and traces), for every kind, in one thread and in
  several, whatever the chunk size.
- Without traces no runs x samples array is allocated (tracemalloc's peak stays far below it).
- The SciPy-free tf2ss gives SciPy's realisation bit for bit.
"""

from __future__ import annotations

import importlib
import math
import tracemalloc
import warnings

import numpy as np
import pytest

from aiactl import NonlinearAIA, PI, TransferFunction, ipa_paper, simulate, simulate_batch
from aiactl._core import load
from aiactl.errors import ConfigError
from aiactl.references import ArrayReference, MultiStep, Ramp, Sine, Step

sim_mod = importlib.import_module("aiactl.simulate")
G = ipa_paper()
DT = 1e-3


class ShiftedStep(Step):
    """A reference type of the user's (its samples go to C as an array)."""

    def values(self, t: np.ndarray) -> np.ndarray:
        return super().values(t) + 1.0


def references() -> list:
    """Every kind, with instants on, near and between samples, beyond the horizon, negative slopes."""
    rng = np.random.default_rng(3)
    ta = np.cumsum(rng.uniform(0.003, 0.08, 30)) - 0.01
    return [
        Step(final=100.0), Step(final=-40.0, initial=20.0, t_step=0.0105), Step(final=7.0, t_step=0.25),
        Step(final=5.0, initial=60.0, t_step=0.2 - 5e-13), Step(final=3.0, t_step=9.0),
        MultiStep(times=(0.0, 0.1, 0.1 + 1e-13, 0.3), values=(10.0, 50.0, 30.0, -20.0), initial=5.0),
        MultiStep(times=(0.05,), values=(80.0,)),
        Ramp(slope=200.0), Ramp(slope=-150.0, initial=40.0, t_start=0.05, final=-10.0),
        Ramp(slope=300.0, initial=-5.0, t_start=0.1, final=60.0),
        Sine(amplitude=30.0, frequency=2.5, offset=50.0, phase=0.3), Sine(amplitude=1e3, frequency=0.7),
        ArrayReference(ta, rng.uniform(-50, 120, ta.size)), ArrayReference(np.array([0.0]), np.array([42.0])),
        ShiftedStep(final=30.0),
    ]


@pytest.mark.parametrize("precision", ["double", "float"])
def test_c_references_are_the_arrays_of_the_python_references(precision):
    core = load(precision)  # type: ignore[arg-type]
    n = 701
    t = np.arange(n) * DT
    refs = references()
    table = sim_mod._ref_table(core, refs, DT, t)  # holds the arrays its rows point into
    got = sim_mod._ref_samples(core, table.rows, n)
    absmax = sim_mod._ref_absmax(core, table.rows, n)
    for i, ref in enumerate(refs):
        if isinstance(ref, Sine):  # the C library's sin, sample by sample
            want = np.array([ref.offset + ref.amplitude * math.sin(2 * math.pi * ref.frequency * x + ref.phase)
                             for x in t])
            # NumPy's own sin is the same where it calls the C library, within an ulp elsewhere
            assert np.allclose(ref.values(t), want, rtol=1e-15, atol=0)
        else:
            want = ref.values(t)
        want = want.astype(core.dtype)
        assert np.array_equal(got[i].view(np.uint8), want.view(np.uint8)), (i, ref)
        assert absmax[i] == float(np.max(np.abs(want))), (i, ref)


@pytest.mark.parametrize("precision", ["double", "float"])
def test_batch_equals_each_run_alone_for_every_kind_in_any_split(precision, monkeypatch):
    refs = references()
    n = len(refs)
    cfgs = [NonlinearAIA(kp=27, ki=3.5, reading="signal", k_n=0.01 + 0.002 * i, e_max=50) for i in range(n)]
    cfgs[3] = PI(kp=20, ki=2.0, u_min=-100, u_max=100)
    plants = [G if i % 3 else TransferFunction([2.0], [1.0, 3.0]) for i in range(n)]
    kw = dict(t_end=0.4, dt=DT, precision=precision, hunting=True)
    one = [simulate(plants[i], cfgs[i], refs[i], **kw) for i in range(n)]
    dtype = load(precision).dtype  # type: ignore[arg-type]
    results = [simulate_batch(plants, cfgs, refs, traces=True, workers=1, **kw)]
    monkeypatch.setattr(sim_mod, "_CHUNK_MAX", 4)  # chunks of 4 runs on 3 threads, and one thread
    results += [simulate_batch(plants, cfgs, refs, traces=tr, workers=w, **kw) for tr, w in ((True, 3), (False, 3),
                                                                                            (False, 1))]
    for res in results:
        for i in range(n):
            for k, v in one[i].summary.items():
                assert np.array_equal(np.float64(res.summary[k][i]), np.float64(v), equal_nan=True), (i, k)
            if res.traces is not None:
                for k in ("y", "u", "kp", "ki", "eta", "i_term"):
                    want = getattr(one[i], k).astype(dtype)
                    assert np.array_equal(res.traces[k][i].view(np.uint8), want.view(np.uint8)), (i, k)
                assert np.array_equal(res.traces["flags"][i], one[i].flags)
            assert np.array_equal(res.r[i], one[i].r)  # the samples the run saw
    # the runs differ (the comparison is not between copies of one run)
    assert len({float(v) for v in results[0].summary["iae"]}) >= n - 1


def test_a_shared_reference_and_one_per_run_give_the_same_bits():
    cfgs = [NonlinearAIA(kp=27, ki=3.5, reading="signal", k_n=0.02, e_max=50 + i) for i in range(40)]
    ref = Ramp(slope=100.0, final=80.0)
    shared = simulate_batch(G, cfgs, ref, 0.3, DT)
    per_run = simulate_batch(G, cfgs, [ref] * 39 + [Step(final=80.0)], 0.3, DT, workers=2)
    for k in shared.summary:
        assert np.array_equal(shared.summary[k][:39], per_run.summary[k][:39], equal_nan=True)
    assert shared.r.shape == (301,) and per_run.r.shape == (40, 301)


def test_without_traces_no_runs_by_samples_array_is_allocated():
    n_runs, t_end = 400, 30.0  # runs x samples in float64 would be 96 MB
    refs = [Step(final=50.0 + 0.1 * i) for i in range(n_runs)]
    simulate_batch(G, PI(), refs[:2], 0.01, DT)  # loads and discretises outside the measurement
    tracemalloc.start()
    try:
        res = simulate_batch(G, NonlinearAIA(kp=27, ki=3.5, reading="signal", k_n=0.02, e_max=50), refs, t_end, DT,
                             workers=2)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert np.all(res.summary["diverged_at"] == -1) and np.all(np.isfinite(res.summary["iae"]))
    assert peak < 8 * 2**20, peak
    assert n_runs * (round(t_end / DT) + 1) * 8 > 10 * 8 * 2**20
    # a million runs of 10 s at 1 ms fit in far less than 1 GiB; with traces the budget refuses them
    core = load("double")
    assert sim_mod.memory_estimate(core, 10**6, 10_001, traces=False, shared_reference=False) < 2**30
    with pytest.raises(ConfigError, match=r"needs about .* GiB \(1000000 run\(s\) x 10001 samples, with traces\)"):
        simulate_batch(G, [PI()] * 10**6, 100.0, 10.0, DT, traces=True)


def test_workers_must_be_positive_and_the_first_error_in_run_order_is_raised(monkeypatch):
    with pytest.raises(ConfigError, match="workers"):
        simulate_batch(G, PI(), 10.0, 0.1, DT, workers=0)
    monkeypatch.setattr(sim_mod, "_CHUNK_MAX", 2)
    refs = [Step(final=10.0, initial=5.0 if i in (5, 9) else 0.0) for i in range(12)]
    cfgs = [PI(kp=2.0, ki=0.0 if i in (5, 9) else 1.0) for i in range(12)]  # a start away from 0 needs ki
    with pytest.raises(ConfigError, match="ki != 0"):
        simulate_batch(G, cfgs, refs, 0.1, DT, workers=3)


def test_tf2ss_is_scipys_realisation_bit_for_bit():
    import scipy.signal

    from aiactl.plants import _tf2ss
    rng = np.random.default_rng(7)
    for trial in range(150):
        k = int(rng.integers(2, 9))
        m = int(rng.integers(1, k + 1))
        den = rng.normal(size=k) * 10 ** rng.uniform(-3, 3, size=k)
        num = rng.normal(size=m) * 10 ** rng.uniform(-3, 3, size=m)
        if trial % 5 == 0:
            num[0] = 1e-15  # dropped as a leading zero by both
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            want = scipy.signal.tf2ss(num, den)
        got = _tf2ss(tuple(num), tuple(den))
        for a, b in zip(want, got):
            a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
            assert a.shape == b.shape and np.array_equal(a.view(np.uint64), b.view(np.uint64)), trial


@pytest.mark.parametrize("precision", ["double", "float"])
def test_one_run_of_simulate_batch_is_that_run_in_a_batch_for_every_kind(precision):
    # one run goes straight to aia_sim_run_ref (cached structs); in a batch it is a lane of the kernel
    refs = references()
    cfg = NonlinearAIA(kp=27, ki=3.5, reading="signal", k_n=0.015, e_max=50)
    kw = dict(t_end=0.4, dt=DT, precision=precision, hunting=True)
    batch = simulate_batch(G, [cfg] * len(refs), refs, workers=2, **kw)
    for i, ref in enumerate(refs):
        for traces in (False, True):
            one = simulate_batch(G, cfg, ref, traces=traces, **kw)
            for k in one.summary:
                assert np.array_equal(one.summary[k], batch.summary[k][i:i + 1], equal_nan=True), (i, k)
            assert one.r.shape == (401,) and np.array_equal(one.r, batch.r[i])
            if traces:
                assert one.traces is not None and one.traces["y"].shape == (1, 401)


def test_batch_threads_are_kept_and_a_forked_child_starts_its_own():
    import os
    import threading

    refs = [Step(final=10.0 + i) for i in range(64)]
    simulate_batch(G, PI(kp=2.0, ki=1.0), refs, 0.05, DT, workers=2)
    before = {t.name for t in threading.enumerate() if t.name.startswith("aiactl-batch")}
    for _ in range(5):
        simulate_batch(G, PI(kp=2.0, ki=1.0), refs, 0.05, DT, workers=2)
    after = {t.name for t in threading.enumerate() if t.name.startswith("aiactl-batch")}
    assert after == before and len(before) >= 2
    if not hasattr(os, "fork"):
        return
    want = simulate_batch(G, PI(kp=2.0, ki=1.0), refs, 0.05, DT, workers=1).summary["iae"]
    r, w = os.pipe()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # Python 3.12: fork of a threaded process
        pid = os.fork()
    if pid == 0:  # the child: the parent's threads are gone, a batch on 2 threads still completes
        try:
            got = simulate_batch(G, PI(kp=2.0, ki=1.0), refs, 0.05, DT, workers=2).summary["iae"]
            os.write(w, b"1" if np.array_equal(got, want) else b"0")
        finally:
            os._exit(0)
    os.close(w)
    with os.fdopen(r, "rb") as fh:
        assert fh.read() == b"1"
    os.waitpid(pid, 0)


def test_a_block_whose_runs_stop_early_gives_each_run_its_own_bits():
    # most runs diverge at different samples, a few run to the end, some blocks stop early: every
    # run is the run alone (the kernel stops a block once all its lanes have stopped)
    from aiactl import AIA, PID

    # the first 20 runs diverge (a whole block of 16 among them), then stable ones, then more of each
    cfgs = ([AIA(kp=27.0, ki=3.5, eta=float(e)) for e in np.geomspace(1.5, 20.0, 20)]
            + [PI(kp=20.0, ki=2.0), AIA(kp=27.0, ki=3.5, eta=0.01)] * 4 + [AIA(kp=27.0, ki=3.5, eta=2.0)] * 3
            # PIDs (the kernel's lean variant with the derivative): both derivatives, filtered or not
            + [PID(kp=20.0 + 10.0 * i, ki=2.0, kd=0.02 * i, d_filter_tau=0.001 * (i % 3),
                   derivative=("measurement", "error")[i % 2]) for i in range(20)])
    refs = [Step(final=100.0 + 3.0 * i) for i in range(len(cfgs))]
    for precision in ("double", "float"):
        kw = dict(t_end=1.0, dt=DT, precision=precision)
        alone = [simulate_batch(G, cfgs[i], refs[i], **kw) for i in range(len(cfgs))]  # the scalar loop
        div = np.array([int(a.summary["diverged_at"][0]) for a in alone])
        assert np.all(div[:20] >= 0) and len(set(div[:16].tolist())) >= 2 and np.all(div[20:28] < 0)
        for workers in (1, 2):
            res = simulate_batch(G, cfgs, refs, workers=workers, **kw)
            for i, one in enumerate(alone):
                for k in one.summary:
                    assert np.array_equal(one.summary[k], res.summary[k][i:i + 1], equal_nan=True), (precision, i, k)
