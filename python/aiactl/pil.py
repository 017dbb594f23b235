"""Processor-in-the-loop and hardware-in-the-loop: the exported controller as firmware in a closed loop.

:func:`build_firmware` cross-compiles the link runtime (``embedded/link/``: the
wire protocol of ``aiactl/aia_link.h``) with the controller exported by
:func:`aiactl.embedded.export.render_header`, for a Cortex-M3 (QEMU
``mps2-an385``, PSoC 5LP class), a Cortex-M4F (``mps2-an386``) or a Cortex-M0
(``microbit``, PSoC 4 class: no FPU, no divide).  :func:`boot` starts it in
QEMU with its UART on a pseudo-terminal, which :class:`aiactl.link.Link` opens
with pyserial exactly as it opens a board's USB serial port.  :func:`run_loop`
closes the loop sample by sample: the host's plant (anything
:func:`aiactl.simulate` takes) through the C core's ``aia_sim_ext`` loop (the
simulator's own sample: plant output, sensor, plant advance), the controller on
the target.  :func:`compare` is the back-to-back check against
:func:`aiactl.simulate` on the host.
"""

from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from ._core import check, load
from .errors import AiactlError, ConfigError
from .link import FMT_Q16, Hello, Link, LinkError
from .references import as_reference
from .sensor import Sensor
from .simulate import (Response, _TRACE_FIELDS, _PlantRows, _delay_rings, _grid, _limits, _opts, _struct_dtype,
                       SUMMARY_FIELDS, _INT_SUMMARY, simulate, window_start)
from .plants import as_plant

__all__ = ["Target", "TARGETS", "Firmware", "LoopResult", "firmware_sources", "build_firmware", "Qemu", "boot",
           "run_loop", "compare", "ICOUNT_SHIFT", "CLOCKS"]

#: QEMU -icount shift: one instruction = 2**ICOUNT_SHIFT ns of virtual time
ICOUNT_SHIFT = 10
#: clocks the instruction counts are stated against (Hz)
CLOCKS = {"PSoC 5LP (Cortex-M3) at 80 MHz": 80e6, "Cortex-M0 at 48 MHz": 48e6}


@dataclass(frozen=True)
class Target:
    """A QEMU machine and how to build for it."""

    name: str
    machine: str
    cpu: str | None
    arch: tuple[str, ...]
    startup: str
    ldscript: str
    port: str
    systick_hz: float
    code: int

    @property
    def ticks_per_insn(self) -> float:
        """SysTick ticks per instruction under ``-icount shift=ICOUNT_SHIFT``."""
        return self.systick_hz * (2 ** ICOUNT_SHIFT) * 1e-9


TARGETS = {
    "m3": Target("m3", "mps2-an385", "cortex-m3", ("-mcpu=cortex-m3", "-mthumb", "-mfloat-abi=soft"),
                 "startup_cm.S", "mps2.ld", "port_cmsdk.c", 25e6, 3),
    "m4f": Target("m4f", "mps2-an386", "cortex-m4", ("-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16",
                                                      "-mfloat-abi=hard"), "startup_cm.S", "mps2.ld",
                  "port_cmsdk.c", 25e6, 4),
    "m0": Target("m0", "microbit", None, ("-mcpu=cortex-m0", "-mthumb", "-mfloat-abi=soft"),
                 "startup_m0.S", "microbit.ld", "port_nrf51.c", 16e6, 10),
}
STRICT = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-ffp-contract=off")
CORE_FILES = ("aia_controller.c", "aia_types.c", "aia_fixed.c", "aia_link.c")
#: the objects of the link runtime (what PIL adds to a controller's firmware; the start-up is in every image)
RUNTIME_OBJECTS = ("pil_main", "port_", "aia_link")
#: symbols of pil_main.o that are the controller's, not the runtime's (its parameters and state)
CONTROLLER_SYMBOLS = ("aia_params", "aia_params_fx", "ctl")

