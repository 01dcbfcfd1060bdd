"""Experiment 4's test populations: each sweep gets its own replicate count where one is set."""

from pathlib import Path

from experiments import exp_models


def test_sweeps_give_listed_populations_their_replicates(monkeypatch):
    seen = {}

    def fake_sweep(config, out, name, workers=None, scheduler=None):
        seen[name] = (config["replicates"], config["grid"], config["base"].get("arena_radius"))
        return name

    monkeypatch.setattr(exp_models, "run_experiment_sweep", fake_sweep)
    config = {"replicates": 30, "base": {"duration_s": 250.0},
              "grid": {"robots": [8], "puzzles": [2]}}
    train, tests = exp_models._sweeps(
        config, Path("unused"), "", ((4, 1, None), (16, 4, None), (8, 2, 1.6)), None, None,
        {(16, 4, None): 90, (8, 2, 1.6): 160})
    assert train == "train" and seen["train"][0] == 30
    assert seen["test_4r_1p"][0] == 30
    assert seen["test_16r_4p"] == (90, {"robots": [16], "puzzles": [4]}, None)
    assert seen["test_8r_2p_a1.6"] == (160, {"robots": [8], "puzzles": [2]}, 1.6)
    assert config["replicates"] == 30  # the training config is not changed
    assert [t[1:] for t in tests] == [(4, 1, None), (16, 4, None), (8, 2, 1.6)]


def test_the_description_names_each_population_with_its_replicates():
    text = exp_models._tests_text({"replicates": 30}, small=False)
    assert "16r/4p x90" in text and "8r/2p arena 1.6 m x160" in text and "4r/1p x30" in text
    assert exp_models._tests_text({"replicates": 2}, small=True).endswith("x2")
