"""Networks built from the assembly plan, and rate constants from geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from reactions.builders import (
    IDLE,
    carrying,
    geometric_rates,
    planned_network,
    robot_network,
    species_composition,
    stochastic_network,
)
from reactions.errors import NetworkError, PlanError, ReactionsError
from reactions.plan import make_plan, report_plan
from reactions.rates import (
    detachment_rate,
    hexagon_area,
    mean_relative_speed,
    reaction_rate,
    robot_part_rate,
    robot_robot_rate,
    step_probability,
    total_robot_encounters,
)
from reactions.ssa import simulate_ssa


def _base_matrix(plan, net):
    comp = species_composition(plan, net)
    return np.array([[comp[s].get(b, 0) for s in net.species] for b in plan.base_species])


def test_planned_network():
    plan = report_plan()
    net = planned_network(plan, 3, 0.02)
    assert net.species == plan.species
    assert [r.name for r in net.reactions] == ["1+2->5", "3+4->6", "5+6->7", "7+2->8"]
    assert net.initial_counts()["2"] == 6
    # every reaction conserves every base piece type
    np.testing.assert_array_equal(net.stoichiometry @ _base_matrix(plan, net).T, 0)
    per_bond = planned_network(
        plan,
        {"1": 1, "2": 2, "3": 1, "4": 1},
        {"1+2->5": 1.0, "3+4->6": 2.0, "5+6->7": 3.0, "7 + 2 -> 8": 4.0},
    )
    np.testing.assert_array_equal(per_bond.rates, [1, 2, 3, 4])
    with pytest.raises(PlanError, match="no value"):
        planned_network(plan, 1, {"1+2->5": 1.0})
    with pytest.raises(PlanError, match="unknown bond"):
        planned_network(plan, 1, {"1+9->5": 1.0})
    with pytest.raises(PlanError, match="unknown base"):
        planned_network(plan, {"9": 1}, 1.0)


def test_stochastic_network():
    plan = report_plan()
    net = stochastic_network(plan, 2, {"1+2->5": 0.5, "3+4->6": 1.0, "5+6->7": 0.25,
                                       "7+2->8": 0.1}, 0.04, 0.003)  # fmt: skip
    assert net.n_reactions == 8
    assert net.reactions[0].name == "1+2->5" and net.reactions[1].name == "5->1+2"
    np.testing.assert_allclose(net.rates[0::2], [0.02, 0.04, 0.01, 0.004])
    np.testing.assert_allclose(net.rates[1::2], 0.003)
    np.testing.assert_array_equal(net.stoichiometry[0], -net.stoichiometry[1])
    with pytest.raises(NetworkError, match=r"1\.5"):
        stochastic_network(plan, 1, 1.5, 0.04, 0.0)
    with pytest.raises(NetworkError, match="rate"):
        stochastic_network(plan, 1, 0.5, 0.04, -1.0)


def test_robot_network_structure():
    plan = report_plan()
    net = robot_network(plan, 2, robots=4, pickup_rate=0.05, bond_rate=0.1)
    eqs = {r.name: r.equation for r in net.reactions}
    assert eqs["pickup_1"] == f"{IDLE} + 1 -> {carrying('1')}"
    assert eqs["1+2->5"] == f"{carrying('1')} + {carrying('2')} -> {carrying('5')} + {IDLE}"
    assert eqs["5+6->7"] == f"{carrying('5')} + {carrying('6')} -> {carrying('7')} + {IDLE}"
    assert eqs["7+2->8"] == f"{carrying('7')} + {carrying('2')} -> 8 + 2 {IDLE}"
    assert carrying("8") not in net.species  # the final product is released at once
    init = net.initial_counts()
    assert init[IDLE] == 4 and init["2"] == 4 and init[carrying("1")] == 0


def test_robot_network_conserves_robots_and_pieces():
    plan = report_plan()
    for drop in (0.0, 0.01):
        net = robot_network(plan, 3, robots=5, pickup_rate=0.05, bond_rate=0.1, drop_rate=drop)
        robots = np.array([int(s == IDLE or s.startswith("carrying_")) for s in net.species])
        np.testing.assert_array_equal(net.stoichiometry @ robots, 0)
        np.testing.assert_array_equal(net.stoichiometry @ _base_matrix(plan, net).T, 0)
    # as many robots as pieces: no deadlock, everything assembled and released
    net = robot_network(plan, 3, robots=15, pickup_rate=0.05, bond_rate=0.1)
    res = simulate_ssa(net, np.linspace(0, 5000, 11), 50, seed=3)
    assert res.mean[-1, net.index["8"]] == 3
    assert res.mean[-1, net.index[IDLE]] == 15


def test_robot_network_deadlock_and_drop():
    """Three robots holding 3, 2 and 2 wait for each other for ever (the report has no timeout).

    With two robots one puzzle can never be finished (one keeps 5, the other
    cannot make 6 alone); with three it can, unless they deadlock; putting
    base pieces back (``drop_rate``) removes the deadlock.
    """
    plan = report_plan()
    times = np.linspace(0, 50000, 5)
    never = simulate_ssa(robot_network(plan, 1, 2, 0.05, 0.1), times, 100, seed=1)
    assert never.mean[-1, never.species.index("8")] == 0.0
    stuck = simulate_ssa(robot_network(plan, 1, 3, 0.05, 0.1), times, 400, seed=1)
    assert 0.05 < stuck.mean[-1, stuck.species.index("8")] < 0.95
    freed = simulate_ssa(robot_network(plan, 1, 3, 0.05, 0.1, drop_rate=0.01), times, 400, seed=1)
    assert freed.mean[-1, freed.species.index("8")] == 1.0


def test_robot_network_other_plan():
    plan = make_plan(["A", "B"], ["A + A -> C", "C + B -> D"])
    net = robot_network(plan, 2, robots=3, pickup_rate=0.1, bond_rate=0.2)
    assert f"2 {carrying('A')} -> {carrying('C')} + {IDLE}" in [r.equation for r in net.reactions]
    with pytest.raises(NetworkError, match="robots"):
        robot_network(plan, 2, robots=-1, pickup_rate=0.1, bond_rate=0.2)


def test_geometry_rates():
    assert hexagon_area(1.0) == pytest.approx(3 * math.sqrt(3) / 2)
    assert mean_relative_speed(math.pi) == pytest.approx(4.0)
    area = hexagon_area(0.9)
    k_rr = robot_robot_rate(0.4, 0.23, area)
    assert k_rr == pytest.approx(2 * 0.4 * (4 * 0.23 / math.pi) / area)
    assert robot_part_rate(0.4, 0.23, area) == pytest.approx(2 * 0.4 * 0.23 / area)
    assert total_robot_encounters(10, 0.4, 0.23, area) == pytest.approx(
        (4 / math.pi) * 0.4 * 0.23 * 10 * 9 / area
    )
    assert step_probability(0.5, 0.032) == pytest.approx(0.5 * 0.032, rel=0.01)
    assert reaction_rate(0.5, k_rr) == pytest.approx(0.5 * k_rr)
    assert detachment_rate(0.01, 0.032) == pytest.approx(0.3125)
    geo = geometric_rates(0.9)
    assert geo["bond"] == pytest.approx(k_rr)
    for bad in (
        lambda: hexagon_area(-1),
        lambda: robot_robot_rate(0.4, 0, 1.0),
        lambda: reaction_rate(1.2, 1.0),
        lambda: detachment_rate(0.5, 0),
    ):
        with pytest.raises(ReactionsError):
            bad()
