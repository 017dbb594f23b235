"""Tests of aiactl.tune: PSO, search spaces and objectives."""

from __future__ import annotations

import csv
import dataclasses
import math

import numpy as np
import pytest

from aiactl.tune import (
    Objective,
    ParamSpec,
    PSOOptions,
    SearchSpace,
    combine,
    from_toml_table,
    numeric_fields,
    parse_param,
    pso_minimize,
    stack_summaries,
)

SHIFT = np.array([1.5, -2.25, 0.7, 3.1, -0.4])


def rosenbrock(X: np.ndarray) -> np.ndarray:
    return 100.0 * (X[:, 1] - X[:, 0] ** 2) ** 2 + (1.0 - X[:, 0]) ** 2


class Counter:
    """Wraps f_batch, counts calls and records every swarm it sees."""

    def __init__(self, f):
        self.f = f
        self.calls = 0
        self.swarms: list[np.ndarray] = []

    def __call__(self, X):
        self.calls += 1
        self.swarms.append(np.array(X))
        return self.f(X)


# ---------------------------------------------------------------- PSO: accuracy
@pytest.mark.parametrize("variant", ["constriction", "inertia"])
@pytest.mark.parametrize("dims", [2, 5])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_shifted_quadratic(variant, dims, seed):
    c = SHIFT[:dims]
    res = pso_minimize(
        lambda X: ((X - c) ** 2).sum(axis=1),
        -5 * np.ones(dims),
        5 * np.ones(dims),
        PSOOptions(variant=variant),
        rng=seed,
    )
    # 30 particles x 100 iterations: observed max error over 50 seeds was
    # 1.5e-5 (2-D) and 1.4e-3 (5-D, inertia).  Tolerance 1e-2.
    assert np.max(np.abs(res.best_x - c)) < 1e-2
    assert res.best_cost < 1e-3
    assert res.best_x.shape == (dims,)


@pytest.mark.parametrize("seed", [0, 1, 2, 3, 4])
def test_rosenbrock(seed):
    res = pso_minimize(rosenbrock, [-5, -5], [5, 5], PSOOptions(seed=seed))
    # Observed max |x - 1| over 100 seeds: 0.034.  Tolerance 0.05.
    assert np.max(np.abs(res.best_x - 1.0)) < 0.05
    assert res.best_cost < 1e-3
    assert res.n_evaluations == 30 * 101
    assert not res.stopped_early and res.stop_reason == "max_iterations"


def test_compare_with_differential_evolution():
    """Equal budget (3030 evaluations) on 2-D Rosenbrock.

    DE (scipy best1bin, polish off) is far more precise here (~1e-23 vs
    ~1e-6 median), so the documented claim is only: PSO's best cost is
    within an absolute margin of 1e-3 of DE's.
    """
    from scipy.optimize import differential_evolution

    margin = 1e-3
    for seed in range(3):
        de = differential_evolution(
            lambda x: float(rosenbrock(x[None, :])[0]),
            [(-5, 5), (-5, 5)],
            popsize=15,  # 15 * 2 dims = 30 members
            maxiter=100,
            tol=0,
            atol=0,
            polish=False,
            init="random",
            seed=seed,
        )
        pso = pso_minimize(rosenbrock, [-5, -5], [5, 5], PSOOptions(seed=seed))
        assert pso.n_evaluations == de.nfev == 3030
        assert pso.best_cost <= de.fun + margin


# ---------------------------------------------------------------- determinism
def _assert_same(a, b):
    assert a.best_cost == b.best_cost
    np.testing.assert_array_equal(a.best_x, b.best_x)
    for f in dataclasses.fields(a.history):
        np.testing.assert_array_equal(getattr(a.history, f.name), getattr(b.history, f.name))


def test_same_seed_bit_identical():
    opts = PSOOptions(n_iterations=40, seed=123)
    a = pso_minimize(rosenbrock, [-2, -2], [2, 2], opts)
    b = pso_minimize(rosenbrock, [-2, -2], [2, 2], opts)
    c = pso_minimize(rosenbrock, [-2, -2], [2, 2], PSOOptions(n_iterations=40), rng=123)
    d = pso_minimize(
        rosenbrock, [-2, -2], [2, 2], PSOOptions(n_iterations=40),
        rng=np.random.default_rng(123),
    )
    _assert_same(a, b)
    _assert_same(a, c)
    _assert_same(a, d)


