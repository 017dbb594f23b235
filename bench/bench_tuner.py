"""The tuner's speed in a real browser: slider moved -> plot and table updated on the page.

Headless Chromium (Debian's package) on ``aiactl tuner --no-browser``.  A move is the browser
setting the slider's value (its Bokeh model, as a drag or an arrow key does); the latency is
from there until the page shows the new run's metrics table (websocket to the server, the C
run, the metrics, the figures' data back, the table rendered), measured in the page with
``performance.now()``.  Rows:

* linear: the paper's plant, PI, 10 s at 1 ms (10,001 samples), 50 moves of kp;
* physics: the pneumatic plant, its PI with valve limits, the page's default 3 s at 1 ms
  (RK4 at 0.1 ms inside), 50 moves of kp;
* envelope: 64 runs (linear, 10 s at 1 ms), button pressed -> band and table shown, 5 times;
* during a PSO: the linear moves again while a PSO (16 particles x 40 iterations) runs in
  the server's background thread.

Targets: p95 <= 100 ms (linear), <= 250 ms (physics), envelope <= 2 s, the page responsive
(moves still served) during a PSO.  Run: ``.venv/bin/python bench/bench_tuner.py [--json F]``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
import tuner_browser as tb  # noqa: E402

MOVE_JS = tb.DEEP_JS + r"""
const done = arguments[arguments.length - 1];
const [title, value, timeout] = [arguments[0], arguments[1], arguments[2]];
const before = window.__runId();
const m = window.__model(title);
const t0 = performance.now();
m.value = value; m.value_throttled = value;
const poll = () => {
  if (window.__runId() > before) {
    const srv = parseFloat(window.__deepAll('#aiactl-run')[0].dataset.serverMs);
    requestAnimationFrame(() => done([performance.now() - t0, srv])); return; }
  if (performance.now() - t0 > timeout) { done([-1, -1]); return; }
  setTimeout(poll, 1);
};
poll();
"""

ENV_JS = tb.DEEP_JS + r"""
const done = arguments[arguments.length - 1];
const old = window.__deepAll('#aiactl-envelope')[0];
const stamp = old ? old.textContent : '';
for (const b of window.__deepAll('button')) { if (b.textContent.trim() === 'Run envelope') b.click(); }
const t0 = performance.now();
const poll = () => {
  const e = window.__deepAll('#aiactl-envelope')[0];
  if (e && e.textContent !== stamp && e.dataset.runs) { requestAnimationFrame(() => done(performance.now() - t0)); return; }
  if (performance.now() - t0 > 60000) { done(-1); return; }
  setTimeout(poll, 2);
};
poll();
"""


def say(text: str) -> None:
    sys.stderr.write(f"[bench_tuner {time.strftime('%H:%M:%S')}] {text}\n")
    sys.stderr.flush()


def moves(d, n: int, lo: float, hi: float, title: str = "kp") -> list[float]:
    vals = np.linspace(lo, hi, n)
    out = []
    say(f"{n} moves of {title}")
    for v in vals:
        ms, srv = d.execute_async_script(MOVE_JS, title, float(round(v, 1)), 20000)
        if ms < 0:
            raise TimeoutError("no update after a move")
        out.append(ms)
        SERVER_MS.append(srv)
    return out


#: The server's part of each move (the C run, the metrics, the figures' new data), ms, as the page reports it.
SERVER_MS: list[float] = []


def stats(xs: list[float]) -> dict[str, float]:
    a = np.asarray(xs)
    srv = np.asarray(SERVER_MS[-len(xs):]) if len(SERVER_MS) >= len(xs) else np.full(1, np.nan)
    out = {"n": int(a.size), "median_ms": float(np.median(a)), "p95_ms": float(np.percentile(a, 95)),
           "max_ms": float(a.max()), "server_median_ms": float(np.median(srv)),
           "server_p95_ms": float(np.percentile(srv, 95))}
    SERVER_MS.clear()
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", default=None)
    ap.add_argument("--moves", type=int, default=50)
    a = ap.parse_args()
    why = tb.ensure_chromium()
    if why:
        print(f"skipped: {why}")
        return 0
    load0 = os.getloadavg()
    srv = tb.Server()
    d = tb.driver()
    rows: dict[str, object] = {}
    try:
        say("page")
        tb.open_page(d, srv.url)
        moves(d, 5, 20, 30)  # warm-up (first figures, JIT of the page's scripts)
        SERVER_MS.clear()
        rows["linear 10 s at 1 ms"] = stats(moves(d, a.moves, 20.0, 60.0))
        say("envelope")
        t_env = []
        for _ in range(5):
            ms = d.execute_async_script(ENV_JS)
            t_env.append(ms)
        rows["envelope 64 runs"] = stats(t_env)
        from aiactl.tuner import engine
        srv_env = []
        for _ in range(5):
            t0 = time.perf_counter()
            engine.envelope(engine.Setup(), 64)
            srv_env.append(1e3 * (time.perf_counter() - t0))
        rows["envelope 64 runs"].update(server_median_ms=float(np.median(srv_env)),
                                        server_p95_ms=float(np.percentile(srv_env, 95)))
        # responsiveness while a PSO runs in the background
        tb.set_model(d, "Particles", 16)
        tb.set_model(d, "Iterations", 40)
        time.sleep(0.5)
        tb.click(d, "Start PSO from here")
        time.sleep(0.5)
        during = moves(d, 20, 25.0, 45.0)
        running = not tb.js(d, "const p = window.__deepAll('#aiactl-pso')[0]; return p && p.dataset.done === '1';")
        rows["linear during a PSO"] = {**stats(during), "pso_still_running_after": bool(running)}
        say("waiting for the PSO")
        tb.wait(d, "const p = window.__deepAll('#aiactl-pso')[0]; return p && p.dataset.done === '1';", 600, "PSO")
        # physics plant
        r = tb.run_id(d)
        tb.set_model(d, "Plant", "pneumatic")
        tb.wait_run(d, r)
        moves(d, 3, 20, 25)
        SERVER_MS.clear()
        rows["physics 3 s at 1 ms"] = stats(moves(d, a.moves, 20.0, 60.0))
    finally:
        d.quit()
        srv.stop()
    load1 = os.getloadavg()
    targets = {"linear 10 s at 1 ms": 100.0, "physics 3 s at 1 ms": 250.0, "envelope 64 runs": 2000.0}
    print(f"load average before {load0[0]:.2f}, after {load1[0]:.2f} ({os.cpu_count()} CPUs)")
    print(f"{'case':28s} {'n':>4s} {'median ms':>10s} {'p95 ms':>9s} {'max ms':>9s} {'server p50':>10s} "
          f"{'server p95':>10s} target")
    for k, v in rows.items():
        tgt = targets.get(k)
        verdict = "" if tgt is None else (f"<= {tgt:g} ms p95: " + ("met" if v["p95_ms"] <= tgt else "MISSED"))
        print(f"{k:28s} {v['n']:4d} {v['median_ms']:10.1f} {v['p95_ms']:9.1f} {v['max_ms']:9.1f} "
              f"{v['server_median_ms']:10.1f} {v['server_p95_ms']:10.1f} {verdict}")
    if a.json:
        Path(a.json).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json).write_text(json.dumps({"rows": rows, "load_before": load0, "load_after": load1,
                                            "cpus": os.cpu_count()}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
