"""The ``aiactl`` command line.

Verbs: ``simulate``, ``run``, ``reproduce``, ``tune``, ``identify``, ``export``,
``info``.  Exit codes: 0 ok, 1 failure, 2 bad input (the message names the
file, line or field; no traceback).  ``--json`` prints machine-readable JSON;
progress bars go to stderr.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import os
import signal
import sys
import threading
import time
import tomllib
from pathlib import Path
from typing import Any, Callable, Sequence

from . import __version__
from ._atomic import maybe_output_folder
from ._toml import check_toml_tree
from .errors import ConfigError
from .guards import GAIN_FACTOR, run_warnings

__all__ = ["main", "Progress", "load_run_config", "build_parser"]


class Progress:
    """A progress bar on stderr (drawn only when stderr is a terminal).

    Parameters
    ----------
    total : int
        Number of units of work.
    desc : str
        Label.
    """

    def __init__(self, total: int, desc: str = "") -> None:
        self.total = max(int(total), 1)
        self.desc = desc
        self.n = 0
        self.postfix = ""
        self._tty = sys.stderr.isatty() and not os.environ.get("AIACTL_NO_PROGRESS")
        self._t0 = time.perf_counter()
        self._draw()

    def update(self, n: int = 1, postfix: str | None = None) -> None:
        """Advance by n units; optional text after the bar."""
        self.n = min(self.n + n, self.total)
        if postfix is not None:
            self.postfix = postfix
        self._draw()

    def _draw(self) -> None:
        if not self._tty:
            return
        width = 28
        done = int(width * self.n / self.total)
        el = time.perf_counter() - self._t0
        sys.stderr.write(f"\r{self.desc} [{'#' * done}{'.' * (width - done)}] {self.n}/{self.total} "
                         f"{el:5.1f}s {self.postfix}\x1b[K")
        sys.stderr.flush()

    def close(self) -> None:
        """Finish the bar (newline)."""
        if self._tty:
            sys.stderr.write("\n")
            sys.stderr.flush()


def _emit(text: str) -> None:
    sys.stdout.write(text if text.endswith("\n") else text + "\n")


def json_text(obj: Any) -> str:
    """Strict JSON (no NaN/Infinity tokens): non-finite floats become the strings
    "inf", "-inf" or "nan" (so "no limit" stays readable), NumPy scalars plain numbers."""
    def clean(x: Any) -> Any:
        if isinstance(x, dict):
            return {str(k): clean(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [clean(v) for v in x]
        if hasattr(x, "item") and not isinstance(x, (str, bytes)):
            x = x.item()
        if isinstance(x, float) and not math.isfinite(x):
            return "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")
        if isinstance(x, (str, int, float, bool)) or x is None:
            return x
        return str(x)
    return json.dumps(clean(obj), indent=2, allow_nan=False)


def _parse_value(text: str, flag: str = "--set") -> Any:
    """A TOML value ('1e-3', 'inf', '"x"', 'true'), or the bare text as a string."""
    try:
        doc = tomllib.loads(f"v = {text}")
    except (tomllib.TOMLDecodeError, RecursionError):
        return text
    check_toml_tree(doc, flag)
    return doc["v"]


def _kv(items: Sequence[str] | None, flag: str) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for item in items or ():
        key, sep, val = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"{flag} expects KEY=VALUE, got {item!r}")
        out[key.strip()] = _parse_value(val.strip(), f"{flag} {key.strip()}")
    return out


# ---------------------------------------------------------------- run configs

def load_run_config(path: str | Path) -> dict[str, Any]:
    """Read a single-run TOML (``[controller]`` with optional ``[plant]``,
    ``[reference]``, ``[sensor]``, ``[simulation]``), as written by ``aiactl tune``.

    Returns
    -------
    dict
        Keys among ``controller``, ``plant``, ``reference``, ``sensor``, ``simulation``
        holding built objects (the simulation entry a dict of options).
    """
    from ._toml import read_toml
    from .controllers import controller_from_toml
    from .plants import plant_from_toml
    from .references import reference_from_toml
    from .simulate import Sensor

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
        if not isinstance(s, dict) or set(s) - allowed:
            raise ConfigError(f"[sensor] accepts {sorted(allowed)}", str(p))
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
    written inline (``kind = "array"``), or, with `reference_file`, as a
    reference to that CSV (a path relative to the TOML's folder: the writer
    puts the CSV beside it, since file references must stay inside that folder).
    """
    from dataclasses import asdict
    from ._toml import dumps
    from .plants import plant_to_toml
    from ._toml import loads
    doc: dict[str, Any] = {}
    if simulation:
        doc["simulation"] = simulation
    if plant is not None:
        doc["plant"] = loads(plant_to_toml(plant))["plant"]
    if reference is not None and type(reference).__name__ == "ArrayReference":
        if reference_file is not None:
            doc["reference"] = {"kind": "file", "path": reference_file}
        else:
            doc["reference"] = {"kind": "array", "t": reference.t.tolist(), "r": reference.r.tolist()}
    elif reference is not None:
        ref = asdict(reference)
        kind = type(reference).__name__.lower()
        if kind == "multistep":
            ref = {"times": list(reference.times), "values": list(reference.values_), "initial": reference.initial}
        if kind in ("step", "multistep", "ramp", "sine"):
            doc["reference"] = {"kind": kind, **{k: v for k, v in ref.items() if v is not None}}
    if sensor is not None:
        doc["sensor"] = asdict(sensor)
    doc["controller"] = controller.to_toml_table()
    return dumps(doc, header=header)


