"""The array path of a sweep chunk (``SweepSpec.batch`` into the C structs) against the per-run
object path (``SweepSpec.runs``: one validated configuration, Step and Sensor per run, through
``simulate_batch``), and against the tables of the code before it (golden hashes of the drawn inputs)."""

from __future__ import annotations

import sys

import hashlib
import math
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest

import aiactl.sweep as sw
from aiactl._toml import loads
from aiactl.errors import ConfigError
from aiactl.simulate import simulate_batch
from aiactl.sweep.engine import _INT_COLS

from test_sweep import same

DATA = Path(__file__).resolve().parent / "data" / "sweeps"
#: The three sweeps (tests/data/sweeps): the paper's plant with four controllers and every kind of
#: axis but the normal and log-uniform ones, a pole spread, and the pneumatic plant.
SPECS = {name: (DATA / f"{name}.toml").read_text() for name in ("lin", "poles", "pneu")}

#: Hashes of the input columns of the three sweeps above, recorded with the per-run code before the
#: array path (main at 8835742).  They hold the draws, the steps kept in the stroke, the grid and the
#: choice values and the sensor seeds: NumPy integer and float arithmetic only (no SciPy, no libm), so
#: they hold with any supported library version.  The metric columns depend on the plant's
#: discretisation (SciPy's expm) and the C core, and are checked against the object path instead.
GOLDEN_INPUTS: dict[str, dict[str, str]] = {
    'lin': {
        'run': '460c40aca1f47cb1', 'scenario': '3e412b3535a0b37b', 'controller': 'f88c186452a5b81a',
        'plant.den[0]': '51da7b218f07905d', 'plant.den[1]': '29aebf93bf462154', 'plant.den[2]': 'aeb5b2125fc56f88',
        'plant.den[3]': '53c6fa4249a312bd', 'plant.gain': '8a8192aca8c87d43', 'step.size': 'fc1235186400c84e',
        'step.start': '2a2a2ef2ceccef27', 'step.direction': '95ef6e85c06e55fa', 'sensor.delay': '1542a4c6f70c17ac',
        'ctrl.u_max': '95f21e81b0a86170', 'ctrl.ki': 'e845654d17aeb153', 'ctrl.k_n': '43402c55c7d167c3',
        'ctrl.kp_max': '7c43c68ce4812bc7', 'ctrl.kd': 'f7b4eaeee69d6325', 'ctrl.eta': '2fefa09e2a470344',
        'ctrl.d_filter_tau': 'bf715e6c42e8debb', 'r_initial': '903755d0682acae0', 'r_final': '8186421088bebd0b',
        'sensor.seed': '5c55c8f4db4010ba',
    },
    'poles': {
        'run': 'f190072c5052f4f4', 'scenario': 'f190072c5052f4f4', 'controller': '3ba20ab6772e5ed9',
        'plant.pole[0]': '5cee67f66926dbe2', 'plant.pole[1]': '782d0bede9e0b2e5', 'plant.pole[2]': 'e394e3e6b8d39d02',
        'r_initial': '9606fad8b9d46b76', 'r_final': '12b1860fd350dd86', 'sensor.seed': '17b0761f87b081d5',
    },
    'pneu': {
        'run': 'ab25350e3e65efeb', 'scenario': 'ab25350e3e65efeb', 'controller': 'c19f4b5586c69e78',
        'plant.mass': '59093cc749015e17', 'plant.friction': '1a0d30ed9846c7bf', 'step.size': '0da16f679fc9fb71',
        'step.start': '90fc966192c68a97', 'r_initial': '90fc966192c68a97', 'r_final': 'dbdd97e3d4c3a2b0',
        'sensor.seed': '9d908ecfb6b256de',
    },
}


def spec_of(name: str, text: str | None = None) -> sw.SweepSpec:
    text = SPECS[name] if text is None else text
    return sw.parse_spec(loads(text, name), name, text)


def col_hash(t: pa.Table, name: str) -> str:
    x = t.column(name).to_numpy(zero_copy_only=False)
    if x.dtype.kind in "fiu":
        b = np.ascontiguousarray(x.astype(x.dtype.newbyteorder("<"))).tobytes()
    else:
        b = "\x00".join(map(str, x.tolist())).encode()
    return hashlib.sha256(b).hexdigest()[:16]


