"""Rate equations and the linear noise approximation against the SSA; conservation.

At 1000 puzzles' worth of pieces (5000 base pieces) the SSA ensemble mean
must match the rate equations within 1% (of the species' peak count, at
every point; and of the local count wherever that is at least 10% of the
peak), and the SSA standard deviations must match the LNA's within 5% at
every output time after 0 (with 5000 trajectories the sampling error of an
sd is about 1%).
"""

from __future__ import annotations

import numpy as np
import pytest

from reactions.builders import planned_network, stochastic_network
from reactions.errors import SolverError
from reactions.lna import solve_lna
from reactions.network import ReactionNetwork
from reactions.ode import METHODS, RateEquations, solve_ode
from reactions.plan import report_plan
from reactions.ssa import simulate_ssa

TIMES = np.linspace(0.0, 100.0, 51)


def _composition(plan, net):
    return np.array([[plan.composition[s].get(b, 0) for s in net.species]
                     for b in plan.base_species], dtype=float)  # fmt: skip


@pytest.mark.parametrize(
    "build",
    [
        lambda p: planned_network(p, 1000, 1e-4),
        lambda p: stochastic_network(p, 1000, 0.5, 2e-4, 0.05),
    ],
    ids=["planned", "reversible"],
)
def test_ode_and_lna_match_ssa_at_1000_puzzles(build):
    net = build(report_plan())
    ssa = simulate_ssa(net, TIMES, 5000, seed=17, quantiles=None)
    ode = solve_ode(net, TIMES)
    lna = solve_lna(net, TIMES)
    peak = ode.counts.max(axis=0)
    err = np.abs(ssa.mean - ode.counts)
    assert np.all(err <= 0.01 * peak[None, :])
    big = ode.counts >= 0.1 * peak[None, :]
    assert np.all(err[big] <= 0.01 * ode.counts[big])
    np.testing.assert_allclose(lna.mean, ode.counts, rtol=1e-6, atol=1e-6)
    sd_ssa, sd_lna = ssa.sd[1:], lna.sd[1:]
    assert np.all(sd_lna > 0.5)
    assert np.all(np.abs(sd_ssa - sd_lna) <= 0.05 * sd_lna)


@pytest.mark.parametrize("method", METHODS)
def test_conservation_ode_lna(method):
    plan = report_plan()
    net = stochastic_network(plan, 100, 0.8, 1e-3, 0.02)
    comp = _composition(plan, net)
    total = net.initial @ comp.T
    ode = solve_ode(net, TIMES, method=method)
    np.testing.assert_allclose(ode.counts @ comp.T, np.tile(total, (TIMES.size, 1)), rtol=1e-8)
    assert ode.counts.min() > -1e-6
    lna = solve_lna(net, TIMES, method=method)
    np.testing.assert_allclose(lna.mean @ comp.T, np.tile(total, (TIMES.size, 1)), rtol=1e-8)
    # conserved combinations have zero variance: L C = 0
    lc = np.einsum("bi,kij->kbj", comp, lna.cov)
    assert np.abs(lc).max() <= 1e-8 * np.abs(lna.cov).max() * comp.sum()


def test_methods_agree():
    net = planned_network(report_plan(), 50, 2e-3)
    ref = solve_ode(net, TIMES, method="Radau", rtol=1e-10, atol=1e-10).counts
    for method in METHODS:
        np.testing.assert_allclose(solve_ode(net, TIMES, method=method).counts, ref,
                                   rtol=1e-5, atol=1e-5)  # fmt: skip


def test_analytic_jacobian_matches_finite_differences():
    net = ReactionNetwork(["A", "B", "C"], [("A + B -> C", 0.3), ("2 A -> B", 0.1),
                                            ("3 C -> A", 0.01), ("C -> A + B", 0.5)],
                          {"A": 10, "B": 4})  # fmt: skip
    eq = RateEquations(net)
    x = np.array([3.0, 5.0, 2.0])
    jac = eq.jacobian(0.0, x)
    h = 1e-6
    fd = np.column_stack([(eq.rhs(0, x + h * e) - eq.rhs(0, x - h * e)) / (2 * h)
                          for e in np.eye(3)])  # fmt: skip
    np.testing.assert_allclose(jac, fd, rtol=1e-6, atol=1e-8)


def test_lna_exact_for_linear_network():
    """For first-order reactions the LNA moments are exact: A -> B, X_A ~ Binomial(N, e^-kt)."""
    net = ReactionNetwork(["A", "B"], [("A -> B", 0.2)], {"A": 50})
    lna = solve_lna(net, TIMES[:11], rtol=1e-9, atol=1e-10)
    p = np.exp(-0.2 * TIMES[:11])
    np.testing.assert_allclose(lna.mean[:, 0], 50 * p, rtol=1e-6)
    np.testing.assert_allclose(lna.sd[:, 0] ** 2, 50 * p * (1 - p), rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(lna.cov[:, 0, 1], -50 * p * (1 - p), rtol=1e-5, atol=1e-7)


def test_bad_method():
    net = planned_network(report_plan(), 1, 1e-2)
    with pytest.raises(SolverError, match="unknown ODE method 'Euler'"):
        solve_ode(net, TIMES, method="Euler")
    with pytest.raises(SolverError, match="unknown ODE method"):
        solve_lna(net, TIMES, method="Euler")


def test_stepped_lna_stays_accurate_on_a_stiff_chain_over_long_steps():
    """A fast chain A -> B -> C (rates 40 /s) then C -> D (0.5 /s), stepped up to 2 s at a
    time. Van Loan's block holds exp(-J h) (e^80 over 2 s here), whose round-off swamped
    the covariance; taken in doublings it stays within the error of freezing the
    diffusion over a step (second order in the step)."""
    from reactions.lna import solve_lna_stepped

    net = ReactionNetwork(["A", "B", "C", "D"],
                          [("A -> B", 40.0), ("B -> C", 40.0), ("C -> D", 0.5)], {"A": 60})
    times = np.linspace(0.0, 10.0, 6)
    full = solve_lna(net, times, rtol=1e-10, atol=1e-10)
    for step, tol in ((2.0, 0.25), (0.05, 0.01)):
        stepped = solve_lna_stepped(net, times, max_step=step, rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(stepped.mean, full.mean, rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(stepped.cov, full.cov, rtol=tol, atol=tol)
