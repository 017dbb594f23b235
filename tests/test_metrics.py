"""Tests for aiactl.metrics."""

from __future__ import annotations

import dataclasses
import json
import math

import control
import numpy as np
import pytest
from scipy import signal

from aiactl.metrics import (
    DEFAULT_TABLE_FIELDS,
    METRIC_FIELDS,
    StepMetrics,
    metrics_table,
    step_metrics,
)


def second_order(zeta: float, wn: float, gain: float = 1.0, n: int = 20001):
    """Unit-step response of gain*wn^2/(s^2 + 2 zeta wn s + wn^2) from 0.

    The horizon is 10 envelope time constants, so the 2 % settling happens
    well before the final 10 % window.
    """
    slow = zeta * wn if zeta <= 1 else wn * (zeta - math.sqrt(zeta**2 - 1))
    t = np.linspace(0.0, 10.0 / slow, n)
    sys = ([gain * wn**2], [1.0, 2 * zeta * wn, wn**2])
    t, y = signal.step(sys, T=t)
    return t, y


ZETAS = (0.1, 0.2, 0.3, 0.5, 0.7, 0.9, 1.0, 1.2)
WNS = (0.5, 2.0, 7.0)
GAINS = (1.0, 2.5)
CASES = [(z, w, k) for z in ZETAS for w in WNS for k in GAINS]
IDS = [f"zeta{z}-wn{w}-K{k}" for z, w, k in CASES]


def nan_equal_fields(a: StepMetrics, b: StepMetrics, fields, rtol=1e-12, atol=0.0):
    for f in fields:
        np.testing.assert_allclose(
            getattr(a, f), getattr(b, f), rtol=rtol, atol=atol, err_msg=f
        )


class TestAgainstControlStepInfo:
    """Where the definitions coincide (start 0, final value = step size)."""

    @pytest.mark.parametrize(("zeta", "wn", "gain"), CASES, ids=IDS)
    def test_matches_step_info(self, zeta, wn, gain):
        t, y = second_order(zeta, wn, gain)
        dt = t[1] - t[0]
        ref = control.step_info(y, timepts=t, final_output=gain)
        m = step_metrics(t, y, r_initial=0.0, r_final=gain)

        assert not m.diverged
        # Same sample maximum and the same formula: equal up to rounding.
        assert m.overshoot == pytest.approx(ref["Overshoot"], rel=1e-12, abs=1e-12)
        assert m.peak == pytest.approx(ref["Peak"], rel=1e-14)
        assert m.peak_time == pytest.approx(ref["PeakTime"], rel=1e-14)
        # step_info: SettlingTime = T[k+1], k = last sample with
        # |y/yf - 1| >= 2 %. Ours interpolates the re-entry between T[k]
        # and T[k+1], so it is never later and at most one sample earlier.
        assert 0.0 <= ref["SettlingTime"] - m.settling_time <= dt * (1 + 1e-9)
        # step_info takes the first whole sample at/above each level, ours
        # interpolates each crossing into the preceding interval.
        assert abs(ref["RiseTime"] - m.rise_time) <= dt * (1 + 1e-9)
        assert m.undershoot == pytest.approx(ref["Undershoot"], abs=1e-12)

    def test_settling_exact_on_sample_band_edge(self):
        # Construct a response whose last outside sample is exactly known;
        # step_info reports the next sample, we interpolate in between.
        t = np.arange(0.0, 11.0)
        y = np.array([0, 0.5, 0.9, 1.05, 0.97, 1.01, 1.0, 1.0, 1.0, 1.0, 1.0])
        ref = control.step_info(y, timepts=t, final_output=1.0)
        m = step_metrics(t, y, r_initial=0.0, r_final=1.0)
        # last outside: t=4 (|e|=0.03); re-entry at 0.02 on the line to 1.01
        assert ref["SettlingTime"] == 5.0
        assert m.settling_time == pytest.approx(4.0 + 0.01 / 0.04)

    def test_nonzero_start_differs_from_step_info_convention(self):
        # With a non-zero start python-control's band (2 % of 150 = 3) is
        # wider than ours (2 % of the step 100 = 2), so it settles earlier,
        # and its overshoot is a percentage of 150 instead of 100.
        t, y0 = second_order(0.3, 1.0)
        y = 50.0 + 100.0 * y0
        ours = step_metrics(t, y, r_initial=50.0, r_final=150.0)
        theirs = control.step_info(y, timepts=t, final_output=150.0)
        assert theirs["SettlingTime"] < ours.settling_time
        assert theirs["Overshoot"] == pytest.approx(ours.overshoot * 100.0 / 150.0)


