"""The paper's identification pipeline as a plant kind, and the 'identified' reproduction setting."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from _clean_output import no_library_warnings  # noqa: F401  (autouse: no numpy/scipy warning escapes)
from aiactl import ipa_paper, plant_from_toml
from aiactl.errors import ConfigError
from aiactl.experiment import experiments_dir, load_experiment


def test_identified_plant_recovers_a_linear_source():
    G = ipa_paper()
    p = plant_from_toml({"type": "identified", "source": {"type": "preset", "preset": "ipa-paper"},
                         "signal": "prbs", "amplitude": 1.0, "samples": 4000, "dt": 0.01, "n_est": 2400})
    np.testing.assert_allclose(np.sort(p.poles().real), np.sort(G.poles().real), rtol=1e-4)
    assert p.dc_gain() == pytest.approx(G.dc_gain(), rel=1e-5)
    assert "identified from ipa-paper" in p.name


def test_the_papers_step_pipeline_identifies_the_end_stop():
    """experiment = "open-loop" with the paper's step (the identified setting's comparison row)."""
    from aiactl.tune.deploy import OPEN_LOOP_STEP
    p = plant_from_toml({"type": "identified", "source": {"type": "pneumatic", "preset": "default"}, **OPEN_LOOP_STEP})
    assert p.order == 3
    assert np.all(p.poles().real < 0)
    # a step into the end stop: 'DC gain' = stroke / step, the paper's order of magnitude
    assert p.dc_gain() == pytest.approx(200.0 / 62.0, rel=0.1)


def test_the_identified_setting_identifies_in_closed_loop_inside_the_stroke():
    from aiactl.ident.pipeline import identification_from_toml
    exp = load_experiment(experiments_dir() / "table1-identified.toml")
    ident = identification_from_toml(exp.plant_table, read_plant=plant_from_toml)
    assert ident.experiment == "closed-loop" and ident.plant is exp.plant   # one fit per table
    lo, hi = (float(v) for v in re.match(r"output ([\d.]+)\.\.([\d.]+) mm,", ident.record).groups())
    assert 90.0 < lo < 100.0 < hi < 110.0            # +-5 mm around 100 mm: never near an end stop
    assert "saturated 0.0 %" in ident.record          # the controller stayed linear (the indirect method needs it)
    assert np.all(np.isreal(exp.plant.poles())) and np.all(exp.plant.poles().real < 0)


def test_identified_plant_errors_name_the_key():
    with pytest.raises(ConfigError, match="needs a 'source'"):
        plant_from_toml({"type": "identified"})
    with pytest.raises(ConfigError, match="unknown key"):
        plant_from_toml({"type": "identified", "source": {"type": "preset", "preset": "ipa-paper"}, "order": 3})
    with pytest.raises(ConfigError, match="samples must be an integer"):
        plant_from_toml({"type": "identified", "source": {"type": "preset", "preset": "ipa-paper"}, "samples": 2.5})


# ----------------------------------------------------------------------------- the closed-loop experiment

TRUTH = {"type": "tf", "num": [2.0], "den": [1.0, 3.0, 0.0]}   # an integrator and a lag, known exactly
CLOSED = {"type": "identified", "source": TRUTH, "experiment": "closed-loop", "kp": 1.5, "reference_amplitude": 1.0,
          "bit": 0.3, "samples": 3000, "dt": 0.01, "control_dt": 0.001, "poles": 2, "zeros": 0}


def test_closed_loop_pipeline_recovers_a_known_linear_plant():
    """Under a P controller with a PRBS reference (sensor noise on), the indirect fit returns the plant itself."""
    p = plant_from_toml({**CLOSED, "noise_std": 0.01, "seed": 3})
    np.testing.assert_allclose(p.den, [1.0, 3.0, 0.0], atol=0.03)
    np.testing.assert_allclose(p.num, [2.0], rtol=0.01)
    assert "closed loop: P 1.5" in p.name and "indirect fit" in p.name


def test_closed_loop_data_is_the_loop_that_ran():
    """The logged command is the controller's: u = kp (r - y_measured) at each control step, averaged."""
    from aiactl.ident.pipeline import closed_loop_data
    d, r, _ = closed_loop_data(plant_from_toml(TRUTH), kp=1.5, reference_amplitude=1.0, bit=0.3, samples=400,
                               dt=0.01)   # control_dt = dt: one command per sample
    np.testing.assert_allclose(d.u, 1.5 * (r - d.y), atol=1e-12)
    assert r[0] == 0.0 and len(np.unique(r)) == 2 and np.ptp(r) == pytest.approx(2.0)   # a +-1 PRBS, from rest


