"""aiactl: adaptive-interaction (AIA) PI control of pneumatic actuators.

The controllers run in a portable C99 core (``core/``), bound through cffi;
this package adds plants, closed-loop simulation, metrics, PSO tuning,
system identification and the paper's reproduction.

Examples
--------
>>> from aiactl import NonlinearAIA, PI, ipa_paper, simulate
>>> resp = simulate(ipa_paper(), PI(kp=27, ki=3.5), 100.0, t_end=5.0, dt=1e-3)
>>> resp.y.shape
(5001,)
"""

from ._version import __version__

from .controllers import AIA, PI, PID, Controller, NonlinearAIA, controller_from_toml  # noqa: E402
from .errors import ConfigError, CoreError  # noqa: E402
from .plant_io import load_plant, plant_from_toml  # noqa: E402
from .plants import StateSpace, TransferFunction, ipa_paper  # noqa: E402
from .references import ArrayReference, MultiStep, Ramp, Sine, Step  # noqa: E402
from .simulate import (FLAGS, POSITIONING_FIELDS, SUMMARY_FIELDS, TRACE_NAMES, BatchResult, BatchRunner,  # noqa: E402
                       Positioning, Response, Sensor, Traces, simulate, simulate_batch)

__all__ = [
    "__version__", "PI", "PID", "AIA", "NonlinearAIA", "Controller", "controller_from_toml",
    "TransferFunction", "StateSpace", "ipa_paper", "load_plant", "plant_from_toml",
    "Step", "MultiStep", "Ramp", "Sine", "ArrayReference",
    "Sensor", "Response", "BatchResult", "simulate", "simulate_batch", "FLAGS", "SUMMARY_FIELDS",
    "Positioning", "POSITIONING_FIELDS", "TRACE_NAMES", "Traces", "BatchRunner",
    "ConfigError", "CoreError",
]
