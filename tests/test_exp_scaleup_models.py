"""Experiment 6's prediction: which model file each strategy uses."""

import pytest

from experiments.exp_scaleup import model_files
from reactions.phase_model import nominal_model, save_model


def test_each_strategy_takes_its_own_model_file_else_the_first(tmp_path):
    planned = save_model(nominal_model(strategy="planned"), tmp_path / "planned.toml")
    stochastic = save_model(nominal_model(strategy="stochastic"), tmp_path / "stochastic.toml")
    assert model_files(None) == {"planned": None, "stochastic": None}
    both = model_files([stochastic, planned])
    assert both == {"planned": str(planned.resolve()), "stochastic": str(stochastic.resolve())}
    one = model_files(planned)
    assert one == {"planned": str(planned.resolve()), "stochastic": str(planned.resolve())}
    with pytest.raises(ValueError, match="two model files of the planned strategy"):
        model_files([planned, planned])


def test_a_bad_model_file_is_named_before_any_sweep(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("not = [toml")
    with pytest.raises(ValueError, match=r"bad\.toml"):
        model_files([bad])
