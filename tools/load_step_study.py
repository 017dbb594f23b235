"""The load-step study of docs/sweeps.md: what each controller does after a step of the load force.

    python tools/load_step_study.py                                   # experiments/sweeps/load_step.toml
    python tools/load_step_study.py FILE.toml --table results/load-step   # also cross-check a finished sweep

Every run of the sweep file is run again with its traces (``aiactl.sweep.rerun``: the same inputs and
the same summary as the sweep's table) and measured after the load step at ``t_step`` (the plant's
``[plant.params] t_step``):

* peak deviation: max |r - y| from t_step to the end, mm;
* recovery time: from t_step until |r - y| stays inside the settling band (``settle_band`` x step size:
  1 mm for the 50 mm step of load_step.toml) to the end; 0 if the step never pushes it out; "not
  recovered" if it is outside the band anywhere in the last ``ess_window`` seconds (hunting or an offset);
* steady error: mean |r - y| and mean r - y (the offset the load leaves) over the sweep's window (the
  last ``ess_window`` seconds).

Printed as a Markdown table per controller and load step (median and 95th percentile over the
scenarios of the mass and friction spread).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

import aiactl.sweep as sw

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = ROOT / "experiments" / "sweeps" / "load_step.toml"


def after_step(t: np.ndarray, y: np.ndarray, r: np.ndarray, t_step: float, band: float,
               ess_window: float) -> dict[str, float]:
    """Peak deviation, recovery time and steady error of one response after the load step at t_step."""
    e = r - y
    post = t >= t_step
    out_of_band = np.nonzero(post & (np.abs(e) > band))[0]
    last = t > t[-1] - ess_window
    if out_of_band.size == 0:
        rec = 0.0
    elif last[out_of_band[-1]]:
        rec = math.inf
    else:
        rec = float(t[out_of_band[-1] + 1] - t_step)
    return {"peak": float(np.max(np.abs(e[post]))), "recovery": rec,
            "mean_abs_e": float(np.mean(np.abs(e[last]))), "offset": float(np.mean(e[last]))}


def study(spec: sw.SweepSpec) -> dict[tuple[str, float], list[dict[str, float]]]:
    """The after-step figures of every run, grouped by (controller, f_step)."""
    t_step = float(spec.base.plant.params.t_step)
    groups: dict[tuple[str, float], list[dict[str, float]]] = defaultdict(list)
    for i in range(spec.n_runs):
        run = spec.runs([i])[0]
        resp = sw.rerun(spec, i)
        band = spec.base.settle_band * abs(run.reference.r_final - run.reference.r_initial)
        m = after_step(np.asarray(resp.t), np.asarray(resp.y), np.asarray(resp.r), t_step, band, spec.ess_window)
        m["run"] = i
        m["settling_time"] = float(resp.summary["settling_time"])
        groups[(run.label, float(run.plant.params.f_step))].append(m)
    return groups


def _q(v: list[float], q: float) -> float:
    return float(np.percentile(np.asarray(v, dtype=float), q))


def table(spec: sw.SweepSpec, groups: dict[tuple[str, float], list[dict[str, float]]]) -> str:
    """Markdown: one row per controller and load step."""
    rows = ["| controller | f_step, N | peak dev., mm: median [p95] | recovery, s: median [p95] (not recovered) "
            "| mean abs e, mm: median [p95] | offset r - y, mm: median |",
            "|---|---:|---|---|---|---:|"]
    for lab in spec.base.labels:
        for (lab2, f), ms in sorted(groups.items(), key=lambda kv: kv[0][1]):
            if lab2 != lab:
                continue
            rec = [m["recovery"] for m in ms]
            fin = [x for x in rec if math.isfinite(x)]
            n_inf = len(rec) - len(fin)
            rtxt = f"{_q(fin, 50):.2f} [{_q(fin, 95):.2f}]" if fin else "–"
            pk = [m["peak"] for m in ms]
            ae = [m["mean_abs_e"] for m in ms]
            rows.append(f"| {lab} | {f:+g} | {_q(pk, 50):.2f} [{_q(pk, 95):.2f}] | {rtxt} ({n_inf}/{len(rec)}) | "
                        f"{_q(ae, 50):.3f} [{_q(ae, 95):.3f}] | {_q([m['offset'] for m in ms], 50):+.3f} |")
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("spec", nargs="?", default=str(DEFAULT), help="sweep file (default %(default)s)")
    ap.add_argument("--table", default=None, metavar="DIR",
                    help="a finished sweep of the same file: check its settling_time against the re-runs")
    args = ap.parse_args(argv)
    spec = sw.load_spec(args.spec)
    groups = study(spec)
    if args.table:
        stored = {row["run"]: row["settling_time"] for row in sw.load(args.table).to_pylist()}
        bad = [m["run"] for ms in groups.values() for m in ms
               if not (stored[m["run"]] == m["settling_time"] or
                       (math.isnan(stored[m["run"]]) and math.isnan(m["settling_time"])))]
        print(f"cross-check with {args.table}: {len(stored)} rows, {len(bad)} settling times differ", file=sys.stderr)
        if bad:
            return 1
    print(f"{spec.title}: {spec.n_runs} runs ({spec.n_scenarios} scenarios, seed {spec.seed}), load step at "
          f"t = {float(spec.base.plant.params.t_step):g} s, ess_window {spec.ess_window:g} s\n")
    print(table(spec, groups))
    return 0


if __name__ == "__main__":
    sys.exit(main())
