#!/usr/bin/env python3
"""aiactl embedded tooling: cross builds, size report, QEMU tests, benchmarks.

    emb.py build [--build-dir DIR]   cross-compile the controller core for Cortex-M3
                                     (soft float) and Cortex-M4F (hard float) at -Os
                                     and -O2, link the size probes (size.json), the
                                     golden-vector, example and benchmark firmware
    emb.py check [--build-dir DIR]   run the golden vectors and the example firmware
                                     under qemu-system-arm, the fixed-point host test
                                     (check.json); exit 1 on a failure
    emb.py bench [--build-dir DIR]   instructions per step on the target (QEMU -icount)
                                     and the host (callgrind) (bench.json)
    emb.py all                       the three in turn

check and bench build first unless --no-build is given.

embedded/build.sh, embedded/check.sh and embedded/bench.sh call this script.
It needs arm-none-eabi-gcc (with newlib), qemu-system-arm, a host C compiler,
and the aiactl Python package (golden vectors, export); valgrind for the host
benchmark.  Every command it runs is written to <build-dir>/commands.log.
"""
from __future__ import annotations

import argparse
import concurrent.futures as cf
import json
import os
import re
import shlex
import shutil
import struct
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Iterable, Sequence

ROOT = Path(__file__).resolve().parents[2]
EMB = ROOT / "embedded"
CORE_INC = ROOT / "core" / "include"
CORE_SRC = ROOT / "core" / "src"
EXAMPLE = ROOT / "examples" / "firmware"
# The controller core only: no simulator (aia_sim.c, aia_plant.c, aia_pneumatic.c).
CORE_FILES = ("aia_controller.c", "aia_types.c", "aia_fixed.c")

CC = os.environ.get("ARM_CC", "arm-none-eabi-gcc")
SIZE = os.environ.get("ARM_SIZE", "arm-none-eabi-size")
NM = os.environ.get("ARM_NM", "arm-none-eabi-nm")
HOST_CC = os.environ.get("CC", "cc")
QEMU = os.environ.get("QEMU_ARM", "qemu-system-arm")

STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-ffp-contract=off"]
COMMON = STRICT + ["-DAIA_USE_FLOAT=1", "-ffunction-sections", "-fdata-sections"]
ARCH = {
    "m3": ["-mcpu=cortex-m3", "-mthumb", "-mfloat-abi=soft"],
    "m4f": ["-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard"],
    # Cortex-M0 (ARMv6-M, PSoC 4 class): no FPU, no divide instruction, Thumb-1 start-up
    "m0": ["-mcpu=cortex-m0", "-mthumb", "-mfloat-abi=soft"],
}
CONFIGS = {f"{a}-{o}": (a, o) for a in ("m3", "m4f") for o in ("Os", "O2")}
CONFIGS["m0-Os"] = ("m0", "Os")
MACHINE = {"m3": ("mps2-an385", "cortex-m3"), "m4f": ("mps2-an386", "cortex-m4"), "m0": ("microbit", None)}
LDFLAGS = ["-nostartfiles", "--specs=nano.specs", "-Wl,--gc-sections"]
LDSCRIPT = EMB / "startup" / "mps2.ld"
LDSCRIPTS = {"m3": LDSCRIPT, "m4f": LDSCRIPT, "m0": EMB / "startup" / "microbit.ld"}
STARTUP = {"m3": "startup_cm.S", "m4f": "startup_cm.S", "m0": "startup_m0.S"}
# configurations whose flash takes only the golden cases with the fixed-point controller
SMALL_GOLDEN = ("m0-Os",)
SMALL_STEPS = 100
# example firmware: (variant, configuration, defines)
EXAMPLE_VARIANTS = (("float", "m3-O2", []), ("fixed", "m3-O2", ["-DIPA_FIXED=1"]),
                    ("m0-float", "m0-Os", ["-DHAL_CPU_HZ=16000000u"]),
                    ("m0-fixed", "m0-Os", ["-DIPA_FIXED=1", "-DHAL_CPU_HZ=16000000u"]))

PROBES = ("baseline", "pi", "pid", "aia_pi", "aia_pid", "nlaia_pi", "nlaia_pid", "all_safeguards",
          "fixed_pi", "fixed_nlaia_pi")
