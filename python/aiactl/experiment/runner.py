"""Running an experiment: the main comparison (one batch), the sensitivity sweeps and the grid."""

from __future__ import annotations

import time
from typing import Any, Callable, Sequence

import numpy as np

from ..controllers import AIA, NonlinearAIA
from ..errors import ConfigError
from ..simulate import Response, simulate_batch
from .results import GridResult, SettingResult, Variant, row_from_summary, rows_from_responses
from .schema import Experiment, SensitivitySpec

__all__ = ["run_experiment", "run_grid", "stage_count"]


def stage_count(exp: Experiment, *, sensitivity: bool = True, grid: bool = True) -> int:
    """How many times :func:`run_experiment` calls its ``tick`` for `exp` (progress totals).

    Parameters
    ----------
    exp : Experiment
        The experiment.
    sensitivity, grid : bool
        As given to :func:`run_experiment`.

    Returns
    -------
    int
        1 (the main runs) + 3 (the sensitivity groups) + 1 (the grid), for the parts it has.

    Examples
    --------
    >>> from aiactl.experiment import experiments_dir, load_experiment
    >>> stage_count(load_experiment(experiments_dir() / "table1-paper.toml"))
    5
    """
    return 1 + (3 if sensitivity and exp.sensitivity is not None else 0) + \
        (1 if grid and exp.grid is not None else 0)


def _batch(exp: Experiment, configs: Sequence[Any], labels: Sequence[str], *, t_end: float | None = None,
           dt: float | None = None, traces: bool = True) -> Any:
    return simulate_batch(exp.plant, list(configs), exp.reference, t_end or exp.t_end, dt or exp.dt,
                          substeps=exp.substeps, sensor=exp.sensor, settle_band=exp.settle_band,
                          diverge_limit=exp.diverge_limit, precision=exp.precision, traces=traces,
                          labels=list(labels))


def _responses(batch: Any) -> tuple[Response, ...]:
    return tuple(batch.response(i) for i in range(len(batch)))


def run_experiment(exp: Experiment, *, sensitivity: bool = True, grid: bool = True,
                   tick: Callable[[str], None] | None = None) -> SettingResult:
    """Run an experiment: the main comparison, the sensitivity sweeps and the grid.

    Parameters
    ----------
    exp : Experiment
        A loaded experiment (apply :meth:`Experiment.with_quick` first for a short run).
    sensitivity, grid : bool
        Run the ``[sensitivity]`` sweeps and the ``[grid]``, if the file has them.
    tick : callable, optional
        Called with a stage name after each stage (progress reporting).

    Returns
    -------
    SettingResult
    """
    tick = tick or (lambda s: None)
    timings: dict[str, float] = {}
    cfgs = [c.config for c in exp.controllers]
    labels = exp.labels
    t0 = time.perf_counter()
    main = _responses(_batch(exp, cfgs, labels))
    rows = rows_from_responses(main, exp)
    timings["main"] = time.perf_counter() - t0
    tick("main")
    variants: list[Variant] = []
    sens = exp.sensitivity if sensitivity else None
    if sens is not None:
        t1 = time.perf_counter()
        variants += _sens_horizon(exp, main, sens)
        for b in sens.settle_bands:
            variants.append(Variant("settle_band", f"band {100 * b:g} %", {"settle_band": b},
                                    rows_from_responses(main, exp, band=b)))
        timings["horizon_band"] = time.perf_counter() - t1
        tick("horizon")
        t1 = time.perf_counter()
        for d in sens.dts:
            if d == exp.dt:
                rr = tuple(row_from_summary(_summary_of(main), i, c, lab, dt=d, horizon=exp.t_end,
                                            band=exp.settle_band) for i, (c, lab) in enumerate(zip(cfgs, labels)))
            else:
                b = _batch(exp, cfgs, labels, dt=d, traces=False)
                rr = tuple(row_from_summary(b.summary, i, c, lab, dt=d, horizon=exp.t_end, band=exp.settle_band)
                           for i, (c, lab) in enumerate(zip(cfgs, labels)))
            variants.append(Variant("dt", f"dt = {d:g} s", {"dt": d}, rr))
        timings["dt"] = time.perf_counter() - t1
        tick("dt")
        t1 = time.perf_counter()
        for rd in sens.readings:
            alt = [c.replace(reading=rd) if isinstance(c, (AIA, NonlinearAIA)) else c for c in cfgs]
            if all(a == c for a, c in zip(alt, cfgs)):
                rr = rows
            else:
                rr = rows_from_responses(_responses(_batch(exp, alt, labels)), exp, alt)
            variants.append(Variant("reading", f"reading = {rd}", {"reading": rd}, rr))
        for cr in sens.clip_rules:
            idx = [i for i, c in enumerate(cfgs) if isinstance(c, NonlinearAIA)]
            alt = [cfgs[i].replace(clip=cr) for i in idx]
            if all(a == cfgs[i] for a, i in zip(alt, idx)):
                rr = rows
            else:
                new = rows_from_responses(_responses(_batch(exp, alt, [labels[i] for i in idx])), exp, alt)
                lst = list(rows)
                for i, r in zip(idx, new):
                    lst[i] = r
                rr = tuple(lst)
            variants.append(Variant("clip", f"clip = {cr}", {"clip": cr}, rr))
        timings["reading_clip"] = time.perf_counter() - t1
        tick("reading")
    gres = None
    if grid and exp.grid is not None:
        gres = run_grid(exp)
        timings["grid"] = gres.runtime
        tick("grid")
    return SettingResult(exp, main, rows, tuple(variants), gres, timings)


