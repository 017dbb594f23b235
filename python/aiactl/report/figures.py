"""Figures of a setting (matplotlib, Agg, no pyplot state): PNG and SVG bytes.

* ``fig6_output``   outputs of all controllers, full horizon and the first second (Fig. 6)
* ``fig7_error``    |e(t)| on a log scale (Fig. 7)
* ``fig8_indices``  grouped bars of Ess, IAE, ITAE (Fig. 8)
* ``gains``         Kp(t), Ki(t), eta(t) of the adaptive controllers
* ``control``       u(t) of all controllers
* ``grid``          nonlinear-gain grid: ITAE ratio and overshoot difference to the baseline

Traces are thinned for plotting (dense where they change fast, always keeping
the peak), so the SVG files stay small.
"""

from __future__ import annotations

import io
import math
from typing import Any, Sequence

import numpy as np

__all__ = ["setting_figures", "render", "FIGURE_CAPTIONS", "plot_indices"]

FIGURE_CAPTIONS = {
    "fig6_output": "Fig. 6 — position y(t) of every controller for the 100 mm step; right: zoom on the first second (on the first seconds when the transient is slower)",
    "fig7_error": "Fig. 7 — error |r − y(t)| (log scale)",
    "fig8_indices": "Fig. 8 — error indices Ess, IAE and ITAE (log scale)",
    "gains": "Adaptive gains Kp(t), Ki(t) and adaptation gain η(t)",
    "control": "Control output u(t)",
    "grid": "Nonlinear gain over (k_n, e_max): ITAE and overshoot relative to η = 1 (grey hatched: diverged)",
}


def _figure(w: float, h: float) -> Any:
    from matplotlib.figure import Figure
    return Figure(figsize=(w, h), layout="constrained")


def render(fig: Any, dpi: int = 110) -> tuple[bytes, bytes]:
    """PNG and SVG bytes of a figure (SVG with a fixed hash salt and no date: reproducible)."""
    import matplotlib
    with matplotlib.rc_context({"svg.hashsalt": "aiactl", "svg.fonttype": "none"}):
        png = io.BytesIO()
        fig.savefig(png, format="png", dpi=dpi, metadata={"Software": None})
        fig.set_layout_engine("none")  # keep the constrained layout just computed: no second pass
        svg = io.BytesIO()
        fig.savefig(svg, format="svg", metadata={"Date": None, "Creator": None})
    return png.getvalue(), svg.getvalue()


def _colors(n: int) -> list[Any]:
    from matplotlib import colormaps
    cmap = colormaps["tab10"]
    return [cmap(i % 10) for i in range(n)]


def _valid(resp: Any) -> int:
    """Number of valid samples (a diverged run is NaN after it stopped)."""
    d = int(resp.summary.get("diverged_at", -1))
    return d if d >= 0 else len(resp.t)


def _lin_idx(n: int, t: np.ndarray, t_split: float, dense: int = 4000, sparse: int = 1500,
             keep: Sequence[int] = ()) -> np.ndarray:
    k = int(np.searchsorted(t[:n], t_split, side="right"))
    a = np.linspace(0, max(k - 1, 0), min(k, dense)).astype(int) if k > 0 else np.zeros(0, int)
    b = np.linspace(k, n - 1, min(max(n - k, 0), sparse)).astype(int) if n > k else np.zeros(0, int)
    idx = np.unique(np.concatenate([a, b, np.asarray([i for i in keep if 0 <= i < n], int)]))
    return idx


def _log_idx(n: int, pts: int = 3000) -> np.ndarray:
    if n <= 2:
        return np.arange(1, n)
    return np.unique(np.geomspace(1, n - 1, min(pts, n - 1)).astype(int))


def fig6_output(responses: Sequence[Any], title: str, unit: str = "mm") -> Any:
    fig = _figure(11, 4.2)
    ax1, ax2 = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.3, 1]})
    cols = _colors(len(responses))
    r0 = responses[0]
    tmax = float(r0.t[-1])
    tr = 0.0  # latest time any controller first gets within 2 % of the step of the reference
    for r in responses:
        n = _valid(r)
        step = abs(r.reference.r_final - r.reference.r_initial)
        near = np.flatnonzero(np.abs(r.r[:n] - r.y[:n]) <= 0.02 * step)
        tr = max(tr, float(r.t[near[0]]) if near.size else 0.0)
    z = min(1.0 if tr < 0.5 else float(math.ceil(2.0 * tr)), tmax)  # the first second, or the slower transient
    peak = 0.0
    for resp, c in zip(responses, cols):
        n = _valid(resp)
        if n < 2:
            continue
        ipk = int(np.nanargmax(resp.y[:n]))
        idx = _lin_idx(n, resp.t, z, keep=(ipk,))
        lab = resp.label + (" (diverged)" if n < len(resp.t) else "")
        ax1.plot(resp.t[idx], resp.y[idx], color=c, lw=1.2, label=lab)
        zi = idx[resp.t[idx] <= z]
        ax2.plot(resp.t[zi], resp.y[zi], color=c, lw=1.2)
        peak = max(peak, float(np.nanmax(resp.y[:n])))
    for ax in (ax1, ax2):
        ax.plot([r0.t[0], tmax], [r0.r[-1]] * 2, "k--", lw=0.8, label="reference" if ax is ax1 else None)
        ax.set_xlabel("time t (s)")
        ax.grid(alpha=0.3)
    ax1.set_ylabel(f"position y ({unit})")
    ax1.set_title(title, fontsize=10)
    ax2.set_xlim(0, z)
    rf = float(r0.r[-1])
    ax2.set_ylim(rf * 0.9, max(rf * 1.01, min(peak, rf * 1.5)) + 0.01 * abs(rf))
    ax2.set_title(f"zoom: first {z:g} s", fontsize=10)
    ax1.legend(fontsize=7.5, loc="lower right")
    return fig


