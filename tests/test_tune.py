"""aiactl.tune.tune, the `aiactl tune` verb and Table 3 (aiactl.paper.table3).

The PSO core itself is tested in tests/test_pso.py.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math

import numpy as np
import pytest

import importlib
from aiactl import AIA, PI, PID, NonlinearAIA, Sensor, ipa_paper
from aiactl.cli import main
from aiactl.errors import ConfigError
from aiactl.simulate import simulate_batch
from aiactl.tune import (
    DEFAULT_PARAMS,
    Objective,
    PSOOptions,
    default_space,
    summary_with_diverged,
    tune,
)
from aiactl.paper.numbers import PAPER_OS_REDUCTION, PAPER_TABLE3
from aiactl.paper.table3 import format_table3, nonl_row, os_reduction_verdicts, table3, table3_rows
from aiactl.runfile import load_run_config

T_SHORT = 2.0  # s: short horizon that keeps the plant-level tests fast
DT = 1e-3


def itae_of(configs, t_end=T_SHORT, dt=DT, plant=None):
    res = simulate_batch(plant or ipa_paper(), list(configs), 100.0, t_end, dt)
    return Objective("itae").evaluate(summary_with_diverged(res.summary))


# ------------------------------------------------------------ optimality


def test_pso_pi_matches_dense_grid_and_differential_evolution():
    scipy_opt = pytest.importorskip("scipy.optimize")
    base = PI()
    # dense 60 x 60 grid over the same bounds, one batch
    K, I = np.meshgrid(np.linspace(0, 200, 60), np.linspace(0, 50, 60), indexing="ij")
    grid = [dataclasses.replace(base, kp=float(a), ki=float(b)) for a, b in zip(K.ravel(), I.ravel())]
    grid_best = float(itae_of(grid).min())

    res = tune(ipa_paper(), base, ["kp=0:200", "ki=0:50"], Objective("itae"), t_end=T_SHORT, dt=DT,
               options=PSOOptions(n_particles=30, n_iterations=100), seed=1)
    assert res.n_evaluations == 3030
    assert res.best_cost <= 1.01 * grid_best
    assert res.best_cost <= grid_best  # in fact better: the grid's ki step is 0.85

    # DE with the same budget: 30 members (popsize 15 x 2 dims), 100 generations, no polish
    n_eval = [0]

    def f(Xt):  # vectorized=True: Xt has shape (n_dims, S)
        X = np.atleast_2d(np.asarray(Xt).T)
        n_eval[0] += X.shape[0]
        return itae_of([dataclasses.replace(base, kp=float(a), ki=float(b)) for a, b in X])

    de = scipy_opt.differential_evolution(f, [(0, 200), (0, 50)], popsize=15, maxiter=100, tol=0,
                                          polish=False, seed=1, vectorized=True,
                                          updating="deferred")
    assert n_eval[0] == res.n_evaluations
    # both find kp = 200 (the bound) and ki ~ 38.67; equal to ~1e-11 relative
    assert res.best_cost <= de.fun * (1 + 1e-9)
    assert res.best_params["kp"] == 200.0


def test_each_iteration_is_one_simulate_batch_call(monkeypatch):
    calls = []
    tuning = importlib.import_module("aiactl.tune.tuning")  # aiactl.tune.tune is the function
    real = tuning.simulate_batch

    def counting(plants, controllers, *a, **k):
        calls.append(len(controllers))
        return real(plants, controllers, *a, **k)

    monkeypatch.setattr(tuning, "simulate_batch", counting)  # the name tune() calls
    runner_run = tuning.BatchRunner._run

    def counting_runner(self, cfg_rows, cfg_index, ki):  # the swarms go through a BatchRunner (the same batch)
        calls.append(len(ki))
        return runner_run(self, cfg_rows, cfg_index, ki)

    monkeypatch.setattr(tuning.BatchRunner, "_run", counting_runner)
    opts = PSOOptions(n_particles=12, n_iterations=5)
    res = tune(ipa_paper(), PI(), ["kp=0:200", "ki=0:50"], "itae", t_end=0.5, options=opts, seed=3)
    # initial swarm + 5 iterations, one call each with the whole swarm, then one call
    # for the best and the starting configuration
    assert calls == [12] * 6 + [2]
    assert res.n_evaluations == 72 and res.build_time >= 0 and res.sim_time > 0


# ------------------------------------------------------ unstable particles


def test_swarm_with_unstable_particles_finishes_and_reports_them(tmp_path):
    # negative gains destabilise the loop: a large part of the initial swarm diverges
    opts = PSOOptions(n_particles=20, n_iterations=15)
    res = tune(ipa_paper(), PI(), ["kp=-200:200", "ki=-50:50"], Objective("itae"), t_end=T_SHORT,
               options=opts, seed=5)
    worst = res.objective.worst_cost
    frac0 = res.n_diverged[0] / opts.n_particles
    assert 0.3 <= frac0 <= 0.9
    assert res.n_worst[0] == res.n_diverged[0]
    assert np.count_nonzero(res.pso.history.costs[0] == worst) == res.n_diverged[0]
    assert np.all(np.isfinite(res.pso.history.costs))
    assert res.best_cost < 1.0 and res.best_params["kp"] > 0 and res.best_params["ki"] > 0
    assert res.best_summary["diverged"] is False
    assert res.as_dict()["n_diverged"] == int(res.n_diverged.sum()) > 0
    path = res.history_csv(tmp_path / "h.csv")
    with open(path) as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == opts.n_iterations + 1
    assert [int(r["n_diverged"]) for r in rows] == list(res.n_diverged)


def test_rejected_configurations_get_the_worst_cost():
    # eta < 0 is refused by the controller's validation: such particles are not simulated
    res = tune(ipa_paper(), AIA(), ["eta=-0.05:0.05"], "itae", t_end=0.5,
               options=PSOOptions(n_particles=10, n_iterations=3), seed=2)
    assert res.n_worst[0] > 0 and res.n_diverged.sum() == 0
    assert 0 <= res.best_params["eta"] <= 0.05
    assert res.best_cost < res.objective.worst_cost
    # nothing valid at all: a clear error, not a traceback from deep inside
    with pytest.raises(ValueError, match="no valid configuration was found.*narrow the bounds"):
        tune(ipa_paper(), AIA(), ["eta=-1:-0.5"], "itae", t_end=0.5,
             options=PSOOptions(n_particles=4, n_iterations=1), seed=2)


# -------------------------------------------------------------- round trip


def test_toml_round_trips_through_aiactl_simulate_to_the_same_cost(tmp_path, capsys):
    sensor = Sensor(quantum=0.01, noise_std=0.005, seed=11)
    base = PID(kp=27, ki=3.5, u_min=-100, u_max=100, antiwindup="conditional")
    obj = Objective("gaing", final_scale=100.0, t_unsettled=3.0, max_overshoot=5.0)
    res = tune(ipa_paper(), base, ["kp=0:200", "ki=0:50", "kd=0:5"], obj, t_end=3.0, dt=0.01,
               sensor=sensor, options=PSOOptions(n_particles=10, n_iterations=8), seed=4)
    path = res.write_toml(tmp_path / "best.toml")
    text = path.read_text()
    assert text.startswith("# aiactl") and "objective: gaing" in text and "seed: 4" in text
    assert "[tune]" in text and "[tune.params]" in text
    cfg = load_run_config(path)
    assert cfg["controller"] == res.best and cfg["sensor"] == sensor
    code = main(["simulate", "--config", str(path), "--json"])
    out = capsys.readouterr().out
    assert code == 0
    summary = summary_with_diverged(json.loads(out)["summary"])
    assert obj.evaluate(summary)[0] == res.best_cost
    # `aiactl run` accepts the same file unchanged
    code = main(["run", str(path), "--json"])
    out = capsys.readouterr().out
    assert code == 0
    assert obj.evaluate(summary_with_diverged(json.loads(out)["summary"]))[0] == res.best_cost


def test_same_seed_gives_bit_for_bit_the_same_result():
    args = (ipa_paper(), AIA(kp=27, ki=3.5, reading="branch"), ["eta=1e-4:10:log", "kp=1:60"],
            "itae")
    kw = dict(t_end=1.0, options=PSOOptions(n_particles=10, n_iterations=10))
    a = tune(*args, seed=123, **kw)
    b = tune(*args, seed=123, **kw)
    c = tune(*args, seed=124, **kw)
    assert a.best == b.best and a.best_cost == b.best_cost
    assert np.array_equal(a.pso.history.costs, b.pso.history.costs)
    assert np.array_equal(a.pso.history.best_x, b.pso.history.best_x)
    assert np.array_equal(a.n_diverged, b.n_diverged)
    def without_wall_time(res: object) -> list[str]:
        # the lines that state the wall time (the cost comment's tail, wall_time_s) are the only ones
        # allowed to differ; dropping them, not their digits, keeps e.g. "0.0095" of another field
        # intact when a run takes 0.009 s
        head = res.to_toml().split("\n[tune.result]")[0]  # type: ignore[attr-defined]
        return [ln for ln in head.split("\n") if not ln.startswith(("# cost:", "wall_time_s"))]

    assert without_wall_time(a) == without_wall_time(b)
    assert not np.array_equal(a.pso.history.costs, c.pso.history.costs)
    # no seed: one is drawn and recorded, so the run can be repeated
    d = tune(*args, **kw)
    assert isinstance(d.seed, int)
    e = tune(*args, seed=d.seed, **kw)
    assert np.array_equal(d.pso.history.costs, e.pso.history.costs)


def test_scenarios_worst_case_is_the_maximum_over_scenarios():
    plant = ipa_paper()
    scen = [(plant, 100.0), (plant, 20.0)]
    res = tune(plant, PI(), ["kp=0:200", "ki=0:50"], "iae", t_end=1.0, scenarios=scen,
               combine="worst", options=PSOOptions(n_particles=8, n_iterations=4), seed=1)
    assert res.n_runs == 2 * res.n_evaluations
    costs = [Objective("iae").evaluate(summary_with_diverged(
        simulate_batch(plant, [res.best], r, 1.0, DT).summary))[0] for _, r in scen]
    assert res.best_cost == max(costs)


def test_default_spaces_and_bad_names():
    for ctrl in (PI(), PID(), AIA(), NonlinearAIA()):
        assert default_space(ctrl).names == tuple(s.split("=")[0] for s in DEFAULT_PARAMS[ctrl.TYPE])
    with pytest.raises(ValueError, match="tunable fields: kp, ki"):
        tune(ipa_paper(), PI(), ["eta=0:1"], "itae", t_end=0.1)


# ----------------------------------------------------------------------- CLI


def test_cli_tune_writes_all_files(tmp_path, capsys):
    out = tmp_path / "t"
    code = main(["tune", "--plant", "ipa-paper", "--type", "pi", "--param", "kp=0:200",
                 "--param", "ki=0:50", "--objective", "itae", "--particles", "6",
                 "--iterations", "4", "--pso-seed", "9", "--t-end", "1", "--out", str(out)])
    text = capsys.readouterr().out
    assert code == 0
    assert "tune: pi on ipa-paper" in text and "cost" in text and "wrote" in text
    for f in ("best.toml", "history.csv", "convergence.png", "response.png", "result.json"):
        assert (out / f).stat().st_size > 0, f
    payload = json.loads((out / "result.json").read_text())
    assert payload["seed"] == 9 and payload["n_evaluations"] == 30
    assert load_run_config(out / "best.toml")["controller"].kp == payload["best"]["kp"]
    # best.toml is accepted unchanged by simulate, and by tune again (its [tune] table
    # supplies bounds, objective and seed)
    assert main(["simulate", "--config", str(out / "best.toml")]) == 0
    capsys.readouterr()
    assert main(["tune", "--config", str(out / "best.toml"), "--json"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["seed"] == 9 and again["params"] == payload["params"]
    assert again["best_cost"] == payload["best_cost"]


def test_unmet_constraint_and_start_outside_bounds_are_reported(capsys):
    """The constraints are penalties: a result that breaks one says so (API, JSON, CLI warning), and a
    start outside the bounds is named; a result that meets its constraint says nothing."""
    obj = Objective("itae", max_overshoot=2.0, max_abs_u=50.0)
    assert obj.violations({"overshoot": 2.0, "max_abs_u": 50.0}) == []
    assert obj.violations({"overshoot": 2.5, "max_abs_u": 10.0}) == ["overshoot 2.5 % > max_overshoot 2 %"]
    assert obj.violations({"overshoot": math.nan, "max_abs_u": 60.0})[0].startswith("overshoot is undefined")
    assert len(obj.violations({"overshoot": math.nan, "max_abs_u": 60.0})) == 2
    res = tune(ipa_paper(), PI(kp=27.0, ki=3.5), ["kp=0:20", "ki=0:5"], Objective("itae", max_overshoot=1e-3),
               t_end=1.0, dt=DT, options=PSOOptions(n_particles=4, n_iterations=2, seed=1))
    os_best = res.best_summary["overshoot"]
    assert (res.violations != []) == (not os_best <= 1e-3)
    assert res.start_outside_bounds == ["kp"]
    d = res.as_dict()
    assert d["constraints_met"] is (not res.violations) and d["start_outside_bounds"] == ["kp"]
    code = main(["tune", "--plant", "ipa-paper", "--type", "pi", "--param", "kp=0:20", "--param", "ki=0:5",
                 "--objective", "itae", "--max-overshoot", "1e-3", "--particles", "4", "--iterations", "2",
                 "--pso-seed", "1", "--t-end", "1"])
    err = capsys.readouterr().err
    assert code == 0
    assert ("does not meet its constraints" in err) == bool(res.violations)
    assert "start value of kp (27) lies outside its bounds 0 .. 20" in err
    code = main(["tune", "--plant", "ipa-paper", "--type", "pi", "--kp", "10", "--param", "kp=0:20",
                 "--param", "ki=0:5", "--objective", "itae", "--particles", "4", "--iterations", "2",
                 "--pso-seed", "1", "--t-end", "1"])
    err = capsys.readouterr().err
    assert code == 0 and "constraints" not in err and "outside its bounds" not in err


@pytest.mark.parametrize("param,pattern", [
    ("kp=0:abc", r"HIGH 'abc' is not a number; accepted syntax: NAME=LOW:HIGH"),
    ("kp", r"missing 'NAME='"),
    ("kp=5:1", r"low \(5\) must be smaller than high"),
    ("eta=0:1:log", r"needs low > 0"),
    ("kq=0:1", r"no numeric field\(s\) \['kq'\]; tunable fields: kp, ki"),
])
def test_cli_bad_param_exits_2_with_a_clear_message(param, pattern, capsys):
    import re

    code = main(["tune", "--param", param, "--iterations", "1", "--particles", "2"])
    err = capsys.readouterr().err
    assert code == 2
    assert "Traceback" not in err and re.search(pattern, err), err


def test_cli_bad_options_exit_2(capsys):
    assert main(["tune", "--particles", "1"]) == 2
    assert "n_particles must be an integer >= 2" in capsys.readouterr().err
    assert main(["tune", "--max-u", "-1"]) == 2
    assert "max_abs_u" in capsys.readouterr().err


# --------------------------------------------------------------- Table 3


@pytest.mark.parametrize("setting", ["paper", "hardware"])
def test_table3_quick(setting):
    rows = table3(setting, quick=True)
    assert [r["controller"] for r in rows] == ["PSO PI", "PSO PID", "PSO AIA"]
    for r in rows:
        for k in ("Ts", "OS", "Ess", "ITAE"):
            assert k in r
        assert math.isfinite(r["OS"]) and math.isfinite(r["ITAE"])
        assert r["objective"] == "itae" and r["seed"] == 1
        assert r["paper"] == PAPER_TABLE3[r["controller"]]
        assert set(r["tuned"]) == set(r["bounds"]) and isinstance(r["params"], str)
        assert (r["label"], r["ts"], r["os"], r["ess"]) == (r["controller"], r["Ts"], r["OS"],
                                                          r["Ess"])
        assert r["tune"]["particles"] == 10 and r["tune"]["iterations"] == 10
    assert rows[2]["tuned"].keys() == {"eta"}
    assert rows[2]["config"]["reading"] == "branch" and rows[2]["config"]["kp"] == 27.0
    if setting == "paper":
        assert rows[0]["tune"]["dt"] == 1e-3 and rows[0]["evaluation"]["dt"] == 1e-4
        assert rows[0]["config"]["u_max"] == math.inf
        # the AIA's eta optimum at the 1 ms tuning step rings; at 0.1 ms it does not
        assert rows[2]["at_tune_dt"]["OS"] > 2.0 > rows[2]["OS"]
    else:
        assert rows[0]["evaluation"]["dt"] == 0.01 and rows[0]["config"]["u_max"] == 100.0
    nl = nonl_row(setting, quick=True)
    verdicts = os_reduction_verdicts(rows, nl)
    assert [v["versus"] for v in verdicts] == list(PAPER_OS_REDUCTION)
    for v in verdicts:
        assert v["verdict"] in ("reproduced", "partly", "not reproduced") and v["reason"]
        assert v["paper"] == PAPER_OS_REDUCTION[v["versus"]]
    assert "PSO PI" in format_table3(rows, nl)


def test_table3_verdict_rules():
    def row(name, os_):
        return {"controller": name, "OS": os_}

    nl = {"controller": "NonL AIA", "OS": 0.28}
    v = os_reduction_verdicts([row("PSO PI", 20.0), row("PSO PID", 3.0), row("PSO AIA", 0.1)], nl)
    assert [x["verdict"] for x in v] == ["reproduced", "partly", "not reproduced"]
    assert v[0]["ours"] == pytest.approx(19.72)
    v = os_reduction_verdicts([row("PSO PI", 0.3)], nl)
    assert v[0]["verdict"] == "not reproduced" and "negligible" in v[0]["reason"]
    assert v[1]["verdict"] == "not reproduced" and "no PSO PID row" in v[1]["reason"]


def test_reproduction_hook_takes_the_set_up_from_the_experiment():
    from types import SimpleNamespace

    from aiactl.references import Step

    lim = dict(u_min=-100.0, u_max=100.0, antiwindup="conditional")
    entries = [SimpleNamespace(label=lab, config=c) for lab, c in (
        ("PID", PID(kp=27, ki=3.5, kd=0.01, **lim)), ("PI", PI(kp=27, ki=3.5, **lim)),
        ("AIA PI", AIA(kp=27, ki=3.5, eta=0.01, **lim)),
        ("NonL AIA PI", NonlinearAIA(kp=27, ki=3.5, k_n=0.02, e_max=50, **lim)))]
    exp = SimpleNamespace(
        name="t", setting="hardware", source="t.toml", dt=0.01, t_end=3.0, substeps=1,
        settle_band=0.02, diverge_limit=1e4, precision="double", ess="final", ess_window=0.3,
        plant=ipa_paper(), reference=Step(final=100.0), sensor=Sensor(quantum=0.01),
        controllers=entries, plant_name=lambda: "ipa-paper")
    rows = table3_rows(exp, quick=True)
    assert [r["label"] for r in rows] == ["PSO PI", "PSO PID", "PSO AIA"]
    assert all(r["config"]["u_max"] == 100.0 for r in rows)
    assert rows[1]["config"]["kd"] != 0.01 and rows[0]["evaluation"] == {
        "dt": 0.01, "t_end": 3.0, "metrics": "aiactl.metrics.step_metrics", "ess": "final"}
    assert all(isinstance(r[k], float) for r in rows for k in ("ts", "os", "ess"))
    assert table3_rows(SimpleNamespace(setting="physics"), quick=True) is None


def test_the_threads_of_the_batches_change_nothing_and_a_bad_count_is_refused():
    # workers=1 keeps each swarm's batch on the calling thread, 2 splits it (a 24-run swarm:
    # two kernel blocks); every run gives the same bits in any split, so the whole result does
    args = (ipa_paper(), PI(u_min=-100, u_max=100), ["kp=0:200", "ki=0:50"], "itae")
    kw = dict(t_end=1.0, options=PSOOptions(n_particles=24, n_iterations=4), seed=5)
    one, two = tune(*args, workers=1, **kw), tune(*args, workers=2, **kw)
    assert np.array_equal(one.pso.history.costs, two.pso.history.costs)
    assert one.best == two.best and "workers" not in one.simulation
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ConfigError, match="workers must be an integer >= 1"):
            tune(*args, workers=bad, **kw)
