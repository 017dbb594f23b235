"""Embedded: cross builds, size report, golden vectors on QEMU, example firmware, benchmark.

Needs arm-none-eabi-gcc (+ newlib) and qemu-system-arm.  When they are
missing and the test runs as root, it installs the Debian packages
gcc-arm-none-eabi, libnewlib-arm-none-eabi and qemu-system-arm with apt-get
(the first time this takes a minute or two; progress is printed).  Without
root it skips, unless CI or AIACTL_REQUIRE_EMBEDDED is set, where it fails.

Everything is built from the sources into a temporary folder by
embedded/build.sh, then embedded/check.sh and embedded/bench.sh run on it.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
import debian  # noqa: E402  (tools/debian.py: the one apt-get installer)

EMB = ROOT / "embedded"
PACKAGES = ("gcc-arm-none-eabi", "libnewlib-arm-none-eabi", "qemu-system-arm")
TOOLS = ("arm-none-eabi-gcc", "arm-none-eabi-size", "arm-none-eabi-nm", "qemu-system-arm")


def _have_newlib() -> bool:
    gcc = shutil.which("arm-none-eabi-gcc")
    if not gcc:
        return False
    res = subprocess.run([gcc, "-mcpu=cortex-m3", "-mthumb", "--specs=nano.specs", "-print-file-name=libc_nano.a"],
                         capture_output=True, text=True)
    return res.returncode == 0 and os.path.isabs(res.stdout.strip()) and Path(res.stdout.strip()).is_file()


def _missing() -> list[str]:
    miss = [t for t in TOOLS if shutil.which(t) is None]
    if not miss and not _have_newlib():
        miss.append("newlib (libc_nano.a)")
    return miss


def _say(request: pytest.FixtureRequest, text: str) -> None:
    capman = request.config.pluginmanager.getplugin("capturemanager")
    if capman is not None:
        with capman.global_and_fixture_disabled():
            sys.stderr.write(text + "\n")
            sys.stderr.flush()
    else:  # pragma: no cover
        sys.stderr.write(text + "\n")


def _apt_install(request: pytest.FixtureRequest) -> None:
    tail = debian.apt_install(PACKAGES, lambda text: _say(request, text), "test_embedded")
    if tail is not None:
        raise RuntimeError("apt-get install failed:\n" + "\n".join(tail))


@pytest.fixture(scope="session")
def toolchain(request: pytest.FixtureRequest) -> None:
    miss = _missing()
    if not miss:
        return
    must = bool(os.environ.get("CI") or os.environ.get("AIACTL_REQUIRE_EMBEDDED"))
    if not debian.can_install():
        msg = (f"embedded tests need {', '.join(miss)}: install the Debian packages {' '.join(PACKAGES)} "
               "(apt-get install -y ...), or run the tests as root so they install them")
        if must:
            pytest.fail(msg)
        pytest.skip(msg)
    _apt_install(request)
    miss = _missing()
    if miss:
        pytest.fail(f"still missing after apt-get install: {miss}")


def _run(script: str, build: Path, *args: str, timeout: float = 180) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHON=sys.executable)
    res = subprocess.run(["bash", str(EMB / script), "--build-dir", str(build), *args], capture_output=True,
                         text=True, timeout=timeout, env=env)
    return res


@pytest.fixture(scope="session")
def build(toolchain: None, tmp_path_factory: pytest.TempPathFactory, request: pytest.FixtureRequest) -> Path:
    b = tmp_path_factory.mktemp("embedded")
    t0 = time.perf_counter()
    res = _run("build.sh", b)
    assert res.returncode == 0, res.stdout + res.stderr
    _say(request, f"[test_embedded] embedded/build.sh: {time.perf_counter() - t0:.1f} s")
    (b / "build.out").write_text(res.stdout)
    return b


@pytest.fixture(scope="session")
def check(build: Path) -> dict:
    res = _run("check.sh", build, "--no-build")
    (build / "check.out").write_text(res.stdout + res.stderr)
    assert res.returncode == 0, res.stdout + res.stderr
    return json.loads((build / "check.json").read_text())


# ------------------------------------------------------------------- build

def test_core_is_cross_compiled_strictly_without_the_simulator(build: Path) -> None:
    log = (build / "commands.log").read_text()
    compiles = [ln for ln in log.splitlines() if ln.startswith("arm-none-eabi-gcc") and " -c " in ln]
    core = [ln for ln in compiles if "/core/src/" in ln]
    assert core
    for name in ("aia_controller.c", "aia_types.c", "aia_fixed.c"):
        for flags in (("-mcpu=cortex-m3", "-mfloat-abi=soft", "-Os"), ("-mcpu=cortex-m3", "-mfloat-abi=soft", "-O2"),
                      ("-mcpu=cortex-m4", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard", "-Os"),
                      ("-mcpu=cortex-m4", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard", "-O2")):
            lines = [ln for ln in core if ln.split(" -c ")[1].split()[0].endswith(name)
                     and all(f" {f} " in ln for f in flags)]
            assert lines, (name, flags)
            for f in ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-ffp-contract=off", "-DAIA_USE_FLOAT=1"):
                assert f" {f} " in lines[0]
    for sim in ("aia_sim.c", "aia_plant.c", "aia_pneumatic.c"):
        assert sim not in log


def test_size_report(build: Path) -> None:
    out = (build / "build.out").read_text()
    assert "Controller flash / RAM" in out
    doc = json.loads((build / "size.json").read_text())
    for cfg in ("m3-Os", "m3-O2", "m4f-Os", "m4f-O2"):
        sizes = doc["sizes"][cfg]
        for probe in ("pi", "pid", "aia_pi", "aia_pid", "nlaia_pi", "nlaia_pid", "all_safeguards",
                      "fixed_pi", "fixed_nlaia_pi"):
            s = sizes[probe]
            assert s["text"] > 0 and s["controller_flash"] > 500, (cfg, probe, s)
            assert 100 < s["controller_ram"] < 1024, (cfg, probe, s)
        if cfg.startswith("m3"):  # soft float costs flash on the M3
            assert sizes["nlaia_pi"]["controller_flash"] > sizes["fixed_nlaia_pi"]["controller_flash"]
        assert doc["stack_bytes"][cfg]["aia_ctrl_step"] < 512
    m3 = doc["breakdown"]["m3-Os"]["all_safeguards"]["groups"]
    m4 = doc["breakdown"]["m4f-Os"]["all_safeguards"]["groups"]
    assert m3["libgcc (soft float, 64-bit)"] > 1000
    assert m4.get("libgcc (soft float, 64-bit)", 0) < m3["libgcc (soft float, 64-bit)"] / 2
    assert doc["sizes"]["m3-Os"]["nlaia_pi"]["controller_flash"] < 16 * 1024  # fits a PSoC 5LP easily


# ------------------------------------------------------------------ golden

def test_golden_vectors_bit_exact_on_target(check: dict) -> None:
    g = check["golden"]
    assert g["ok"], g
    for cfg, d in g["configs"].items():
        assert d["exit"] == 0 and d["ok"], (cfg, d["failures"])
        assert d["max_ulp"] == 0, cfg
        # the Cortex-M0 (256 KiB flash) replays the fixed-point cases only (over their first 100 steps)
        assert len(d["cases"]) >= (19 if cfg == "m0-Os" else 25), cfg
        if cfg == "m0-Os":
            assert all(c.get("fixed", {}).get("bad_steps", 1) == 0 for c in d["cases"].values())
        for name, c in d["cases"].items():
            assert c["init"] == 0 and c["bad_flags"] == 0 and c["bad_status"] == 0, (cfg, name)
            assert all(v == 0 for v in c["ulp"].values()), (cfg, name, c["ulp"])


def test_golden_cover_every_type_and_safeguard(build: Path) -> None:
    meta = json.loads((build / "golden" / "cases.json").read_text())
    names = {c["name"] for c in meta["cases"]}
    for need in ("pi", "pid_meas", "pid_err_n", "aia_signal", "aia_branch", "aia_pid", "nlaia_emax",
                 "nlaia_sqrt_emax", "nlaia_pid", "sat_aw_none", "sat_aw_cond", "sat_aw_backcalc", "slew",
                 "int_limit", "gain_bounds", "leakage", "deadzone", "nonfinite_hold", "nonfinite_safe",
                 "positioning", "positioning_aia", "fx_positioning", "fx_positioning_aia", "fx_positioning_nlaia",
                 "edge_random_all", "edge_emax_emax", "edge_emax_sqrt_emax", "edge_fx_band", "edge_fx_ramp",
                 "edge_subnormal", "edge_overflow"):
        assert need in names
    header = (build / "golden" / "golden_vectors.h").read_text()
    assert "static const float gv0_r[" in header and "static const gv_case gv_cases[]" in header
    assert re.search(r"0x1\.[0-9a-f]+p[+-]\d+f", header)  # hex-float literals


def test_float_vs_double_within_stated_bound(check: dict) -> None:
    from aiactl.embedded.golden import DOUBLE_ABS_BOUND, DOUBLE_REL_BOUND
    assert DOUBLE_REL_BOUND <= 1e-4 and DOUBLE_ABS_BOUND <= 1e-6
    d = check["golden"]["configs"]["m3-O2"]["cases"]
    checked = [n for n, c in d.items() if "within_double_bound" in c]
    assert len(checked) >= 25
    assert all(d[n]["within_double_bound"] for n in checked)
    # where the values are not tiny, the relative deviation is well inside the bound
    big = [n for n in checked if d[n]["vs_double"]["u"]["scale"] > 1.0]
    assert max(d[n]["max_rel_vs_double"] for n in big) < DOUBLE_REL_BOUND / 2


def test_fixed_point_on_golden_vectors(check: dict) -> None:
    for cfg, conf in check["golden"]["configs"].items():
        d = conf["cases"]
        fx = {n: c["fixed"] for n, c in d.items() if "fixed" in c}
        assert {"pi", "aia_branch", "nlaia_emax", "nlaia_sqrt_emax", "sat_aw_cond", "fx_positioning",
                "fx_positioning_aia", "fx_positioning_nlaia", "edge_fx_band", "edge_fx_ramp"} <= set(fx), cfg
        for n, f in fx.items():
            # bit for bit against the host's fixed point (u, kp, ki, flags of every step)
            assert f["init"] == 0 and f["bad_steps"] == 0, (cfg, n, f)
            if n.startswith("edge_"):
                continue  # e at a threshold (e_max, band, band_exit): a decision may differ from double (see docs)
            assert f["max_abs_du"] <= 2e-5 * f["scale_u"] + 1e-2, (cfg, n, f)


def test_fixed_point_closed_loop_host(check: dict) -> None:
    fh = check["fixed_host"]
    assert fh["ok"]
    for prec in ("double", "float"):
        cl = fh[prec]["closed_loop"]
        assert {"pi", "aia_branch", "nlaia_emax", "nlaia_sqrt_emax", "nlaia_limited"} <= set(cl)
        for name, v in cl.items():
            assert abs(v["overshoot_fx"] - v["overshoot_ref"]) < 0.01, name
            assert abs(v["itae_fx"] - v["itae_ref"]) < 1e-3 * v["itae_ref"], name
    assert fh["double"]["cosh"]["max_err_lsb"] < 16


# ----------------------------------------------------------------- example

def test_example_firmware_settles(check: dict) -> None:
    from aiactl import controller_from_toml, ipa_paper, simulate
    from aiactl._toml import read_toml
    from aiactl.simulate import Sensor

    ex = check["example"]
    doc = read_toml(ROOT / "examples" / "firmware" / "ipa_controller.toml")
    ctrl = controller_from_toml(doc["controller"])
    sim = simulate(ipa_paper(), ctrl, 20.0, t_end=8.0, dt=0.01, sensor=Sensor(quantum=0.01))
    os_sim = float(np.max(sim.y) - 20.0) / 20.0 * 100
    # the board template on the Cortex-M3 and the Cortex-M0 (microbit)
    for variant in ("float", "fixed", "m0-float", "m0-fixed"):
        e = ex[variant]
        assert e["ok"] and e["exit"] == 0, e
        assert e["ticks"] == 800
        assert abs(e["final_mm"] - 20.0) < 0.2, e
        assert e["overshoot_pct"] < 5.0
        # the firmware on QEMU is the same loop as the simulator's (0.01 % duty resolution aside)
        assert abs(e["final_mm"] - float(sim.y[-1])) < 0.02, (e["final_mm"], float(sim.y[-1]))
        assert abs(e["overshoot_pct"] - os_sim) < 0.1
        assert e["seconds"] < 30


def test_example_generated_files_are_current(build: Path) -> None:
    sys.path.insert(0, str(EMB / "tools"))
    try:
        import gen_plant
    finally:
        sys.path.pop(0)
    text = (ROOT / "examples" / "firmware" / "ipa_plant.h").read_text()
    Ad, Bd, C, D = gen_plant.zoh()

    def arr(name: str) -> np.ndarray:
        block = text.split(f"{name}[")[1].split("};")[0]
        return np.array([float.fromhex(h) for h in re.findall(r"(-?0x[0-9a-f.]+p[+-]\d+)", block)])

    np.testing.assert_allclose(arr("ipa_plant_ad").reshape(3, 3), Ad, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(arr("ipa_plant_bd"), Bd, rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(arr("ipa_plant_c"), C, rtol=0, atol=0)
    committed = (ROOT / "examples" / "firmware" / "aiactl_params.h").read_text()
    fresh = (build / "example" / "aiactl_params.h").read_text()
    assert committed == fresh, "regenerate examples/firmware/aiactl_params.h with aiactl export (see ipa_controller.toml)"


# ------------------------------------------------------------------- bench

def test_bench(build: Path) -> None:
    res = _run("bench.sh", build, "--no-build")
    assert res.returncode == 0, res.stdout + res.stderr
    assert "Instructions per controller step" in res.stdout
    doc = json.loads((build / "bench.json").read_text())
    for cfg in ("m3-Os", "m3-O2", "m4f-O2"):
        cal = doc["target"][cfg]["calibration"]
        assert abs(cal["measured"] - cal["expected"]) < 0.5
    rows = {r["controller"]: r for r in doc["table"]}
    for key in ("pi", "pid", "aia_signal", "aia_branch", "aia_pid", "nlaia_emax", "nlaia_sqrt", "nlaia_pid",
                "all_safeguards", "fixed_pi", "fixed_nlaia"):
        assert rows[key]["m3-O2"] and rows[key]["m3-O2"] > 50, key
    # soft float vs integer on the FPU-less core; FPU vs soft float
    assert rows["fixed_pi"]["m3-O2"] < rows["pi"]["m3-O2"]
    assert rows["fixed_nlaia"]["m3-O2"] < rows["nlaia_emax"]["m3-O2"]
    assert rows["nlaia_emax"]["m4f-O2"] < rows["nlaia_emax"]["m3-O2"] / 3
    # 100 Hz on a 64 MHz PSoC 5LP leaves 640k cycles per period: a step is far below 1 %
    assert rows["all_safeguards"]["m3-O2_max"] < 6400
    if shutil.which("valgrind"):
        assert doc["host"] and rows["pi"]["host-double"] > 20
