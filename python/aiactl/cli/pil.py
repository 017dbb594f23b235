"""``aiactl pil``: the exported controller as firmware on an emulated Cortex-M, in closed loop with the host's plant."""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .._atomic import maybe_output_folder
from .._json import dumps
from .._provenance import versions
from .._version import __version__
from ..errors import ConfigError
from ..link import Link, bytes_per_sample
from ..metrics import metrics_table
from .. import pil as pilmod
from .paths import folder_text
from .sim_options import add_sim_options, sim_inputs

__all__ = ["add_cli", "run_cli", "add_common", "experiment", "report_text"]


def add_common(p: argparse.ArgumentParser) -> None:
    """CONFIG, the simulation options and the output options shared by ``pil`` and ``hil``."""
    p.add_argument("config_file", nargs="?", metavar="CONFIG", default=None,
                   help="experiment TOML ([controller], [plant], [reference], [sensor], [simulation]; "
                        "default: the flags alone)")
    add_sim_options(p)
    p.add_argument("--timeout", type=float, default=2.0, help="seconds to wait for each answer of the target")
    p.add_argument("--per-step", action="store_true",
                   help="also put the per-step differences from the host simulation in the JSON")
    p.add_argument("--out", default=None, help="output folder (default: none, print only)")
    p.add_argument("--json", action="store_true", help="print JSON instead of the report")


def add_cli(sub: Any) -> None:
    """Register the ``pil`` verb."""
    p = sub.add_parser(
        "pil", help="processor-in-the-loop: the controller as firmware on an emulated Cortex-M (QEMU)",
        description="Build the PIL firmware of the controller (the exported controller and the link runtime), "
        "boot it in qemu-system-arm with its UART on a pseudo-terminal, and close the loop sample by sample "
        "with the host's plant over the wire protocol. Reports the back-to-back comparison with aiactl "
        "simulate, the metrics, instructions per step, stack depth and flash/RAM; with --out writes "
        "pil.json, steps.csv, response.csv and the firmware.")
    add_common(p)
    p.add_argument("--target", choices=tuple(pilmod.TARGETS), default="m3",
                   help="m3: mps2-an385 (PSoC 5LP class), m4f: mps2-an386, m0: microbit (PSoC 4 class)")
    p.add_argument("--fixed", action="store_true", help="the fixed-point controller (aia_fixed.h) instead of float")
    p.add_argument("--opt", choices=("Os", "O2"), default="Os", help="optimisation level of the firmware")


def _inputs(args: argparse.Namespace) -> dict[str, Any]:
    if args.config_file and args.config:
        raise ConfigError("give the experiment either as CONFIG or as --config, not both")
    args.config = args.config or args.config_file
    return sim_inputs(args)


def run_cli(args: argparse.Namespace, *, emit: Callable[[str], None], progress: Any) -> int:
    """Run ``aiactl pil``; returns the exit code."""
    inp = _inputs(args)
    with tempfile.TemporaryDirectory(prefix="aiactl-pil-") as tmp:
        sys.stderr.write(f"aiactl pil: building the firmware for {args.target}"
                         f"{' (fixed point)' if args.fixed else ''}\n")
        fw = pilmod.build_firmware(inp["controller"], inp["dt"], args.target, fixed=args.fixed,
                                   build_dir=Path(tmp), opt=args.opt)
        with pilmod.boot(fw) as q:
            sys.stderr.write(f"aiactl pil: {fw.target.machine} booted, UART on {q.pty}\n")
            with Link(q.pty, timeout=args.timeout) as link:
                return experiment(inp, link, args, fw=fw, emit=emit, verb="pil", fixed=args.fixed,
                                  extra={"qemu": q.command})


def experiment(inp: dict[str, Any], link: Link, args: argparse.Namespace, *, fw: pilmod.Firmware | None,
               emit: Callable[[str], None], verb: str, fixed: bool | None,
               extra: dict[str, Any] | None = None) -> int:
    """Run the closed loop over `link`, compare with the host, report and write; the exit code.

    `fixed` None: taken from the target's value format (HELLO).
    """
    n_total = int(round(inp["t_end"] / inp["dt"])) + 1

    def prog(k: int, n: int) -> None:
        sys.stderr.write(f"\raiactl {verb}: sample {k}/{n}")
        sys.stderr.flush()

    res = pilmod.run_loop(link, inp["plant"], inp["controller"], inp["reference"], inp["t_end"], inp["dt"],
                          sensor=inp["sensor"], substeps=inp["substeps"], settle_band=inp["settle_band"],
                          diverge_limit=inp["diverge_limit"], progress=prog if sys.stderr.isatty() else None)
    if sys.stderr.isatty():
        sys.stderr.write("\n")
    if fixed is None:
        fixed = res.hello is not None and res.hello.fmt == 0
    doc = report(inp, res, fw, fixed=fixed, verb=verb, per_step=args.per_step, n_total=n_total)
    if extra:
        doc.update(extra)
    with maybe_output_folder(args.out) as dest:
        if dest is not None:
            write_files(dest.path, doc, res, fw)
    if args.json:
        emit(dumps(_public(doc), "text", newline=False))
    else:
        emit(report_text(doc))
        if args.out:
            emit(f"wrote {folder_text(args.out)}pil.json, steps.csv, response.csv"
                 + (", firmware.elf, aiactl_params.h" if fw is not None else ""))
    return 0 if doc["ok"] else 1


