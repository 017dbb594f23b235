"""
Dead time, margins and a tuning rule
====================================

A plant with a dead time, ``3/(0.05 s² + 0.6 s + 1)·e^{−0.08 s}``, simulated
exactly by the C core (whole samples plus the fraction by the modified
z-transform).  A SIMC PI from a first-order-plus-dead-time fit of its step
response and a Ziegler–Nichols PI from a relay experiment are compared by
their margins (:mod:`aiactl.analysis`, on python-control) and their step
responses; the Nyquist curves show how close each loop passes to −1.
"""

import matplotlib.pyplot as plt
import numpy as np

from aiactl import PI, TransferFunction, simulate
from aiactl.analysis import frequency_response, margins
from aiactl.rules import fit_fopdt, fit_sopdt, relay_autotune, simc, ziegler_nichols

G = TransferFunction([3.0], [0.05, 0.6, 1.0], delay=0.08)

# %%
# Two starting points
# -------------------
model = fit_sopdt(G)  # the plant itself: the SOPDT fit recovers it
print(f"SOPDT fit: K = {model.K:.4g}, T1 = {model.T1:.4g} s, T2 = {model.T2:.4g} s, L = {model.L:.4g} s")
first = fit_fopdt(G)  # the PI rule takes a first-order model: the fast pole goes into the dead time
print(f"FOPDT fit: K = {first.K:.4g}, T = {first.T:.4g} s, L = {first.L:.4g} s")
g_simc = simc(first)
relay = relay_autotune(G, d=1.0, dt=0.001, t_end=10.0)
g_zn = ziegler_nichols(relay.ku, relay.pu)
print(f"relay: Ku = {relay.ku:.4g}, Pu = {relay.pu:.4g} s")
ctrls = {"SIMC": PI(kp=g_simc.kp, ki=g_simc.ki, u_min=-10, u_max=10),
         "relay + ZN": PI(kp=g_zn.kp, ki=g_zn.ki, u_min=-10, u_max=10)}

# %%
# Margins and responses
# ---------------------
fig, (ax_y, ax_n) = plt.subplots(1, 2, figsize=(10, 4))
for name, c in ctrls.items():
    m = margins(G, c)
    print(f"{name:10s} kp {c.kp:.3g} ki {c.ki:.3g}: GM {m.gm:.3g}, PM {m.pm:.3g} deg, "
          f"delay margin {m.delay_margin:.3g} s, Ms {m.ms:.3g}")
    r = simulate(G, c, 1.0, t_end=4.0, dt=0.001)
    ax_y.plot(r.t, r.y, label=f"{name}: Ms {m.ms:.2f}")
    w, L = frequency_response(G, c, np.logspace(-1, 2.5, 800))
    ax_n.plot(L.real, L.imag, label=name)
ax_y.set(xlabel="t (s)", ylabel="y", title="unit step")
ax_y.legend()
th = np.linspace(0, 2 * np.pi, 200)
ax_n.plot(-1 + 0.5 * np.cos(th), 0.5 * np.sin(th), "k:", lw=0.8, label="Ms = 2 circle")
ax_n.plot([-1], [0], "r+")
ax_n.set(xlim=(-3, 1), ylim=(-3, 1), xlabel="Re L", ylabel="Im L", title="Nyquist")
ax_n.set_aspect("equal")
ax_n.legend(loc="lower left")
fig.tight_layout()
