"""aiactl export: the header compiles (host gcc, strict C99, double and float
builds) and a controller initialised from it gives, bit for bit, the outputs
of the Python-side configuration; the fixed-point initialiser equals
aia_fx_config_from_real(); bad input is refused before anything is written.
"""

from __future__ import annotations

import argparse
import hashlib
import importlib
import math
import shutil
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from aiactl import AIA, PI, PID, NonlinearAIA
from aiactl._core import load
from aiactl.errors import AiactlWarning, ConfigError
from aiactl.cli.export import add_cli, run_cli
from aiactl.embedded import export as new_export
from aiactl.embedded import golden as new_golden
from aiactl.embedded.export import export_header, render_header

ROOT = Path(__file__).resolve().parents[1]
CORE = ROOT / "core"
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-ffp-contract=off"]
CC = shutil.which("cc") or shutil.which("gcc")

pytestmark = pytest.mark.skipif(CC is None, reason="no host C compiler")

CONFIGS = {
    "pi": (PI(kp=27.0, ki=3.5), 0.01),
    "pid": (PID(kp=20.0, ki=2.0, kd=0.7, derivative="error", d_filter_n=8.0, u_min=-50.0, u_max=80.0,
                antiwindup="backcalc", aw_tt=0.05, slew_rate=3000.0), 0.002),
    "aia": (AIA(kp=27.0, ki=3.5, eta=0.013, reading="signal", kp_min=10.0, kp_max=40.0, leakage=0.2,
                adapt_deadzone=0.02, fault_policy="safe", u_safe=1.5, u_min=-100.0, u_max=100.0), 0.01),
    "nlaia": (NonlinearAIA(kp=27.0, ki=3.5, k_n=0.07, e_max=4.0, clip="sqrt_emax", i_term_max=40.0,
                           u_initial=0.25), 0.01),
    "nlaia_pid": (NonlinearAIA(kp=25.0, ki=3.0, structure="pid", kd=0.5, d_filter_tau=0.03,
                               kd_min=0.0, kd_max=2.0), 0.005),
}


def _inputs(n: int = 120) -> tuple[np.ndarray, np.ndarray]:
    k = np.arange(n)
    r = np.where(k < 60, 10.0, -4.0).astype(np.float32)
    y = (8.0 * np.sin(0.07 * k) + 0.3 * np.cos(1.3 * k)).astype(np.float32)
    y[17] = np.nan
    y[18] = np.inf
    return r, y


def _lit(v: float) -> str:
    if math.isnan(v):
        return "NAN"
    if math.isinf(v):
        return "INFINITY" if v > 0 else "-INFINITY"
    return float(v).hex()


def _python_outputs(config, dt: float, precision: str, r: np.ndarray, y: np.ndarray) -> list[int]:
    core = load(precision)
    ffi, lib = core.ffi, core.lib
    c = ffi.new("aia_ctrl *")
    assert lib.aia_ctrl_init(c, config.c_config(dt, core)) == 0
    u = ffi.new(f"{core.real} *")
    fmt = "<f" if precision == "float" else "<d"
    ifmt = "<I" if precision == "float" else "<Q"
    out = []
    for rk, yk in zip(r, y):
        st = lib.aia_ctrl_step(c, float(rk), float(yk), u)
        for v in (u[0], c.kp, c.ki, c.kd):
            out.append(struct.unpack(ifmt, struct.pack(fmt, v))[0])
        out.append(int(c.flags))
        out.append(int(st))
    return out


def _compile_run(tmp: Path, name: str, src: str, precision: str, extra_src: list[Path]) -> str:
    c = tmp / f"{name}_{precision}.c"
    c.write_text(src)
    exe = tmp / f"{name}_{precision}"
    defs = ["-DAIA_USE_FLOAT=1"] if precision == "float" else []
    cmd = [CC, "-O2", *STRICT, *defs, f"-I{CORE / 'include'}", f"-I{tmp}", str(c),
           *(str(p) for p in extra_src), "-lm", "-o", str(exe)]
    res = subprocess.run(cmd, capture_output=True, text=True)
    assert res.returncode == 0, f"compile failed:\n{' '.join(cmd)}\n{res.stderr}"
    run = subprocess.run([str(exe)], capture_output=True, text=True, timeout=30)
    assert run.returncode == 0, run.stdout + run.stderr
    return run.stdout