def test_different_seeds_differ():
    a = pso_minimize(rosenbrock, [-2, -2], [2, 2], PSOOptions(n_iterations=10), rng=1)
    b = pso_minimize(rosenbrock, [-2, -2], [2, 2], PSOOptions(n_iterations=10), rng=2)
    assert not np.array_equal(a.history.costs, b.history.costs)
    assert a.best_cost != b.best_cost


def test_rng_argument_overrides_seed():
    a = pso_minimize(rosenbrock, [-2, -2], [2, 2], PSOOptions(n_iterations=5, seed=1), rng=2)
    b = pso_minimize(rosenbrock, [-2, -2], [2, 2], PSOOptions(n_iterations=5, seed=2))
    _assert_same(a, b)


# ---------------------------------------------------------------- evaluation
def test_called_once_per_iteration_plus_initial():
    f = Counter(lambda X: (X**2).sum(axis=1))
    res = pso_minimize(f, [-1, -1, -1], [1, 1, 1], PSOOptions(n_particles=17, n_iterations=23, seed=0))
    assert f.calls == 23 + 1
    assert all(s.shape == (17, 3) for s in f.swarms)
    assert res.n_iterations == 23
    assert res.n_evaluations == 17 * 24
    assert res.history.costs.shape == (24, 17)
    assert res.history.best_x.shape == (24, 3)
    assert res.history.best_cost.shape == (24,)


def test_nan_for_half_the_swarm():
    def f(X):
        c = (X**2).sum(axis=1)
        c[::2] = np.nan
        c[1] = np.inf
        return c

    res = pso_minimize(f, [-1, -1], [1, 1], PSOOptions(n_particles=20, n_iterations=30, seed=4))
    assert res.n_iterations == 30
    np.testing.assert_array_equal(res.history.n_invalid, np.full(31, 11))
    assert np.all(np.isfinite(res.history.costs))
    assert math.isfinite(res.best_cost)
    # The replaced costs exceed every finite one of the same iteration.
    for row in res.history.costs:
        finite = np.delete(row, [*range(0, 20, 2), 1])
        assert row[0] > finite.max()


def test_worst_cost_option_and_all_invalid():
    res = pso_minimize(
        lambda X: np.full(X.shape[0], np.nan), [0, 0], [1, 1],
        PSOOptions(n_particles=5, n_iterations=3, worst_cost=7.0, seed=0),
    )
    assert np.all(res.history.costs == 7.0)
    assert res.best_cost == 7.0
    np.testing.assert_array_equal(res.history.n_invalid, [5, 5, 5, 5])
    res = pso_minimize(
        lambda X: np.full(X.shape[0], np.nan), [0, 0], [1, 1],
        PSOOptions(n_particles=5, n_iterations=2, seed=0),
    )
    assert np.all(np.isfinite(res.history.costs))


def test_bad_return_shape_is_reported():
    with pytest.raises(ValueError, match=r"shape \(30,\)"):
        pso_minimize(lambda X: X.sum(), [0, 0], [1, 1], PSOOptions(seed=0))


def test_callback_and_stop():
    seen: list[tuple[int, float]] = []
    res = pso_minimize(
        lambda X: (X**2).sum(axis=1), [-1], [1], PSOOptions(n_iterations=8, seed=0),
        callback=lambda k, c: seen.append((k, c)),
    )
    assert [k for k, _ in seen] == list(range(9))
    assert [c for _, c in seen] == list(res.history.best_cost)
    res = pso_minimize(
        lambda X: (X**2).sum(axis=1), [-1], [1], PSOOptions(n_iterations=8, seed=0),
        callback=lambda k, c: k >= 3,
    )
    assert res.n_iterations == 3 and res.stopped_early and res.stop_reason == "callback"


def test_best_cost_history_is_monotone():
    res = pso_minimize(rosenbrock, [-5, -5], [5, 5], PSOOptions(n_iterations=30, seed=9))
    assert np.all(np.diff(res.history.best_cost) <= 0)
    assert res.history.best_cost[-1] == res.best_cost
    np.testing.assert_array_equal(res.history.best_x[-1], res.best_x)
    assert res.best_cost == float(rosenbrock(res.best_x[None])[0])


# ---------------------------------------------------------------- early stop
def test_early_stop_on_flat_function():
    f = Counter(lambda X: np.ones(X.shape[0]))
    res = pso_minimize(f, [0, 0], [1, 1], PSOOptions(n_iterations=100, patience=5, seed=0))
    assert res.stopped_early and res.stop_reason == "stagnation"
    assert res.n_iterations == 5
    assert f.calls == 6
    assert res.history.costs.shape == (6, 30)


