"""Guards against unbounded adaptation and commands far outside the actuator's range.

:func:`run_warnings` reads a run's summary (final gains, max |u|) and returns
the warnings the command-line verbs print: a gain that grew by more than
``gain_factor`` times its initial value, a command beyond ``u_factor`` times
the valve range.  :func:`unbounded_reasons` says why a configuration has no
known bounds (an adaptive controller without finite gain bounds, a controller
without output limits); ``aiactl export`` refuses such a configuration unless
``--allow-unbounded`` is given, and :func:`bounds_comment` states the bounds
in the header.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

__all__ = ["GAIN_FACTOR", "U_FACTOR", "run_warnings", "response_warnings", "unbounded_reasons", "bounds_comment",
           "input_range"]

#: Default factor: warn when a gain ends above this multiple of its initial value.
GAIN_FACTOR = 100.0
#: Default factor: warn when max |u| exceeds this multiple of the plant's input range.
U_FACTOR = 2.0


def input_range(plant: Any) -> float | None:
    """Magnitude of the plant's physical input range (100 % duty for the pneumatic plant), or None."""
    return 100.0 if getattr(plant, "input_unit", "") == "% duty" else None


def _adaptive(ctrl: Any) -> bool:
    return getattr(ctrl, "TYPE", "") in ("aia", "nonlinear_aia")


def run_warnings(controller: Any, summary: Mapping[str, Any], *, plant: Any = None,
                 gain_factor: float = GAIN_FACTOR, u_factor: float = U_FACTOR, dt: float | None = None) -> list[str]:
    """Warnings for one run: gain growth beyond `gain_factor`, max |u| beyond `u_factor` x the input range.

    A run that diverged (the C summary's ``diverged_at`` >= 0) gets one warning saying when, "diverged
    at t = ... s" (with `dt`, else the sample); its NaN figures (by design, from that sample on) are
    not reported as values.
    """
    out = []
    k = summary.get("diverged_at")
    if isinstance(k, (int, float, np.integer, np.floating)) and not isinstance(k, bool) and math.isfinite(k) and k >= 0:
        when = f"t = {int(k) * dt:.6g} s" if dt else f"sample {int(k)}"
        return [f"the run diverged at {when} (|r - y| beyond the divergence limit, or a non-finite output): its "
                "figures stop there; lower the gains, bound the adaptation (kp_max/ki_max) or set u_min/u_max"]
    if _adaptive(controller):
        gains = [("Kp", "final_kp", controller.kp), ("Ki", "final_ki", controller.ki)]
        if controller.is_pid:
            gains.append(("Kd", "final_kd", controller.kd))
        for label, key, k0 in gains:
            kf = summary.get(key)
            if kf is None or not isinstance(kf, (int, float)):
                continue
            ref = max(abs(k0), 1e-12)
            if not math.isfinite(kf) or abs(kf) > gain_factor * ref:
                out.append(f"adaptive gain {label} grew from {k0:.6g} to {kf:.6g} (more than {gain_factor:g}x); "
                           f"bound it (kp_max/ki_max), add leakage or an adaptation dead-zone")
    rng = input_range(plant)
    umax = summary.get("max_abs_u")
    if rng is not None and isinstance(umax, (int, float)) and (not math.isfinite(umax) or umax > u_factor * rng):
        out.append(f"the command reached |u| = {umax:.6g}, more than {u_factor:g}x the actuator's range "
                   f"(+-{rng:g}); set u_min/u_max (the valves clip at +-{rng:g})")
    return out


def response_warnings(responses: Any, *, gain_factor: float = GAIN_FACTOR, u_factor: float = U_FACTOR) -> list[str]:
    """:func:`run_warnings` of every :class:`~aiactl.simulate.Response`, each prefixed by its label."""
    out = []
    for r in responses:
        for w in run_warnings(r.controller, r.summary, plant=r.plant, gain_factor=gain_factor, u_factor=u_factor,
                              dt=getattr(r, "dt", None)):
            out.append(f"{r.label}: {w}")
    return out


def unbounded_reasons(controller: Any) -> list[str]:
    """Why `controller` has no known bounds (empty if it has them)."""
    out = []
    if not (math.isfinite(controller.u_min) and math.isfinite(controller.u_max)):
        out.append(f"no output limits (u_min = {controller.u_min:g}, u_max = {controller.u_max:g})")
    if _adaptive(controller):
        names = ["kp", "ki"] + (["kd"] if controller.is_pid else [])
        for n in names:
            lo, hi = getattr(controller, f"{n}_min"), getattr(controller, f"{n}_max")
            if not (math.isfinite(lo) and math.isfinite(hi)):
                out.append(f"adaptive gain {n} is not bounded ({n}_min = {lo:g}, {n}_max = {hi:g})")
    return out


def bounds_comment(controller: Any) -> str:
    """One line stating the output limits and (adaptive) gain bounds, for a header comment."""
    parts = [f"u in [{controller.u_min:g}, {controller.u_max:g}]"]
    if _adaptive(controller):
        names = ["kp", "ki"] + (["kd"] if controller.is_pid else [])
        parts += [f"{n} in [{getattr(controller, n + '_min'):g}, {getattr(controller, n + '_max'):g}]" for n in names]
        if controller.leakage > 0:
            parts.append(f"leakage {controller.leakage:g} /s")
        if controller.adapt_deadzone > 0:
            parts.append(f"adaptation dead-zone {controller.adapt_deadzone:g}")
    unb = unbounded_reasons(controller)
    tail = "; UNBOUNDED (exported with --allow-unbounded): " + "; ".join(unb) if unb else ""
    return "Bounds: " + ", ".join(parts) + tail