STEP_PROGRAM = r"""
#include <stdio.h>
#include <string.h>
#include <stdint.h>
#include "aiactl/aia_controller.h"
#include "{header}"

static const double r_in[] = {{ {r} }};
static const double y_in[] = {{ {y} }};

static unsigned long long bits(aia_real v)
{{
#if AIA_REAL_IS_FLOAT
    uint32_t b;
#else
    uint64_t b;
#endif
    memcpy(&b, &v, sizeof b);
    return (unsigned long long)b;
}}

int main(void)
{{
    aia_ctrl c;
    unsigned int k;
    if (aia_params_init(&c) != AIA_OK) {{
        return 2;
    }}
    if (!(AIA_PARAMS_DT == c.cfg.dt)) {{
        return 3;
    }}
    for (k = 0; k < sizeof r_in / sizeof r_in[0]; k++) {{
        aia_real u = 0;
        aia_status st = aia_ctrl_step(&c, (aia_real)r_in[k], (aia_real)y_in[k], &u);
        printf("%llu %llu %llu %llu %u %d\n", bits(u), bits(c.kp), bits(c.ki), bits(c.kd), c.flags, (int)st);
    }}
    return 0;
}}
"""


@pytest.mark.parametrize("key", sorted(CONFIGS))
@pytest.mark.parametrize("precision", ["double", "float"])
def test_header_compiles_and_steps_like_python(tmp_path: Path, key: str, precision: str) -> None:
    config, dt = CONFIGS[key]
    hdr = export_header(config, dt, tmp_path / "aiactl_params.h", allow_unbounded=True)
    r, y = _inputs()
    src = STEP_PROGRAM.format(header=hdr.name, r=", ".join(_lit(float(v)) for v in r),
                              y=", ".join(_lit(float(v)) for v in y))
    out = _compile_run(tmp_path, f"step_{key}", src, precision,
                       [CORE / "src" / "aia_controller.c", CORE / "src" / "aia_types.c"])
    got = [int(v) for line in out.split("\n") if line for v in line.split()]
    want = _python_outputs(config, dt, precision, r, y)
    assert len(got) == len(want)
    assert got == want


FIELDS_PROGRAM = r"""
#include <stdio.h>
#include <string.h>
#include <stdint.h>
#include "aiactl/aia_controller.h"
#include "{header}"

static void real_(const char *name, aia_real v)
{{
#if AIA_REAL_IS_FLOAT
    uint32_t b;
#else
    uint64_t b;
#endif
    memcpy(&b, &v, sizeof b);
    printf("%s %llu\n", name, (unsigned long long)b);
}}

int main(void)
{{
{body}
    return aia_ctrl_config_validate(&aia_params) == AIA_OK ? 0 : 1;
}}
"""


@pytest.mark.parametrize("precision", ["double", "float"])
def test_every_field_in_struct_order(tmp_path: Path, precision: str) -> None:
    config, dt = CONFIGS["aia"]
    core = load(precision)
    hdr = export_header(config, dt, tmp_path / "p.h", allow_unbounded=True)
    text = hdr.read_text()
    fields = core.ffi.typeof("aia_ctrl_config").fields
    # designated initialisers for every field, in struct order
    pos = [text.index(f"    .{name} = ") for name, _ in fields]
    assert pos == sorted(pos)
    body = []
    for name, f in fields:
        if f.type.cname in ("float", "double"):
            body.append(f'    real_("{name}", aia_params.{name});')
        else:
            body.append(f'    printf("{name} %d\\n", (int)aia_params.{name});')
    out = _compile_run(tmp_path, "fields", FIELDS_PROGRAM.format(header=hdr.name, body="\n".join(body)),
                       precision, [CORE / "src" / "aia_controller.c", CORE / "src" / "aia_types.c"])
    got = dict(line.split() for line in out.strip().splitlines())
    cfg = config.c_config(dt, core)
    fmt, ifmt = ("<f", "<I") if precision == "float" else ("<d", "<Q")
    for name, f in fields:
        v = getattr(cfg, name)
        want = struct.unpack(ifmt, struct.pack(fmt, v))[0] if f.type.cname in ("float", "double") else int(v)
        assert int(got[name]) == want, name