def _time_axes(ax: Any, ylabel: str, title: str) -> None:
    """Labels, title, grid and legend of a plot against time with many lines."""
    ax.set_xlabel("time t (s)")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7.5, ncol=2)


def fig7_error(responses: Sequence[Any], title: str, unit: str = "mm") -> Any:
    fig = _figure(8, 4.2)
    ax = fig.subplots()
    for resp, c in zip(responses, _colors(len(responses))):
        n = _valid(resp)
        if n < 2:
            continue
        idx = np.unique(np.concatenate([_log_idx(n), _lin_idx(n, resp.t, 0.0, 0, 2000)]))
        e = np.abs(resp.r[idx] - resp.y[idx])
        ax.plot(resp.t[idx], np.maximum(e, 1e-7), color=c, lw=1.1, label=resp.label)
    ax.set_yscale("log")
    _time_axes(ax, f"|r − y| ({unit})", title)
    return fig


def plot_indices(labels: Sequence[str], values: dict[str, Sequence[float]], title: str) -> Any:
    """Grouped bars (groups = indices, bars = controllers), log scale; NaN shown as 'div.'."""
    fig = _figure(9, 4.2)
    ax = fig.subplots()
    groups = list(values)
    n = len(labels)
    width = 0.8 / max(n, 1)
    cols = _colors(n)
    finite = [v for g in groups for v in values[g] if math.isfinite(v) and v > 0]
    floor = min(finite) / 3 if finite else 1e-6
    for i, (lab, c) in enumerate(zip(labels, cols)):
        xs = np.arange(len(groups)) + (i - (n - 1) / 2) * width
        ys = [values[g][i] for g in groups]
        hs = [y if math.isfinite(y) and y > 0 else np.nan for y in ys]
        ax.bar(xs, hs, width, color=c, label=lab)
        for x, y in zip(xs, ys):
            if not (math.isfinite(y) and y > 0):
                ax.text(x, floor * 1.3, "div.", rotation=90, ha="center", va="bottom", fontsize=7)
    ax.set_yscale("log")
    ax.set_xticks(np.arange(len(groups)), groups)
    ax.set_ylabel("value (Ess in mm, IAE in mm·s, ITAE in mm·s²)")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3, axis="y", which="both")
    ax.legend(fontsize=7.5, ncol=2)
    return fig


def fig_gains(responses: Sequence[Any], adaptive: Sequence[bool], title: str, logt: bool = True) -> Any | None:
    sel = [(r, c) for r, c, a in zip(responses, _colors(len(responses)), adaptive) if a]
    if not sel:
        return None
    fig = _figure(11, 3.8)
    axs = fig.subplots(1, 3)
    cap = 1e12
    capped = False
    for resp, c in sel:
        n = _valid(resp)
        idx = _log_idx(n) if logt else _lin_idx(n, resp.t, 0.0, 0, 3000)
        if idx.size == 0:
            continue
        t = resp.t[idx]
        kp = np.asarray(resp.kp[idx], dtype=float)
        if np.any(~np.isfinite(kp) | (np.abs(kp) > cap)):
            capped = True
            kp = np.where(np.isfinite(kp), np.clip(kp, -cap, cap), cap)
        axs[0].plot(t, kp, color=c, lw=1.1, label=resp.label)
        axs[1].plot(t, resp.ki[idx], color=c, lw=1.1)
        axs[2].plot(t, resp.eta[idx], color=c, lw=1.1)
    for ax, name in zip(axs, ("Kp (command/mm)", "Ki (command/(mm·s))", "η (–)")):
        if logt:
            ax.set_xscale("log")
        ax.set_xlabel("time t (s)")
        ax.set_ylabel(name)
        ax.grid(alpha=0.3, which="both")
    with np.errstate(invalid="ignore", over="ignore"):
        kmax = max((float(np.nanmax(np.abs(r.kp[:_valid(r)]))) for r, _ in sel if _valid(r) > 0), default=1.0)
    if kmax > 1e3:
        axs[0].set_yscale("log")
    if capped:
        axs[0].set_title(f"Kp shown up to {cap:.0e} (it grows to {kmax:.3g})", fontsize=8)
    axs[0].legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    return fig


