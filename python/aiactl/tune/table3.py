"""Table 3 hook of ``aiactl reproduce``: ``table3(experiment, *, quick) -> rows | None``.

``aiactl.reproduce`` calls :func:`table3` for every setting it ran.  The
set-up (plant, reference, sensor, step, horizon, starting controllers and
their limits) is taken from the experiment (:func:`aiactl.tune.paper.
setup_from_experiment`), the three PSO tunings are :func:`aiactl.tune.paper.
run_table3`.  Each row has the keys the reproduction reads -- ``label``
("PSO PI", "PSO PID", "PSO AIA"), ``ts`` (s), ``os`` (%), ``ess`` (mm),
``params`` (text), ``note`` -- and everything :func:`aiactl.tune.paper.table3`
returns.  Settings other than "paper" and "hardware" (the nonlinear physics
plant) return ``None``.
"""

from __future__ import annotations

from typing import Any

from .paper import run_table3, setup_from_experiment

__all__ = ["table3", "SUPPORTED_SETTINGS"]

#: Settings the hook tunes; others get None ("not for this setting").
SUPPORTED_SETTINGS = ("paper", "hardware")


def table3(experiment: Any, *, quick: bool = False, progress: Any = None,
           seed: int = 1, objective: str = "itae") -> list[dict[str, Any]] | None:
    """PSO PI, PSO PID and PSO AIA rows for one reproduction experiment.

    Parameters
    ----------
    experiment : aiactl.experiment.Experiment
        As run by the reproduction (with its ``[quick]`` overrides applied
        when ``quick``).
    quick : bool
        10 particles x 10 iterations instead of 30 x 100.
    progress : callable, optional
        ``progress(total, desc)`` factory.
    seed, objective
        As in :func:`aiactl.tune.paper.table3`.

    Returns
    -------
    list of dict or None
        ``None`` for a setting other than "paper" or "hardware".
    """
    if getattr(experiment, "setting", None) not in SUPPORTED_SETTINGS:
        return None
    setup = setup_from_experiment(experiment)
    return run_table3(setup, quick=quick, progress=progress, seed=seed, objective=objective)
