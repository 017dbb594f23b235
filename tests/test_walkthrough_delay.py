"""The dead-time walkthrough: identify (the delay found, the RHP-zero model not kept silently) ->
analyze (margins) -> tune --start simc on a +-30 % spread of the identified plant (held-out percentiles)."""

from __future__ import annotations

import io
import json
from contextlib import redirect_stdout
from pathlib import Path

import numpy as np

from aiactl.cli import main
from aiactl.plant_io import load_plant


def _run(argv: list[str]) -> tuple[int, str]:
    buf = io.StringIO()
    with redirect_stdout(buf):
        code = main(argv)
    return code, buf.getvalue()


def test_walkthrough(tmp_path: Path) -> None:
    plant = tmp_path / "rig.toml"
    plant.write_text('[plant]\ntype = "tf"\nnum = [3.0]\nden = [0.05, 0.6, 1.0]\ndelay = 0.08\n')
    out = tmp_path / "id"
    # the documented defaults (3 poles, 2 zeros, --delay auto) on a noisy step log
    code, text = _run(["identify", "--plant", str(plant), "--noise-std", "0.02", "--seed", "1", "--samples", "1000",
                       "--orders", "", "--out", str(out), "--json"])
    assert code == 0
    got = json.loads(text)
    assert any("right-half-plane zeros" in w and "dead time explains" in w for w in got["warnings"])
    assert abs(got["delay"] - 0.08) < 0.01 and got["n_zeros"] == 0
    poles = sorted(complex(p).real for p in got["poles"])
    assert abs(poles[0] + 10) < 1.5 and abs(poles[1] + 2) < 0.1
    model = load_plant(out / "model.toml")
    assert abs(model.delay - got["delay"]) < 1e-12  # the saved plant carries the delay

    cfg = tmp_path / "loop.toml"
    cfg.write_text((out / "model.toml").read_text().split("[plant.identification]")[0]
                   + '\n[simulation]\ndt = 0.005\nt_end = 5.0\n\n[controller]\ntype = "pi"\nkp = 0.5\nki = 1.0\n'
                   'u_min = -10.0\nu_max = 10.0\n\n[tune]\nseed = 1\n\n[tune.params]\nkp = [0.01, 3.0]\n'
                   'ki = [0.01, 10.0]\n\n[tune.robust]\nmetric = "itae"\n\n[tune.scenarios]\nn = 6\nseed = 3\n'
                   'step_min = 0.5\nstep_max = 2.0\ngain = 0.3\ntime_constants = 0.3\ndelay = 0.3\nquantum = 0.0\n'
                   'noise_std = 0.0\n\n[tune.heldout]\nn = 8\n')
    code, text = _run(["analyze", str(cfg)])
    assert code == 0 and "phase margin" in text and "delay margin" in text
    code, text = _run(["tune", "--config", str(cfg), "--start", "simc", "--particles", "6", "--iterations", "3"])
    assert code == 0, text
    assert "start: simc rule" in text and "held-out: 8 scenarios" in text and "margins of the tuned gains" in text
    p50 = [line.split() for line in text.splitlines() if line.strip().startswith("itae")][0]
    assert np.isfinite(float(p50[1])) and np.isfinite(float(p50[2]))
