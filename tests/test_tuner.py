"""The tuner without a browser: its numbers are the library's, its refusals the C core's.

The page itself (widgets, keyboard, the saved file re-run) is checked in a real browser by
tests/test_tuner_browser.py.
"""

from __future__ import annotations

import builtins
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from aiactl import AIA, PI, Sensor, ipa_paper, simulate
from aiactl.errors import ConfigError
from aiactl.runfile import load_run_config
from aiactl.tuner import engine as E

pn = pytest.importorskip("panel")
from aiactl.tuner import Tuner  # noqa: E402

AIACTL = str(Path(sys.executable).with_name("aiactl"))


def _same(a: float, b: float, rel: float = 1e-12) -> bool:
    return (math.isnan(a) and math.isnan(b)) or a == pytest.approx(b, rel=rel, abs=1e-12)


def test_metrics_are_those_of_simulate() -> None:
    t = Tuner()
    t.set_field("kp", 40.0)
    t.set_field("ki", 5.0)
    ref = simulate(ipa_paper(), PI(kp=40.0, ki=5.0), 100.0, 10.0, 1e-3).metrics()
    for k, _, _ in E.METRIC_ROWS:
        assert _same(t.view.metrics[k], float(getattr(ref, k))), k
    # the table on the page shows them (6 significant digits)
    assert f"<td class='cur'>{ref.overshoot:.6g}</td>" in t.metrics_pane.object


def test_bad_value_is_refused_with_the_c_rule_and_the_state_kept() -> None:
    t = Tuner()
    before = t.setup
    with pytest.raises(ConfigError) as err:
        PI().replace(slew_rate=0.0)
    with pytest.raises(ConfigError):
        t.set_field("slew_rate", 0.0)
    assert t.setup is before
    # the page's alert has the C core's message, and the widget went back to the accepted value
    w = t.w_ctrl["slew_rate"]
    w.value = "0"
    assert t.alert.visible and t.message == str(err.value)
    assert w.value == "inf" and t.setup.controller.slew_rate == math.inf


def test_field_rule_reads_the_c_check() -> None:
    c = AIA()
    assert E.field_rule(c, "eta") == (0.0, math.inf)          # eta >= 0
    assert E.field_rule(c, "kp")[0] == -math.inf               # any finite gain
    lo, _ = E.field_rule(c, "e_max")                           # e_max > 0
    assert 0 < lo < 1e-300


