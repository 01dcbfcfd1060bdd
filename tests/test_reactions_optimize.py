"""Design of bond probabilities and detachment rates for the stochastic network."""

from __future__ import annotations

import numpy as np
import pytest

from reactions.builders import stochastic_network
from reactions.errors import SolverError
from reactions.optimize import evaluate_design, optimize_stochastic
from reactions.plan import report_plan

#: Too few 2s for greedy irreversible bonding: 1 + 2 -> 5 uses up the 2s that
#: 7 + 2 -> 8 needs, so the irreversible network stalls near 42% yield.
TRAP = {"1": 10, "2": 10, "3": 10, "4": 10}


def test_irreversible_design_is_trapped():
    plan = report_plan()
    ev = evaluate_design(plan, stochastic_network(plan, TRAP, 1.0, 0.01, 0.0), 200.0)
    assert ev["max_products"] == 5
    assert 0.3 < ev["yield"] < 0.5
    assert ev["finals"][0] == 0 and np.all(np.diff(ev["finals"]) >= -1e-9)


@pytest.fixture(scope="module")
def trap_optimum():
    return optimize_stochastic(report_plan(), TRAP, 0.01, 200.0, max_evaluations=600)


def test_optimum_escapes_the_trap_with_detachment(trap_optimum):
    res = trap_optimum
    assert res.yield_at_horizon > 0.75
    assert res.detachment_rate["1+2->5"] > 1e-3  # 5 must break to free the 2s
    assert all(0 <= p <= 1 for p in res.bond_probability.values())
    assert all(0 <= d <= 1 for d in res.detachment_rate.values())
    assert res.times[0] == 0 and res.times[-1] == 200.0
    assert res.finals[-1] == pytest.approx(res.expected_finals)
    assert res.evaluations <= 600 + 10


def test_flux_penalty_trades_yield_for_quiet_equilibria(trap_optimum):
    quiet = optimize_stochastic(report_plan(), TRAP, 0.01, 200.0, flux_weight=20.0,
                                max_evaluations=300)  # fmt: skip
    assert quiet.equilibrium_flux < 0.5 * trap_optimum.equilibrium_flux
    assert quiet.yield_at_horizon <= trap_optimum.yield_at_horizon + 1e-6


def test_time_to_target():
    plan = report_plan()
    res = optimize_stochastic(plan, 5, 0.02, 300.0, objective="time", target_yield=0.5,
                              per_bond=False, max_evaluations=300)  # fmt: skip
    assert res.time_to_target is not None and 0 < res.time_to_target < 300.0
    slow = evaluate_design(plan, stochastic_network(plan, 5, 0.3, 0.02, 0.5), 300.0,
                           target_yield=0.5)  # fmt: skip
    assert slow["time_to_target"] is None or slow["time_to_target"] >= res.time_to_target


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"objective": "speed"}, "objective"),
        ({"horizon": -1.0}, "horizon"),
        ({"target_yield": 1.5}, "target_yield"),
        ({"flux_weight": -1.0}, "flux_weight"),
    ],
)
def test_bad_arguments(kwargs, match):
    args = {"plan": report_plan(), "counts": 1, "encounter_rate": 0.01, "horizon": 10.0, **kwargs}
    with pytest.raises(SolverError, match=match):
        optimize_stochastic(**args)