def test_stagnation_rule_matches_history():
    f = lambda X: ((X - 0.3) ** 2).sum(axis=1)
    full = pso_minimize(f, [-1, -1], [1, 1], PSOOptions(n_iterations=60, seed=0))
    bc = full.history.best_cost
    # First iteration k that closes `patience` iterations without improvement.
    for patience in (3, 5, 10):
        stall, expect = 0, None
        for k in range(1, 61):
            stall = 0 if bc[k] < bc[k - 1] else stall + 1
            if stall >= patience:
                expect = k
                break
        res = pso_minimize(f, [-1, -1], [1, 1], PSOOptions(n_iterations=60, patience=patience, tol=0.0, seed=0))
        assert expect is not None and res.n_iterations == expect and res.stop_reason == "stagnation"
        np.testing.assert_array_equal(res.history.best_cost, bc[: expect + 1])
    # Patience longer than the longest plateau: the run goes to the end.
    res = pso_minimize(f, [-1, -1], [1, 1], PSOOptions(n_iterations=60, patience=20, tol=0.0, seed=0))
    assert not res.stopped_early and res.n_iterations == 60


# ---------------------------------------------------------------- boundaries
@pytest.mark.parametrize("boundary", ["clip", "reflect"])
@pytest.mark.parametrize("variant", ["constriction", "inertia"])
def test_particles_stay_in_bounds(boundary, variant):
    lo, hi = np.array([-1.0, 2.0, 1e-3]), np.array([1.0, 3.0, 10.0])
    # Optimum at the lower corner pushes particles through the walls.
    f = Counter(lambda X: X[:, 0] + X[:, 1] + np.log(X[:, 2]))
    res = pso_minimize(
        f, lo, hi, PSOOptions(boundary=boundary, variant=variant, velocity_clamp=None, seed=3),
        scale=["lin", "lin", "log"],
    )
    allX = np.concatenate(f.swarms)
    assert np.all(allX >= lo) and np.all(allX <= hi)
    assert np.all(np.abs(res.best_x - lo) <= 1e-3 * (hi - lo)), res.best_x
    if boundary == "clip":
        # Absorbing walls reach the corner exactly.
        np.testing.assert_array_equal(res.best_x, lo)


def test_velocity_clamp_limits_steps():
    f = Counter(lambda X: (X**2).sum(axis=1))
    pso_minimize(f, [-10, -10], [10, 10], PSOOptions(n_iterations=20, velocity_clamp=0.05, seed=0))
    steps = np.abs(np.diff(np.stack(f.swarms), axis=0))
    assert steps.max() <= 0.05 * 20 + 1e-12


# ---------------------------------------------------------------- options
@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"n_particles": 1}, "n_particles"),
        ({"n_iterations": -1}, "n_iterations"),
        ({"variant": "foo"}, "variant"),
        ({"c1": 1.0, "c2": 1.0}, "c1 \\+ c2 > 4"),
        ({"velocity_clamp": 0.0}, "velocity_clamp"),
        ({"boundary": "wrap"}, "boundary"),
        ({"patience": 0}, "patience"),
        ({"worst_cost": math.inf}, "worst_cost"),
    ],
)
def test_bad_options(kwargs, match):
    with pytest.raises(ValueError, match=match):
        PSOOptions(**kwargs)


def test_constants():
    assert PSOOptions().chi == pytest.approx(0.7298, abs=1e-4)
    assert PSOOptions().coefficients == (2.05, 2.05)
    o = PSOOptions(variant="inertia", n_iterations=11)
    assert o.coefficients == (2.0, 2.0)
    assert o.inertia(1) == 0.9 and o.inertia(11) == pytest.approx(0.4)


def test_bad_bounds():
    with pytest.raises(ValueError, match="low .* must be smaller than high"):
        pso_minimize(lambda X: X[:, 0], [1, 0], [0, 1])
    with pytest.raises(ValueError, match="log"):
        pso_minimize(lambda X: X[:, 0], [0], [1], scale="log")


