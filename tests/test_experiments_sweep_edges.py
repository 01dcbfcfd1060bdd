"""Sweep edges through the command line: the closing line, --retry-errors,
damaged parts found on resume, malformed scheduler addresses."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from experiments.cli import main
from experiments.store import SweepStore
from experiments.sweep_config import load_sweep_config

TOY = """
name = "edges"
kind = "python"
replicates = 3
seed = 11
[base]
target = "sweep_fixtures.toy_jobs:birth_curve"
fail_above = 0.3
[grid]
rate = [0.05, 0.2, 0.5]
n = [4, 9]
"""


def _sweep(capsys, *argv: str) -> tuple[int, str, str]:
    status = main(["sweep", *argv, "--workers", "1", "--quiet"])
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def _table(out) -> pd.DataFrame:
    return pd.read_parquet(out / "replicates.parquet").drop(columns="wall_time_s")


def test_closing_line_and_retry_errors(tmp_path, capsys):
    config = tmp_path / "toy.toml"
    config.write_text(TOY)
    out = tmp_path / "out"
    status, stdout, err = _sweep(capsys, str(config), "--out", str(out))
    assert status == 0 and err == ""
    assert "sweep edges: 18 runs, 12 ok, 6 failed (18 run now, 0 already done)" in stdout
    status, stdout, _ = _sweep(capsys, str(config), "--out", str(out))
    assert "18 runs, 12 ok, 6 failed (0 run now, 18 already done)" in stdout
    status, stdout, _ = _sweep(capsys, str(config), "--out", str(out), "--retry-errors")
    assert status == 0
    assert "18 runs, 12 ok, 6 failed (6 run now, 12 already done)" in stdout


def test_damaged_parts_are_reported_and_recomputed(tmp_path, capsys):
    config = tmp_path / "toy.toml"
    config.write_text(TOY)
    out = tmp_path / "out"
    assert _sweep(capsys, str(config), "--out", str(out))[0] == 0
    reference = _table(out)
    reference_species = pd.read_parquet(out / "species.parquet")
    parts = out / "parts"
    (parts / "r0000001" / "row.json").write_bytes(b"\x00\xffnot json")
    species = parts / "r0000002" / "species.parquet"
    species.write_bytes(species.read_bytes()[:40])
    (parts / "r0000003" / "species.parquet").unlink()
    (parts / "r0000004" / "row.json").write_text('{"run": 4}')
    store = SweepStore(out, load_sweep_config(config))
    assert store.part_problem(0) is None
    assert "row.json" in store.part_problem(1)
    assert "species.parquet" in store.part_problem(2)
    status, stdout, err = _sweep(capsys, str(config), "--out", str(out))
    assert status == 0, err
    assert "4 corrupted part(s) recomputed" in stdout and "r0000002" in stdout
    assert "(4 run now, 14 already done" in stdout
    pd.testing.assert_frame_equal(_table(out), reference)
    pd.testing.assert_frame_equal(pd.read_parquet(out / "species.parquet"), reference_species)


@pytest.mark.parametrize("address", ["127.0.0.1:8786", "tcp://127.0.0.1", "tcp//x:1",
                                     "tcp://127.0.0.1:0", "inproc://x", "tcp://a b:1"])
def test_malformed_scheduler_address_is_one_line_within_a_second(tmp_path, capsys, address):
    config = tmp_path / "toy.toml"
    config.write_text(TOY)
    start = time.monotonic()
    status, _, err = _sweep(capsys, str(config), "--out", str(tmp_path / "out"),
                            "--scheduler", address)
    assert time.monotonic() - start < 1.0
    assert status == 2
    assert err.count("\n") == 1 and address in err and "tcp://HOST:PORT" in err
    assert not (tmp_path / "out").exists()


EXE = str(Path(sys.executable).with_name("swarm-assembly"))


def test_stderr_of_a_run_holds_nothing_from_pybullet(tmp_path):
    run = subprocess.run([EXE, "run", "--duration", "1", "--quiet", "--no-plot", "--out",
                          str(tmp_path / "run")], capture_output=True, text=True, timeout=120,
                         check=False)
    assert run.returncode == 0 and run.stderr == "", run.stderr


@pytest.mark.slow
def test_stderr_of_an_abm_sweep_on_a_pool_holds_nothing(tmp_path):
    config = tmp_path / "abm.toml"
    config.write_text('kind = "abm"\nreplicates = 2\n[base]\nduration_s = 1.0\n')
    sweep = subprocess.run([EXE, "sweep", str(config), "--out", str(tmp_path / "sweep"),
                            "--workers", "2", "--quiet"], capture_output=True, text=True,
                           timeout=300, check=False)
    assert sweep.returncode == 0 and sweep.stderr == "", sweep.stderr
    assert "2 runs, 2 ok, 0 failed" in sweep.stdout
