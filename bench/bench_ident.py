"""Identification benchmark (issue 13): aiactl's output-error fit against N4SID and ARX.

For 5 plants x 2 inputs (a unit step and a PRBS, 2000 samples at 0.01 s, 1200 for estimation
as in the paper) x N noise seeds (white output noise, 1 % of the noise-free output's largest
value) it fits, at the true orders:

* aiactl ``fit_tf`` (continuous output error, global multi-start search; the delay plant with
  ``delay="estimate"``);
* ``nfoursid`` (N4SID, the ``bench`` extra), state dimension = true order (+ the delay in samples),
  40 block rows;
* ARX by ``numpy.linalg.lstsq`` (na = nb = order, nk = 1 + delay samples).

and reports, per data set and method: the distribution (median, 95th percentile, max) of the
step-response error of the identified model against the true one over a horizon twice the
data's (max |y_id - y_true| in % of max |y_true|), the validation fit %, the fraction of
aiactl fits that end in a local minimum (estimation cost above the true model's by more than
1 %), and the time per fit.

    .venv/bin/python bench/bench_ident.py                 # 100 seeds (the documented figures)
    .venv/bin/python bench/bench_ident.py --quick         # 5 seeds
    .venv/bin/python bench/bench_ident.py --json build/bench/ident.json --jobs 2
    .venv/bin/python bench/bench_ident.py --plants paper --signals prbs,step   # some data sets only
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing as mp
import os
import platform
import sys
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

# One BLAS thread per worker: the fits are small, and on a shared 2-core machine a threaded BLAS
# only adds contention (process time then counts the spinning threads); set before numpy loads.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from nfoursid.nfoursid import NFourSID  # noqa: E402

from aiactl import ident  # noqa: E402

DT = 0.01
N = 2000
N_EST = 1200
HORIZON = 2 * N
NOISE_REL = 0.01
COST_TOL = 0.01
#: Block rows of N4SID's Hankel matrices.  At Ts = 0.01 s the poles sit near z = 1 and 10 rows
#: (a common default) cost N4SID most of its accuracy (damped2/PRBS: 27 % step-response error
#: with 10 rows, 2.1 % with 20, 1.2 % with 40, at 0.8 / 1.1 / 3.3 s of CPU); 40 is the fair choice.
N4SID_BLOCK_ROWS = 40


@dataclass(frozen=True)
class Plant:
    key: str
    title: str
    num: tuple[float, ...]
    den: tuple[float, ...]
    n_poles: int
    n_zeros: int
    delay: float = 0.0


def _poly(*factors: list[float]) -> tuple[float, ...]:
    p = np.ones(1)
    for f in factors:
        p = np.convolve(p, f)
    return tuple(float(v) for v in p)


PLANTS = (
    Plant("paper", "paper's G(s) (3 poles, 2 zeros, slow dipole)", (0.3149, 3.325, 0.6925),
          (1.0, 5.793, 2.241, 0.2154), 3, 2),
    Plant("damped2", "lightly damped 2nd order (wn 2 rad/s, zeta 0.1)", (4.0,), (1.0, 0.4, 4.0), 2, 0),
    Plant("third_zero", "3rd order with a zero, 2(s+1)/((s+0.5)(s^2+2s+4))", (2.0, 2.0),
          _poly([1.0, 0.5], [1.0, 2.0, 4.0]), 3, 1),
    Plant("delay", "2nd order with a 0.1 s delay, 1/((s+1)(0.2s+1))", (5.0,), _poly([1.0, 1.0], [1.0, 5.0]), 2, 0,
          0.1),
    Plant("near_int", "near-integrator 0.04/((s+0.02)(s+2))", (0.04,), _poly([1.0, 0.02], [1.0, 2.0]), 2, 0),
)

SIGNALS = ("step", "prbs")


def _input(signal: str) -> np.ndarray:
    if signal == "step":
        return ident.step_signal(N, DT, 1.0)
    return ident.prbs_signal(N, DT, 1.0, order=7, clock_period=20, seed=1)


def _true_output(p: Plant, u: np.ndarray) -> np.ndarray:
    return ident.simulate_model(np.asarray(p.num), np.asarray(p.den), u, DT, delay=p.delay)


def _resp_err(y_id: np.ndarray, y_true: np.ndarray) -> float:
    if not np.all(np.isfinite(y_id)):
        return math.inf
    return 100.0 * float(np.max(np.abs(y_id - y_true))) / float(np.max(np.abs(y_true)))


def _fit_val(y: np.ndarray, yhat: np.ndarray) -> float:
    try:
        return ident.fit_percent(y[N_EST:], yhat[N_EST:])
    except ValueError:
        return math.nan


def _arx(p: Plant, d: ident.IOData) -> tuple[np.ndarray, np.ndarray]:
    n = p.n_poles
    nk = 1 + round(p.delay / DT)
    m = ident.fit_arx(d, n, n, nk)
    return np.asarray(m.b), np.asarray(m.a)


def _n4sid(p: Plant, d: ident.IOData) -> tuple[np.ndarray, ...]:
    rank = p.n_poles + round(p.delay / DT)
    df = pd.DataFrame({"u": d.u[:N_EST], "y": d.y[:N_EST]})
    sid = NFourSID(df, output_columns=["y"], input_columns=["u"], num_block_rows=N4SID_BLOCK_ROWS)
    sid.subspace_identification()
    ss, _ = sid.system_identification(rank=rank)
    return ss.a, ss.b, ss.c, ss.d


def _ss_sim(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, u: np.ndarray) -> np.ndarray:
    x = np.zeros(A.shape[0])
    y = np.empty(u.size)
    with np.errstate(all="ignore"):
        for k in range(u.size):
            y[k] = float((C @ x)[0] + (D @ [u[k]])[0])
            x = A @ x + B[:, 0] * u[k]
    return y


def run_case(task: tuple[str, str, int]) -> dict[str, object]:
    """One (plant, signal, seed): every method, its errors and its time."""
    key, signal, seed = task
    p = next(q for q in PLANTS if q.key == key)
    u = _input(signal)
    y0 = _true_output(p, u)
    sigma = NOISE_REL * float(np.max(np.abs(y0)))
    rng = np.random.default_rng(1000 * seed + 17)
    y = y0 + rng.normal(0.0, sigma, y0.shape)
    d = ident.IOData(np.arange(N) * DT, u, y, source=f"{key} {signal} seed {seed}")
    c_true = float(np.mean((y[:N_EST] - y0[:N_EST]) ** 2))
    step = np.ones(HORIZON)
    y_step = _true_output(p, step)
    out: dict[str, object] = {"plant": key, "signal": signal, "seed": seed}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # peers' numerical warnings; ours are checked by the tests
        t0, c0 = time.perf_counter(), time.process_time()
        m = ident.fit_tf(d, p.n_poles, p.n_zeros, delay="estimate" if p.delay else 0.0)
        t1, c1 = time.perf_counter(), time.process_time()
        out["aiactl"] = {
            "time": t1 - t0, "cpu": c1 - c0, "resp_err": _resp_err(m.simulate(step, initial_condition="zero"), y_step),
            "resp_err_rec": _resp_err(m.recommended.simulate(step, initial_condition="zero"), y_step),
            "rec_order": [m.recommended.n_poles, m.recommended.n_zeros],
            "fit_val": m.fit_val, "local_min": bool(m.cost > c_true * (1 + COST_TOL)),
            "cost_ratio": m.cost / c_true, "n_starts": m.search.n_starts if m.search else 0,
            "n_at_best": m.search.n_at_best if m.search else 0,
            "determined": bool(m.identifiability.determined) if m.identifiability else None,
            "response_halfwidth": float(m.identifiability.response_halfwidth) if m.identifiability else math.nan}
        t0, c0 = time.perf_counter(), time.process_time()
        b, a = _arx(p, d)
        t1, c1 = time.perf_counter(), time.process_time()
        out["arx"] = {"time": t1 - t0, "cpu": c1 - c0, "resp_err": _resp_err(ident.discrete_sim(b, a, step), y_step),
                      "fit_val": _fit_val(y, ident.discrete_sim(b, a, u))}
        try:
            t0, c0 = time.perf_counter(), time.process_time()
            A, B, C, D = _n4sid(p, d)
            t1, c1 = time.perf_counter(), time.process_time()
            out["n4sid"] = {"time": t1 - t0, "cpu": c1 - c0, "resp_err": _resp_err(_ss_sim(A, B, C, D, step), y_step),
                            "fit_val": _fit_val(y, _ss_sim(A, B, C, D, u))}
        except (np.linalg.LinAlgError, ValueError) as exc:
            out["n4sid"] = {"time": math.nan, "cpu": math.nan, "resp_err": math.inf, "fit_val": math.nan, "error": str(exc)}
    return out


def _stats(vals: list[float]) -> dict[str, float]:
    a = np.asarray(vals, dtype=float)
    fin = a[np.isfinite(a)]
    if fin.size == 0:
        return {"median": math.inf, "p95": math.inf, "max": math.inf, "n_inf": int(a.size)}
    return {"median": float(np.median(a)) if fin.size == a.size else float(np.median(np.where(np.isfinite(a), a, 1e300))),
            "p95": float(np.percentile(np.where(np.isfinite(a), a, 1e300), 95)),
            "max": float(np.max(np.where(np.isfinite(a), a, 1e300))), "n_inf": int(a.size - fin.size)}


def summarise(results: list[dict[str, object]]) -> list[dict[str, object]]:
    rows = []
    for p in PLANTS:
        for s in SIGNALS:
            rs = [r for r in results if r["plant"] == p.key and r["signal"] == s]
            if not rs:
                continue
            row: dict[str, object] = {"plant": p.key, "title": p.title, "signal": s, "seeds": len(rs)}
            for meth in ("aiactl", "n4sid", "arx"):
                ms = [r[meth] for r in rs]  # type: ignore[index]
                row[meth] = {"resp_err": _stats([m["resp_err"] for m in ms]),  # type: ignore[index]
                             "fit_val_median": float(np.nanmedian([m["fit_val"] for m in ms])),  # type: ignore[index]
                             "time_mean": float(np.nanmean([m["time"] for m in ms])),  # type: ignore[index]
                             "cpu_mean": float(np.nanmean([m["cpu"] for m in ms]))}  # type: ignore[index]
            ai = [r["aiactl"] for r in rs]
            row["aiactl"]["local_min_fraction"] = float(np.mean([m["local_min"] for m in ai]))  # type: ignore[index]
            row["aiactl"]["determined_fraction"] = float(np.mean([bool(m["determined"]) for m in ai]))  # type: ignore[index]
            row["aiactl"]["n_starts"] = int(np.median([m["n_starts"] for m in ai]))  # type: ignore[index]
            row["aiactl"]["resp_err_rec"] = _stats([m.get("resp_err_rec", m["resp_err"]) for m in ai])  # type: ignore
            row["aiactl"]["reduced_fraction"] = float(np.mean([  # type: ignore[index]
                m.get("resp_err_rec", m["resp_err"]) != m["resp_err"] for m in ai]))  # type: ignore[union-attr]
            det = [m["resp_err"] for m in ai if m["determined"]]  # type: ignore[index]
            row["aiactl"]["resp_err_determined"] = _stats(det) if det else None  # type: ignore[index]
            rows.append(row)
    return rows


def _fmt(x: float) -> str:
    if not math.isfinite(x) or x >= 1e299:
        return "inf"
    return f"{x:.3g}" if x < 1000 else f"{x:.3e}"


def print_table(rows: list[dict[str, object]]) -> None:
    print(f"step-response error over {HORIZON * DT:g} s (max |y_id - y_true| in % of max |y_true|): "
          "median / p95 / max; fit_val = median validation fit %; t = mean CPU time per fit (s, process time: "
          "the wall time on a shared machine is in the JSON)")
    head = (f"{'plant':<11}{'input':<6}{'seeds':>5} | {'aiactl err med/p95/max':>24} {'rec med/p95':>14} "
            f"{'locmin':>6} {'det':>5} "
            f"{'fit':>6} {'t':>6} | {'n4sid err med/p95':>18} {'fit':>6} {'t':>6} | {'arx err med/p95':>18} "
            f"{'fit':>6} {'t':>6}")
    print(head)
    print("-" * len(head))
    for r in rows:
        a, n4, ax = r["aiactl"], r["n4sid"], r["arx"]  # type: ignore[index]
        ea, en, ex = a["resp_err"], n4["resp_err"], ax["resp_err"]
        print(f"{r['plant']:<11}{r['signal']:<6}{r['seeds']:>5} | "
              f"{_fmt(ea['median']) + ' / ' + _fmt(ea['p95']) + ' / ' + _fmt(ea['max']):>24} "
              f"{_fmt(a.get('resp_err_rec', ea)['median']) + ' / ' + _fmt(a.get('resp_err_rec', ea)['p95']):>14} "
              f"{100 * a['local_min_fraction']:5.1f}% {100 * a['determined_fraction']:4.0f}% "
              f"{a['fit_val_median']:6.2f} {a['cpu_mean']:6.3f} | "
              f"{_fmt(en['median']) + ' / ' + _fmt(en['p95']):>18} {n4['fit_val_median']:6.2f} {n4['cpu_mean']:6.3f} | "
              f"{_fmt(ex['median']) + ' / ' + _fmt(ex['p95']):>18} {ax['fit_val_median']:6.2f} {ax['cpu_mean']:6.3f}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=100, help="noise seeds per data set (default 100)")
    ap.add_argument("--quick", action="store_true", help="5 seeds (a smoke run; the docs quote the full run)")
    ap.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1), help="worker processes (default 2)")
    ap.add_argument("--plants", default=",".join(p.key for p in PLANTS), help="comma-separated plant keys")
    ap.add_argument("--signals", default=",".join(SIGNALS), help="comma-separated inputs (step, prbs)")
    ap.add_argument("--json", default=None, help="write raw results and the summary here")
    ap.add_argument("--report", default=None, help="only print the table of a JSON written by a run")
    ap.add_argument("--markdown", action="store_true", help="with --report: the table in Markdown")
    args = ap.parse_args(argv)
    if args.report:
        return report(args.report, args.markdown)
    seeds = 5 if args.quick else args.seeds
    keys = [k for k in args.plants.split(",") if k]
    sigs = [s for s in args.signals.split(",") if s]
    bad = [k for k in keys if k not in {p.key for p in PLANTS}] + [s for s in sigs if s not in SIGNALS]
    if bad or not keys or not sigs:
        ap.error(f"unknown or missing plant/signal {bad}; plants: {', '.join(p.key for p in PLANTS)}; "
                 f"signals: {', '.join(SIGNALS)}")
    # seed-major order: an interrupted run still covers every data set evenly
    tasks = [(k, s, seed) for seed in range(seeds) for k in keys for s in sigs]
    t0 = time.perf_counter()
    results: list[dict[str, object]] = []
    with mp.get_context("spawn").Pool(args.jobs) as pool:
        for i, r in enumerate(pool.imap_unordered(run_case, tasks, chunksize=1), 1):
            results.append(r)
            if i % 10 == 0 or i == len(tasks):
                print(f"  {i}/{len(tasks)} data sets done ({time.perf_counter() - t0:.0f} s)", file=sys.stderr,
                      flush=True)
                if args.json:  # partial results survive an interrupted run
                    _write_json(args.json, seeds, args.jobs, time.perf_counter() - t0, results, partial=True)
    wall = time.perf_counter() - t0
    rows = summarise(results)
    print(f"identification benchmark: {len(keys)} plants x {len(sigs)} inputs x {seeds} seeds, "
          f"{N} samples at {DT} s ({N_EST} estimation), noise {100 * NOISE_REL:g} % of max |y|; "
          f"{args.jobs} workers, wall {wall:.0f} s")
    print_table(rows)
    if args.json:
        _write_json(args.json, seeds, args.jobs, wall, results, partial=False)
    return 0


def _write_json(path: str, seeds: int, jobs: int, wall: float, results: list[dict[str, object]],
                *, partial: bool) -> None:
    doc = {"seeds": seeds, "jobs": jobs, "wall_s": wall, "partial": partial,
           "machine": platform.processor() or platform.machine(), "numpy": np.__version__,
           "summary": summarise(results), "results": results}
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    tmp = p.with_suffix(".tmp")
    tmp.write_text(json.dumps(doc, indent=1, default=float) + "\n")
    tmp.replace(p)


def markdown(rows: list[dict[str, object]]) -> str:
    """The summary as the Markdown table of docs/identification.md."""
    out = ["| plant | input | seeds | aiactl error median / p95 / max (%) | aiactl recommended median / p95 (%) "
           "[reduced or bounded] | local minima | determined | aiactl p95 where determined (%) | aiactl fit_val | "
           "N4SID error median / p95 (%) | N4SID fit_val | ARX error median / p95 (%) | ARX fit_val | "
           "CPU per fit aiactl / N4SID / ARX (s) |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        a, n4, ax = r["aiactl"], r["n4sid"], r["arx"]  # type: ignore[index]
        ea, en, ex = a["resp_err"], n4["resp_err"], ax["resp_err"]
        dd = a.get("resp_err_determined")
        er = a.get("resp_err_rec", ea)
        out.append(f"| {r['plant']} | {r['signal']} | {r['seeds']} | {_fmt(ea['median'])} / {_fmt(ea['p95'])} / "
                   f"{_fmt(ea['max'])} | {_fmt(er['median'])} / {_fmt(er['p95'])} "
                   f"[{100 * a.get('reduced_fraction', 0.0):.0f} %] | {100 * a['local_min_fraction']:.0f} % | {100 * a['determined_fraction']:.0f} % | "
                   f"{'-' if not dd else _fmt(dd['p95'])} | "
                   f"{a['fit_val_median']:.2f} | {_fmt(en['median'])} / {_fmt(en['p95'])} | {n4['fit_val_median']:.2f} | "
                   f"{_fmt(ex['median'])} / {_fmt(ex['p95'])} | {ax['fit_val_median']:.2f} | "
                   f"{a['cpu_mean']:.2f} / {n4['cpu_mean']:.2f} / {ax['cpu_mean']:.4f} |")
    return "\n".join(out)


def report(path: str, as_markdown: bool = False) -> int:
    """Print the table of a (possibly partial) JSON written by a run."""
    doc = json.loads(Path(path).read_text())
    rows = summarise(doc["results"])
    if as_markdown:
        print(markdown(rows))
        return 0
    print(f"{len(doc['results'])} data sets{' (partial run)' if doc.get('partial') else ''}")
    print_table(rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