FIXED_PROGRAM = r"""
#include <stdio.h>
#include "aiactl/aia_controller.h"
#include "aiactl/aia_fixed.h"
#include "{header}"

#define SAME(f) if (a.f != aia_params_fx.f) {{ printf("field %s differs\n", #f); bad = 1; }}

int main(void)
{{
    aia_fx_config a;
    aia_fx_ctrl c;
    aia_q16 u;
    int bad = 0;
    if (aia_fx_config_from_real(&a, &aia_params) != AIA_OK) {{
        return 2;
    }}
    SAME(dt) SAME(kp) SAME(ki) SAME(adapt) SAME(reading) SAME(eta) SAME(k_n) SAME(e_max)
    SAME(clip_rule) SAME(u_min) SAME(u_max) SAME(antiwindup) SAME(kp_min) SAME(kp_max)
    SAME(ki_min) SAME(ki_max) SAME(leakage) SAME(adapt_deadzone) SAME(u_initial)
    SAME(r_rate) SAME(band) SAME(band_exit) SAME(u_dz)
    if (aia_params_fx_init(&c) != AIA_OK || aia_fx_step(&c, AIA_Q16(10.0), 0, &u) != AIA_OK) {{
        return 3;
    }}
    printf("u %ld\n", (long)u);
    return bad;
}}
"""


@pytest.mark.parametrize("key", ["pi", "aia", "nlaia_fixed", "positioning"])
def test_fixed_initialiser_matches_c_conversion(tmp_path: Path, key: str) -> None:
    if key == "nlaia_fixed":
        config, dt = NonlinearAIA(kp=27.0, ki=3.5, k_n=0.05, e_max=10.0, u_min=-100.0, u_max=100.0,
                                  kp_max=150.0, ki_min=0.0, leakage=0.05, adapt_deadzone=0.01), 0.01
    elif key == "positioning":  # the recommended positioning settings in a PI (fixed point has no PID)
        config, dt = PI(kp=135.5, ki=11.25, u_min=-100.0, u_max=100.0, band=0.354, band_exit=6.5, u_dz=2.1,
                        r_rate=112.0), 0.001
    else:
        config, dt = CONFIGS[key]
    hdr = export_header(config, dt, tmp_path / "params_fx.h", fixed=True, allow_unbounded=True)
    text = hdr.read_text()
    assert "static const aia_fx_config aia_params_fx" in text
    if key == "positioning":
        assert ".r_rate = INT64_C(481036337152), /* Q32.32 of 112.0 */" in text  # 112 * 2^32
        assert ".band = 23200, /* Q16.16 of 0.354 */" in text and ".u_dz = 137626," in text
    else:
        assert ".r_rate = 0, /* inf: none (0 = off in fixed point) */" in text and ".u_dz = 0," in text
    out = _compile_run(tmp_path, f"fx_{key}", FIXED_PROGRAM.format(header=hdr.name), "double",
                       [CORE / "src" / f for f in ("aia_controller.c", "aia_types.c", "aia_fixed.c")])
    assert out.startswith("u ")


