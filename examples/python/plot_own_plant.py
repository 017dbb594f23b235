"""
PI vs nonlinear AIA on your own transfer function
=================================================

Your plant, given two ways: as a TOML file (what ``aiactl simulate --plant
FILE`` reads) and as a python-control system (``aiactl.simulate`` accepts
any continuous-time SISO ``control.TransferFunction`` or ``StateSpace``).
Both give the same loop, bit for bit.

The plant here is a second-order lag with a delay-like zero, in mm per %
valve duty: replace the coefficients with yours.  The valve command is
limited to ±100 % (with conditional anti-windup), as on real hardware.
"""

import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from aiactl import PI, NonlinearAIA, load_plant, simulate

# %%
# The plant from a TOML file
# --------------------------
toml = """
[plant]
type = "tf"
name = "my-rig"
num = [-0.05, 2.0]          # mm per % duty: G(s) = (2 - 0.05 s) / (0.5 s^2 + 1.5 s + 1)
den = [0.5, 1.5, 1.0]
input_unit = "% duty"
output_unit = "mm"
"""
folder = Path(tempfile.mkdtemp())
(folder / "my_rig.toml").write_text(toml)
plant = load_plant(folder / "my_rig.toml")
print(plant, "DC gain", plant.dc_gain(), "poles", plant.poles())

# %%
# PI vs nonlinear AIA, valve limited
# ----------------------------------
limits = dict(u_min=-100.0, u_max=100.0, antiwindup="conditional")
pi = PI(kp=2.0, ki=1.5, **limits)
aia = NonlinearAIA(kp=2.0, ki=1.5, k_n=0.02, e_max=50.0, **limits)
runs = [simulate(plant, c, 50.0, t_end=8.0, dt=1e-3, label=c.type) for c in (pi, aia)]

fig, (ax_y, ax_u) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
for r in runs:
    m = r.metrics()
    ax_y.plot(r.t, r.y, label=f"{r.label}: OS {m.overshoot:.1f} %, Ts {m.settling_time:.2f} s")
    ax_u.plot(r.t, r.u)
ax_y.plot(runs[0].t, runs[0].r, "k:", label="reference")
ax_y.set(ylabel="y (mm)")
ax_u.set(xlabel="t (s)", ylabel="u (% duty)")
ax_y.legend()

# %%
# The same plant from python-control
# ----------------------------------
# python-control is optional (``pip install control``); aiactl only reads
# the system's coefficients and discretises it itself (exact ZOH).
try:
    import control
except ImportError:
    print("python-control is not installed; skipping that part")
else:
    G = control.tf([-0.05, 2.0], [0.5, 1.5, 1.0])
    r_ctrl = simulate(G, aia, 50.0, t_end=8.0, dt=1e-3)
    print("python-control plant gives the same run:", np.array_equal(r_ctrl.y, runs[1].y))
plt.show()
