"""Fitting recovers the rate constants that generated synthetic SSA data.

Criterion: the true value lies inside the 95% interval in at least
90% of 20 seeds. Counted over every rate constant of the network together
(20 seeds x m rates), and at least 80% for each rate on its own (with 20
seeds a correct 95% interval covers 17 or fewer times with probability 7.5%).
"""

from __future__ import annotations

import numpy as np
import pytest

from reactions.builders import planned_network, stochastic_network
from reactions.errors import SolverError
from reactions.fitting import (
    fit_event_logs,
    fit_mean_trajectories,
    fit_trajectory_samples,
    poisson_interval,
)
from reactions.plan import report_plan
from reactions.ssa import simulate_path, simulate_ssa

SEEDS = range(20)


def _check_coverage(hits: np.ndarray) -> None:
    assert hits.mean() >= 0.90, hits.mean(axis=0)
    assert np.all(hits.mean(axis=0) >= 0.80), hits.mean(axis=0)


@pytest.mark.parametrize(
    "build",
    [lambda p: planned_network(p, 10, 0.01), lambda p: stochastic_network(p, 10, 0.5, 0.02, 0.05)],
    ids=["planned", "reversible"],
)
def test_mle_from_event_logs_covers_true_rates(build):
    net = build(report_plan())
    times = np.linspace(0.0, 50.0, 11)
    hits = []
    for seed in SEEDS:
        res = simulate_ssa(net, times, 20, seed=seed, quantiles=None, event_log=True)
        fit = fit_event_logs(net.with_rates(np.ones(net.n_reactions)), res.event_logs, 50.0)
        assert np.all(fit.lower <= fit.estimate) and np.all(fit.estimate <= fit.upper)
        hits.append(fit.covers(net.rates))
    _check_coverage(np.array(hits))
    np.testing.assert_allclose(fit.estimate, net.rates, rtol=0.35)


def test_least_squares_sandwich_covers_true_rates():
    net = planned_network(report_plan(), 1000, 1e-4)
    times = np.linspace(0.0, 100.0, 21)
    hits = []
    for seed in SEEDS:
        rng = np.random.default_rng(seed)
        samples = np.stack([simulate_path(net, times, rng) for _ in range(40)])
        fit = fit_trajectory_samples(net.with_rates(net.rates * 1.5), times, samples)
        hits.append(fit.covers(net.rates))
    _check_coverage(np.array(hits))
    np.testing.assert_allclose(fit.estimate, net.rates, rtol=0.03)


def test_least_squares_on_means_recovers_rates():
    net = planned_network(report_plan(), 1000, 1e-4)
    times = np.linspace(0.0, 100.0, 21)
    res = simulate_ssa(net, times, 400, seed=3, quantiles=None)
    start = net.with_rates(net.rates * np.array([0.5, 2.0, 1.5, 0.7]))
    fit = fit_mean_trajectories(start, times, res.mean, res.sd / np.sqrt(400))
    np.testing.assert_allclose(fit.estimate, net.rates, rtol=0.02)
    partial = net.with_rates(net.rates * np.array([0.5, 2.0, 1.0, 1.0]))  # fit two, keep two
    unweighted = fit_mean_trajectories(partial, times, res.mean, reactions=[0, 1])
    assert unweighted.reactions == ("1+2->5", "3+4->6")
    np.testing.assert_allclose(unweighted.estimate, net.rates[:2], rtol=0.02)
    assert np.all(unweighted.lower < unweighted.estimate)


def test_fit_errors():
    net = planned_network(report_plan(), 2, 0.01)
    with pytest.raises(SolverError, match="at least one"):
        fit_event_logs(net, [], 10.0)
    with pytest.raises(SolverError, match="shape"):
        fit_mean_trajectories(net, np.linspace(0, 1, 3), np.zeros((2, 8)))
    with pytest.raises(SolverError, match="samples"):
        fit_trajectory_samples(net, np.linspace(0, 1, 3), np.zeros((1, 3, 8)))
    # no 7 can ever form before t = 0+: reaction 7+2->8 has no propensity in an empty log
    res = simulate_ssa(net, np.array([0.0, 1e-9]), 1, seed=0, event_log=True)
    with pytest.raises(SolverError, match="never had a positive propensity"):
        fit_event_logs(net, res.event_logs, 1e-9)


def test_poisson_interval():
    lo, hi = poisson_interval(10)
    assert lo == pytest.approx(4.7954, abs=1e-3) and hi == pytest.approx(18.390, abs=1e-3)
    assert poisson_interval(0)[0] == 0.0
