"""``aiactl reproduce``: claims that hold by construction, the quick pipeline, the report."""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
import scipy.signal

from aiactl.controllers import AIA, NonlinearAIA, PI
from aiactl.errors import ConfigError
from aiactl.experiment import experiments_dir, load_experiment, run_experiment
from aiactl.report.doc import fmt
from aiactl.paper.verdicts import verdict_of
from aiactl.simulate import simulate_batch

PAPER_DIR = experiments_dir()
SETTINGS = ("paper", "hardware")


def _traces_equal(a, b, i, j):
    from aiactl.simulate import FLAGS
    same = all(np.array_equal(a.traces[k][i], b.traces[k][j], equal_nan=True)
               for k in ("y", "ym", "u", "kp", "ki", "kd", "eta", "i_term"))
    # flags too, except eta_clipped, which only reports that |e| > e_max in eta(e)
    mask = ~np.uint32(FLAGS["eta_clipped"])
    return same and np.array_equal(a.traces["flags"][i] & mask, b.traces["flags"][j] & mask)


@pytest.mark.parametrize("name", ["table1-paper.toml", "table1-hardware.toml"])
def test_by_construction_nonlinear_kn0_is_eta1_and_eta0_is_pi(name):
    exp = load_experiment(PAPER_DIR / name)
    nl = exp.entry("NonL AIA PI").config
    one = exp.entry("AIA PI, η = 1").config
    pi = exp.entry("PI").config
    # same fields as the PI (limits, anti-windup), adaptation switched off by eta = 0
    aia0 = AIA(**{f.name: getattr(pi, f.name) for f in dataclasses.fields(pi)}, eta=0.0)
    cfgs = [nl.replace(k_n=0.0), one, aia0, pi]
    b = simulate_batch(exp.plant, cfgs, exp.reference, 2.0, exp.dt, sensor=exp.sensor, traces=True)
    assert _traces_equal(b, b, 0, 1), "NonlinearAIA(k_n = 0) differs from AIA(eta = 1)"
    assert _traces_equal(b, b, 2, 3), "AIA(eta = 0) differs from PI"


def test_pi_overshoot_matches_exact_linear_closed_loop():
    exp = load_experiment(PAPER_DIR / "table1-paper.toml").with_quick()
    res = run_experiment(exp, sensitivity=False, grid=False)
    pi = exp.entry("PI").config
    G = exp.plant
    num = np.polymul([pi.kp, pi.ki], G.num)
    den = np.polyadd(np.polymul([1.0, 0.0], G.den), num)
    t = np.linspace(0.0, 2.0, 200001)
    _, y = scipy.signal.step(scipy.signal.TransferFunction(num, den), T=t)
    os_exact = 100.0 * (y.max() - 1.0)
    assert os_exact == pytest.approx(6.61, abs=0.01)
    assert abs(res.row("PI").os - os_exact) < 0.05
    # the paper's 6.6 % and our row agree
    assert abs(res.row("PI").os - 6.6) < 0.05


def test_verdict_rule():
    assert verdict_of(3, 3) == "reproduced"
    assert verdict_of(2, 4) == "partly"
    assert verdict_of(1, 4) == "not reproduced"
    assert verdict_of(0, 0) == "n/a"


def _md_table(md: str, title_start: str) -> list[list[str]]:
    """Body rows of the first Markdown table after a bold title starting with title_start."""
    i = md.index(f"**{title_start}")
    lines = md[i:].splitlines()[2:]
    rows = []
    for ln in lines[2:]:
        if not ln.startswith("|"):
            break
        rows.append([c.strip().replace("\\|", "|") for c in ln.strip("|").split(" | ")])
    return rows


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    from aiactl.paper.reproduce import reproduce
    out = tmp_path_factory.mktemp("rep") / "results"
    rr = reproduce(settings=SETTINGS, out=out, quick=True, table3=False, command="aiactl reproduce --quick")
    return out, rr


