"""The fixed-point golden vectors on the host (the Cortex-M replay is in test_embedded.py).

The host's fixed-point outputs (aiactl.embedded.golden.run_fixed_case) are what the target must reproduce
bit for bit; here they are checked against the floating-point controller of the same case.
"""

from __future__ import annotations

import numpy as np
import pytest

from aiactl import PI
from aiactl.embedded import golden
from aiactl._core import load

BAND = 0x0400  # AIA_FLAG_BAND
SAT = 0x0003   # AIA_FLAG_SAT_HIGH | AIA_FLAG_SAT_LOW
DEADZONE = 0x0040
FX_SATURATED = 0x8000


@pytest.fixture(scope="module")
def vectors() -> dict[str, golden.GoldenVector]:
    names = ("fx_positioning", "fx_positioning_aia", "fx_positioning_nlaia", "edge_fx_band", "edge_fx_ramp")
    cases = golden.default_cases(only=names)
    assert all(c.fixed for c in cases) and len(cases) == len(names)
    return {v.case.name: v for v in golden.generate(cases)}


def test_positioning_cases_are_fixed(vectors: dict[str, golden.GoldenVector]) -> None:
    assert all("fixed" in v.out for v in vectors.values())
    assert all(v.case.opts & golden.GV_FIXED for v in vectors.values())


@pytest.mark.parametrize("name", ["fx_positioning", "fx_positioning_aia", "fx_positioning_nlaia"])
def test_fixed_follows_double_with_the_features(vectors: dict[str, golden.GoldenVector], name: str) -> None:
    v = vectors[name]
    fx, d = v.out["fixed"], v.out["double"]
    # thresholds off the grid of e: the band holds on exactly the same samples in every arithmetic
    band = (fx["flags"] & BAND) != 0
    assert band.sum() > 100
    np.testing.assert_array_equal(band, (d["flags"] & BAND) != 0)
    np.testing.assert_array_equal(band, (v.out["float"]["flags"] & BAND) != 0)
    # the stated golden bound of the fixed cases (docs/embedded.md): 2e-5 of the scale + 0.01
    du = np.max(np.abs(fx["u"] / 65536.0 - d["u"]))
    assert du <= 2e-5 * np.max(np.abs(d["u"])) + 1e-2
    assert not np.any(fx["flags"] & FX_SATURATED)


def test_edge_cases_exercise_the_rules(vectors: dict[str, golden.GoldenVector]) -> None:
    fl = vectors["edge_fx_band"].out["fixed"]["flags"]
    assert (fl & BAND).any() and (fl & SAT).any() and (fl & DEADZONE).any()
    assert ((fl & BAND) != 0).sum() < fl.size  # released too
    ramp = vectors["edge_fx_ramp"]
    fl = ramp.out["fixed"]["flags"]
    held = np.nonzero(fl & BAND)[0]
    # 5e-6 per sample (0.328 Q16.16 LSB) from y_0 = 4.5e-4 (29 LSB) to r = 5e-4 (33 LSB): 4 LSB in
    # 12.2 samples (|e| <= band all along: held only on arrival), released at the reference change
    assert held[0] == 12 and held[held < 150][-1] == 149
    # then r = -5e-4 (-33 LSB): 66 LSB, 201.4 samples; the band again only on arrival
    second = held[held > 150]
    assert second[0] == 351 and second[-1] == fl.size - 1


def test_run_fixed_case_by_hand() -> None:
    # kp 2, ki 1, dt 2^-6 (exact in Q0.32): 2 e + I, then held in the band with K_i I only
    case = golden.GoldenCase("hand", PI(kp=2.0, ki=1.0, band=0.125, band_exit=0.25, u_dz=0.5), 2.0 ** -6,
                             [0.0, 0.0, 0.0, 0.0], [-1.0, -0.0625, -0.25, -0.375])
    out = golden.run_fixed_case(case, load("float"))
    assert list(out["u"]) == [int((2.0 + 1 / 64 + 0.5) * 65536), 1024, 1024, int((0.75 + 1.375 / 64 + 0.5) * 65536)]
    assert [int(f) for f in out["flags"]] == [0, BAND, BAND, 0]
    assert out["kp"][0] == 2 << 32 and out["ki"][0] == 1 << 32
