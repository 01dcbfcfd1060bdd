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


KEYS = {"text", "estimate", "ci_low", "ci_high", "n", "method", "status"}


def _findings(folder):
    """A small run's findings: objects with every key, all marked as a smoke run, no NaN."""
    text = (folder / "findings.json").read_text()
    data = json.loads(text)
    assert data["findings"] and data["metrics"] and data["question"]
    assert data["smoke"] is True and data["settings"].startswith("small (smoke test")
    for item in data["findings"]:
        assert KEYS <= set(item), item
        assert item["status"] != "ok" and "smoke run" in item["status"], item
        assert "not a result" in item["text"], item
    assert "nan" not in text.lower()
    for rel in (*data["figures"], *data["data"], *data["configs"]):
        assert (folder / rel).is_file(), rel
    return data


def _report(folder):
    from report_checks import check_report

    return check_report(build_report(folder))


def test_exp_report_small(tmp_path):
    from experiments import exp_report

    metrics = exp_report.run(tmp_path, small=True, workers=2)
    for name in ("yield_over_time.png", "event_timeline.png", "yield_curve.csv",
                 "seed0/run.gif", "seed0/events.csv", "seed0/species.csv"):
        assert (tmp_path / name).stat().st_size > 0, name
    assert metrics["seeds"] == 2
    _findings(tmp_path)
    parsed = _report(tmp_path)
    assert "yield_over_time.png" in parsed.images and "seed0/run.gif" in parsed.links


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
    assert {"nrmse", "nrmse_lo", "nrmse_hi", "t_half_ratio", "sd_ratio_at_half",
            "nrmse_floor", "nrmse_floor_lo", "nrmse_floor_hi", "role"} <= set(merit)
    assert set(merit["role"]) == {"test", "training"}
    assert merit[merit["role"] == "training"]["population"].str.endswith("(training runs)").all()
    assert (tmp_path / "models_4r_1p_training.png").exists()
    assert (tmp_path / "model.toml").exists()
    assert (tmp_path / "models_3r_1p.png").exists()
    assert (tmp_path / "models_4r_1p_a1.2.png").exists()
    local = pd.read_csv(tmp_path / "locality.csv")
    assert {"phase", "statistic", "estimate_a", "estimate_b", "agree"} <= set(local)
    assert len(local) > 0
    s_merit = pd.read_csv(tmp_path / "stochastic" / "merit.csv")
    assert set(s_merit["model"]) == {"phase", "phase_nominal"}
    assert set(s_merit["method"]) == {"ode", "ssa"}
    assert (tmp_path / "stochastic" / "model.toml").exists()
    for folder in (tmp_path, tmp_path / "stochastic"):
        hazard = pd.read_csv(folder / "partner_hazard.csv")
        assert {"bond", "age_low_s", "meetings", "exposure_pair_s", "hazard_per_s",
                "geometric_per_s"} <= set(hazard)
        assert "all" in set(hazard["bond"])
        assert set(hazard["bond"]) <= {"all", "1+2->5", "3+4->6", "5+6->7", "7+2->8"}
    quantities = {f.get("quantity") for f in json.loads(
        (tmp_path / "findings.json").read_text())["findings"]}
    assert {"pairing_factor", "contact_factor", "locality", "locality_stochastic",
            "nrmse_floor"} <= quantities
    assert (tmp_path / "stochastic" / "locality.csv").exists()
    for folder in (tmp_path, tmp_path / "stochastic"):
        gap = pd.read_csv(folder / "nominal_gap.csv")
        assert {"geometry only", "calibrated"} <= set(gap["variant"])
        assert set(gap["role"]) == {"test", "training"}
    assert {"nominal_gap_t_half_ratio", "failure_share"} <= quantities
    _nominal_gap_command(tmp_path)
    for folder in (tmp_path, tmp_path / "stochastic"):
        why = pd.read_csv(folder / "failures.csv")
        assert set(why["attempt"]) == {"pick_up", "pairing"}
        assert why.set_index(["attempt", "state", "cause"]).loc[("pick_up", "any", "any"),
                                                                "attempts"] > 0
    _findings(tmp_path)
    _report(tmp_path)


def _nominal_gap_command(folder):
    """The command on a finished (small) folder; with an input missing it writes nothing."""
    from experiments import nominal_gap

    assert nominal_gap.main([str(folder), "--workers", "2", "--bootstrap", "20"]) == 0
    gap = pd.read_csv(folder / "nominal_gap.csv")
    assert list(gap["variant"].unique()) == [v[0] for v in nominal_gap.variants()]
    planned = (folder / "nominal_gap.csv").read_bytes()
    (folder / "stochastic" / "model.toml").rename(folder / "stochastic" / "moved.toml")
    assert nominal_gap.main([str(folder), "--workers", "2", "--bootstrap", "20"]) == 2
    assert (folder / "nominal_gap.csv").read_bytes() == planned
    (folder / "stochastic" / "moved.toml").rename(folder / "stochastic" / "model.toml")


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


@pytest.mark.skipif(not HAS_STOCHASTIC, reason="needs the stochastic strategy")
def test_exp_scaleup_small(tmp_path):
    from experiments import exp_scaleup

    metrics = exp_scaleup.run(tmp_path, small=True, workers=2)
    assert metrics["populations"] == [4, 8]
    final = pd.read_csv(tmp_path / "final.csv")
    assert sorted(set(final["robots"])) == [4, 8]
    assert set(final["strategy"]) == {"planned", "stochastic"}
    assert {"mean", "sd", "q05", "q50", "q95", "n", "predicted_mean",
            "wall_s_per_sim_s_mean", "completion_time_median_s"} <= set(final)
    # constant density: robots per square metre the same at every population
    assert final["robots_per_m2"].max() == pytest.approx(final["robots_per_m2"].min(), rel=1e-9)
    assert final.set_index(["robots", "strategy"])["arena_radius_m"].loc[8].iloc[0] > \
        final.set_index(["robots", "strategy"])["arena_radius_m"].loc[4].iloc[0]
    prediction = pd.read_csv(tmp_path / "prediction.csv")
    assert set(prediction["strategy"]) == {"planned", "stochastic"}
    assert prediction["yield_mean"].between(0, 1).all()
    curves = pd.read_csv(tmp_path / "yield_curves.csv")
    assert {"robots", "strategy", "time_s", "mean", "sd", "q05", "q95"} <= set(curves)
    assert (tmp_path / "yield_vs_population.png").read_bytes().startswith(b"\x89PNG")
    data = _findings(tmp_path)
    assert {f["quantity"] for f in data["findings"]} >= {"final_yield_mean", "wall_s_per_sim_s"}
    _report(tmp_path)


def test_scaleup_full_setting_keeps_density_and_replicates():
    from experiments import exp_scaleup
    from experiments.exp_common import load_config

    config = load_config("scaleup")
    assert exp_scaleup.POPULATIONS[0] == 4 and exp_scaleup.POPULATIONS[-1] >= 256
    densities = [exp_scaleup.density(r) for r in exp_scaleup.POPULATIONS]
    assert max(densities) == pytest.approx(min(densities), rel=1e-9)
    for robots in exp_scaleup.POPULATIONS:
        sweep = exp_scaleup.population_config(config, robots)
        assert sweep["base"]["puzzles"] == robots // 4
        assert sweep["replicates"] >= (10 if robots >= 128 else 30)