def test_quick_pipeline_writes_every_table_figure_and_report(quick_run):
    out, rr = quick_run
    assert rr.failures == ()
    for f in ("report.md", "report.html", "results.json", "run.json", ".aiactl-results", "tables/summary.csv"):
        assert (out / f).is_file(), f
    for s in SETTINGS:
        for t in ("table1", "table1_indices", "table2", "verdicts", "sensitivity", "robustness", "grid",
                  "grid_itae_ratio", "sens_horizon_ess_ess", "sens_settle_band_ts", "sens_dt_os",
                  "sens_reading_os", "sens_clip_os"):
            assert (out / "tables" / s / f"{t}.csv").is_file(), (s, t)
            assert (out / "tables" / s / f"{t}.json").is_file(), (s, t)
        for fig in ("fig6_output", "fig7_error", "fig8_indices", "gains", "control", "grid"):
            for ext in ("png", "svg"):
                p = out / "figures" / s / f"{fig}.{ext}"
                assert p.is_file() and p.stat().st_size > 1000, p
        traces = sorted((out / "traces" / s).glob("*.csv"))
        assert len(traces) == 7
        head = traces[0].read_text().splitlines()[0]
        assert head == "t,r,y,ym,u,e,kp,ki,kd,eta,i_term,flags"
    html = (out / "report.html").read_text()
    assert html.count("data:image/png;base64,") >= 12
    assert 'src="figures/' not in html and "<script" not in html
    md = (out / "report.md").read_text()
    assert "aiactl reproduce --quick" in md and "0.1" in md
    assert list(out.parent.glob(".results.*")) == []  # no staging left behind


def test_defect4_reproduce_folder_modes_and_versions(quick_run):
    """Issue 11: one mode for every file (0666 less the umask), run.json records the set-up's versions."""
    import os
    import stat
    out, _ = quick_run
    umask = os.umask(0o022)
    os.umask(umask)
    modes = {stat.S_IMODE(p.stat().st_mode) for p in out.rglob("*") if p.is_file()}
    assert modes == {0o666 & ~umask}
    v = json.loads((out / "run.json").read_text())["versions"]
    for lib in ("numpy", "scipy", "matplotlib", "cffi", "pyarrow", "c_compiler"):
        assert v[lib], lib
    assert list(out.parent.glob(f".{out.name}.*")) == []  # no staging folder, no lock file


def test_report_numbers_equal_json(quick_run):
    out, _ = quick_run
    md = (out / "report.md").read_text()
    doc = json.loads((out / "results.json").read_text())
    for name, s in (("table1-paper", "paper"), ("table1-hardware", "hardware")):
        t1 = doc["settings"][name]["tables"]["table1"]
        keys = [c["key"] for c in t1["columns"]]
        md_rows = _md_table(md, f"Table 1 ({s})")
        assert len(md_rows) == len(t1["rows"])
        for mrow, jrow in zip(md_rows, t1["rows"]):
            assert mrow == [fmt(jrow[k]) for k in keys]
        t2 = doc["settings"][name]["tables"]["table2"]
        for mrow, jrow in zip(_md_table(md, f"Table 2 ({s})"), t2["rows"]):
            assert mrow == [fmt(jrow[c["key"]]) for c in t2["columns"]]
        # the CSV carries the same numbers at full precision
        rows = list(csv.DictReader(io.StringIO((out / "tables" / s / "table1.csv").read_text())))
        ess = [float(x["ess"]) for x in rows]
        assert ess == pytest.approx([r["ess"] for r in t1["rows"]], rel=0, abs=0)


