"""The exact CME solver against closed forms."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from reactions.builders import planned_network
from reactions.cme import reachable_states, solve_cme
from reactions.errors import SolverError
from reactions.network import ReactionNetwork
from reactions.plan import report_plan


def test_decay_is_binomial():
    net = ReactionNetwork(["A", "B"], [("A -> B", 0.3)], {"A": 20})
    times = np.linspace(0, 10, 11)
    res = solve_cme(net, times)
    p = np.exp(-0.3 * times)
    np.testing.assert_allclose(res.mean[:, 0], 20 * p, rtol=1e-9)
    np.testing.assert_allclose(res.var[:, 0], 20 * p * (1 - p), rtol=1e-7, atol=1e-12)
    for k in range(times.size):
        dist = res.probabilities[k][np.argsort(res.states[:, 0])]
        np.testing.assert_allclose(dist, stats.binom.pmf(np.arange(21), 20, p[k]), atol=1e-10)


def test_reversible_dimer_equilibrium():
    """2A <-> B reaches its detailed-balance distribution."""
    net = ReactionNetwork(["A", "B"], [("2 A -> B", 0.2), ("B -> 2 A", 1.0)], {"A": 6})
    res = solve_cme(net, np.linspace(0, 200, 3))
    b = res.states[:, 1]
    a = res.states[:, 0]
    # detailed balance: pi(b + 1) / pi(b) = forward(b) / backward(b + 1)
    ratio = [0.2 * (6 - 2 * j) * (5 - 2 * j) / 2 / (1.0 * (j + 1)) for j in range(3)]
    w = np.array([np.prod(ratio[:bb]) for bb in b])
    np.testing.assert_allclose(res.probabilities[-1], w / w.sum(), atol=1e-9)
    assert np.all(a + 2 * b == 6)


def test_plan_state_space_size():
    states = reachable_states(planned_network(report_plan(), 10, 0.01))
    assert len(states) == 1716
    with pytest.raises(SolverError, match="reachable states"):
        reachable_states(planned_network(report_plan(), 10, 0.01), max_states=100)


def test_uneven_grid_refused():
    net = ReactionNetwork(["A", "B"], [("A -> B", 0.3)], {"A": 2})
    with pytest.raises(SolverError, match="equally spaced"):
        solve_cme(net, np.array([0.0, 1.0, 3.0]))
