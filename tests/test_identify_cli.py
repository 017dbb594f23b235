"""`aiactl identify` from the command line: CSV errors, plant data, and the model TOML feeding other verbs."""

from __future__ import annotations

import json

import numpy as np
import pytest

from _clean_output import no_library_warnings  # noqa: F401  (autouse: no numpy/scipy warning escapes)
from aiactl import ipa_paper, load_plant
from aiactl.cli import build_parser, main
from aiactl.cli.identify_run import _orders
from aiactl.ident.opendata import plant_data
from aiactl.simulate import open_loop
from aiactl.ident import DEFAULT_ORDERS


def write_csv(path, rows, header="t,u,y"):
    path.write_text(header + "\n" + "\n".join(rows) + "\n")
    return path


GOOD = [f"{k * 0.01:.2f},1,{0.1 * k}" for k in range(50)]


@pytest.mark.parametrize("case,rows,header,pattern", [
    ("missing_column", GOOD, "t,u,pos", "y"),
    ("text_value", GOOD[:10] + ["0.10,1,abc"] + GOOD[11:], "t,u,y", ":12"),
    ("non_uniform", GOOD[:20] + ["0.205,1,2.0"] + GOOD[21:], "t,u,y", ":22"),
    ("nan", GOOD[:5] + ["0.05,nan,0.5"] + GOOD[6:], "t,u,y", ":7"),
])
def test_bad_csv_exit_2_with_clear_message(case, rows, header, pattern, tmp_path, capsys):
    f = write_csv(tmp_path / f"{case}.csv", rows, header)
    code = main(["identify", str(f), "--orders", ""])
    err = capsys.readouterr().err
    assert code == 2, err
    assert pattern in err and "Traceback" not in err and "Warning" not in err


def test_open_loop_data_matches_the_simulator():
    G = ipa_paper()
    u = np.ones(300)
    y = open_loop(G, u, 0.01)
    A, B, C, D = G.discretize(0.01)
    x = np.zeros(3)
    ref = []
    for _ in range(300):
        ref.append(C @ x)
        x = A @ x + B
    np.testing.assert_allclose(y, ref, rtol=1e-12, atol=1e-12)


def test_identify_plant_writes_a_model_other_verbs_accept(tmp_path, capsys):
    out = tmp_path / "id"
    code = main(["identify", "--plant", "ipa-paper", "--signal", "prbs", "--samples", "2000",
                 "--orders", "", "--out", str(out), "--json"])
    assert code == 0, capsys.readouterr().err
    payload = json.loads(capsys.readouterr().out)
    assert payload["fit_val"] > 99.0
    assert payload["dc_gain"] == pytest.approx(ipa_paper().dc_gain(), rel=1e-3)
    for f in ("model.toml", "fit.png", "residuals.png", "response.png", "identify.json"):
        assert (out / f).exists()
    plant = load_plant(out / "model.toml")
    assert plant.order == 3
    code = main(["simulate", "--plant", str(out / "model.toml"), "--t-end", "1"])
    assert code == 0


def test_identify_needs_exactly_one_data_source(capsys):
    assert main(["identify"]) == 2
    assert "either a CSV" in capsys.readouterr().err


@pytest.mark.parametrize("model", ["arx", "oe"])
def test_discrete_models_from_the_cli(model, capsys):
    code = main(["identify", "--plant", "ipa-paper", "--signal", "prbs", "--model", model, "--json"])
    assert code == 0
    cap = capsys.readouterr()
    payload = json.loads(cap.out)
    assert payload["fit_val"] > 99.0 and len(payload["a"]) == 4
    assert "Warning" not in cap.err and payload["warnings"] == []


