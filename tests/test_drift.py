"""The drift study module (aiactl.sweep.drift): its table and findings follow from the runs."""

from __future__ import annotations

import math

import pytest

from aiactl.report.doc import FigureBlock, TableBlock, to_markdown
from aiactl.sweep.drift import DRIFT_FILES, drift_blocks, drift_study


@pytest.fixture(scope="module")
def study():
    return drift_study(t_end=3.0)


def test_every_controller_of_both_files_runs_once(study):
    assert study.t_end == 3.0
    assert {r.plant for r in study.runs} == {p for p, _ in DRIFT_FILES}
    labels = study.labels()
    assert len(labels) == 8 and len(study.runs) == 16
    for r in study.runs:
        assert math.isfinite(r.kp_final) and r.kp_max >= r.kp_final - 1e-12 * abs(r.kp_final)
        assert r.kp_max >= max(r.kp) and len(r.t) == len(r.kp) >= 2


def test_bounds_and_growth_agree_with_the_traces(study):
    for r in study.runs:
        if math.isfinite(r.kp_bound):
            assert r.kp_max <= r.kp_bound
        # with the signal reading dKp/dt = eta e^2 >= 0: without leakage Kp never decreases
        if "leakage" not in r.label:
            assert r.kp[-1] >= r.kp[0]
            assert r.growth >= 0


def test_blocks_hold_the_table_figure_and_findings(study):
    blocks, png, text = drift_blocks(study)
    assert png.startswith(b"\x89PNG")
    tables = [b for b in blocks if isinstance(b, TableBlock)]
    assert len(tables) == 1 and len(tables[0].table.rows) == 8
    assert any(isinstance(b, FigureBlock) for b in blocks)
    md = to_markdown(blocks)
    for lab in study.labels():
        assert lab in md and lab in text
    # a finding states the number it rests on
    r = study.run("physics", "AIA PI, gain bounds")
    assert f"max {r.kp_max:.6g}" in md
