"""The paper's identification pipeline as a plant kind, and the 'identified' reproduction setting."""

from __future__ import annotations

import numpy as np
import pytest

from _clean_output import no_library_warnings  # noqa: F401  (autouse: no numpy/scipy warning escapes)
from aiactl import ipa_paper, plant_from_toml
from aiactl.errors import ConfigError
from aiactl.experiment import experiments_dir, load_experiment


def test_identified_plant_recovers_a_linear_source():
    G = ipa_paper()
    p = plant_from_toml({"kind": "identified", "source": {"kind": "preset", "preset": "ipa-paper"},
                         "signal": "prbs", "amplitude": 1.0, "samples": 4000, "dt": 0.01, "n_est": 2400})
    np.testing.assert_allclose(np.sort(p.poles().real), np.sort(G.poles().real), rtol=1e-4)
    assert p.dc_gain() == pytest.approx(G.dc_gain(), rel=1e-5)
    assert "identified from ipa-paper" in p.name


def test_identified_physics_plant_resembles_the_paper_model():
    exp = load_experiment(experiments_dir() / "table1-identified.toml")
    p = exp.plant
    assert p.order == 3
    assert np.all(p.poles().real < 0)
    # a step into the end stop: 'DC gain' = stroke / step, the paper's order of magnitude
    assert p.dc_gain() == pytest.approx(200.0 / 62.0, rel=0.1)


def test_identified_plant_errors_name_the_key():
    with pytest.raises(ConfigError, match="needs a 'source'"):
        plant_from_toml({"kind": "identified"})
    with pytest.raises(ConfigError, match="unknown key"):
        plant_from_toml({"kind": "identified", "source": {"kind": "preset", "preset": "ipa-paper"}, "order": 3})
    with pytest.raises(ConfigError, match="samples must be an integer"):
        plant_from_toml({"kind": "identified", "source": {"kind": "preset", "preset": "ipa-paper"}, "samples": 2.5})
