"""aiactl.analysis against python-control, analytic margins and an independent frequency sweep."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

control = pytest.importorskip("control")

from aiactl import AIA, PI, PID, StateSpace, TransferFunction, ipa_paper, simulate  # noqa: E402
from aiactl.analysis import bode_data, frozen_gains, frozen_loop, margins  # noqa: E402

REL = 1e-6

# ten loops (plant, controller): fast/slow, lag, RHP zero, resonance, high order, SS, PID with filter
LOOPS = [
    (TransferFunction([1.0], [1.0, 1.0]), PI(kp=2.0, ki=1.0)),
    (TransferFunction([3.0], [0.05, 0.6, 1.0]), PI(kp=0.5, ki=2.0)),
    (ipa_paper(), PI(kp=2.0, ki=0.5)),
    (TransferFunction([-0.5, 1.0], [2.0, 3.0, 1.0]), PI(kp=0.8, ki=0.4)),
    (TransferFunction([10.0], [0.001, 0.111, 1.11, 1.0]), PI(kp=0.5, ki=0.8)),
    (TransferFunction([1.0], [0.1, 1.02, 0.3, 1.0]), PI(kp=0.1, ki=0.3)),  # resonance 1/(s^2 + 0.2 s + 1) and a lag
    (TransferFunction([2.0], [1.0, 4.0, 6.0, 4.0, 1.0]), PI(kp=0.3, ki=0.15)),
    (TransferFunction([5.0, 10.0], [1.0, 11.5, 15.5, 5.0]), PID(kp=1.0, ki=1.0, kd=0.05, d_filter_tau=0.01)),
    (StateSpace([[0.0, 1.0], [-4.0, -1.0]], [0.0, 1.0], [4.0, 0.0]), PI(kp=0.2, ki=0.5)),
    (TransferFunction([1.0], [0.5, 1.5, 1.0]), PID(kp=3.0, ki=2.0, kd=0.4, d_filter_tau=0.02)),
    (TransferFunction([1.0], [1.0, 1.0]), PID(kp=4.0, ki=2.0, kd=0.1, d_filter_n=10.0)),
]


def _sweep(L) -> tuple[float, float, float, float]:
    """gm, pm, wcg, wcp by a dense frequency sweep and root-finding on numpy's polynomial values."""
    num, den = np.asarray(L.num[0][0], float), np.asarray(L.den[0][0], float)

    def f(w):
        return np.polyval(num, 1j * w) / np.polyval(den, 1j * w)
    w = np.logspace(-4, 5, 40001)
    v = f(w)
    mag = np.abs(v) - 1
    crossings = [brentq(lambda x: abs(f(x)) - 1, w[i], w[i + 1], xtol=1e-15, rtol=1e-15)
                 for i in np.nonzero(np.sign(mag[:-1]) != np.sign(mag[1:]))[0]]
    pms = [np.remainder(np.angle(f(x), deg=True), 360) - 180 for x in crossings]
    im = v.imag
    w180 = [brentq(lambda x: f(x).imag, w[i], w[i + 1], xtol=1e-15, rtol=1e-15)
            for i in np.nonzero(np.sign(im[:-1]) != np.sign(im[1:]))[0]]
    w180 = [x for x in w180 if f(x).real < 0]
    gm, wcg = math.inf, math.nan
    if w180:
        g = [1 / abs(f(x)) for x in w180]
        i = int(np.argmin(np.abs(np.log(g))))
        gm, wcg = g[i], w180[i]
    i = int(np.argmin(np.abs(pms)))
    return gm, float(pms[i]), wcg, crossings[i]


def _close(a: float, b: float, rel: float = REL) -> bool:
    return (math.isinf(a) and math.isinf(b)) or (math.isnan(a) and math.isnan(b)) or abs(a - b) <= rel * abs(b)


@pytest.mark.parametrize("i", range(len(LOOPS)))
def test_margins_against_sweep_and_control(i: int) -> None:
    G, C = LOOPS[i]
    m = margins(G, C)
    L = frozen_loop(G, C)
    gm, pm, wcg, wcp = _sweep(L)
    assert _close(m.gm, gm) and _close(m.pm, pm) and _close(m.wcg, wcg) and _close(m.wcp, wcp), (m, gm, pm, wcg, wcp)
    # Ms: python-control's stability margin is the distance to -1, 1/Ms
    sm = control.stability_margins(L)[2]
    if math.isfinite(sm):  # python-control finds no interior minimum of |1 + L| when the peak is at w -> inf
        assert _close(m.ms, 1 / sm, 1e-6)
    else:
        assert abs(m.ms - 1.0) < 1e-5
    # bandwidth: python-control's on the closed loop (|T(0)| = 1 with the integrator)
    assert _close(m.bandwidth, float(control.bandwidth(control.feedback(L, 1))), 1e-6)
    # delay margin: the loop with that much more delay has a zero phase margin
    if m.pm > 0 and math.isfinite(m.delay_margin):
        Gd = TransferFunction(*_numden(G), delay=m.delay_margin)
        assert abs(margins(Gd, C).pm) < 1e-6


