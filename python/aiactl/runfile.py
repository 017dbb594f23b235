"""The single-run TOML file: read (``aiactl simulate --config``, ``aiactl run``) and written
(``aiactl tune``'s best.toml, ``aiactl simulate --out``'s config.toml, a sweep's worst runs).

Tables: ``[controller]`` (required) and optionally ``[plant]``, ``[reference]``,
``[sensor]``, ``[simulation]``; ``[tune]`` and ``[provenance]`` are kept as
records and not read.
"""

from __future__ import annotations

import math
from dataclasses import asdict
from pathlib import Path
from typing import Any

from ._toml import dumps, loads, read_toml
from .controllers import controller_from_toml
from .errors import ConfigError
from .plant_io import plant_from_toml
from .plants import plant_to_toml
from .references import ArrayReference, reference_from_toml
from .sensor import Sensor

__all__ = ["load_run_config", "run_config_toml", "reference_csv", "is_single_run"]


def load_run_config(path: str | Path) -> dict[str, Any]:
    """Read a single-run TOML (``[controller]`` with optional ``[plant]``,
    ``[reference]``, ``[sensor]``, ``[simulation]``), as written by ``aiactl tune``.

    Returns
    -------
    dict
        Keys among ``controller``, ``plant``, ``reference``, ``sensor``, ``simulation``
        holding built objects (the simulation entry a dict of options).
    """

    p = Path(path)
    doc = read_toml(p)
    if "controllers" in doc or "experiment" in doc:
        raise ConfigError("this is an experiment file ([experiment], [[controllers]]); run it with "
                          "`aiactl run FILE`", str(p))
    known = {"controller", "plant", "reference", "sensor", "simulation", "tune", "provenance"}
    extra = set(doc) - known
    if extra:
        raise ConfigError(f"unknown table(s) {sorted(extra)}; accepted: [controller], [plant], "
                          "[reference], [sensor], [simulation]", str(p))
    out: dict[str, Any] = {}
    if "controller" in doc:
        out["controller"] = controller_from_toml(doc["controller"], f"{p}: [controller]")
    if "plant" in doc:
        out["plant"] = plant_from_toml(doc["plant"], f"{p}: [plant]")
    if "reference" in doc:
        out["reference"] = reference_from_toml(doc["reference"], f"{p}: [reference]", base=p.parent)
    if "sensor" in doc:
        s = doc["sensor"]
        allowed = {"quantum", "noise_std", "seed", "delay"}
        if not isinstance(s, dict):
            raise ConfigError(f"[sensor] must be a table of {sorted(allowed)}", str(p))
        if set(s) - allowed:
            raise ConfigError(f"[sensor]: unknown key(s) {sorted(set(s) - allowed)}; accepted: {sorted(allowed)}",
                              str(p))
        try:
            out["sensor"] = Sensor(**s)
        except ConfigError as exc:
            raise ConfigError(str(exc), f"{p}: [sensor]") from None
    if "simulation" in doc:
        s = doc["simulation"]
        allowed = {"dt", "t_end", "substeps", "settle_band", "diverge_limit", "precision"}
        if not isinstance(s, dict) or set(s) - allowed:
            raise ConfigError(f"[simulation] accepts {sorted(allowed)}, got {sorted(s) if isinstance(s, dict) else s!r}", str(p))
        sim = dict(s)
        for k, v in sim.items():
            where = f"{p}: [simulation] {k}"
            if k == "precision":
                if v not in ("double", "float"):
                    raise ConfigError(f"must be 'double' or 'float', got {v!r}", where)
            elif k == "substeps":
                if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                    raise ConfigError(f"must be an integer >= 1, got {v!r}", where)
            elif isinstance(v, bool) or not isinstance(v, (int, float)) or math.isnan(float(v)):
                raise ConfigError(f"must be a number, got {v!r}", where)
        out["simulation"] = sim
    return out


def run_config_toml(controller: Any, plant: Any = None, reference: Any = None, sensor: Any = None,
                    simulation: dict[str, Any] | None = None, header: str = "",
                    reference_file: str | None = None) -> str:
    """TOML text of a single-run configuration that ``aiactl simulate --config`` reads.

    A reference of samples (:class:`~aiactl.references.ArrayReference`) is
    written inline (``type = "array"``), or, with `reference_file`, as a
    reference to that CSV (a path relative to the TOML's folder: the writer
    puts the CSV beside it, since file references must stay inside that folder).
    """
    doc: dict[str, Any] = {}
    if simulation:
        doc["simulation"] = simulation
    if plant is not None:
        doc["plant"] = loads(plant_to_toml(plant))["plant"]
    if reference is not None and isinstance(reference, ArrayReference):
        if reference_file is not None:
            doc["reference"] = {"type": "file", "path": reference_file}
        else:
            doc["reference"] = {"type": "array", "t": reference.t.tolist(), "r": reference.r.tolist()}
    elif reference is not None:
        ref = asdict(reference)
        kind = type(reference).__name__.lower()
        if kind == "multistep":
            ref = {"times": list(reference.times), "values": list(reference.levels), "initial": reference.initial}
        if kind in ("step", "multistep", "ramp", "sine"):
            doc["reference"] = {"type": kind, **{k: v for k, v in ref.items() if v is not None}}
    if sensor is not None:
        doc["sensor"] = asdict(sensor)
    doc["controller"] = controller.to_toml_table()
    return dumps(doc, header=header)


def reference_csv(reference: Any) -> str:
    """CSV text (t,r, exact floats) of a reference of samples, as ArrayReference.from_csv reads it."""
    return "t,r\n" + "".join(f"{float(t)!r},{float(r)!r}\n" for t, r in zip(reference.t, reference.r))


def is_single_run(path: str | Path) -> bool:
    """True for a TOML with a ``[controller]`` table and no ``[[controllers]]`` (the single-run format).

    Parameters
    ----------
    path : str or Path
        A TOML file: a single-run file or an experiment file.

    Returns
    -------
    bool

    Examples
    --------
    >>> _ = open("one_run.toml", "w").write('[controller]\\ntype = "pi"\\n')
    >>> is_single_run("one_run.toml")
    True
    """
    doc = read_toml(path)
    return "controller" in doc and "controllers" not in doc
