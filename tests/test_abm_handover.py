"""A piece released by one robot and caught by another in the same step."""

from abm.engine.simulation import Simulation
from abm.results import run_scenario
from abm.scenario import Scenario
from physics.stepping import StepEvents


def test_release_and_catch_in_one_step_is_booked_in_order():
    sim = Simulation(Scenario(seed=0, duration_s=1.0))
    try:
        sim._handle_events(1, 32, StepEvents(1, locks=[("bar", 0, 0)]))
        assert sim.book.holder[0] == 0
        # Robot 0's release was commanded before step 2; robot 1 locked during it.
        sim._handle_events(2, 64, StepEvents(2, locks=[("bar", 1, 0)], unlocks=[("bar", 0, 0)]))
        assert sim.book.holder[0] == 1
        assert 0 not in sim.book.held
    finally:
        sim.close()


def test_the_run_that_caught_a_dropped_piece_now_runs_through():
    # 8 robots, 1 puzzle: robot 7 drops piece 0 and robot 6 locks it in the same
    # step (32.4 s); booked in the wrong order this stopped with an InvariantError.
    scenario = Scenario.from_dict(
        {"robots": 8, "puzzles": 1, "seed": 6039029000300509883, "duration_s": 40.0}
    )
    summary = run_scenario(scenario, None)
    assert summary["sim_time_s"] == 40.0