BAD_KEYS = [
    ("bit = 0.5 ", "bit = 0.015 ", "bit", "whole number"),
    ('method = "indirect"', 'method = "both"', "method", "indirect"),
    ('kp = 6.0 ', 'kp = "6" ', "kp", "finite number"),
    ('u_limit = 100.0', 'u_limit = 100.0\nsignal = "step"', "signal", "open-loop"),
    ('zeros = 0', 'zeros = 2', "zeros", "strictly proper"),
    ('bit = 0.5 ', 'bitt = 0.5 ', "bitt", "unknown key"),
]


@pytest.mark.parametrize("old, new, key, words", BAD_KEYS, ids=[b[2] for b in BAD_KEYS])
def test_bad_identification_keys_exit_2_naming_file_line_and_key(tmp_path, capsys, old, new, key, words):
    from aiactl.cli import main
    text = (experiments_dir() / "table1-identified.toml").read_text()
    assert text.count(old) == 1
    bad = text.replace(old, new)
    path = tmp_path / "exp.toml"
    path.write_text(bad)
    line = next(i for i, ln in enumerate(bad.splitlines(), 1) if ln.startswith(f"{key} ") or ln.startswith(f"{key}="))
    assert main(["run", str(path), "--quick", "--no-grid", "--no-sensitivity"]) == 2
    err = capsys.readouterr().err
    assert f"exp.toml:{line}: [plant] {key}:" in err and words in err and "Traceback" not in err


def test_missing_closed_loop_key_is_named():
    table = {k: v for k, v in CLOSED.items() if k != "bit"}
    with pytest.raises(ConfigError, match=r"\[plant\] bit: experiment = 'closed-loop' needs bit"):
        plant_from_toml(table)


# ----------------------------------------------------------------------------- the identified setting

def test_committed_controllers_are_used_only_for_the_model_they_were_tuned_on():
    from aiactl.paper.identified import TUNED_DIR, load_cached
    exp = load_experiment(experiments_dir() / "table1-identified.toml")
    folder = experiments_dir().parent / TUNED_DIR / "closed-loop-indirect"
    configs = load_cached(folder, exp.plant)
    assert configs is not None and list(configs) == ["pi", "pid", "aia", "nonlinear_aia"]
    other = type(exp.plant)(exp.plant.num, [1.0, exp.plant.den[1], exp.plant.den[2] * (1 + 1e-12)])
    assert load_cached(folder, other) is None      # another model: the run tunes instead


@pytest.mark.parametrize("experiment", ["closed-loop-indirect", "open-loop-step"])
def test_committed_controllers_run_on_their_model_as_single_run_files(capsys, experiment):
    from aiactl.cli import main
    from aiactl.paper.identified import TUNED_DIR
    for path in sorted((experiments_dir().parent / TUNED_DIR / experiment).glob("*.toml")):
        assert main(["simulate", "--config", str(path), "--json"]) == 0, path
        doc = json.loads(capsys.readouterr().out)
        assert doc["plant"].startswith("identified from pneumatic")


def test_the_identified_setting_reports_its_experiment_and_the_deployment(tmp_path):
    from aiactl.paper.reproduce import reproduce
    out = tmp_path / "results"
    rr = reproduce(settings=("identified",), out=out, quick=True, grid=False, sensitivity=False, table3=False)
    assert rr.failures == ()
    md = (out / "report.md").read_text()
    assert ("identified from the physics plant by the closed-loop experiment (closed loop: P 6 % duty/mm holding "
            "100 mm, PRBS reference +-5 mm with bits of 0.5 s") in md
    assert "the committed controllers of experiments/identified-tuned/, tuned on exactly this model" in md
    js = json.loads((out / "tables" / "identified" / "deployment.json").read_text())
    assert js["experiment"] == "closed-loop"
    assert list(js["deployments"]) == ["closed-loop (indirect)", "open-loop step (the paper's)"]
    for table in ("Table 1:", "Table 2:", "Table 3:"):
        assert any(v.startswith(table) for v in js["verdicts"]), table
    dep = js["deployments"]["closed-loop (indirect)"]
    assert set(dep["on_model"]) == set(dep["on_plant"]) == {"pi", "pid", "aia", "nonlinear_aia"}
    assert "model -> plant" in rr.text and "which experiment works" in rr.text
