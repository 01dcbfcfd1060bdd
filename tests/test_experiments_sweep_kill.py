"""A sweep killed with SIGKILL at three random moments and resumed loses nothing."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from experiments.sweep import run_sweep

CONFIG = """
name = "kill"
kind = "python"
replicates = 8
seed = 5
[base]
target = "sweep_fixtures.toy_jobs:birth_curve"
busy_s = 0.06
[grid]
rate = [0.05, 0.1, 0.2]
n = [3, 6]
"""


def _command(config: Path, out: Path) -> list[str]:
    return [sys.executable, "-m", "experiments.sweep", str(config), str(out),
            "--workers", "2", "--no-progress"]


def _parts(out: Path) -> int:
    parts = out / "parts"
    return sum(1 for p in parts.iterdir() if p.name.startswith("r")) if parts.is_dir() else 0


def test_sigkill_three_times_then_resume_gives_the_uninterrupted_rows(tmp_path):
    config = tmp_path / "kill.toml"
    config.write_text(CONFIG)
    out = tmp_path / "killed"
    rng = np.random.default_rng(20261213)
    counts = []
    for _ in range(3):
        # Each run is killed at a random moment once it has started working.
        before = _parts(out)
        proc = subprocess.Popen(_command(config, out), start_new_session=True,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + 60
        while _parts(out) == before and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.02)
        time.sleep(float(rng.uniform(0.0, 0.4)))
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
        counts.append(_parts(out))
    print("parts after each kill:", counts)
    assert counts[-1] < 48, "the sweep finished before the last kill: make replicates slower"
    done = subprocess.run(_command(config, out), capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    reference = tmp_path / "reference"
    run_sweep(config, reference, workers=1, progress=False)
    killed = pd.read_parquet(out / "replicates.parquet").drop(columns="wall_time_s")
    clean = pd.read_parquet(reference / "replicates.parquet").drop(columns="wall_time_s")
    assert len(killed) == 48 and killed["run"].is_unique
    pd.testing.assert_frame_equal(killed, clean)
    pd.testing.assert_frame_equal(pd.read_parquet(out / "species.parquet"),
                                  pd.read_parquet(reference / "species.parquet"))
    assert not list((out / "parts").glob(".tmp-*"))