CC = os.environ.get("ARM_CC", "arm-none-eabi-gcc")
SIZE = os.environ.get("ARM_SIZE", "arm-none-eabi-size")
QEMU = os.environ.get("QEMU_ARM", "qemu-system-arm")


def firmware_sources() -> dict[str, Path]:
    """Folders of the firmware sources: ``core`` (C sources), ``include``, ``link``, ``startup``.

    An installed package carries them (``aiactl/firmware``, ``aiactl/include``); a source
    tree has them under ``core/`` and ``embedded/``.
    """
    pkg = Path(__file__).resolve().parent
    if (pkg / "firmware" / "link" / "pil_main.c").is_file():
        return {"core": pkg / "firmware" / "core", "include": pkg / "include", "link": pkg / "firmware" / "link",
                "startup": pkg / "firmware" / "startup"}
    root = pkg.parents[1]
    if (root / "embedded" / "link" / "pil_main.c").is_file():
        return {"core": root / "core" / "src", "include": root / "core" / "include",
                "link": root / "embedded" / "link", "startup": root / "embedded" / "startup"}
    raise AiactlError("the firmware sources are not in this installation (aiactl/firmware); "
                      "reinstall the package from a source tree")


def need_tools(*tools: str) -> None:
    """Refuse with the Debian packages to install when a cross tool is missing."""
    missing = [t for t in tools if shutil.which(t) is None]
    if missing:
        raise AiactlError(f"missing tools: {', '.join(missing)} (Debian: apt-get install gcc-arm-none-eabi "
                          "libnewlib-arm-none-eabi qemu-system-arm)")


@dataclass(frozen=True)
class Firmware:
    """A built PIL firmware."""

    elf: Path
    target: Target
    fixed: bool
    sizes: Mapping[str, int]
    runtime: Mapping[str, int]
    command: str


def _map_sizes(map_text: str) -> dict[str, int]:
    """Flash (text, rodata, data) and RAM (data, bss) bytes of the runtime's objects, from a GNU ld map."""
    out = {"flash": 0, "ram": 0}
    pending: str | None = None
    for line in map_text.splitlines():
        m = re.match(r"^ (\.[\w.$]+)\s*$", line)
        if m:
            pending = m.group(1)
            continue
        m = re.match(r"^ (\.[\w.$]+)?\s+0x([0-9a-f]+)\s+0x([0-9a-f]+)\s+(\S+\.o)\s*$", line)
        if not m:
            pending = None
            continue
        sec = m.group(1) or pending or ""
        pending = None
        size = int(m.group(3), 16)
        obj = Path(m.group(4)).stem
        if size == 0:
            continue
        if not any(obj.startswith(p) for p in RUNTIME_OBJECTS):
            continue
        if sec.startswith((".text", ".rodata", ".isr_vector")):
            out["flash"] += size
        elif sec.startswith(".data"):
            out["flash"] += size
            out["ram"] += size
        elif sec.startswith((".bss", "COMMON")):
            out["ram"] += size
    return out


