"""Every experiment's small setting runs headless and writes its data and figures."""

from __future__ import annotations

import importlib
import json

import pandas as pd
import pytest

from experiments.errors import ConfigError
from experiments.report import build_report

pytest.importorskip("abm.engine.simulation")

from experiments.abm_job import stochastic_available

HAS_STOCHASTIC = stochastic_available()


def _findings(folder):
    data = json.loads((folder / "findings.json").read_text())
    assert data["findings"] and data["metrics"]
    return data


def test_exp_report_small(tmp_path):
    from experiments import exp_report

    metrics = exp_report.run(tmp_path, small=True, workers=2)
    for name in ("yield_over_time.png", "event_timeline.png", "yield_curve.csv",
                 "seed0/run.gif", "seed0/events.csv", "seed0/species.csv"):
        assert (tmp_path / name).stat().st_size > 0, name
    assert metrics["seeds"] == 2
    _findings(tmp_path)
    page = build_report(tmp_path).read_text()
    assert "data:image/png;base64," in page and "data:image/gif;base64," in page
    assert "http://" not in page and "https://" not in page


def test_exp_populations_small(tmp_path):
    from experiments import exp_populations

    exp_populations.run(tmp_path, small=True, workers=2)
    final = pd.read_csv(tmp_path / "final_yield.csv")
    assert sorted(final["robots"]) == [2, 4]
    assert {"mean", "sd", "q05", "q95"} <= set(final.columns)
    assert (tmp_path / "final_yield_vs_robots.png").exists()
    assert (tmp_path / "yield_curves_1_puzzles.png").exists()
    _findings(tmp_path)


def test_exp_models_small(tmp_path):
    from experiments import exp_models

    exp_models.run(tmp_path, small=True, workers=2)
    merit = pd.read_csv(tmp_path / "merit.csv")
    assert set(merit["model"]) == {"phase", "phase_nominal", "lumped"}
    assert set(merit["method"]) == {"ode", "ssa", "lna"}
    assert {"nrmse", "nrmse_lo", "nrmse_hi", "t_half_ratio", "sd_ratio_at_half"} <= set(merit)
    assert (tmp_path / "model.toml").exists()
    assert (tmp_path / "models_3r_1p.png").exists()
    assert (tmp_path / "models_4r_1p_a1.2.png").exists()
    _findings(tmp_path)


@pytest.mark.parametrize("module", ["exp_strategies", "exp_optimise"])
def test_stochastic_experiments_small_or_clear_error(tmp_path, module):
    mod = importlib.import_module(f"experiments.{module}")
    if not HAS_STOCHASTIC:
        with pytest.raises(ConfigError, match="stochastic") as info:
            mod.run(tmp_path, small=True, workers=2)
        assert "\n" not in str(info.value)
        return
    mod.run(tmp_path, small=True, workers=2)
    _findings(tmp_path)
    assert list(tmp_path.glob("*.png"))
