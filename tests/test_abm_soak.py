"""Soak: every fault on, both strategies, invariants at every step.

The full soak (1 simulated hour, 30 robots, 6 puzzles' worth) is
``@pytest.mark.slow`` (``python -m experiments.stochastic_fault_checks soak`` prints
the same figures); CI runs a short one with higher fault rates.
"""

from __future__ import annotations

import pytest

from abm.engine.simulation import Simulation
from abm.scenario import Faults, Scenario
from experiments.acceptance import ALL_FAULTS
from experiments.stochastic_fault_checks import STUCK_STEPS, StateWatch


def _soak(strategy: str, robots: int, pieces: dict, duration_s: float, faults: Faults, **kw):
    sc = Scenario(robots=robots, pieces=pieces, strategy=strategy, duration_s=duration_s,
                  seed=0, sample_interval_s=10.0, faults=faults, **kw)  # fmt: skip
    sim = Simulation(sc, strict_invariants=True)  # groups and holdings re-derived every step
    watch = StateWatch(sim)
    sim.step_hooks.append(watch)
    try:
        summary = sim.run()
    finally:
        sim.close()
    return sim, summary, watch


@pytest.mark.parametrize("strategy", ["planned", "stochastic"])
def test_short_soak_every_fault_on(strategy):
    faults = Faults(packet_loss=0.1, direction_noise=0.05, ir_noise=True,
                    magnet_failure_rate=0.01, breakdown_rate=0.002)  # fmt: skip
    _sim, summary, watch = _soak(strategy, 8, {"1": 2, "2": 4, "3": 2, "4": 2}, 2 * STUCK_STEPS
                                * 0.032 + 5, faults, arena_radius=0.9)  # fmt: skip
    assert summary["steps"] > 2 * STUCK_STEPS
    assert watch.stuck == [] and watch.jammed == []
    assert summary["faults_magnet_bar"] + summary["faults_magnet_side"] > 0
    assert summary["packets_lost"] > 0


@pytest.mark.slow
@pytest.mark.parametrize("strategy", ["planned", "stochastic"])
def test_full_soak_one_hour_30_robots(strategy):
    _sim, summary, watch = _soak(strategy, 30, {"1": 6, "2": 12, "3": 6, "4": 6}, 3600.0,
                                ALL_FAULTS)  # fmt: skip
    assert summary["sim_time_s"] == pytest.approx(3600.0, abs=0.1)
    assert watch.stuck == []  # no stay over 2000 steps in a state with a timeout
    # watch.jammed (wandering robots that hardly move) is reported, not asserted:
    # see docs/stochastic.md, "Soak"
    rss = dict(watch.rss)
    # memory flat after the first minutes (the event log itself grows by a few MB)
    assert rss[max(rss)] - rss[10] < 64
