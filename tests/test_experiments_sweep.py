"""Sweeps: same rows whatever the workers, resumption, failing replicates, Dask."""

from __future__ import annotations

import shutil
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from experiments.errors import ConfigError
from experiments.sweep import run_sweep
from experiments.sweep_config import load_sweep_config

TOY = """
name = "toy"
kind = "python"
replicates = {replicates}
seed = 11
[base]
target = "sweep_fixtures.toy_jobs:birth_curve"
busy_s = {busy}
fail_above = 0.3
[grid]
rate = [0.05, 0.2, 0.5]
n = [4, 9]
"""


def write_toy(tmp_path: Path, replicates: int = 3, busy: float = 0.0) -> Path:
    path = tmp_path / "toy.toml"
    path.write_text(TOY.format(replicates=replicates, busy=busy))
    return path


def table(out: Path) -> pd.DataFrame:
    return pd.read_parquet(out / "replicates.parquet").drop(columns="wall_time_s")


def test_seeds_follow_seedsequence_spawn_in_canonical_order(tmp_path):
    config = load_sweep_config(write_toy(tmp_path))
    children = np.random.SeedSequence(11).spawn(config.n_runs)
    expected = [int(c.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1)) for c in children]
    assert config.seeds() == expected
    assert len(set(expected)) == config.n_runs


def test_rows_identical_with_one_two_workers_and_dask(tmp_path):
    config = write_toy(tmp_path)
    run_sweep(config, tmp_path / "w1", workers=1, progress=False)
    run_sweep(config, tmp_path / "w2", workers=2, progress=False)
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  protocol="tcp://", scheduler_port=0, host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        run_sweep(config, tmp_path / "dask", scheduler=cluster.scheduler_address,
                  progress=False)
    one = table(tmp_path / "w1")
    assert len(one) == 18
    assert list(one["run"]) == list(range(18))
    pd.testing.assert_frame_equal(one, table(tmp_path / "w2"))
    pd.testing.assert_frame_equal(one, table(tmp_path / "dask"))
    species = [pd.read_parquet(tmp_path / d / "species.parquet") for d in ("w1", "w2", "dask")]
    pd.testing.assert_frame_equal(species[0], species[1])
    pd.testing.assert_frame_equal(species[0], species[2])
    assert set(species[0].columns) >= {"run", "point", "replicate", "time_s", "species", "count"}


def test_raising_replicate_is_recorded_and_sweep_continues(tmp_path):
    summary = run_sweep(write_toy(tmp_path), tmp_path / "out", workers=1, progress=False)
    rows = table(tmp_path / "out")
    bad = rows[rows["rate"] > 0.3]
    assert summary["failed"] == len(bad) == 6
    assert (bad["status"] == "error").all()
    assert bad["error"].str.contains("RuntimeError: rate 0.5 above fail_above 0.3").all()
    good = rows[rows["rate"] <= 0.3]
    assert (good["status"] == "ok").all() and good["error"].isna().all()
    assert good["yield"].between(0, 1).all()


def test_resume_runs_only_missing_replicates(tmp_path):
    config = write_toy(tmp_path)
    out = tmp_path / "out"
    run_sweep(config, out, workers=1, progress=False)
    reference = table(out)
    for run in (0, 7, 17):
        shutil.rmtree(out / "parts" / f"r{run:07d}")
    summary = run_sweep(config, out, workers=2, progress=False)
    assert (summary["ran"], summary["skipped"]) == (3, 15)
    pd.testing.assert_frame_equal(reference, table(out))
    again = run_sweep(config, out, workers=1, progress=False)
    assert again["ran"] == 0


def test_retry_errors_reruns_failed(tmp_path):
    config = write_toy(tmp_path)
    out = tmp_path / "out"
    run_sweep(config, out, workers=1, progress=False)
    summary = run_sweep(config, out, workers=1, progress=False, retry_errors=True)
    assert summary["ran"] == 6


def test_unreachable_scheduler_is_one_line_config_error_and_keeps_results(tmp_path):
    config = write_toy(tmp_path)
    out = tmp_path / "out"
    run_sweep(config, out, workers=1, progress=False)
    before = sorted(p.name for p in (out / "parts").iterdir())
    start = time.monotonic()
    with pytest.raises(ConfigError, match="unreachable") as info:
        run_sweep(config, out, scheduler="tcp://127.0.0.1:9", progress=False)
    assert time.monotonic() - start < 30
    assert "\n" not in str(info.value)
    assert sorted(p.name for p in (out / "parts").iterdir()) == before
    assert len(table(out)) == 18


def test_out_dir_of_another_sweep_is_refused(tmp_path):
    config = write_toy(tmp_path)
    out = tmp_path / "out"
    run_sweep(config, out, workers=1, progress=False)
    (tmp_path / "other").mkdir()
    other = write_toy(tmp_path / "other", replicates=2)
    with pytest.raises(ConfigError, match="another config"):
        run_sweep(other, out, workers=1, progress=False)
    assert len(table(out)) == 18


def test_events_parquet_when_asked(tmp_path):
    path = tmp_path / "ev.toml"
    path.write_text(textwrap.dedent("""
        kind = "python"
        replicates = 2
        events = true
        [base]
        target = "sweep_fixtures.toy_jobs:birth_curve"
        [grid]
        n = [2, 3]
    """))
    run_sweep(path, tmp_path / "out", workers=1, progress=False)
    events = pd.read_parquet(tmp_path / "out" / "events.parquet")
    assert list(events.columns[:3]) == ["run", "point", "replicate"]
    assert sorted(events["run"].unique()) == [0, 1, 2, 3]


def test_module_entry_point_exit_codes(tmp_path):
    config = write_toy(tmp_path, replicates=1)
    ok = subprocess.run([sys.executable, "-m", "experiments.sweep", str(config),
                         str(tmp_path / "out"), "--workers", "1", "--no-progress"],
                        capture_output=True, text=True, timeout=120)
    assert ok.returncode == 0, ok.stderr
    bad = tmp_path / "bad.toml"
    bad.write_text("kind = 'python'\nreplicates = 0\n")
    res = subprocess.run([sys.executable, "-m", "experiments.sweep", str(bad),
                          str(tmp_path / "out2")], capture_output=True, text=True, timeout=120)
    assert res.returncode == 2
    assert res.stderr.strip().count("\n") == 0 and "replicates" in res.stderr
    assert not (tmp_path / "out2").exists()
