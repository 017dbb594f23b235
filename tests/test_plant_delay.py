"""Transport delay of TF/SS plants: exact sampled response, batch = single bit for bit, files, refusals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aiactl import PI, Step, TransferFunction, simulate, simulate_batch
from aiactl.errors import ConfigError
from aiactl.plant_io import plant_from_toml
from aiactl.plants import StateSpace, plant_to_toml
from aiactl._toml import loads
from aiactl.simulate import open_loop

# 3/(0.05 s^2 + 0.6 s + 1) = 60/((s + 2)(s + 10)): unit step response 3 (1 - (10 e^{-2t} - 2 e^{-10t}) / 8)
G0 = TransferFunction([3.0], [0.05, 0.6, 1.0])


def _exact(t: np.ndarray, u: np.ndarray, dt: float, tau: float) -> np.ndarray:
    """y(t) for the input u_k held over [k dt, (k+1) dt), delayed by tau (superposition of steps)."""
    def s(t: np.ndarray) -> np.ndarray:
        return np.where(t > 0, 3 * (1 - (10 * np.exp(-2 * t) - 2 * np.exp(-10 * t)) / 8), 0.0)
    du = np.diff(np.concatenate([[0.0], u]))
    return sum(du[j] * s(t - j * dt - tau) for j in range(u.size))


@pytest.mark.parametrize("tau,substeps", [(0.08, 1), (0.0837, 1), (0.0837, 3), (0.004, 1), (0.25, 4)])
def test_exact_response(tau: float, substeps: int) -> None:
    dt = 0.01
    rng = np.random.default_rng(3)
    u = np.repeat(rng.uniform(-1, 1, 12), 5)
    G = TransferFunction([3.0], [0.05, 0.6, 1.0], delay=tau)
    y = open_loop(G, u, dt, substeps=substeps)
    ref = _exact(np.arange(u.size) * dt, u, dt, tau)
    assert np.max(np.abs(y - ref)) < 1e-12


def test_pade_high_order() -> None:
    """The delayed step against python-control's Pade approximation of order 10 (the delay's peer)."""
    control = pytest.importorskip("control")
    tau, dt = 0.08, 0.001
    G = TransferFunction([3.0], [0.05, 0.6, 1.0], delay=tau)
    t = np.arange(800) * dt
    y = open_loop(G, np.ones(t.size), dt)
    num, den = control.pade(tau, 10)
    sys = control.tf([3.0], [0.05, 0.6, 1.0]) * control.tf(num, den)
    _, yp = control.step_response(sys, t)
    assert np.max(np.abs(y - yp)) < 2e-3  # the Pade step rings at the start; the exact check is above


def test_batch_bits_and_rest() -> None:
    """Delayed plants in a batch give the single run's bits; a reference starting away from 0 rests."""
    G = TransferFunction([3.0], [0.05, 0.6, 1.0], delay=0.0837)
    ctrl = PI(kp=0.2, ki=1.5)
    refs = [Step(final=1.0), Step(final=2.0, initial=1.0, t_step=0.5), Step(final=0.5)]
    plants = [G, G, TransferFunction([3.0], [0.05, 0.6, 1.0], delay=0.31)]
    b = simulate_batch(plants, ctrl, refs, t_end=4.0, dt=0.01, traces=True)
    for i in range(3):
        one = simulate(plants[i], ctrl, refs[i], t_end=4.0, dt=0.01)
        assert np.array_equal(one.y, b.response(i).y) and np.array_equal(one.u, b.response(i).u)
    # at rest at 1.0 until the step, then nothing for the delay
    y1 = b.response(1).y
    assert np.allclose(y1[:59], 1.0, atol=1e-12) and y1[59] > 1.0 + 1e-6
    assert abs(y1[-1] - 2.0) < 0.1


def test_float_runs() -> None:
    G = TransferFunction([3.0], [0.05, 0.6, 1.0], delay=0.08)
    r = simulate(G, PI(kp=0.2, ki=1.5), 1.0, t_end=4.0, dt=0.01, precision="float")
    d = simulate(G, PI(kp=0.2, ki=1.5), 1.0, t_end=4.0, dt=0.01)
    assert np.max(np.abs(r.y - d.y)) < 1e-4


def test_toml_round_trip_and_refusals() -> None:
    G = plant_from_toml({"type": "tf", "num": [3.0], "den": [0.05, 0.6, 1.0], "delay": 0.08})
    assert G.delay == 0.08
    assert plant_from_toml(loads(plant_to_toml(G))["plant"]) == G
    S = plant_from_toml({"type": "ss", "A": [[-1.0]], "B": [1.0], "C": [1.0], "delay": 0.5})
    assert S.delay == 0.5 and G.as_state_space().delay == 0.08
    with pytest.raises(ConfigError, match="delay"):
        TransferFunction([1.0], [1.0, 1.0], delay=-0.1)
    with pytest.raises(ConfigError, match="delay"):
        StateSpace([[-1.0]], [1.0], [1.0], delay=math.nan)
    assert "exp(-0.08 s)" in str(G)
