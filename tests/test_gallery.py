"""Every example of the gallery (examples/python/plot_*.py) runs, in fast mode.

``AIACTL_GALLERY_FAST=1`` shrinks the sizes (swarm, number of runs); the
examples assert what they show where a check is meaningful (the C loop of
plot_export_c_loop.py agrees with aiactl.simulate).  ``make docs`` runs them
at full size and renders their figures.
"""

from __future__ import annotations

import runpy
from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "python"
SCRIPTS = sorted(EXAMPLES.glob("plot_*.py"))


def test_gallery_is_not_empty() -> None:
    assert len(SCRIPTS) >= 7, [p.name for p in SCRIPTS]
    assert (EXAMPLES / "README.rst").is_file()  # sphinx-gallery needs the gallery header


@pytest.mark.parametrize("script", SCRIPTS, ids=[p.stem for p in SCRIPTS])
def test_example_runs(script: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                      capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setenv("AIACTL_GALLERY_FAST", "1")
    monkeypatch.setenv("TMPDIR", str(tmp_path))  # the examples write under tempfile.mkdtemp()
    monkeypatch.chdir(tmp_path)
    import tempfile
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    plt.close("all")
    runpy.run_path(str(script), run_name="__main__")
    figures = plt.get_fignums()
    plt.close("all")
    assert figures, f"{script.name} made no figure"
    assert capsys.readouterr().out.strip(), f"{script.name} printed nothing"
    assert not any(p.is_file() and p.parent == EXAMPLES and p.suffix != ".py" and p.name != "README.rst"
                   for p in EXAMPLES.iterdir()), "an example wrote into examples/python"


def test_examples_have_a_title_and_a_text() -> None:
    # sphinx-gallery needs a docstring with a title underlined by '='
    for script in SCRIPTS:
        doc = script.read_text().split('"""')[1].strip().splitlines()
        assert len(doc) >= 3 and set(doc[1]) == {"="} and len(doc[1]) >= len(doc[0]), script.name