PROBE_LABEL = {
    "pi": "PI", "pid": "PID (filtered, on measurement)", "aia_pi": "AIA PI (fixed eta)",
    "aia_pid": "AIA PID", "nlaia_pi": "nonlinear AIA PI", "nlaia_pid": "nonlinear AIA PID",
    "all_safeguards": "AIA PID + every safeguard", "fixed_pi": "fixed-point PI (Q16.16)",
    "fixed_nlaia_pi": "fixed-point nonlinear AIA PI",
}
# Benchmark table: one golden case per controller type.
BENCH_ROWS = (
    ("pi", "pi", "PI"),
    ("pid_meas", "pid", "PID"),
    ("aia_signal", "aia_signal", "AIA PI, signal reading"),
    ("aia_branch", "aia_branch", "AIA PI, branch reading"),
    ("aia_pid", "aia_pid", "AIA PID"),
    ("nlaia_emax", "nlaia_emax", "nonlinear AIA PI, clip e_max"),
    ("nlaia_sqrt_emax", "nlaia_sqrt", "nonlinear AIA PI, clip sqrt(e_max)"),
    ("nlaia_pid", "nlaia_pid", "nonlinear AIA PID"),
    ("sat_aw_cond", "pi_limits", "PI, limits + conditional AW"),
    ("edge_random_all", "all_safeguards", "AIA PID, every safeguard"),
    ("fx:pi", "fixed_pi", "fixed-point PI"),
    ("fx:aia_branch", "fixed_aia", "fixed-point AIA PI"),
    ("fx:nlaia_emax", "fixed_nlaia", "fixed-point nonlinear AIA PI"),
)
# QEMU -icount shift=10: one instruction = 1024 ns; SysTick at 25 MHz: 25.6 ticks per instruction.
ICOUNT_SHIFT = 10
TICKS_PER_INSN = 25e6 * (2**ICOUNT_SHIFT) * 1e-9


class Ctx:
    """Build folder, command log and a thread pool."""

    def __init__(self, build: Path, verbose: bool = False, fresh_log: bool = False) -> None:
        self.build = build
        self.build.mkdir(parents=True, exist_ok=True)
        self.log = open(self.build / "commands.log", "w" if fresh_log else "a", encoding="utf-8")
        self.log.write(f"# emb.py {' '.join(sys.argv[1:])}  ({time.strftime('%Y-%m-%d %H:%M:%S')})\n")
        self.verbose = verbose
        self.pool = cf.ThreadPoolExecutor(max_workers=max(2, os.cpu_count() or 2))

    def run(self, cmd: Sequence[str], *, timeout: float | None = 120, check: bool = True,
            cwd: Path | None = None, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
        line = " ".join(shlex.quote(str(c)) for c in cmd)
        self.log.write(line + "\n")
        self.log.flush()
        if self.verbose:
            print("+", line, flush=True)
        res = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, timeout=timeout,
                             cwd=cwd, env=env)
        if check and res.returncode != 0:
            raise SystemExit(f"command failed ({res.returncode}): {line}\n{res.stdout}\n{res.stderr}")
        return res

    def map(self, fn: Any, items: Iterable[Any]) -> list[Any]:
        return list(self.pool.map(fn, items))


def need_tools(*tools: str) -> None:
    missing = [t for t in tools if shutil.which(t) is None]
    if missing:
        raise SystemExit(f"missing tools: {', '.join(missing)} (Debian: apt-get install gcc-arm-none-eabi "
                         "libnewlib-arm-none-eabi qemu-system-arm valgrind)")


def write_json(path: Path, doc: Any) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(doc, indent=1, sort_keys=False) + "\n")
    os.replace(tmp, path)


def f32(bits_hex: str) -> float:
    return struct.unpack("<f", struct.pack("<I", int(bits_hex, 16)))[0]


# ------------------------------------------------------------------ compile

def cflags(cfg: str, *extra: str) -> list[str]:
    arch, opt = CONFIGS[cfg]
    return [*ARCH[arch], f"-{opt}", *COMMON, f"-I{CORE_INC}", f"-I{EMB / 'startup'}", *extra]


def compile_obj(ctx: Ctx, cfg: str, src: Path, out: Path, extra: Sequence[str] = ()) -> Path:
    out.parent.mkdir(parents=True, exist_ok=True)
    if src.suffix == ".S":
        arch, _ = CONFIGS[cfg]
        ctx.run([CC, *ARCH[arch], "-c", src, "-o", out])
    else:
        ctx.run([CC, *cflags(cfg, *extra), "-c", src, "-o", out])
    return out


def link(ctx: Ctx, cfg: str, objs: Sequence[Path], out: Path) -> Path:
    arch, _ = CONFIGS[cfg]
    ctx.run([CC, *ARCH[arch], *LDFLAGS, f"-T{LDSCRIPTS[arch]}", f"-Wl,-Map={out.with_suffix('.map')}", *objs,
             "-lm", "-o", out])
    return out


def core_objects(ctx: Ctx, cfg: str) -> dict[str, Path]:
    """The controller core, the runtime and the start-up for one configuration."""
    od = ctx.build / "obj" / cfg
    jobs = [(CORE_SRC / f, od / (Path(f).stem + ".o"), ["-fstack-usage"]) for f in CORE_FILES]
    jobs += [(EMB / "startup" / "fw.c", od / "fw.o", []),
             (EMB / "startup" / STARTUP[CONFIGS[cfg][0]], od / "startup.o", [])]
    ctx.map(lambda j: compile_obj(ctx, cfg, j[0], j[1], j[2]), jobs)
    return {p.stem: p for _, p, _ in jobs}