def object_path(spec: sw.SweepSpec) -> pa.Table:
    """The table built run by run, as the sweep did before the array path: spec.runs() objects through
    simulate_batch, one column at a time from the RunInput objects."""
    runs = spec.runs(range(spec.n_runs))
    b = spec.base
    res = simulate_batch([r.plant for r in runs], [r.controller for r in runs], [r.reference for r in runs],
                         b.t_end, b.dt, substeps=b.substeps, sensor=[r.sensor for r in runs],
                         settle_band=b.settle_band, diverge_limit=None if math.isinf(b.diverge_limit) else
                         b.diverge_limit, precision=b.precision, ess_window=spec.ess_window, hunting=True)
    s = res.summary
    horizon = float(res.t[-1])
    cols = {"run": pa.array([r.index for r in runs], pa.int64()),
            "scenario": pa.array([r.scenario for r in runs], pa.int64()),
            "controller": pa.array([r.label for r in runs], pa.string())}
    for name in spec.input_columns():
        vals = [r.inputs.get(name) for r in runs]
        if any(isinstance(v, str) for v in vals):
            cols[name] = pa.array(vals, pa.string())
        else:
            cols[name] = pa.array([math.nan if v is None else float(v) for v in vals], pa.float64())
    cols["r_initial"] = pa.array([r.reference.r_initial for r in runs], pa.float64())
    cols["r_final"] = pa.array([r.reference.r_final for r in runs], pa.float64())
    cols["sensor.seed"] = pa.array([r.sensor.seed for r in runs], pa.uint64())
    for name in sw.METRIC_COLUMNS:
        if name == "reversal_rate":
            cols[name] = pa.array(s["n_reversals"].astype(float) / horizon, pa.float64())
        else:
            cols[name] = pa.array(s[name], pa.int64() if name in _INT_COLS else pa.float64())
    cols["failure"] = pa.array(sw.failure_causes(s, [r.controller for r in runs], horizon, b.dt), pa.string())
    return pa.table(cols)


@pytest.mark.parametrize("rows_per_call", [None, 2])
@pytest.mark.parametrize("name", sorted(SPECS))
def test_array_path_equals_object_path_and_the_old_inputs(name, rows_per_call, monkeypatch):
    spec = spec_of(name)
    if rows_per_call is not None:  # the chunks' runs go to C two at a time (a chunk is 5 runs)
        monkeypatch.setattr(sys.modules["aiactl.simulate"], "_CHUNK_MAX", rows_per_call)
    table = sw.run(spec, workers=1)
    same(table, object_path(spec))
    assert {c: col_hash(table, c) for c in GOLDEN_INPUTS[name]} == GOLDEN_INPUTS[name]
    # the varied controller fields of the linear sweep take both routes into the C structs: columns
    # (PI, NonL, PID) and one configuration object per run (AIA: kd of a PI structure)
    if name == "lin":
        fail = table.column("failure").to_numpy(zero_copy_only=False)
        assert (fail == "").any() and (fail != "").any()  # both kinds of rows are compared


def test_enumerated_and_structure_fields_as_columns():
    # grid and choice axes of enumerated fields (strings in the table), and the structure of an
    # adaptive controller (which changes the fields that reach C)
    text = SPECS["lin"].replace('[vary.controllers."AIA"]', '[vary.controllers."AIA"]\n'
                                'reading = { values = ["signal", "branch"] }\n'
                                'structure = { dist = "choice", values = ["pi", "pid"] }')
    text = text.replace('[vary.controllers."PID"]', '[vary.controllers."PID"]\n'
                        'derivative = { dist = "choice", values = ["measurement", "error"] }')
    spec = spec_of("lin", text)
    table = sw.run(spec, workers=1)
    same(table, object_path(spec))
    reading = table.column("ctrl.reading").to_pylist()
    labels = table.column("controller").to_pylist()
    assert {v for v, lab in zip(reading, labels) if lab == "AIA"} == {"signal", "branch"}
    assert all(v is None for v, lab in zip(reading, labels) if lab != "AIA")


def test_batch_holds_the_values_of_runs():
    spec = spec_of("lin")
    idx = [37, 2, 18, 2]
    b = spec.batch(idx)
    for j, r in enumerate(spec.runs(idx)):
        assert int(b.index[j]) == r.index and spec.labels[int(b.ctrl[j])] == r.label
        assert float(b.r_initial[j]) == r.reference.r_initial and float(b.r_final[j]) == r.reference.r_final
        assert int(b.sensor["delay"][j]) == r.sensor.delay and int(b.sensor["seed"][j]) == r.sensor.seed
        assert spec.config(r.index, int(b.ctrl[j]), b.ctrl_changes(j)) == r.controller


def test_a_run_the_controller_rejects_is_named_as_before():
    # u_min and u_max drawn independently: some runs have u_min >= u_max, which only the run's own
    # check can find (each axis alone is valid at its extremes)
    text = SPECS["lin"].replace('u_max = { dist = "uniform", low = 50.0, high = 200.0 }',
                                'u_max = { dist = "uniform", low = -90.0, high = 10.0 }\n'
                                'u_min = { dist = "uniform", low = -100.0, high = 0.0 }')
    text = text.replace('u_min = -100.0\n', '')
    spec = spec_of("lin", text)
    bad = None
    for k in range(spec.n_chunks):
        try:
            spec.runs(spec.chunk_range(k))
        except ConfigError as exc:
            bad = k, str(exc)
            break
    assert bad is not None, "the sweep must hold a run with u_min >= u_max"
    k, msg = bad
    assert "u_max" in msg and "[vary.controllers.\"PI\"]" in msg
    with pytest.raises(ConfigError) as exc:
        sw.run_chunk(spec, k)
    assert str(exc.value) == msg