@pytest.mark.parametrize("case,rows,pattern", [
    ("constant_y", [f"{k * 0.01:.2f},1,5" for k in range(100)], "output is constant"),
    ("two_rows", ["0,1,0", "0.01,1,0.1"], "the record has 2 samples, too few"),
    ("huge", [f"{k * 0.01:.2f},1,{1e300 * k}" for k in range(100)], "rescale it"),
])
def test_bad_records_exit_2_with_a_reason(case, rows, pattern, tmp_path, capsys):
    f = write_csv(tmp_path / f"{case}.csv", rows)
    code = main(["identify", str(f), "--orders", ""])
    cap = capsys.readouterr()
    assert code == 2, cap.out + cap.err
    assert pattern in cap.err and "Traceback" not in cap.err and "Warning" not in cap.err


def test_text_output_mentions_no_file_without_out_and_says_why_validation_is_undefined(capsys):
    code = main(["identify", "--plant", "ipa-paper", "--signal", "step", "--noise-std", "0.01", "--orders", "",
                 "--n-est", "2000"])
    cap = capsys.readouterr()
    assert code == 0, cap.err
    assert ".png" not in cap.out and "wrote" not in cap.out
    assert "validation n/a (no validation samples" in cap.out
    assert "starts" in cap.out and "excitation: input persistently exciting of order 1" in cap.out
    assert "Warning" not in cap.err


def test_order_table_includes_the_requested_order(capsys):
    assert (3, 1) in _orders(None, (3, 1)) and set(DEFAULT_ORDERS) <= set(_orders(None, (3, 1)))
    assert _orders("", (3, 1)) == [] and _orders("2:1, 3:1", (3, 2)) == [(2, 1), (3, 1)]
    code = main(["identify", "--plant", "ipa-paper", "--signal", "prbs", "--poles", "3", "--zeros", "1",
                 "--orders", "2:1,3:1", "--json"])
    cap = capsys.readouterr()
    assert code == 0, cap.err
    payload = json.loads(cap.out)
    assert [[r["n_poles"], r["n_zeros"]] for r in payload["orders"]] == [[2, 1], [3, 1]]
    idf = payload["identifiability"]
    assert payload["search"]["n_starts"] >= 8 and idf["pe_order"] == idf["pe_required"] == 5
    band = payload["band"]
    assert len(band["step"]["t"]) == len(band["step"]["std"]) <= 200


def test_order_table_uses_the_requested_delay_treatment(tmp_path, capsys):
    """With --delay estimate the order comparison estimates the delay too, so the row of the requested
    order is the model that was fitted (not a delay-free fit that zeros stand in for)."""
    from aiactl import ident
    dt, d = 0.01, 3
    u = ident.prbs_signal(1200, dt, order=8, clock_period=4, amplitude=10.0)
    y = ident.simulate_tf([12.0], [1.0, 7.0, 12.0], np.concatenate([np.zeros(d), u[:-d]]), dt)
    noisy = y + np.random.default_rng(3).normal(0, 0.002, y.size)
    rows = [f"{k * dt:.2f},{a!r},{b!r}" for k, (a, b) in enumerate(zip(u.tolist(), noisy.tolist()))]
    f = write_csv(tmp_path / "d.csv", rows)
    assert main(["identify", str(f), "--poles", "2", "--zeros", "0", "--delay", "estimate", "--orders", "1:0,2:0",
                 "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert abs(doc["delay"] - d * dt) < 0.5 * dt
    row = next(r for r in doc["orders"] if (r["n_poles"], r["n_zeros"]) == (2, 0))
    assert row["fit_est"] == pytest.approx(doc["fit_est"], abs=0.05)


def test_noise_std_flag_and_plant_data_noise_std(capsys):
    parser, _ = build_parser()
    assert parser.parse_args(["identify", "--noise-std", "0.02"]).noise_std == 0.02
    assert capsys.readouterr().err == ""
    noisy = plant_data(ipa_paper(), "step", 50, 0.01, 1.0, noise_std=0.01, seed=2)
    again = plant_data(ipa_paper(), "step", 50, 0.01, 1.0, noise_std=0.01, seed=2)
    assert np.array_equal(noisy.y, again.y) and np.std(noisy.y - plant_data(ipa_paper(), "step", 50, 0.01, 1.0).y) > 0
