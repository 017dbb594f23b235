"""Controller tuning: particle-swarm optimisation, search spaces, objectives.

Tune a controller on a plant (the swarm is simulated in one batch per
iteration)::

    from aiactl import PI, ipa_paper
    from aiactl.tune import Objective, PSOOptions, tune

    res = tune(ipa_paper(), PI(), ["kp=0:200", "ki=0:50"], Objective("itae"),
               t_end=10.0, dt=1e-3, options=PSOOptions(seed=1))
    res.best, res.best_cost
    text = res.to_toml()          # what `aiactl simulate --config` reads

The PSO alone, with your own batch objective::

    from aiactl.tune import Objective, PSOOptions, SearchSpace, pso_minimize

    space = SearchSpace.from_strings(["kp=0:200", "eta=1e-4:10:log"])
    objective = Objective("itae", max_overshoot=5.0)

    def f_batch(X):                       # X: (n_particles, n_dims)
        configs = [space.apply(base_config, x) for x in X]
        summary = simulate_batch(configs)  # mapping of arrays, one per run
        return objective.evaluate(summary)

    result = pso_minimize(f_batch, space.lower, space.upper, PSOOptions(seed=1),
                          scale=space.scales, names=space.names)
"""

from .objectives import OBJECTIVE_NAMES, SUMMARY_KEYS, Objective, combine, stack_summaries
from .pso import PSOHistory, PSOOptions, PSOResult, pso_minimize
from .space import ParamSpec, SearchSpace, from_toml_table, numeric_fields, parse_param
from .tuning import DEFAULT_PARAMS, TuneResult, default_space, summary_with_diverged, tune

__all__ = [
    "DEFAULT_PARAMS",
    "TuneResult",
    "default_space",
    "summary_with_diverged",
    "tune",
    "OBJECTIVE_NAMES",
    "SUMMARY_KEYS",
    "Objective",
    "ParamSpec",
    "PSOHistory",
    "PSOOptions",
    "PSOResult",
    "SearchSpace",
    "combine",
    "from_toml_table",
    "numeric_fields",
    "parse_param",
    "pso_minimize",
    "stack_summaries",
]