def test_plant_file_message_is_the_clis(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text('[plant]\nkind = "tf"\nnum = [1.0]\nden = [0.0, 1.0]\n')
    cli = subprocess.run([AIACTL, "simulate", "--plant", str(bad), "--t-end", "1"], capture_output=True, text=True)
    assert cli.returncode == 2
    t = Tuner()
    t.w_plant.value = "file"
    t.w_plant_file.value = str(bad)
    t.b_plant_file.clicks += 1
    assert t.alert.visible
    assert cli.stderr.strip() == f"aiactl simulate: error: {t.message}"


def test_envelope_collapses_without_spread_and_orders_its_percentiles() -> None:
    s = E.Setup(t_end=5.0)
    flat = E.envelope(s, 8, plant_spread=0.0, step_spread=0.0)
    nominal = simulate(s.plant, s.controller, s.reference, s.t_end, s.dt)
    assert flat.n == 8
    np.testing.assert_allclose(flat.p50, nominal.y / 100.0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(flat.p5, flat.p95, rtol=0, atol=1e-12)
    env = E.envelope(s, 64)
    assert env.n == 64 and env.n_diverged == 0
    assert np.all(env.p5 <= env.p50 + 1e-12) and np.all(env.p50 <= env.p95 + 1e-12)
    assert float(np.max(env.p95 - env.p5)) > 0.01                # a spread shows as a band
    lo, mid, hi = env.metrics["itae"]
    assert lo <= mid <= hi
    # the same spread through the sweep engine's own table: the same runs, the same ITAE median
    from aiactl.sweep import engine as sweng
    from aiactl.sweep import parse_spec
    table = sweng.run_chunk(parse_spec(env.spec_doc), 0)
    assert float(np.median(table.column("itae").to_numpy())) == pytest.approx(mid, rel=1e-9)


def test_margins_of_the_sampled_loop_tend_to_the_continuous_ones() -> None:
    from aiactl import analysis
    cont = analysis.margins(ipa_paper(), PI(kp=27, ki=3.5))
    fine = E.loop(E.Setup(dt=1e-3)).margins
    assert fine.pm == pytest.approx(cont.pm, abs=0.5)
    coarse = E.loop(E.Setup(dt=2e-2)).margins
    assert coarse.pm < fine.pm                                    # sampling costs phase
    assert coarse.delay_margin == pytest.approx(math.radians(coarse.pm) / coarse.wcp)


def test_margins_agree_with_python_controls_own_method() -> None:
    # the crossings read off the batched frequency response, against control.stability_margins
    import control
    from aiactl import PID, analysis
    for c, dt in ((PI(kp=400.0, ki=50.0), 1e-2), (PID(kp=30.0, ki=3.0, kd=1.0, d_filter_tau=0.002), 1e-3)):
        m = analysis.margins(ipa_paper(), c, dt=dt)
        L = control.ss(analysis.frozen_loop(ipa_paper(), c, dt=dt))
        w = np.logspace(-3, math.log10(math.pi / dt) - 1e-9, 4000)
        gm, pm, _, wcg, wcp, _ = control.stability_margins(control.frd(L(np.exp(1j * w * dt)), w))
        assert m.pm == pytest.approx(pm, rel=1e-3) and m.wcp == pytest.approx(wcp, rel=1e-3)
        assert (math.isinf(m.gm) and math.isinf(gm)) or m.gm == pytest.approx(gm, rel=1e-3)


def test_adaptive_gains_frozen_at_a_time() -> None:
    s = E.Setup(controller=AIA(eta=0.001), t_end=3.0)
    view = E.run(s)
    lv = E.loop(s, view.response, 2.0)
    k = int(np.searchsorted(view.response.t, 2.0 - 1e-9))
    assert lv.gains[:2] == (float(view.response.kp[k]), float(view.response.ki[k]))
    assert lv.gains[0] != 27.0


def test_saved_setup_reruns_to_the_same_metrics(tmp_path: Path) -> None:
    t = Tuner()
    t.w_plant.value = "pneumatic"
    t.set_field("kp", 35.0)
    t.w_quantum.value = 0.01
    path = t.save(tmp_path / "s.toml")
    cfg = load_run_config(path)
    assert cfg["controller"] == t.setup.controller and cfg["sensor"] == Sensor(quantum=0.01)
    again = Tuner(path)
    for k, _, _ in E.METRIC_ROWS:
        assert _same(again.view.metrics[k], t.view.metrics[k]), k


def test_multistep_reference() -> None:
    ms = E.parse_multistep("0:20, 3:60, 6:30")
    assert ms.times == (0.0, 3.0, 6.0) and ms.levels == (20.0, 60.0, 30.0)
    with pytest.raises(ConfigError, match="time:value"):
        E.parse_multistep("0-20")
    view = E.run(E.Setup(reference=ms))
    assert math.isnan(view.metrics["overshoot"]) and view.metrics["iae"] > 0


def test_header_export_refusal_is_exports(tmp_path: Path) -> None:
    from aiactl.embedded.export import render_header
    t = Tuner()
    t.w_family.value = "aia"                   # unbounded adaptive gains on the paper's loop
    with pytest.raises(ConfigError) as err:
        render_header(t.setup.controller, t.setup.dt)
    t._on_header()
    assert t.message.endswith(str(err.value)) and t.d_header.disabled
    t.w_family.value = "pi"
    t.set_field("u_min", -100.0)
    t.set_field("u_max", 100.0)
    t._on_header()
    assert not t.d_header.disabled and "aia_ctrl_config" in t._header_file().getvalue()


def test_pso_from_the_current_point_loads_a_better_controller() -> None:
    t = Tuner(E.Setup(t_end=3.0))
    t.w_pso_particles.value = 6
    t.w_pso_iter.value = 3
    before = t.view.metrics["itae"]
    t._on_pso()
    t._pso_thread.join(120)
    assert t.tune_result is not None and not t.b_pso_load.disabled
    t._on_pso_load()
    assert t.setup.controller == t.tune_result.best
    assert t.view.metrics["itae"] <= before + 1e-12


def test_cli_refuses_a_bad_config_before_serving(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text('[controller]\ntype = "pi"\nkp = "x"\n')
    tun = subprocess.run([AIACTL, "tuner", "--no-browser", str(bad)], capture_output=True, text=True, timeout=60)
    sim = subprocess.run([AIACTL, "simulate", "--config", str(bad)], capture_output=True, text=True, timeout=60)
    assert tun.returncode == sim.returncode == 2
    assert tun.stderr.replace("aiactl tuner", "aiactl simulate") == sim.stderr


def test_missing_extra_is_named(monkeypatch: pytest.MonkeyPatch) -> None:
    from aiactl.cli import main
    real = builtins.__import__

    def fake(name: str, *a: object, **k: object) -> object:
        if name in ("panel", "bokeh"):
            raise ImportError(f"No module named {name!r}")
        return real(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", fake)
    import io
    err = io.StringIO()
    monkeypatch.setattr(sys, "stderr", err)
    assert main(["tuner", "--no-browser"]) == 2
    assert "pip install 'aiactl[tuner]'" in err.getvalue()