def build_firmware(controller: Any, dt: float, target: str, *, fixed: bool, build_dir: str | Path,
                   opt: str = "Os") -> Firmware:
    """Cross-compile the PIL firmware of `controller` at sample period dt for `target`.

    Parameters
    ----------
    controller : PI | PID | AIA | NonlinearAIA
        The controller (exported by :func:`aiactl.embedded.export.render_header`).
    dt : float
        Sample period, s.
    target : {"m3", "m4f", "m0"}
        The QEMU machine (and part class).
    fixed : bool
        The fixed-point controller (``aia_fixed.h``; Q16.16 on the wire) instead of the float one.
    build_dir : path
        Where the header, objects, map and ELF go.
    opt : str
        Optimisation level (``Os`` or ``O2``).

    Returns
    -------
    Firmware
    """
    from .embedded.export import render_header

    if target not in TARGETS:
        raise ConfigError(f"--target must be one of {', '.join(TARGETS)}, got {target!r}")
    need_tools(CC, SIZE)
    tg = TARGETS[target]
    src = firmware_sources()
    bd = Path(build_dir)
    bd.mkdir(parents=True, exist_ok=True)
    (bd / "aiactl_params.h").write_text(render_header(controller, dt, fixed=fixed), encoding="utf-8")
    elf = bd / f"pil_{target}{'_fixed' if fixed else ''}.elf"
    objs = []
    flags = [*tg.arch, f"-{opt}", *STRICT, "-DAIA_USE_FLOAT=1", "-ffunction-sections", "-fdata-sections",
             f"-DPIL_FIXED={int(fixed)}", f"-DPIL_TARGET={tg.code}", f"-I{src['include']}", f"-I{src['startup']}",
             f"-I{src['link']}", f"-I{bd}"]
    units = [src["startup"] / tg.startup, src["startup"] / "fw.c", src["link"] / "pil_main.c",
             src["link"] / tg.port, *(src["core"] / f for f in CORE_FILES)]
    cmds = []
    for u in units:
        o = bd / (u.stem + ".o")
        cmd = [CC, *tg.arch, "-c", str(u), "-o", str(o)] if u.suffix == ".S" else \
            [CC, *flags, "-c", str(u), "-o", str(o)]
        cmds.append(cmd)
        objs.append(str(o))
    cmds.append([CC, *tg.arch, "-nostartfiles", "--specs=nano.specs", "-Wl,--gc-sections",
                 f"-T{src['startup'] / tg.ldscript}", f"-Wl,-Map={elf.with_suffix('.map')}", *objs, "-lm",
                 "-o", str(elf)])
    for cmd in cmds:
        res = subprocess.run(cmd, capture_output=True, text=True)
        if res.returncode != 0:
            raise AiactlError(f"firmware build failed: {' '.join(cmd)}\n{res.stdout}{res.stderr}")
    res = subprocess.run([SIZE, "-B", str(elf)], capture_output=True, text=True, check=True)
    text, data, bss = (int(x) for x in res.stdout.splitlines()[1].split()[:3])
    sizes = {"text": text, "data": data, "bss": bss, "flash": text + data, "ram": data + bss}
    runtime = _map_sizes(elf.with_suffix(".map").read_text(errors="replace"))
    nm = subprocess.run([CC.replace("gcc", "nm"), "-S", "-t", "d", str(elf)], capture_output=True, text=True)
    for line in nm.stdout.splitlines():
        parts = line.split()
        if len(parts) == 4 and parts[3] in CONTROLLER_SYMBOLS:
            kind = parts[2].lower()
            size_ = int(parts[1])
            if kind in ("r", "t", "d"):
                runtime["flash"] -= size_
            if kind in ("b", "d"):
                runtime["ram"] -= size_
    return Firmware(elf, tg, fixed, sizes, runtime, " && ".join(" ".join(c) for c in cmds))


class Qemu:
    """A firmware running in qemu-system-arm with its first UART on a pty (``.pty``)."""

    def __init__(self, fw: Firmware, *, icount: bool = True, timeout: float = 20.0) -> None:
        need_tools(QEMU)
        tg = fw.target
        cmd = [QEMU, "-M", tg.machine, *(["-cpu", tg.cpu] if tg.cpu else []), "-nographic", "-monitor", "none",
               "-serial", "pty", "-semihosting-config", "enable=on,target=native"]
        if icount:
            cmd += ["-icount", f"shift={ICOUNT_SHIFT}"]
        cmd += ["-kernel", str(fw.elf)]
        self.command = " ".join(cmd)
        self._log = tempfile.TemporaryFile()
        self.proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=self._log, stderr=subprocess.STDOUT)
        self.pty = ""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self._log.seek(0)
            text = self._log.read().decode(errors="replace")
            m = re.search(r"char device redirected to (\S+)", text)
            if m:
                self.pty = m.group(1)
                break
            if self.proc.poll() is not None:
                break
            time.sleep(0.02)
        if not self.pty:
            self.close()
            raise AiactlError(f"QEMU did not start ({self.command}): {self.output()[-800:]}")

    def output(self) -> str:
        """What QEMU printed so far."""
        self._log.seek(0)
        return self._log.read().decode(errors="replace")

    def close(self) -> None:
        """Stop QEMU."""
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()

    def __enter__(self) -> "Qemu":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def boot(fw: Firmware, *, icount: bool = True) -> Qemu:
    """Start `fw` in QEMU; the pty of its UART is ``.pty``."""
    return Qemu(fw, icount=icount)


