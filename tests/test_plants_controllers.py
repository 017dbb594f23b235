"""Plants, controller configurations, TOML round trips and the binding's declarations."""

from __future__ import annotations

import math
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import scipy.signal

import aiactl
from aiactl import AIA, PI, PID, NonlinearAIA, StateSpace, TransferFunction, controller_from_toml, ipa_paper
from aiactl._core import load
from aiactl._toml import loads
from aiactl.errors import ConfigError
from aiactl.plant_io import plant_from_toml
from aiactl.plants import plant_to_toml


def test_paper_plant_poles_zeros_dc_gain():
    G = ipa_paper()
    np.testing.assert_allclose(sorted(G.poles().real), [-5.384, -0.2465, -0.1623], atol=5e-4)
    np.testing.assert_allclose(sorted(G.zeros().real), [-10.35, -0.2125], atol=5e-3)
    assert G.dc_gain() == pytest.approx(3.215, abs=5e-4)
    assert G.input_unit == "command" and G.output_unit == "mm"


@pytest.mark.parametrize("num,den,match", [
    ([1.0], [0.0, 1.0], "leading denominator"),
    ([1.0, 2.0, 3.0], [1.0, 1.0], "improper"),
    ([math.nan], [1.0, 1.0], "non-finite"),
    ([1.0], [1.0, math.inf], "non-finite"),
    ([], [1.0, 1.0], "non-empty"),
    ([0.0], [1.0, 1.0], "identically zero"),
    (["a"], [1.0, 1.0], "list of numbers"),
])
def test_transfer_function_validation(num, den, match):
    with pytest.raises(ConfigError, match=match):
        TransferFunction(num, den)


def test_state_space_validation():
    with pytest.raises(ConfigError, match="square"):
        StateSpace(((1.0, 2.0),), (1.0,), (1.0,))
    with pytest.raises(ConfigError, match="B and C"):
        StateSpace(((1.0,),), (1.0, 2.0), (1.0,))
    with pytest.raises(ConfigError, match="finite"):
        StateSpace(((math.nan,),), (1.0,), (1.0,))


