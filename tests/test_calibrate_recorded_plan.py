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


def _sweep(tmp_path, plan_lines, name="out"):
    from experiments.sweep import run_sweep

    config = tmp_path / f"{name}.toml"
    config.write_text('kind = "abm"\nreplicates = 1\nseed = 3\nevents = true\n'
                      '[base]\npuzzles = 1\nduration_s = 6.0\nsample_interval_s = 2.0\n'
                      + plan_lines + '[grid]\nrobots = [4]\n')
    run_sweep(config, tmp_path / name, workers=1, progress=False)
    return tmp_path / name


def test_a_grid_of_plans_is_read_per_run_and_refused_for_calibration(tmp_path):
    import shutil

    shutil.copy(CHAIN, tmp_path / "chain.toml")
    shutil.copy(plans_dir() / "twins.toml", tmp_path / "twins.toml")
    text = ('[grid]\nplan = ["chain.toml", "twins.toml"]\n')
    config = tmp_path / "grid.toml"
    config.write_text('kind = "abm"\nreplicates = 1\nseed = 3\nevents = true\n'
                      '[base]\npuzzles = 1\nduration_s = 6.0\nsample_interval_s = 2.0\n'
                      'robots = 4\n' + text)
    from experiments.sweep import run_sweep

    run_sweep(config, tmp_path / "grid", workers=1, progress=False)
    runs = read_runs([tmp_path / "grid"], arena_radius_for)
    assert sorted(tuple(r.plan.base_species) for r in runs) == sorted(
        [tuple(load_plan(CHAIN).base_species),
         tuple(load_plan(plans_dir() / "twins.toml").base_species)])
    assert {tuple(sorted(r.pieces)) for r in runs} == {
        tuple(sorted(r.plan.base_species)) for r in runs}
    with pytest.raises(ReactionsError, match="several plans"):
        calibrate([tmp_path / "grid"], bootstrap=5)


def test_a_sweep_keeps_its_plans_inlined_so_moving_the_file_changes_nothing(tmp_path):
    import shutil

    shutil.copy(CHAIN, tmp_path / "mine.toml")
    out = _sweep(tmp_path, 'plan = "mine.toml"\n')
    (tmp_path / "mine.toml").rename(tmp_path / "moved.toml")
    model = calibrate([out], bootstrap=5)  # read from sweep.json, not from the file
    assert list(model.plan.base_species) == ["a", "b", "c"]


def test_an_earlier_sweep_with_a_moved_plan_file_needs_the_plan_given(tmp_path):
    import shutil

    shutil.copy(CHAIN, tmp_path / "mine.toml")
    out = _sweep(tmp_path, 'plan = "mine.toml"\n')
    meta = json.loads((out / "sweep.json").read_text())
    del meta["plans"]  # as an earlier version wrote it
    (out / "sweep.json").write_text(json.dumps(meta))
    (tmp_path / "mine.toml").rename(tmp_path / "moved.toml")
    with pytest.raises(ReactionsError, match="valid: --plan FILE"):
        calibrate([out], bootstrap=5)
    model = calibrate([out], load_plan(tmp_path / "moved.toml"), bootstrap=5)
    assert list(model.plan.base_species) == ["a", "b", "c"]


def test_a_run_that_records_no_plan_must_fit_the_assumed_one(folders, tmp_path):
    import shutil

    old = tmp_path / "old"
    shutil.copytree(folders["chain"], old)
    summary = json.loads((old / "summary.json").read_text())
    del summary["scenario"]["plan"]  # as an earlier version wrote it
    (old / "summary.json").write_text(json.dumps(summary))
    with pytest.raises(ReactionsError, match="records no plan"):
        calibrate([old], bootstrap=5)  # read as the report's plan: pieces a, b, c do not fit
    assert list(calibrate([old], load_plan(CHAIN), bootstrap=5).plan.base_species) == [
        "a", "b", "c"]