def test_history_csv(tmp_path):
    res = pso_minimize(
        lambda X: (X**2).sum(axis=1), [-1, 1e-3], [1, 1], PSOOptions(n_particles=4, n_iterations=5, seed=0),
        scale=["lin", "log"], names=["kp", "eta"],
    )
    path = res.history_csv(tmp_path / "hist.csv")
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["iteration", "best_cost", "n_invalid", "kp", "eta", "cost_0", "cost_1", "cost_2", "cost_3"]
    assert len(rows) == 7
    assert float(rows[-1][1]) == res.best_cost
    assert [float(v) for v in rows[-1][3:5]] == list(res.best_x)
    assert [p.name for p in tmp_path.iterdir()] == ["hist.csv"]  # no temp file left


# ---------------------------------------------------------------- space
def test_parse_param():
    assert parse_param("kp=0:200") == ParamSpec("kp", 0.0, 200.0, "lin")
    assert parse_param(" eta = 1e-4 : 10 : log ") == ParamSpec("eta", 1e-4, 10.0, "log")
    assert parse_param("controller.ki=0:5:LIN").name == "controller.ki"
    assert str(parse_param("eta=1e-4:10:log")) == "eta=0.0001:10:log"


@pytest.mark.parametrize(
    "text, match",
    [
        ("kp", "missing 'NAME='"),
        ("=0:1", "missing 'NAME='"),
        ("kp=0", "LOW:HIGH"),
        ("kp=0:1:log:x", "LOW:HIGH"),
        ("kp=a:1", "LOW 'a' is not a number"),
        ("kp=0:1:exp", "unknown scale"),
        ("kp=5:1", "must be smaller than high"),
        ("kp=1:1", "must be smaller than high"),
        ("eta=0:10:log", "needs low > 0"),
        ("1kp=0:1", "not a valid field name"),
        ("kp=0:inf", "finite"),
    ],
)
def test_parse_param_errors(text, match):
    with pytest.raises(ValueError, match=match) as info:
        parse_param(text)
    assert "accepted syntax" in str(info.value)


def test_log_space_mapping():
    s = SearchSpace.from_strings(["kp=0:200", "eta=1e-4:10:log"])
    U = np.array([[0.0, 0.0], [0.5, 0.2], [1.0, 1.0], [0.25, 0.6]])
    X = s.from_unit(U)
    np.testing.assert_allclose(X[:, 0], [0, 100, 200, 50])
    np.testing.assert_allclose(X[:, 1], [1e-4, 1e-3, 10.0, 1e-1], rtol=1e-12)
    np.testing.assert_allclose(s.to_unit(X), U, atol=1e-12)
    # Round trip and bounds are kept, higher-rank input works.
    V = np.random.default_rng(0).random((3, 7, 2))
    Y = s.from_unit(V)
    np.testing.assert_allclose(s.to_unit(Y), V, atol=1e-12)
    assert np.all(Y >= s.lower) and np.all(Y <= s.upper)
    with pytest.raises(ValueError, match="last dimension 2"):
        s.to_unit(np.zeros((4, 3)))


def test_pso_log_scale_is_uniform_in_log():
    # The initial swarm of a log-scale dimension is uniform in log10(x).
    f = Counter(lambda X: np.zeros(X.shape[0]))
    pso_minimize(f, [1e-6], [1.0], PSOOptions(n_particles=4000, n_iterations=0, seed=0), scale="log")
    lg = np.log10(f.swarms[0][:, 0])
    assert abs(np.median(lg) - (-3.0)) < 0.15
    assert np.mean(lg < -5) == pytest.approx(1 / 6, abs=0.03)


def test_search_space_validation():
    with pytest.raises(ValueError, match="duplicate"):
        SearchSpace.from_strings(["kp=0:1", "kp=0:2"])
    with pytest.raises(ValueError, match="at least one"):
        SearchSpace(())


def test_from_toml_table():
    import tomllib

    doc = tomllib.loads(
        """
        [tune.params]
        kp = [0, 200]
        eta = {low = 1e-4, high = 10, scale = "log"}
        ki = [0.1, 50, "log"]
        controller.gamma = "0:2"
        """
    )
    s = from_toml_table(doc["tune"]["params"])
    assert s.names == ("kp", "eta", "ki", "controller.gamma")
    assert s.scales == ("lin", "log", "log", "lin")
    np.testing.assert_array_equal(s.lower, [0, 1e-4, 0.1, 0])
    for bad, match in [
        ({"kp": [0]}, "2 or 3 items"),
        ({"kp": {"low": 0, "hi": 1}}, "unknown key"),
        ({"kp": {"low": 0}}, "missing"),
        ({"kp": 3}, "cannot read"),
        ({"eta": [0, 1, "log"]}, "low > 0"),
        ({}, "empty"),
    ]:
        with pytest.raises(ValueError, match=match):
            from_toml_table(bad)