def _summary_of(responses: Sequence[Response]) -> dict[str, np.ndarray]:
    keys = responses[0].summary.keys()
    return {k: np.array([r.summary[k] for r in responses]) for k in keys}


def _sens_horizon(exp: Experiment, main: Sequence[Response], sens: SensitivitySpec) -> list[Variant]:
    if not sens.horizons:
        return []
    defs = sens.ess or (exp.ess,)
    hmax = max(sens.horizons)
    if hmax <= exp.t_end + 1e-12:
        long = main
    else:
        long = _responses(_batch(exp, [c.config for c in exp.controllers], exp.labels, t_end=hmax))
    out = []
    for h in sens.horizons:
        for d in defs:
            out.append(Variant("horizon_ess", f"t_end = {h:g} s, Ess {d}", {"horizon": h, "ess": d},
                               rows_from_responses(long, exp, ess_def=d, horizon=h)))
    return out


def run_grid(exp: Experiment) -> GridResult:
    """The (k_n, e_max) grid of the nonlinear AIA and its baseline, in one ``simulate_batch`` call.

    Figures are the C core's summary (ITAE, IAE, overshoot, settling, |e(t_end)|).
    """
    g = exp.grid
    if g is None:
        raise ConfigError("the experiment has no [grid] table", exp.source)
    base = exp.entry(g.controller).config
    ref = exp.entry(g.baseline).config
    cfgs = [base.replace(k_n=k, e_max=e) for k in g.k_n for e in g.e_max] + [ref]
    labels = [f"k_n={k:g},e_max={e:g}" for k in g.k_n for e in g.e_max] + [g.baseline]
    t0 = time.perf_counter()
    b = _batch(exp, cfgs, labels, traces=False)
    rt = time.perf_counter() - t0
    s = b.summary
    shape = (len(g.k_n), len(g.e_max))

    def arr(key: str) -> np.ndarray:
        return np.asarray(s[key][:-1], dtype=float).reshape(shape)

    div = (np.asarray(s["diverged_at"][:-1]) >= 0).reshape(shape)
    baseline = {"itae": float(s["itae"][-1]), "iae": float(s["iae"][-1]), "os": float(s["overshoot"][-1]),
                "ts": float(s["settling_time"][-1]), "ess": float(s["final_error"][-1]),
                "diverged": bool(s["diverged_at"][-1] >= 0)}
    return GridResult(g.controller, g.baseline, np.array(g.k_n), np.array(g.e_max), arr("itae"), arr("iae"),
                      arr("overshoot"), arr("settling_time"), arr("final_error"), div, baseline, rt)
