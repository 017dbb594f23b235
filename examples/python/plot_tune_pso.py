"""
Tune a controller with PSO on your plant, with a constraint
===========================================================

:func:`aiactl.tune.tune` runs a particle swarm over any numeric fields of a
controller; every iteration simulates the whole swarm in one batch in the C
core.  Here a PI on your own plant (valve limited to ±100 %), minimising ITAE
subject to an overshoot of at most 2 % (a penalty above it).

The command line does the same::

    aiactl tune --plant my_rig.toml --type pi --u-min -100 --u-max 100 \\
        --param kp=0:20 --param ki=0:20 --objective itae --max-overshoot 2 --out tuned/
    aiactl simulate --config tuned/best.toml
"""

import os

import matplotlib.pyplot as plt

from aiactl import PI, TransferFunction, simulate
from aiactl.tune import Objective, PSOOptions, tune

FAST = bool(os.environ.get("AIACTL_GALLERY_FAST"))  # the test suite runs a small swarm

plant = TransferFunction([-0.05, 2.0], [0.5, 1.5, 1.0], name="my-rig", input_unit="% duty")
start = PI(kp=2.0, ki=1.5, u_min=-100.0, u_max=100.0)
objective = Objective("itae", max_overshoot=2.0)
options = PSOOptions(n_particles=8 if FAST else 20, n_iterations=5 if FAST else 40, seed=1)

res = tune(plant, start, ["kp=0:20", "ki=0:20"], objective, reference=50.0,
           t_end=8.0, dt=1e-3, options=options)
print(f"best {res.best.kp:.3f}, {res.best.ki:.3f}; cost {res.best_cost:.4g} "
      f"(start {res.start_cost:.4g}); {res.n_runs} runs in {res.wall_time:.2f} s")

# %%
# The tuned controller against the start, and the swarm's convergence
fig, (ax_y, ax_c) = plt.subplots(1, 2, figsize=(10, 4))
for label, ctl in (("start", start), ("tuned", res.best)):
    r = simulate(plant, ctl, 50.0, t_end=8.0, dt=1e-3)
    m = r.metrics()
    ax_y.plot(r.t, r.y, label=f"{label}: OS {m.overshoot:.2f} %, Ts {m.settling_time:.2f} s")
ax_y.axhline(50 * 1.02, color="k", ls=":", lw=0.8, label="2 % overshoot")
ax_y.set(xlabel="t (s)", ylabel="y (mm)")
ax_y.legend(fontsize=8)
ax_c.semilogy(res.pso.history.best_cost, marker=".")
ax_c.set(xlabel="iteration", ylabel="best cost", title="convergence")
fig.tight_layout()

# %%
# ``res.to_toml()`` is a single-run configuration (controller, plant,
# reference, simulation and the tuning's provenance) that
# ``aiactl simulate --config`` and ``aiactl export --config`` read.
print(res.to_toml().splitlines()[0])
plt.show()