@dataclass
class LoopResult:
    """A closed loop run with the controller on a target (everything received, also after a failure)."""

    response: Response
    n_done: int
    ticks: np.ndarray
    inlet: np.ndarray
    exhaust: np.ndarray
    u_raw: np.ndarray
    hello: Hello | None
    error: LinkError | None
    stack_bytes: int | None = None
    max_ticks: int | None = None
    wall_s: float = 0.0
    link_bytes: tuple[int, int] = (0, 0)
    extra: dict[str, Any] = field(default_factory=dict)


class HostLoop:
    """The host's side of a closed loop: the plant and sensor in the C core's ``aia_sim_ext`` run.

    ``ext`` is the run (``aia_sim_ext_measure`` / ``_apply`` / ``_end``), ``traces`` its trace
    arrays (NaN where not stepped), ``u0`` the plant's rest input at y0 (the controller's u_{-1}).
    """

    def __init__(self, plant: Any, r: np.ndarray, dt: float, *, sensor: Sensor, substeps: int, y0: float,
                 settle_band: float = 0.02, limit: float = math.inf, win_start: int = 0,
                 hunting: bool = True) -> None:
        core = load("double")
        ffi, lib = core.ffi, core.lib
        n = int(r.size)
        self.r = np.ascontiguousarray(r, dtype=float)
        pbuf = np.zeros((1, ffi.sizeof("aia_plant")), dtype=np.uint8)
        u0s = _PlantRows(core, [plant], dt, substeps).fill(0, 1, np.array([y0]), pbuf)
        self._rings = _delay_rings(core, [plant], u0s, dt, substeps, pbuf)  # the delay line, if any
        self.u0 = float(u0s[0])
        self._plant = ffi.new("aia_plant *")
        ffi.memmove(self._plant, pbuf.tobytes(), pbuf.size)
        self._opts = ffi.new("aia_sim_opts *")
        for k, v in _opts(core, n, dt, sensor, y0, settle_band, limit, win_start, hunting).items():
            setattr(self._opts, k, v)
        self.traces = {k: np.full(n, np.nan) for k in _TRACE_FIELDS}
        self.traces["flags"] = np.zeros(n, dtype=np.uint32)
        self._tr = ffi.new("aia_trace *")
        for k in _TRACE_FIELDS:
            setattr(self._tr, k, ffi.cast("double *", ffi.from_buffer(self.traces[k])))
        self._tr.flags = ffi.cast("unsigned int *", ffi.from_buffer(self.traces["flags"]))
        self.ext = ffi.new("aia_sim_ext *")
        r_c = ffi.cast("double *", ffi.from_buffer(self.r))
        check(core, lib.aia_sim_ext_begin(self.ext, self._plant, self._opts, r_c, self._tr, self.u0),
              "aia_sim_ext_begin")