# ------------------------------------------------------------------ simulate

_CTRL_FLAGS = {"kp": float, "ki": float, "kd": float, "eta": float, "k_n": float, "e_max": float,
               "reading": str, "clip": str, "u_min": float, "u_max": float, "structure": str,
               "derivative": str, "antiwindup": str}


def _add_sim_options(p: argparse.ArgumentParser, *, controller: bool = True) -> None:
    g = p.add_argument_group("plant and reference")
    g.add_argument("--plant", default=None, help="preset (ipa-paper, pneumatic, pneumatic:light|heavy) "
                   "or a plant TOML file; default ipa-paper")
    g.add_argument("--step", type=float, default=None, help="step reference final value (default 100)")
    g.add_argument("--initial", type=float, default=None, help="step initial value (default 0)")
    g.add_argument("--reference-file", default=None, help="CSV with columns t,r for the reference")
    s = p.add_argument_group("simulation")
    s.add_argument("--t-end", type=float, default=None, help="horizon, s (default 10)")
    s.add_argument("--dt", type=float, default=None, help="control period, s (default 0.001)")
    s.add_argument("--substeps", type=int, default=None, help="plant sub-steps per control sample (default 1)")
    s.add_argument("--settle-band", type=float, default=None, help="settling band, fraction of the step (default 0.02)")
    s.add_argument("--quantum", type=float, default=None, help="sensor quantisation, e.g. 0.01 (mm)")
    s.add_argument("--noise", type=float, default=None, help="sensor noise standard deviation")
    s.add_argument("--seed", type=int, default=None, help="sensor noise seed")
    s.add_argument("--delay", type=int, default=None, help="sensor delay, samples")
    s.add_argument("--precision", choices=("double", "float"), default=None, help="C core build to run")
    if controller:
        c = p.add_argument_group("controller (flags override --config)")
        c.add_argument("--config", default=None, help="TOML with [controller] and optionally [plant], "
                       "[reference], [sensor], [simulation] (e.g. written by `aiactl tune`)")
        c.add_argument("--type", dest="ctype", choices=("pi", "pid", "aia", "nonlinear_aia"), default=None,
                       help="controller type (default pi)")
        for name, typ in _CTRL_FLAGS.items():
            c.add_argument(f"--{name.replace('_', '-')}", dest=f"c_{name}", type=typ, default=None, metavar=name.upper(),
                           help=f"controller field {name}")
        c.add_argument("--set", action="append", metavar="FIELD=VALUE",
                       help="any controller field, e.g. --set leakage=0.1 (repeatable)")


