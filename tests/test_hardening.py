"""Regression tests of issue 11 (hardening), Python API and command line: one test (or more) per defect.

Each test is named after the defect of the issue it covers (``test_defect<N>_...``); the C-core
halves of defects 1, 2, 5 and 6 are checked by core/tests/.
"""

from __future__ import annotations

import dataclasses

import errno
import glob
import importlib
import json
import math
import os
import shutil
import signal
import stat
import subprocess
import sys
import time
import warnings
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

import aiactl
from aiactl import PI, TransferFunction, ipa_paper, simulate, simulate_batch
from aiactl._atomic import MARKER, OutputFolder
from aiactl._files import CSV_LIMIT, TOML_LIMIT
from aiactl.cli import main
from aiactl.errors import ConfigError
from aiactl.references import ArrayReference

sim_mod = importlib.import_module("aiactl.simulate")

LONG_RUN = ["simulate", "--t-end", "100", "--dt", "1e-4", "--substeps", "1000"]  # 1e9 plant sub-steps: minutes


def _run(args, capsys):
    code = main([str(a) for a in args])
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def _default_sigint() -> None:
    # as in a terminal: a test run started in the background (nohup, `make test &`) ignores SIGINT,
    # and children inherit that; aiactl rightly keeps an ignored SIGINT ignored
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _aiactl(*args: str, cwd: Path) -> subprocess.Popen:
    env = dict(os.environ, AIACTL_NO_PROGRESS="1")
    return subprocess.Popen([sys.executable, "-m", "aiactl", *args], cwd=cwd, env=env, preexec_fn=_default_sigint,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for(pattern: str, proc: subprocess.Popen, timeout: float = 120.0) -> None:
    """Wait until a file matching pattern exists (the run has started writing); fail if the run ends."""
    t0 = time.monotonic()
    while not glob.glob(pattern):
        if proc.poll() is not None:
            pytest.fail(f"the run ended (exit {proc.returncode}) before {pattern} appeared: {proc.stderr.read()}")
        if time.monotonic() - t0 > timeout:
            proc.kill()
            pytest.fail(f"{pattern} did not appear")
        time.sleep(0.05)


def _leftovers(folder: Path, name: str) -> list[str]:
    return sorted(p.name for p in folder.glob(f".{name}.*"))


def _umask() -> int:
    m = os.umask(0o022)
    os.umask(m)
    return m


# ---------------------------------------------------------------- defect 1: unbounded reads, Ctrl-C

@pytest.mark.parametrize("flag", ["--plant", "--config", "--reference-file"])
def test_defect1_dev_zero_is_refused_at_once(flag, capsys):
    code, _, err = _run(["simulate", flag, "/dev/zero"], capsys)
    assert code == 2
    assert "/dev/zero" in err and "regular file" in err and "Traceback" not in err


def test_defect1_fifo_folder_and_oversized_files_are_refused(tmp_path, capsys):
    fifo = tmp_path / "f.toml"
    os.mkfifo(fifo)  # opening it for reading would wait for a writer
    code, _, err = _run(["simulate", "--config", fifo], capsys)
    assert code == 2 and "FIFO" in err
    code, _, err = _run(["simulate", "--plant", tmp_path], capsys)
    assert code == 2 and "folder" in err
    big = tmp_path / "big.toml"
    with open(big, "wb") as fh:
        fh.truncate(TOML_LIMIT + 1)  # sparse: nothing is written to disk
    code, _, err = _run(["simulate", "--config", big], capsys)
    assert code == 2 and "MiB" in err
    csv = tmp_path / "big.csv"
    with open(csv, "wb") as fh:
        fh.truncate(CSV_LIMIT + 1)
    code, _, err = _run(["simulate", "--reference-file", csv], capsys)
    assert code == 2 and "MiB" in err
    code, _, err = _run(["identify", csv, "--orders", ""], capsys)
    assert code == 2 and "MiB" in err
    code, _, err = _run(["run", big], capsys)
    assert code == 2 and "MiB" in err


def test_defect1_sigint_stops_a_long_run_and_leaves_nothing(tmp_path):
    """A real process receiving SIGINT in the middle of a long C call: exit 130, no staging, old folder kept."""
    out = tmp_path / "o"
    out.mkdir()
    (out / MARKER).write_text("")
    (out / "metrics.json").write_text("old")
    proc = _aiactl(*LONG_RUN, "--out", "o", cwd=tmp_path)
    _wait_for(str(tmp_path / ".o.staging-*"), proc)
    time.sleep(1.0)  # well inside the C call (the run takes minutes)
    proc.send_signal(signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        proc.kill()
        pytest.fail("SIGINT did not stop the run")
    assert proc.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    assert (out / "metrics.json").read_text() == "old"
    assert _leftovers(tmp_path, "o") == []


def test_defect1_sigterm_cleans_up_too(tmp_path):
    proc = _aiactl(*LONG_RUN, "--out", "o", cwd=tmp_path)
    _wait_for(str(tmp_path / ".o.staging-*"), proc)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    assert not (tmp_path / "o").exists() and _leftovers(tmp_path, "o") == []


# ---------------------------------------------------------------- defect 3: batch neighbours

def test_defect3_batch_divergence_does_not_depend_on_neighbours():
    """1/(s-1), PI(kp=0.5, ki=0), r = 1 beside r = 500: y = e^(t/2) - 1 leaves |e| <= 1000 at t = 2 ln 1002."""
    G = TransferFunction([1.0], [1.0, -1.0])
    c = PI(kp=0.5, ki=0.0)
    single = simulate(G, c, 1.0, 20.0, 1e-3)
    batch = simulate_batch(G, c, [1.0, 500.0], 20.0, 1e-3, traces=True, hunting=True)
    k = int(single.summary["diverged_at"])
    assert k >= 0 and abs(k * 1e-3 - 2 * math.log(1002.0)) < 0.01
    assert int(batch.summary["diverged_at"][0]) == k
    run0 = batch.response(0)
    for f in ("y", "u", "kp", "ki", "flags"):
        np.testing.assert_array_equal(getattr(run0, f), getattr(single, f))
    for key, v in single.summary.items():
        np.testing.assert_equal(batch.summary[key][0], v, err_msg=key)
    alone = simulate(G, c, 500.0, 20.0, 1e-3)
    assert int(batch.summary["diverged_at"][1]) == int(alone.summary["diverged_at"])


# ---------------------------------------------------------------- defect 4: output folders

def _kp_of(folder: Path) -> float:
    return json.loads((folder / "metrics.json").read_text())["controller"]["kp"]


def test_defect4_simulate_out_atomic_after_kill9(tmp_path, capsys):
    out = tmp_path / "o"
    assert _run(["simulate", "--kp", "27", "--t-end", "0.5", "--out", out], capsys)[0] == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    proc = _aiactl(*LONG_RUN, "--kp", "5", "--out", "o", cwd=tmp_path)
    try:
        _wait_for(str(tmp_path / ".o.staging-*"), proc)
        # defect 4 also: a second writer to the folder is refused while the first runs (the lock)
        code, _, err = _run(["simulate", "--t-end", "0.5", "--out", out], capsys)
        assert code == 2 and "another aiactl" in err and f"process {proc.pid}" in err
        from aiactl.paper.reproduce import reproduce
        with pytest.raises(ConfigError, match="another aiactl"):
            reproduce(settings=["paper"], out=out, quick=True, table3=False)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.communicate(timeout=60)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before  # all of kp = 27, nothing of kp = 5
    assert any(n.startswith(".o.staging-") for n in _leftovers(tmp_path, "o"))
    # the next run on the folder removes what the killed one left
    assert _run(["simulate", "--kp", "6", "--t-end", "0.5", "--out", out], capsys)[0] == 0
    assert _kp_of(out) == 6.0 and _leftovers(tmp_path, "o") == []


def test_defect4_full_disk_leaves_the_folder_as_it_was(tmp_path, capsys, monkeypatch):
    out = tmp_path / "o"
    assert _run(["simulate", "--kp", "27", "--t-end", "0.5", "--out", out], capsys)[0] == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    def full(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(sim_mod.Response, "plot", full)  # after response.csv and metrics.json are written
    code, _, err = _run(["simulate", "--kp", "5", "--t-end", "0.5", "--out", out], capsys)
    assert code == 2 and "No space left" in err and "nothing was written" in err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert _leftovers(tmp_path, "o") == []
    code, _, _ = _run(["simulate", "--kp", "5", "--t-end", "0.5", "--out", tmp_path / "new"], capsys)
    assert code == 2 and not (tmp_path / "new").exists() and _leftovers(tmp_path, "new") == []


def test_defect4_a_kill_between_the_two_renames_is_repaired(tmp_path, capsys):
    """Where the file system cannot exchange two folders atomically, a swap is two renames; a kill between
    them leaves DIR missing beside .DIR.old-*: the next run puts the old folder back first."""
    old = tmp_path / ".o.old-abc"
    old.mkdir()
    (old / MARKER).write_text("")
    (old / "metrics.json").write_text("previous")
    (tmp_path / ".o.staging-def").mkdir()
    with OutputFolder(tmp_path / "o"):
        assert (tmp_path / "o" / "metrics.json").read_text() == "previous"
    assert _leftovers(tmp_path, "o") == []
    old.mkdir()
    (old / MARKER).write_text("")
    shutil.rmtree(tmp_path / "o")
    with pytest.raises(RuntimeError):  # a failing run still restores the previous result
        with OutputFolder(tmp_path / "o"):
            raise RuntimeError("failed")
    assert (tmp_path / "o" / MARKER).exists() and _leftovers(tmp_path, "o") == []


def test_defect4_two_writers_on_one_folder_cannot_both_succeed(tmp_path, capsys):
    """(Two processes: see test_defect4_simulate_out_atomic_after_kill9.)  In one process too -- flock is
    per open file -- and for every verb: the lock is held from the start of the run."""
    out = tmp_path / "o"
    with OutputFolder(out):
        for args in (["simulate", "--t-end", "0.2"], ["tune", "--iterations", "1", "--particles", "2", "--t-end", "0.2"],
                     ["identify", "--plant", "ipa-paper", "--samples", "50", "--orders", ""]):
            code, _, err = _run([*args, "--out", out], capsys)
            assert code == 2 and "another aiactl" in err, args
    assert (out / MARKER).exists() and _leftovers(tmp_path, "o") == []


def test_defect4_symlinked_out_is_followed(tmp_path, capsys):
    real = tmp_path / "real"
    link = tmp_path / "link"
    link.symlink_to(real.name)
    assert _run(["simulate", "--kp", "27", "--t-end", "0.5", "--out", link], capsys)[0] == 0
    assert link.is_symlink() and _kp_of(real) == 27.0
    assert _run(["simulate", "--kp", "5", "--t-end", "0.5", "--out", link], capsys)[0] == 0
    assert link.is_symlink() and _kp_of(real) == 5.0 and _kp_of(link) == 5.0


def test_defect4_folders_aiactl_did_not_write_are_not_replaced(tmp_path, capsys):
    keep = tmp_path / "mine"
    keep.mkdir()
    (keep / "thesis.tex").write_text("x")
    code, _, err = _run(["simulate", "--t-end", "0.5", "--out", keep], capsys)
    assert code == 2 and "not written by aiactl" in err and (keep / "thesis.tex").exists()
    f = tmp_path / "file"
    f.write_text("x")
    assert _run(["simulate", "--t-end", "0.5", "--out", f], capsys)[0] == 2
    for bad in ("", "/", "."):
        code, _, err = _run(["simulate", "--t-end", "0.5", "--out", bad], capsys)
        assert code == 2 and "Traceback" not in err


def test_defect4_every_verb_writes_a_whole_folder_with_consistent_modes(tmp_path, capsys):
    """(run and reproduce: tests/test_reproduce.py checks their folder and run.json on its quick run.)"""
    data = tmp_path / "d.csv"
    data.write_text("t,u,y\n" + "".join(f"{k * 0.01!r},1,{1 - math.exp(-k * 0.01)!r}\n" for k in range(300)))
    runs = {
        "simulate": ["simulate", "--t-end", "0.5"],
        "tune": ["tune", "--iterations", "1", "--particles", "2", "--t-end", "0.2"],
        "identify": ["identify", data, "--poles", "1", "--zeros", "0", "--orders", ""],
    }
    want = 0o666 & ~_umask()
    for verb, args in runs.items():
        out = tmp_path / verb
        code, _, err = _run([*args, "--out", out], capsys)
        assert code in (0, 1), (verb, err)
        assert (out / MARKER).is_file(), verb
        files = [p for p in out.rglob("*") if p.is_file()]
        assert {stat.S_IMODE(p.stat().st_mode) for p in files} == {want}, verb
        run_json = json.loads((out / "run.json").read_text())
        v = run_json["versions"]
        for lib in ("numpy", "scipy", "matplotlib", "cffi", "pyarrow"):
            assert v[lib] and v[lib][0].isdigit(), (verb, lib)
        assert v["c_compiler"], verb
        assert _leftovers(tmp_path, verb) == []


def test_issue11_info_records_the_versions(capsys):
    code, out, _ = _run(["info", "--json"], capsys)
    info = json.loads(out)
    assert code == 0
    import numpy
    import scipy
    assert info["libraries"]["numpy"] == numpy.__version__ and info["libraries"]["scipy"] == scipy.__version__
    assert set(info["libraries"]) == {"numpy", "scipy", "matplotlib", "cffi", "pyarrow"}
    assert info["c_compiler"] in info["double"]["build"]
    code, out, _ = _run(["info"], capsys)
    assert f"scipy {scipy.__version__}" in out and "C compiler" in out


# ---------------------------------------------------------------- defects 5 and 7: export

def _cfg(tmp_path: Path, controller: str = "kp = 27.0\nki = 3.5\n", comment: str = "") -> Path:
    p = tmp_path / "c.toml"
    p.write_text(f"{comment}[simulation]\ndt = 0.01\n[controller]\ntype = \"pi\"\n{controller}")
    return p


def _q32_exact(x: float) -> int:
    """Round half away from zero of x * 2^32, in exact rational arithmetic."""
    v = Fraction(x) * 2**32
    return int(math.floor(v + Fraction(1, 2))) if v >= 0 else -int(math.floor(-v + Fraction(1, 2)))


def test_defect5_export_q32_rounding_equals_exact_rounding(tmp_path, capsys):
    for kp in (1048576.0000000002328306, 3.0000000000000004, 2.0**31 - 2.0**-21, 0.1):
        cfg = _cfg(tmp_path, f"kp = {kp!r}\nki = 1.0\n")
        out = tmp_path / "p.h"
        assert _run(["export", "--allow-unbounded", "--config", cfg, "--fixed", "--out", out], capsys)[0] == 0
        line = next(ln for ln in out.read_text().split("aia_params_fx")[1].splitlines() if ".kp = " in ln)
        assert f"INT64_C({_q32_exact(kp)})" in line, (kp, line)


def test_defect5_export_dt_just_below_one_second_is_refused(tmp_path, capsys):
    cfg = _cfg(tmp_path)
    code, _, err = _run(["export", "--allow-unbounded", "--config", cfg, "--fixed", "--dt", "0.9999999999", "--out", tmp_path / "p.h"],
                        capsys)
    assert code == 2 and "dt" in err and not (tmp_path / "p.h").exists()


@pytest.mark.parametrize("name", ["aia_ctrl_init", "aia_real", "AIA_OK", "NAN", "INFINITY", "uint32_t", "main",
                                  "int", "_Bool", "sqrt", "_reserved", "__x", "size_t", "aia_ctrl", "aia"])
def test_defect7_export_refuses_unusable_names(name, tmp_path, capsys):
    code, _, err = _run(["export", "--allow-unbounded", "--config", _cfg(tmp_path), "--name", name, "--out", tmp_path / "p.h"], capsys)
    assert code == 2 and "not a usable C identifier" in err and not (tmp_path / "p.h").exists()


@pytest.mark.parametrize("out", ["/", ".", "", "sub/"])
def test_defect7_export_refuses_folders_as_out(out, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "sub").mkdir()
    code, _, err = _run(["export", "--allow-unbounded", "--config", _cfg(tmp_path), "--out", out], capsys)
    assert code == 2 and "Traceback" not in err and "IndexError" not in err


def test_defect7_export_missing_folder_symlink_rate_and_comments(tmp_path, capsys):
    cfg = _cfg(tmp_path, comment="# tuned ??/ and ??= and \u00e9 */ /*\n")
    code, _, err = _run(["export", "--allow-unbounded", "--config", cfg, "--out", tmp_path / "no" / "p.h"], capsys)
    assert code == 2 and "does not exist" in err and not (tmp_path / "no").exists()
    code, _, err = _run(["export", "--allow-unbounded", "--config", cfg, "--dt", "1e30", "--out", tmp_path / "p.h"], capsys)
    assert code == 2 and "RATE_HZ" in err
    fw = tmp_path / "fw"
    fw.mkdir()
    (fw / "params.h").write_text("stale")
    link = tmp_path / "link.h"
    link.symlink_to("fw/params.h")
    code, out, err = _run(["export", "--allow-unbounded", "--config", cfg, "--fixed", "--out", link], capsys)
    assert code == 0, err
    assert link.is_symlink() and "through the link" in out
    text = (fw / "params.h").read_text()
    assert "static const aia_ctrl_config aia_params" in text
    comment = text[:text.index("*/")]
    assert "??" not in text and "/*" not in comment[2:] and text.isascii()
    cc = shutil.which("gcc") or shutil.which("cc")
    assert cc, "a C compiler is needed to compile the header"
    inc = Path(aiactl.__file__).parent / "include"
    if not inc.is_dir():
        inc = Path(__file__).resolve().parents[1] / "core" / "include"
    src = tmp_path / "use.c"
    src.write_text('#include "aiactl/aia_fixed.h"\n#include "link.h"\nint use(void) { return AIA_PARAMS_RATE_HZ > 0; }\n')
    subprocess.run([cc, "-std=c99", "-trigraphs", "-Wall", "-Wextra", "-Werror", "-pedantic", "-fsyntax-only",
                    f"-I{inc}", f"-I{tmp_path}", str(src)], check=True)


# ---------------------------------------------------------------- defect 8: bad input is exit 2

def _bad_inputs(tmp: Path) -> dict[str, list]:
    (tmp / "deep.toml").write_text("[controller]\ntype = 'pi'\nkp = " + "[" * 1000 + "]" * 1000 + "\n")
    (tmp / "bigint.toml").write_text("[controller]\ntype = 'pi'\nkp = 1" + "0" * 400 + "\n")
    (tmp / "field.csv").write_text("t,r\n0," + "1" * 200_000 + "\n")
    (tmp / "unstable.toml").write_text("[plant]\ntype = 'tf'\nnum = [1.0]\nden = [1.0, -1e6]\n")
    (tmp / "scaled.toml").write_text("[plant]\ntype = 'tf'\nnum = [1.0]\nden = [1.0, 1e200, 1e-200]\n")
    (tmp / "tiny.toml").write_text("[plant]\ntype = 'tf'\nnum = [1.0]\nden = [1e-300, 1e300, 1.0]\n")
    (tmp / "mismatch.toml").write_text("[controller]\ntype = 'pi'\n[reference]\ntype = 'array'\nt = [0, 1]\nr = [1]\n")
    (tmp / "nan.toml").write_text("[controller]\ntype = 'pi'\n[reference]\ntype = 'array'\nt = [0, 1]\nr = [1, nan]\n")
    (tmp / "outside.toml").write_text("[controller]\ntype = 'pi'\n[reference]\ntype = 'file'\npath = '/etc/passwd'\n")
    (tmp / "updir.toml").write_text("[controller]\ntype = 'pi'\n[reference]\ntype = 'file'\npath = '../x.csv'\n")
    return {
        "deep TOML": (["simulate", "--config", tmp / "deep.toml"], "nested"),
        "integer beyond float": (["simulate", "--config", tmp / "bigint.toml"], "64-bit"),
        "--set integer beyond float": (["simulate", "--set", "kp=1" + "0" * 400], "64-bit"),
        "--substeps 2^31": (["simulate", "--substeps", "2147483648"], "substeps"),
        "[simulation] substeps 2^31": (["simulate", "--config", _sim(tmp, "substeps = 2147483648")], "substeps"),
        "huge CSV field": (["simulate", "--reference-file", tmp / "field.csv"], "field.csv:2"),
        "huge CSV field (identify)": (["identify", tmp / "field.csv", "--orders", "", "--input-col", "t",
                                       "--output-col", "r"], "field.csv:2"),
        "unstable plant": (["simulate", "--plant", tmp / "unstable.toml", "--t-end", "1"], "too unstable"),
        "badly scaled plant": (["simulate", "--plant", tmp / "scaled.toml", "--t-end", "1"], "badly scaled"),
        "leading coefficient 1e-300": (["simulate", "--plant", tmp / "tiny.toml", "--t-end", "1"], "badly scaled"),
        "float --step 1e39": (["simulate", "--precision", "float", "--step", "1e39"], "float build"),
        "length mismatch": (["simulate", "--config", tmp / "mismatch.toml"], "same non-zero length"),
        "NaN in a reference": (["simulate", "--config", tmp / "nan.toml"], "finite"),
        "reference outside the folder": (["simulate", "--config", tmp / "outside.toml"], "outside the folder"),
        "reference in ..": (["simulate", "--config", tmp / "updir.toml"], "outside the folder"),
        "system file as a reference": (["simulate", "--reference-file", "/etc/passwd"], "not a CSV header"),
    }


def _sim(tmp: Path, line: str) -> Path:
    p = tmp / "sim.toml"
    p.write_text(f"[simulation]\n{line}\n[controller]\ntype = 'pi'\n")
    return p


def test_defect8_every_bad_input_exits_2_with_our_message(tmp_path, capsys):
    passwd = Path("/etc/passwd").read_text().splitlines()[0] if Path("/etc/passwd").is_file() else "root:"
    for what, (args, words) in _bad_inputs(tmp_path).items():
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            code, _, err = _run(args, capsys)
        assert code == 2, (what, err)
        assert words in err, (what, err)
        assert "Traceback" not in err and "Warning" not in err, (what, err)
        assert [str(w.message) for w in caught] == [], what
        assert passwd[:12] not in err, what  # never the content of another file


def test_defect8_toml_with_a_byte_order_mark_is_read(tmp_path, capsys):
    f = tmp_path / "bom.toml"
    f.write_bytes(b"\xef\xbb\xbf[controller]\ntype = 'pi'\nkp = 2.0\n")
    code, out, err = _run(["simulate", "--config", f, "--t-end", "0.5", "--json"], capsys)
    assert code == 0, err
    assert json.loads(out)["controller"]["kp"] == 2.0


def test_defect8_csv_messages_name_line_and_column_not_the_text(tmp_path, capsys):
    f = tmp_path / "r.csv"
    f.write_text("t,r\n0,0\n1,secret-token\n")
    code, _, err = _run(["simulate", "--reference-file", f], capsys)
    assert code == 2 and f"{f}:3" in err and "'r'" in err and "secret" not in err


# ---------------------------------------------------------------- defect 9: silent garbage

def test_defect9_a_run_whose_every_sample_faulted_is_a_failure(capsys):
    code, out, err = _run(["simulate", "--kp", "1e300", "--ki", "1e300", "--step", "1e300", "--t-end", "1"], capsys)
    assert code == 1
    assert "faults: 1001 of 1001 samples faulted" in out
    assert "every one of the 1001 samples faulted" in err


def test_defect9_float_reference_beyond_float_range_is_refused():
    with pytest.raises(ConfigError, match="float build"):
        simulate(ipa_paper(), PI(), 1e39, 1.0, 1e-3, precision="float")
    with pytest.raises(ConfigError, match="float build"):
        simulate_batch(ipa_paper(), PI(), [1.0, ArrayReference([0.0, 0.5], [0.0, 4e38])], 1.0, 1e-3,
                       precision="float")
    assert simulate(ipa_paper(), PI(), 3e38, 1.0, 1e-3, precision="float").t.size == 1001  # finite in float


# ---------------------------------------------------------------- defect 10: API gaps

@pytest.mark.parametrize("bad", [None, 3, "pi", {"type": "pi"}, 2.5])
def test_defect10_simulate_with_a_non_controller_is_a_type_error(bad):
    with pytest.raises(TypeError, match="controller configuration"):
        simulate(ipa_paper(), bad)
    with pytest.raises(TypeError, match="controller"):
        simulate_batch(ipa_paper(), [PI(), bad])
    with pytest.raises(TypeError, match="controller"):
        simulate_batch(ipa_paper(), bad)


def test_defect10_batch_beyond_the_memory_budget_is_refused_before_allocating(monkeypatch):
    from aiactl._core import load
    core = load("double")
    n_runs, n_steps = 10**6, 10_001
    need = sim_mod.memory_estimate(core, n_runs, n_steps, traces=True, shared_reference=True)
    assert need >= n_runs * n_steps * (8 * 8 + 4)  # the traces alone
    assert need > sim_mod.memory_budget()
    allocated = []

    class Recording:  # the core's ffi, its allocations recorded (cffi's own FFI type cannot be patched)
        def __getattr__(self, name):
            return getattr(core.ffi, name)

        def new(self, *a):
            allocated.append(a)
            return core.ffi.new(*a)

    watched = dataclasses.replace(core, ffi=Recording())
    monkeypatch.setattr(sim_mod, "load", lambda precision="double": watched)
    with pytest.raises(ConfigError, match="memory budget"):
        simulate_batch(ipa_paper(), [PI()] * n_runs, 100.0, 10.0, 1e-3, traces=True)
    assert not any("[]" in str(a[0]) for a in allocated)  # no per-run array was allocated
    monkeypatch.setenv("AIACTL_MEMORY_BUDGET", "1M")
    assert sim_mod.memory_budget() == 2**20
    with pytest.raises(ConfigError, match="AIACTL_MEMORY_BUDGET"):
        simulate(ipa_paper(), PI(), 100.0, 10.0, 1e-4)
    monkeypatch.setenv("AIACTL_MEMORY_BUDGET", "lots")
    with pytest.raises(ConfigError, match="AIACTL_MEMORY_BUDGET"):
        sim_mod.memory_budget()


def test_defect10_transfer_function_order_is_checked_before_any_conversion(monkeypatch):
    import aiactl.plants

    def forbidden(*a, **k):
        raise AssertionError("tf2ss was called before the order check")

    monkeypatch.setattr(aiactl.plants, "_tf2ss", forbidden)
    G = TransferFunction([1.0], [1.0] + [0.0] * 2999 + [1.0])
    with pytest.raises(ConfigError, match="order 3000 exceeds"):
        simulate(G, PI(), 1.0, 1.0, 1e-3)
