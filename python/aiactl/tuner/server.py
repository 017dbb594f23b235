"""The tuner's server: one Panel (Bokeh/Tornado) server on loopback, one :class:`~aiactl.tuner.app.Tuner`
per browser session."""

from __future__ import annotations

import socket
from typing import Any, Callable

from . import engine as E


def free_port(address: str = "127.0.0.1") -> int:
    """A TCP port free on `address` now (the OS's choice)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((address, 0))
        return int(s.getsockname()[1])


def serve(config: Any = None, *, port: int = 0, address: str = "127.0.0.1", show: bool = False,
          ready: Callable[[str], None] | None = None) -> None:
    """Serve the page until interrupted (Ctrl-C or SIGTERM stop the server)."""
    import panel as pn

    from .app import Tuner, label_sliders

    start = config if isinstance(config, E.Setup) or config is None else E.setup_from_file(config)
    Tuner(start)  # the imports (scipy.signal, python-control) and a first run, before the first visitor
    port = port or free_port(address)
    url = f"http://{address}:{port}/"

    def page() -> Any:
        pn.extension(notifications=False)
        label_sliders(pn.state.curdoc)
        return Tuner(start).panel()

    server = pn.serve({"/": page}, port=port, address=address, show=False, start=False, title="aiactl tuner",
                      websocket_origin=[f"{address}:{port}", f"localhost:{port}"], threaded=False,
                      check_unused_sessions=2000, unused_session_lifetime=10000, verbose=False)
    server.start()
    if ready is not None:
        ready(url)
    if show:
        try:
            import webbrowser
            webbrowser.open(url)
        except Exception:  # noqa: BLE001 - no browser: the URL is printed anyway
            pass
    try:
        server.io_loop.start()
    finally:
        server.stop()