def stack_usage(ctx: Ctx, cfg: str) -> dict[str, int]:
    out = {}
    for su in (ctx.build / "obj" / cfg).glob("*.su"):
        for line in su.read_text().splitlines():
            parts = line.split("\t")
            if len(parts) >= 2:
                fn = parts[0].rsplit(":", 1)[-1]
                out[fn] = int(parts[1])
    return out


def size_of(ctx: Ctx, elf: Path) -> dict[str, int]:
    res = ctx.run([SIZE, "-B", elf])
    text, data, bss = (int(x) for x in res.stdout.splitlines()[1].split()[:3])
    return {"text": text, "data": data, "bss": bss, "flash": text + data, "ram": data + bss}


def _symbol_group(name: str) -> str:
    if name.startswith(("aia_", "fx_")):
        return "aiactl core"
    if name in ("sqrtf", "fabsf", "__errno", "impure_data", "_impure_ptr") or name.startswith(("__ieee754", "__math_")):
        return "libm"
    if name in ("memset", "memcpy", "memmove"):
        return "libc"
    if name.startswith("__") and not name.startswith("__isr"):
        return "libgcc (soft float, 64-bit)"
    return "runtime + probe"


def symbol_groups(ctx: Ctx, elf: Path) -> dict[str, Any]:
    """Flash bytes of the linked image by origin: core, soft-float/libgcc, libm, libc, runtime.

    Code symbols are mapped onto address intervals, so aliases (__aeabi_fmul =
    __mulsf3) and nested entry points (__aeabi_fsub inside __addsf3) count once.
    """
    res = ctx.run([NM, "--size-sort", "-S", "-t", "d", elf])
    syms = []
    for line in res.stdout.splitlines():
        parts = line.split()
        if len(parts) < 4 or parts[2].lower() not in ("t", "r", "w"):
            continue
        syms.append((int(parts[0]), int(parts[1]), parts[3]))
    # larger symbols first at equal addresses, so the enclosing routine names the bytes
    syms.sort(key=lambda t: (t[0], -t[1]))
    groups: dict[str, int] = {}
    top: list[tuple[str, int]] = []
    covered = -1
    for addr, size, name in syms:
        end = addr + size
        own = end - max(addr, covered + 1) if end - 1 > covered else 0
        if own <= 0:
            continue
        covered = end - 1
        g = _symbol_group(name)
        groups[g] = groups.get(g, 0) + own
        top.append((name, own))
    top.sort(key=lambda t: -t[1])
    return {"groups": groups, "largest": [{"symbol": n, "bytes": s} for n, s in top[:12]]}


# ----------------------------------------------------------- host reference

def host_core(ctx: Ctx, precision: str) -> Any:
    """The controller core of the current sources built for the host, loaded with cffi."""
    import cffi
    import numpy as np
    from aiactl._core import Core

    hd = ctx.build / "host"
    hd.mkdir(parents=True, exist_ok=True)
    defs = ["-DAIA_USE_FLOAT=1"] if precision == "float" else []
    lib = hd / f"libaiactl_ref_{precision}.so"
    srcs = [CORE_SRC / f for f in CORE_FILES]
    ctx.run([HOST_CC, "-O2", "-shared", "-fPIC", *STRICT, *defs, f"-I{CORE_INC}", *srcs, "-lm", "-o", lib])
    pre = subprocess.run([HOST_CC, "-E", "-P", "-nostdinc", f"-I{ROOT / 'core' / 'cffi' / 'fakeinc'}",
                          f"-I{CORE_INC}", *defs, "-x", "c", "-"],
                         input='#include "aiactl/aia_controller.h"\n#include "aiactl/aia_fixed.h"\n', capture_output=True, text=True, check=True)
    ffi = cffi.FFI()
    ffi.cdef(pre.stdout)
    handle = ffi.dlopen(str(lib))
    dtype = np.dtype(np.float32 if precision == "float" else np.float64)
    if handle.aia_real_size() != dtype.itemsize:
        raise SystemExit(f"{lib}: wrong aia_real size")
    return Core(ffi, handle, precision, dtype, str(lib))


# --------------------------------------------------------------------- build