def _public(doc: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in doc.items() if not k.startswith("_")}


def report(inp: dict[str, Any], res: pilmod.LoopResult, fw: pilmod.Firmware | None, *, fixed: bool, verb: str,
           per_step: bool, n_total: int) -> dict[str, Any]:
    """The report of a run (JSON-ready; keys starting with _ are not written)."""
    dt = inp["dt"]
    doc: dict[str, Any] = {"version": __version__, "verb": verb,
                           "controller": inp["controller"].to_toml_table(),
                           "plant": getattr(inp["plant"], "name", type(inp["plant"]).__name__),
                           "reference": inp["reference"].describe(), "dt": dt, "t_end": inp["t_end"],
                           "arithmetic": "fixed point (aia_fixed.h, Q16.16 on the wire)" if fixed
                           else "float (AIA_USE_FLOAT=1, float bits on the wire)",
                           "samples": res.n_done, "samples_planned": n_total, "wall_s": round(res.wall_s, 3),
                           "target": res.hello.target if res.hello else None, "versions": versions()}
    doc["error"] = None if res.error is None else {"kind": res.error.kind, "message": str(res.error)}
    doc["stopped_safe"] = res.stack_bytes is not None
    ok = res.error is None and res.n_done == n_total
    m_t = m_h = None
    cmp: dict[str, Any] = {}
    if res.n_done > 1:
        cmp = pilmod.compare(res, inp["plant"], inp["controller"], inp["reference"], inp["t_end"], dt,
                             sensor=inp["sensor"], fixed=fixed, substeps=inp["substeps"],
                             settle_band=inp["settle_band"], diverge_limit=inp["diverge_limit"])
        host = cmp.pop("host_response")
        if ok and inp["reference"].is_step:
            m_t = res.response.metrics(settle_band=inp["settle_band"])
            m_h = host.metrics(settle_band=inp["settle_band"])
        if fixed:
            cmp["bound"] = "0: host and target agree bit for bit"
            cmp["ok"] = cmp["max_abs_du"] == 0 and cmp["max_abs_dy"] == 0
        else:
            cmp["bound"] = ("the target's u equals the host float build's on the same r, y: 0 ulp; against the "
                            "host's double simulation the closed loops are reported, not bounded (float "
                            "rounding moves the 0.01 mm encoder's steps)")
            cmp["ok"] = cmp.get("replay_ulp_u", 1) == 0
        ok = ok and cmp["ok"]
        if per_step:
            k = res.n_done
            cmp["per_step"] = {"du": (res.response.u[:k] - host.u[:k]).tolist(),
                               "dy": (res.response.y[:k] - host.y[:k]).tolist()}
        doc["_host"] = host
    doc["comparison"] = cmp
    doc["metrics"] = {"target": m_t.as_dict(nan_to_none=True) if m_t else None,
                      "host": m_h.as_dict(nan_to_none=True) if m_h else None}
    doc["_metrics"] = (m_t, m_h)
    # instructions (QEMU) or timer ticks (a board) per step
    ticks = res.ticks.astype(float)
    if fw is not None and res.hello is not None and ticks.size:
        tpi = fw.target.ticks_per_insn
        overhead = res.hello.calib_ticks / tpi - 102.0
        insn = ticks / tpi - overhead
        doc["instructions_per_step"] = {
            "what": f"instructions per controller step on {fw.target.machine} (QEMU -icount shift="
                    f"{pilmod.ICOUNT_SHIFT}, SysTick read around the call, minus the cost of the reads: "
                    "instructions, not cycles)",
            "mean": round(float(np.mean(insn)), 1), "max": round(float(np.max(insn)), 1),
            "calibration": f"a call of 102 instructions measured {res.hello.calib_ticks / tpi:.2f} "
                           f"(SysTick at {fw.target.systick_hz / 1e6:g} MHz, {tpi:g} ticks per instruction)",
            "calibration_insns": round(res.hello.calib_ticks / tpi, 2),
            "max_at_sample": int(np.argmax(insn)),
            "at_clock": {name: {"max_us": round(float(np.max(insn)) / hz * 1e6, 2),
                                "load_pct_of_period": round(float(np.max(insn)) / hz / dt * 100, 3)}
                         for name, hz in pilmod.CLOCKS.items()},
            "clock_note": "time = instructions / clock, as if one instruction took one cycle (a Cortex-M3/M0 "
                          "takes 1 to about 1.5 cycles per instruction on this code; flash wait states add more)",
        }
    elif ticks.size:
        doc["ticks_per_step"] = {"what": "timer ticks of the controller step reported by the board",
                                 "mean": float(np.mean(ticks)), "max": float(np.max(ticks))}
    doc["stack_bytes_max"] = res.stack_bytes
    if fw is not None:
        doc["firmware"] = {"target": fw.target.name, "machine": fw.target.machine, "flash": fw.sizes["flash"],
                           "ram": fw.sizes["ram"], "runtime_flash": fw.runtime["flash"],
                           "runtime_ram": fw.runtime["ram"],
                           "what": "bytes (arm-none-eabi-size); runtime = what the link runtime adds to the "
                                   "controller's firmware: pil_main.c, the UART port and the wire protocol "
                                   "(aia_link.c), from the link map, without the controller's parameters and "
                                   "state; the start-up and the controller are in any firmware; the stack is "
                                   "extra"}
    sb, ob = bytes_per_sample()
    doc["link"] = {"bytes_per_sample_to_target": sb, "bytes_per_sample_from_target": ob,
                   "baud_needed_busier_direction": int(max(sb, ob) * 10 / dt),
                   "bytes_sent": res.link_bytes[0], "bytes_received": res.link_bytes[1]}
    doc["ok"] = bool(ok)
    return doc