def sim_inputs(args: argparse.Namespace) -> dict[str, Any]:
    """Plant, controller, reference, sensor and options from --config and flags."""
    from .controllers import CONTROLLER_TYPES, PI, controller_from_toml
    from .plants import ipa_paper, load_plant
    from .references import ArrayReference, Step
    from .simulate import Sensor

    cfg = load_run_config(args.config) if getattr(args, "config", None) else {}
    simopt = dict(cfg.get("simulation", {}))
    plant = load_plant(args.plant) if args.plant else cfg.get("plant", ipa_paper())
    ctrl = cfg.get("controller")
    flags = {k: getattr(args, f"c_{k}") for k in _CTRL_FLAGS if getattr(args, f"c_{k}", None) is not None}
    flags.update(_kv(getattr(args, "set", None), "--set"))
    ctype = getattr(args, "ctype", None)
    if ctrl is None or (ctype and ctype != ctrl.TYPE):
        base = ctrl.to_toml_table() if ctrl is not None else {}
        base.pop("type", None)
        cls = CONTROLLER_TYPES[ctype or (ctrl.TYPE if ctrl else "pi")]
        names = {f for f in cls.__dataclass_fields__}
        table = {"type": cls.TYPE, **{k: v for k, v in base.items() if k in names}, **flags}
        ctrl = controller_from_toml(table, "command-line controller")
    elif flags:
        table = {**ctrl.to_toml_table(), **flags}
        ctrl = controller_from_toml(table, "command-line controller")
    ref = cfg.get("reference")
    if args.reference_file:
        ref = ArrayReference.from_csv(args.reference_file)
    elif args.step is not None or args.initial is not None or ref is None:
        final = args.step if args.step is not None else (ref.r_final if ref is not None and ref.is_step else 100.0)
        initial = args.initial if args.initial is not None else 0.0
        ref = Step(final=final, initial=initial)
    sensor = cfg.get("sensor", Sensor())
    s_over = {k: v for k, v in (("quantum", args.quantum), ("noise_std", args.noise), ("seed", args.seed),
                                ("delay", args.delay)) if v is not None}
    if s_over:
        from dataclasses import replace
        sensor = replace(sensor, **s_over)
    def pick(name: str, flag: Any, default: Any) -> Any:
        return flag if flag is not None else simopt.get(name, default)
    return {
        "plant": plant, "controller": ctrl, "reference": ref, "sensor": sensor,
        "t_end": float(pick("t_end", args.t_end, 10.0)), "dt": float(pick("dt", args.dt, 0.001)),
        "substeps": int(pick("substeps", args.substeps, getattr(plant, "default_substeps", 1))),
        "settle_band": float(pick("settle_band", args.settle_band, 0.02)),
        "precision": pick("precision", args.precision, "double"),
        "diverge_limit": simopt.get("diverge_limit"),
    }


def reference_csv(reference: Any) -> str:
    """CSV text (t,r, exact floats) of a reference of samples, as ArrayReference.from_csv reads it."""
    return "t,r\n" + "".join(f"{float(t)!r},{float(r)!r}\n" for t, r in zip(reference.t, reference.r))


def fault_text(n_faults: int, n_samples: int) -> str | None:
    """The line that reports faulted samples (None when there are none)."""
    if n_faults <= 0:
        return None
    return (f"faults: {n_faults} of {n_samples} samples faulted (non-finite reference or measurement, or a "
            "non-finite controller value; the output was held or set safe there)")