def _numden(G):
    if isinstance(G, TransferFunction):
        return G.num, G.den
    tf = control.ss2tf(control.ss(*G.matrices()[:2], np.reshape(G.C, (1, -1)), G.D))
    return tuple(np.asarray(tf.num[0][0], float)), tuple(np.asarray(tf.den[0][0], float))


@pytest.mark.parametrize("k,tau", [(1.0, 0.2), (2.5, 0.08), (0.3, 1.0)])
def test_integrator_with_delay_analytic(k: float, tau: float) -> None:
    """L = k e^{-tau s} / s: wcp = k, pm = 90 - k tau (deg), wcg = pi / (2 tau), gm = pi / (2 k tau)."""
    m = margins(TransferFunction([1.0], [1.0, 0.0], delay=tau), PI(kp=k, ki=0.0))
    assert _close(m.wcp, k) and _close(m.pm, 90 - math.degrees(k * tau))
    assert _close(m.wcg, math.pi / (2 * tau)) and _close(m.gm, math.pi / (2 * k * tau))
    assert _close(m.delay_margin, math.pi / (2 * k) - tau)


@pytest.mark.parametrize("tau", [0.02, 0.08, 0.15])
def test_delay_against_pade(tau: float) -> None:
    """Exact delay against python-control's margins of the loop with a Pade approximant of order 10."""
    G = TransferFunction([3.0], [0.05, 0.6, 1.0], delay=tau)
    C = PI(kp=0.5, ki=2.0)
    m = margins(G, C)
    gm, pm, _sm, wcg, wcp, _ = control.stability_margins(frozen_loop(G, C))
    assert _close(m.gm, gm) and _close(m.pm, pm) and _close(m.wcg, wcg) and _close(m.wcp, wcp)


def test_sampled_loop_is_the_simulator() -> None:
    """The sampled frozen loop (delay with a fraction) closed with unit feedback gives the C run's output."""
    G = TransferFunction([3.0], [0.05, 0.6, 1.0], delay=0.0837)
    C = PI(kp=0.2, ki=1.5, u_min=-1e6, u_max=1e6)
    dt = 0.01
    T = control.feedback(frozen_loop(G, C, dt=dt), 1)
    n = 300
    _, y = control.forced_response(T, np.arange(n) * dt, np.ones(n))
    resp = simulate(G, C, 1.0, t_end=(n - 1) * dt, dt=dt)
    assert np.max(np.abs(resp.y - y)) < 1e-9
    # and its margins from the exact sampled response equal python-control's on that loop
    m = margins(G, C, dt=dt)
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gm, pm, _sm, wcg, wcp, _ = control.stability_margins(frozen_loop(G, C, dt=dt), method="poly")
    assert _close(m.pm, pm, 1e-6) and _close(m.wcp, wcp, 1e-6) and _close(m.gm, gm, 1e-6)


def test_bode_and_frozen_adaptive() -> None:
    G = TransferFunction([3.0], [0.05, 0.6, 1.0])
    w, mag, ph = bode_data(G, PI(kp=1.0, ki=0.0), [0.0, 2.0, 10.0])
    assert np.allclose(mag, [3.0, 3 / abs(1 + 0.6j * 2 - 0.05 * 4), 3 / abs(1 + 6j - 5)])
    a = AIA(kp=0.5, ki=1.0, eta=1e-4)
    assert frozen_gains(G, a) == (0.5, 1.0, 0.0)
    kp, ki, _ = frozen_gains(G, a, t_freeze="final", reference=1.0)
    r = simulate(G, a, 1.0, t_end=10.0, dt=0.001)
    assert (kp, ki) == (float(r.kp[-1]), float(r.ki[-1])) and kp != 0.5
    assert margins(G, a, t_freeze="final").pm != margins(G, a).pm


def test_analyze_cli(tmp_path) -> None:
    from aiactl.cli import main
    cfg = tmp_path / "loop.toml"
    cfg.write_text('[plant]\ntype = "tf"\nnum = [3.0]\nden = [0.05, 0.6, 1.0]\ndelay = 0.08\n\n'
                   '[controller]\ntype = "pi"\nkp = 0.5\nki = 2.0\n')
    out = tmp_path / "an"
    import io
    import json
    from contextlib import redirect_stdout
    buf = io.StringIO()
    with redirect_stdout(buf):
        assert main(["analyze", str(cfg), "--json", "--out", str(out)]) == 0
    got = json.loads(buf.getvalue())
    m = margins(TransferFunction([3.0], [0.05, 0.6, 1.0], delay=0.08), PI(kp=0.5, ki=2.0))
    assert got["margins"]["pm"] == m.pm and got["delay"] == 0.08
    assert {p.name for p in out.iterdir()} >= {"margins.json", "bode.png", "nyquist.png", "sensitivity.png"}
    bad = tmp_path / "bad.toml"
    bad.write_text('[plant]\ntype = "pneumatic"\n\n[controller]\ntype = "pi"\n')
    assert main(["analyze", str(bad)]) == 2
