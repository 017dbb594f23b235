"""Drive ``aiactl tuner`` in a real browser: Debian's chromium through Selenium.

Used by ``tests/test_tuner_browser.py`` (the page checked in ``make test``),
``bench/bench_tuner.py`` (slider-to-update latency) and, run as a script, to
regenerate the screenshot of the docs::

    .venv/bin/python tools/tuner_browser.py --screenshot docs/_static/tuner.png

Chromium and its driver come from Debian (``apt-get install chromium chromium-driver``);
:func:`ensure_chromium` installs them when missing and running as root.  Browser downloads
(Selenium Manager, Playwright's own builds) are never used: the executables are given.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Callable

sys.path.insert(0, str(Path(__file__).resolve().parent))
import debian  # noqa: E402  (tools/debian.py)

CHROMIUM_CANDIDATES = ("/usr/bin/chromium", "/usr/bin/chromium-browser")
DRIVER_CANDIDATES = ("/usr/bin/chromedriver", "/usr/lib/chromium/chromedriver")
PACKAGES = ("chromium", "chromium-driver")

#: JavaScript: every element matching a selector, through every open shadow root (Bokeh renders
#: each widget in one).
DEEP_JS = r"""
window.__deepAll = function(sel) {
  const out = [];
  const walk = (root) => {
    root.querySelectorAll(sel).forEach(e => out.push(e));
    root.querySelectorAll('*').forEach(e => { if (e.shadowRoot) walk(e.shadowRoot); });
  };
  walk(document);
  return out;
};
window.__model = function(title) {
  for (const doc of Bokeh.documents) {
    for (const m of doc._all_models.values()) { if (m.title === title || m.label === title) return m; }
  }
  return null;
};
window.__runId = function() {
  const e = window.__deepAll('#aiactl-run')[0];
  return e ? parseInt(e.dataset.run) : -1;
};
window.__metrics = function() {
  const t = window.__deepAll('#aiactl-metrics')[0];
  if (!t) return null;
  const out = {};
  t.querySelectorAll('tr[data-key]').forEach(r => { out[r.dataset.key] = r.querySelector('td.cur').textContent; });
  return out;
};
window.__alert = function() {
  const a = window.__deepAll('#aiactl-alert')[0];
  return a ? a.textContent.trim() : '';
};
"""


def find_exe(candidates: tuple[str, ...], name: str) -> str | None:
    for c in candidates:
        if Path(c).is_file() and os.access(c, os.X_OK):
            return c
    return shutil.which(name)


def missing() -> list[str]:
    out = []
    if find_exe(CHROMIUM_CANDIDATES, "chromium") is None:
        out.append("chromium")
    if find_exe(DRIVER_CANDIDATES, "chromedriver") is None:
        out.append("chromedriver")
    return out


def ensure_chromium(say: Callable[[str], None] = lambda s: sys.stderr.write(s + "\n")) -> str | None:
    """None when chromium and chromedriver are there (installed now if root); else why not."""
    if not missing():
        return None
    if not debian.can_install():
        return (f"the browser test needs {', '.join(missing())}: apt-get install {' '.join(PACKAGES)} "
                "(or run the tests as root so they install it)")
    tail = debian.apt_install(PACKAGES, say, "tuner")
    if tail is None and not missing():
        return None
    return f"apt-get install {' '.join(PACKAGES)} failed; still missing {missing()}" + "".join(
        "\n" + line for line in (tail or [])[-5:])


class Server:
    """``aiactl tuner --no-browser`` in a subprocess; its URL read from its stderr line."""

    def __init__(self, *args: str, cwd: str | Path | None = None, aiactl: str | None = None,
                 timeout: float = 60.0) -> None:
        exe = aiactl or str(Path(sys.executable).with_name("aiactl"))
        self.proc = subprocess.Popen([exe, "tuner", "--no-browser", *args], cwd=cwd, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True, start_new_session=True)
        self.url = ""
        self.lines: list[str] = []
        t0 = time.monotonic()
        assert self.proc.stderr is not None
        while time.monotonic() - t0 < timeout:
            line = self.proc.stderr.readline()
            if not line:
                if self.proc.poll() is not None:
                    break
                continue
            self.lines.append(line)
            m = re.search(r"serving (http://\S+)", line)
            if m:
                self.url = m.group(1)
                return
        self.stop()
        raise RuntimeError("aiactl tuner did not start:\n" + "".join(self.lines))

    def stop(self) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        return int(self.proc.returncode)


def driver(width: int = 1500, height: int = 1100, download_dir: str | None = None) -> Any:
    """A headless Chromium driven by Selenium (the Debian executables, no download)."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = find_exe(CHROMIUM_CANDIDATES, "chromium") or "chromium"
    for a in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--disable-gpu",
              f"--window-size={width},{height}", "--force-device-scale-factor=1"):
        opts.add_argument(a)
    if download_dir:
        opts.add_experimental_option("prefs", {"download.default_directory": download_dir,
                                               "download.prompt_for_download": False})
    service = Service(executable_path=find_exe(DRIVER_CANDIDATES, "chromedriver") or "chromedriver")
    d = webdriver.Chrome(options=opts, service=service)
    d.set_script_timeout(60)
    return d


