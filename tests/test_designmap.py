"""aiactl designmap on a tiny grid and budget: the cells, the infeasible one reported, the files the
docs include generated from the cells, and --resume."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from aiactl.cli.main import main
from aiactl.tune import designmap as dm


def test_cells_plants_and_feasibility() -> None:
    cells = dm.grid()
    assert len(cells) == 36
    bad = [c.key for c in cells if not c.feasible]
    assert bad == ["pwm2-delay2-fs1.1", "pwm2-delay2-fs1.3", "pwm2-delay2-fs1.6"]   # 2 + 1.5 ms >= 2 ms
    p = dm.cell_plant(dm.Cell(5.0, 1.0, 1.3)).params
    assert (p.t_pwm, p.t_open, p.t_close, p.rk_tol) == pytest.approx((5e-3, 1e-3, 0.75e-3, dm.RK_TOL))
    assert p.f_static == pytest.approx(1.3 * p.f_coulomb)
    assert dm.cheapest([{"status": "ok", "t_pwm_ms": 2.0, "delay_ms": 0.5, "fs_fc": 1.1, "steady": [0, 0.01, 0]},
                        {"status": "ok", "t_pwm_ms": 5.0, "delay_ms": 0.5, "fs_fc": 1.1, "steady": [0, 0.01, 0]},
                        {"status": "ok", "t_pwm_ms": 10.0, "delay_ms": 0.5, "fs_fc": 1.1, "steady": [0, 0.03, 0]}]
                       )["t_pwm_ms"] == 5.0


def test_designmap_verb_tiny(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "map"
    argv = ["designmap", "--out", str(out), "--pwm", "2", "--extra", "10/2/1.6", "--delay", "2", "--friction", "1.6",
            "--particles", "2",
            "--iterations", "1", "--tune-n", "2", "--heldout-n", "3", "--workers", "1"]
    assert main(argv) == 0
    text = capsys.readouterr().out
    doc = json.loads((out / "map.json").read_text())
    rows = doc["rows"]
    assert [r["status"] for r in rows] == ["valve cannot open and close within one PWM period", "ok"]
    ok = rows[1]
    assert ok["n_heldout"] == 3 and len(ok["steady"]) == 3 and ok["steady"][0] <= ok["steady"][1] <= ok["steady"][2]
    assert ok["controller"]["type"] == "pid" and doc["settings"]["family"] == "stroke_pid"
    md = (out / "map.md").read_text()
    # the table is the cells' figures, not typed in
    assert f"| 10 | 2 | 1.6 | {ok['steady'][0]:.3f} / {ok['steady'][1]:.3f} / {ok['steady'][2]:.3f} |" in md
    assert "| 2 | 2 | 1.6 | valve cannot open and close within one PWM period" in md
    assert md.strip() in text and (out / "map.png").stat().st_size > 1000
    # resume: the finished cells are read back, not re-tuned
    cell = out / "cells" / "pwm10-delay2-fs1.6.json"
    before = cell.stat().st_mtime_ns
    assert main(argv + ["--resume"]) == 0
    assert cell.stat().st_mtime_ns == before
    assert json.loads((out / "map.json").read_text())["rows"] == rows
    # other settings: that cell is run again
    assert main([*argv[:-2], "--workers", "2", "--heldout-n", "4", "--resume"]) == 0
    assert json.loads(cell.read_text())["row"]["n_heldout"] == 4


def test_designmap_bad_flags(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    assert main(["designmap", "--out", str(tmp_path), "--pwm", "2,x"]) == 2
    assert "--pwm" in capsys.readouterr().err
    assert main(["designmap", "--out", str(tmp_path), "--family", "nope"]) == 2
    assert "--family" in capsys.readouterr().err
    assert main(["designmap", "--out", str(tmp_path), "--extra", "1/0.25"]) == 2
    assert "--extra" in capsys.readouterr().err
