"""The interactive tuner: ``aiactl tuner`` in the browser, :class:`Tuner` in a Jupyter notebook.

The page (Panel widgets and server, Bokeh plots) is in :mod:`aiactl.tuner.app`;
what it computes, without any widget, in :mod:`aiactl.tuner.engine`.  Panel and
Bokeh come with the ``tuner`` extra: ``pip install 'aiactl[tuner]'``.

In a notebook::

    import panel as pn
    pn.extension()
    from aiactl.tuner import Tuner
    t = Tuner()          # or Tuner("best.toml"): a file `aiactl simulate --config` reads
    t.panel()            # the page in the cell
"""

from __future__ import annotations

from typing import Any

from . import engine

__all__ = ["Tuner", "serve", "engine", "MISSING"]

#: The message when Panel or Bokeh is not installed.
MISSING = "the tuner needs Panel and Bokeh: pip install 'aiactl[tuner]'"


def _app() -> Any:
    try:
        from . import app
    except ImportError as exc:
        from ..errors import ConfigError
        raise ConfigError(f"{MISSING} ({exc})") from None
    return app


def Tuner(*args: Any, **kwargs: Any) -> Any:  # noqa: N802 (it reads as the class it makes)
    """The tuner's page for a notebook: :class:`aiactl.tuner.app.Tuner` (Panel and Bokeh needed).

    Parameters
    ----------
    *args, **kwargs
        Those of :class:`aiactl.tuner.app.Tuner` (a starting set-up or file).

    Returns
    -------
    aiactl.tuner.app.Tuner
    """
    return _app().Tuner(*args, **kwargs)


def serve(config: Any = None, *, port: int = 0, address: str = "127.0.0.1", show: bool = False,
          ready: Any = None) -> None:
    """Serve the tuner's page until interrupted (what ``aiactl tuner`` runs).

    Parameters
    ----------
    config : str, Path or Setup, optional
        Starting set-up: a single-run TOML or a plant TOML (default: the paper's plant and PI).
        It is read once here, so a bad file is reported before the server starts.
    port : int
        TCP port; 0 picks a free one.
    address : str
        Interface to listen on (default loopback only).
    show : bool
        Open the page in a browser.
    ready : callable, optional
        Called with the page's URL once the server listens.
    """
    from .server import serve as _serve
    _app()
    _serve(config, port=port, address=address, show=show, ready=ready)
