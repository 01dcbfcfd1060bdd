"""The figures of merit of experiment 4 on synthetic populations with a known answer."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from experiments.exp_models import merit_with_intervals


def _population(curves: np.ndarray, times: np.ndarray, possible: int):
    pop = SimpleNamespace(possible=possible, times=times)
    return SimpleNamespace(
        pop=pop, completed=curves, completion_times=np.full((curves.shape[0], possible), np.nan)
    )


def _binomial_curves(n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """n replicates of 10 products, each done by an exponential time of mean 100 s."""
    rng = np.random.default_rng(seed)
    times = np.linspace(0.0, 300.0, 61)
    done = rng.exponential(100.0, (n, 10))
    curves = (done[:, :, None] <= times[None, None, :]).sum(axis=1).astype(float)
    true_mean = 10.0 * (1.0 - np.exp(-times / 100.0))
    return curves, times, true_mean


def test_floor_is_the_sampling_error_of_the_mean_curve():
    curves, times, true_mean = _binomial_curves(30, 1)
    row = merit_with_intervals(
        _population(curves, times, 10),
        true_mean,
        None,
        None,
        np.random.default_rng(2),
        bootstrap=400,
    )
    p = 1.0 - np.exp(-times / 100.0)
    final = p[-1]
    expected = math.sqrt(np.mean(p * (1 - p) / 10 / 30)) / final  # per-replicate var / n
    assert 0.6 * expected < row["nrmse_floor"] < 1.4 * expected
    assert row["nrmse_floor_lo"] < row["nrmse_floor"] < row["nrmse_floor_hi"]


def test_true_mean_scores_inside_the_floor_and_a_biased_model_outside():
    inside = 0
    for k in range(60):  # the floor's 97.5th percentile covers the true mean's NRMSE
        curves, times, true_mean = _binomial_curves(30, 100 + k)
        row = merit_with_intervals(
            _population(curves, times, 10),
            true_mean,
            None,
            None,
            np.random.default_rng(k),
            bootstrap=200,
        )
        inside += row["nrmse"] <= row["nrmse_floor_hi"]
    assert inside >= 50  # 58.5 expected; the bootstrap is a little narrow at n = 30
    slow = 10.0 * (1.0 - np.exp(-times / 160.0))
    biased = merit_with_intervals(
        _population(curves, times, 10), slow, None, None, np.random.default_rng(1), bootstrap=200
    )
    assert biased["nrmse"] > 3 * biased["nrmse_floor_hi"]


def test_floor_falls_as_one_over_root_n():
    small, times, true_mean = _binomial_curves(20, 5)
    large, _, _ = _binomial_curves(320, 6)
    a = merit_with_intervals(
        _population(small, times, 10),
        true_mean,
        None,
        None,
        np.random.default_rng(7),
        bootstrap=300,
    )["nrmse_floor"]
    b = merit_with_intervals(
        _population(large, times, 10),
        true_mean,
        None,
        None,
        np.random.default_rng(8),
        bootstrap=300,
    )["nrmse_floor"]
    assert 2.5 < a / b < 6.0  # sqrt(16) = 4