def _cmd_simulate(args: argparse.Namespace) -> int:
    from ._provenance import run_info, versions
    from .metrics import metrics_table
    from .simulate import simulate

    inp = sim_inputs(args)
    # the output folder is locked for the run, staged, and swapped in whole at the end
    with maybe_output_folder(args.out) as dest:
        resp = simulate(inp["plant"], inp["controller"], inp["reference"], inp["t_end"], inp["dt"],
                        substeps=inp["substeps"], sensor=inp["sensor"], settle_band=inp["settle_band"],
                        diverge_limit=inp["diverge_limit"], precision=inp["precision"],
                        label=inp["controller"].TYPE)
        n_samples = int(resp.t.size) if not resp.diverged else int(resp.summary["diverged_at"]) + 1
        n_faults = int(resp.summary["n_faults"])
        all_faulted = n_faults >= n_samples
        m = resp.metrics(settling_band=inp["settle_band"]) if inp["reference"].is_step and not all_faulted else None
        payload = {
            "version": __version__,
            "plant": getattr(inp["plant"], "name", type(inp["plant"]).__name__),
            "controller": inp["controller"].to_toml_table(),
            "reference": inp["reference"].describe(),
            "dt": inp["dt"], "t_end": inp["t_end"], "substeps": inp["substeps"],
            "precision": inp["precision"],
            "metrics": m.as_dict(nan_to_none=True) if m is not None else None,
            "summary": {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                        for k, v in resp.summary.items()},
            "samples": n_samples, "faulted_samples": n_faults,
            "versions": versions(),
        }
        files = ["response.csv", "metrics.json", "response.png", "config.toml", "run.json"]
        if dest is not None:
            ref_file = None
            if type(inp["reference"]).__name__ == "ArrayReference":
                ref_file = "reference.csv"
                (dest.path / ref_file).write_text(reference_csv(inp["reference"]), encoding="utf-8")
                files.append(ref_file)
            resp.to_csv(dest.path / "response.csv")
            (dest.path / "metrics.json").write_text(json_text(payload) + "\n", encoding="utf-8")
            resp.plot(dest.path / "response.png")
            (dest.path / "config.toml").write_text(run_config_toml(
                inp["controller"], inp["plant"], inp["reference"], inp["sensor"],
                {"dt": inp["dt"], "t_end": inp["t_end"], "substeps": inp["substeps"],
                 "settle_band": inp["settle_band"], "precision": inp["precision"],
                 "diverge_limit": inp["diverge_limit"]}, header=f"aiactl {__version__} simulate",
                reference_file=ref_file), encoding="utf-8")
            (dest.path / "run.json").write_text(json_text(run_info()) + "\n", encoding="utf-8")
    faults = fault_text(n_faults, n_samples)
    if args.json:
        _emit(json_text(payload))
    else:
        _emit(f"plant: {payload['plant']}  controller: {inp['controller'].TYPE}  reference: {payload['reference']}  "
              f"dt = {inp['dt']:g} s, t_end = {inp['t_end']:g} s")
        if m is not None:
            _emit(metrics_table({inp["controller"].TYPE: m}))
            for k, v in m.reasons.items():
                _emit(f"  {k}: {v}")
        s = resp.summary
        _emit(f"final gains: Kp = {s['final_kp']:.6g}, Ki = {s['final_ki']:.6g}, Kd = {s['final_kd']:.6g}")
        if faults:
            _emit(faults)
        if args.out:
            _emit(f"wrote {args.out}/" + ", ".join(files))
    for w in run_warnings(inp["controller"], resp.summary, plant=inp["plant"], gain_factor=args.warn_gain_factor):
        sys.stderr.write(f"aiactl simulate: warning: {w}\n")
    if all_faulted:
        sys.stderr.write(f"aiactl simulate: failed: every one of the {n_samples} samples faulted: the controller "
                         "produced no valid output (check the gains and the reference against the precision's "
                         "range)\n")
        return 1
    return 1 if resp.diverged else 0


def _cmd_info(args: argparse.Namespace) -> int:
    from ._core import load
    from ._provenance import LIBRARIES, versions
    v = versions()
    info: dict[str, Any] = {"version": __version__, "python": sys.version.split()[0],
                            "libraries": {k: v[k] for k in LIBRARIES}, "c_compiler": v["c_compiler"]}
    for prec in ("double", "float"):
        core = load(prec)  # type: ignore[arg-type]
        info[prec] = {"build": core.ffi.string(core.lib.aia_build_info()).decode(),
                      "sizeof_real": core.lib.aia_real_size(), "max_order": core.max_order,
                      "library": core.path}
    if args.json:
        _emit(json.dumps(info, indent=2))
    else:
        _emit(f"aiactl {info['version']} (Python {info['python']})")
        _emit("  " + ", ".join(f"{k} {ver or 'not installed'}" for k, ver in info["libraries"].items()))
        _emit(f"  C compiler: {info['c_compiler']}")
        for prec in ("double", "float"):
            d = info[prec]
            _emit(f"  {prec:6s}: {d['build']}; AIA_MAX_ORDER = {d['max_order']}; {d['library']}")
    return 0


# ------------------------------------------------------------------- parser

# Modules that add their own verbs: each has add_cli(subparsers) and
# run_cli(args, *, emit, progress) -> int.
_VERB_MODULES = ("aiactl.experiment", "aiactl.reproduce", "aiactl.tune.cli",
                 "aiactl.ident.cli", "aiactl.export", "aiactl.sweep.cli")


