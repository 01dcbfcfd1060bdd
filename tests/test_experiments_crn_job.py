"""Reaction-network replicates: real SSA trajectories, conservation, bad jobs."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

pytest.importorskip("reactions.ssa")

from experiments.crn_job import run_crn_job
from experiments.errors import ConfigError
from experiments.sweep import build_tasks, run_sweep
from experiments.sweep_config import load_sweep_config

SWEEP = """
kind = "crn"
replicates = 2
seed = 1
events = true
[base]
network = "robot"
t_end = 300.0
points = 31
[grid]
robots = [4, 8]
puzzles = [1, 2]
"""


@pytest.mark.parametrize("network", ["planned", "stochastic", "robot"])
def test_replicate_conserves_pieces_and_is_seeded(network):
    job = {"network": network, "puzzles": 2, "t_end": 400.0, "points": 11}
    a = run_crn_job(job, 5, Path("."), events=True)
    b = run_crn_job(job, 5, Path("."), events=True)
    pd.testing.assert_frame_equal(a["species_table"], b["species_table"])
    species = a["species_table"].pivot(index="time_s", columns="species", values="count")
    content = {"1": 1, "2": 1, "3": 1, "4": 1, "5": 2, "6": 2, "7": 4, "8": 5}
    total = sum(species[s] * n for s, n in content.items())
    assert (total == 10).all()
    assert a["completed"] == species["8"].iloc[-1]
    assert a["yield"] == a["completed"] / 2
    if a["completed"]:
        assert 0 < a["completion_time_s"] <= 400.0
    assert set(a["events_table"].columns) == {"time_s", "kind", "reaction"}


def test_crn_sweep_same_rows_with_one_and_two_workers(tmp_path):
    config = tmp_path / "crn.toml"
    config.write_text(SWEEP)
    run_sweep(config, tmp_path / "a", workers=1, progress=False)
    run_sweep(config, tmp_path / "b", workers=2, progress=False)
    rows = [pd.read_parquet(tmp_path / d / "replicates.parquet").drop(columns="wall_time_s")
            for d in ("a", "b")]
    pd.testing.assert_frame_equal(rows[0], rows[1])
    assert (rows[0]["status"] == "ok").all() and len(rows[0]) == 8
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "a" / "events.parquet"),
                                  pd.read_parquet(tmp_path / "b" / "events.parquet"))


@pytest.mark.parametrize(("extra", "needle"), [
    ("colour = 1", "unknown crn job key 'colour'"),
    ('network = "nonsense"', "network = 'nonsense'"),
    ("t_end = -1.0", "t_end = -1.0"),
    ("points = 1", "points = 1"),
    ("rate = -1.0", "rate"),
])
def test_bad_crn_jobs_are_config_errors(tmp_path, extra, needle):
    config = tmp_path / "bad.toml"
    config.write_text(f'kind = "crn"\n[base]\n{extra}\n')
    with pytest.raises(ConfigError, match=needle) as info:
        build_tasks(load_sweep_config(config))
    assert "\n" not in str(info.value)


def test_a_network_whose_pieces_allow_no_product_has_no_yield(tmp_path):
    net = tmp_path / "net.toml"
    net.write_text('[initial]\nA = 10\n[[reactions]]\nequation = "A -> B"\nrate = 0.5\n')
    row = run_crn_job({"network": str(net), "t_end": 10.0, "points": 3}, 1, tmp_path)
    assert row["possible"] == 0 and row["completed"] == 0
    assert row["yield"] is None  # 0 of 0: not a yield of 0