def build_size(ctx: Ctx, objs: dict[str, dict[str, Path]]) -> dict[str, Any]:
    def one(job: tuple[str, str]) -> tuple[str, str, dict[str, int]]:
        cfg, probe = job
        d = ctx.build / "size" / cfg
        o = compile_obj(ctx, cfg, EMB / "size" / "probe_main.c", d / f"{probe}.o", [f"-DPROBE_{probe.upper()}"])
        core = objs[cfg]
        elf = link(ctx, cfg, [core["startup"], core["fw"], o, core["aia_controller"], core["aia_types"],
                              core["aia_fixed"]], d / f"{probe}.elf")
        return cfg, probe, size_of(ctx, elf)

    results = ctx.map(one, [(c, p) for c in CONFIGS for p in PROBES])
    table: dict[str, Any] = {c: {} for c in CONFIGS}
    for cfg, probe, sz in results:
        table[cfg][probe] = sz
    for cfg in CONFIGS:
        base = table[cfg]["baseline"]
        for p in PROBES[1:]:
            t = table[cfg][p]
            t["controller_flash"] = t["flash"] - base["flash"]
            t["controller_ram"] = t["ram"] - base["ram"]
    detail = {cfg: {p: symbol_groups(ctx, ctx.build / "size" / cfg / f"{p}.elf")
                    for p in ("all_safeguards", "fixed_nlaia_pi")} for cfg in CONFIGS}
    doc = {
        "what": "bytes; flash = text + data, ram = data + bss (static; the stack is extra); "
                "controller_* = probe minus the baseline probe (start-up, semihosting exit, volatile I/O)",
        "flags": {cfg: [*ARCH[CONFIGS[cfg][0]], f"-{CONFIGS[cfg][1]}", *COMMON] for cfg in CONFIGS},
        "ldflags": [*LDFLAGS, "-T", "embedded/startup/mps2.ld", "-lm"],
        "sizes": table,
        "breakdown": detail,
        "stack_bytes": {cfg: {k: v for k, v in stack_usage(ctx, cfg).items()
                              if k in ("aia_ctrl_step", "aia_fx_step", "aia_cosh", "aia_fx_cosh",
                                       "aia_ctrl_init", "aia_ctrl_config_validate")} for cfg in CONFIGS},
    }
    write_json(ctx.build / "size.json", doc)
    return doc


def print_size(doc: dict[str, Any]) -> None:
    cfgs = list(CONFIGS)
    print("\nController flash / RAM (bytes, probe minus baseline; arm-none-eabi-size, --gc-sections)")
    print(f"{'controller':34s}" + "".join(f"{c:>16s}" for c in cfgs))
    for p in PROBES[1:]:
        row = f"{PROBE_LABEL[p]:34s}"
        for c in cfgs:
            t = doc["sizes"][c][p]
            row += f"{t['controller_flash']:>10d} /{t['controller_ram']:>4d}"
        print(row)
    b = doc["sizes"]
    print(f"{'(baseline image: flash / ram)':34s}" + "".join(
        f"{b[c]['baseline']['flash']:>10d} /{b[c]['baseline']['ram']:>4d}" for c in cfgs))
    print("stack of aia_ctrl_step / aia_fx_step (own frame, bytes): " + ", ".join(
        f"{c} {doc['stack_bytes'][c].get('aia_ctrl_step', '?')}/{doc['stack_bytes'][c].get('aia_fx_step', '?')}"
        for c in cfgs))


def _prefix(v: Any, n: int) -> Any:
    """The golden vector of the first n steps of v's case."""
    import dataclasses
    from aiactl.embedded import golden
    k = v.case.n
    case = dataclasses.replace(v.case, r=v.case.r[:n], y=v.case.y[:n])
    out = {p: {ch: (a[:n] if hasattr(a, "shape") and a.shape[:1] == (k,) else a) for ch, a in d.items()}
           for p, d in v.out.items()}
    return golden.GoldenVector(case, out)


def build_golden(ctx: Ctx, objs: dict[str, dict[str, Path]]) -> None:
    from aiactl.embedded import golden
    gd = ctx.build / "golden"
    gd.mkdir(parents=True, exist_ok=True)
    cf_, cd_ = host_core(ctx, "float"), host_core(ctx, "double")
    t0 = time.perf_counter()
    vecs = golden.generate(core_float=cf_, core_double=cd_)
    golden.write_header(vecs, gd / "golden_vectors.h", cf_)
    write_json(gd / "cases.json", golden._clean(golden.cases_json(vecs)))
    print(f"golden: {len(vecs)} cases, {sum(v.case.n for v in vecs)} steps "
          f"({time.perf_counter() - t0:.1f} s) -> {gd / 'golden_vectors.h'}")
    # the Cortex-M0 part (256 KiB flash on the microbit) gets the fixed-point cases only, each its
    # first SMALL_STEPS steps (a prefix of a run is a run: the expected outputs are the same)
    small = [_prefix(v, SMALL_STEPS) for v in vecs if v.case.fixed]
    (gd / "small").mkdir(exist_ok=True)
    golden.write_header(small, gd / "small" / "golden_vectors.h", cf_)
    write_json(gd / "small" / "cases.json", golden._clean(golden.cases_json(small)))

    def fw(job: tuple[str, str, Path, list[str]]) -> Path:
        cfg, name, src, extra = job
        inc = [f"-I{EMB / 'golden'}", f"-I{gd / 'small' if cfg in SMALL_GOLDEN else gd}"]
        o = compile_obj(ctx, cfg, src, gd / cfg / f"{name}.o", [*inc, *extra])
        core = objs[cfg]
        return link(ctx, cfg, [core["startup"], core["fw"], o, core["aia_controller"], core["aia_types"],
                               core["aia_fixed"]], gd / cfg / f"{name}.elf")

    jobs = [(cfg, "golden", EMB / "golden" / "golden_main.c", ["-DGV_WITH_FIXED"]) for cfg in CONFIGS]
    jobs += [(cfg, "bench", EMB / "bench" / "bench_main.c", []) for cfg in ("m3-Os", "m3-O2", "m4f-O2")]
    ctx.map(fw, jobs)


