"""tools/byte_compare.py: what it masks (source paths, the run's timings) and what it does not."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("byte_compare", ROOT / "tools" / "byte_compare.py")
assert _spec is not None and _spec.loader is not None
byte_compare = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(byte_compare)


def _tree(root: Path, pkg: str, number: float, wall: float) -> Path:
    (root / "reproduce" / "tables").mkdir(parents=True)
    (root / "reproduce" / "results.json").write_text(json.dumps(
        {"source": f"{pkg}/aiactl/experiments/paper/x.toml", "out": str(root / "reproduce"), "ess": number}))
    (root / "reproduce" / "run.json").write_text(json.dumps({"runtime_s": wall}))
    (root / "reproduce" / "tables" / "t.csv").write_text(f"ess\n{number!r}\n")
    (root / "sweeps" / "s").mkdir(parents=True)
    (root / "sweeps" / "s" / "summary.json").write_text(json.dumps({"engine": f"{wall} s", "p95": number}))
    (root / "sweeps" / "s" / "results.parquet").write_bytes(b"PAR1" + repr(number).encode())
    (root / "golden.h").write_text(f"/* {number!r} */\n")
    return root


def test_identical_up_to_paths_and_timings(tmp_path):
    a = _tree(tmp_path / "a", "/site-a", 0.1, 1.0)
    b = _tree(tmp_path / "b", "/elsewhere/site-b", 0.1, 7.5)
    assert byte_compare.compare(a, b) == []


def test_a_number_that_moves_in_its_last_digit_is_found(tmp_path):
    a = _tree(tmp_path / "a", "/site", 0.1, 1.0)
    b = _tree(tmp_path / "b", "/site", 0.1 + 2 ** -56, 1.0)
    assert byte_compare.compare(a, b) == [
        "differs: golden.h", "differs: reproduce/results.json", "differs: reproduce/tables/t.csv",
        "differs: sweeps/s/results.parquet", "differs: sweeps/s/summary.json"]
    (b / "golden.h").unlink()
    assert "only in A: golden.h" in byte_compare.compare(a, b)
