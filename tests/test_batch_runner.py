"""The PSO's evaluation path: BatchRunner against simulate_batch, tunings side by side against one by one."""

from __future__ import annotations

import numpy as np
import pytest

from aiactl import AIA, PI, PID, Sensor, Step, TransferFunction, ipa_paper, simulate_batch
from aiactl.errors import ConfigError
from aiactl.paper.table3 import setting_setup, tune_table3
from aiactl.simulate import BatchRunner
from aiactl.tune import Objective, PSOOptions, tune
from aiactl.tune import tuning as tuning_mod


def _same(a, b):
    assert sorted(a) == sorted(b)
    for k in a:
        assert np.array_equal(a[k], b[k], equal_nan=True), k


@pytest.mark.parametrize("precision", ["double", "float"])
@pytest.mark.parametrize("workers", [1, 2])
def test_runner_gives_the_summary_of_simulate_batch_bit_for_bit(precision, workers):
    slow = TransferFunction([1.0], [0.5, 1.5, 1.0])
    plants = [ipa_paper()] * 20 + [slow] * 20
    refs = [Step(final=100.0)] * 20 + [Step(initial=5.0, final=40.0, t_step=0.2)] * 20
    sensors = [Sensor(quantum=0.01)] * 40
    ctrls = [PI(kp=5 + i, ki=3.5) for i in range(20)] * 2
    run = BatchRunner(plants, refs, 2.0, 1e-3, n_runs=40, sensor=sensors, precision=precision, workers=workers)
    for k in range(2):  # the same runner, new controllers
        cs = [c if k == 0 else AIA(kp=c.kp, ki=c.ki, eta=0.01) for c in ctrls]
        want = simulate_batch(plants, cs, refs, 2.0, 1e-3, sensor=sensors, precision=precision, workers=workers)
        _same(run(cs), want.summary)


def test_runner_refuses_a_configuration_naming_the_run_and_the_tuner_falls_back():
    run = BatchRunner(ipa_paper(), 100.0, 1.0, n_runs=3)
    with pytest.raises(ConfigError, match="controllers: got 2 items for 3 runs"):
        run([PI(), PI()])
    obj = Objective("itae")
    scen = ((ipa_paper(), Step(initial=10.0, final=100.0)),)
    cfgs = [PI(kp=27, ki=3.5), PI(kp=27, ki=0.0), PI(kp=10, ki=1.0)]  # ki = 0 cannot start at rest at 10
    sim = {"t_end": 1.0, "dt": 1e-3, "substeps": 1, "sensor": None, "settle_band": 0.02,
           "diverge_limit": None, "precision": "double"}
    runner = BatchRunner(scen[0][0], scen[0][1], 1.0, 1e-3, n_runs=3)
    with pytest.raises(ConfigError):
        runner(cfgs)
    got = tuning_mod.evaluate_configs(cfgs, obj, scen, fallback=PI(), sim=sim, runner=runner)
    want = tuning_mod.evaluate_configs(cfgs, obj, scen, fallback=PI(), sim=sim)
    assert np.array_equal(got[0], want[0]) and np.array_equal(got[2], want[2]) and got[2].tolist() == [0, 1, 0]


def test_tune_through_the_runner_is_the_tune_of_simulate_batch(monkeypatch):
    def run():
        return tune(ipa_paper(), PID(), ["kp=0:200", "ki=0:50", "kd=0:10"], "itae",
                    scenarios=[(ipa_paper(), 100.0), (ipa_paper(), Step(final=50.0))], t_end=2.0,
                    options=PSOOptions(n_particles=8, n_iterations=6, seed=3))
    used = []
    orig = tuning_mod._SwarmCost._runner
    monkeypatch.setattr(tuning_mod._SwarmCost, "_runner", lambda self, n: used.append(orig(self, n)) or used[-1])
    fast = run()
    assert len(used) == 7 and all(isinstance(r, BatchRunner) for r in used)  # every swarm took the runner
    monkeypatch.setattr(tuning_mod._SwarmCost, "_runner", lambda self, n: None)  # the plain simulate_batch path
    plain = run()
    assert np.array_equal(fast.pso.history.costs, plain.pso.history.costs)
    assert np.array_equal(fast.pso.best_x, plain.pso.best_x) and fast.best_cost == plain.best_cost


def test_the_three_tunings_side_by_side_give_what_they_give_one_by_one():
    setup = setting_setup("hardware", quick=True)

    class Bar:
        def update(self, *a, **k):
            pass

        def close(self):
            pass

    together = tune_table3(setup, quick=True)
    alone = tune_table3(setup, quick=True, progress=lambda n, d: Bar())  # one after the other
    for label, res in together.items():
        assert np.array_equal(res.pso.history.costs, alone[label].pso.history.costs), label
        assert res.best_params == alone[label].best_params