def fig_control(responses: Sequence[Any], title: str, unit: str = "command", logt: bool = True) -> Any:
    fig = _figure(8, 4.2)
    ax = fig.subplots()
    umax = 0.0
    for resp, c in zip(responses, _colors(len(responses))):
        n = _valid(resp)
        idx = _log_idx(n) if logt else np.arange(n) if n <= 4000 else _lin_idx(n, resp.t, 0.0, 0, 4000)
        if idx.size == 0:
            continue
        ax.plot(resp.t[idx], resp.u[idx], color=c, lw=1.0, label=resp.label)
        umax = max(umax, float(np.nanmax(np.abs(resp.u[:n]))))
    if logt:
        ax.set_xscale("log")
    if umax > 1e3:
        ax.set_yscale("symlog", linthresh=10.0)
    _time_axes(ax, f"control u ({unit})", title)
    return fig


def fig_grid(g: Any, title: str) -> Any:
    """Heatmaps of log10(ITAE / ITAE_baseline) and OS - OS_baseline, centred on the baseline."""
    from matplotlib.colors import Normalize, TwoSlopeNorm
    from matplotlib.patches import Rectangle
    fig = _figure(11, 4.6)
    axs = fig.subplots(1, 2)
    b = g.baseline
    with np.errstate(divide="ignore", invalid="ignore"):
        lr = np.log10(g.itae / b["itae"]) if b["itae"] and math.isfinite(b["itae"]) else np.full(g.itae.shape, np.nan)
    od = g.os - b["os"] if math.isfinite(b["os"]) else np.full(g.os.shape, np.nan)
    panels = ((lr, "log10(ITAE / ITAE of " + g.baseline_label + ")", "{:+.2f}"),
              (od, "OS − OS of " + g.baseline_label + " (points)", "{:+.2g}"))
    for ax, (data, name, tfmt) in zip(axs, panels):
        d = np.where(g.diverged, np.nan, data)
        fin = d[np.isfinite(d)]
        lim = float(np.max(np.abs(fin))) if fin.size else 1.0
        lim = lim if lim > 0 else 1e-9
        lo, hi = (float(fin.min()), float(fin.max())) if fin.size else (-lim, lim)
        if lo < 0 < hi:
            norm: Any = TwoSlopeNorm(vcenter=0.0, vmin=lo, vmax=hi)
        else:
            norm = Normalize(-lim, lim)
        m = np.ma.masked_invalid(d)
        im = ax.pcolormesh(np.arange(len(g.e_max) + 1) - 0.5, np.arange(len(g.k_n) + 1) - 0.5, m,
                           cmap="RdBu_r", norm=norm, shading="flat")
        for i in range(len(g.k_n)):
            for j in range(len(g.e_max)):
                if not np.isfinite(d[i, j]):
                    ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, facecolor="0.75", edgecolor="0.45",
                                           hatch="///", lw=0))
                    ax.text(j, i, "div." if g.diverged[i, j] else "—", ha="center", va="center", fontsize=6.5)
                else:
                    ax.text(j, i, tfmt.format(d[i, j]), ha="center", va="center", fontsize=6.5)
        if fin.size and lo < 0 < hi and min(d.shape) > 1:
            ax.contour(np.arange(len(g.e_max)), np.arange(len(g.k_n)), np.ma.masked_invalid(d),
                       levels=[0.0], colors="k", linewidths=1.0)
        ax.set_xticks(range(len(g.e_max)), [f"{v:g}" for v in g.e_max])
        ax.set_yticks(range(len(g.k_n)), [f"{v:g}" for v in g.k_n])
        ax.set_xlabel("e_max (mm)")
        ax.set_ylabel("k_n (1/mm)")
        ax.set_title(name, fontsize=9)
        fig.colorbar(im, ax=ax, shrink=0.85, label="blue: better than baseline, red: worse")
    fig.suptitle(title, fontsize=10)
    return fig


def setting_figures(res: Any) -> dict[str, tuple[bytes, bytes]]:
    """All figures of one :class:`~aiactl.experiment.SettingResult`: name -> (png, svg)."""
    if not res.responses:
        return {}
    exp = res.experiment
    unit = getattr(exp.plant, "output_unit", "mm")
    uunit = getattr(exp.plant, "input_unit", "command")
    if exp.setting in ("hardware", "physics"):
        uunit = "% duty"
    tag = f"{exp.title}"
    logt = exp.dt < 1e-3  # fast adaptation (ms) only resolved on a log time axis
    out: dict[str, tuple[bytes, bytes]] = {}
    figs: dict[str, Any] = {
        "fig6_output": fig6_output(res.responses, tag, unit),
        "fig7_error": fig7_error(res.responses, tag, unit),
        "fig8_indices": plot_indices([r.label for r in res.rows],
                                     {"Ess": [r.ess for r in res.rows], "IAE": [r.iae for r in res.rows],
                                      "ITAE": [r.itae for r in res.rows]}, tag),
        "control": fig_control(res.responses, tag, uunit, logt),
    }
    g = fig_gains(res.responses, [c.adaptive for c in exp.controllers], tag, logt)
    if g is not None:
        figs["gains"] = g
    if res.grid is not None:
        figs["grid"] = fig_grid(res.grid, tag)
    for k, f in figs.items():
        out[k] = render(f)
    return out