def build_example(ctx: Ctx, objs: dict[str, dict[str, Path]]) -> None:
    from aiactl.embedded.export import export_header
    ed = ctx.build / "example"
    ed.mkdir(parents=True, exist_ok=True)
    hdr = export_header(EXAMPLE / "ipa_controller.toml", None, ed / "aiactl_params.h", fixed=True)
    committed = EXAMPLE / "aiactl_params.h"
    if committed.read_text() != hdr.read_text():
        print(f"warning: {committed} differs from a fresh export of ipa_controller.toml; "
              "the firmware uses the fresh one", file=sys.stderr)
    # the board template (hal.h) for the Cortex-M3 (mps2-an385) and the Cortex-M0 (microbit, 16 MHz)
    for variant, cfg, extra in EXAMPLE_VARIANTS:
        core = objs[cfg]
        inc = [f"-I{ed}", f"-I{EXAMPLE}", *extra]
        a = compile_obj(ctx, cfg, EXAMPLE / "ipa_app.c", ed / variant / "ipa_app.o", inc)
        h = compile_obj(ctx, cfg, EXAMPLE / "hal_qemu.c", ed / variant / "hal_qemu.o", inc)
        link(ctx, cfg, [core["startup"], core["fw"], a, h, core["aia_controller"], core["aia_types"],
                        core["aia_fixed"]], ed / variant / "ipa_example.elf")


def build_host_bench(ctx: Ctx) -> None:
    hd = ctx.build / "host"
    gd = ctx.build / "golden"
    for prec in ("double", "float"):
        defs = ["-DAIA_USE_FLOAT=1"] if prec == "float" else ["-DGV_ALLOW_DOUBLE"]
        srcs = [EMB / "bench" / "host_bench.c", *(CORE_SRC / f for f in CORE_FILES)]
        ctx.run([HOST_CC, "-O2", "-g", "-std=c99", "-Wall", "-Wextra", "-ffp-contract=off", *defs,
                 f"-I{CORE_INC}", f"-I{EMB / 'golden'}", f"-I{gd}", *srcs, "-lm", "-o", hd / f"host_bench_{prec}"])


def cmd_build(ctx: Ctx) -> int:
    need_tools(CC, SIZE, NM, HOST_CC)
    t0 = time.perf_counter()
    objs = {cfg: core_objects(ctx, cfg) for cfg in CONFIGS}
    print(f"core ({', '.join(CORE_FILES)}) compiled for {', '.join(CONFIGS)} with {' '.join(COMMON)}")
    doc = build_size(ctx, objs)
    print_size(doc)
    print(f"-> {ctx.build / 'size.json'}")
    build_golden(ctx, objs)
    build_example(ctx, objs)
    if shutil.which("valgrind"):
        build_host_bench(ctx)
    print(f"build done in {time.perf_counter() - t0:.1f} s")
    return 0


# --------------------------------------------------------------------- check

def qemu(ctx: Ctx, elf: Path, arch: str, *, icount: str | None = None, timeout: float = 60) -> tuple[int, str]:
    need_tools(QEMU)
    machine, cpu = MACHINE[arch]
    cmd = [QEMU, "-M", machine, *(["-cpu", cpu] if cpu else []), "-nographic", "-monitor", "none", "-serial", "none",
           "-semihosting-config", "enable=on,target=native"]
    if icount:
        cmd += ["-icount", icount]
    cmd += ["-kernel", elf]
    try:
        res = ctx.run(cmd, timeout=timeout, check=False)
    except subprocess.TimeoutExpired:
        return -1, f"TIMEOUT after {timeout} s"
    return res.returncode, res.stdout + res.stderr


def parse_kv(line: str) -> dict[str, str]:
    return dict(re.findall(r"(\w+)=(\S+)", line))