def open_page(d: Any, url: str, timeout: float = 60.0) -> None:
    """Load the page and wait for the first metrics table."""
    d.get(url)
    wait(d, "return window.__runId() >= 1", timeout, "the first metrics table")


def wait(d: Any, js: str, timeout: float = 30.0, what: str = "") -> Any:
    """Poll a JavaScript expression until it returns a truthy value."""
    t0 = time.monotonic()
    while True:
        v = d.execute_script(DEEP_JS + js)
        if v:
            return v
        if time.monotonic() - t0 > timeout:
            raise TimeoutError(f"timed out waiting for {what or js}")
        time.sleep(0.05)


def js(d: Any, code: str, *args: Any) -> Any:
    """Run JavaScript with the helpers of :data:`DEEP_JS` defined."""
    return d.execute_script(DEEP_JS + code, *args)


def set_model(d: Any, title: str, value: Any, *, throttled: bool = True) -> None:
    """Set a widget's value as the browser does (its Bokeh model), e.g. a slider or a select."""
    js(d, "const m = window.__model(arguments[0]); if (!m) throw new Error('no widget ' + arguments[0]);"
          "m.value = arguments[1]; if (arguments[2] && 'value_throttled' in m) m.value_throttled = arguments[1];",
       title, value, throttled)


def run_id(d: Any) -> int:
    return int(js(d, "return window.__runId()"))


def wait_run(d: Any, after: int, timeout: float = 60.0) -> int:
    """Wait until the page shows a run newer than `after` (the table re-rendered)."""
    return int(wait(d, f"const r = window.__runId(); return r > {int(after)} ? r : 0", timeout, "a new run"))


def click(d: Any, text: str) -> None:
    """Click the button whose text is `text`."""
    ok = js(d, "for (const b of window.__deepAll('button')) { if (b.textContent.trim() === arguments[0]) "
               "{ b.click(); return true; } } return false;", text)
    if not ok:
        raise LookupError(f"no button {text!r}")


def metrics(d: Any) -> dict[str, str]:
    return dict(js(d, "return window.__metrics()") or {})


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--screenshot", required=True, help="PNG to write")
    ap.add_argument("--config", default=None, help="set-up TOML to start from")
    a = ap.parse_args(argv)
    why = ensure_chromium()
    if why:
        sys.stderr.write(why + "\n")
        return 2
    srv = Server(*([a.config] if a.config else []))
    d = driver(1500, 1000)
    try:
        open_page(d, srv.url)
        click(d, "Pin baseline")          # the paper's PI as the baseline
        time.sleep(1.0)
        r = run_id(d)
        set_model(d, "kp", 45.0)
        r = wait_run(d, r)
        set_model(d, "ki", 6.0)
        wait_run(d, r)
        time.sleep(1.5)
        Path(a.screenshot).parent.mkdir(parents=True, exist_ok=True)
        d.save_screenshot(a.screenshot)
        sys.stderr.write(f"wrote {a.screenshot}\n")
    finally:
        d.quit()
        srv.stop()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
