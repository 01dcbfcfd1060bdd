"""experiments.exp_common.toml_dumps: valid TOML for every value a config holds."""

import math
import tomllib

import numpy as np

from experiments.exp_common import toml_dumps


def test_toml_dumps_round_trips_inf_nan_and_nested_tables():
    data = {
        "name": "x",
        "replicates": np.int64(3),
        "base": {"detach_rate": math.inf, "bond_prob": math.nan, "pieces": {"1": 2}},
        "grid": {"faults.packet_loss": (0.0, 0.1), "robots": [4, 8]},
    }
    back = tomllib.loads(toml_dumps(data))
    assert back["replicates"] == 3 and back["base"]["detach_rate"] == math.inf
    assert math.isnan(back["base"]["bond_prob"]) and back["base"]["pieces"] == {"1": 2}
    assert back["grid"] == {"faults.packet_loss": [0.0, 0.1], "robots": [4, 8]}


def test_experiment_sweep_on_a_dask_scheduler_gives_the_local_rows(tmp_path):
    import pandas as pd
    import pytest

    from experiments.exp_common import run_experiment_sweep

    distributed = pytest.importorskip("distributed")
    config = {"name": "toy", "kind": "python", "replicates": 3, "seed": 5,
              "base": {"target": "sweep_fixtures.toy_jobs:birth_curve"},
              "grid": {"rate": [0.1, 0.3]}}
    local = run_experiment_sweep(config, tmp_path / "local", "s", workers=1)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  protocol="tcp://", scheduler_port=0, host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        remote = run_experiment_sweep(config, tmp_path / "dask", "s",
                                      scheduler=cluster.scheduler_address)
    drop = ["wall_time_s"]
    pd.testing.assert_frame_equal(local.replicates.drop(columns=drop),
                                  remote.replicates.drop(columns=drop))


def test_experiment_command_refuses_a_bad_scheduler_or_worker_count(tmp_path, capsys):
    from experiments import exp_report

    out = str(tmp_path / "out")
    assert exp_report.main([out, "--scheduler", "foo"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "'foo'" in err and "tcp://HOST:PORT" in err
    assert exp_report.main([out, "--workers", "0"]) == 2
    assert "--workers 0" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()  # refused before anything is written