class TestInvariances:
    FIELDS_SCALE_FREE = ("overshoot", "undershoot", "rise_time", "settling_time", "peak_time")

    def test_nonzero_start_equals_shifted_zero_start(self):
        t, y0 = second_order(0.4, 3.0, n=8001)
        u0 = 2.0 - y0
        base = step_metrics(t, y0, r_initial=0.0, r_final=1.0, u=u0)
        m = step_metrics(t, 50.0 + 100.0 * y0, r_initial=50.0, r_final=150.0, u=u0)
        nan_equal_fields(m, base, self.FIELDS_SCALE_FREE, rtol=1e-9, atol=1e-12)
        assert m.peak == pytest.approx(50.0 + 100.0 * base.peak)
        assert m.final_value == pytest.approx(50.0 + 100.0 * base.final_value)
        for f in ("final_error", "ess_mean", "iae", "itae"):
            assert getattr(m, f) == pytest.approx(100.0 * getattr(base, f), rel=1e-9)
        for f in ("ise", "itse"):
            assert getattr(m, f) == pytest.approx(1e4 * getattr(base, f), rel=1e-9)
        assert m.effort == pytest.approx(base.effort)

    def test_downward_step_is_mirror(self):
        t, y0 = second_order(0.25, 1.5, n=8001)
        up = step_metrics(t, 50.0 + 100.0 * y0, r_initial=50.0, r_final=150.0)
        down = step_metrics(t, 150.0 - 100.0 * y0, r_initial=150.0, r_final=50.0)
        nan_equal_fields(down, up, self.FIELDS_SCALE_FREE, rtol=1e-9, atol=1e-12)
        nan_equal_fields(down, up, ("iae", "ise", "itae", "itse", "final_error"), rtol=1e-9)
        assert down.peak == pytest.approx(150.0 - 100.0 * y0.max())
        assert down.overshoot > 40.0  # zeta 0.25 -> about 44 %

    def test_nonuniform_grid(self):
        # Same response on a non-uniform grid: integrals and crossings agree.
        tau = 1.0
        tu = np.linspace(0.0, 12.0, 24001)
        tn = 12.0 * np.linspace(0.0, 1.0, 24001) ** 1.5
        mu = step_metrics(tu, 1 - np.exp(-tu / tau), r_initial=0.0, r_final=1.0)
        mn = step_metrics(tn, 1 - np.exp(-tn / tau), r_initial=0.0, r_final=1.0)
        nan_equal_fields(mn, mu, ("iae", "ise", "itae", "itse", "settling_time", "rise_time"), rtol=1e-5)


