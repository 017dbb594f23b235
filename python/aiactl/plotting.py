"""Plots of responses.

A figure saved to a path is built without pyplot (no global state, nothing to
close, the user's backend untouched); without a path, pyplot is used so the
figure can be shown interactively.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from ._toml import atomic_write_bytes

__all__ = ["plot_response", "save_figure"]


def _plt() -> Any:
    """pyplot, with whatever backend the user has (never switched here)."""
    import matplotlib.pyplot as plt
    return plt


def new_figure(nrows: int, ncols: int = 1, *, figsize: tuple[float, float], interactive: bool,
               **kw: Any) -> tuple[Any, Any]:
    """(figure, axes): a pyplot figure if interactive, else a standalone Figure for saving."""
    if interactive:
        return _plt().subplots(nrows, ncols, figsize=figsize, **kw)
    from matplotlib.figure import Figure
    fig = Figure(figsize=figsize)
    return fig, fig.subplots(nrows, ncols, **kw)


def save_figure(fig: Any, path: str | Path) -> Path:
    """Save a figure atomically (temp file, then rename); format from the suffix."""
    import io
    p = Path(path)
    buf = io.BytesIO()
    fig.savefig(buf, format=p.suffix.lstrip(".") or "png", dpi=120, bbox_inches="tight")
    return atomic_write_bytes(p, buf.getvalue())


def _finish(fig: Any, title: str, path: str | Path | None) -> Any:
    """Title and tight layout; saved to path if given.  Returns the figure."""
    fig.suptitle(title)
    fig.tight_layout()
    if path is not None:
        save_figure(fig, path)
    return fig


def plot_response(resp: Any, path: str | Path | None = None, *, title: str | None = None) -> Any:
    """Output and reference, control output, and gains/eta of one response.

    Parameters
    ----------
    resp : Response
    path : str or Path, optional
        Save the figure there (PNG or SVG by suffix).
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    adaptive = bool(np.any(resp.kp != resp.kp[0]) or np.any(resp.ki != resp.ki[0]))
    rows = 3 if adaptive else 2
    fig, ax = new_figure(rows, 1, sharex=True, figsize=(8, 2.6 * rows), interactive=path is None)
    yu = getattr(resp.plant, "output_unit", "")
    uu = getattr(resp.plant, "input_unit", "")
    ax[0].plot(resp.t, resp.r, "k--", lw=1, label="reference r")
    ax[0].plot(resp.t, resp.y, lw=1.5, label="output y")
    ax[0].set_ylabel(f"position [{yu}]" if yu else "output")
    ax[0].legend(loc="lower right")
    ax[0].grid(alpha=0.3)
    ax[1].plot(resp.t, resp.u, lw=1, color="tab:red")
    ax[1].set_ylabel(f"u [{uu}]" if uu else "u")
    ax[1].grid(alpha=0.3)
    if adaptive:
        ax[2].plot(resp.t, resp.kp, label="Kp")
        ax[2].plot(resp.t, resp.ki, label="Ki")
        if np.any(resp.kd != 0):
            ax[2].plot(resp.t, resp.kd, label="Kd")
        ax[2].set_yscale("symlog")
        ax[2].set_ylabel("gains")
        ax[2].legend(loc="best")
        ax[2].grid(alpha=0.3)
    ax[-1].set_xlabel("time [s]")
    ctl = resp.controller
    return _finish(fig, title or f"{resp.label or ctl.TYPE}: {resp.reference.describe()}, dt = {resp.dt:g} s", path)
