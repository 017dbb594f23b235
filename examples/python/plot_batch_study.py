"""
A batch study of 10,000 runs: the spread of the settling time
=============================================================

:func:`aiactl.simulate_batch` runs many closed loops in one call into the C
core.  Here a Monte-Carlo study of the paper's plant with uncertain
parameters: its DC gain within ±30 % and its time scale within ±30 %
(G(s/σ) with σ drawn uniformly), 10,000 plants, each under the same PI and
the same nonlinear AIA, valve limited to ±100 %.  The histograms show how the
settling time spreads.

``AIACTL_GALLERY_FAST=1`` (the test suite) runs 200 plants instead.
"""

import os

import matplotlib.pyplot as plt
import numpy as np

from aiactl import PI, NonlinearAIA, TransferFunction, ipa_paper, simulate_batch

N = 200 if os.environ.get("AIACTL_GALLERY_FAST") else 10_000
rng = np.random.default_rng(1)
nominal = ipa_paper()
gain = rng.uniform(0.7, 1.3, N)
speed = rng.uniform(0.7, 1.3, N)


def scaled(g: float, s: float) -> TransferFunction:
    """G(s / s_) * g: the same shape, faster or slower, with another DC gain."""
    n_den = len(nominal.den) - 1
    den = [c * s**i for i, c in enumerate(nominal.den)]                  # den(s/s_) * s_^n
    num = [g * c * s**(i + n_den - (len(nominal.num) - 1)) for i, c in enumerate(nominal.num)]
    return TransferFunction(num, den)


plants = [scaled(g, s) for g, s in zip(gain, speed)]
limits = dict(u_min=-100.0, u_max=100.0)
ctls = {"PI": PI(kp=27.0, ki=3.5, **limits),
        "nonlinear AIA": NonlinearAIA(kp=27.0, ki=3.5, k_n=0.02, e_max=50.0, kp_max=500.0, **limits)}

fig, ax = plt.subplots(figsize=(7, 4))
for label, ctl in ctls.items():
    res = simulate_batch(plants, ctl, 100.0, t_end=10.0, dt=1e-3)
    ts = res.summary["settling_time"]
    ok = np.isfinite(ts)
    print(f"{label:14s} {len(res)} runs: settled {ok.sum()}, median Ts {np.median(ts[ok]):.3f} s, "
          f"95th percentile {np.percentile(ts[ok], 95):.3f} s")
    ax.hist(ts[ok], bins=50, alpha=0.6, label=f"{label} (median {np.median(ts[ok]):.2f} s)")
ax.set(xlabel="settling time, 2 % band (s)", ylabel="runs", title=f"{N:,} plants, ±30 % gain and speed")
ax.legend()
plt.show()
