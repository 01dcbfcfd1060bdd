"""Experiment 3's analysis on made-up replicates: differences, crossover, shared level 0."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from experiments.exp_common import SweepTables
from experiments.exp_strategies import fault_findings, with_fault_free_level


def _rows(fault, levels, planned, stochastic, n=30, seed=0):
    rng = np.random.default_rng(seed)
    rows = []
    for lvl, pp, ps in zip(levels, planned, stochastic, strict=True):
        for strategy, p in (("planned", pp), ("stochastic", ps)):
            for _ in range(n):
                rows.append({"strategy": strategy, fault: lvl, "yield": rng.binomial(2, p) / 2})
    return pd.DataFrame(rows)


def test_fault_findings_give_means_differences_and_a_located_crossover():
    fault = "faults.packet_loss"
    ok = _rows(fault, [0.0, 0.25, 0.5], [1.0, 0.8, 0.3], [0.5, 0.55, 0.6])
    found = fault_findings(ok, fault, 350.0, small=False)
    kinds = [f["quantity"] for f in found]
    assert kinds.count("final_yield_mean") == 6 and kinds.count("planned_minus_stochastic") == 3
    cross = found[-1]
    assert cross["quantity"] == "crossover" and cross["status"] == "ok"
    assert 0.25 < cross["estimate"] < 0.5
    first = next(f for f in found if f["quantity"] == "planned_minus_stochastic")
    assert first["ci_low"] > 0 and first["n"] == 30


def test_fault_findings_exclude_a_crossover_when_planned_stays_ahead():
    fault = "faults.direction_noise"
    ok = _rows(fault, [0.0, 0.1, 0.2], [1.0, 0.95, 0.9], [0.2, 0.2, 0.2], seed=1)
    cross = fault_findings(ok, fault, 350.0, small=False)[-1]
    assert cross["crossover"] == "excluded" and cross["ci_low"] > 0


def test_noise_sweep_takes_the_fault_free_runs_of_the_loss_sweep():
    loss = SweepTables(Path("."), pd.DataFrame({
        "run": [0, 1, 2, 3], "strategy": ["planned", "stochastic"] * 2,
        "faults.packet_loss": [0.0, 0.0, 0.5, 0.5], "yield": [1.0, 0.5, 0.5, 0.0]}),
        pd.DataFrame({"run": [0, 1, 2, 3], "time_s": 0.0, "species": "8", "count": 0}), None)
    noise = SweepTables(Path("."), pd.DataFrame({
        "run": [0, 1], "strategy": ["planned", "stochastic"],
        "faults.direction_noise": [0.2, 0.2], "yield": [0.5, 0.5]}),
        pd.DataFrame({"run": [0, 1], "time_s": 0.0, "species": "8", "count": 0}), None)
    both = with_fault_free_level(noise, loss)
    assert sorted(both.replicates["faults.direction_noise"]) == [0.0, 0.0, 0.2, 0.2]
    assert set(both.replicates["run"]) == {"loss/0", "loss/1", "noise/0", "noise/1"}
    assert set(both.species["run"]) == set(both.replicates["run"])
    assert "faults.packet_loss" not in both.replicates
