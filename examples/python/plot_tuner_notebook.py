"""
The interactive tuner in a notebook
===================================

``aiactl tuner`` serves a page in the browser; the same page lives in a
Jupyter notebook as ``aiactl.tuner.Tuner``.  In a notebook cell::

    import panel as pn
    pn.extension()
    from aiactl.tuner import Tuner
    t = Tuner()        # or Tuner("best.toml"): a file `aiactl simulate --config` reads
    t.panel()          # the page: sliders, live plots, metrics, margins, envelope, PSO

The object is also driven from code, which is what this script does (headless:
no server, no browser): pin the paper's PI as the baseline, raise Kp the way
its slider would, compare the two in the metrics table, read the margins of
the loop, draw the robustness envelope of 64 runs over a spread of the plant
and the step, and save the set-up for ``aiactl simulate --config``.  Every
number is the C core's, through :func:`aiactl.simulate` and the sweep engine.
"""

import os
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt

from aiactl.tuner import Tuner, engine

FAST = bool(os.environ.get("AIACTL_GALLERY_FAST"))

t = Tuner(engine.Setup(t_end=5.0 if FAST else 10.0))
t.b_pin.clicks += 1                 # "Pin baseline": the paper's PI, kp = 27, ki = 3.5
t.set_field("kp", 45.0)             # the kp slider moved (the C check refuses a bad value)
t.set_field("ki", 6.0)

print(f"{'metric':14s} {'kp = 45':>10s} {'baseline':>10s}")
for key, label, unit in engine.METRIC_ROWS:
    print(f"{label:14s} {t.view.metrics[key]:10.4g} {t.baseline.metrics[key]:10.4g}")

loop = engine.loop(t.setup)
m = loop.margins
print(f"phase margin {m.pm:.1f} deg at {m.wcp:.2f} rad/s, delay margin {m.delay_margin * 1e3:.0f} ms, "
      f"Ms = {m.ms:.2f}")

env = engine.envelope(t.setup, 16 if FAST else 64)
lo, mid, hi = env.metrics["overshoot"]
print(f"envelope of {env.n} runs: overshoot p5 {lo:.2f} %, median {mid:.2f} %, p95 {hi:.2f} %")

out = Path(tempfile.mkdtemp()) / "tuned.toml"
t.save(out)
print(f"saved {out.name}: aiactl simulate --config {out.name}")

fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
r, b = t.view.response, t.baseline.response
axes[0].plot(b.t, b.y, "--", color="tab:orange", label="baseline kp = 27")
axes[0].plot(r.t, r.y, color="tab:blue", label="kp = 45, ki = 6")
axes[0].plot(r.t, r.r, ":", color="0.3", label="r")
axes[0].set(xlabel="t (s)", ylabel="y (mm)", title="Response against the pinned baseline")
axes[0].legend(loc="lower right")
axes[1].semilogx(loop.omega, loop.mag_db)
axes[1].axhline(0, color="0.5", lw=0.8)
axes[1].set(xlabel="omega (rad/s)", ylabel="|L| (dB)", title=f"Loop gain (PM {m.pm:.0f} deg)")
axes[2].fill_between(env.t, env.p5, env.p95, alpha=0.3, label="p5-p95")
axes[2].plot(env.t, env.p50, label="median")
axes[2].set(xlabel="t (s)", ylabel="(y - start) / step", title=f"Envelope of {env.n} runs")
axes[2].legend(loc="lower right")
fig.tight_layout()
plt.show()
