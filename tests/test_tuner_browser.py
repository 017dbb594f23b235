"""``aiactl tuner`` in a real browser: headless Chromium (Debian's package) driven by Selenium.

One page session (module fixture): the server is ``aiactl tuner --no-browser`` in a subprocess,
as a user starts it.  The test loads the page, reads the metrics off the rendered table and
compares them with :func:`aiactl.simulate`, moves a slider with the keyboard, switches the
family and the plant, saves the set-up as TOML from the page and re-runs it with
``aiactl simulate``, checks that a bad value is refused with the C core's message and that
every control is labelled and reachable by keyboard.

Chromium and chromedriver: the ``chromium`` fixture of tests/conftest.py (the Debian packages
chromium and chromium-driver, installed with apt-get when missing and root); without root the
test skips, unless CI or AIACTL_REQUIRE_BROWSER is set, where it fails.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("panel")
pytest.importorskip("selenium")

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
import tuner_browser as tb  # noqa: E402

from aiactl import PI, ipa_paper, simulate  # noqa: E402
from aiactl.errors import ConfigError  # noqa: E402

AIACTL = str(Path(sys.executable).with_name("aiactl"))


@pytest.fixture(scope="module")
def page(chromium: str, tmp_path_factory: pytest.TempPathFactory) -> object:
    work = tmp_path_factory.mktemp("tuner")
    srv = tb.Server(cwd=work)
    d = tb.driver()
    try:
        tb.open_page(d, srv.url)
        yield d, srv, work
    finally:
        d.quit()
        rc = srv.stop()
        assert rc == 0, "".join(srv.lines) + (srv.proc.stderr.read() if srv.proc.stderr else "")


def _num(text: str) -> float:
    return math.nan if text.strip() in ("–", "") else float(text)


def _check_against(m: dict[str, str], ref: dict[str, float]) -> None:
    """The page's cells are the reference figures printed to 6 significant digits."""
    assert set(m) == set(ref)
    for k, v in ref.items():
        want = "–" if math.isnan(v) else f"{v:.6g}"
        assert m[k] == want, (k, m[k], v)


def test_page_in_chromium(page: object) -> None:
    d, srv, work = page
    t_start = time.monotonic()
    lap = lambda what: sys.stderr.write(f"[tuner browser] {what}: {time.monotonic() - t_start:.1f} s\n")
    # 1. the first table is the paper's loop, as simulate gives it
    ref = simulate(ipa_paper(), PI(), 100.0, 10.0, 1e-3).metrics()
    m = tb.metrics(d)
    _check_against(m, {k: float(getattr(ref, k)) for k in m})

    lap('2')
    # 2. a slider moved with the keyboard: focus the kp handle, two steps right
    r = tb.run_id(d)
    handle = tb.js(d, "const m = window.__deepAll('.noUi-handle'); return m.length ? m[0] : null;")
    assert handle is not None
    handle.send_keys("\ue014")  # ArrowRight
    r = tb.wait_run(d, r)
    kp = float(tb.js(d, "return window.__model('kp').value"))
    assert kp != 27.0
    ref = simulate(ipa_paper(), PI(kp=kp), 100.0, 10.0, 1e-3).metrics()
    m = tb.metrics(d)
    _check_against(m, {k: float(getattr(ref, k)) for k in m})

    lap('3')
    # 3. a value outside the C rule is refused at the widget with the C core's message
    with pytest.raises(ConfigError) as err:
        PI(kp=kp).replace(slew_rate=-1.0)
    tb.js(d, "window.__model('slew_rate').value = '-1';")  # typed into its box (the "All fields" card)
    tb.wait(d, "return window.__alert().length > 0", 30, "the refusal")
    assert str(err.value) in tb.js(d, "return window.__alert()")
    assert tb.js(d, "return window.__model('slew_rate').value") == "inf"

    lap('4')
    # 4. family switched: the nonlinear AIA's sliders appear and the gains adapt
    r = tb.run_id(d)
    tb.set_model(d, "Controller family", "nonlinear_aia")
    r = tb.wait_run(d, r)
    tb.wait(d, "return window.__model('k_n') !== null", 30, "the k_n slider")
    assert "nonlinear_aia" in tb.js(d, "return window.__deepAll('#aiactl-run')[0].textContent")

    lap('5')
    # 5. plant switched to the physics plant: valve limits, encoder quantum
    tb.set_model(d, "Plant", "pneumatic")
    r = tb.wait_run(d, r)
    text = tb.js(d, "return window.__deepAll('#aiactl-run')[0].textContent")
    assert "pneumatic" in text
    page_metrics = tb.metrics(d)

    lap('6')
    # 6. saved from the page, re-run by `aiactl simulate`: the same figures
    target = work / "from_page.toml"
    tb.set_model(d, "Save set-up to (path on the server)", str(target))
    tb.click(d, "Save")
    t0 = time.monotonic()
    while not target.is_file() and time.monotonic() - t0 < 30:
        time.sleep(0.1)
    assert target.is_file()
    out = subprocess.run([AIACTL, "simulate", "--config", str(target), "--json"], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    sim = json.loads(out.stdout)["metrics"]
    _check_against(page_metrics, {k: (math.nan if sim[k] is None else float(sim[k])) for k in page_metrics})

    lap('7')
    # 7. accessibility: every control labelled and reachable with Tab
    controls = tb.js(d, """
        const sel = 'input:not([type=hidden]), select, textarea, button, .noUi-handle';
        return window.__deepAll(sel).filter(e => e.offsetParent !== null && !e.disabled).map(e => {
          const root = e.getRootNode();
          let name = e.getAttribute('aria-label') || e.getAttribute('title') || '';
          if (!name && e.id) { const l = root.querySelector('label[for="' + e.id + '"]'); if (l) name = l.textContent; }
          if (!name) { const g = e.closest('.bk-input-group'); const l = g && g.querySelector('label');
                       if (l) name = l.textContent; }
          if (!name && e.tagName === 'BUTTON') name = e.textContent;
          if (!name && e.labels && e.labels.length) name = e.labels[0].textContent;
          return [e.tagName + '.' + (e.className || ''), name.trim(), e.tabIndex];
        });""")
    assert len(controls) > 20
    unlabelled = [c for c in controls if not c[1]]
    assert not unlabelled, unlabelled
    unreachable = [c for c in controls if c[2] < 0]
    assert not unreachable, unreachable
    # Tab walks through the controls: the keyboard reaches the sliders, selects and buttons
    body = d.find_element("css selector", "body")
    body.click()
    kinds = set()
    for _ in range(45):
        d.switch_to.active_element.send_keys("\ue004")  # Tab
        k = tb.js(d, "let a = document.activeElement; while (a && a.shadowRoot && a.shadowRoot.activeElement) "
                     "a = a.shadowRoot.activeElement; return a ? (a.classList.contains('noUi-handle') ? 'slider' : "
                     "a.tagName.toLowerCase()) : '';")
        kinds.add(k)
    assert {"slider", "select", "button", "input"} <= kinds, kinds