class TestUndefinedAndDiverged:
    def test_sustained_oscillation_last_sample_outside(self):
        t = np.linspace(0.0, 50.0, 5001)
        y = 1.0 - np.cos(t)  # zeta = 0
        m = step_metrics(t, y, r_initial=0.0, r_final=1.0)
        assert math.isnan(m.settling_time)
        assert "outside" in m.reasons["settling_time"]
        assert m.overshoot == pytest.approx(100.0, abs=1e-3)
        assert not m.diverged

    def test_sustained_oscillation_last_sample_inside_band(self):
        # Ends at a zero of cos, so the last samples are inside the band;
        # the response still leaves the band within the final window.
        t = np.linspace(0.0, 20.5 * np.pi, 6001)
        y = 1.0 - np.cos(t)
        assert abs(y[-1] - 1.0) < 0.02
        m = step_metrics(t, y, r_initial=0.0, r_final=1.0)
        assert math.isnan(m.settling_time)
        assert "final window" in m.reasons["settling_time"]

    def test_never_enters_band(self):
        t = np.linspace(0.0, 20.0, 2001)
        y = 0.5 * (1.0 - np.exp(-t))
        m = step_metrics(t, y, r_initial=0.0, r_final=1.0)
        assert math.isnan(m.settling_time)
        assert "never enters" in m.reasons["settling_time"]
        assert math.isnan(m.rise_time)
        assert "90 %" in m.reasons["rise_time"]
        assert m.final_error == pytest.approx(0.5, rel=1e-6)

    def test_unstable_response_diverges(self):
        t = np.linspace(0.0, 60.0, 6001)
        y = 1.0 - np.exp(0.2 * t) * np.cos(t)
        m = step_metrics(t, y, r_initial=0.0, r_final=1.0, u=np.ones_like(t))
        assert m.diverged
        for f in METRIC_FIELDS:
            if f == "horizon":
                assert m.horizon == pytest.approx(60.0)
            else:
                assert math.isnan(getattr(m, f)), f
                assert "diverged at t=" in m.reasons[f]
        assert "diverged at t=" in m.reasons["diverged"]
        # exp(0.2 t) first exceeds 1000 near t = 5 ln(1000) = 34.5
        t_div = float(m.reasons["diverged"].split("t=")[1].split()[0])
        assert 30.0 < t_div < 36.0

    @pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
    def test_non_finite_output_diverges(self, bad):
        t = np.linspace(0.0, 1.0, 11)
        y = np.linspace(0.0, 1.0, 11)
        y[7] = bad
        m = step_metrics(t, y, r_initial=0.0, r_final=1.0)
        assert m.diverged
        assert "non-finite" in m.reasons["diverged"]
        assert "t=0.7" in m.reasons["diverged"]
        assert math.isnan(m.iae) and math.isnan(m.final_value)

    def test_u_absent_or_non_finite(self):
        t = np.linspace(0.0, 10.0, 1001)
        y = 1.0 - np.exp(-t)
        m = step_metrics(t, y, r_initial=0.0, r_final=1.0)
        for f in ("effort", "max_abs_u", "time_saturated"):
            assert math.isnan(getattr(m, f))
            assert "no control signal" in m.reasons[f]
        u = np.ones_like(t)
        u[3] = np.nan
        m = step_metrics(t, y, r_initial=0.0, r_final=1.0, u=u)
        assert math.isnan(m.effort) and "non-finite" in m.reasons["effort"]
        m = step_metrics(t, y, r_initial=0.0, r_final=1.0, u=np.ones_like(t))
        assert m.effort == pytest.approx(10.0)
        assert math.isnan(m.time_saturated)
        assert "u_limits" in m.reasons["time_saturated"]
        assert set(m.reasons) == {"time_saturated"}