def run_loop(link: Link, plant: Any, controller: Any, reference: Any = 100.0, t_end: float = 10.0,
             dt: float = 0.001, *, sensor: Sensor | None = None, substeps: int = 1, settle_band: float = 0.02,
             diverge_limit: float | None = None, hunting: bool = True,
             on_sample: Callable[[int, Link], None] | None = None,
             progress: Callable[[int, int], None] | None = None) -> LoopResult:
    """Close the loop over `link`: the host's plant and sensor (the C core's ``aia_sim_ext``), the target's controller.

    The target's controller is the one built into its firmware; `controller` is what the
    response reports and the comparison simulates.  On a link failure the target is told to
    stop (valves closed) and the run ends at the last sample stepped: the result holds every
    sample received, ``error`` the :class:`aiactl.link.LinkError`.

    Parameters
    ----------
    link : aiactl.link.Link
        The open link to the target.
    plant, controller, reference, t_end, dt, sensor, substeps, settle_band, diverge_limit, hunting
        As for :func:`aiactl.simulate`.
    on_sample : callable, optional
        ``on_sample(k, link)`` before sample k is sent (fault injection in tests).
    progress : callable, optional
        ``progress(k, n)`` every 1000 samples.

    Returns
    -------
    LoopResult
    """
    core = load("double")
    ffi, lib = core.ffi, core.lib
    n, t = _grid(float(t_end), float(dt))
    ref = as_reference(reference)
    pl = as_plant(plant)
    sens = sensor or Sensor()
    r = np.ascontiguousarray(ref.values(t), dtype=float)
    limit = float(_limits(core, np.array([np.max(np.abs(r))]), 1, diverge_limit)[0])
    w0 = window_start(n, float(dt), None)
    host = HostLoop(pl, r, float(dt), sensor=sens, substeps=substeps, y0=float(ref.r_initial),
                    settle_band=settle_band, limit=limit, win_start=w0, hunting=hunting)
    ext, tr_arrays, u0 = host.ext, host.traces, host.u0
    ym = ffi.new("double *")
    ticks = np.zeros(n, dtype=np.int64)
    inlet = np.zeros(n, dtype=np.int32)
    exhaust = np.zeros(n, dtype=np.int32)
    u_raw = np.zeros(n, dtype=np.int64)
    error: LinkError | None = None
    hello: Hello | None = None
    kp = ki = math.nan
    t0 = time.perf_counter()
    try:
        hello = link.reset(u0)
        if abs(hello.dt - dt) > 0.5e-6:
            raise LinkError("target", f"the target's firmware runs at dt = {hello.dt:g} s, the run at {dt:g} s")
        kp, ki = hello.kp, hello.ki
        for k in range(n):
            st = lib.aia_sim_ext_measure(ext, ym)
            if st == lib.AIA_WARN_DIVERGED:
                break
            check(core, st, "aia_sim_ext_measure")
            if on_sample is not None:
                on_sample(k, link)
            out = link.step(k, float(r[k]), float(ym[0]))
            kp, ki = out.kp, out.ki
            ticks[k], inlet[k], exhaust[k], u_raw[k] = out.ticks, out.inlet, out.exhaust, out.u_raw
            st = lib.aia_sim_ext_apply(ext, out.u, kp, ki, 0.0, math.nan, math.nan, out.flags, 0)
            check(core, st, "aia_sim_ext_apply")
            if progress is not None and k % 1000 == 0:
                progress(k, n)
    except LinkError as exc:
        error = exc
    except KeyboardInterrupt:
        link.stop(timeout=0.5)  # Ctrl-C: the valves closed before the interrupt goes on
        raise
    wall = time.perf_counter() - t0
    stopped = link.stop(timeout=min(link.timeout, 1.0)) if (error is None or error.kind != "port") else None
    sums = ffi.new("aia_summary *")
    lib.aia_sim_ext_end(ext, sums, kp, ki, 0.0)
    n_done = int(ext.k)
    sarr = np.frombuffer(ffi.buffer(sums), dtype=_struct_dtype(core, "aia_summary"))
    summary: dict[str, float] = {f: (int(sarr[f][0]) if f in _INT_SUMMARY else float(sarr[f][0]))
                                 for f in SUMMARY_FIELDS}
    if not ref.is_step:
        for f in ("overshoot", "rise_time", "settling_time"):
            summary[f] = math.nan
    resp = Response(t, r, tr_arrays["y"], tr_arrays["ym"], tr_arrays["u"], tr_arrays["kp"], tr_arrays["ki"],
                    tr_arrays["kd"], tr_arrays["eta"], tr_arrays["i_term"], tr_arrays["flags"], summary, ref,
                    controller, pl, float(dt), label=f"{getattr(controller, 'TYPE', 'controller')} on target",
                    settle_band=settle_band)
    return LoopResult(resp, n_done, ticks[:n_done], inlet[:n_done], exhaust[:n_done], u_raw[:n_done], hello, error,
                      stopped[0] if stopped else None, stopped[1] if stopped else None, wall,
                      (link.sent_bytes, link.received_bytes), {"u0": u0})