def test_verdicts_are_computed_not_fixed(quick_run):
    out, rr = quick_run
    doc = json.loads((out / "results.json").read_text())
    paper_v = {v["key"]: v for v in doc["settings"]["table1-paper"]["verdicts"]}
    assert {"table1_values", "aia_beats_pi_pid", "larger_eta_better", "nonl_matches_eta1",
            "nonl_beats_fixed", "nonl_best_indices", "table2"} <= set(paper_v)
    for v in paper_v.values():
        h, t = v["holds"], v["total"]
        assert v["verdict"] == verdict_of(h, t) or v["key"] == "table2"
    # the nonlinear gain is never slower than eta = 1 (eta(e) >= 1): holds by construction
    assert paper_v["nonl_beats_fixed"]["verdict"] == "reproduced"


def test_rerun_gives_identical_numbers(quick_run, tmp_path):
    from aiactl.paper.reproduce import reproduce
    out, _ = quick_run
    out2 = tmp_path / "again"
    reproduce(settings=SETTINGS, out=out2, quick=True, table3=False, command="aiactl reproduce --quick")
    assert (out2 / "results.json").read_bytes() == (out / "results.json").read_bytes()
    for s in SETTINGS:
        for p in (out / "traces" / s).glob("*.csv"):
            assert (out2 / "traces" / s / p.name).read_bytes() == p.read_bytes()
    # an earlier results folder is replaced in place
    reproduce(settings=("hardware",), out=out2, quick=True, grid=False, sensitivity=False, table3=False)
    assert not (out2 / "tables" / "paper").exists()


def test_refuses_foreign_folder(tmp_path):
    from aiactl.paper.reproduce import reproduce
    (tmp_path / "mine.txt").write_text("keep me")
    with pytest.raises(ConfigError, match="not written by aiactl"):
        reproduce(settings=("hardware",), out=tmp_path, quick=True, grid=False, sensitivity=False, table3=False)
    assert (tmp_path / "mine.txt").read_text() == "keep me"


def test_table3_hook_rows_reach_the_report(tmp_path, monkeypatch):
    import aiactl.paper.reproduce as rp
    exps = tmp_path / "exps"
    exps.mkdir()
    shutil.copy(PAPER_DIR / "table1-hardware.toml", exps)
    calls = []

    def fake_table3(experiment, *, quick):
        calls.append((experiment.name, quick))
        return [{"label": "PSO PI", "ts": 1.0, "os": 20.0, "ess": 0.00023, "params": "kp=1"},
                {"label": "PSO AIA", "ts": 0.3, "os": 0.5, "ess": 0.01433}]

    monkeypatch.setattr(rp, "table3_rows", fake_table3)
    out = tmp_path / "out"
    rp.reproduce(settings=("hardware",), experiments=exps, out=out, quick=True, grid=False)
    assert calls == [("table1-hardware", True)]
    assert (out / "tables" / "hardware" / "table3.csv").is_file()
    doc = json.loads((out / "results.json").read_text())
    keys = {v["key"] for v in doc["settings"]["table1-hardware"]["verdicts"]}
    assert {"table3_pso_pi", "table3_pso_aia"} <= keys


def test_bad_physics_plant_is_an_error_and_writes_nothing(tmp_path):
    import aiactl.paper.reproduce as rp
    exps = tmp_path / "exps"
    exps.mkdir()
    shutil.copy(PAPER_DIR / "table1-hardware.toml", exps)
    text = (PAPER_DIR / "table1-physics.toml").read_text().replace('preset = "default"', 'preset = "not-a-preset"')
    (exps / "table1-physics.toml").write_text(text)
    out = tmp_path / "out"
    with pytest.raises(ConfigError, match=r"table1-physics.toml:\d+: \[plant\].*preset"):
        rp.reproduce(settings=("hardware", "physics"), experiments=exps, out=out, quick=True, grid=False)
    assert not out.exists()


