"""Results of an experiment: one row of metrics per controller, sweeps, the grid, the whole setting."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from ..controllers import AIA
from ..simulate import Response
from .schema import Experiment

__all__ = ["Row", "Variant", "GridResult", "SettingResult", "row_from_response", "row_from_summary",
           "rows_from_responses"]


@dataclass(frozen=True)
class Row:
    """Metrics of one controller in one run (NaN where undefined).

    Attributes
    ----------
    label, type : str
        Controller label and type.
    eta : float or None
        Fixed eta of an AIA controller (None otherwise).
    ess, ts, os : float
        Steady-state error (mm), settling time (s), overshoot (%).
    iae, ise, itae : float
        Integral criteria of e = r - y (true output).
    rise : float
        10-90 % rise time, s.
    kp, ki, kd, eta_final : float
        Gains and eta at the end of the run.
    max_abs_u, time_saturated : float
        Largest |u| and time spent at a u limit (s; 0 without limits).
    u_tv : float
        Total variation sum |u_k - u_{k-1}| (chatter of the command; NaN from a summary).
    n_faults, gain_overflow : int
        Fault count and samples with the gain-overflow flag.
    diverged_at : float or None
        Time (s) at which the run stopped, None if it did not.
    ess_def, horizon, band : str, float, float
        The metric definition used.
    """

    label: str
    type: str
    eta: float | None
    ess: float
    ts: float
    os: float
    iae: float
    ise: float
    itae: float
    rise: float
    kp: float
    ki: float
    kd: float
    eta_final: float
    max_abs_u: float
    time_saturated: float
    u_tv: float
    n_faults: int
    gain_overflow: int
    diverged_at: float | None
    ess_def: str
    horizon: float
    band: float

    @property
    def diverged(self) -> bool:
        """True if the run stopped early."""
        return self.diverged_at is not None

    def as_dict(self) -> dict[str, Any]:
        """Plain dict; NaN becomes None (strict JSON)."""
        out = dataclasses.asdict(self)
        for k, v in out.items():
            if isinstance(v, float) and not math.isfinite(v):
                out[k] = None
        return out


@dataclass(frozen=True)
class Variant:
    """Rows of all controllers under one alternative choice (a sensitivity case)."""

    group: str
    label: str
    params: Mapping[str, Any]
    rows: tuple[Row, ...]


@dataclass(frozen=True, eq=False)
class GridResult:
    """Summary figures of the nonlinear AIA over a (k_n, e_max) grid.

    Arrays have shape (len(k_n), len(e_max)); NaN where the run diverged.
    ``baseline`` holds the same figures of the baseline controller.
    """

    controller: str
    baseline_label: str
    k_n: np.ndarray
    e_max: np.ndarray
    itae: np.ndarray
    iae: np.ndarray
    os: np.ndarray
    ts: np.ndarray
    ess: np.ndarray
    diverged: np.ndarray
    baseline: Mapping[str, float]
    runtime: float


@dataclass(frozen=True, eq=False)
class SettingResult:
    """Everything one experiment produced.

    Attributes
    ----------
    experiment : Experiment
    responses : tuple of Response
        Main run, one per controller (full traces).
    rows : tuple of Row
        Main metrics (Table 1), one per controller.
    variants : tuple of Variant
        Sensitivity cases.
    grid : GridResult or None
    timings : dict
        Wall-clock seconds per stage.
    """

    experiment: Experiment
    responses: tuple[Response, ...] = ()
    rows: tuple[Row, ...] = ()
    variants: tuple[Variant, ...] = ()
    grid: GridResult | None = None
    timings: Mapping[str, float] = field(default_factory=dict)

    def row(self, label: str) -> Row:
        """The main row of a controller."""
        for r in self.rows:
            if r.label == label:
                return r
        raise KeyError(label)


def _eta_of(cfg: Any) -> float | None:
    return float(cfg.eta) if isinstance(cfg, AIA) else None


def row_from_response(resp: Response, cfg: Any, label: str, *, ess_def: str, band: float,
                      ess_window: float) -> Row:
    """Metrics of one response by :func:`aiactl.metrics.step_metrics` (interpolated crossings).

    ``ess_def`` "final" is |r_final - y(t_end)|; "mean" the time-mean of |e|
    over the last ``ess_window`` seconds.
    """
    n_ok = len(resp.t)
    div_at = int(resp.summary.get("diverged_at", -1))
    if div_at >= 0:
        n_ok = div_at
    horizon = float(resp.t[-1] - resp.t[0])
    if div_at >= 0:
        nan = math.nan
        return Row(label, cfg.TYPE, _eta_of(cfg), nan, nan, nan, nan, nan, nan, nan,
                   float(resp.kp[max(n_ok - 1, 0)]), float(resp.ki[max(n_ok - 1, 0)]),
                   float(resp.kd[max(n_ok - 1, 0)]), float(resp.eta[max(n_ok - 1, 0)]),
                   float(np.nanmax(np.abs(resp.u[:max(n_ok, 1)]))), nan, nan,
                   int(resp.summary.get("n_faults", 0)), resp.flag_count("gain_overflow"),
                   float(resp.t[div_at]), ess_def, horizon, band)
    m = resp.metrics(settle_band=band, ess_window=min(ess_window, horizon))
    ts = m.time_saturated
    if math.isnan(ts) and not (math.isfinite(cfg.u_min) or math.isfinite(cfg.u_max)):
        ts = 0.0
    ess = m.final_error if ess_def == "final" else m.ess_mean
    return Row(label, cfg.TYPE, _eta_of(cfg), ess, m.settling_time, m.overshoot, m.iae, m.ise, m.itae,
               m.rise_time, float(resp.kp[-1]), float(resp.ki[-1]), float(resp.kd[-1]), float(resp.eta[-1]),
               m.max_abs_u, ts, float(np.sum(np.abs(np.diff(resp.u)))),
               int(resp.summary.get("n_faults", 0)), resp.flag_count("gain_overflow"),
               None, ess_def, horizon, band)


def row_from_summary(summary: Mapping[str, Any], i: int, cfg: Any, label: str, *, dt: float,
                     horizon: float, band: float) -> Row:
    """Metrics of run ``i`` of a batch from the C core's summary (no traces needed).

    Ess is |e(t_end)|; the settling time is the core's t_{j+1} definition.
    """
    g = {k: float(np.asarray(v)[i]) for k, v in summary.items()}
    div = int(g["diverged_at"])
    return Row(label, cfg.TYPE, _eta_of(cfg), g["final_error"], g["settling_time"], g["overshoot"],
               g["iae"], g["ise"], g["itae"], g["rise_time"], g["final_kp"], g["final_ki"], g["final_kd"],
               math.nan, g["max_abs_u"], g["time_saturated"], math.nan, int(g["n_faults"]), 0,
               div * dt if div >= 0 else None, "final", horizon, band)


def _truncate(resp: Response, n: int) -> Response:
    """The first n samples of a response (the summary is left as is: use the metrics)."""
    sl = slice(0, n)
    div = int(resp.summary.get("diverged_at", -1))
    summ = dict(resp.summary)
    if div >= n:
        summ["diverged_at"] = -1
    return dataclasses.replace(resp, t=resp.t[sl], r=resp.r[sl], y=resp.y[sl], ym=resp.ym[sl], u=resp.u[sl],
                               kp=resp.kp[sl], ki=resp.ki[sl], kd=resp.kd[sl], eta=resp.eta[sl],
                               i_term=resp.i_term[sl], flags=resp.flags[sl], summary=summ)


def rows_from_responses(responses: Sequence[Response], exp: Experiment, configs: Sequence[Any] | None = None, *,
                        ess_def: str | None = None, band: float | None = None,
                        horizon: float | None = None) -> tuple[Row, ...]:
    """Rows of a set of responses (optionally cut to a shorter horizon)."""
    cfgs = configs if configs is not None else [c.config for c in exp.controllers]
    out = []
    for resp, cfg in zip(responses, cfgs):
        r = resp
        if horizon is not None:
            n = int(round(horizon / exp.dt)) + 1
            if n < len(resp.t):
                r = _truncate(resp, n)
        out.append(row_from_response(r, cfg, resp.label, ess_def=ess_def or exp.ess,
                                     band=band if band is not None else exp.settle_band,
                                     ess_window=exp.ess_window))
    return tuple(out)
