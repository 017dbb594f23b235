"""PNG plots of identification results (matplotlib, Agg canvas, no pyplot state)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from ._data import IOData
from ._diagnostics import ResponseBand
from ._models import DiscreteModel, TFModel, fit_percent, simulate_model
from ._validate import IC, ResidualAnalysis, compare, residual_analysis

__all__ = ["plot_fit", "plot_residuals", "plot_response"]


def _figure(width: float, height: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _save(fig, path: str | Path) -> Path:
    p = Path(path)
    if p.parent and not p.parent.exists():
        raise FileNotFoundError(f"directory {p.parent} does not exist; create it before plotting to {p}")
    from ..plotting import save_figure
    return save_figure(fig, p)


def plot_fit(
    model: TFModel | DiscreteModel,
    data: IOData,
    path: str | Path,
    *,
    title: str | None = None,
    initial_condition: IC = "model",
) -> Path:
    """Measured vs simulated output, estimation/validation regions marked.

    When ``data`` is the record the model was fitted to (same length as
    ``n_est + n_val``), the two regions are shaded and the fit of each is
    shown; otherwise one fit over the whole record is shown.  A lower panel
    shows the error ``y - yhat``.

    Parameters
    ----------
    model : TFModel or DiscreteModel
        The model, simulated with :func:`compare`.
    data : IOData
        The record (the model's sample time); its signal names label the axes.
    path : str or Path
        The image file; the format follows the suffix (``.png``, ``.svg``, ...).  It is
        written atomically; its folder must exist.
    title : str, optional
        Figure title; default: the model's order and method.
    initial_condition : {"model", "zero", "estimate"}
        How the simulation starts, see :func:`compare`.

    Returns
    -------
    Path
        The image written.

    Raises
    ------
    FileNotFoundError
        If the folder of ``path`` does not exist.
    DataError
        If the sample times of ``model`` and ``data`` differ.

    Examples
    --------
    The doctests run in a temporary folder, so the figure is written there:

    >>> from aiactl import ident
    >>> u = ident.prbs_signal(200, 0.05, order=5, clock_period=2)
    >>> data = ident.make_data(lambda v: ident.simulate_tf([2], [1, 1], v, 0.05), u, 0.05, noise_std=0.01, seed=1)
    >>> model = ident.fit_tf(data, 1, 0, n_spread=0)
    >>> out = ident.plot_fit(model, data, "fit.png", title="valve to position")
    >>> out.name, out.stat().st_size > 0
    ('fit.png', True)
    """
    yhat, fit_all = compare(model, data, initial_condition=initial_condition)
    fig = _figure(9.0, 5.0)
    ax, ax_e = fig.subplots(2, 1, sharex=True, height_ratios=[3, 1])
    t = data.t
    ne, nv = model.n_est, model.n_val
    same = len(data) == ne + nv and nv > 0
    if same:
        t_split = t[ne]
        ax.axvspan(t[0], t_split, color="tab:blue", alpha=0.07, lw=0)
        ax.axvspan(t_split, t[-1], color="tab:orange", alpha=0.09, lw=0)
        for a in (ax, ax_e):
            a.axvline(t_split, color="0.4", lw=0.8, ls="--")
        fe = fit_percent(data.y[:ne], yhat[:ne])
        fv = fit_percent(data.y[ne:], yhat[ne:])
        ax.text(0.01, 0.97, f"estimation: fit {fe:.2f} %", transform=ax.transAxes, va="top", color="tab:blue")
        ax.text(0.99, 0.97, f"validation: fit {fv:.2f} %", transform=ax.transAxes, va="top", ha="right",
                color="tab:orange")
    else:
        ax.text(0.01, 0.97, f"fit {fit_all:.2f} %", transform=ax.transAxes, va="top")
    ax.plot(t, data.y, color="0.25", lw=0.8, label=f"measured {data.output_name}")
    ax.plot(t, yhat, color="tab:red", lw=1.2, label="model (simulated)")
    ax.set_ylabel(data.output_name)
    ax.legend(loc="lower right", fontsize=8)
    if isinstance(model, TFModel):
        default_title = f"{model.n_poles} poles, {model.n_zeros} zeros ({model.method})"
    else:
        default_title = f"{model.kind.upper()} model, {model.a.size - 1} poles, nk = {model.nk}"
    ax.set_title(title or default_title, fontsize=10)
    ax_e.plot(t, data.y - yhat, color="tab:purple", lw=0.7)
    ax_e.axhline(0.0, color="0.5", lw=0.6)
    ax_e.set_ylabel("error")
    ax_e.set_xlabel(f"{data.time_name} (s)")
    return _save(fig, path)


def plot_residuals(
    model: TFModel | DiscreteModel,
    data: IOData,
    path: str | Path,
    *,
    max_lag: int | None = None,
    initial_condition: IC | None = None,
    analysis: ResidualAnalysis | None = None,
) -> Path:
    """Residual autocorrelation and input-residual cross-correlation with 99 % bounds.

    The titles state the verdicts of the whiteness (Ljung-Box) and independence tests
    of :func:`residual_analysis`.

    Parameters
    ----------
    model : TFModel or DiscreteModel
        The model whose residuals are tested.
    data : IOData
        The record the residuals are computed on.
    path : str or Path
        The image file (format from the suffix, written atomically; its folder must
        exist).
    max_lag : int, optional
        Largest lag (samples), as in :func:`residual_analysis` (default 25, or that of
        ``analysis``).
    initial_condition : {"model", "zero", "estimate"}, optional
        How the simulation starts, see :func:`compare` (default ``"model"``).  Not with
        ``analysis``, which already fixed it.
    analysis : ResidualAnalysis, optional
        The analysis of ``model`` on ``data`` already computed by
        :func:`residual_analysis` (it is then drawn, not recomputed).  It must cover
        ``data`` (one residual per sample) and, when ``max_lag`` is given, have that
        largest lag.

    Returns
    -------
    Path
        The image written.

    Raises
    ------
    FileNotFoundError
        If the folder of ``path`` does not exist.
    ValueError
        If ``analysis`` does not match ``data`` or ``max_lag``, or comes with
        ``initial_condition``.

    Examples
    --------
    The residuals of the right model: both titles say the tests pass.

    >>> from aiactl import ident
    >>> u = ident.prbs_signal(200, 0.05, order=5, clock_period=2)
    >>> data = ident.make_data(lambda v: ident.simulate_tf([2], [1, 1], v, 0.05), u, 0.05, noise_std=0.01, seed=1)
    >>> model = ident.fit_tf(data, 1, 0, n_spread=0)
    >>> ident.plot_residuals(model, data, "residuals.png", max_lag=10).name
    'residuals.png'
    """
    if analysis is None:
        ra = residual_analysis(model, data, 25 if max_lag is None else max_lag,
                               initial_condition="model" if initial_condition is None else initial_condition)
    else:
        ra = analysis
        if initial_condition is not None:
            raise ValueError("initial_condition cannot be given with analysis=: the analysis already fixed it "
                             "(pass it to residual_analysis)")
        if max_lag is not None and max_lag != ra.lags.size - 1:
            raise ValueError(f"max_lag = {max_lag} does not match the analysis, computed up to lag {ra.lags.size - 1}")
        if ra.residuals.size != len(data):
            raise ValueError(f"the analysis holds {ra.residuals.size} residuals but the data have {len(data)} "
                             "samples: it was computed on another record")
    fig = _figure(8.0, 5.5)
    ax1, ax2 = fig.subplots(2, 1)
    ax1.axhspan(-ra.bound, ra.bound, color="tab:blue", alpha=0.12, lw=0)
    ax1.vlines(ra.lags[1:], 0, ra.autocorr[1:], color="tab:blue")
    ax1.plot(ra.lags[1:], ra.autocorr[1:], "o", color="tab:blue", ms=3)
    ax1.axhline(0, color="0.4", lw=0.6)
    verdict = "white" if ra.white else "NOT white"
    ax1.set_title(
        f"residual autocorrelation: {verdict} (Ljung-Box {ra.ljung_box:.1f} vs {ra.ljung_box_threshold:.1f}), "
        f"{ra.n_outside}/{ra.lags.size - 1} lags outside +-{ra.bound:.3f}",
        fontsize=9,
    )
    ax1.set_xlabel("lag (samples)")
    if np.all(np.isfinite(ra.crosscorr)):
        ax2.axhspan(-ra.cross_bound, ra.cross_bound, color="tab:orange", alpha=0.15, lw=0)
        ax2.vlines(ra.cross_lags, 0, ra.crosscorr, color="tab:orange")
        ax2.plot(ra.cross_lags, ra.crosscorr, "o", color="tab:orange", ms=3)
        v2 = "independent" if ra.independent else "CORRELATED"
        ax2.set_title(
            f"input-residual cross-correlation: {v2} ({ra.cross_stat:.1f} vs {ra.cross_threshold:.1f}), "
            f"{ra.n_cross_outside}/{ra.cross_lags.size} lags outside +-{ra.cross_bound:.3f}",
            fontsize=9,
        )
    else:
        ax2.text(0.5, 0.5, "input is constant: cross-correlation test not applicable",
                 ha="center", va="center", transform=ax2.transAxes)
    ax2.axhline(0, color="0.4", lw=0.6)
    ax2.set_xlabel("lag (samples; > 0: residual after input)")
    return _save(fig, path)


def plot_response(model: TFModel, path: str | Path, *, band: ResponseBand | None = None,
                  true: tuple[ArrayLike, ArrayLike] | None = None) -> Path:
    """Step response and Bode plot of ``model`` with the 99 % confidence band.

    ``band`` defaults to :meth:`TFModel.response_band` (over twice the record).  ``true``
    optionally overlays a reference ``(num, den)``.  Without a band (parameters not
    determined) the plot says so.

    Parameters
    ----------
    model : TFModel
        The model; its ``dt`` and ``n_est`` mark the Nyquist frequency and the end of
        the estimation record.
    path : str or Path
        The image file (format from the suffix, written atomically; its folder must
        exist).
    band : ResponseBand, optional
        The responses to draw; default ``model.response_band()``.
    true : tuple of (array_like, array_like), optional
        ``(num, den)`` of a reference transfer function (descending powers of ``s``)
        drawn dashed, e.g. the true plant of simulated data.

    Returns
    -------
    Path
        The image written (``path``).

    Raises
    ------
    FileNotFoundError
        If ``path`` names a folder that does not exist (folders are not
        created).

    Examples
    --------
    The model and the true plant ``2/(s + 1)`` (dashed) in one figure:

    >>> from aiactl import ident
    >>> u = ident.prbs_signal(200, 0.05, order=5, clock_period=2)
    >>> data = ident.make_data(lambda v: ident.simulate_tf([2], [1, 1], v, 0.05), u, 0.05, noise_std=0.01, seed=1)
    >>> model = ident.fit_tf(data, 1, 0, n_spread=0)
    >>> path = ident.plot_response(model, "response.png", true=([2.0], [1.0, 1.0]))
    >>> path.name, path.exists()
    ('response.png', True)
    """
    b = band if band is not None else model.response_band()
    fig = _figure(9.0, 7.0)
    ax_s, ax_m, ax_p = fig.subplots(3, 1, height_ratios=[1.3, 1, 1])
    if b is None:
        for ax in (ax_s, ax_m, ax_p):
            ax.text(0.5, 0.5, "the data do not determine the parameters: no confidence band",
                    ha="center", va="center", transform=ax.transAxes)
        return _save(fig, path)
    # the model's transport delay: the step starts late, the phase lags by w delay
    tau = float(model.delay)
    ts = np.concatenate([[0.0], b.t + tau]) if tau > 0 else b.t
    st, sd = ((np.concatenate([[0.0], b.step]), np.concatenate([[0.0], b.step_std])) if tau > 0
              else (b.step, b.step_std))
    lag = np.degrees(b.w * tau)
    ax_s.fill_between(ts, st - b.z * sd, st + b.z * sd, color="tab:red", alpha=0.2,
                      lw=0, label="99 % band")
    ax_s.plot(ts, st, color="tab:red", lw=1.2, label="model" + (f" (delay {tau:g} s)" if tau > 0 else ""))
    ax_m.fill_between(b.w, b.mag_db - b.z * b.mag_db_std, b.mag_db + b.z * b.mag_db_std, color="tab:red",
                      alpha=0.2, lw=0)
    ax_m.semilogx(b.w, b.mag_db, color="tab:red", lw=1.2)
    ax_p.fill_between(b.w, b.phase_deg - lag - b.z * b.phase_deg_std, b.phase_deg - lag + b.z * b.phase_deg_std,
                      color="tab:red", alpha=0.2, lw=0)
    ax_p.semilogx(b.w, b.phase_deg - lag, color="tab:red", lw=1.2)
    if true is not None:
        num_t, den_t = (np.asarray(v, dtype=float) for v in true)
        ax_s.plot(b.t, simulate_model(num_t, den_t, np.ones(b.t.size), model.dt), "k--", lw=0.9, label="true")
        g = np.polyval(num_t, 1j * b.w) / np.polyval(den_t, 1j * b.w)
        ax_m.semilogx(b.w, 20 * np.log10(np.abs(g)), "k--", lw=0.9)
        ax_p.semilogx(b.w, np.degrees(np.unwrap(np.angle(g))), "k--", lw=0.9)
    ax_s.axvline(model.n_est * model.dt, color="0.5", lw=0.7, ls=":")
    ax_s.set_title(f"unit-step response, 99 % band (estimation record ends at {model.n_est * model.dt:g} s)",
                   fontsize=9)
    ax_s.set_xlabel("t (s)")
    ax_s.legend(loc="lower right", fontsize=8)
    ax_m.set_ylabel("|G| (dB)")
    ax_p.set_ylabel("phase (deg)")
    ax_p.set_xlabel("frequency (rad/s)")
    for ax in (ax_m, ax_p):
        ax.axvline(math.pi / model.dt, color="0.5", lw=0.7, ls=":")
    return _save(fig, path)