def test_cli_reproduce_quick(tmp_path, capsys):
    from aiactl.cli import main
    out = tmp_path / "cli"
    rc = main(["reproduce", "--quick", "--no-grid", "--no-table3", "--settings", "paper", "--out", str(out),
               "--verbose"])
    assert rc == 0
    text = capsys.readouterr().out
    assert "Ess paper" in text and "finished in" in text and ("[partly]" in text or "[reproduced]" in text)
    # without --verbose: a short summary (the question, the verdicts), warnings grouped by kind
    rc = main(["reproduce", "--quick", "--no-grid", "--no-sensitivity", "--no-table3", "--settings", "paper",
               "--out", str(out)])
    cap = capsys.readouterr()
    assert rc == 0 and "The question." in cap.out and "Which of the paper's claims survive" in cap.out
    assert len(cap.out.splitlines()) <= 30, cap.out
    warned = [ln for ln in cap.err.splitlines() if "warning" in ln]
    assert all(not ln.startswith("aiactl reproduce: warning (") for ln in warned), cap.err
    assert main(["reproduce", "--settings", "lab", "--out", str(out)]) == 2
    rc = main(["reproduce", "--quick", "--no-grid", "--no-sensitivity", "--no-table3", "--settings", "hardware", "--json",
               "--out", str(out)])
    assert rc == 0
    doc = json.loads(capsys.readouterr().out)
    assert "table1-hardware" in doc["settings"] and doc["run"]["aiactl_version"]


def test_installed_table3_hook_integrates(tmp_path):
    """The real tuning helper returns rows the report can use (quick, hardware)."""
    from aiactl.paper.reproduce import reproduce
    out = tmp_path / "t3"
    rr = reproduce(settings=("hardware",), out=out, quick=True, grid=False, sensitivity=False)
    assert rr.failures == ()
    rows = rr.table3["table1-hardware"]
    assert {r["label"] for r in rows} == {"PSO PI", "PSO PID", "PSO AIA"}
    assert all(isinstance(r["os"], float) for r in rows)
    assert (out / "tables" / "hardware" / "table3.csv").is_file()


# ---- regressions found in review (formerly tests/test_review_fixes.py)

def test_a_tie_is_not_the_lowest():
    from aiactl.paper.verdicts import Roles, _c4, _c5
    ro = Roles(pi="PI", pid=None, fixed=((1.0, "AIA"),), nonlinear="NonL")
    row = {"ess": 0.1, "iae": 2.0, "itae": 3.0, "ts": 1.0, "os": 0.5, "_state": "ok"}
    v = {"PI": {**row, "ess": 0.2, "iae": 3.0, "itae": 4.0}, "AIA": dict(row), "NonL": dict(row)}
    holds, total, _ = _c5(v, ro)[:3]
    assert total == 6 and holds == 3   # strictly below PI, tied with AIA
    holds4, total4, _ = _c4(v, ro)[:3]
    assert holds4 == total4 == 3       # "at least as good" accepts the tie


def test_drift_setting_adds_its_section_figure_and_text(tmp_path, capsys):
    """--settings hardware,drift: the drift study's table, figure and findings are in the report and the
    terminal text; results.json (the paper's tables) is the same as without it."""
    from aiactl.cli import main
    common = ["reproduce", "--quick", "--no-grid", "--no-sensitivity", "--no-table3", "--out"]
    assert main(common + [str(tmp_path / "d"), "--settings", "hardware,drift", "--verbose"]) == 0
    text = capsys.readouterr().out
    assert "== drift ==" in text and "NonL AIA PI, leakage" in text
    md = (tmp_path / "d" / "report.md").read_text()
    assert "## Drift: adaptive gains over a long hold" in md and "figures/drift/gains.png" in md
    assert (tmp_path / "d" / "figures" / "drift" / "gains.png").read_bytes().startswith(b"\x89PNG")
    assert main(common + [str(tmp_path / "n"), "--settings", "hardware"]) == 0
    a, b = (json.loads((tmp_path / x / "results.json").read_text()) for x in ("d", "n"))
    assert a["settings"] == b["settings"]
    assert main(common + [str(tmp_path / "e"), "--settings", "drift"]) == 2   # needs an experiment setting


