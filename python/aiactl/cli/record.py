"""``aiactl record``: excite a rig (or the PIL target) over the link and log t, u, y for ``aiactl identify``.

The excitation is a valve-command step or PRBS in open loop (DRIVE messages: the target
drives its valves with u), or a reference step or PRBS in closed loop (SAMPLE messages: the
target's controller computes u).  In open loop the position y is what the target's encoder
reads when its firmware has one (``port_encoder`` of ``embedded/link/pil_port.h``: a rig),
else the measurement of the host's plant model (the PIL target, whose plant is the host's).
In closed loop the host's plant model closes the loop.  The CSV has the columns ``t`` (s), ``u`` (valve
command, %), ``y`` (measured position, mm) and ``r`` (reference, mm; closed loop), with the
excitation in ``#`` comment lines: ``aiactl identify recording.csv`` reads it as it is
(``--closed-loop`` for a closed-loop recording).
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .._atomic import maybe_output_folder
from .._json import dumps
from .._version import __version__
from ..errors import ConfigError
from ..link import Link, LinkError
from ..references import ArrayReference
from .. import pil as pilmod
from .paths import folder_text
from .sim_options import add_sim_options, sim_inputs

__all__ = ["add_cli", "run_cli", "excitation", "record_open_loop"]


def add_cli(sub: Any) -> None:
    """Register the ``record`` verb."""
    p = sub.add_parser(
        "record", help="excite a rig (or the PIL target) and record t, u, y for aiactl identify",
        description="Drive the target over the wire protocol with a step or a PRBS, in open loop (the valve "
        "command) or closed loop (the reference), and write recording.csv (t, u, y[, r]; the excitation in "
        "comment lines) that aiactl identify reads directly, and recording.json.")
    p.add_argument("config_file", nargs="?", metavar="CONFIG", default=None,
                   help="experiment TOML (the plant standing in for the rig, the controller for --closed-loop)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--port", default=None, help="a board on this serial port (default: the PIL target in QEMU)")
    where.add_argument("--target", choices=tuple(pilmod.TARGETS), default="m3", help="the PIL target in QEMU")
    p.add_argument("--fixed", action="store_true", help="PIL target: the fixed-point firmware")
    p.add_argument("--excitation", choices=("step", "prbs"), default="step", help="shape of the excitation")
    p.add_argument("--closed-loop", action="store_true",
                   help="excite the reference of the target's controller instead of the valve command")
    p.add_argument("--amplitude", type=float, default=None,
                   help="step size / PRBS half-amplitude: valve %% open loop (default 40), mm closed loop "
                        "(default 20)")
    p.add_argument("--offset", type=float, default=None,
                   help="level the excitation starts from / switches around (default 0 %% open loop; the "
                        "reference's start closed loop)")
    p.add_argument("--t-start", type=float, default=0.1, help="time of the step / start of the PRBS, s")
    p.add_argument("--prbs-period", type=float, default=0.2, help="PRBS: shortest hold, s")
    p.add_argument("--prbs-seed", type=int, default=1, help="PRBS: LFSR seed (1..127)")
    add_sim_options(p, controller=True)
    p.add_argument("--timeout", type=float, default=2.0, help="seconds to wait for each answer of the target")
    p.add_argument("--baud", type=int, default=921600, help="line speed of --port")
    p.add_argument("--out", required=True, help="output folder (recording.csv, recording.json)")
    p.add_argument("--json", action="store_true", help="print JSON instead of the summary")


def excitation(kind: str, t: np.ndarray, *, offset: float, amplitude: float, t_start: float,
               period: float, seed: int) -> np.ndarray:
    """The excitation on the grid t: a step of `amplitude` at t_start, or a PRBS (PRBS7, x^7 + x^6 + 1).

    The PRBS holds each bit for `period` s and switches between offset - amplitude and
    offset + amplitude from t_start on (offset before).
    """
    out = np.full(t.shape, float(offset))
    on = t >= t_start - 1e-12
    if kind == "step":
        out[on] += amplitude
        return out
    if not 1 <= seed <= 127:
        raise ConfigError(f"--prbs-seed must be in 1..127, got {seed}")
    if not period > 0:
        raise ConfigError(f"--prbs-period must be > 0, got {period}")
    n_bits = int(math.ceil((t[-1] - t_start) / period)) + 2 if t.size else 0
    state, bits = seed, []
    for _ in range(max(n_bits, 1)):
        new = ((state >> 6) ^ (state >> 5)) & 1
        state = ((state << 1) | new) & 0x7F
        bits.append(new)
    idx = np.clip(((t - t_start) / period + 1e-9).astype(int), 0, len(bits) - 1)
    b = np.asarray(bits)[idx]
    out[on] = offset + np.where(b[on] == 1, amplitude, -amplitude)
    return out


def record_open_loop(link: Link, plant: Any, u_cmd: np.ndarray, dt: float, *, sensor: Any,
                     substeps: int = 1) -> tuple[dict[str, Any], LinkError | None, int]:
    """Drive the target with u_cmd (DRIVE), the host plant answering; (columns, error, samples done).

    The plant is the C core's (``aia_sim_ext``: output, sensor, advance); u is what the target
    applied (its valve duties' command).
    """
    from .._core import check, load
    from ..plants import as_plant
    from ..sensor import Sensor

    core = load("double")
    ffi, lib = core.ffi, core.lib
    host = pilmod.HostLoop(as_plant(plant), np.zeros(u_cmd.size), dt, sensor=sensor or Sensor(), substeps=substeps,
                           y0=0.0)
    ext, tr_arrays = host.ext, host.traces
    ym = ffi.new("double *")
    err: LinkError | None = None
    enc = np.full(u_cmd.size, math.nan)
    try:
        link.reset(0.0)
        for k in range(u_cmd.size):
            if lib.aia_sim_ext_measure(ext, ym) != 0:
                break
            out = link.drive(k, float(u_cmd[k]))
            if out.position is not None:
                enc[k] = out.position
            check(core, lib.aia_sim_ext_apply(ext, out.u, 0.0, 0.0, 0.0, math.nan, math.nan, 0, 0),
                  "aia_sim_ext_apply")
    except LinkError as exc:
        err = exc
    if err is None or err.kind != "port":
        link.stop(timeout=min(link.timeout, 1.0))
    done = int(ext.k)
    lib.aia_sim_ext_end(ext, ffi.NULL, 0.0, 0.0, 0.0)
    # a target with an encoder (a rig): its positions; else the host's plant model (the PIL target)
    rig = done > 0 and bool(np.all(np.isfinite(enc[:done])))
    y = enc[:done] if rig else tr_arrays["ym"][:done]
    return {"u": tr_arrays["u"][:done], "y": y, "source": "the target's encoder" if rig else
            "the host's plant model"}, err, done


def run_cli(args: argparse.Namespace, *, emit: Callable[[str], None], progress: Any) -> int:
    """Run ``aiactl record``; returns the exit code."""
    args.config = args.config or args.config_file
    inp = sim_inputs(args)
    dt, t_end = inp["dt"], inp["t_end"]
    n = int(round(t_end / dt)) + 1
    t = np.arange(n) * dt
    closed = bool(args.closed_loop)
    ref0 = inp["reference"].r_initial
    amp = args.amplitude if args.amplitude is not None else (20.0 if closed else 40.0)
    off = args.offset if args.offset is not None else (ref0 if closed else 0.0)
    exc = excitation(args.excitation, t, offset=off, amplitude=amp, t_start=args.t_start,
                     period=args.prbs_period, seed=args.prbs_seed)
    desc = {"excitation": args.excitation, "loop": "closed" if closed else "open",
            "signal": "reference r (mm)" if closed else "valve command u (%)", "offset": off, "amplitude": amp,
            "t_start": args.t_start, "dt": dt, "t_end": t_end}
    if args.excitation == "prbs":
        desc.update(prbs="PRBS7 x^7+x^6+1", prbs_period=args.prbs_period, prbs_seed=args.prbs_seed)

    def go(link: Link, fw: pilmod.Firmware | None) -> int:
        if closed:
            res = pilmod.run_loop(link, inp["plant"], inp["controller"], ArrayReference(t, exc), t_end, dt,
                                  sensor=inp["sensor"], substeps=inp["substeps"])
            k = res.n_done
            cols = {"t": t[:k], "u": res.response.u[:k], "y": res.response.ym[:k], "r": exc[:k]}
            err = res.error
        else:
            data, err, k = record_open_loop(link, inp["plant"], exc, dt, sensor=inp["sensor"],
                                            substeps=inp["substeps"])
            cols = {"t": t[:k], "u": data["u"], "y": data["y"]}
            desc["position_from"] = data["source"]
        doc = {"version": __version__, "verb": "record", **desc, "samples": k, "samples_planned": n,
               "target": "board on " + args.port if args.port else f"PIL {args.target} (QEMU)",
               "plant": getattr(inp["plant"], "name", type(inp["plant"]).__name__),
               "error": None if err is None else {"kind": err.kind, "message": str(err)},
               "columns": {"t": "s", "u": "valve command, %", "y": "measured position, mm",
                           **({"r": "reference, mm"} if closed else {})}}
        with maybe_output_folder(args.out) as dest:
            assert dest is not None
            head = "".join(f"# {key}: {val}\n" for key, val in desc.items())
            with open(dest.path / "recording.csv", "w", encoding="utf-8") as fh:
                fh.write(f"# aiactl {__version__} record ({doc['target']}, plant {doc['plant']})\n" + head)
                if err is not None:
                    fh.write(f"# stopped at sample {k}: {err}\n")
                fh.write(",".join(cols) + "\n")
                for i in range(k):
                    fh.write(",".join(repr(float(c[i])) for c in cols.values()) + "\n")
            (dest.path / "recording.json").write_text(dumps(doc, "text"), encoding="utf-8")
        if args.json:
            emit(dumps(doc, "text", newline=False))
        else:
            emit(f"record: {desc['loop']}-loop {args.excitation} of the {desc['signal']} on {doc['target']}: "
                 f"{k} of {n} samples")
            if err is not None:
                emit(f"LINK FAILURE ({err.kind}): {err} (the samples received are in the file)")
            emit(f"wrote {folder_text(args.out)}recording.csv, recording.json"
                 + ("" if closed else f"; identify it: aiactl identify {Path(args.out) / 'recording.csv'}"))
        return 0 if err is None and k == n else 1

    if args.port:
        from .hil import open_port
        with open_port(args.port, args.baud, args.timeout) as link:
            return go(link, None)
    with tempfile.TemporaryDirectory(prefix="aiactl-record-") as tmp:
        sys.stderr.write(f"aiactl record: building the firmware for {args.target}\n")
        fw = pilmod.build_firmware(inp["controller"], dt, args.target, fixed=args.fixed, build_dir=Path(tmp))
        with pilmod.boot(fw) as q, Link(q.pty, timeout=args.timeout) as link:
            return go(link, fw)
