"""The evaluation of phase models on sweeps already run: input checks, reading parts."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from experiments.model_evaluate import main, parse_test, sweep_tables


def test_test_specs():
    assert parse_test("runs/a:16:4") == ("runs/a", 16, 4, None)
    assert parse_test("runs/a:8:2:1.6") == ("runs/a", 8, 2, 1.6)
    for bad in ("runs/a:16", "runs/a:x:4", "runs/a:0:4", "runs/a:8:2:-1"):
        with pytest.raises(ValueError, match="runs/a"):
            parse_test(bad)


def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys):
    assert main([str(tmp_path / "o"), "--train", str(tmp_path), "--test", "x:1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "x:1" in err[0]
    assert main([str(tmp_path / "o"), "--train", str(tmp_path), "--test", "x:4:1",
                 "--models", "phase,magic"]) == 2
    assert "magic" in capsys.readouterr().err
    assert main([str(tmp_path / "o"), "--train", str(tmp_path), "--test", "x:4:1"]) == 2
    assert "finished runs" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_a_stopped_sweep_is_read_from_its_finished_parts(tmp_path):
    for run, status in ((0, "ok"), (1, "ok"), (2, "error")):
        part = tmp_path / "parts" / f"r{run:07d}"
        part.mkdir(parents=True)
        (part / "row.json").write_text(json.dumps({"run": run, "robots": 4, "puzzles": 1,
                                                   "status": status}))
        pd.DataFrame({"time_s": [0.0, 5.0], "species": ["8", "8"], "count": [0, run]}).to_parquet(
            part / "species.parquet")
    tables = sweep_tables(tmp_path)
    assert tables.replicates["run"].tolist() == [0, 1]
    assert sorted(tables.species["run"].unique()) == [0, 1]
    assert tables.events is None
