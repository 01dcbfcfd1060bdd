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