def check_golden(ctx: Ctx) -> dict[str, Any]:
    from aiactl.embedded.golden import double_bound_ok, DOUBLE_ABS_BOUND, DOUBLE_REL_BOUND
    gd = ctx.build / "golden"
    meta_all = {c["name"]: c for c in json.loads((gd / "cases.json").read_text())["cases"]}
    meta_small = {c["name"]: c for c in json.loads((gd / "small" / "cases.json").read_text())["cases"]}
    out: dict[str, Any] = {"tolerance": {
        "float_target_vs_host": "0 ulp (bit for bit) for u, kp, ki, kd, eta; flags and status equal",
        "fixed_target_vs_host": "bit for bit: u (Q16.16), kp, ki (Q32.32) and flags of every step",
        "float_vs_double": f"max|x_f - x_d| <= {DOUBLE_REL_BOUND:g} max|x_d| + {DOUBLE_ABS_BOUND:g}, "
                           "per channel u, kp, ki, kd, cases with cmp_double"}, "configs": {}}
    ok_all = True
    for cfg in CONFIGS:
        arch = CONFIGS[cfg][0]
        meta = meta_small if cfg in SMALL_GOLDEN else meta_all
        rc, text = qemu(ctx, gd / cfg / "golden.elf", arch, timeout=60)
        cases = {}
        max_ulp = 0
        failures = []
        for line in text.splitlines():
            if not line.startswith("GV "):
                continue
            name = line.split()[1]
            kv = parse_kv(line)
            ulps = {ch: int(kv[f"ulp_{ch}"]) for ch in ("u", "kp", "ki", "kd", "eta")}
            max_ulp = max([max_ulp, *ulps.values()])
            rec: dict[str, Any] = {"init": int(kv["init"]), "ulp": ulps, "bad_flags": int(kv["bad_flags"]),
                                   "bad_status": int(kv["bad_status"])}
            dev = {ch: {"dmax": f32(kv[f"d_{ch}"]), "scale": f32(kv[f"s_{ch}"])} for ch in ("u", "kp", "ki", "kd")}
            rec["vs_double"] = dev
            if meta[name]["cmp_double"]:
                rec["within_double_bound"] = all(double_bound_ok(d["dmax"], d["scale"]) for d in dev.values())
                rel = [d["dmax"] / d["scale"] for d in dev.values() if d["scale"] > 0]
                rec["max_rel_vs_double"] = max(rel) if rel else 0.0
                if not rec["within_double_bound"]:
                    failures.append(f"{name}: float vs double outside the bound {dev}")
            if "fx" in kv:
                rec["fixed"] = {"init": int(kv["fx"]), "bad_steps": int(kv["fx_bad"]), "max_abs_du": f32(kv["fx_u"]),
                                "max_abs_dkp": f32(kv["fx_kp"]), "max_abs_dki": f32(kv["fx_ki"]),
                                "scale_u": dev["u"]["scale"]}
                if rec["fixed"]["init"] != 0 or rec["fixed"]["bad_steps"]:
                    failures.append(f"{name}: fixed point not bit-exact against the host {rec['fixed']}")
            if rec["init"] != 0 or any(ulps.values()) or rec["bad_flags"] or rec["bad_status"]:
                failures.append(f"{name}: not bit-exact {rec}")
            cases[name] = rec
        missing = sorted(set(meta) - set(cases))
        if missing:
            failures.append(f"cases missing from the output: {missing} (rc {rc}): {text[-500:]}")
        if rc != 0:
            failures.append(f"exit status {rc}")
        ok = not failures
        ok_all &= ok
        out["configs"][cfg] = {"machine": MACHINE[arch][0], "exit": rc, "ok": ok, "max_ulp": max_ulp,
                               "cases": cases, "failures": failures}
        n_exact = sum(1 for c in cases.values() if not any(c["ulp"].values()) and not c["bad_flags"]
                      and not c["bad_status"])
        print(f"golden {cfg:7s} on {MACHINE[arch][0]}: {n_exact}/{len(meta)} cases bit-exact, "
              f"max {max_ulp} ulp, exit {rc}" + ("" if ok else "  FAILED: " + "; ".join(failures)[:2000]))
    out["ok"] = ok_all
    return out


def check_example(ctx: Ctx) -> dict[str, Any]:
    ed = ctx.build / "example"
    res: dict[str, Any] = {}
    for variant, cfg, _ in EXAMPLE_VARIANTS:
        t0 = time.perf_counter()
        rc, text = qemu(ctx, ed / variant / "ipa_example.elf", CONFIGS[cfg][0], icount="shift=0,sleep=off",
                        timeout=60)
        end = [ln for ln in text.splitlines() if ln.startswith("IPA_END")]
        trace = [parse_kv(ln) | {"tick": ln.split()[1]} for ln in text.splitlines() if ln.startswith("T ")]
        rec: dict[str, Any] = {"exit": rc, "seconds": round(time.perf_counter() - t0, 2)}
        if end:
            kv = parse_kv(end[0])
            ref = int(kv["ref_um"]) / 1000
            rec.update(ticks=int(kv["ticks"]), final_mm=int(kv["final_um"]) / 1000, max_mm=int(kv["max_um"]) / 1000,
                       ref_mm=ref, overshoot_pct=100 * (int(kv["max_um"]) / 1000 - ref) / ref,
                       ok=kv["ok"] == "1" and rc == 0)
        else:
            rec.update(ok=False, output=text[-2000:])
        rec["trace"] = [{"t": int(t["tick"]) / 100, "y_mm": int(t["y_um"]) / 1000,
                         "inlet": int(t["inlet"]), "exhaust": int(t["exhaust"])} for t in trace]
        res[variant] = rec
        print(f"example ({variant}): " + (f"final {rec['final_mm']:.3f} mm (set-point {rec['ref_mm']} mm), "
              f"overshoot {rec['overshoot_pct']:.2f} %, {rec['ticks']} ticks, exit {rc}, {rec['seconds']} s"
              if "final_mm" in rec else f"FAILED (exit {rc})"))
    res["ok"] = all(res[v]["ok"] for v, _, _ in EXAMPLE_VARIANTS)
    return res