def compare(res: LoopResult, plant: Any, controller: Any, reference: Any, t_end: float, dt: float, *,
            sensor: Sensor | None, fixed: bool, substeps: int = 1, settle_band: float = 0.02,
            diverge_limit: float | None = None) -> dict[str, Any]:
    """Back-to-back: the target's run against :func:`aiactl.simulate` on the host (same plant, sensor, reference).

    Fixed point: the host runs the fixed-point controller (``simulate(..., fixed=True)``): u and y must
    agree bit for bit.  Float: the host simulates in double; the target's float controller is also
    replayed on the host's float build with the measurements it received (``replay_ulp_u``: 0 when the
    target computes what the host's float build computes).
    """
    host = simulate(plant, controller, reference, t_end, dt, sensor=sensor, substeps=substeps,
                    settle_band=settle_band, diverge_limit=diverge_limit, fixed=fixed)
    k = res.n_done
    tgt = res.response
    du = np.abs(tgt.u[:k] - host.u[:k])
    dy = np.abs(tgt.y[:k] - host.y[:k])
    out: dict[str, Any] = {
        "host": "simulate(fixed=True)" if fixed else "simulate (double)",
        "samples": k, "max_abs_du": float(np.max(du)) if k else 0.0, "max_abs_dy": float(np.max(dy)) if k else 0.0,
        "first_du_sample": int(np.argmax(du > 0)) if k and np.any(du > 0) else None,
        "host_response": host,
    }
    if not fixed and k:
        out["replay_ulp_u"] = _replay_float(res, controller, dt)
    return out


def _replay_float(res: LoopResult, controller: Any, dt: float) -> int:
    """Max ulp distance between the target's u and the host float build stepped on the same r, ym."""
    core = load("float")
    ffi, lib = core.ffi, core.lib
    c = ffi.new("aia_ctrl *")
    check(core, lib.aia_ctrl_init(c, controller.c_config(dt, core)), "aia_ctrl_init")
    u0 = res.extra.get("u0", 0.0)
    if u0:
        check(core, lib.aia_ctrl_set_integral_term(c, u0), "aia_ctrl_set_integral_term")
        check(core, lib.aia_ctrl_set_last_output(c, u0), "aia_ctrl_set_last_output")
    ub = ffi.new("float *")
    resp = res.response
    r32 = resp.r.astype(np.float32)
    y32 = resp.ym.astype(np.float32)
    host = np.empty(res.n_done, dtype=np.float32)
    for k in range(res.n_done):
        lib.aia_ctrl_step(c, float(r32[k]), float(y32[k]), ub)
        host[k] = ub[0]
    tgt = res.u_raw.astype(np.int64) & 0xFFFFFFFF
    hb = host.view(np.uint32).astype(np.int64)

    def key(b: np.ndarray) -> np.ndarray:
        return np.where(b & 0x80000000, 0xFFFFFFFF - b, b | 0x80000000)
    return int(np.max(np.abs(key(tgt) - key(hb)))) if res.n_done else 0
