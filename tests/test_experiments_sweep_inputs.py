"""Sweep inputs the tables cannot hold, stored rows of the wrong type, files that changed
since a sweep ran, and Dask addresses that are not schedulers."""

from __future__ import annotations

import json
import socket
import threading
import time

import pytest

from experiments.errors import ConfigError
from experiments.sweep import connect_scheduler, run_sweep
from experiments.sweep_config import config_from_dict

TOY = {"kind": "python", "replicates": 1, "seed": 1,
       "base": {"target": "sweep_fixtures.toy_jobs:birth_curve", "rate": 0.1, "n": 3}}


@pytest.mark.parametrize(("values", "needle"), [
    ([True, 1], "mixes bool and number"),
    ([1, "a"], "mixes number and string"),
    ([10**21], "beyond 64-bit integers"),
    ([3, 3.0], "repeats a value"),
    ([1, 2, 1], "repeats a value"),
])
def test_grid_axes_the_tables_cannot_hold_are_refused(values, needle):
    with pytest.raises(ConfigError, match=needle) as info:
        config_from_dict({**TOY, "grid": {"x": values}})
    assert "\n" not in str(info.value) and "valid" in str(info.value)


def test_numbers_of_both_kinds_share_an_axis():
    assert config_from_dict({**TOY, "grid": {"x": [1, 2.5]}}).grid["x"] == (1, 2.5)


def _sweep(tmp_path, extra_base=""):
    config = tmp_path / "toy.toml"
    config.write_text('kind = "python"\nreplicates = 2\nseed = 1\n[base]\n'
                      'target = "sweep_fixtures.toy_jobs:birth_curve"\nn = 3\n' + extra_base
                      + '[grid]\nrate = [0.1, 0.2]\n')
    return config


def test_a_stored_row_of_the_wrong_type_is_recomputed(tmp_path):
    config, out = _sweep(tmp_path), tmp_path / "out"
    run_sweep(config, out, workers=1, progress=False)
    row_path = out / "parts" / "r0000001" / "row.json"
    good = row_path.read_text()
    row = json.loads(good)
    row["yield"] = "lots"
    row_path.write_text(json.dumps(row))
    summary = run_sweep(config, out, workers=1, progress=False)
    assert summary["ran"] == 1 and summary["corrupted"]
    assert json.loads(row_path.read_text())["yield"] == json.loads(good)["yield"]


def test_a_changed_plan_file_is_not_resumed_as_the_same_sweep(tmp_path):
    from experiments import plans_dir

    plan = tmp_path / "p.toml"
    plan.write_text((plans_dir() / "chain3.toml").read_text())
    config = tmp_path / "abm.toml"
    config.write_text('kind = "abm"\nreplicates = 1\nseed = 2\n[base]\nplan = "p.toml"\n'
                      'puzzles = 1\nduration_s = 2.0\nsample_interval_s = 1.0\nrobots = 4\n')
    out = tmp_path / "out"
    run_sweep(config, out, workers=1, progress=False)
    meta = json.loads((out / "sweep.json").read_text())
    assert set(meta["input_files"]) == {"p.toml"}
    assert run_sweep(config, out, workers=1, progress=False)["ran"] == 0  # unchanged: resumed
    plan.write_text((plans_dir() / "twins.toml").read_text())
    with pytest.raises(ConfigError, match=r"p\.toml") as info:
        run_sweep(config, out, workers=1, progress=False)
    assert "another content" in str(info.value) and "\n" not in str(info.value)


def _listener(answer: bytes | None):
    """A local TCP listener that never answers (None) or answers with ``answer``."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(4)
    held = []

    def serve():
        while True:
            try:
                conn, _ = server.accept()
            except OSError:
                return
            held.append(conn)
            if answer is not None:
                conn.sendall(answer)

    threading.Thread(target=serve, daemon=True).start()
    return server, f"tcp://127.0.0.1:{server.getsockname()[1]}"


@pytest.mark.parametrize("answer", [None, b"HTTP/1.0 200 OK\r\n\r\nnot dask\n" * 20])
def test_a_listener_that_is_not_a_scheduler_is_one_line_within_the_deadline(answer, capsys):
    pytest.importorskip("distributed")
    server, address = _listener(answer)
    try:
        start = time.monotonic()
        with pytest.raises(ConfigError, match="unreachable") as info:
            connect_scheduler(address, timeout_s=1.0, grace_s=1.0)
        assert time.monotonic() - start < 10
        assert "\n" not in str(info.value) and "valid" in str(info.value)
    finally:
        server.close()
    assert "Traceback" not in capsys.readouterr().err


def test_a_tls_address_is_refused_at_once(tmp_path):
    with pytest.raises(ConfigError, match="tcp://HOST:PORT"):
        run_sweep(_sweep(tmp_path), tmp_path / "out", scheduler="tls://127.0.0.1:8786",
                  progress=False)


def test_the_error_column_is_a_string_column_when_nothing_failed(tmp_path):
    import pyarrow.parquet as pq

    out = tmp_path / "out"
    run_sweep(_sweep(tmp_path), out, workers=1, progress=False)
    assert str(pq.read_schema(out / "replicates.parquet").field("error").type) in (
        "string", "large_string")
