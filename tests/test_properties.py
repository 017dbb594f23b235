"""Property tests (Hypothesis) of the Python API, and fuzzing of the TOML and CSV readers (issue 11).

Every property is one that any correct implementation satisfies: batch == single bit for bit for any
mix of runs, exact ZOH of a first-order plant, the reference's hold rule, the invariants of the step
metrics (scaling a step scales IAE, a mirrored step has the same overshoot, times never exceed the
horizon), the controller's output limits and eta(e) >= 1; readers fed random bytes raise only our own
error types.  Examples are derandomised (the same on every run, so CI is reproducible) and few enough
to keep the file at seconds.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from aiactl import AIA, PI, PID, NonlinearAIA, TransferFunction, ipa_paper, simulate, simulate_batch
from aiactl._toml import loads, read_toml
from aiactl.runfile import load_run_config
from aiactl.controllers import Controller
from aiactl.errors import ConfigError
from aiactl.ident import DataError, load_csv
from aiactl.metrics import step_metrics
from aiactl.references import ArrayReference, MultiStep, Ramp, Sine, Step, reference_from_toml
from aiactl.simulate import Sensor

SETTINGS = settings(derandomize=True, deadline=None, max_examples=25, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
FUZZ = settings(SETTINGS, max_examples=150)

finite = st.floats(allow_nan=False, allow_infinity=False)


def gain(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


# ------------------------------------------------------------------ strategies

@st.composite
def controllers(draw: st.DrawFn) -> object:
    kind = draw(st.sampled_from(["pi", "pid", "aia", "nonlinear_aia"]))
    kp, ki = draw(gain(0.1, 40.0)), draw(gain(0.1, 10.0))
    limits = draw(st.sampled_from([{}, {"u_min": -50.0, "u_max": 50.0}]))
    if kind == "pi":
        return PI(kp=kp, ki=ki, **limits)
    if kind == "pid":
        return PID(kp=kp, ki=ki, kd=draw(gain(0.0, 1.0)), **limits)
    reading = draw(st.sampled_from(["branch", "signal"]))
    if kind == "aia":
        return AIA(kp=kp, ki=ki, eta=draw(gain(0.0, 0.05)), reading=reading, **limits)
    return NonlinearAIA(kp=kp, ki=ki, k_n=draw(gain(0.0, 0.2)), e_max=draw(gain(0.5, 20.0)), reading=reading,
                        **limits)


@st.composite
def plants(draw: st.DrawFn) -> object:
    kind = draw(st.sampled_from(["ipa", "first", "second"]))
    if kind == "ipa":
        return ipa_paper()
    if kind == "first":
        a = draw(gain(0.1, 20.0))
        return TransferFunction([draw(gain(0.1, 5.0)) * a], [1.0, a])
    wn, zeta = draw(gain(0.5, 10.0)), draw(gain(0.1, 2.0))
    return TransferFunction([wn * wn], [1.0, 2 * zeta * wn, wn * wn])


@st.composite
def references(draw: st.DrawFn) -> object:
    kind = draw(st.sampled_from(["step", "step", "multistep", "ramp", "sine", "array"]))
    final = draw(gain(-200.0, 200.0).filter(lambda v: abs(v) > 1e-3))
    if kind == "step":
        return Step(final=final, t_step=draw(st.sampled_from([0.0, 0.1])))
    if kind == "multistep":
        return MultiStep((0.0, 0.2), (final, -final / 2))
    if kind == "ramp":
        return Ramp(slope=final)
    if kind == "sine":
        return Sine(amplitude=final, frequency=draw(gain(0.5, 5.0)))
    n = draw(st.integers(2, 6))
    return ArrayReference(np.linspace(0.0, 0.4, n), np.array(draw(st.lists(gain(-100, 100), min_size=n, max_size=n))))


sensors = st.builds(Sensor, quantum=st.sampled_from([0.0, 0.01]), noise_std=st.sampled_from([0.0, 0.05]),
                    seed=st.integers(0, 2**32), delay=st.integers(0, 3))


# ------------------------------------------------------------------ batch == single

@SETTINGS
@given(runs=st.lists(st.tuples(plants(), controllers(), references(), sensors), min_size=1, max_size=20),
       precision=st.sampled_from(["double", "float"]))
def test_batch_equals_single_for_any_mix_of_runs(runs, precision):
    t_end, dt = 0.5, 1e-3
    pl, cs, rs, ss = (list(x) for x in zip(*runs))
    batch = simulate_batch(pl, cs, rs, t_end, dt, sensor=ss, precision=precision, traces=True, hunting=True)
    for i, (p, c, r, s) in enumerate(runs):
        one = simulate(p, c, r, t_end, dt, sensor=s, precision=precision)
        got = batch.response(i)
        for f in ("y", "ym", "u", "kp", "ki", "kd", "eta", "i_term", "flags"):
            np.testing.assert_array_equal(getattr(got, f), getattr(one, f), err_msg=f"run {i} {f}")
        for k, v in one.summary.items():
            np.testing.assert_equal(batch.summary[k][i], v, err_msg=f"run {i} {k}")


# ------------------------------------------------------------------ plants and references

@SETTINGS
@given(a=gain(0.01, 50.0), b=gain(-10.0, 10.0).filter(lambda v: abs(v) > 1e-6), h=gain(1e-5, 0.5))
def test_first_order_zoh_is_exact(a, b, h):
    """b/(s + a) held over h: x+ = e^(-a h) x + (1 - e^(-a h)) b/a u (in the realisation's scaling)."""
    Ad, Bd, C, D = TransferFunction([b], [1.0, a]).discretize(h)
    assert Ad[0, 0] == pytest.approx(math.exp(-a * h), rel=1e-12)
    assert float(C[0] * Bd[0]) == pytest.approx(-b * math.expm1(-a * h) / a, rel=1e-10)
    assert D == 0.0


@SETTINGS
@given(ks=st.lists(st.integers(0, 10_000), min_size=1, max_size=8, unique=True), data=st.data())
def test_array_reference_holds_each_sample(ks, data):
    t = np.sort(np.array(ks)) * 1e-3  # sample times on a ms grid (the hold rule's tolerance is 1e-12 s)
    r = np.array(data.draw(st.lists(gain(-1e3, 1e3), min_size=t.size, max_size=t.size)))
    ref = ArrayReference(t, r)
    np.testing.assert_array_equal(ref.values(t), r)  # at each sample time: that sample
    mid = (t[:-1] + t[1:]) / 2
    np.testing.assert_array_equal(ref.values(mid), r[:-1])  # between samples: the previous one (ZOH)


@SETTINGS
@given(initial=gain(-100, 100), final=gain(-100, 100), t_step=gain(0.0, 1.0))
def test_step_reference_values(initial, final, t_step):
    if final == initial:
        with pytest.raises(ConfigError, match="final != initial"):
            Step(final=final, initial=initial)
        return
    ref = Step(final=final, initial=initial, t_step=t_step)
    t = np.linspace(0.0, 2.0, 201)
    v = ref.values(t)
    assert np.all(v[t < t_step - 1e-9] == initial) and np.all(v[t > t_step + 1e-9] == final)
    assert reference_from_toml({"type": "step", "final": final, "initial": initial, "t_step": t_step}) == ref


# ------------------------------------------------------------------ controllers

@SETTINGS
@given(cfg=controllers(), stream=st.lists(st.tuples(st.one_of(finite, st.just(math.nan), st.just(math.inf)),
                                                    st.one_of(finite, st.just(math.nan), st.just(-math.inf))),
                                          min_size=1, max_size=40))
def test_controller_output_respects_its_limits_on_any_input(cfg, stream):
    """Any (r, y) stream -- NaN, infinities, huge values included -- gives a u within [u_min, u_max]
    (or NaN-free held output without limits), and never poisons the state."""
    c = Controller(cfg, 0.01)
    for r, y in stream:
        u = c.step(r, y)
        assert not math.isnan(u)
        assert cfg.u_min <= u <= cfg.u_max
    kp, ki, kd = c.gains
    assert not any(math.isnan(g) for g in (kp, ki, kd))


@SETTINGS
@given(k_n=gain(0.0, 1.0), e_max=gain(0.01, 100.0), e=st.lists(gain(-1e6, 1e6), min_size=1, max_size=20))
def test_nonlinear_eta_is_at_least_one_and_even(k_n, e_max, e):
    c = NonlinearAIA(k_n=k_n, e_max=e_max)
    x = np.array(e)
    eta = c.eta_of(x)
    assert np.all(eta >= 1.0) and np.all(eta <= math.cosh(k_n * e_max) * (1 + 1e-15))
    np.testing.assert_array_equal(eta, c.eta_of(-x))


# ------------------------------------------------------------------ metrics invariants

@st.composite
def responses(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray, float]:
    n = draw(st.integers(5, 60))
    t = np.cumsum(np.array(draw(st.lists(gain(1e-3, 1.0), min_size=n, max_size=n))))
    t -= t[0]
    y = np.array(draw(st.lists(gain(-3.0, 3.0), min_size=n, max_size=n)))
    return t, y, draw(gain(0.2, 5.0))


@SETTINGS
@given(resp=responses(), scale=gain(0.01, 1e4))
def test_metrics_scale_with_the_step_and_ignore_its_sign(resp, scale):
    t, y, final = resp
    base = step_metrics(t, y * final, r_initial=0.0, r_final=final)
    big = step_metrics(t, y * final * scale, r_initial=0.0, r_final=final * scale)
    mirror = step_metrics(t, -y * final, r_initial=0.0, r_final=-final)
    assert big.iae == pytest.approx(scale * base.iae, rel=1e-9)
    assert big.itae == pytest.approx(scale * base.itae, rel=1e-9)
    for f in ("overshoot", "undershoot", "settling_time", "rise_time", "iae", "ise", "itae", "peak_time"):
        np.testing.assert_allclose(getattr(mirror, f), getattr(base, f), rtol=1e-12, atol=1e-12, err_msg=f)
        np.testing.assert_allclose(getattr(big, f) / (scale ** 2 if f in ("ise",) else scale if f in
                                   ("iae", "itae") else 1.0), getattr(base, f), rtol=1e-9, atol=1e-12, err_msg=f)


@SETTINGS
@given(resp=responses(), band=gain(0.001, 0.5))
def test_times_never_exceed_the_horizon(resp, band):
    t, y, final = resp
    m = step_metrics(t, y * final, r_initial=0.0, r_final=final, settle_band=band)
    for f in ("settling_time", "rise_time", "peak_time"):
        v = getattr(m, f)
        assert math.isnan(v) or 0.0 <= v <= m.horizon, (f, v, m.horizon)
    assert m.overshoot >= 0.0 or math.isnan(m.overshoot)


@SETTINGS
@given(step=gain(1.0, 200.0), scale=gain(0.1, 10.0), kp=gain(1.0, 40.0), ki=gain(0.1, 10.0))
def test_linear_loop_iae_scales_with_the_step(step, scale, kp, ki):
    """A linear plant under a linear PI (no limits): the response scales with the step; mirrored, same overshoot."""
    G, c = ipa_paper(), PI(kp=kp, ki=ki)
    a = simulate(G, c, step, 2.0, 1e-3).metrics()
    b = simulate(G, c, step * scale, 2.0, 1e-3).metrics()
    m = simulate(G, c, -step, 2.0, 1e-3).metrics()
    assert b.iae == pytest.approx(scale * a.iae, rel=1e-9)
    assert m.overshoot == pytest.approx(a.overshoot, rel=1e-9, abs=1e-9)
    assert a.settling_time <= a.horizon or math.isnan(a.settling_time)


# ------------------------------------------------------------------ readers: only our own errors

@FUZZ
@given(text=st.text(max_size=300))
def test_toml_text_gives_a_table_or_our_error(text):
    try:
        doc = loads(text, "fuzz.toml")
    except ConfigError:
        return
    assert isinstance(doc, dict)


toml_values = st.recursive(
    st.one_of(st.integers(-(2**70), 2**70), st.floats(), st.text(max_size=8), st.booleans()),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text("abkpt_", min_size=1, max_size=4), inner,
                                                                 max_size=4),
    max_leaves=12)