class TestAnalytic:
    def test_error_integrals_of_exp(self):
        # e(t) = exp(-t): IAE = 1, ISE = 1/2, ITAE = 1, ITSE = 1/4.
        t = np.linspace(0.0, 40.0, 400001)
        y = 1.0 - np.exp(-t)
        m = step_metrics(t, y, r_initial=0.0, r_final=1.0)
        assert m.iae == pytest.approx(1.0, abs=1e-5)
        assert m.ise == pytest.approx(0.5, abs=1e-5)
        assert m.itae == pytest.approx(1.0, abs=1e-5)
        assert m.itse == pytest.approx(0.25, abs=1e-5)

    def test_integrals_use_time_from_t0(self):
        t = np.linspace(0.0, 40.0, 400001)
        y = 1.0 - np.exp(-t)
        a = step_metrics(t, y, r_initial=0.0, r_final=1.0)
        b = step_metrics(t + 1000.0, y, r_initial=0.0, r_final=1.0)
        nan_equal_fields(b, a, ("itae", "itse", "settling_time", "peak_time"), rtol=1e-9)

    def test_reference_trace_is_used_for_error(self):
        t = np.linspace(0.0, 10.0, 10001)
        r = np.ones_like(t)
        y = np.zeros_like(t)
        m = step_metrics(t, y, r_initial=0.0, r_final=1.0, r=r + 1.0)
        assert m.iae == pytest.approx(20.0)
        assert m.ess_mean == pytest.approx(2.0)
        assert m.final_error == pytest.approx(1.0)  # always vs r_final

    @pytest.mark.parametrize("tau", [0.3, 2.0])
    def test_first_order(self, tau):
        t = np.linspace(0.0, 10.0 * tau, 10001)
        dt = t[1] - t[0]
        y = 1.0 - np.exp(-t / tau)
        m = step_metrics(t, y, r_initial=0.0, r_final=1.0)
        assert abs(m.settling_time - tau * np.log(50.0)) <= dt
        assert abs(m.rise_time - tau * np.log(9.0)) <= dt
        assert m.overshoot == 0.0
        assert m.undershoot == 0.0
        # interpolation makes the error second order in dt, far below dt
        assert abs(m.settling_time - tau * np.log(50.0)) < 1e-3 * dt
        # 5 % band
        m5 = step_metrics(t, y, r_initial=0.0, r_final=1.0, settle_band=0.05)
        assert abs(m5.settling_time - tau * np.log(20.0)) <= dt
        # one name for the band (no alias keyword)
        with pytest.raises(TypeError):
            step_metrics(t, y, r_initial=0.0, r_final=1.0, settling_band=0.05)  # type: ignore[call-arg]

    def test_ess_window(self):
        t = np.linspace(0.0, 10.0, 10001)
        y = np.where(t < 9.0, 1.0, 0.9)  # error 0.1 in the last 10 %
        m = step_metrics(t, y, r_initial=0.0, r_final=1.0)
        assert m.final_error == pytest.approx(0.1)
        assert m.ess_mean == pytest.approx(0.1, rel=1e-3)
        assert not hasattr(m, "ess_final")  # one name: final_error, as the C summary
        with pytest.raises(ValueError):
            metrics_table({"a": m}, fields=("ess_final",))
        m = step_metrics(t, y, r_initial=0.0, r_final=1.0, ess_window=2.0)
        assert m.ess_mean == pytest.approx(0.05, rel=2e-3)

    def test_time_saturated(self):
        t = np.linspace(0.0, 2 * np.pi, 200001)
        dt = t[1] - t[0]
        y = 1.0 - np.exp(-t)
        exact = 2.0 * (np.pi - 2.0 * np.arcsin(2.0 / 3.0))
        u = 3.0 * np.sin(t)
        for uu in (np.clip(u, -2.0, 2.0), u):  # at and beyond the limits
            m = step_metrics(t, y, r_initial=0.0, r_final=1.0, u=uu, u_limits=(-2.0, 2.0))
            assert m.time_saturated == pytest.approx(exact, abs=2 * dt)
        # a held (zero-order-hold) signal on the upper limit for t in [2, 5]
        t = np.linspace(0.0, 10.0, 1001)
        u = np.where((t >= 2.0 - 1e-9) & (t <= 5.0 + 1e-9), 1.0, 0.3)
        u[(t > 7.0) & (t < 8.0)] = -1.0 * (1 - 1e-13)  # within the tolerance
        m = step_metrics(t, 1 - np.exp(-t), r_initial=0.0, r_final=1.0, u=u, u_limits=(-1.0, 1.0))
        assert m.time_saturated == pytest.approx(3.0 + 0.98, abs=1e-9)
        assert m.max_abs_u == pytest.approx(1.0)
        assert m.effort == pytest.approx(np.trapezoid(np.abs(u), t))

    def test_undershoot_nonminimum_phase(self):
        t = np.linspace(0.0, 30.0, 30001)
        _, y = signal.step(([-1.0, 1.0], [1.0, 1.0, 1.0]), T=t)  # step_info doc example
        m = step_metrics(t, y, r_initial=0.0, r_final=1.0)
        ref = control.step_info(y, timepts=t, final_output=1.0)
        assert m.undershoot == pytest.approx(ref["Undershoot"], rel=1e-12)
        assert m.undershoot > 25.0
        # downward mirror from 10 to 9
        m2 = step_metrics(t, 10.0 - y, r_initial=10.0, r_final=9.0)
        assert m2.undershoot == pytest.approx(m.undershoot, rel=1e-9)

    def test_y_initial(self):
        # Plant starts at 40 although the reference was 50: the rise runs
        # from 40 to 150, the percentages stay relative to the step of 100.
        t = np.linspace(0.0, 10.0, 10001)
        y = 40.0 + 110.0 * (1.0 - np.exp(-t))
        m = step_metrics(t, y, r_initial=50.0, r_final=150.0, y_initial=40.0)
        assert abs(m.rise_time - np.log(9.0)) < 1e-4
        m_default = step_metrics(t, y, r_initial=50.0, r_final=150.0)
        assert m_default.rise_time < m.rise_time