def check_fixed_host(ctx: Ctx) -> dict[str, Any]:
    """core/tests/test_fixed.c built for the host (double and float): cosh bound and closed loop."""
    hd = ctx.build / "host"
    hd.mkdir(parents=True, exist_ok=True)
    out: dict[str, Any] = {}
    for prec in ("double", "float"):
        defs = ["-DAIA_USE_FLOAT=1"] if prec == "float" else []
        exe = hd / f"test_fixed_{prec}"
        ctx.run([HOST_CC, "-O2", *STRICT, *defs, f"-I{CORE_INC}", f"-I{ROOT / 'core' / 'tests'}",
                 ROOT / "core" / "tests" / "test_fixed.c", *(CORE_SRC / f for f in CORE_FILES), "-lm", "-o", exe])
        res = ctx.run([exe], check=False)
        rec: dict[str, Any] = {"exit": res.returncode, "closed_loop": {}}
        for line in res.stdout.splitlines():
            if line.startswith("FXCOSH"):
                rec["cosh"] = {k: float(v) for k, v in parse_kv(line).items()}
            elif line.startswith("FXCL"):
                rec["closed_loop"][line.split()[1]] = {k: float(v) for k, v in parse_kv(line).items()}
        out[prec] = rec
    out["ok"] = all(out[p]["exit"] == 0 for p in ("double", "float"))
    cl = out["double"]["closed_loop"]
    print("fixed point vs double, paper's closed loop (10 mm step, 100 Hz, 10 s):")
    print(f"  {'case':18s}{'OS dbl %':>10s}{'OS fx %':>10s}{'ITAE dbl':>10s}{'ITAE fx':>10s}{'max|du|':>10s}")
    for name, v in cl.items():
        print(f"  {name:18s}{v['overshoot_ref']:10.4f}{v['overshoot_fx']:10.4f}{v['itae_ref']:10.5f}"
              f"{v['itae_fx']:10.5f}{v['max_du']:10.2e}")
    if "cosh" in out["double"]:
        c = out["double"]["cosh"]
        print(f"  aia_fx_cosh: max error {c['max_err_lsb']:.2f} LSB (2^-16), max relative {c['max_rel_err']:.2e}")
    return out


def cmd_check(ctx: Ctx) -> int:
    t0 = time.perf_counter()
    doc = {"golden": check_golden(ctx), "example": check_example(ctx), "fixed_host": check_fixed_host(ctx)}
    doc["ok"] = doc["golden"]["ok"] and doc["example"]["ok"] and doc["fixed_host"]["ok"]
    write_json(ctx.build / "check.json", doc)
    print(f"check {'passed' if doc['ok'] else 'FAILED'} in {time.perf_counter() - t0:.1f} s -> {ctx.build / 'check.json'}")
    return 0 if doc["ok"] else 1


# --------------------------------------------------------------------- bench

def bench_target(ctx: Ctx) -> dict[str, Any]:
    gd = ctx.build / "golden"
    out: dict[str, Any] = {}
    for cfg in ("m3-Os", "m3-O2", "m4f-O2"):
        arch = CONFIGS[cfg][0]
        rc, text = qemu(ctx, gd / cfg / "bench.elf", arch, icount=f"shift={ICOUNT_SHIFT}", timeout=120)
        if rc != 0:
            raise SystemExit(f"bench {cfg} failed ({rc}): {text[-1000:]}")
        rows = {}
        calib = None
        for line in text.splitlines():
            if line.startswith("CALIB"):
                kv = parse_kv(line)
                calib = {"measured": int(kv["ticks"]) / TICKS_PER_INSN, "expected": int(kv["expected_insns"])}
                if abs(calib["measured"] - calib["expected"]) > 0.5:
                    raise SystemExit(f"bench {cfg}: instruction counting is off: {calib}")
            if line.startswith(("BENCH ", "BENCHFX ")):
                tag, name = line.split()[:2]
                kv = parse_kv(line)
                n = int(kv["n"])
                ticks = (int(kv["sum_hi"]) << 32) | int(kv["sum_lo"])
                key = ("fx:" if tag == "BENCHFX" else "") + name
                rows[key] = {"n": n, "mean": ticks / n / TICKS_PER_INSN,
                             "min": int(kv["min"]) / TICKS_PER_INSN, "max": int(kv["max"]) / TICKS_PER_INSN}
        out[cfg] = {"machine": MACHINE[arch][0], "calibration": calib, "cases": rows}
    return out