run_tables = st.dictionaries(
    st.sampled_from(["controller", "plant", "reference", "sensor", "simulation", "tune", "other"]),
    st.dictionaries(st.sampled_from(["type", "kind", "kp", "ki", "num", "den", "final", "t", "r", "path", "dt",
                                     "t_end", "substeps", "quantum", "delay", "seed", "precision", "preset"]),
                    toml_values, max_size=5),
    max_size=4)


@FUZZ
@given(doc=run_tables)
def test_run_config_from_any_document_gives_a_config_or_our_error(doc, tmp_path_factory):
    from aiactl._toml import dumps
    try:
        text = dumps(doc)
    except TypeError:
        return  # not writable as TOML (None inside a list): not an input a file can hold
    p = tmp_path_factory.mktemp("fuzz") / "c.toml"
    p.write_text(text, encoding="utf-8")
    try:
        load_run_config(p)
    except ConfigError:
        pass


@FUZZ
@given(data=st.binary(max_size=400))
def test_toml_bytes_give_a_table_or_our_error(data, tmp_path_factory):
    p = tmp_path_factory.mktemp("fuzz") / "b.toml"
    p.write_bytes(data)
    try:
        read_toml(p)
    except ConfigError:
        pass


csv_text = st.one_of(
    st.text(max_size=300),
    st.lists(st.lists(st.one_of(st.sampled_from(["t", "r", "u", "y", "nan", "inf", "", '"', "1e400", "-0"]),
                                finite.map(repr)), max_size=4), max_size=10).map(
        lambda rows: "\n".join(",".join(r) for r in rows)))


@FUZZ
@given(text=csv_text)
def test_csv_readers_give_data_or_our_error(text, tmp_path_factory):
    p = tmp_path_factory.mktemp("fuzz") / "d.csv"
    p.write_text(text, encoding="utf-8")
    try:
        ref = ArrayReference.from_csv(p)
        assert np.all(np.isfinite(ref.r)) and np.all(np.diff(ref.t) > 0)
    except ConfigError:
        pass
    try:
        load_csv(p)
    except DataError:
        pass