@dataclasses.dataclass(frozen=True)
class _Gains:
    kp: float = 1.0
    ki: float = 0.5
    mode: str = "pi"


@dataclasses.dataclass(frozen=True)
class _Config:
    controller: _Gains = _Gains()
    eta: float = 0.1
    n_steps: int = 100
    enabled: bool = True


def test_apply():
    base = _Config()
    s = SearchSpace.from_strings(["controller.kp=0:200", "eta=1e-4:10:log", "n_steps=10:1000"])
    cfg = s.apply(base, [12.5, 0.01, 99.6])
    assert cfg == _Config(controller=_Gains(kp=12.5), eta=0.01, n_steps=100)
    assert isinstance(cfg.n_steps, int)
    assert base == _Config()  # unchanged
    assert numeric_fields(base) == ["controller.kp", "controller.ki", "eta", "n_steps"]


@pytest.mark.parametrize("name", ["kd", "controller.kd", "controller.mode", "enabled", "eta.x"])
def test_apply_errors(name):
    s = SearchSpace.from_strings([f"{name}=0:1"])
    with pytest.raises(ValueError, match=rf"{name}.*available numeric fields: controller.kp, controller.ki, eta, n_steps"):
        s.apply(_Config(), [0.5])


def test_apply_bad_inputs():
    s = SearchSpace.from_strings(["eta=0:1"])
    with pytest.raises(ValueError, match=r"shape \(1,\)"):
        s.apply(_Config(), [0.5, 0.2])
    with pytest.raises(TypeError, match="dataclass instance"):
        s.apply({"eta": 1.0}, [0.5])


# ---------------------------------------------------------------- objectives
def _summary(n: int = 4, **over) -> dict[str, np.ndarray]:
    base = {
        "iae": np.full(n, 1.0),
        "ise": np.full(n, 2.0),
        "itae": np.full(n, 3.0),
        "itse": np.full(n, 4.0),
        "overshoot": np.full(n, 10.0),
        "settling_time": np.full(n, 0.8),
        "rise_time": np.full(n, 0.2),
        "final_error": np.full(n, 0.05),
        "max_abs_u": np.full(n, 1.0),
        "diverged": np.zeros(n, dtype=bool),
    }
    base.update({k: np.asarray(v) for k, v in over.items()})
    return base


@pytest.mark.parametrize("name, value", [("iae", 1.0), ("ise", 2.0), ("itae", 3.0), ("itse", 4.0)])
def test_integral_objectives(name, value):
    np.testing.assert_array_equal(Objective(name).evaluate(_summary()), np.full(4, value))


def test_gaing_formula():
    beta = 1.0
    e = math.exp(-beta)
    expected = (1 - e) * (0.10 + 0.05) + e * (0.8 - 0.2)
    np.testing.assert_allclose(Objective("gaing", beta=beta).evaluate(_summary()), expected)
    # Ess normalised by the step size.
    np.testing.assert_allclose(
        Objective("gaing", final_scale=0.5).evaluate(_summary(final_error=np.full(4, 0.05))),
        (1 - e) * (0.10 + 0.1) + e * 0.6,
    )


def test_composite_formula():
    obj = Objective("composite", w_os=0.1, w_ts=2.0, w_final=10.0, w_itae=0.5)
    np.testing.assert_allclose(obj.evaluate(_summary()), 0.1 * 10 + 2 * 0.8 + 10 * 0.05 + 0.5 * 3)
    only_os = Objective("composite", w_os=1.0, w_ts=0, w_final=0, w_itae=0)
    assert only_os.required_keys == ("diverged", "overshoot")
    np.testing.assert_allclose(only_os.evaluate({"overshoot": [5.0, -1.0], "diverged": [0, 0]}), [5.0, 0.0])


