"""``outputs=``: the traces a run records, the same bits as a run that records all of them."""

from __future__ import annotations

import importlib

import numpy as np
import pytest

from aiactl import PI, NonlinearAIA, Step, ipa_paper, simulate, simulate_batch
from aiactl.errors import ConfigError
from aiactl._core import load

sim_mod = importlib.import_module("aiactl.simulate")

NL = NonlinearAIA(kp=27, ki=3.5, k_n=0.02, e_max=50, reading="signal")


@pytest.mark.parametrize("precision", ["double", "float"])
@pytest.mark.parametrize("outputs", [("y",), ("y", "u", "kp", "ki"), ("eta", "flags"), ()])
def test_one_run_records_the_traces_asked_for_with_the_bits_of_a_full_run(precision, outputs):
    full = simulate(ipa_paper(), NL, 100.0, 2.0, precision=precision)
    part = simulate(ipa_paper(), NL, 100.0, 2.0, precision=precision, outputs=list(reversed(outputs)))
    assert part.outputs == outputs  # in TRACE_NAMES order, whatever the order asked
    for k in outputs:
        assert np.array_equal(getattr(part, k), getattr(full, k))
    assert part.summary == full.summary
    assert np.array_equal(part.r, full.r)
    for k in sorted(set(sim_mod.TRACE_NAMES) - set(outputs)):
        with pytest.raises(ConfigError, match=f"'{k}' trace was not recorded"):
            getattr(part, k)


@pytest.mark.parametrize("workers", [1, 2])
def test_batch_records_only_the_traces_asked_for(workers):
    refs = [Step(final=50.0 + 10 * i) for i in range(40)]
    ctrls = [NL, PI(kp=27, ki=3.5)] * 20
    full = simulate_batch(ipa_paper(), ctrls, refs, 1.0, traces=True, workers=workers)
    part = simulate_batch(ipa_paper(), ctrls, refs, 1.0, outputs=["u", "flags"], workers=workers)
    assert part.outputs == ("u", "flags") and sorted(part.traces) == ["flags", "u"]
    for k in ("u", "flags"):
        assert np.array_equal(part.traces[k], full.traces[k])
    for k in full.summary:
        assert np.array_equal(part.summary[k], full.summary[k], equal_nan=True)
    with pytest.raises(KeyError, match="'y' trace was not recorded.*add 'y' to outputs="):
        part.traces["y"]
    one = part.response(3)
    assert one.outputs == ("u", "flags") and np.array_equal(one.u, full.response(3).u)
    with pytest.raises(ConfigError, match="'y' trace"):
        one.e


def test_fixed_point_runs_keep_their_bits_with_fewer_traces():
    full = simulate_batch(ipa_paper(), PI(kp=27, ki=3.5), [80.0, 100.0], 1.0, traces=True, fixed=True)
    part = simulate_batch(ipa_paper(), PI(kp=27, ki=3.5), [80.0, 100.0], 1.0, outputs=["y"], fixed=True)
    assert part.outputs == ("y",) and np.array_equal(part.traces["y"], full.traces["y"])


def test_a_bad_trace_name_is_refused_naming_it():
    with pytest.raises(ConfigError, match=r"unknown trace name\(s\) 'z', 'Y' in outputs; the traces are y, ym"):
        simulate(ipa_paper(), PI(), 100.0, 1.0, outputs=["y", "z", "Y"])
    with pytest.raises(ConfigError, match="outputs must be trace names"):
        simulate_batch(ipa_paper(), PI(), 100.0, 1.0, outputs=3)  # type: ignore[arg-type]
    assert simulate(ipa_paper(), PI(), 100.0, 1.0, outputs="u").outputs == ("u",)  # one name


def test_the_memory_estimate_and_the_csv_follow_the_outputs(tmp_path):
    core = load("double")
    all_ = sim_mod.memory_estimate(core, 100, 10_001, traces=True, shared_reference=True)
    two = sim_mod.memory_estimate(core, 100, 10_001, traces=True, shared_reference=True, outputs=["y", "u"])
    assert all_ - two == 100 * 10_001 * (6 * 8 + 4)  # six real traces and the flags fewer
    resp = simulate(ipa_paper(), PI(), 100.0, 0.01, outputs=["u", "y"])
    text = resp.to_csv(tmp_path / "run.csv").read_text().splitlines()
    assert text[0] == "t,r,y,u,e" and len(text) == 12
    m = simulate(ipa_paper(), PI(), 100.0, 2.0, outputs=["y"]).metrics()  # without u: no max |u|
    assert m.overshoot == simulate(ipa_paper(), PI(), 100.0, 2.0).metrics().overshoot
