"""Identification experiments as a plant: drive a plant of ours the way one would drive a rig,
fit a transfer function, and use the fitted model as the plant (``[plant] type = "identified"``).

Two experiments (the ``experiment`` key):

* ``"open-loop"`` (default): the paper's pipeline.  A test signal on the command (a step, by
  default: the paper's "step input signal that injected into the valve"), 2000 samples at
  0.01 s, 1200 for estimation and 800 for validation, output-error fit (:func:`fit_tf`).
* ``"closed-loop"``: the plant held at ``operating_point`` by a gentle P (or PI) controller
  ``u = kp e + ki int e`` running every ``control_dt``, the reference a PRBS of
  ``+-reference_amplitude`` around the operating point with bits of ``bit`` seconds, logged
  every ``dt``; the plant fitted through the loop by :func:`fit_closed_loop` (``method =
  "indirect"``: from the reference, consistent under feedback; ``"direct"``: ``u -> y`` as if
  open loop, biased by the loop).  On an integrating plant with end stops (the pneumatic
  cylinder) this is the experiment that keeps the plant inside its stroke and its valves in
  their linear range (docs/real-actuator.md §8).

TOML (``[plant]`` of an experiment or run file)::

    type = "identified"
    source = { type = "pneumatic", preset = "default" }   # any [plant] table
    experiment = "open-loop"   # open-loop | closed-loop
    samples = 2000             # logged samples
    dt = 0.01                  # s, logging period
    n_est = 1200               # estimation samples (default 60 %); the rest validate
    poles = 3
    zeros = 2                  # closed loop: zeros < poles
    quantum = 0.01             # output quantisation (encoder), 0 = none
    noise_std = 0.0            # output noise (seeded)
    seed = 0                   # noise seed, and the PRBS phase
    # experiment = "open-loop" only
    signal = "step"            # step | multistep | prbs (on the command)
    amplitude = 62.0           # command units (% duty for the pneumatic plant)
    # experiment = "closed-loop" only (kp, reference_amplitude and bit are required)
    kp = 6.0                   # the identification controller, command units per output unit
    ki = 0.0
    operating_point = 100.0    # output units: the reference's centre (pneumatic plant; a linear one runs in deviations)
    reference_amplitude = 5.0  # output units: reference = operating_point +- this
    bit = 0.5                  # s, PRBS bit time (a multiple of dt)
    method = "indirect"        # indirect | direct
    control_dt = 0.001         # s, the loop's control period (dt a multiple of it; default dt)
    u_limit = 100.0            # the loop's command limit (default: none)

The fit is deterministic (seeded noise, deterministic optimiser), so the same table always
gives the same model; it is computed once per table (cached).  The fitted model's name records
the experiment, its fit and coefficients; :func:`identification_from_toml` returns the whole
record.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Mapping

import numpy as np

from ..controllers import PID
from ..errors import ConfigError
from ..plants import TransferFunction
from ..pneumatic import PneumaticPlant
from ..references import ArrayReference
from ..simulate import Sensor, simulate
from ._closedloop import fit_closed_loop
from ._ctfit import fit_tf
from ._data import DataError, IOData
from ._models import TFModel
from ._signals import PRBS_TAPS, prbs_signal
from .opendata import plant_data

__all__ = ["identified_plant_from_toml", "identification_from_toml", "Identification", "closed_loop_data",
           "IDENTIFIED_KEYS", "EXPERIMENTS"]

#: The experiments of ``type = "identified"``.
EXPERIMENTS = ("open-loop", "closed-loop")
_COMMON = {"type", "name", "source", "experiment", "samples", "dt", "n_est", "poles", "zeros", "quantum",
           "noise_std", "seed", "input_unit", "output_unit"}
_ONLY = {"open-loop": {"signal", "amplitude"},
         "closed-loop": {"kp", "ki", "operating_point", "reference_amplitude", "bit", "method", "control_dt",
                         "u_limit"}}
#: Every key of a ``type = "identified"`` table.
IDENTIFIED_KEYS = _COMMON | _ONLY["open-loop"] | _ONLY["closed-loop"]
_INTS = ("samples", "n_est", "poles", "zeros", "seed")
_NUMBERS = ("amplitude", "dt", "quantum", "noise_std", "kp", "ki", "operating_point", "reference_amplitude",
            "bit", "control_dt")


@dataclass(frozen=True, eq=False)
class Identification:
    """What an identification experiment did and what it fitted.

    Attributes
    ----------
    plant : TransferFunction
        The fitted model, as a plant (its name records the experiment and the fit).
    model : TFModel
        The fit itself (coefficients, fits, warnings, identifiability).
    experiment : str
        ``"open-loop"`` or ``"closed-loop"``.
    description : str
        The experiment in words (signal, controller, record).
    record : str
        What the record shows: the range of the output and the command, the time saturated or at an
        end stop.

    Examples
    --------
    >>> from aiactl.ident.pipeline import identification_from_toml
    >>> from aiactl import plant_from_toml
    >>> ident = identification_from_toml(
    ...     {"type": "identified", "source": {"type": "tf", "num": [2.0], "den": [1.0, 3.0, 0.0]},
    ...      "experiment": "closed-loop", "kp": 1.5, "reference_amplitude": 1.0, "bit": 0.3,
    ...      "samples": 2000, "poles": 2, "zeros": 0}, read_plant=plant_from_toml)
    >>> ident.experiment, [round(float(v), 1) for v in ident.plant.den]
    ('closed-loop', [1.0, 3.0, 0.0])
    """

    plant: TransferFunction
    model: TFModel
    experiment: str
    description: str
    record: str


def _src(source: str, key: str) -> str:
    """The source of a message about one key (``file:line: [plant] key``; the experiment reader
    moves the line to the key's)."""
    return f"{source} {key}"


def _whole(ratio: float) -> bool:
    return round(ratio) >= 1 and abs(ratio - round(ratio)) <= 1e-9 * ratio


def _check(table: Mapping[str, Any], source: str) -> tuple[Any, dict[str, Any]]:
    extra = set(table) - IDENTIFIED_KEYS
    if extra:
        k = sorted(extra)[0]
        raise ConfigError(f"unknown key {k!r} for type = 'identified'; accepted: "
                          f"{sorted(IDENTIFIED_KEYS - {'type'})}", _src(source, k))
    if "source" not in table or not isinstance(table["source"], Mapping):
        raise ConfigError("type = 'identified' needs a 'source' plant table, e.g. "
                          "source = { type = \"pneumatic\", preset = \"default\" }", source)
    experiment = table.get("experiment", "open-loop")
    if experiment not in EXPERIMENTS:
        raise ConfigError(f"experiment must be one of {list(EXPERIMENTS)}, got {experiment!r}",
                          _src(source, "experiment"))
    other = EXPERIMENTS[1 - EXPERIMENTS.index(experiment)]
    wrong = sorted(set(table) & _ONLY[other])
    if wrong:
        raise ConfigError(f"{wrong[0]} is a key of experiment = {other!r}, not of {experiment!r}",
                          _src(source, wrong[0]))
    opts = {k: table[k] for k in table if k not in ("type", "source", "name", "input_unit", "output_unit")}
    for k in _INTS:
        if k in opts and (isinstance(opts[k], bool) or not isinstance(opts[k], int) or opts[k] < 0):
            raise ConfigError(f"{k} must be an integer >= 0, got {opts[k]!r}", _src(source, k))
    for k in _NUMBERS:
        if k in opts and (isinstance(opts[k], bool) or not isinstance(opts[k], (int, float))
                          or not math.isfinite(float(opts[k]))):
            raise ConfigError(f"{k} must be a finite number, got {opts[k]!r}", _src(source, k))
    for k in ("dt", "bit", "control_dt", "reference_amplitude"):
        if k in opts and not float(opts[k]) > 0:
            raise ConfigError(f"{k} must be > 0, got {opts[k]!r}", _src(source, k))
    for k in ("quantum", "noise_std"):
        if k in opts and float(opts[k]) < 0:
            raise ConfigError(f"{k} must be >= 0, got {opts[k]!r}", _src(source, k))
    if "signal" in opts and opts["signal"] not in ("step", "multistep", "prbs"):
        raise ConfigError(f"signal must be step, multistep or prbs, got {opts['signal']!r}", _src(source, "signal"))
    if "method" in opts and opts["method"] not in ("indirect", "direct"):
        raise ConfigError(f"method must be 'indirect' or 'direct', got {opts['method']!r}", _src(source, "method"))
    if "u_limit" in opts:
        u = opts["u_limit"]
        if isinstance(u, bool) or not isinstance(u, (int, float)) or not float(u) > 0:
            raise ConfigError(f"u_limit must be a number > 0 (inf: no limit), got {u!r}", _src(source, "u_limit"))
    n_poles, n_zeros = int(opts.get("poles", 3)), int(opts.get("zeros", 2))
    if n_poles < 1:
        raise ConfigError(f"poles must be >= 1, got {n_poles}", _src(source, "poles"))
    if experiment == "closed-loop":
        for k in ("kp", "reference_amplitude", "bit"):
            if k not in opts:
                raise ConfigError(f"experiment = 'closed-loop' needs {k} (the identification controller's gain "
                                  "kp, the reference PRBS amplitude and its bit time bit, s)", _src(source, k))
        if float(opts["kp"]) == 0.0 and float(opts.get("ki", 0.0)) == 0.0:
            raise ConfigError("the identification controller needs kp != 0 (or ki != 0)", _src(source, "kp"))
        if n_zeros >= n_poles:
            raise ConfigError(f"a closed-loop fit needs a strictly proper plant: zeros < poles, got {n_zeros} "
                              f"zeros, {n_poles} poles", _src(source, "zeros"))
        dt = float(opts.get("dt", 0.01))
        cdt = float(opts.get("control_dt", dt))
        if not _whole(float(opts["bit"]) / dt):
            raise ConfigError(f"bit must be a whole number (>= 1) of samples dt = {dt:g} s, got {opts['bit']!r}",
                              _src(source, "bit"))
        if not _whole(dt / cdt):
            raise ConfigError(f"dt = {dt:g} s must be a whole number (>= 1) of control periods, got control_dt = "
                              f"{opts['control_dt']!r}", _src(source, "control_dt"))
    elif n_zeros > n_poles:
        raise ConfigError(f"need 0 <= zeros <= poles, got {n_zeros} zeros, {n_poles} poles", _src(source, "zeros"))
    if int(opts.get("samples", 2000)) < 10:
        raise ConfigError(f"samples must be >= 10, got {opts['samples']}", _src(source, "samples"))
    return experiment, opts


def identification_from_toml(table: Mapping[str, Any], source: str = "[plant]", *,
                             read_plant: Callable[[Mapping[str, Any], str], Any]) -> Identification:
    """Run the identification experiment a ``type = "identified"`` table describes.

    Parameters
    ----------
    table : Mapping
        The ``[plant]`` table (module notes).
    source : str
        Where the table came from, named in error messages (with the key).
    read_plant : callable
        Builds the source plant from its table (:func:`aiactl.plant_io.plant_from_toml`, which calls
        this module for ``type = "identified"``: passed in, so that this package does not import the
        reader of plant files).

    Returns
    -------
    Identification
        The model and the record of the experiment (cached: the same table gives the same object).

    Raises
    ------
    ConfigError
        A missing, unknown or bad key (named), a source plant that cannot be built, or data the
        fit refuses.

    Examples
    --------
    >>> from aiactl import plant_from_toml
    >>> ident = identification_from_toml(
    ...     {"type": "identified", "source": {"type": "preset", "preset": "ipa-paper"}, "signal": "prbs",
    ...      "samples": 4000, "n_est": 2400}, read_plant=plant_from_toml)
    >>> ident.experiment, round(ident.plant.dc_gain(), 3)
    ('open-loop', 3.215)
    """
    _check(table, source)
    opts = {k: table[k] for k in table if k not in ("type", "source")}
    key = (_freeze(dict(table["source"])), _freeze(opts), read_plant)  # not the source: one fit per table
    hit = _CACHE.get(key)
    if hit is None:
        hit = _identify(key[0], key[1], source, read_plant)
        while len(_CACHE) >= 16:
            _CACHE.pop(next(iter(_CACHE)))
        _CACHE[key] = hit
    return hit


def identified_plant_from_toml(table: Mapping[str, Any], source: str = "[plant]", *,
                               read_plant: Callable[[Mapping[str, Any], str], Any]) -> Any:
    """Identify a plant as a ``type = "identified"`` table says and return the fitted model.

    Parameters
    ----------
    table, source, read_plant
        The ``[plant]`` table, where it came from and the reader of its source plant, as for
        :func:`identification_from_toml` (which this calls: the same table is fitted once).

    Returns
    -------
    TransferFunction
        The fitted model; its name records the experiment and the fit.

    Raises
    ------
    ConfigError
        As :func:`identification_from_toml`.

    Examples
    --------
    A first-order lag seen through a unit step (the paper's experiment, on a plant whose answer is known):

    >>> from aiactl import plant_from_toml
    >>> lag = {"type": "tf", "num": [2.0], "den": [0.5, 1.0]}
    >>> g = identified_plant_from_toml({"type": "identified", "source": lag, "poles": 1, "zeros": 0,
    ...                                 "samples": 500}, read_plant=plant_from_toml)
    >>> round(g.dc_gain(), 4), g.name.split(":")[0]
    (2.0, 'identified from plant (open-loop step 1 command, 500 samples at 0.01 s)')
    """
    return identification_from_toml(table, source, read_plant=read_plant).plant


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


def _prbs_order(n_bits: int) -> int:
    """The shortest register whose sequence does not repeat within `n_bits` bits."""
    for order in sorted(PRBS_TAPS):
        if 2**order - 1 >= n_bits:
            return order
    return max(PRBS_TAPS)


def closed_loop_data(plant: Any, *, kp: float, ki: float = 0.0, operating_point: float = 0.0,
                     reference_amplitude: float, bit: float, samples: int, dt: float,
                     control_dt: float | None = None, u_limit: float = math.inf, quantum: float = 0.0,
                     noise_std: float = 0.0, seed: int = 0) -> tuple[IOData, np.ndarray, str]:
    """Closed-loop identification data: the plant under ``u = kp e + ki int e`` with a PRBS reference.

    The loop runs in the C core every `control_dt` from rest at `operating_point`, with the
    measurement quantised to `quantum` after seeded noise of `noise_std`; every `dt` the
    measurement, the reference and the command (averaged over the interval: the
    zero-order-hold equivalent of the commands held in it) are logged.

    Parameters
    ----------
    plant : TransferFunction, StateSpace or PneumaticPlant
        The plant.
    kp, ki : float
        The identification controller.
    operating_point : float
        Where the reference is centred, output units (the loop starts at rest at the reference's first
        value); a linear plant runs in deviations from rest, whatever the operating point.
    reference_amplitude : float
        The reference is ``operating_point +- reference_amplitude``.
    bit : float
        PRBS bit time, s (a multiple of `dt`).
    samples : int
        Logged samples.
    dt : float
        Logging period, s.
    control_dt : float, optional
        Control period, s (default `dt`; `dt` must be a multiple of it).
    u_limit : float
        Command limit of the loop (conditional anti-windup); ``inf``: none.
    quantum, noise_std : float
        Encoder quantum and sensor noise (standard deviation).
    seed : int
        Noise seed and PRBS phase.

    Returns
    -------
    data : IOData
        ``u`` (the command) and ``y`` (the measurement), deviations from the rest point.
    reference : numpy.ndarray
        The reference at each logged sample, as a deviation from the rest point.
    record : str
        The ranges of position and command and the time the command saturated.

    Examples
    --------
    >>> from aiactl import TransferFunction
    >>> d, r, note = closed_loop_data(TransferFunction([2.0], [1.0, 3.0, 0.0]), kp=1.5, reference_amplitude=1.0,
    ...                               bit=0.3, samples=500, dt=0.01)
    >>> len(d), r.shape, note.startswith("output ")
    (500, (500,), True)
    """
    cdt = dt if control_dt is None else control_dt
    k = int(round(dt / cdt))
    clock = int(round(bit / dt))
    r_id = prbs_signal(samples, dt, reference_amplitude, order=_prbs_order(-(-samples // clock)),
                       clock_period=clock, seed=seed)
    t = np.arange(samples) * dt
    # the loop starts at rest at the reference's first value; a linear plant runs in deviations from rest
    # (shifting it changes nothing, and an integrating model cannot start at rest away from 0)
    centre = operating_point if isinstance(plant, PneumaticPlant) else -float(r_id[0])
    ref = ArrayReference(t, centre + r_id, source="PRBS reference")
    limits: dict[str, Any] = ({"u_min": -u_limit, "u_max": u_limit, "antiwindup": "conditional"}
                              if math.isfinite(u_limit) else {})
    resp = simulate(plant, PID(kp=kp, ki=ki, kd=0.0, **limits), ref, t_end=samples * dt - cdt, dt=cdt,
                    sensor=Sensor(quantum=quantum, noise_std=noise_std, seed=seed), hunting=False,
                    diverge_limit=math.inf)
    u_all = np.asarray(resp.u)
    n = u_all.size // k
    u = u_all[: n * k].reshape(n, k).mean(axis=1)       # the command held over each log interval, averaged
    ym = np.asarray(resp.ym)[: n * k: k]                 # the measurement at each log instant
    y0 = float(resp.y[0])                                # the loop starts at rest at r[0]
    data = IOData(t[:n], u, ym - y0, source=f"closed loop, P {kp:g}" + (f" + I {ki:g}" if ki else "") +  # type: ignore[arg-type]
                  ", PRBS reference")
    sat = float(np.mean(np.abs(u_all) >= 0.999 * u_limit)) if math.isfinite(u_limit) else 0.0
    yu, uu = getattr(plant, "output_unit", ""), getattr(plant, "input_unit", "")
    record = (f"output {float(ym.min()):.4g}..{float(ym.max()):.4g} {yu}, command {float(u_all.min()):.3g}.."
              f"{float(u_all.max()):.3g} {uu}, saturated {100 * sat:.1f} % of the time")
    return data, (centre + r_id - y0)[:n], record


#: Fitted identifications by table (the fit is deterministic): a table met again is not re-fitted.
_CACHE: dict[tuple[Any, Any, Any], Identification] = {}


def _identify(src: Any, opts_frozen: Any, source: str,
              read_plant: Callable[[Mapping[str, Any], str], Any]) -> Identification:
    opts = dict(_thaw(opts_frozen)) if opts_frozen else {}
    plant = read_plant(_thaw(src), _src(source, "source"))
    experiment = opts.get("experiment", "open-loop")
    n, dt = int(opts.get("samples", 2000)), float(opts.get("dt", 0.01))
    n_poles, n_zeros = int(opts.get("poles", 3)), int(opts.get("zeros", 2))
    quantum, noise, seed = float(opts.get("quantum", 0.0)), float(opts.get("noise_std", 0.0)), int(opts.get("seed", 0))
    pname = getattr(plant, "name", "plant")
    uu, yu = getattr(plant, "input_unit", ""), getattr(plant, "output_unit", "")
    try:
        if experiment == "open-loop":
            signal, amp = opts.get("signal", "step"), float(opts.get("amplitude", 1.0))
            data = plant_data(plant, signal, n, dt, amp, noise_std=noise, seed=seed, quantum=quantum)
            model = fit_tf(data, n_poles, n_zeros, n_est=opts.get("n_est"), diagnose=False)  # the plant keeps no warnings
            desc = f"open-loop {signal} {amp:g} {uu}, {len(data)} samples at {dt:g} s"
            record = f"output {float(np.min(data.y)):.4g}..{float(np.max(data.y)):.4g}"
        else:
            kp, ki = float(opts["kp"]), float(opts.get("ki", 0.0))
            op, amp, bit = float(opts.get("operating_point", 0.0)), float(opts["reference_amplitude"]), float(opts["bit"])
            method = str(opts.get("method", "indirect"))
            cdt = float(opts.get("control_dt", dt))
            try:
                data, r, record = closed_loop_data(
                    plant, kp=kp, ki=ki, operating_point=op, reference_amplitude=amp, bit=bit, samples=n, dt=dt,
                    control_dt=cdt, u_limit=float(opts.get("u_limit", math.inf)), quantum=quantum,
                    noise_std=noise, seed=seed)
            except ConfigError as exc:  # e.g. an operating point outside the pneumatic stroke
                raise ConfigError(f"the closed-loop experiment cannot run: {exc}", _src(source, "operating_point")) \
                    from None
            model = fit_closed_loop(data, r, n_poles, n_zeros, kp=kp, ki=ki, method=method,  # type: ignore[arg-type]
                                    n_est=opts.get("n_est"))
            desc = (f"closed loop: P {kp:g} {uu}/{yu}" + (f" + I {ki:g}" if ki else "") + f" holding {op:g} {yu}, "
                    f"PRBS reference +-{amp:g} {yu} with bits of {bit:g} s, control every {cdt:g} s, {len(data)} "
                    f"samples at {dt:g} s, {method} fit")
    except (DataError, ValueError) as exc:
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError(f"the identification failed: {exc}", source) from None
    tf = TransferFunction(tuple(float(v) for v in model.num), tuple(float(v) for v in model.den),
                          input_unit=getattr(plant, "input_unit", "command"), output_unit="mm",
                          delay=float(model.delay))
    fv = "n/a" if math.isnan(model.fit_val) else f"{model.fit_val:.2f} %"
    name = (f"identified from {pname} ({desc}): G(s) = {tf}; DC gain {tf.dc_gain():.4g}; "
            f"fit {model.fit_est:.2f} % estimation / {fv} validation"
            + ("; NOT STABLE" if not model.stable else ""))
    return Identification(TransferFunction(tf.num, tf.den, name=name, input_unit=tf.input_unit, output_unit="mm",
                                           delay=tf.delay),
                          model, experiment, desc, record)