def build_parser() -> tuple[argparse.ArgumentParser, dict[str, Callable[..., int]]]:
    """The argument parser and a map verb -> handler."""
    parser = argparse.ArgumentParser(
        prog="aiactl", description="Adaptive-interaction (AIA) PI control of pneumatic actuators: "
        "simulate, reproduce the paper, tune, identify, export to firmware.")
    parser.add_argument("--version", action="version", version=f"aiactl {__version__}")
    sub = parser.add_subparsers(dest="verb", metavar="VERB")
    handlers: dict[str, Callable[..., int]] = {}

    p = sub.add_parser("simulate", help="simulate one closed loop",
                       description="Simulate one closed loop; print its metrics; with --out write "
                       "response.csv, metrics.json, response.png and config.toml.")
    _add_sim_options(p)
    p.add_argument("--out", default=None, help="output folder")
    p.add_argument("--json", action="store_true", help="print JSON instead of the table")
    p.add_argument("--warn-gain-factor", type=float, default=GAIN_FACTOR,
                   help="warn when an adaptive gain grows by more than this factor (default %(default)g)")
    handlers["simulate"] = _cmd_simulate

    p = sub.add_parser("info", help="version and build options", description="Version and build options of the C core.")
    p.add_argument("--json", action="store_true", help="print JSON")
    handlers["info"] = _cmd_info

    for modname in _VERB_MODULES:
        try:
            mod = importlib.import_module(modname)
        except ModuleNotFoundError as exc:
            if exc.name and modname.startswith(exc.name):
                continue  # that part is not in this build
            raise
        before = set(sub.choices)
        mod.add_cli(sub)
        for verb in set(sub.choices) - before:
            handlers[verb] = lambda a, m=mod: m.run_cli(a, emit=_emit, progress=Progress)
    return parser, handlers


def _is_single_run(path: str) -> bool:
    """True for a TOML with a [controller] table and no [[controllers]] (single-run format)."""
    from ._toml import read_toml
    doc = read_toml(path)
    return "controller" in doc and "controllers" not in doc


class Terminated(BaseException):
    """SIGTERM received (raised in the main thread, so that output folders are cleaned up)."""


def _on_sigterm(signum: int, frame: Any) -> None:
    raise Terminated()


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``aiactl`` command; returns the exit code.

    Exit codes: 0 ok, 1 failure, 2 bad input, 130 interrupted (Ctrl-C),
    143 terminated (SIGTERM); an interrupted run leaves no staging folder and
    any earlier output folder as it was.
    """
    os.environ.setdefault("MPLBACKEND", "Agg")  # the command line only writes image files
    parser, handlers = build_parser()
    args = parser.parse_args(argv)
    if not args.verb:
        parser.print_help()
        return 2
    old_term = None
    if threading.current_thread() is threading.main_thread():  # only it may install handlers
        old_term = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        return _run(parser, handlers, args)
    finally:
        if old_term is not None:
            signal.signal(signal.SIGTERM, old_term)


def _run(parser: argparse.ArgumentParser, handlers: dict[str, Callable[..., int]], args: argparse.Namespace) -> int:
    try:
        if args.verb == "run" and _is_single_run(args.file):
            # a single-run file (e.g. tune's best.toml): run it as `simulate --config`
            sim_argv = ["simulate", "--config", args.file] + (["--out", args.out] if args.out else []) + \
                (["--json"] if args.json else [])
            args = parser.parse_args(sim_argv)
        return int(handlers[args.verb](args) or 0)
    except ConfigError as exc:
        sys.stderr.write(f"aiactl {args.verb}: error: {exc}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write(f"aiactl {args.verb}: interrupted; nothing was written\n")
        return 130
    except Terminated:
        sys.stderr.write(f"aiactl {args.verb}: terminated; nothing was written\n")
        return 143
    except OSError as exc:
        # almost always a path given on the command line (missing, unwritable, a folder, a full disk)
        where = f" {exc.filename}" if getattr(exc, "filename", None) else ""
        sys.stderr.write(f"aiactl {args.verb}: error: cannot use{where}: {exc.strerror or exc}; "
                         "nothing was written\n")
        return 2
    except RecursionError:
        sys.stderr.write(f"aiactl {args.verb}: error: the input is nested too deeply\n")
        return 2
    except MemoryError:
        sys.stderr.write(f"aiactl {args.verb}: error: not enough memory for this run; "
                         "shorten t_end, enlarge dt or run fewer configurations\n")
        return 2
    except Exception as exc:  # noqa: BLE001 - the CLI never shows a traceback
        if os.environ.get("AIACTL_DEBUG"):
            raise
        sys.stderr.write(f"aiactl {args.verb}: failed: {type(exc).__name__}: {exc} "
                         "(set AIACTL_DEBUG=1 for a traceback)\n")
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
