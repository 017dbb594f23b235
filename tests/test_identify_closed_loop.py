"""Closed-loop identification (issue 15 item 3): the plant under a known P or PI controller."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from _clean_output import no_library_warnings  # noqa: F401  (autouse: no numpy/scipy warning escapes)
from aiactl import ident
from aiactl.cli import main

DT, N = 0.01, 2000
NUM, DEN = np.array([2.0]), np.array([1.0, 3.0, 0.0])  # an integrating plant, as the pneumatic cylinder
R = ident.prbs_signal(N, DT, 1.0, order=7, clock_period=30, seed=1)


def loop_data(kp: float, ki: float, noise: float = 0.0, seed: int = 0) -> tuple[ident.IOData, np.ndarray]:
    """A continuous loop (the controller much faster than the plant), logged at DT."""
    num_t, den_t = ident.closed_loop_tf(NUM, DEN, kp, ki)
    y = ident.simulate_model(num_t, den_t, R, DT)
    e = R - y
    u = kp * e + ki * np.cumsum(e) * DT  # the command at the log instants (not used by the indirect fit)
    y = y + np.random.default_rng(seed).normal(0.0, noise, N)
    return ident.IOData(np.arange(N) * DT, u, y), R


def test_closed_loop_tf_is_the_feedback_formula() -> None:
    nt, dt_ = ident.closed_loop_tf([2.0], [1.0, 3.0, 0.0], 1.5, 0.5)
    # T = G C / (1 + G C), G = 2/(s^2 + 3 s), C = (1.5 s + 0.5)/s
    np.testing.assert_allclose(nt, [3.0, 1.0])
    np.testing.assert_allclose(dt_, [1.0, 3.0, 3.0, 1.0])
    w = 0.7j
    g = np.polyval(NUM, w) / np.polyval(DEN, w)
    c = 1.5 + 0.5 / w
    assert np.polyval(nt, w) / np.polyval(dt_, w) == pytest.approx(g * c / (1 + g * c), rel=1e-12)


@pytest.mark.parametrize(("kp", "ki"), [(1.5, 0.0), (1.5, 0.5)])
def test_indirect_fit_recovers_the_integrating_plant_exactly(kp: float, ki: float) -> None:
    d, r = loop_data(kp, ki)
    m = ident.fit_closed_loop(d, r, 2, 0, kp=kp, ki=ki)
    np.testing.assert_allclose(m.den, DEN, atol=1e-6)
    np.testing.assert_allclose(m.num, NUM, rtol=1e-6)
    assert m.fit_est > 99.99 and m.search is not None and m.identifiability is not None
    assert m.identifiability.pe_order >= 3  # computed on the reference, not on u
    assert not m.stable and any("stabilised by the loop" in w for w in m.warnings)


def test_indirect_is_consistent_where_the_noise_is_white() -> None:
    """The fit of r -> y through the loop: its cost is at most the true plant's (it is the
    output-error optimum of a model set that contains the truth)."""
    d, r = loop_data(1.5, 0.0, noise=0.02, seed=3)
    m = ident.fit_closed_loop(d, r, 2, 0, kp=1.5)
    nt, dt_ = ident.closed_loop_tf(NUM, DEN, 1.5)
    c_true = float(np.mean((d.y[: m.n_est] - ident.simulate_model(nt, dt_, r, DT)[: m.n_est]) ** 2))
    assert m.cost <= c_true * (1 + 1e-9)
    assert abs(m.num[-1] / NUM[-1] - 1) < 0.05 and abs(m.den[1] / DEN[1] - 1) < 0.05


def test_direct_method_is_the_open_loop_fit() -> None:
    d, r = loop_data(1.5, 0.0)
    a = ident.fit_closed_loop(d, r, 2, 0, kp=1.5, method="direct")
    b = ident.fit_tf(d, 2, 0)
    np.testing.assert_array_equal(a.den, b.den)


def test_bad_closed_loop_inputs() -> None:
    d, r = loop_data(1.5, 0.0)
    with pytest.raises(ident.DataError, match="reference has"):
        ident.fit_closed_loop(d, r[:-1], 2, 0, kp=1.5)
    with pytest.raises(ident.DataError, match="constant"):
        ident.fit_closed_loop(d, np.zeros(N), 2, 0, kp=1.5)
    with pytest.raises(ValueError, match="strictly proper"):
        ident.fit_closed_loop(d, r, 2, 2, kp=1.5)
    with pytest.raises(ValueError, match="gains"):
        ident.fit_closed_loop(d, r, 2, 0, kp=0.0)


def test_cli_closed_loop(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    d, r = loop_data(1.5, 0.0)
    f = tmp_path / "loop.csv"
    with f.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["t", "r", "u", "y"])
        w.writerows(zip(d.t, r, d.u, d.y, strict=True))
    assert main(["identify", str(f), "--closed-loop", "1.5", "--poles", "2", "--zeros", "0", "--json"]) == 0
    out = capsys.readouterr()
    doc = json.loads(out.out)
    assert doc["closed_loop"] == {"kp": 1.5, "ki": 0.0, "method": "indirect", "reference_col": "r"}
    np.testing.assert_allclose(doc["den"], DEN, atol=1e-6)
    for args, pattern in ((["--reference-col", "ref"], "ref"), (["--closed-loop", "x:y"], "KP or KP:KI"),
                          (["--zeros", "2"], "strictly proper")):
        argv = ["identify", str(f), "--closed-loop", "1.5", "--poles", "2", "--zeros", "0", *args]
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert pattern in err and "Traceback" not in err
    assert main(["identify", "--plant", "ipa-paper", "--closed-loop", "1.5"]) == 2
    assert "needs a CSV" in capsys.readouterr().err