def test_unsettled_and_stability():
    s = _summary(
        settling_time=[0.8, np.nan, 0.8, 0.8],
        diverged=[False, False, True, False],
        itae=[3.0, 3.0, 3.0, np.nan],
    )
    obj = Objective("composite", worst_cost=1e6)
    c = obj.evaluate(s)
    assert c[0] < 1e6 and c[1] == 1e6 and c[2] == 1e6 and c[3] == 1e6
    c2 = Objective("composite", worst_cost=1e6, t_unsettled=5.0).evaluate(s)
    assert c2[1] == pytest.approx(c2[0] + 5.0 - 0.8)
    # Gaing: NaN ts -> t_unsettled, NaN tr -> 0.
    g = Objective("gaing", t_unsettled=5.0).evaluate(
        _summary(n=1, settling_time=[np.nan], rise_time=[np.nan])
    )
    e = math.exp(-1.0)
    np.testing.assert_allclose(g, (1 - e) * 0.15 + e * 5.0)
    for name in ("iae", "ise", "itae", "itse", "gaing", "composite"):
        bad = _summary(
            **{k: np.full(4, np.inf) for k in ("iae", "ise", "itae", "itse", "overshoot", "final_error")}
        )
        out = Objective(name, worst_cost=1e6).evaluate(bad)
        assert np.all(np.isfinite(out)) and np.all(out == 1e6)


def test_penalties_monotone():
    os_ = np.linspace(0, 50, 101)
    c = Objective("itae", max_overshoot=5.0).evaluate(_summary(n=101, overshoot=os_))
    assert np.all(np.diff(c) >= 0)
    assert np.all(c[os_ <= 5.0] == 3.0)
    assert np.all(np.diff(c[os_ > 5.0]) > 0)
    u = np.linspace(0, 3, 61)
    c = Objective("iae", max_abs_u=1.0, penalty_weight=10.0).evaluate(_summary(n=61, max_abs_u=u))
    assert np.all(np.diff(c) >= 0)
    assert np.all(c[u <= 1.0] == 1.0)
    np.testing.assert_allclose(c[-1], 1.0 + 10.0 * 2.0)
    # Capped at worst_cost, never above.
    c = Objective("iae", max_abs_u=1.0, penalty_weight=1e9, worst_cost=1e3).evaluate(
        _summary(n=61, max_abs_u=u)
    )
    assert np.all(np.diff(c) >= 0) and c.max() == 1e3


def test_objective_errors():
    with pytest.raises(ValueError, match="unknown objective 'foo'; choose one of"):
        Objective("foo")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="at least one weight"):
        Objective("composite", w_os=0, w_ts=0, w_final=0, w_itae=0)
    with pytest.raises(ValueError, match="max_abs_u"):
        Objective(max_abs_u=0.0)
    with pytest.raises(KeyError, match="needs summary key"):
        Objective("gaing").evaluate({"iae": [1.0], "diverged": [False]})
    with pytest.raises(ValueError, match="one entry per run"):
        Objective("iae").evaluate({"iae": [1.0, 2.0], "diverged": [False, False, True]})


def test_combine_and_stack():
    C = np.array([[1.0, 5.0, 2.0], [3.0, 1.0, 2.0]])
    np.testing.assert_array_equal(combine(C, "mean"), [2.0, 3.0, 2.0])
    np.testing.assert_array_equal(combine(list(C), "worst"), [3.0, 5.0, 2.0])
    np.testing.assert_allclose(combine(C, "mean", weights=[3, 1]), [1.5, 4.0, 2.0])
    np.testing.assert_array_equal(combine(C[0]), C[0])
    with pytest.raises(ValueError, match="how must be"):
        combine(C, "median")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="weights"):
        combine(C, "mean", weights=[1, 1, 1])
    batch = stack_summaries([{"iae": 1.0, "diverged": False}, {"iae": 2.0, "diverged": True}])
    assert batch["diverged"].dtype == bool
    np.testing.assert_array_equal(Objective("iae", worst_cost=9.0).evaluate(batch), [1.0, 9.0])


def test_end_to_end_tuning_on_toy_plant():
    """Tune (kp, eta) of a toy first-order loop through space + objective."""
    space = SearchSpace.from_strings(["controller.kp=0:10", "eta=1e-3:10:log"])
    obj = Objective("iae", max_overshoot=0.0, penalty_weight=1.0)
    target = np.array([4.0, 0.1])

    def f_batch(X):
        cfgs = [space.apply(_Config(), x) for x in X]
        kp = np.array([c.controller.kp for c in cfgs])
        eta = np.array([c.eta for c in cfgs])
        iae = (kp - target[0]) ** 2 + np.log10(eta / target[1]) ** 2
        return obj.evaluate(_summary(n=len(X), iae=iae, overshoot=np.zeros(len(X))))

    res = pso_minimize(
        f_batch, space.lower, space.upper, PSOOptions(n_iterations=60, seed=0),
        scale=space.scales, names=space.names,
    )
    np.testing.assert_allclose(res.best_x, target, rtol=1e-2)
