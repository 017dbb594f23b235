"""
Identify a model from a CSV of your rig, tune on it, check on the physics plant
===============================================================================

The paper's pipeline, end to end, on data you could have logged yourself:

1. a CSV from the rig: a 62 % valve step, 2000 samples at 0.01 s, columns
   ``t,u,y`` (here made by aiactl's physics plant, with the 0.01 mm encoder
   and a little noise, standing in for your rig);
2. :func:`aiactl.ident.load_csv` and :func:`aiactl.ident.fit_tf`
   (3 poles, 2 zeros, 1200 samples for estimation and 800 for validation);
3. check the model: its fit on the validation samples, on the whole record,
   and a residual analysis;
4. tune a PI on the identified model (PSO, valve limited, overshoot ≤ 2 %);
5. check the tuned PI where it matters: on the physics plant itself.

The command line does steps 2–4 with ``aiactl identify rig.csv --out ident/``
(which writes ``ident/model.toml``) and ``aiactl tune --plant ident/model.toml``.
"""

import os
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from aiactl import PI, Sensor, TransferFunction, simulate
from aiactl import ident
from aiactl.ident.opendata import plant_data
from aiactl.pneumatic import pneumatic_plant
from aiactl.tune import Objective, PSOOptions, tune

FAST = bool(os.environ.get("AIACTL_GALLERY_FAST"))
rig = pneumatic_plant()  # the physics model: PWM valves, friction, end stops

# %%
# 1. The CSV of your rig
# ----------------------
log = plant_data(rig, "step", 2000, 0.01, 62.0, noise_std=0.005, seed=1, quantum=0.01)
csv = Path(tempfile.mkdtemp()) / "rig.csv"
np.savetxt(csv, np.column_stack([log.t, log.u, log.y]), delimiter=",", header="t,u,y", comments="")

# %%
# 2. Load it and fit a transfer function
# --------------------------------------
data = ident.load_csv(csv)
model = ident.fit_tf(data, n_poles=3, n_zeros=2)
print(f"fit {model.fit_est:.2f} % (estimation), {model.fit_val:.2f} % (validation); "
      f"poles {np.round(model.poles, 4)}; 'DC gain' {model.dc_gain:.4g} mm/%")
for w in model.warnings:
    print("warning:", w)

# %%
# 3. Check it
# -----------
# Look at the figure below before trusting the numbers: the 62 % step drives
# the piston into its 200 mm end stop after about 5.6 s, so the 800
# validation samples are the piston at rest.  Their variance is the encoder
# noise alone, and the validation fit (a percentage of that variance) is
# meaningless — hugely negative here.  The paper's step test has the same
# flaw; the whole-record fit and, above all, the closed-loop check on the
# plant (step 5) are what tell you whether the model is good enough.
yhat, fit = ident.compare(model, data)
res = ident.residual_analysis(model, data)
print(f"whole record fit {fit:.2f} %; residual whiteness test passed: {res.passed}")

# %%
# 4. Tune a PI on the identified model
# ------------------------------------
plant = TransferFunction(model.num, model.den, name="identified", input_unit="% duty")
start = PI(kp=27.0, ki=3.5, u_min=-100.0, u_max=100.0)
tuned = tune(plant, start, ["kp=0:200", "ki=0:50"], Objective("itae", max_overshoot=2.0),
             reference=20.0, t_end=10.0, dt=0.01,
             options=PSOOptions(n_particles=6 if FAST else 20, n_iterations=4 if FAST else 30, seed=1))
print(f"tuned on the model: kp = {tuned.best.kp:.3f}, ki = {tuned.best.ki:.3f}")

# %%
# 5. Check on the physics plant (10 ms control, 0.01 mm encoder)
# --------------------------------------------------------------
# This is where the pipeline earns its keep.  At full size (the figure
# below) the swarm pushes Kp high, which is right for the linear model, and
# the same PI limit-cycles on the physics plant: the model knows nothing of
# the PWM valves or of stick-slip friction.  The untuned PI settles there,
# with a small offset held by friction.  Tune with a limit on the command
# activity (``Objective(max_abs_u=...)``), narrower bounds, or on the
# physics plant itself (``tune(rig, ...)``, ``--scenario``).
fig, (ax_id, ax_cl) = plt.subplots(1, 2, figsize=(11, 4))
ax_id.plot(data.t, data.y, lw=0.8, label="rig (CSV)")
ax_id.plot(data.t, yhat, "--", label=f"model, fit {fit:.1f} %")
ax_id.axvline(data.t[model.n_est], color="k", ls=":", lw=0.8)
ax_id.set(xlabel="t (s)", ylabel="y (mm)", title="identification (| = end of estimation data)")
ax_id.legend(fontsize=8)
for label, p, ctl in (("model, tuned PI", plant, tuned.best), ("physics plant, tuned PI", rig, tuned.best),
                      ("physics plant, start PI", rig, start)):
    r = simulate(p, ctl, 20.0, t_end=10.0, dt=0.01, sensor=Sensor(quantum=0.01))
    m = r.metrics()
    print(f"{label:26s} overshoot {m.overshoot:6.2f} %, settling time {m.settling_time:.2f} s, "
          f"|e| at the end {m.final_error:.3f} mm")
    ax_cl.plot(r.t, r.y, label=f"{label}: OS {m.overshoot:.2f} %, Ts {m.settling_time:.2f} s")
ax_cl.set(xlabel="t (s)", ylabel="y (mm)", title="20 mm step")
ax_cl.legend(fontsize=8)
fig.tight_layout()
plt.show()
