"""Benchmark: processor-in-the-loop on QEMU, 10 s at 1 kHz on the physics plant.

For each target (m0 fixed point, m3 fixed point, m3 float) the positioning PI of
experiments/physics-tuned/positioning_pi.toml runs 10 s at 1 kHz (10,001 samples) in closed
loop with the pneumatic physics plant over QEMU's pty, as ``aiactl pil`` runs it.  Side by side
in the same run: the host's own simulation of the same loop (``simulate``, fixed or double).
Reports the wall time of the loop, per sample, the bytes per sample on the wire, the
instructions per step and the firmware's runtime size.

Usage::

    python bench/bench_pil.py [--json FILE] [--t-end S]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from aiactl import pil, simulate
from aiactl._toml import read_toml
from aiactl.controllers import controller_from_toml
from aiactl.link import Link, bytes_per_sample
from aiactl.pneumatic import pneumatic_plant
from aiactl.references import Step
from aiactl.sensor import Sensor

ROOT = Path(__file__).resolve().parents[1]
CFG = ROOT / "experiments" / "physics-tuned" / "positioning_pi.toml"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", default=None)
    ap.add_argument("--t-end", type=float, default=10.0)
    a = ap.parse_args(argv)
    ctrl = controller_from_toml(read_toml(CFG)["controller"], str(CFG))
    plant, ref, sens, dt = pneumatic_plant(), Step(final=120.0, initial=20.0), Sensor(quantum=0.01, noise_std=0.005,
                                                                                       seed=1), 0.001
    rows = []
    for target, fixed in (("m0", True), ("m3", True), ("m3", False)):
        with tempfile.TemporaryDirectory() as tmp:
            fw = pil.build_firmware(ctrl, dt, target, fixed=fixed, build_dir=tmp)
            with pil.boot(fw) as q, Link(q.pty, timeout=5.0) as link:
                res = pil.run_loop(link, plant, ctrl, ref, a.t_end, dt, sensor=sens)
        t0 = time.perf_counter()
        host = simulate(plant, ctrl, ref, a.t_end, dt, sensor=sens, fixed=fixed)
        t_host = time.perf_counter() - t0
        tpi = fw.target.ticks_per_insn
        insn = res.ticks / tpi - (res.hello.calib_ticks / tpi - 102.0)
        k = res.n_done
        rows.append({"target": target, "arithmetic": "fixed" if fixed else "float", "samples": k,
                     "error": str(res.error) if res.error else None, "wall_s": round(res.wall_s, 2),
                     "ms_per_sample": round(res.wall_s / max(k, 1) * 1e3, 3), "host_simulate_s": round(t_host, 3),
                     "max_abs_du": float(np.max(np.abs(res.response.u[:k] - host.u[:k]))),
                     "insn_mean": round(float(np.mean(insn)), 1), "insn_max": round(float(np.max(insn)), 1),
                     "stack_bytes": res.stack_bytes, "runtime_flash": fw.runtime["flash"],
                     "runtime_ram": fw.runtime["ram"], "flash": fw.sizes["flash"], "ram": fw.sizes["ram"]})
    sb, ob = bytes_per_sample()
    print(f"PIL, {a.t_end:g} s at 1 kHz on the physics plant (positioning PI), load average "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
    print(f"{'target':8s}{'arith':>7s}{'samples':>9s}{'wall s':>9s}{'ms/sample':>11s}{'host sim s':>12s}"
          f"{'max|du|':>10s}{'insn mean':>11s}{'insn max':>10s}{'stack B':>9s}{'runtime B':>11s}")
    for r in rows:
        print(f"{r['target']:8s}{r['arithmetic']:>7s}{r['samples']:>9d}{r['wall_s']:>9.2f}{r['ms_per_sample']:>11.3f}"
              f"{r['host_simulate_s']:>12.3f}{r['max_abs_du']:>10.3g}{r['insn_mean']:>11.0f}{r['insn_max']:>10.0f}"
              f"{r['stack_bytes'] or 0:>9d}{r['runtime_flash']:>7d}/{r['runtime_ram']:<3d}")
    print(f"wire: {sb} bytes per sample to the target, {ob} back: {max(sb, ob) * 10 * 1000} baud at 1 kHz "
          "in the busier direction (921600 available)")
    if a.json:
        Path(a.json).write_text(json.dumps({"rows": rows, "bytes_per_sample": [sb, ob],
                                            "load_average": os.getloadavg(), "cpus": os.cpu_count(),
                                            "machine": platform.processor() or platform.machine()}, indent=1))
    return 0 if all(r["error"] is None for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
