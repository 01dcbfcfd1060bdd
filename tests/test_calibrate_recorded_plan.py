"""`calibrate` reads the plan each run folder and sweep folder records (real runs)."""

import json

import pytest

from abm.results import run_scenario
from abm.scenario import Scenario
from experiments import plans_dir
from reactions.errors import ReactionsError
from reactions.phase_calibrate import read_runs
from reactions.phase_model import arena_radius_for, calibrate
from reactions.plan import load_plan, report_plan

CHAIN = plans_dir() / "chain3.toml"


def _run_folder(path, plan, seed=1):
    path.mkdir()
    sc = Scenario(robots=4, puzzles=1, plan=plan, seed=seed, duration_s=20.0)
    run_scenario(sc, path, plot=False)
    return path


@pytest.fixture(scope="module")
def folders(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    return {"chain": _run_folder(root / "chain", str(CHAIN)),
            "report": _run_folder(root / "report", None)}


def test_each_run_carries_the_plan_its_folder_records(folders):
    chain, report = read_runs([folders["chain"], folders["report"]], arena_radius_for)
    assert [b.equation for b in chain.plan.bonds] == ["a + b -> ab", "ab + c -> abc"]
    assert [b.equation for b in report.plan.bonds] == [b.equation for b in report_plan().bonds]


def test_calibrate_uses_the_runs_plan_and_refuses_another(folders):
    model = calibrate([folders["chain"]], bootstrap=5)
    assert list(model.plan.base_species) == ["a", "b", "c"]
    assert calibrate([folders["chain"]], load_plan(CHAIN), bootstrap=5).plan.base_species \
        == model.plan.base_species
    with pytest.raises(ReactionsError, match="not the one the runs used"):
        calibrate([folders["chain"]], report_plan(), bootstrap=5)
    with pytest.raises(ReactionsError, match="several plans"):
        calibrate([folders["chain"], folders["report"]], bootstrap=5)


def test_an_unreadable_recorded_plan_is_one_clear_error(folders, tmp_path):
    import shutil

    bad = tmp_path / "bad"
    shutil.copytree(folders["chain"], bad)
    summary = json.loads((bad / "summary.json").read_text())
    summary["scenario"]["plan"] = {"base": ["a"], "bonds": ["a + z -> az"]}
    (bad / "summary.json").write_text(json.dumps(summary))
    with pytest.raises(ReactionsError, match="the plan it records cannot be read"):
        read_runs([bad], arena_radius_for)


def test_a_sweep_gives_its_plan_file_relative_to_its_config(tmp_path):
    import shutil

    from experiments.sweep import run_sweep

    shutil.copy(CHAIN, tmp_path / "mine.toml")
    config = tmp_path / "sweep.toml"
    config.write_text('kind = "abm"\nreplicates = 1\nseed = 3\nevents = true\n'
                      '[base]\nplan = "mine.toml"\npuzzles = 1\nduration_s = 8.0\n'
                      'sample_interval_s = 2.0\n[grid]\nrobots = [4]\n')
    run_sweep(config, tmp_path / "out", workers=1, progress=False)
    (run,) = read_runs([tmp_path / "out"], arena_radius_for)
    assert list(run.plan.base_species) == ["a", "b", "c"]
    assert run.pieces == {"a": 1, "b": 1, "c": 1}
