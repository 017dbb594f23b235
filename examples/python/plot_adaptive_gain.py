"""
What the adaptive gain does, and how the safeguards change it
=============================================================

The AIA laws (Eq. 19) move the gains along the error:
dKp/dt = η(e)·e·y_p and dKi/dt = η(e)·e·y_i, with y_p = Kp·e and
y_i = Ki·∫e in the paper's ``reading="branch"``; the nonlinear AIA uses
η(e) = cosh(k_n·ē) with ē = e clipped at ±e_max, so η(0) = 1 and η grows
with the error.

Every safeguard is an option, off by default (the paper's idealised loop).
Below, the same nonlinear AIA on the paper's plant three ways:

* **idealised** — no limits: Kp climbs to tens of thousands within
  milliseconds and the valve command peaks near 10⁶ units;
* **valve limited** — u in [-100, 100] with conditional anti-windup: the
  loop becomes a relay while saturated, the error stays large for longer,
  and Kp, whose growth rate is η·e², grows exponentially for as long as it
  does — to about 10³⁰⁷ here, the edge of double precision;
* **limited + gain bound + leakage** — also ``kp_max = 200`` (projection)
  and σ-leakage ``leakage = 0.5`` 1/s, which pulls the gains back towards
  their initial values once the error is small.

The outputs of the two limited variants coincide: while the valve is
saturated the gains do not matter.  What differs is the state the controller
is left in — a Kp of 10³⁰⁷ versus one that stays near its bound and decays
— which decides how the loop reacts to the next disturbance or set-point.
The bottom-right panel is η(e) itself, for the two clipping rules
(``clip="emax"`` is continuous; ``"sqrt_emax"``, the paper's rule as
printed, makes η jump at ``|e| = e_max``).
"""

import matplotlib.pyplot as plt
import numpy as np

from aiactl import NonlinearAIA, ipa_paper, simulate

base = NonlinearAIA(kp=27.0, ki=3.5, k_n=0.02, e_max=50.0)
variants = {
    "idealised": base,
    "valve limited": base.replace(u_min=-100.0, u_max=100.0),
    "limited + kp_max + leakage": base.replace(u_min=-100.0, u_max=100.0, kp_max=200.0, leakage=0.5),
}

fig, axes = plt.subplots(2, 2, figsize=(10, 6))
(ax_y, ax_kp), (ax_eta, ax_curve) = axes
for label, ctl in variants.items():
    r = simulate(ipa_paper(), ctl, 100.0, t_end=5.0, dt=1e-4, label=label)
    print(f"{label:28s} final Kp {r.kp[-1]:10.4g}  max |u| {np.max(np.abs(r.u)):10.4g}  "
          f"samples at a gain bound {r.flag_count('gain_bound')}")
    ax_y.plot(r.t, r.y, label=label)
    ax_kp.plot(r.t, np.log10(r.kp))
    ax_eta.plot(r.t, r.eta)
ax_y.set(xlabel="t (s)", ylabel="y (mm)", title="output")
ax_kp.set(ylim=(0, 8), xlabel="t (s)", ylabel="log10 Kp",
          title="Kp(t) (valve limited: off the scale, 10^307)")
ax_eta.set(xlabel="t (s)", ylabel="η", title="η(t) = cosh(k_n ē), ē clipped at ±e_max")
ax_y.legend(fontsize=8)

# η as a function of the error: the C core's cosh, with the two clipping
# rules (clip="emax" is continuous; "sqrt_emax" is the paper's rule as
# printed, which makes η jump at |e| = e_max).
e = np.linspace(-150, 150, 601)
for clip in ("emax", "sqrt_emax"):
    ax_curve.plot(e, base.replace(clip=clip).eta_of(e), label=f'clip="{clip}"')
ax_curve.set(xlabel="e (mm)", ylabel="η(e)", title="k_n = 0.02, e_max = 50")
ax_curve.legend(fontsize=8)
fig.tight_layout()
plt.show()