# ----------------------------------------------------------------------------- the report's first screen

_PROBE = """<script>
window.addEventListener('load', () => {
  const bottom = el => el ? Math.round(el.getBoundingClientRect().bottom) : -1;
  const ps = [...document.querySelectorAll('p')];
  const r = {h: window.innerHeight,
             question: bottom(ps.find(p => p.textContent.startsWith('The question.'))),
             recommended: bottom(ps.find(p => p.textContent.startsWith('Recommended controller'))),
             verdicts: bottom(document.querySelector('table')),
             caption: (document.querySelector('table caption') || {}).textContent || '',
             rawTables: [...document.querySelectorAll('pre')].filter(p => p.textContent.includes('|---')).length,
             emptySvg: [...document.querySelectorAll('figcaption')].filter(f => /SVG: \\)/.test(f.textContent)).length};
  document.body.setAttribute('data-probe', JSON.stringify(r));
});
</script>"""


def test_report_first_screen_in_headless_chromium(quick_run, tmp_path, chromium):
    """In a real browser (1280 x 800): the question, the recommended controller and the claims x settings
    table all end within the first screen; no table is shown as raw Markdown, no figure caption is empty."""
    import html as _html
    import json as _json
    import subprocess
    exe = chromium  # tests/conftest.py: installed when missing and root, failed on CI
    out, _ = quick_run
    page = tmp_path / "report.html"
    page.write_text((out / "report.html").read_text(encoding="utf-8").replace("</body>", _PROBE + "</body>"),
                    encoding="utf-8")
    proc = subprocess.run([exe, "--headless", "--no-sandbox", "--disable-gpu", "--window-size=1280,800",
                           "--virtual-time-budget=5000", "--dump-dom", page.as_uri()],
                          capture_output=True, text=True, timeout=120)
    m = re.search(r'data-probe="([^"]*)"', proc.stdout)
    assert m, proc.stderr[-2000:]
    r = _json.loads(_html.unescape(m.group(1)))
    assert 0 < r["question"] < r["recommended"] < r["verdicts"] <= r["h"], r
    assert r["caption"] == "Which of the paper's claims survive in each setting", r
    assert r["rawTables"] == 0 and r["emptySvg"] == 0, r


def test_headline_names_the_recommended_controller_with_held_out_figures():
    from aiactl.paper.reproduce import headline_blocks
    from aiactl.tune import physics
    st = {k: {"p50": 0.01, "p95": 0.02} for k in ("hunt_mean_abs_e", "hunt_pp", "overshoot", "settle_ratio")}
    st["diverged"] = {"count": 0}
    # the whole stroke ran: the recommended controller (the landing law) with its whole-stroke figures
    sst = {k: {"p50": 0.1, "p95": 0.4, "max": 0.9} for k in ("hunt_mean_abs_e", "hunt_pp", "overshoot_excess",
                                                           "load_err")}
    sst["stop_contact"], sst["diverged"] = {"count": 5}, {"count": 0}
    js = {"stats": {"positioning": st}, "stroke": {"n": 128, "stats": {physics.STROKE_RECOMMENDED: sst}}}
    text = headline_blocks(js, 64)[1].text
    assert f"Recommended controller: {physics.LABELS[physics.STROKE_RECOMMENDED]}" in text
    assert "128 whole-stroke held-out scenarios" in text and "0.100 / 0.400 / 0.900 mm" in text
    assert "5 of 128 runs touch an end stop" in text and "0 diverged" in text
    # only the set-point evaluation ran: its figures, named as the positioning PID's, not as the recommendation's
    text = headline_blocks({"stats": {"positioning": st}}, 64)[1].text
    assert "Recommended controller:** the landing law" in text and "64 held-out scenarios" in text
    assert "positioning PID tuned on set-point steps" in text
    assert "0.0100 / 0.0200 mm" in text and "0 diverged" in text
