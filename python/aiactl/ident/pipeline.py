"""The paper's identification pipeline as a plant: drive a plant of ours the way the paper
drove the rig (a step on the valve command, 2000 samples at 0.01 s, 1200 for estimation and
800 for validation), fit a transfer function, and use the fitted model as the plant.

TOML (``[plant]`` of an experiment or run file)::

    kind = "identified"
    source = { kind = "pneumatic", preset = "default" }   # any [plant] table
    signal = "step"        # step | multistep | prbs
    amplitude = 62.0       # command units (% duty for the pneumatic plant)
    samples = 2000
    dt = 0.01
    n_est = 1200
    poles = 3
    zeros = 2
    quantum = 0.01         # output quantisation (encoder), 0 = none
    noise_std = 0.0
    seed = 0

The fit is deterministic (seeded noise, deterministic optimiser), so the same table always
gives the same model.  The fitted model's name records its fit and coefficients.
"""

from __future__ import annotations

import functools
import math
from typing import Any, Callable, Mapping

from ..errors import ConfigError
from ..plants import TransferFunction
from ._ctfit import fit_tf
from .opendata import plant_data

__all__ = ["identified_plant_from_toml", "IDENTIFIED_KEYS"]

IDENTIFIED_KEYS = {"kind", "name", "source", "signal", "amplitude", "samples", "dt", "n_est", "poles",
                   "zeros", "quantum", "noise_std", "seed", "input_unit", "output_unit"}


def _freeze(x: Any) -> Any:
    if isinstance(x, Mapping):
        return tuple(sorted((k, _freeze(v)) for k, v in x.items()))
    if isinstance(x, list):
        return tuple(_freeze(v) for v in x)
    return x


def _thaw(x: Any) -> Any:
    if isinstance(x, tuple) and all(isinstance(i, tuple) and len(i) == 2 and isinstance(i[0], str) for i in x):
        return {k: _thaw(v) for k, v in x}
    return x


def identified_plant_from_toml(table: Mapping[str, Any], source: str = "[plant]", *,
                               read_plant: Callable[[Mapping[str, Any], str], Any]) -> Any:
    """Identify a plant the paper's way and return the fitted :class:`~aiactl.plants.TransferFunction`.

    `read_plant` builds the source plant from its table (:func:`aiactl.plant_io.plant_from_toml`,
    which calls this function for ``kind = "identified"``: passed in, so that this package
    does not import the reader of plant files).
    """
    extra = set(table) - IDENTIFIED_KEYS
    if extra:
        raise ConfigError(f"unknown key(s) {sorted(extra)} for kind = 'identified'; accepted: "
                          f"{sorted(IDENTIFIED_KEYS - {'kind'})}", source)
    if "source" not in table or not isinstance(table["source"], Mapping):
        raise ConfigError("kind = 'identified' needs a 'source' plant table, e.g. "
                          "source = { kind = \"pneumatic\", preset = \"default\" }", source)
    opts = {k: table[k] for k in table if k not in ("kind", "source", "name", "input_unit", "output_unit")}
    for k in ("samples", "n_est", "poles", "zeros", "seed"):
        if k in opts and (isinstance(opts[k], bool) or not isinstance(opts[k], int)):
            raise ConfigError(f"{k} must be an integer, got {opts[k]!r}", f"{source}.{k}")
    for k in ("amplitude", "dt", "quantum", "noise_std"):
        if k in opts and (isinstance(opts[k], bool) or not isinstance(opts[k], (int, float))
                          or not math.isfinite(float(opts[k]))):
            raise ConfigError(f"{k} must be a finite number, got {opts[k]!r}", f"{source}.{k}")
    return _identify(_freeze(dict(table["source"])), _freeze(opts), source, read_plant)


@functools.lru_cache(maxsize=16)
def _identify(src: Any, opts_frozen: Any, source: str, read_plant: Callable[[Mapping[str, Any], str], Any]) -> Any:
    opts = dict(_thaw(opts_frozen)) if opts_frozen else {}
    plant = read_plant(_thaw(src), f"{source}.source")
    signal = opts.get("signal", "step")
    if signal not in ("step", "multistep", "prbs"):
        raise ConfigError(f"signal must be step, multistep or prbs, got {signal!r}", f"{source}.signal")
    data = plant_data(plant, signal, int(opts.get("samples", 2000)), float(opts.get("dt", 0.01)),
                      float(opts.get("amplitude", 1.0)), noise=float(opts.get("noise_std", 0.0)),
                      seed=int(opts.get("seed", 0)), quantum=float(opts.get("quantum", 0.0)))
    n_poles, n_zeros = int(opts.get("poles", 3)), int(opts.get("zeros", 2))
    if n_poles < 1 or not 0 <= n_zeros <= n_poles:
        raise ConfigError(f"need poles >= 1 and 0 <= zeros <= poles, got {n_poles}, {n_zeros}", source)
    model = fit_tf(data, n_poles, n_zeros, n_est=opts.get("n_est"), diagnose=False)  # the plant keeps no warnings
    tf = TransferFunction(tuple(float(v) for v in model.num), tuple(float(v) for v in model.den),
                          input_unit=getattr(plant, "input_unit", "command"), output_unit="mm")
    fv = "n/a" if math.isnan(model.fit_val) else f"{model.fit_val:.2f} %"
    name = (f"identified from {getattr(plant, 'name', 'plant')} ({signal} {float(opts.get('amplitude', 1.0)):g}, "
            f"{len(data)} samples at {data.dt:g} s): G(s) = {tf}; DC gain {tf.dc_gain():.4g}; "
            f"fit {model.fit_est:.2f} % estimation / {fv} validation"
            + ("; NOT STABLE" if not model.stable else ""))
    return TransferFunction(tf.num, tf.den, name=name, input_unit=tf.input_unit, output_unit="mm")
