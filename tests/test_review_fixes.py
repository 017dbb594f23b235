"""Regression tests for problems found in review (each names the case it guards)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from aiactl import PI, Sine, Step, TransferFunction, ipa_paper, simulate, simulate_batch
from aiactl.cli import main

G = ipa_paper()


def test_one_sided_output_limit_gives_metrics():
    r = simulate(G, PI(u_min=0.0), 100.0, 2.0, 1e-3)
    m = r.metrics()
    assert m.time_saturated > 0 and math.isfinite(m.overshoot)
    assert main(["simulate", "--u-min", "0", "--t-end", "1"]) == 0


def test_metrics_are_measured_from_the_step_instant():
    at0 = simulate(G, PI(), Step(100.0), 6.0, 1e-3).metrics()
    late = simulate(G, PI(), Step(100.0, 0.0, 1.0), 7.0, 1e-3).metrics()
    assert late.settling_time == pytest.approx(at0.settling_time, abs=1e-9)
    assert late.peak_time == pytest.approx(at0.peak_time, abs=1e-9)
    assert late.itae == pytest.approx(at0.itae, rel=1e-9)


def test_metrics_default_to_the_simulation_band():
    r = simulate(G, PI(), 100.0, 10.0, 1e-3, settle_band=0.05)
    assert r.metrics().settling_time == pytest.approx(r.summary["settling_time"], abs=1e-3)


def test_summary_step_figures_are_nan_for_a_non_step_reference():
    res = simulate_batch(G, PI(), Sine(5.0, 0.5, offset=50.0), 4.0, 1e-3)
    assert math.isnan(res.summary["overshoot"][0]) and math.isnan(res.summary["rise_time"][0])
    assert math.isfinite(res.summary["iae"][0])


def test_json_output_is_strict(capsys):
    assert main(["simulate", "--t-end", "1", "--json"]) == 0
    out = capsys.readouterr().out
    data = json.loads(out, parse_constant=lambda c: pytest.fail(f"non-standard JSON token {c}"))
    assert data["controller"]["u_max"] == "inf"


def test_reference_file_survives_the_written_config(tmp_path, capsys):
    ref = tmp_path / "ref.csv"
    ref.write_text("t,r\n0,0\n0.5,20\n1.0,40\n")
    out = tmp_path / "o"
    assert main(["simulate", "--reference-file", str(ref), "--t-end", "2", "--out", str(out), "--json"]) == 0
    first = json.loads(capsys.readouterr().out)["summary"]["iae"]
    assert main(["simulate", "--config", str(out / "config.toml"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["summary"]["iae"] == first


@pytest.mark.parametrize("line", ['t_end = "x"', 'settle_band = "a"', 'diverge_limit = "a"', "substeps = 2.5",
                                  'precision = "quad"'])
def test_bad_simulation_values_exit_2(line, tmp_path, capsys):
    f = tmp_path / "c.toml"
    f.write_text(f"[simulation]\n{line}\n[controller]\ntype = 'pi'\n")
    assert main(["simulate", "--config", str(f)]) == 2
    err = capsys.readouterr().err
    assert "[simulation]" in err and "Traceback" not in err


def test_experiment_file_given_to_simulate_is_refused(tmp_path, capsys):
    f = tmp_path / "e.toml"
    f.write_text("[experiment]\nname = 'x'\n[[controllers]]\ntype = 'pi'\n")
    assert main(["simulate", "--config", str(f)]) == 2
    assert "aiactl run" in capsys.readouterr().err


def test_huge_grid_and_bad_paths_exit_2(tmp_path, capsys):
    assert main(["simulate", "--t-end", "1e6", "--dt", "1e-6"]) == 2
    assert "samples" in capsys.readouterr().err
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["simulate", "--t-end", "0.5", "--out", str(blocker / "sub")]) == 2
    assert "Traceback" not in capsys.readouterr().err


def test_non_utf8_reference_csv_names_the_line(tmp_path, capsys):
    f = tmp_path / "latin.csv"
    f.write_bytes(b"t,r\n0,0\n1,\xe9\n")
    assert main(["simulate", "--reference-file", str(f)]) == 2
    assert f"{f}:3" in capsys.readouterr().err


def test_python_control_systems_and_static_gains_are_plants():
    control = pytest.importorskip("control")
    sys_tf = control.tf(list(G.num), list(G.den))
    a = simulate(sys_tf, PI(), 100.0, 1.0, 1e-3)
    b = simulate(G, PI(), 100.0, 1.0, 1e-3)
    np.testing.assert_allclose(a.y, b.y, rtol=1e-12, atol=1e-12)
    c = simulate(control.tf2ss(sys_tf), PI(), 100.0, 1.0, 1e-3)
    np.testing.assert_allclose(c.y, b.y, rtol=1e-9, atol=1e-9)
    k = TransferFunction([2.0], [1.0])
    assert k.as_state_space().dc_gain() == 2.0
    r = simulate(k, PI(kp=0.1, ki=5.0), Step(initial=1.0, final=2.0), 2.0, 1e-3)
    assert r.y[0] == pytest.approx(1.0)
    assert r.y[-1] == pytest.approx(2.0, abs=1e-3)


def test_numpy_numbers_and_iterables_are_accepted():
    r = simulate(G, PI(), np.float64(50.0), 1.0, 1e-3, substeps=np.int64(2))
    assert r.reference.r_final == 50.0
    res = simulate_batch(G, (PI(kp=k) for k in (1.0, 2.0)), 10.0, 0.5, 1e-3)
    assert len(res) == 2


def test_more_bad_input_exits_2(tmp_path, capsys):
    assert main(["tune", "--seed", "-1", "--iterations", "1", "--particles", "2", "--t-end", "0.2"]) == 2
    f = tmp_path / "d.csv"
    f.write_text("t,u,y\n" + "\n".join(f"{k * 0.01:.2f},1,{0.1 * k}" for k in range(40)) + "\n")
    assert main(["identify", str(f), "--delay", "-1", "--orders", ""]) == 2
    g = tmp_path / "latin.csv"
    g.write_bytes(b"t,u,y\n0,0,0\n0.01,1,\xe9\n")
    assert main(["identify", str(g), "--orders", ""]) == 2
    assert f"{g}:3" in capsys.readouterr().err
    cfg = tmp_path / "c.toml"
    cfg.write_text("[controller]\ntype = 'pi'\n")
    assert main(["export", "--config", str(cfg), "--dt", "0.01", "--out", str(tmp_path)]) == 2
    assert main(["export", "--config", str(cfg), "--dt", "0.01", "--name", "int",
                 "--out", str(tmp_path / "p.h")]) == 2
    err = capsys.readouterr().err
    assert "folder" in err and "C identifier" in err and "Traceback" not in err


def test_saved_plot_leaves_pyplot_alone(tmp_path):
    import matplotlib
    import matplotlib.pyplot as plt
    backend = matplotlib.get_backend()
    before = plt.get_fignums()
    simulate(G, PI(), 100.0, 1.0, 1e-3).plot(tmp_path / "r.png")
    assert plt.get_fignums() == before and matplotlib.get_backend() == backend
    assert (tmp_path / "r.png").stat().st_size > 0


def test_a_tie_is_not_the_lowest():
    from aiactl.paper.verdicts import Roles, _c4, _c5
    ro = Roles(pi="PI", pid=None, fixed=((1.0, "AIA"),), nonlinear="NonL")
    row = {"ess": 0.1, "iae": 2.0, "itae": 3.0, "ts": 1.0, "os": 0.5, "_state": "ok"}
    v = {"PI": {**row, "ess": 0.2, "iae": 3.0, "itae": 4.0}, "AIA": dict(row), "NonL": dict(row)}
    holds, total, _ = _c5(v, ro)[:3]
    assert total == 6 and holds == 3   # strictly below PI, tied with AIA
    holds4, total4, _ = _c4(v, ro)[:3]
    assert holds4 == total4 == 3       # "at least as good" accepts the tie
