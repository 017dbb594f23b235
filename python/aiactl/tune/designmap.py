"""The hardware design map: which PWM period, valve delay and friction reach a positioning accuracy.

Every cell of a grid (PWM period × valve opening delay × F_s/F_c) is the default pneumatic plant with
those three changed (closing delay :data:`CLOSE_RATIO` × the opening one, as on the default plant's
2.0 / 1.5 ms; F_c, supply and cylinder as they are; ``rk_tol`` :data:`RK_TOL`).  On each cell the
positioning family (:data:`FAMILY` of :data:`aiactl.tune.physics.STROKE_FAMILIES`) is re-tuned by the
robust PSO with the same budget (:data:`BUDGET` on :data:`MAP_TUNING_SPREAD`) and judged on the
cell's own draw of :data:`MAP_HELDOUT_SPREAD` (another seed, asserted disjoint).  A cell whose valve
cannot open and close within one PWM period (``t_open + t_close >= t_pwm``) is reported as such.

:func:`run_map` writes one JSON file per cell as it finishes (``cells/``; a re-run with ``resume``
skips the cells already there with the same settings), then :func:`write_outputs` the table
(``map.md``), the figure (``map.png``: p95 steady error against the PWM period, one line per delay
and friction ratio) and ``map.json``.  ``aiactl designmap --out DIR`` is the command.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from ..errors import ConfigError
from ..pneumatic import PneumaticPlant, pneumatic_plant
from .physics import DT, STROKE_FAMILIES, STROKE_OBJECTIVE, LABELS
from .pso import PSOOptions
from .robust import ScenarioSpread, check_disjoint, evaluate, quantiles, robust_tune, travel_time

__all__ = ["Cell", "PWM_MS", "DELAY_MS", "FRICTION", "CLOSE_RATIO", "RK_TOL", "FAMILY", "BUDGET", "PSO_SEED", "TARGET",
           "MAP_TUNING_SPREAD", "MAP_HELDOUT_SPREAD", "TUNE_T_END", "EVAL_T_END", "grid", "cell_plant",
           "run_cell", "run_map", "write_outputs", "cheapest"]

#: The grid: PWM period (ms) × valve opening delay (ms) × F_s/F_c.
PWM_MS = (2.0, 5.0, 10.0, 20.0)
DELAY_MS = (0.5, 1.0, 2.0)
FRICTION = (1.1, 1.3, 1.6)
#: Closing delay / opening delay (the default plant's 1.5 / 2.0 ms).
CLOSE_RATIO = 0.75
#: The pneumatic integrator of every cell (set here: the map does not depend on the plant's default).
RK_TOL = 1e-6
#: The family re-tuned on every cell (its start and search space as in STROKE_FAMILIES).
FAMILY = "stroke_pid"
#: The robust budget of every cell: 16 particles × 20 iterations on 16 scenarios of 6 s.
BUDGET = PSOOptions(n_particles=16, n_iterations=20)
#: Seed of the swarm on every cell.
PSO_SEED = 1
#: The accuracy asked for: p95 of the steady mean |e|, mm.
TARGET = 0.02
_KINDS: dict[str, Any] = dict(small_fraction=0.35, cap_fraction=0.35, load_fraction=0.3)
#: Tuning scenarios of every cell (seed 2211; the load steps at 4 s of the 6 s runs).
MAP_TUNING_SPREAD = ScenarioSpread(n=16, seed=2211, load_time=4.0, **_KINDS)
#: Held-out scenarios of every cell (seed 2212; load steps at 6 s of the 10 s runs).
MAP_HELDOUT_SPREAD = ScenarioSpread(n=128, seed=2212, load_time=6.0, **_KINDS)
TUNE_T_END = 6.0
EVAL_T_END = 10.0


@dataclass(frozen=True)
class Cell:
    """One cell of the map: PWM period and valve opening delay (ms) and the friction ratio F_s/F_c."""

    t_pwm_ms: float
    delay_ms: float
    fs_fc: float

    @property
    def key(self) -> str:
        """File-name key, e.g. ``pwm10-delay2-fs1.6``."""
        return f"pwm{self.t_pwm_ms:g}-delay{self.delay_ms:g}-fs{self.fs_fc:g}"

    @property
    def feasible(self) -> bool:
        """True if the valve can open and close within one PWM period."""
        return self.delay_ms * (1.0 + CLOSE_RATIO) < self.t_pwm_ms


def grid(pwm_ms: Sequence[float] = PWM_MS, delay_ms: Sequence[float] = DELAY_MS,
         friction: Sequence[float] = FRICTION) -> list[Cell]:
    """The cells, PWM period outermost."""
    return [Cell(float(p), float(d), float(f)) for p in pwm_ms for d in delay_ms for f in friction]


def cell_plant(cell: Cell, base: PneumaticPlant | None = None) -> PneumaticPlant:
    """The plant of a cell: `base` (default plant) with the cell's PWM period, delays, static friction
    and ``rk_tol`` :data:`RK_TOL`."""
    b = (base or pneumatic_plant()).params
    p = dataclasses.replace(b, t_pwm=cell.t_pwm_ms * 1e-3, t_open=cell.delay_ms * 1e-3,
                            t_close=CLOSE_RATIO * cell.delay_ms * 1e-3, f_static=cell.fs_fc * b.f_coulomb,
                            rk_tol=RK_TOL)
    return PneumaticPlant(p, name=cell.key)


def _settings(options: PSOOptions, tune: ScenarioSpread, held: ScenarioSpread, family: str) -> dict[str, Any]:
    return {"family": family, "particles": options.n_particles, "iterations": options.n_iterations,
            "pso_seed": PSO_SEED, "tuning": tune.to_toml_table(), "heldout": held.to_toml_table(),
            "tune_t_end": TUNE_T_END, "eval_t_end": EVAL_T_END, "dt": DT, "rk_tol": RK_TOL,
            "close_ratio": CLOSE_RATIO}


def _stats(q: Mapping[str, Mapping[str, float]], key: str) -> list[float] | None:
    s = q.get(key)
    return None if s is None else [s["p50"], s["p95"], s["max"]]


def run_cell(cell: Cell, *, family: str = FAMILY, options: PSOOptions = BUDGET,
             tune_spread: ScenarioSpread = MAP_TUNING_SPREAD, heldout_spread: ScenarioSpread = MAP_HELDOUT_SPREAD,
             workers: int | None = None, progress: Callable[[int, float], Any] | None = None) -> dict[str, Any]:
    """Re-tune `family` on one cell and judge it on the cell's held-out draw: one row of the map.

    Returns
    -------
    dict
        ``status`` ("ok" or "valve cannot open and close within one PWM period"), and for "ok" the
        held-out p50 / p95 / max of the steady mean |e|, hunting p-p, overshoot beyond allowance,
        Ts / travel and |e| 0.5 s after a load step, the end-stop contacts, divergences, the costs, the
        tuned controller (TOML table) and the CPU and wall seconds.
    """
    row: dict[str, Any] = {"t_pwm_ms": cell.t_pwm_ms, "delay_ms": cell.delay_ms, "fs_fc": cell.fs_fc}
    if not cell.feasible:
        row["status"] = "valve cannot open and close within one PWM period"
        row["why"] = (f"t_open + t_close = {cell.delay_ms * (1 + CLOSE_RATIO):g} ms >= t_pwm = "
                      f"{cell.t_pwm_ms:g} ms")
        return row
    if family not in STROKE_FAMILIES:
        raise ConfigError(f"unknown family {family!r}; one of {sorted(STROKE_FAMILIES)}")
    base, space = STROKE_FAMILIES[family]
    plant = cell_plant(cell)
    tune_sc = tune_spread.draw(plant)
    held_sc = heldout_spread.draw(plant)
    check_disjoint(held_sc, tune_sc)
    c0, w0 = time.process_time(), time.perf_counter()
    res = robust_tune(base, space, tune_sc, STROKE_OBJECTIVE, t_end=TUNE_T_END, dt=DT, options=options,
                      seed=PSO_SEED, progress=progress, workers=workers)
    c1, w1 = time.process_time(), time.perf_counter()
    (m,) = evaluate(res.best, held_sc, t_end=EVAL_T_END, dt=DT, t_travel=travel_time(held_sc, dt=DT))
    q = quantiles(m)
    row.update(status="ok", cost=res.best_cost, start_cost=res.start_cost, kept_start=res.kept_start,
               tune_cpu_s=c1 - c0, tune_wall_s=w1 - w0, eval_wall_s=time.perf_counter() - w1,
               steady=_stats(q, "hunt_mean_abs_e"), hunting=_stats(q, "hunt_pp"),
               os_excess=_stats(q, "overshoot_excess"), ts_ratio=_stats(q, "settle_ratio_w"),
               load_err=_stats(q, "load_err"), stop_contacts=int(q["stop_contact"]["count"]),
               diverged=int(q["diverged"]["count"]), n_heldout=len(held_sc),
               controller=res.best.to_toml_table())
    return row


def _write_json(path: Path, doc: Any) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(doc, indent=1, allow_nan=True))
    os.replace(tmp, path)


def run_map(out: str | Path, cells: Sequence[Cell] | None = None, *, family: str = FAMILY,
            options: PSOOptions = BUDGET, tune_spread: ScenarioSpread = MAP_TUNING_SPREAD,
            heldout_spread: ScenarioSpread = MAP_HELDOUT_SPREAD, resume: bool = False, workers: int | None = None,
            notice: Callable[[str], Any] | None = None) -> list[dict[str, Any]]:
    """Every cell (:func:`run_cell`), each written to ``out/cells/KEY.json`` as it finishes, then
    :func:`write_outputs`.  With `resume`, a cell already on disk with the same settings is read, not
    re-run (an interrupted map continues where it stopped).  Returns the rows in grid order."""
    out = Path(out)
    cdir = out / "cells"
    cdir.mkdir(parents=True, exist_ok=True)
    cells = list(cells) if cells is not None else grid()
    settings = _settings(options, tune_spread, heldout_spread, family)
    rows = []
    t0 = time.perf_counter()
    for i, cell in enumerate(cells):
        path = cdir / f"{cell.key}.json"
        if resume and path.is_file():
            doc = json.loads(path.read_text())
            if doc.get("settings") == settings:
                rows.append(doc["row"])
                if notice:
                    notice(f"cell {i + 1}/{len(cells)} {cell.key}: on disk")
                continue
        row = run_cell(cell, family=family, options=options, tune_spread=tune_spread,
                       heldout_spread=heldout_spread, workers=workers)
        _write_json(path, {"settings": settings, "row": row})
        rows.append(row)
        if notice:
            what = (f"p95 steady {row['steady'][1]:.3f} mm, tuning {row['tune_wall_s']:.0f} s wall / "
                    f"{row['tune_cpu_s']:.0f} s CPU" if row["status"] == "ok" else row["status"])
            notice(f"cell {i + 1}/{len(cells)} {cell.key}: {what} ({time.perf_counter() - t0:.0f} s)")
    write_outputs(out, rows, settings)
    return rows


def cheapest(rows: Sequence[Mapping[str, Any]], target: float = TARGET) -> Mapping[str, Any] | None:
    """The cheapest cell reaching p95 steady error <= `target`: the slowest PWM, then the slowest valve,
    then the highest friction ratio (the easiest hardware to buy); None if no cell does."""
    ok = [r for r in rows if r.get("status") == "ok" and r["steady"][1] <= target]
    return max(ok, key=lambda r: (r["t_pwm_ms"], r["delay_ms"], r["fs_fc"])) if ok else None


def _f(v: float | None, nd: int = 3) -> str:
    if v is None:
        return "—"
    return "unsettled" if math.isinf(v) else f"{v:.{nd}f}"


def _triple(v: Sequence[float] | None, nd: int = 3) -> str:
    return "—" if v is None else " / ".join(_f(x, nd) for x in v)


def write_outputs(out: str | Path, rows: Sequence[Mapping[str, Any]], settings: Mapping[str, Any]) -> None:
    """``map.json`` (settings and rows), ``map.md`` (the table and the cheapest cell) and ``map.png``
    (p95 steady error against the PWM period, one line per delay and friction ratio)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    _write_json(out / "map.json", {"settings": dict(settings), "rows": list(rows)})
    fam = settings["family"]
    lines = [f"{LABELS.get(fam, fam)} (`{fam}`) re-tuned per cell: {settings['particles']} particles x "
             f"{settings['iterations']} iterations on {settings['tuning']['n']} tuning scenarios (seed "
             f"{settings['tuning']['seed']}, {settings['tune_t_end']:g} s), judged on {settings['heldout']['n']} "
             f"held-out scenarios (seed {settings['heldout']['seed']}, {settings['eval_t_end']:g} s), rk_tol "
             f"{settings['rk_tol']:g}. p50 / p95 / max.", "",
             "| PWM ms | delay ms | Fs/Fc | steady mean \\|e\\| mm | hunting p-p mm | overshoot beyond allowance mm "
             "| Ts / travel | \\|e\\| 0.5 s after a load step mm | end-stop contacts | diverged |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in sorted(rows, key=lambda r: (r["t_pwm_ms"], r["delay_ms"], r["fs_fc"])):
        head = f"| {r['t_pwm_ms']:g} | {r['delay_ms']:g} | {r['fs_fc']:g} |"
        if r["status"] != "ok":
            lines.append(f"{head} {r['status']} ({r.get('why', '')}) | | | | | | |")
            continue
        lines.append(f"{head} {_triple(r['steady'])} | {_triple(r['hunting'])} | {_triple(r['os_excess'])} | "
                     f"{_triple(r['ts_ratio'], 2)} | {_triple(r['load_err'])} | {r['stop_contacts']} of "
                     f"{r['n_heldout']} | {r['diverged']} |")
    best = cheapest(rows)
    done = [r for r in rows if r["status"] == "ok"]
    lines.append("")
    if best is not None:
        lines.append(f"Cheapest cell with p95 steady error <= {TARGET:g} mm: PWM {best['t_pwm_ms']:g} ms, delay "
                     f"{best['delay_ms']:g} ms, Fs/Fc {best['fs_fc']:g} (p95 {best['steady'][1]:.3f} mm).")
    elif done:
        low = min(done, key=lambda r: r["steady"][1])
        lines.append(f"No cell reaches p95 steady error <= {TARGET:g} mm; the lowest p95 is {low['steady'][1]:.3f} mm "
                     f"(PWM {low['t_pwm_ms']:g} ms, delay {low['delay_ms']:g} ms, Fs/Fc {low['fs_fc']:g}).")
    if done:
        cpu = [r["tune_cpu_s"] for r in done]
        lines.append(f"Tuning per cell: {min(cpu):.0f}-{max(cpu):.0f} s CPU, "
                     f"{min(r['tune_wall_s'] for r in done):.0f}-{max(r['tune_wall_s'] for r in done):.0f} s wall.")
    (out / "map.md.tmp").write_text("\n".join(lines) + "\n")
    os.replace(out / "map.md.tmp", out / "map.md")
    _figure(out, rows, settings)


def _figure(out: Path, rows: Sequence[Mapping[str, Any]], settings: Mapping[str, Any]) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 5.5))
    delays = sorted({r["delay_ms"] for r in rows})
    ratios = sorted({r["fs_fc"] for r in rows})
    # colour: the friction ratio; line style and marker: the valve delay
    cmap = plt.get_cmap("viridis")
    colour = {f: cmap(i / max(1, len(ratios) - 1) * 0.9) for i, f in enumerate(ratios)}
    styles = ["-", "--", ":", "-."]
    marks = ["o", "s", "^", "D", "v"]
    for i, delay in enumerate(delays):
        for ratio in ratios:
            pts = sorted((r["t_pwm_ms"], r["steady"][1]) for r in rows
                         if r["status"] == "ok" and r["delay_ms"] == delay and r["fs_fc"] == ratio)
            if pts:
                x, y = zip(*pts)
                ax.plot(x, y, ls=styles[i % len(styles)], marker=marks[i % len(marks)], color=colour[ratio],
                        label=f"delay {delay:g} ms, Fs/Fc {ratio:g}")
    ax.axhline(TARGET, color="k", ls="--", lw=0.8, label=f"{TARGET:g} mm")
    ax.set(xlabel="PWM period (ms)", ylabel="p95 steady mean |e| (mm), held out", yscale="log", xscale="log",
           title=f"{LABELS.get(settings['family'], settings['family'])} re-tuned per cell "
                 f"({settings['particles']} x {settings['iterations']} PSO, {settings['tuning']['n']} tuning / "
                 f"{settings['heldout']['n']} held-out scenarios)")
    ticks = sorted({r["t_pwm_ms"] for r in rows})
    ax.set_xticks(ticks)
    ax.set_xticklabels([f"{t:g}" for t in ticks])
    ax.legend(fontsize=7, ncol=3)
    fig.tight_layout()
    fig.savefig(out / "map.png.tmp.png", dpi=90)
    plt.close(fig)
    os.replace(out / "map.png.tmp.png", out / "map.png")
