"""Robot-simulation replicates: same rows with 1 and 2 workers; bad scenario keys."""

from __future__ import annotations

import pandas as pd
import pytest

pytest.importorskip("abm.engine.simulation")

from experiments.errors import ConfigError
from experiments.sweep import build_tasks, run_sweep
from experiments.sweep_config import load_sweep_config

SWEEP = """
kind = "abm"
replicates = 2
seed = 4
events = true
[base]
puzzles = 1
duration_s = 8.0
sample_interval_s = 2.0
[grid]
robots = [2, 4]
"""


def test_abm_sweep_same_rows_with_one_and_two_workers(tmp_path):
    config = tmp_path / "abm.toml"
    config.write_text(SWEEP)
    for workers in (1, 2):
        run_sweep(config, tmp_path / f"w{workers}", workers=workers, progress=False)
    rows = [pd.read_parquet(tmp_path / f"w{w}" / "replicates.parquet").drop(columns="wall_time_s")
            for w in (1, 2)]
    pd.testing.assert_frame_equal(rows[0], rows[1])
    assert (rows[0]["status"] == "ok").all() and list(rows[0]["robots"]) == [2, 2, 4, 4]
    for name in ("species.parquet", "events.parquet"):
        pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "w1" / name),
                                      pd.read_parquet(tmp_path / "w2" / name))
    species = pd.read_parquet(tmp_path / "w1" / "species.parquet")
    assert set(species["species"]) == {"1", "2", "3", "4", "5", "6", "7", "8"}


@pytest.mark.parametrize(("base", "needle"), [
    ("robots = 0", "robots"),
    ("colour = 'red'", "unknown scenario keys"),
    ("seed = 3", "base.seed"),
    ("strategy = 'random'", "strategy"),
])
def test_bad_scenarios_are_config_errors(tmp_path, base, needle):
    config = tmp_path / "bad.toml"
    config.write_text(f'kind = "abm"\n[base]\n{base}\n')
    with pytest.raises(ConfigError, match=needle) as info:
        build_tasks(load_sweep_config(config))
    assert "\n" not in str(info.value)
