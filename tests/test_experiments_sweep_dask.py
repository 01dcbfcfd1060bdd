"""Sweeps on a real Dask cluster (``dask scheduler`` and ``dask worker`` processes
on 127.0.0.1) that loses its scheduler or every worker mid-sweep.

Marked slow: starting a cluster takes 30 s or more on a loaded two-core machine.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pandas as pd
import pytest

from experiments import sweep as sweep_module
from experiments.errors import ResumableError
from experiments.sweep import run_sweep

pytest.importorskip("distributed")

BIN = Path(sys.executable).parent
EXE = str(BIN / "swarm-assembly")
DASK = str(BIN / "dask")
CONFIG = ('name = "dask-loss"\nkind = "python"\nreplicates = 12\nseed = 11\n[base]\n'
          'target = "sweep_fixtures.toy_jobs:birth_curve"\nbusy_s = 0.25\n[grid]\n'
          'rate = [0.1, 0.3]\n')


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _start(argv: list[str], log: Path) -> subprocess.Popen:
    return subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=log.open("ab"),
                            start_new_session=True)


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)


def _wait_port(port: int, timeout_s: float = 60) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.1)
    raise AssertionError(f"no scheduler on port {port}")


def _scheduler(port: int, log: Path) -> subprocess.Popen:
    proc = _start([DASK, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                   "--no-dashboard"], log)
    _wait_port(port)
    return proc


def _workers(port: int, n: int, log: Path) -> subprocess.Popen:
    return _start([DASK, "worker", f"tcp://127.0.0.1:{port}", "--nworkers", str(n),
                   "--nthreads", "1", "--no-dashboard"], log)


def _wait_workers(address: str, n: int, timeout_s: float = 90) -> None:
    from distributed import Client

    with Client(address, timeout=10, set_as_default=False) as client:
        client.wait_for_workers(n, timeout=timeout_s)


def _parts(out: Path) -> int:
    parts = out / "parts"
    return sum(1 for p in parts.iterdir() if p.name.startswith("r")) if parts.is_dir() else 0


def _statuses(out: Path) -> list[str]:
    return [json.loads((p / "row.json").read_text())["status"]
            for p in sorted((out / "parts").glob("r*"))]


@pytest.mark.slow
def test_scheduler_killed_mid_sweep_then_restarted_resumes_to_the_local_rows(tmp_path):
    config = tmp_path / "sweep.toml"
    config.write_text(CONFIG)
    out = tmp_path / "out"
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    log = tmp_path / "dask.log"
    scheduler = _scheduler(port, log)
    workers = _workers(port, 2, log)
    try:
        _wait_workers(address, 2)
        sweep = subprocess.Popen([EXE, "sweep", str(config), "--out", str(out), "--scheduler",
                                  address, "--quiet"], stdout=subprocess.PIPE,
                                 stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 120
        while _parts(out) < 2 and sweep.poll() is None and time.monotonic() < deadline:
            time.sleep(0.02)
        assert sweep.poll() is None, sweep.communicate()
        _stop(scheduler)
        killed = time.monotonic()
        _, err = sweep.communicate(timeout=60)
        took = time.monotonic() - killed
        lines = [line for line in err.splitlines() if line.strip()]
        assert sweep.returncode == 1, err
        assert len(lines) == 1 and "lost the Dask scheduler" in lines[0], err
        assert "rerun" in lines[0] and "Traceback" not in err
        assert took < 30, f"{took:.1f} s"
        finished = _parts(out)
        assert finished < 24, "the sweep finished before the scheduler was killed"
        assert set(_statuses(out)) <= {"ok"}, "unfinished replicates were recorded as errors"

        _stop(workers)
        scheduler = _scheduler(port, log)
        workers = _workers(port, 2, log)
        _wait_workers(address, 2)
        done = subprocess.run([EXE, "sweep", str(config), "--out", str(out), "--scheduler",
                               address, "--quiet"], capture_output=True, text=True,
                              timeout=300, check=False)
        assert done.returncode == 0, done.stderr
        assert "24 runs, 24 ok, 0 failed" in done.stdout
        assert f"{finished} already done" in done.stdout
    finally:
        _stop(workers)
        _stop(scheduler)
    reference = tmp_path / "local"
    run_sweep(config, reference, workers=1, progress=False)
    resumed = pd.read_parquet(out / "replicates.parquet").drop(columns="wall_time_s")
    local = pd.read_parquet(reference / "replicates.parquet").drop(columns="wall_time_s")
    assert (resumed["status"] == "ok").all()
    pd.testing.assert_frame_equal(resumed, local)
    pd.testing.assert_frame_equal(pd.read_parquet(out / "species.parquet"),
                                  pd.read_parquet(reference / "species.parquet"))


@pytest.mark.slow
def test_every_worker_dying_ends_with_one_clear_error(tmp_path, monkeypatch):
    monkeypatch.setattr(sweep_module, "NO_WORKERS_TIMEOUT_S", 3.0)
    config = tmp_path / "sweep.toml"
    config.write_text(CONFIG)
    out = tmp_path / "out"
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    log = tmp_path / "dask.log"
    scheduler = _scheduler(port, log)
    workers = _workers(port, 1, log)
    try:
        _wait_workers(address, 1)

        def kill_workers_once_started() -> None:
            deadline = time.monotonic() + 120
            while _parts(out) < 1 and time.monotonic() < deadline:
                time.sleep(0.02)
            _stop(workers)

        killer = threading.Thread(target=kill_workers_once_started, daemon=True)
        killer.start()
        start = time.monotonic()
        with pytest.raises(ResumableError, match="no Dask worker connected") as err:
            run_sweep(config, out, scheduler=address, progress=False)
        took = time.monotonic() - start
        killer.join(timeout=10)
        assert "\n" not in str(err.value) and "rerun" in str(err.value)
        assert took < 90, f"{took:.1f} s"
        assert 1 <= _parts(out) < 24
        assert set(_statuses(out)) <= {"ok"}
    finally:
        _stop(workers)
        _stop(scheduler)
