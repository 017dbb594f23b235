"""Experiment files: loading, validation, error messages, running one experiment."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from aiactl.controllers import AIA, NonlinearAIA, PI, PID
from aiactl.errors import ConfigError
from aiactl.experiment import (Experiment, experiments_dir, list_experiments, load_experiment, parse_experiment,
                               run_experiment)

PAPER_DIR = experiments_dir()
FILES = list_experiments(PAPER_DIR)

MINIMAL = """\
[experiment]
name = "mini"
setting = "paper"
dt = 1e-3
t_end = 1.0

[plant]
type = "preset"
preset = "ipa-paper"

[reference]
type = "step"
final = 100.0

[[controllers]]
label = "PI"
type = "pi"
kp = 27.0
ki = 3.5
"""


def _write(tmp_path: Path, text: str, name: str = "exp.toml") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def test_paper_files_are_found_and_cover_the_settings():
    names = {p.name for p in FILES}
    assert {"table1-paper.toml", "table1-hardware.toml", "table1-physics.toml"} <= names
    settings = {load_experiment(p).setting for p in FILES}
    assert settings == {"paper", "hardware", "physics", "identified"}


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_each_experiment_file_loads_and_validates(path):
    exp = load_experiment(path)
    assert isinstance(exp, Experiment)
    assert exp.controllers and len(set(exp.labels)) == len(exp.labels)
    # every parameter is written out in the paper's files
    assert exp.implicit == (), exp.implicit
    types = [c.config.TYPE for c in exp.controllers]
    assert types == ["pid", "pi", "aia", "aia", "aia", "aia", "nonlinear_aia"]
    assert [c.config.eta for c in exp.controllers if isinstance(c.config, AIA)] == [0.001, 0.01, 0.1, 1.0]
    for c in exp.controllers:  # the paper's initial gains everywhere
        assert (c.config.kp, c.config.ki) == (27.0, 3.5)
        assert c.paper is not None and c.paper.os is not None
    assert exp.reference.r_final == 100.0
    q = exp.with_quick()
    assert q.t_end < exp.t_end and q.quick_applied and q.with_quick() is q
    if exp.setting != "physics":
        assert load_experiment(path).plant is not None


def test_paper_setting_choices():
    exp = load_experiment(PAPER_DIR / "table1-paper.toml")
    assert exp.dt <= 1e-4 and exp.t_end == 15.0 and exp.ess == "final" and exp.settle_band == 0.02
    assert all(math.isinf(c.config.u_max) for c in exp.controllers)
    nl = exp.entry("NonL AIA PI").config
    assert isinstance(nl, NonlinearAIA) and (nl.k_n, nl.e_max, nl.clip) == (0.02, 50.0, "emax")
    hw = load_experiment(PAPER_DIR / "table1-hardware.toml")
    assert hw.dt == 0.01 and hw.sensor.quantum == 0.01 and hw.sensor.noise_std == 0.005
    assert all((c.config.u_min, c.config.u_max, c.config.antiwindup) == (-100.0, 100.0, "conditional")
               for c in hw.controllers)


def test_minimal_file_uses_defaults_and_records_them(tmp_path):
    exp = load_experiment(_write(tmp_path, MINIMAL))
    assert isinstance(exp.controllers[0].config, PI)
    assert "[experiment] substeps" in exp.implicit
    assert exp.ess_window == pytest.approx(0.1)  # 10 % of a 1 s horizon when not given
    assert exp.sensitivity is None and exp.grid is None


_AIA_GAIN_OVER_BOUND = MINIMAL.replace('type = "pi"', 'type = "aia"').replace("ki = 3.5", "ki = 3.5\nkp_max = 10.0")
_SINE = MINIMAL.replace('type = "step"\nfinal = 100.0', 'type = "sine"\namplitude = 1.0\nfrequency = 1.0')
_GRID_ON_PI = MINIMAL + '\n[grid]\ncontroller = "PI"\nbaseline = "PI"\nk_n = [0.0]\ne_max = [1.0]\n'

#: (file text, the ConfigError's message): bad syntax names the line; unknown keys and wrong types
#: name file, line, table and key; missing parts; cross-checks between tables.
BAD_FILES = [
    pytest.param(MINIMAL.replace("dt = 1e-3", "dt = = 1e-3"), r"exp\.toml.*line 4", id="syntax-line"),
    pytest.param(MINIMAL.replace("t_end = 1.0", "t_end = 1.0\nhorizon = 3.0"),
                 r"exp\.toml:6: \[experiment\] horizon: unknown key 'horizon'", id="unknown-key"),
    pytest.param(MINIMAL.replace("ki = 3.5", "ki = 3.5\netta = 1.0"),
                 r"exp\.toml:20: \[\[controllers\]\] #1 \('PI'\) etta: unknown key", id="unknown-controller-key"),
    pytest.param(MINIMAL + "\n[extras]\nx = 1\n", r"unknown table or key 'extras'", id="unknown-table"),
    pytest.param(MINIMAL.replace("kp = 27.0", 'kp = "27"'),
                 r"exp\.toml:18: \[\[controllers\]\] #1 \('PI'\) kp: kp must be a number", id="type-controller"),
    pytest.param(MINIMAL.replace("dt = 1e-3", 'dt = "fast"'), r"exp\.toml:4: \[experiment\] dt: must be a number",
                 id="type-experiment"),
    pytest.param(MINIMAL.replace('setting = "paper"', 'setting = "lab"'),
                 r"setting: must be one of \['paper', 'hardware', 'physics', 'identified', 'custom'\]", id="choice"),
    pytest.param(MINIMAL.replace('[plant]\ntype = "preset"\npreset = "ipa-paper"\n', ""),
                 r"exp\.toml: missing table \[plant\]", id="missing-plant"),
    pytest.param(MINIMAL.replace("dt = 1e-3\n", ""), r"missing key 'dt'", id="missing-dt"),
    pytest.param(MINIMAL.split("[[controllers]]")[0], r"missing \[\[controllers\]\]", id="missing-controllers"),
    pytest.param(MINIMAL + '\n[[controllers]]\nlabel = "PI"\ntype = "pi"\n', r"duplicate label 'PI'",
                 id="duplicate-label"),
    pytest.param(_GRID_ON_PI, r"\[grid\] controller: must be the label of a nonlinear_aia", id="grid-controller"),
    pytest.param(_AIA_GAIN_OVER_BOUND, r"need kp_min <= kp <= kp_max", id="gain-bounds"),
    pytest.param(_SINE, r"step reference", id="step-reference"),
    pytest.param(MINIMAL + "paper = { oss = 1.0 }\n", r"paper.*unknown key 'oss'", id="paper-key"),
]


@pytest.mark.parametrize("text, match", BAD_FILES)
def test_bad_file_is_refused_naming_the_problem(tmp_path, text, match):
    with pytest.raises(ConfigError, match=match):
        load_experiment(_write(tmp_path, text))


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError, match=r"experiment file not found"):
        load_experiment(tmp_path / "nope.toml")


def test_bad_physics_plant_names_the_key(tmp_path):
    text = MINIMAL.replace('setting = "paper"', 'setting = "physics"').replace(
        'type = "preset"\npreset = "ipa-paper"', 'type = "pneumatic"\npreset = "no-such-preset"')
    p = _write(tmp_path, text)
    with pytest.raises(ConfigError, match=r"\[plant\].*preset must be one of"):
        load_experiment(p)


def test_run_experiment_rows_and_variants():
    exp = load_experiment(PAPER_DIR / "table1-hardware.toml").with_quick()
    res = run_experiment(exp)
    assert [r.label for r in res.rows] == exp.labels
    groups = {v.group for v in res.variants}
    assert groups == {"horizon_ess", "settle_band", "dt", "reading", "clip"}
    for v in res.variants:
        assert [r.label for r in v.rows] == exp.labels
    assert res.grid is not None and res.grid.itae.shape == (len(exp.grid.k_n), len(exp.grid.e_max))
    # k_n = 0 row of the grid is the eta = 1 baseline exactly
    i0 = list(exp.grid.k_n).index(0.0)
    assert all(res.grid.itae[i0, j] == res.grid.baseline["itae"] for j in range(len(exp.grid.e_max)))


def test_cli_run_quick_json(capsys):
    from aiactl.cli import main
    rc = main(["run", str(PAPER_DIR / "table1-paper.toml"), "--quick", "--json", "--no-grid", "--no-sensitivity"])
    assert rc == 0
    doc = json.loads(capsys.readouterr().out)
    assert [r["label"] for r in doc["rows"]][:2] == ["PID", "PI"]
    assert {v["verdict"] for v in doc["verdicts"]} <= {"reproduced", "partly", "not reproduced"}


def test_cli_bad_file_exit_2(tmp_path, capsys):
    from aiactl.cli import main
    p = _write(tmp_path, MINIMAL.replace("kp = 27.0", "kp = true"))
    assert main(["run", str(p)]) == 2
    err = capsys.readouterr().err
    assert "kp" in err and "exp.toml:18" in err and "Traceback" not in err