class TestRecordAndTable:
    def make(self):
        t = np.linspace(0.0, 10.0, 1001)
        return step_metrics(t, 1 - np.exp(-t), r_initial=0.0, r_final=1.0, u=np.ones_like(t))

    def test_frozen_and_read_only_reasons(self):
        m = self.make()
        with pytest.raises(dataclasses.FrozenInstanceError):
            m.overshoot = 1.0  # type: ignore[misc]
        with pytest.raises(TypeError):
            m.reasons["x"] = "y"  # type: ignore[index]
        hash(m)  # hashable, reasons excluded

    def test_reasons_are_copied(self):
        src = {"rise_time": "because"}
        values = dict.fromkeys(METRIC_FIELDS, 1.0)
        m = StepMetrics(**values, reasons=src)
        src["other"] = "mutated"
        assert dict(m.reasons) == {"rise_time": "because"}

    def test_metric_fields_in_sync(self):
        names = [f.name for f in dataclasses.fields(StepMetrics)]
        assert tuple(names) == (*METRIC_FIELDS, "diverged", "reasons")

    def test_as_dict_json(self):
        m = self.make()
        d = m.as_dict()
        assert set(d) == {*METRIC_FIELDS, "diverged", "reasons"}
        assert all(type(d[f]) is float for f in METRIC_FIELDS)
        assert isinstance(d["reasons"], dict)
        assert math.isnan(d["time_saturated"])
        strict = json.dumps(m.as_dict(nan_to_none=True), allow_nan=False)
        assert json.loads(strict)["time_saturated"] is None

    def test_table(self):
        m = self.make()
        t = np.linspace(0.0, 1.0, 11)
        bad = step_metrics(t, np.full(11, np.nan), r_initial=0.0, r_final=1.0)
        txt = metrics_table({"pi": m, "aia-pi-long-name": bad})
        lines = txt.splitlines()
        assert len(lines) == 4
        assert lines[0].split() == ["name", *DEFAULT_TABLE_FIELDS]
        assert len({len(s) for s in lines[:2]}) == 1  # header and rule align
        assert lines[3].startswith("aia-pi-long-name")
        assert "nan" in lines[3]
        # right-aligned numeric columns end at the same offsets
        ends = [lines[0].index(f) + len(f) for f in DEFAULT_TABLE_FIELDS]
        for row in lines[2:]:
            for end in ends:
                assert row[end - 1] != " "
        txt = metrics_table({"x": bad}, fields=("diverged", "horizon"))
        assert txt.splitlines()[2].split() == ["x", "yes", "1"]

    def test_table_errors(self):
        m = self.make()
        with pytest.raises(ValueError, match="unknown field"):
            metrics_table({"a": m}, fields=("overshot",))
        with pytest.raises(TypeError, match="sequence of field names"):
            metrics_table({"a": m}, fields="overshoot")
        with pytest.raises(TypeError, match="expected StepMetrics"):
            metrics_table({"a": {"overshoot": 1.0}})  # type: ignore[dict-item]
        assert len(metrics_table({}).splitlines()) == 2


class TestValidation:
    t = np.linspace(0.0, 1.0, 11)
    y = np.linspace(0.0, 1.0, 11)

    def call(self, **kw):
        args = {"t": self.t, "y": self.y, "r_initial": 0.0, "r_final": 1.0}
        args.update(kw)
        return step_metrics(**args)

    def test_zero_step(self):
        with pytest.raises(ValueError, match="step size .* is zero"):
            self.call(r_initial=3.0, r_final=3.0)

    @pytest.mark.parametrize(
        ("kw", "match"),
        [
            ({"y": np.zeros(10)}, "y has 10 samples but t has 11"),
            ({"u": np.zeros(3)}, "u has 3 samples"),
            ({"r": np.zeros(3)}, "r has 3 samples"),
            ({"t": np.zeros((11, 1))}, "t must be 1-D"),
            ({"t": np.array([0.0]), "y": np.array([0.0])}, "at least 2 samples"),
            ({"t": np.r_[0.0, 0.2, 0.1, np.arange(3, 11) / 10]}, "strictly increasing"),
            ({"t": np.r_[np.nan, np.arange(1, 11) / 10]}, "t contains non-finite"),
            ({"r": np.full(11, np.nan)}, "r contains non-finite"),
            ({"r_final": np.inf}, "r_final must be finite"),
            ({"settle_band": 0.0}, "settle_band must be > 0"),
            ({"rise_limits": (0.9, 0.1)}, "0 <= lo < hi <= 1"),
            ({"ess_window": 5.0}, "ess_window must be in"),
            ({"ess_window": 0.0}, "ess_window must be in"),
            ({"u": np.zeros(11), "u_limits": (1.0, -1.0)}, "lo < hi"),
            ({"y_initial": 2.0}, "y_initial=2.0 is not on the r_initial side"),
        ],
    )
    def test_bad_inputs(self, kw, match):
        with pytest.raises(ValueError, match=match):
            self.call(**kw)

    def test_keyword_only(self):
        with pytest.raises(TypeError):
            step_metrics(self.t, self.y, 0.0, 1.0)  # type: ignore[misc]


def test_docstring_examples():
    import doctest

    import aiactl.metrics

    result = doctest.testmod(aiactl.metrics)
    assert result.attempted > 0 and result.failed == 0
