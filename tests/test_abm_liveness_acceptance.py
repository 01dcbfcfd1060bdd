"""Acceptance checks that robots keep moving (slow: minutes to hours on 2 cores).

Run with ``pytest -m slow tests/test_abm_liveness_acceptance.py``; the same
measurements, with their figures printed, are
``python -m experiments.liveness_checks report | pinned | putdown``.
"""

from __future__ import annotations

import pytest

from experiments.liveness_checks import pinned_run, putdown_runs, report_runs

pytestmark = pytest.mark.slow

TODAY_MEDIAN_S = 175.0
"""Upper end of the median completion times measured before these changes (118-175 s)."""


def test_report_scenario_completes_in_every_seed_at_defaults():
    row = report_runs(range(1000, 1100))
    assert row["completed"] == row["n"] == 100, row["failed_seeds"]
    assert row["median_s"] <= TODAY_MEDIAN_S


@pytest.mark.parametrize("strategy", ["planned", "stochastic"])
def test_no_working_robot_pinned_in_an_hour_with_every_fault(strategy):
    row = pinned_run(strategy, 3600.0)  # invariants re-derived every step (raises)
    assert row["pinned"] == []


@pytest.mark.parametrize("puzzles", [2, 4])
def test_put_down_lifts_the_deadlock(puzzles):
    row = putdown_runs(puzzles, range(20), 120.0)
    if puzzles == 2:
        assert row["mean_yield"] >= 0.8
    else:
        assert row["mean_yield"] > 0.4  # the report's controllers reach 0.00