def test_zoh_matches_scipy_cont2discrete():
    G = ipa_paper()
    A, B, C, D = scipy.signal.tf2ss(G.num, G.den)
    for dt, sub in ((1e-3, 1), (1e-2, 4)):
        Ad, Bd, _, _, _ = scipy.signal.cont2discrete((A, B, C, D), dt / sub, method="zoh")
        Ad2, Bd2, C2, D2 = G.discretize(dt, sub)
        np.testing.assert_allclose(Ad2, Ad, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(Bd2, Bd.ravel(), rtol=1e-12, atol=1e-14)


def test_plant_toml_round_trip_and_errors():
    G = ipa_paper()
    back = plant_from_toml(loads(plant_to_toml(G))["plant"])
    assert back.num == G.num and back.den == G.den
    ss = G.as_state_space()
    back = plant_from_toml(loads(plant_to_toml(ss))["plant"])
    assert back.A == ss.A
    assert plant_from_toml({"type": "preset", "preset": "ipa-paper"}) == G
    with pytest.raises(ConfigError, match="type must be"):
        plant_from_toml({"type": "zpk"})
    with pytest.raises(ConfigError, match="missing key 'den'"):
        plant_from_toml({"type": "tf", "num": [1.0]})
    with pytest.raises(ConfigError, match="unknown key"):
        plant_from_toml({"type": "tf", "num": [1.0], "den": [1.0, 1.0], "zeros": []})


@pytest.mark.parametrize("cfg", [
    PI(kp=2.0, ki=0.5, u_min=-100, u_max=100),
    PID(kd=0.3, d_filter_n=10.0, derivative="error"),
    AIA(eta=0.1, reading="signal", kp_max=500.0, leakage=0.2),
    NonlinearAIA(k_n=0.03, e_max=20.0, clip="sqrt_emax", structure="pid", kd=0.1),
])
def test_controller_toml_round_trip(cfg):
    text = cfg.to_toml()
    back = controller_from_toml(loads(text)["controller"])
    assert back == cfg


@pytest.mark.parametrize("kwargs,match", [
    ({"u_min": 10.0, "u_max": 5.0}, "u_min < u_max"),
    ({"slew_rate": 0.0}, "slew_rate"),
    ({"antiwindup": "clamp"}, "antiwindup"),
    ({"kp": math.nan}, "kp"),
    ({"fault_policy": "safe", "u_safe": 500.0, "u_max": 100.0}, "u_safe"),
])
def test_controller_validation(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        PI(**kwargs)
    with pytest.raises(ConfigError, match="eta"):
        AIA(eta=-1.0)
    with pytest.raises(ConfigError, match="e_max"):
        NonlinearAIA(e_max=0.0)
    with pytest.raises(ConfigError, match="kp_min"):
        AIA(kp=27.0, kp_max=10.0)
    with pytest.raises(ConfigError, match="reading"):
        AIA(reading="output")


def test_controller_from_toml_names_bad_key():
    with pytest.raises(ConfigError, match=r"file.toml: \[controller\].*unknown key"):
        controller_from_toml({"type": "pi", "kq": 1.0}, "file.toml: [controller]")
    with pytest.raises(ConfigError, match="type must be"):
        controller_from_toml({"type": "lqr"})


def test_nonlinear_eta_function():
    c = NonlinearAIA(k_n=0.05, e_max=10.0)
    e = np.array([0.0, 5.0, 10.0, 10.0001, 50.0, -50.0])
    eta = c.eta_of(e)
    np.testing.assert_allclose(eta, np.cosh(0.05 * np.clip(e, -10, 10)), rtol=1e-15)
    assert eta[0] == 1.0
    paper = NonlinearAIA(k_n=0.05, e_max=10.0, clip="sqrt_emax").eta_of(e)
    assert paper[4] == pytest.approx(np.cosh(0.05 * math.sqrt(10.0)), rel=1e-15)
    assert paper[3] < paper[2]  # the printed rule jumps down at e_max


def test_binding_declarations_are_the_headers(tmp_path):
    """The installed cffi declarations equal the preprocessed public headers."""
    pkg = Path(aiactl.__file__).parent
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        pytest.fail("a C compiler is needed to check the declarations")
    fake = tmp_path
    for h in ("stddef.h", "stdint.h"):
        (fake / h).write_text("")
    src = fake / "in.h"  # the generator's input (aiactl.h and aia_fixed.h), against the installed headers
    src.write_text((Path(__file__).resolve().parents[1] / "core" / "cffi" / "cdef_input.h").read_text())
    for prec, defs in (("double", []), ("float", ["-DAIA_USE_FLOAT=1"])):
        out = subprocess.run([cc, "-E", "-P", "-nostdinc", f"-I{fake}", f"-I{pkg / 'include'}", *defs, str(src)],
                             check=True, capture_output=True, text=True).stdout
        norm = lambda s: re.sub(r"\s+", " ", s).strip()  # noqa: E731
        assert norm(out) == norm((pkg / f"_cdef_{prec}.h").read_text())
        core = load(prec)
        assert core.lib.aia_real_size() == (4 if prec == "float" else 8)
        assert core.ffi.sizeof("aia_real") == core.lib.aia_real_size()


def test_installed_headers_are_the_repository_headers():
    """A stale installation (headers older than the sources) is caught here."""
    repo = Path(__file__).resolve().parents[1] / "core" / "include" / "aiactl"
    installed = Path(aiactl.__file__).parent / "include" / "aiactl"
    for h in sorted(repo.glob("*.h")):
        assert (installed / h.name).read_text() == h.read_text(), f"reinstall: {h.name} changed"


def test_flags_match_the_c_enum():
    core = load("double")
    from aiactl.simulate import FLAGS
    for name, value in FLAGS.items():
        assert getattr(core.lib, f"AIA_FLAG_{name.upper()}") == value
