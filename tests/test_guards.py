"""Guards against unbounded adaptation: run warnings and the export refusal."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from aiactl import AIA, PI, NonlinearAIA
from aiactl.cli import main
from aiactl.guards import bounds_comment, run_warnings, unbounded_reasons
from aiactl.pneumatic import pneumatic_plant

ROOT = Path(__file__).resolve().parents[1]
RECOMMENDED = ROOT / "experiments" / "recommended" / "controller.toml"


def test_simulate_warns_on_the_gain_blow_up(capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["simulate", "--plant", "pneumatic", "--type", "nonlinear_aia", "--t-end", "3"])
    err = capsys.readouterr().err
    assert rc == 0
    assert "warning: adaptive gain Kp grew from 27" in err
    assert "more than 2x the actuator's range" in err


def test_simulate_is_silent_on_the_recommended_controller(capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["simulate", "--config", str(RECOMMENDED), "--t-end", "3"])
    out, err = capsys.readouterr()
    assert rc == 0 and "final gains" in out
    assert "warning" not in err


def test_run_warnings_factor_is_configurable() -> None:
    ctrl = AIA(kp=27.0, ki=3.5, eta=0.01)
    summ = {"final_kp": 27.0 * 50, "final_ki": 3.5, "max_abs_u": 80.0}
    plant = pneumatic_plant()
    assert run_warnings(ctrl, summ, plant=plant) == []
    assert len(run_warnings(ctrl, summ, plant=plant, gain_factor=10.0)) == 1
    assert run_warnings(PI(kp=27.0, ki=3.5), {**summ, "final_kp": 1e300}, plant=plant) == []
    assert len(run_warnings(ctrl, {**summ, "final_kp": math.inf}, plant=plant)) == 1
    assert len(run_warnings(ctrl, {**summ, "max_abs_u": 250.0}, plant=plant)) == 1
    assert run_warnings(ctrl, {**summ, "max_abs_u": 250.0}) == []  # no known input range


def test_unbounded_reasons() -> None:
    assert len(unbounded_reasons(NonlinearAIA())) == 3  # no output limits, kp and ki unbounded
    bounded = NonlinearAIA(u_min=-100.0, u_max=100.0, kp_min=0.0, kp_max=200.0, ki_min=0.0, ki_max=50.0)
    assert unbounded_reasons(bounded) == []
    assert "kp in [0, 200]" in bounds_comment(bounded)
    assert unbounded_reasons(PI(u_min=-100.0, u_max=100.0)) == []


def _write(tmp_path: Path, table: str) -> Path:
    p = tmp_path / "c.toml"
    p.write_text("[simulation]\ndt = 0.001\n[controller]\n" + table)
    return p


def test_export_refuses_unbounded_adaptive(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cfg = _write(tmp_path, 'type = "nonlinear_aia"\nkp = 27.0\nki = 3.5\nu_min = -100.0\nu_max = 100.0\n')
    out = tmp_path / "h.h"
    assert main(["export", "--config", str(cfg), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "refusing to export an unbounded controller" in err and "kp is not bounded" in err
    assert "--allow-unbounded" in err and not out.exists()
    assert main(["export", "--config", str(cfg), "--out", str(out), "--allow-unbounded"]) == 0
    assert "UNBOUNDED (exported with --allow-unbounded)" in out.read_text()


def test_export_refuses_a_controller_without_output_limits(tmp_path: Path) -> None:
    cfg = _write(tmp_path, 'type = "pi"\nkp = 27.0\nki = 3.5\n')
    assert main(["export", "--config", str(cfg), "--out", str(tmp_path / "h.h")]) == 2
    assert main(["export", "--config", str(cfg), "--out", str(tmp_path / "h.h"), "--allow-unbounded"]) == 0


def test_export_states_the_bounds(tmp_path: Path) -> None:
    out = tmp_path / "rec.h"
    assert main(["export", "--config", str(RECOMMENDED), "--out", str(out)]) == 0
    text = out.read_text()
    assert " * Bounds: u in [-100, 100]" in text and "UNBOUNDED" not in text


def test_recommended_header_is_current() -> None:
    import hashlib
    import re
    text = RECOMMENDED.read_text()
    header = (RECOMMENDED.parent / "aiactl_params.h").read_text()
    sha = re.search(r'_SHA256 "([0-9a-f]{64})"', header)
    assert sha and sha.group(1) == hashlib.sha256(text.encode("utf-8")).hexdigest(), \
        "regenerate: aiactl export --config experiments/recommended/controller.toml --out experiments/recommended/aiactl_params.h"
