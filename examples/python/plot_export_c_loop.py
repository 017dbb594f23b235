"""
Export the tuned controller to a firmware header and run it in a C loop
=======================================================================

``aiactl export`` (here :func:`aiactl.embedded.export.export_header`) writes a C
header with a ``static const aia_ctrl_config`` initialiser: every field of
the C struct as an exact hexadecimal literal, validated by the C core in the
double and the float build.  Firmware compiles ``core/src/aia_controller.c``
and ``core/src/aia_types.c`` and includes the header (see :doc:`/embedded`).

This example exports a nonlinear AIA PI (valve limited, gain bounded), writes
a small C program that runs it against a first-order plant
``y[k+1] = a y[k] + b u[k]`` (the exact zero-order-hold discretisation of
K / (tau s + 1)), compiles it with the host's C compiler and checks that the
C loop gives what :func:`aiactl.simulate` gives for the same plant.  Without a
C compiler, or outside a source checkout (the C sources are needed), the
compile step is skipped with a message.
"""

import math
import shutil
import subprocess
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from aiactl import NonlinearAIA, TransferFunction, simulate
from aiactl.embedded.export import export_header

DT, K, TAU, R, N = 0.01, 3.0, 0.5, 20.0, 300
# every bound set (output, and both bounds of each adaptive gain): export refuses less
ctl = NonlinearAIA(kp=2.0, ki=1.0, k_n=0.05, e_max=10.0, u_min=-100.0, u_max=100.0,
                   kp_min=0.0, kp_max=20.0, ki_min=0.0, ki_max=20.0)
work = Path(tempfile.mkdtemp())
header = export_header(ctl, DT, work / "aiactl_params.h")
print("\n".join(header.read_text().splitlines()[:12]))

# %%
# The C loop
# ----------
a = math.exp(-DT / TAU)
main_c = f"""
#include <stdio.h>
#include "aiactl_params.h"

int main(void)
{{
    aia_ctrl c;
    aia_real y = 0, u = 0;
    const double a = {a!r}, b = {K * (1 - a)!r};
    int k;
    if (aia_params_init(&c) != AIA_OK) return 1;
    for (k = 0; k < {N}; ++k) {{
        if (aia_ctrl_step(&c, (aia_real){R}, y, &u) != AIA_OK) return 1;
        printf("%.17g %.17g\\n", (double)y, (double)u);
        y = (aia_real)(a * y + b * u);
    }}
    return 0;
}}
"""
(work / "main.c").write_text(main_c)

# the C sources of a checkout: examples/python/ -> the repository root
try:
    root = Path(__file__).resolve().parents[2]
except NameError:  # run interactively
    root = Path.cwd()
sources = [root / "core" / "src" / f for f in ("aia_controller.c", "aia_types.c")]
cc = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
c_out = None
if cc is None:
    print("no C compiler found (cc, gcc, clang): skipping the C loop")
elif not all(s.is_file() for s in sources):
    print(f"C sources not found under {root / 'core'}: run this from a source checkout")
else:
    exe = work / "loop"
    subprocess.run([cc, "-std=c99", "-O2", "-Wall", "-Wextra", "-pedantic", "-Werror",
                    f"-I{root / 'core' / 'include'}", f"-I{work}", str(work / "main.c"),
                    *map(str, sources), "-lm", "-o", str(exe)], check=True)
    run = subprocess.run([str(exe)], check=True, capture_output=True, text=True)
    c_out = np.loadtxt(run.stdout.splitlines())

# %%
# The same loop in Python, and the comparison
# -------------------------------------------
py = simulate(TransferFunction([K], [TAU, 1.0]), ctl, R, t_end=(N - 1) * DT, dt=DT)
fig, (ax_y, ax_u) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
ax_y.plot(py.t, py.y, label="aiactl.simulate")
ax_u.plot(py.t, py.u)
if c_out is not None:
    err = np.max(np.abs(c_out[:, 0] - py.y))
    print(f"C loop vs aiactl.simulate: max |y difference| = {err:.3g} mm")
    assert err < 1e-9 * R, err
    ax_y.plot(py.t, c_out[:, 0], "--", label="C loop with the exported header")
    ax_u.plot(py.t, c_out[:, 1], "--")
ax_y.set(ylabel="y")
ax_u.set(xlabel="t (s)", ylabel="u (%)")
ax_y.legend()
plt.show()
