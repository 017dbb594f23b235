"""The measurement model of the simulator: quantisation, noise and delay of the sensor."""

from __future__ import annotations

import math
from dataclasses import dataclass

from .errors import ConfigError

__all__ = ["Sensor"]


@dataclass(frozen=True)
class Sensor:
    """Measurement model applied by the simulator.

    Parameters
    ----------
    quantum : float
        Quantisation step (round to nearest), e.g. 0.01 mm for the IPA's encoder; 0 = none.
    noise_std : float
        Standard deviation of additive Gaussian noise (before quantisation); 0 = none.
    seed : int
        Seed of the C core's noise generator (splitmix64 + Box-Muller); same seed, same noise.
    delay : int
        Measurement delay in control samples (0..64).

    Examples
    --------
    >>> from aiactl import PI, ipa_paper, simulate
    >>> from aiactl import Sensor
    >>> enc = Sensor(quantum=0.01, noise_std=0.005, seed=1)
    >>> resp = simulate(ipa_paper(), PI(), 100.0, t_end=1.0, dt=0.01, sensor=enc)
    >>> bool(abs(resp.ym[-1] * 100 - round(resp.ym[-1] * 100)) < 1e-9)   # whole counts
    True
    """

    quantum: float = 0.0
    noise_std: float = 0.0
    seed: int = 0
    delay: int = 0

    def __post_init__(self) -> None:
        for n in ("quantum", "noise_std"):
            v = float(getattr(self, n))
            if not (math.isfinite(v) and v >= 0):
                raise ConfigError(f"sensor {n} must be finite and >= 0, got {v}")
            object.__setattr__(self, n, v)
        if not isinstance(self.seed, int) or self.seed < 0 or self.seed >= 2**64:
            raise ConfigError(f"sensor seed must be an integer in [0, 2^64), got {self.seed!r}")
        if not isinstance(self.delay, int) or not 0 <= self.delay <= 64:
            raise ConfigError(f"sensor delay must be an integer number of samples in 0..64, got {self.delay!r}")
