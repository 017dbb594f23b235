"""Load-force steps during a run (f_step from t_step on, a field of the pneumatic plant) as a sweep
axis: experiments/sweeps/load_step.toml in a tiny version, what the step does to the traces, and
the refusal of a load step on a linear plant."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import aiactl.sweep as sw
from aiactl._core import load
from aiactl.cli import main
from aiactl.pneumatic_params import C_FIELDS, PneumaticParams
from aiactl.runfile import load_run_config

REPO = Path(__file__).resolve().parents[1]
STUDY = REPO / "experiments" / "sweeps" / "load_step.toml"


def _tiny() -> str:
    """load_step.toml cut to 3 scenarios of 1 s (step at 0.5 s), no mass/friction spread, no noise."""
    text = STUDY.read_text()
    edits = [("samples = 8 ", "samples = 1 "), ("t_end = 10.0", "t_end = 1.0"), ("ess_window = 3.0", "ess_window = 0.3"),
             ("t_step = 5.0", "t_step = 0.5"), ("initial = 50.0", "initial = 99.0"),
             ("noise_std = 0.005", "noise_std = 0.0"),
             ("values = [-20.0, -10.0, -5.0, 0.0, 5.0, 10.0, 20.0]", "values = [-15.0, 0.0, 15.0]"),
             ('mass = { dist = "uniform", rel = 0.3 }\n', ""), ('friction = { dist = "uniform", rel = 0.3 }\n', "")]
    for a, b in edits:
        assert a in text, a
        text = text.replace(a, b, 1)
    return text


@pytest.mark.parametrize("precision", ["double", "float"])
def test_balance_after_the_step_is_the_c_one(precision):
    core = load(precision)
    ffi, lib = core.ffi, core.lib
    p = PneumaticParams(f_step=12.0, t_step=0.0, x_init=0.1)   # t_step = 0: in effect from reset
    prm = ffi.new("aia_pneu_params *")
    for n in C_FIELDS:
        setattr(prm, n, getattr(p, n))
    s = ffi.new("aia_pneu *")
    assert lib.aia_pneu_init(s, prm) == lib.AIA_OK
    pb = ffi.new("aia_real *")
    assert lib.aia_pneu_balance_pressure(s, 0.1, pb) == lib.AIA_OK
    tol = 1e-12 if precision == "double" else 1e-6
    assert pb[0] == pytest.approx(p.balance_pressure(0.1, after_step=True), rel=tol)
    assert s.p2 == pytest.approx(pb[0], rel=tol)                    # the initial rest includes the step
    assert (p.balance_pressure(0.1, after_step=True) - p.balance_pressure(0.1)) * p.piston_area == \
        pytest.approx(12.0, rel=1e-9)


def test_the_load_step_sweeps_positioning_pid_is_the_physics_tuned_one():
    spec = sw.load_spec(STUDY)
    rec = load_run_config(REPO / "experiments" / "physics-tuned" / "positioning.toml")["controller"]
    assert spec.base.entry("positioning PID").config == rec
    assert spec.n_runs == 7 * 8 * 5 and float(spec.base.plant.params.t_step) == 5.0


def test_tiny_load_step_sweep(tmp_path):
    f = tmp_path / "tiny.toml"
    f.write_text(_tiny())
    spec = sw.load_spec(f)
    table = sw.run(spec, workers=1)
    labels = spec.base.labels
    rows = table.to_pylist()
    assert sorted({r["plant.f_step"] for r in rows}) == [-15.0, 0.0, 15.0]
    assert len(rows) == 3 * len(labels)
    t_step = 0.5
    for lab in labels:
        idx = {r["plant.f_step"]: r["run"] for r in rows if r["controller"] == lab}
        resp = {f: sw.rerun(spec, i) for f, i in idx.items()}
        t = np.asarray(resp[0.0].t)
        y = {f: np.asarray(r.y) for f, r in resp.items()}
        before = t < t_step
        # nothing changes before the load step, bit for bit (same plant otherwise, no noise)
        for fs in (-15.0, 15.0):
            assert np.array_equal(y[fs][before], y[0.0][before]), (lab, fs)
            first = int(np.argmax(y[fs] != y[0.0]))
            assert y[fs][first] != y[0.0][first], (lab, fs)
            assert t_step < t[first] < t_step + 0.02, (lab, fs, t[first])
        # 15 N > break-away (8 N): a force opposing extension pushes the piston back, a pulling one out
        k = int(np.searchsorted(t, t_step + 0.03))
        assert y[15.0][k] < y[0.0][k] - 0.1 < y[-15.0][k] - 0.2, (lab, y[15.0][k], y[0.0][k], y[-15.0][k])
        # the sweep's table holds what the re-run gives
        for fs, i in idx.items():
            row = next(r for r in rows if r["run"] == i)
            assert row["itae"] == resp[fs].summary["itae"], (lab, fs)


@pytest.mark.parametrize("key", ["f_step", "t_step"])
def test_load_step_on_a_linear_plant_exits_2(tmp_path, capsys, key):
    text = _tiny().replace('type = "pneumatic"\npreset = "default"\n\n[plant.params]\nt_step = 0.5',
                           'type = "preset"\npreset = "ipa-paper"', 1)
    assert 'preset = "ipa-paper"' in text
    text = text.replace("f_step = { values", f"{key} = {{ values", 1)
    f = tmp_path / "linear.toml"
    f.write_text(text)
    out = tmp_path / "out"
    assert main(["sweep", str(f), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    line = text[:text.index(f"{key} = {{ values")].count("\n") + 1
    assert f"linear.toml:{line}:" in err and key in err and "pneumatic plant only" in err, err
    assert "Traceback" not in err
    assert not out.exists()