def test_fixed_refuses_unsupported(tmp_path: Path) -> None:
    beyond = PI(kp=27.0, ki=3.5, u_min=-100.0, u_max=100.0, band=1e5)  # band beyond Q16.16
    for config, dt in (CONFIGS["pid"], CONFIGS["nlaia"], CONFIGS["nlaia_pid"], (beyond, 0.01)):
        with pytest.raises(ConfigError, match="fixed"):
            export_header(config, dt, tmp_path / "x.h", fixed=True, allow_unbounded=True)
    assert not (tmp_path / "x.h").exists()
    with pytest.raises(ConfigError, match="band, band_exit and u_dz must be below 32768"):
        export_header(beyond, 0.01, tmp_path / "x.h", fixed=True, allow_unbounded=True)


def test_toml_source_comment_and_sha(tmp_path: Path) -> None:
    toml = tmp_path / "tuned.toml"
    text = ("# tuned by hand */ with a comment terminator inside\n[simulation]\ndt = 0.01\n\n"
            "[controller]\ntype = \"aia\"\nkp = 30.0\nki = 4.0\neta = 0.02\n")
    toml.write_text(text)
    (tmp_path / "out").mkdir()  # the header's folder must exist (issue 11, defect 7)
    hdr = export_header(toml, None, tmp_path / "out" / "aiactl_params.h", name="ipa_ctrl", allow_unbounded=True)
    h = hdr.read_text()
    sha = hashlib.sha256(text.encode()).hexdigest()
    assert f'#define IPA_CTRL_SHA256 "{sha}"' in h
    assert "SHA-256 of the source text: " + sha in h
    assert " *   eta = 0.02" in h
    assert "terminator" in h and h.count("*/") == h.count("/*")  # the comment cannot be closed early
    assert "static const aia_ctrl_config ipa_ctrl = {" in h
    assert "static inline aia_status ipa_ctrl_init(aia_ctrl *c)" in h
    assert "#define IPA_CTRL_DT ((aia_real)0x1.47ae147ae147bp-7)" in h
    assert "#define IPA_CTRL_RATE_HZ 100u" in h
    # dt given explicitly wins over the file
    with pytest.warns(AiactlWarning, match=r"exporting at dt = 0.005 s, but the file's \[simulation\] dt is 0.01 s"):
        h2 = render_header(toml, 0.005, name="x", allow_unbounded=True)
    assert "#define X_RATE_HZ 200u" in h2


def test_refuses_bad_input_before_writing(tmp_path: Path) -> None:
    out = tmp_path / "p.h"
    with pytest.raises(ConfigError, match="C identifier"):
        export_header(PI(), 0.01, out, name="1bad", allow_unbounded=True)
    with pytest.raises(ConfigError, match="dt"):
        export_header(PI(), 0.0, out, allow_unbounded=True)
    with pytest.raises(ConfigError, match="dt"):
        export_header(PI(), float("nan"), out, allow_unbounded=True)
    with pytest.raises(ConfigError, match="dt"):
        export_header(PI(), None, out, allow_unbounded=True)
    toml = tmp_path / "c.toml"
    toml.write_text('[controller]\ntype = "pi"\nkp = 1.0\n')
    with pytest.raises(ConfigError, match="sample period"):
        export_header(toml, None, out, allow_unbounded=True)
    toml.write_text('[controller]\ntype = "pi"\nkp = "fast"\n')
    with pytest.raises(ConfigError):
        export_header(toml, 0.01, out, allow_unbounded=True)
    with pytest.raises(ConfigError, match="not found"):
        export_header(tmp_path / "missing.toml", 0.01, out, allow_unbounded=True)
    # valid in double, but both limits round to +inf in float: the float build refuses it
    with pytest.raises(ConfigError, match="float"):
        export_header(PI(u_min=1e39, u_max=2e39), 0.01, out, allow_unbounded=True)
    assert not out.exists()


def test_mapping_input(tmp_path: Path) -> None:
    p = export_header({"type": "nonlinear_aia", "kp": 27.0, "ki": 3.5}, 0.01, tmp_path / "m.h", allow_unbounded=True)
    assert ".adapt = AIA_ADAPT_NONLINEAR," in p.read_text()


