"""Open-loop identification data from a plant of ours driven by a test signal."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..errors import ConfigError
from ..simulate import open_loop
from ._data import IOData
from ._signals import make_data, multistep_signal, prbs_signal, step_signal

__all__ = ["plant_data", "open_loop"]


def plant_data(plant: Any, signal: str, n: int, dt: float, amplitude: float, *, noise_std: float = 0.0,
               seed: int = 0, quantum: float = 0.0, prbs_bit: float = 0.5, prbs_order: int = 7) -> IOData:
    """Open-loop data from a plant of ours driven by a test signal (exact ZOH, C core for the physics plant).

    ``noise_std`` is the output noise standard deviation (as ``[sensor] noise_std`` and
    ``make_data``).
    """
    if n < 10:
        raise ConfigError(f"--samples must be >= 10, got {n}")
    if not (math.isfinite(dt) and dt > 0):
        raise ConfigError(f"--dt must be > 0, got {dt}")
    if not (math.isfinite(amplitude) and amplitude != 0 and abs(amplitude) <= 1e150):
        raise ConfigError(f"--amplitude must be a finite non-zero number up to 1e150, got {amplitude}")
    if not (math.isfinite(noise_std) and noise_std >= 0):
        raise ConfigError(f"--noise-std must be >= 0, got {noise_std}")
    if not (math.isfinite(prbs_bit) and prbs_bit > 0):
        raise ConfigError(f"--prbs-bit must be > 0 s, got {prbs_bit}")
    if prbs_order not in range(2, 25):
        raise ConfigError(f"--prbs-order must be in 2..24, got {prbs_order}")
    if signal == "step":
        u = step_signal(n, dt, amplitude)
    elif signal == "multistep":
        levels = amplitude * np.array([1.0, 0.5, 1.5, 0.25, 1.0])
        times = np.linspace(0.0, n * dt, len(levels), endpoint=False)
        u = multistep_signal(n, dt, levels, times)  # type: ignore[arg-type]
    else:
        u = prbs_signal(n, dt, amplitude, order=prbs_order, clock_period=max(1, int(round(prbs_bit / dt))),
                        seed=seed, levels="unipolar")

    def run(u_arr: np.ndarray) -> np.ndarray:
        return open_loop(plant, u_arr, dt, quantum)

    data = make_data(run, u, dt, noise_std=noise_std, seed=seed)
    return IOData(data.t, data.u, data.y, "t", "u", "y", source=f"{getattr(plant, 'name', 'plant')} {signal}")
