"""Sweep configs: parsing, the grid, seeds, and one-line errors for bad configs."""

from __future__ import annotations

import pytest

from experiments.errors import ConfigError
from experiments.sweep import build_tasks, run_sweep
from experiments.sweep_config import load_sweep_config

GOOD = """
kind = "python"
replicates = 2
seed = 3
[base]
target = "sweep_fixtures.toy_jobs:birth_curve"
[base.extra]
a = 1
[grid]
n = [2, 4]
rate = [0.1, 0.2, 0.3]
"""


def write(tmp_path, text):
    path = tmp_path / "c.toml"
    path.write_text(text)
    return path


def test_grid_is_cartesian_in_file_order_and_dotted_keys_nest(tmp_path):
    config = load_sweep_config(write(tmp_path, GOOD))
    assert config.points[:2] == [{"n": 2, "rate": 0.1}, {"n": 2, "rate": 0.2}]
    assert len(config.points) == 6 and config.n_runs == 12
    job = config.job({"extra.b": 2, "deep.x": 1})
    assert job["extra"] == {"a": 1, "b": 2} and job["deep"] == {"x": 1}
    assert config.base["extra"] == {"a": 1}


def test_no_grid_is_one_point(tmp_path):
    config = load_sweep_config(write(tmp_path, 'kind = "python"\nreplicates = 3\n'))
    assert config.points == [{}] and config.n_runs == 3


def test_fingerprint_changes_with_content_only(tmp_path):
    a = load_sweep_config(write(tmp_path, GOOD))
    b = load_sweep_config(write(tmp_path, GOOD.replace("seed = 3", "seed = 4")))
    assert a.fingerprint() != b.fingerprint()
    assert a.fingerprint() == load_sweep_config(write(tmp_path, GOOD)).fingerprint()


@pytest.mark.parametrize(("text", "needle"), [
    ('kind = "python"\nreplicate = 2\n', "unknown sweep key 'replicate'"),
    ('kind = "python"\n[grid]\n', "grid is empty"),
    ('kind = "python"\n[grid]\nn = []\n', "grid key 'n' is empty"),
    ('kind = "python"\nreplicates = 0\n', "replicates = 0"),
    ('kind = "python"\nreplicates = 1.5\n', "replicates = 1.5"),
    ('kind = "python"\nreplicates = true\n', "replicates = True"),
    ('kind = "python"\nseed = -1\n', "seed = -1"),
    ('kind = "chemistry"\n', "kind = 'chemistry'"),
    ('kind = "python"\nevents = "yes"\n', "events = 'yes'"),
    ('kind = "python"\n[grid]\nn = 3\n', "must be a list"),
    ('kind = "python"\n[grid]\nn = [1, 1]\n', "repeats a value"),
    ('kind = "python"\n[grid]\nn = [[1]]\n', "must be a number"),
    ('kind = "python"\nbase = 3\n', "base must be a table"),
    ("kind = = 1\n", "not valid TOML"),
])
def test_bad_configs_are_one_line_config_errors(tmp_path, text, needle):
    with pytest.raises(ConfigError) as info:
        load_sweep_config(write(tmp_path, text))
    assert needle in str(info.value)
    assert "\n" not in str(info.value)


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        load_sweep_config(tmp_path / "nope.toml")


@pytest.mark.parametrize(("base", "needle"), [
    ("", "needs base.target"),
    ('target = "no_such_module_x:f"', "cannot be imported"),
    ('target = "sweep_fixtures.toy_jobs"', "must be 'package.module:function'"),
    ('target = "sweep_fixtures.toy_jobs:birth_curve"\nseed = 1', "base.seed"),
])
def test_bad_python_jobs(tmp_path, base, needle):
    config = load_sweep_config(write(tmp_path, f'kind = "python"\n[base]\n{base}\n'))
    with pytest.raises(ConfigError, match=needle):
        build_tasks(config)


def test_bad_config_leaves_finished_results_alone(tmp_path):
    good = write(tmp_path, GOOD)
    out = tmp_path / "out"
    run_sweep(good, out, workers=1, progress=False)
    before = {p.name: p.stat().st_mtime_ns for p in out.rglob("*")}
    bad = tmp_path / "bad.toml"
    bad.write_text(GOOD.replace("replicates = 2", "replicates = 0"))
    with pytest.raises(ConfigError):
        run_sweep(bad, out, workers=1, progress=False)
    with pytest.raises(ConfigError, match="workers"):
        run_sweep(good, out, workers=0, progress=False)
    assert {p.name: p.stat().st_mtime_ns for p in out.rglob("*")} == before