def test_cli_functions(tmp_path: Path) -> None:
    toml = tmp_path / "tuned.toml"
    toml.write_text('[simulation]\ndt = 0.01\n[controller]\ntype = "pi"\nkp = 27.0\nki = 3.5\n')
    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers(dest="verb")
    add_cli(sub)
    out = tmp_path / "aiactl_params.h"
    args = ap.parse_args(["export", "--config", str(toml), "--out", str(out), "--fixed", "--allow-unbounded"])
    lines: list[str] = []
    assert run_cli(args, emit=lines.append) == 0
    assert out.is_file() and "wrote" in lines[0]
    assert "aia_params_fx" in out.read_text()


def test_cli_verb(tmp_path: Path) -> None:
    cli = pytest.importorskip("aiactl.cli")
    toml = tmp_path / "tuned.toml"
    toml.write_text('[simulation]\ndt = 0.01\n[controller]\ntype = "aia"\n')
    out = tmp_path / "h" / "aiactl_params.h"
    out.parent.mkdir()  # the header's folder must exist (issue 11, defect 7)
    parser, handlers = cli.build_parser()
    assert "export" in handlers
    assert cli.main(["export", "--config", str(toml), "--out", str(out)]) == 2  # unbounded: refused
    assert cli.main(["export", "--config", str(toml), "--out", str(out), "--allow-unbounded"]) == 0
    assert out.is_file()
    assert cli.main(["export", "--config", str(tmp_path / "nope.toml"), "--out", str(out)]) == 2


def test_the_python_api_refuses_unbounded_like_the_cli(tmp_path):
    """export_header's default is the CLI's: an adaptive controller without both gain bounds, or any
    controller without output limits, is refused unless allow_unbounded=True."""
    from aiactl import NonlinearAIA
    bounded = dict(u_min=-100.0, u_max=100.0, kp_min=0.0, kp_max=60.0, ki_min=0.0, ki_max=10.0)
    assert export_header(NonlinearAIA(**bounded), 0.001, tmp_path / "ok.h").exists()
    for bad in (dict(bounded, kp_min=-math.inf), dict(bounded, u_max=math.inf)):
        with pytest.raises(ConfigError, match="refusing to export an unbounded controller"):
            export_header(NonlinearAIA(**bad), 0.001, tmp_path / "no.h")
        assert not (tmp_path / "no.h").exists()
    assert "UNBOUNDED" in render_header(NonlinearAIA(**dict(bounded, kp_min=-math.inf)), 0.001, allow_unbounded=True)


def test_cli_warns_when_exporting_at_another_dt(tmp_path, capsys):
    from aiactl import cli
    toml = tmp_path / "c.toml"
    toml.write_text('[simulation]\ndt = 0.001\n[controller]\ntype = "pi"\nkp = 1.0\nki = 0.5\n'
                    'u_min = -100.0\nu_max = 100.0\n')
    assert cli.main(["export", "--config", str(toml), "--out", str(tmp_path / "a.h")]) == 0
    assert "warning" not in capsys.readouterr().err
    assert cli.main(["export", "--config", str(toml), "--dt", "0.01", "--out", str(tmp_path / "b.h")]) == 0
    assert "aiactl export: warning: " in capsys.readouterr().err


def test_the_embedded_modules_have_one_path():
    # aiactl.embedded.export and aiactl.embedded.golden are the only paths (no alias modules)
    for old in ("aiactl.export", "aiactl.golden"):
        sys.modules.pop(old, None)
        with pytest.raises(ModuleNotFoundError):
            importlib.import_module(old)
    assert new_export.__name__ == "aiactl.embedded.export" and new_golden.__name__ == "aiactl.embedded.golden"
    # python -m aiactl.embedded.golden writes the header
    out = subprocess.run([sys.executable, "-m", "aiactl.embedded.golden", "--help"], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0 and "--out" in out.stdout
