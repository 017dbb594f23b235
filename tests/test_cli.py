"""The command line: outputs, JSON, exit codes and clear errors for bad input."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from aiactl.cli import main


def run(args, capsys):
    code = main(args)
    out = capsys.readouterr()
    return code, out.out, out.err


def test_simulate_writes_outputs_and_json(tmp_path, capsys):
    code, out, err = run(["simulate", "--kp", "27", "--ki", "3.5", "--t-end", "2", "--out", str(tmp_path)], capsys)
    assert code == 0, err
    assert "overshoot" in out
    for f in ("response.csv", "metrics.json", "response.png", "config.toml"):
        assert (tmp_path / f).stat().st_size > 0
    payload = json.loads((tmp_path / "metrics.json").read_text())
    assert payload["metrics"]["overshoot"] == pytest.approx(6.68, abs=0.05)
    # the written config reproduces the run
    code, out2, _ = run(["simulate", "--config", str(tmp_path / "config.toml"), "--json"], capsys)
    assert code == 0
    assert json.loads(out2)["metrics"]["overshoot"] == payload["metrics"]["overshoot"]


def test_info_and_help(capsys):
    code, out, _ = run(["info", "--json"], capsys)
    assert code == 0 and json.loads(out)["float"]["sizeof_real"] == 4
    for verb in ("simulate", "info"):
        with pytest.raises(SystemExit) as exc:
            main([verb, "--help"])
        assert exc.value.code == 0


def test_module_entry_point_runs():
    r = subprocess.run([sys.executable, "-m", "aiactl", "info"], capture_output=True, text=True)
    assert r.returncode == 0 and "aia_real = double" in r.stdout


BAD_TOML = {
    "syntax": ("[controller\ntype = 'pi'\n", r"malformed TOML.*line 1"),
    "unknown_table": ("[controler]\ntype = 'pi'\n", r"unknown table"),
    "unknown_key": ("[controller]\ntype = 'pi'\nkq = 3\n", r"\[controller\].*unknown key.*kq"),
    "bad_type": ("[controller]\ntype = 'lqr'\n", r"type must be one of"),
    "bad_value": ("[controller]\ntype = 'aia'\neta = -1.0\n", r"eta must be >= 0"),
    "string_gain": ("[controller]\ntype = 'pi'\nkp = 'high'\n", r"kp must be a number"),
    "improper_tf": ("[controller]\ntype='pi'\n[plant]\ntype='tf'\nnum=[1,2,3]\nden=[1,1]\n", r"\[plant\].*improper"),
    "leading_zero": ("[controller]\ntype='pi'\n[plant]\ntype='tf'\nnum=[1]\nden=[0,1]\n", r"leading denominator"),
    "bad_reference": ("[controller]\ntype='pi'\n[reference]\ntype='square'\n", r"\[reference\].*type must be"),
    "bad_sensor": ("[controller]\ntype='pi'\n[sensor]\nquantum=-1\n", r"quantum must be"),
    "bad_sim": ("[controller]\ntype='pi'\n[simulation]\nhorizon=3\n", r"\[simulation\] accepts"),
}


@pytest.mark.parametrize("name", sorted(BAD_TOML))
def test_bad_config_files_give_clear_errors_and_exit_2(name, tmp_path, capsys):
    text, pattern = BAD_TOML[name]
    f = tmp_path / f"{name}.toml"
    f.write_text(text)
    code, out, err = run(["simulate", "--config", str(f), "--t-end", "0.5"], capsys)
    assert code == 2, (out, err)
    assert "Traceback" not in err
    assert str(f) in err
    import re
    assert re.search(pattern, err), err


@pytest.mark.parametrize("args,pattern", [
    (["simulate", "--config", "/nonexistent/x.toml"], "file not found"),
    (["simulate", "--plant", "nosuch.toml"], "file not found"),
    (["simulate", "--dt", "0"], "dt must be finite and > 0"),
    (["simulate", "--t-end", "-1"], "t_end must be"),
    (["simulate", "--set", "kp"], "KEY=VALUE"),
    (["simulate", "--type", "aia", "--reading", "output"], "reading must be one of"),
    (["simulate", "--substeps", "0"], "substeps"),
    (["simulate", "--u-min", "5", "--u-max", "1"], "u_min < u_max"),
    (["simulate", "--delay", "100"], "delay"),
])
def test_bad_flags_exit_2(args, pattern, capsys):
    code, out, err = run(args, capsys)
    assert code == 2 and pattern in err and "Traceback" not in err


def test_bad_reference_csv_names_the_line(tmp_path, capsys):
    f = tmp_path / "ref.csv"
    f.write_text("t,r\n0,0\n0.5,abc\n")
    code, _, err = run(["simulate", "--reference-file", str(f)], capsys)
    assert code == 2 and f"{f}:3" in err


def test_argparse_errors_exit_2(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["simulate", "--kp", "abc"])
    assert exc.value.code == 2


def test_run_accepts_a_single_run_file(tmp_path, capsys):
    cfg = tmp_path / "one.toml"
    cfg.write_text("[simulation]\ndt = 0.001\nt_end = 1.0\n[controller]\ntype = 'pi'\nkp = 27.0\nki = 3.5\n")
    code, out, err = run(["run", str(cfg), "--json"], capsys)
    assert code == 0, err
    assert json.loads(out)["controller"]["kp"] == 27.0


def test_written_files_are_not_private(tmp_path, capsys):
    import os
    import stat
    code, _, _ = run(["simulate", "--t-end", "0.5", "--out", str(tmp_path)], capsys)
    mode = stat.S_IMODE(os.stat(tmp_path / "metrics.json").st_mode)
    umask = os.umask(0)
    os.umask(umask)
    assert mode == 0o666 & ~umask


# ---- regressions found in review (formerly tests/test_review_fixes.py)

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


def test_more_bad_input_exits_2(tmp_path, capsys):
    assert main(["tune", "--pso-seed", "-1", "--iterations", "1", "--particles", "2", "--t-end", "0.2"]) == 2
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


def test_noise_std_flag_sets_the_sensor_noise(capsys):
    assert main(["simulate", "--t-end", "0.5", "--noise-std", "0.01", "--seed", "3", "--json"]) == 0
    noisy = json.loads(capsys.readouterr().out)["summary"]["iae"]
    assert main(["simulate", "--t-end", "0.5", "--seed", "3", "--json"]) == 0
    clean = json.loads(capsys.readouterr().out)["summary"]["iae"]
    assert noisy != clean


def test_help_states_every_default():
    import argparse

    from aiactl.cli import build_parser
    parser, _ = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    missing = []
    for verb, p in sub.choices.items():
        fmt = p._get_formatter()
        for action in p._actions:
            if action.nargs == 0 or not action.option_strings:  # switches (off unless given), positionals
                continue
            if "default" not in fmt._expand_help(action):
                missing.append(f"aiactl {verb} {action.option_strings[0]}")
    assert missing == []
