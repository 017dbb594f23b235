"""
The paper's Fig. 6 in ten lines
===============================

Step responses of PI, AIA (η = 0.1 and η = 1) and nonlinear AIA on the
paper's identified IPA model G(s) (Eq. 1), in the paper's idealised setting:
unlimited valve command, unbounded gains, 0.1 ms control step.  The zoom on
the first 0.1 s shows why the adaptive loops "win": their gains grow
without bound (see :doc:`plot_adaptive_gain`).
"""

import matplotlib.pyplot as plt

from aiactl import AIA, PI, NonlinearAIA, ipa_paper, simulate

controllers = {"PI (27, 3.5)": PI(kp=27, ki=3.5), "AIA η = 0.1": AIA(eta=0.1, kp=27, ki=3.5),
               "AIA η = 1": AIA(eta=1.0, kp=27, ki=3.5),
               "nonlinear AIA": NonlinearAIA(k_n=0.02, e_max=50, kp=27, ki=3.5)}
fig, (ax, zoom) = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
for label, ctl in controllers.items():
    r = simulate(ipa_paper(), ctl, 100.0, t_end=15.0, dt=1e-4, label=label)
    ax.plot(r.t, r.y, label=label)
    zoom.plot(r.t, r.y)
    print(f"{label:14s} overshoot {r.metrics().overshoot:6.2f} %  Ts {r.metrics().settling_time:.4f} s")
zoom.set_xlim(0, 0.1)
ax.set(xlabel="t (s)", ylabel="position (mm)", title="Fig. 6: 100 mm step")
zoom.set(xlabel="t (s)", title="first 0.1 s")
ax.legend()
plt.show()