def report_text(doc: dict[str, Any]) -> str:
    """The printed report."""
    lines = [f"{doc['verb']}: {doc['arithmetic']} controller on {doc.get('target')}; plant {doc['plant']}, "
             f"reference {doc['reference']}, dt = {doc['dt']:g} s, t_end = {doc['t_end']:g} s"]
    lines.append(f"closed loop: {doc['samples']} of {doc['samples_planned']} samples in {doc['wall_s']:.2f} s wall")
    if doc["error"]:
        lines.append(f"LINK FAILURE ({doc['error']['kind']}): {doc['error']['message']}")
        lines.append("  the loop was stopped safe (valves closed)" if doc["stopped_safe"] else
                     "  the target did not confirm the safe stop")
    c = doc["comparison"]
    if c:
        lines.append(f"back-to-back with {c['host']} over {c['samples']} samples: max |du| = {c['max_abs_du']:.3g}, "
                     f"max |dy| = {c['max_abs_dy']:.3g}" + (f"; float replay: {c['replay_ulp_u']} ulp"
                                                           if "replay_ulp_u" in c else "")
                     + ("  OK" if c["ok"] else "  MISMATCH"))
        lines.append(f"  bound: {c['bound']}")
    m_t, m_h = doc["_metrics"]
    if m_t is not None:
        lines.append(metrics_table({"target": m_t, "host simulate": m_h}))
    ins = doc.get("instructions_per_step")
    if ins:
        lines.append(f"instructions per step: mean {ins['mean']:.0f}, max {ins['max']:.0f} "
                     f"(sample {ins['max_at_sample']}); " + "; ".join(
                         f"{k}: {v['max_us']:.2f} us = {v['load_pct_of_period']:.2f} % of the period"
                         for k, v in ins["at_clock"].items()))
    elif doc.get("ticks_per_step"):
        t = doc["ticks_per_step"]
        lines.append(f"timer ticks per step: mean {t['mean']:.0f}, max {t['max']:.0f}")
    if doc.get("stack_bytes_max") is not None:
        lines.append(f"stack: {doc['stack_bytes_max']} bytes at most (painted stack)")
    f = doc.get("firmware")
    if f:
        lines.append(f"firmware: flash {f['flash']} B, RAM {f['ram']} B (static); link runtime {f['runtime_flash']} B "
                     f"flash, {f['runtime_ram']} B RAM")
    ln = doc["link"]
    lines.append(f"link: {ln['bytes_per_sample_to_target']} + {ln['bytes_per_sample_from_target']} bytes per sample; "
                 f"{ln['baud_needed_busier_direction']} baud in the busier direction at this rate (921600 available)")
    return "\n".join(lines)


def write_files(path: Path, doc: dict[str, Any], res: pilmod.LoopResult, fw: pilmod.Firmware | None) -> None:
    """pil.json, steps.csv (per sample: target and host), response.csv, and the firmware."""
    (path / "pil.json").write_text(dumps(_public(doc), "text"), encoding="utf-8")
    resp = res.response
    k = res.n_done
    host = doc.get("_host")
    cols = {"t": resp.t[:k], "r": resp.r[:k], "ym": resp.ym[:k], "y": resp.y[:k], "u": resp.u[:k],
            "inlet": res.inlet, "exhaust": res.exhaust, "ticks": res.ticks, "flags": resp.flags[:k]}
    if host is not None:
        cols["u_host"] = host.u[:k]
        cols["y_host"] = host.y[:k]
    with open(path / "steps.csv", "w", encoding="utf-8") as fh:
        fh.write(",".join(cols) + "\n")
        for i in range(k):
            fh.write(",".join(repr(float(v[i])) if v.dtype.kind == "f" else str(int(v[i])) for v in cols.values())
                     + "\n")
    resp.to_csv(path / "response.csv")
    if fw is not None:
        (path / "firmware.elf").write_bytes(fw.elf.read_bytes())
        (path / "aiactl_params.h").write_text((fw.elf.parent / "aiactl_params.h").read_text(), encoding="utf-8")