def bench_host(ctx: Ctx) -> dict[str, Any] | None:
    if shutil.which("valgrind") is None:
        print("valgrind not found: no host figures", file=sys.stderr)
        return None
    hd = ctx.build / "host"
    out: dict[str, Any] = {}
    for prec in ("double", "float"):
        exe = hd / f"host_bench_{prec}"
        cg = hd / f"callgrind_{prec}"
        shutil.rmtree(cg, ignore_errors=True)
        cg.mkdir()
        ctx.run(["valgrind", "--tool=callgrind", "--collect-atstart=no", "--toggle-collect=aia_ctrl_step",
                 "--toggle-collect=aia_fx_step", f"--callgrind-out-file={cg}/cg.out.%p", exe], timeout=300)
        rows = {}
        for f in sorted(cg.iterdir()):
            txt = f.read_text(errors="replace")
            m = re.search(r"^desc: Trigger: Client Request: (\S+) n=(\d+)", txt, re.M)
            s = re.search(r"^(?:summary|totals): (\d+)", txt, re.M)
            if m and s:
                rows[m.group(1)] = {"n": int(m.group(2)), "mean": int(s.group(1)) / int(m.group(2))}
        out[prec] = {"cases": rows}
    return out


def cmd_bench(ctx: Ctx) -> int:
    t0 = time.perf_counter()
    target = bench_target(ctx)
    host = bench_host(ctx)
    table = []
    for case, key, label in BENCH_ROWS:
        row: dict[str, Any] = {"controller": key, "label": label, "case": case}
        for cfg, d in target.items():
            c = d["cases"].get(case)
            row[cfg] = round(c["mean"], 1) if c else None
            if c:
                row[f"{cfg}_max"] = round(c["max"], 1)
        if host:
            for prec, d in host.items():
                c = d["cases"].get(case)
                row[f"host-{prec}"] = round(c["mean"], 1) if c else None
        table.append(row)
    cols = ["m3-Os", "m3-O2", "m4f-O2"] + (["host-double", "host-float"] if host else [])
    print("\nInstructions per controller step (mean over the case's steps; target: QEMU -icount, "
          "one call incl. soft-float; host: callgrind Ir of the step function)")
    print(f"{'controller':36s}" + "".join(f"{c:>13s}" for c in cols) + f"{'m3-O2 max':>11s}")
    for row in table:
        cells = "".join(f"{row[c]:>13.1f}" if row.get(c) is not None else f"{'-':>13s}" for c in cols)
        mx = row.get("m3-O2_max")
        print(f"{row['label']:36s}{cells}{(f'{mx:11.0f}' if mx is not None else f'{chr(45):>11s}')}")
    doc = {
        "what": "instructions per aia_ctrl_step / aia_fx_step call, mean (and max) over each golden case's steps",
        "method": {
            "target": f"qemu-system-arm -icount shift={ICOUNT_SHIFT} (1 instruction = {2**ICOUNT_SHIFT} ns), "
                      f"SysTick on the 25 MHz CPU clock read before and after each call: instructions = "
                      f"ticks / {TICKS_PER_INSN:g}, minus the cost of two back-to-back reads; includes argument "
                      "passing and every soft-float/libm routine called",
            "host": "valgrind --tool=callgrind --toggle-collect=aia_ctrl_step --toggle-collect=aia_fx_step, "
                    "Ir per call (x86-64, gcc -O2)",
        },
        "table": table, "target": target, "host": host,
    }
    write_json(ctx.build / "bench.json", doc)
    print(f"bench done in {time.perf_counter() - t0:.1f} s -> {ctx.build / 'bench.json'}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("command", choices=("build", "check", "bench", "all"))
    ap.add_argument("--build-dir", default=str(ROOT / "build" / "embedded"))
    ap.add_argument("--no-build", action="store_true", help="check/bench: use the existing build")
    ap.add_argument("-v", "--verbose", action="store_true", help="print every command")
    a = ap.parse_args(argv)
    ctx = Ctx(Path(a.build_dir).resolve(), a.verbose, fresh_log=a.command == "build" or not a.no_build)
    if a.command == "build":
        return cmd_build(ctx)
    if not a.no_build:
        rc = cmd_build(ctx)
        if rc:
            return rc
    if a.command == "check":
        return cmd_check(ctx)
    if a.command == "bench":
        return cmd_bench(ctx)
    return cmd_check(ctx) or cmd_bench(ctx)


if __name__ == "__main__":
    sys.exit(main())
