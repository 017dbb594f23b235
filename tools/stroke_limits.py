"""Physical bounds of whole-stroke positioning on the physics plant (docs/real-actuator.md, section 10).

Two figures that no controller of this valve timing can beat, computed on the C plant itself
(aia_pneu_advance, Dormand-Prince at rk_tol 1e-6) with hand-made open-loop commands:

    python tools/stroke_limits.py            # both tables (about 1 min)
    python tools/stroke_limits.py --jump     # the smallest move from rest
    python tools/stroke_limits.py --load     # the excursion after a load step

1. The smallest move from rest.  From rest at x, the inlet is pulsed at the smallest duty that opens it
   (25 %) until the encoder sees motion (0.02 mm); then the exhaust is opened fully for b ms (b = 0 .. 60,
   the braking a controller watching the encoder could do, from the next PWM period on), then both
   valves stay closed.  The smallest forward displacement over b is the finest correction from rest.
2. The excursion after a load step.  The piston rests at x; at t = 0.2 s a load step of F N acts; from the
   very next control sample the command opposes the motion at 100 % (u = -100 sign(v), the fastest
   possible reaction), and the largest excursion and whether it reaches the end stop are reported.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

import numpy as np

from aiactl import _core
from aiactl.pneumatic import C_FIELDS, pneumatic_plant
from aiactl.tune import physics

CORE = _core.load("double")
DT = 1e-3


def _plant(x_mm: float, **changes: float):
    ffi, lib = CORE.ffi, CORE.lib
    p = dataclasses.replace(pneumatic_plant().params, rk_tol=physics.STROKE_RK_TOL, **changes)
    prm = ffi.new("aia_pneu_params *")
    for n in C_FIELDS:
        setattr(prm, n, float(getattr(p, n)))
    prm.x_init, prm.p2_init = x_mm / 1e3, 0.0
    s = ffi.new("aia_pneu *")
    if lib.aia_pneu_init(s, prm) != 0:
        raise SystemExit(f"plant at {x_mm} mm refused")
    return s


def jump(x_mm: float, friction: float, brake_ms: int, pulse: float = 25.0, t_end: float = 1.5) -> float:
    """Forward displacement (mm) from rest at x_mm: pulses until motion, then `brake_ms` of full exhaust."""
    base = pneumatic_plant().params
    s = _plant(x_mm, f_static=base.f_static * friction, f_coulomb=base.f_coulomb * friction,
               c_viscous=base.c_viscous * friction)
    lib = CORE.lib
    moved = None
    for k in range(int(round(t_end / DT))):
        y = s.x * 1e3
        if moved is None and abs(y - x_mm) > 0.02:
            moved = k
        u = pulse if moved is None else (-100.0 if k - moved < brake_ms else 0.0)
        lib.aia_pneu_advance(s, u, DT)
    return float(s.x * 1e3 - x_mm)


def jump_table() -> list[str]:
    lines = ["| x mm | friction | jump without braking mm | smallest forward move with braking mm (brake ms) |",
             "|---:|---:|---:|---:|"]
    for x in (10.0, 50.0, 100.0, 150.0, 190.0):
        for fr in (0.7, 1.0, 1.3):
            free = jump(x, fr, 0)
            moves = [(jump(x, fr, b), b) for b in range(2, 62, 4)]
            fwd = [(d, b) for d, b in moves if d > 0.005]
            best = min(fwd) if fwd else (float("nan"), 0)
            lines.append(f"| {x:g} | {fr:g} | {free:.3f} | {best[0]:.3f} ({best[1]}) |")
    return lines


def load_excursion(x_mm: float, f_step: float) -> tuple[float, bool]:
    """Largest excursion (mm) after a load step f_step (N, > 0 pushes in) at 0.2 s with the fastest reaction."""
    s = _plant(x_mm, f_step=f_step, t_step=0.2)
    lib = CORE.lib
    stroke = pneumatic_plant().params.stroke * 1e3
    xs = []
    for k in range(700):
        v = s.v * 1e3
        u = 0.0 if k < 200 else (-100.0 * np.sign(v) if abs(v) > 0.5 else 0.0)
        lib.aia_pneu_advance(s, u, DT)
        xs.append(s.x * 1e3)
    a = np.array(xs[200:])
    exc = float(np.max(np.abs(a - x_mm)))
    return exc, bool(a.max() >= stroke - 1e-6 or a.min() <= 1e-6)


def load_table() -> list[str]:
    lines = ["| target | load step N | largest excursion mm (the best reaction) | end stop |", "|---|---:|---:|---|"]
    for d in (2.0, 5.0, 10.0, 15.0, 20.0):
        for f in (-5.0, -10.0, -15.0, -20.0):
            e, hit = load_excursion(200.0 - d, f)
            lines.append(f"| {d:g} mm from the far cap | {f:+g} (out) | {e:.2f} | {'**reached**' if hit else 'no'} |")
    for d in (2.0, 5.0, 10.0):
        for f in (10.0, 20.0):
            e, hit = load_excursion(d, f)
            lines.append(f"| {d:g} mm from the cap end | {f:+g} (in) | {e:.2f} | {'**reached**' if hit else 'no'} |")
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--jump", action="store_true", help="only the smallest move from rest")
    ap.add_argument("--load", action="store_true", help="only the load-step excursion")
    a = ap.parse_args(argv)
    both = not (a.jump or a.load)
    if a.jump or both:
        print("\n".join(jump_table()))
    if a.load or both:
        if both:
            print()
        print("\n".join(load_table()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
