"""Tune on an identified model, deploy on the physics plant: the chain of the ``identified`` setting.

The paper's pipeline on aiactl's physics plant: a linear model identified from an experiment on
the plant (:mod:`aiactl.ident.pipeline`), each paper controller tuned on the model by the robust
PSO of the ``physics-tuned`` setting (:mod:`aiactl.tune.physics`: the same families, search
spaces, objective, budget and tuning scenarios, the scenarios' steps and sensors moved to the
model), then every tuned controller run on the physics plant over the held-out scenarios.
:func:`deploy` does this for one identified model; :func:`survival_table` puts what the model
promised beside what the plant gave; :func:`claims` judges the paper's claims on the plant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

from ..controllers import ControllerConfig
from ..references import Step
from . import physics
from .pso import PSOOptions
from .robust import RobustTuneResult, Scenario, ScenarioSpread

__all__ = ["PAPER_FAMILIES", "OPEN_LOOP_STEP", "on_model", "Deployment", "deploy", "survival_table", "claims"]

#: The paper's controller families, in the order of its tables.
PAPER_FAMILIES: tuple[str, ...] = ("pi", "pid", "aia", "nonlinear_aia")

#: The paper's identification experiment as the keys of a ``type = "identified"`` plant table
#: (add ``type`` and ``source``): one 62 % duty step on the valve from the end stop, 2000 samples at
#: 0.01 s, 1200 for estimation, 3 poles and 2 zeros, the 0.01 mm encoder.  The comparison row of
#: the ``identified`` setting.
OPEN_LOOP_STEP: Mapping[str, Any] = {
    "experiment": "open-loop", "signal": "step", "amplitude": 62.0, "samples": 2000, "dt": 0.01, "n_est": 1200,
    "poles": 3, "zeros": 2, "quantum": 0.01, "noise_std": 0.0, "seed": 0}


def on_model(model: Any, scenarios: Sequence[Scenario]) -> tuple[Scenario, ...]:
    """The scenarios moved to a linear model: the same steps, from rest at 0, with the same sensors.

    Parameters
    ----------
    model : TransferFunction or StateSpace
        A linear plant (deviations from an operating point: shifting the start changes nothing).
    scenarios : sequence of Scenario
        Scenarios drawn on the physics plant.

    Returns
    -------
    tuple of Scenario
        One per scenario, on `model` (no drawn factors: the model has no mass, supply or friction).

    Examples
    --------
    >>> from aiactl import TransferFunction, pneumatic
    >>> from aiactl.tune.robust import ScenarioSpread
    >>> drawn = ScenarioSpread(n=2, seed=3, step_max=50.0).draw(pneumatic.PneumaticPlant())
    >>> moved = on_model(TransferFunction([1.0], [1.0, 1.0, 0.0]), drawn)
    >>> moved[0].reference.initial, moved[0].step == drawn[0].step, moved[0].sensor == drawn[0].sensor
    (0.0, True, True)
    """
    return tuple(Scenario(model, Step(initial=0.0, final=s.step), s.sensor, {}) for s in scenarios)


@dataclass(frozen=True, eq=False)
class Deployment:
    """One identified model: the controllers tuned on it, and how they did on the model and on the plant.

    Parameters
    ----------
    label : str
        Name of the identification experiment (table rows).
    identification : aiactl.ident.pipeline.Identification
        The experiment and the fitted model.
    configs : Mapping[str, ControllerConfig]
        Family -> the controller tuned on the model.
    tuning : Mapping[str, RobustTuneResult] or None
        Family -> the robust tuning, if it ran here (None: `configs` were given, e.g. committed files).
    on_model, on_plant : aiactl.tune.physics.StudyResult
        The tuned controllers on the held-out scenarios, run on the model and on the physics plant.

    Examples
    --------
    See :func:`deploy`.
    """

    label: str
    identification: Any
    configs: Mapping[str, ControllerConfig]
    tuning: Mapping[str, RobustTuneResult] | None
    on_model: physics.StudyResult
    on_plant: physics.StudyResult


def deploy(identification: Any, plant: Any, *, label: str, families: Sequence[str] = PAPER_FAMILIES,
           options: PSOOptions = physics.BUDGET, tuning: ScenarioSpread = physics.TUNING_SPREAD,
           heldout: ScenarioSpread = physics.HELDOUT_SPREAD, tune_t_end: float = physics.TUNE_T_END,
           t_end: float = physics.EVAL_T_END, seed: int = 1,
           progress: Callable[[str, int, float], Any] | None = None,
           configs: Mapping[str, ControllerConfig] | None = None) -> Deployment:
    """Tune each family on an identified model, then run it on the model and on the physics plant.

    Parameters
    ----------
    identification : aiactl.ident.pipeline.Identification
        The identified model (``identification.plant``) and its record.
    plant : aiactl.pneumatic.PneumaticPlant
        The physics plant the model was identified on: the tuning and held-out scenarios are drawn on
        it (the tuning ones then moved to the model, :func:`on_model`).
    label : str
        Name of the experiment, for the tables.
    families : sequence of str
        Keys of :data:`aiactl.tune.physics.FAMILIES`.
    options : aiactl.tune.PSOOptions
        The PSO budget (default: the ``physics-tuned`` setting's).
    tuning, heldout : aiactl.tune.robust.ScenarioSpread
        Tuning and held-out spreads (disjoint draws, asserted).
    tune_t_end, t_end : float
        Length of the tuning and of the held-out runs, s.
    seed : int
        Seed of the swarm.
    progress : callable, optional
        ``progress(family, iteration, best_cost)``.
    configs : Mapping[str, ControllerConfig], optional
        Controllers already tuned on this model (family -> configuration): the tuning is skipped.

    Returns
    -------
    Deployment

    Examples
    --------
    >>> from aiactl import plant_from_toml, pneumatic
    >>> from aiactl.ident.pipeline import identification_from_toml
    >>> from aiactl.tune import PSOOptions
    >>> from aiactl.tune.robust import ScenarioSpread
    >>> ident = identification_from_toml({"type": "identified", "source": {"type": "pneumatic"},
    ...                                   **OPEN_LOOP_STEP}, read_plant=plant_from_toml)
    >>> d = deploy(ident, pneumatic.PneumaticPlant(), label="step", families=["pi"],
    ...            options=PSOOptions(n_particles=2, n_iterations=1), tuning=ScenarioSpread(n=2, seed=1),
    ...            heldout=ScenarioSpread(n=2, seed=2), tune_t_end=1.0, t_end=1.0)
    >>> d.on_plant.names, d.on_model.scenarios[0].plant is ident.plant
    (('pi',), True)
    """
    model = identification.plant
    tuned = None
    if configs is None:
        tuned = physics.tune_all(families, seed=seed, options=options, spread=tuning, plant=plant,
                                 progress=progress, scenarios=on_model(model, tuning.draw(plant)), t_end=tune_t_end)
        configs = {f: r.best for f, r in tuned.items()}
    res_plant = physics.evaluate_cached(configs, spread=heldout, plant=plant, t_end=t_end, tuning_spread=tuning)
    res_model = physics.study(configs, on_model(model, res_plant.scenarios), t_end=t_end)
    return Deployment(label, identification, dict(configs), tuned, res_model, res_plant)


def _f(v: float, nd: int) -> str:
    return "unsettled" if math.isinf(v) else ("n/a" if math.isnan(v) else f"{v:.{nd}f}")


def survival_table(deployments: Sequence[Deployment], reference: physics.StudyResult | None = None) -> str:
    """Markdown table: each tuned controller on the model and on the plant, side by side.

    Parameters
    ----------
    deployments : sequence of Deployment
        One per identified model.
    reference : aiactl.tune.physics.StudyResult, optional
        The same families tuned on the physics plant itself, on the same held-out scenarios (a
        column "ITAE p50, tuned on the plant").

    Returns
    -------
    str
        One row per model and family: ITAE (median) on the model and on the plant and their ratio,
        steady mean |e| (median and 95th percentile), overshoot and hunting (95th percentile), and
        the unsettled runs on the plant.

    Examples
    --------
    See :func:`deploy`; ``survival_table([d])`` tabulates its result.
    """
    cols = ["identification", "controller", "ITAE p50 model", "ITAE p50 plant", "plant / model"]
    if reference is not None:
        cols.append("ITAE p50, tuned on the plant")
    cols += ["steady |e| mm p50 model / plant", "steady |e| mm p95 model / plant", "OS % p95 model / plant",
             "hunting p-p mm p95 model / plant", "unsettled on the plant"]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for d in deployments:
        for n in d.on_plant.names:
            m, p = d.on_model.stats[n], d.on_plant.stats[n]
            im, ip = m["itae"]["p50"], p["itae"]["p50"]
            cells = [d.label, physics.LABELS.get(n, n), _f(im, 1), _f(ip, 1), _f(ip / im if im > 0 else math.nan, 2)]
            if reference is not None:
                cells.append(_f(reference.stats[n]["itae"]["p50"], 1) if n in reference.stats else "-")
            unsettled = int(sum(1 for v in d.on_plant.per_run[n]["settling_time"] if not math.isfinite(v)))
            cells += [f"{_f(m[k][q], nd)} / {_f(p[k][q], nd)}" for k, q, nd in
                      (("hunt_mean_abs_e", "p50", 3), ("hunt_mean_abs_e", "p95", 3), ("overshoot", "p95", 2),
                       ("hunt_pp", "p95", 3))]
            cells.append(f"{unsettled} of {len(d.on_plant.scenarios)}")
            lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def claims(res: physics.StudyResult) -> list[str]:
    """The paper's claims of Tables 1-3 judged on held-out figures (the rule of :func:`physics.compare`).

    Table 1: the claims of :func:`aiactl.tune.physics.verdicts` (AIA against PI and PID, the
    nonlinear AIA against the AIA).  Table 2: the nonlinear AIA's overshoot against each controller.
    Table 3: the nonlinear AIA against the PSO-tuned PI, PID and AIA on settling time, overshoot and
    steady error (every controller here is PSO-tuned).

    Parameters
    ----------
    res : aiactl.tune.physics.StudyResult
        Held-out figures of the tuned families.

    Returns
    -------
    list of str
        One line per claim, with the numbers.

    Examples
    --------
    See :func:`deploy`; ``claims(d.on_plant)`` judges its result.
    """
    out = [f"Table 1: {v}" for v in physics.verdicts(res)]
    nl = "nonlinear_aia"
    if nl not in res.stats:
        return out
    others = [n for n in ("pi", "pid", "aia") if n in res.stats]
    for n in others:
        st = res.stats
        red = (st[n]["overshoot"]["p50"] - st[nl]["overshoot"]["p50"], st[n]["overshoot"]["p95"] - st[nl]["overshoot"]["p95"])
        out.append(f"Table 2: NonL AIA has less overshoot than {physics.LABELS[n]}: "
                   f"{physics.compare(res, nl, n, 'overshoot')}; reduction p50 {red[0]:+.2f}, p95 {red[1]:+.2f} points")
    for n in others:
        parts = "; ".join(f"on {what}: {physics.compare(res, nl, n, key)}" for key, what in
                          (("settling_time", "Ts"), ("overshoot", "OS"), ("hunt_mean_abs_e", "steady error")))
        out.append(f"Table 3: NonL AIA beats PSO {physics.LABELS[n]} {parts}")
    return out
