"""The run on the real physics world: outputs, determinism, sleeping agents, invariants."""

import csv
import json
from types import SimpleNamespace

import pytest

from abm.engine.simulation import Simulation
from abm.errors import InvariantError, ScenarioError
from abm.outputs.recorder import EVENT_COLUMNS
from abm.results import run_scenario
from abm.scenario import Scenario

SHORT = Scenario(duration_s=12.0)


def _read(path):
    with open(path, newline="") as f:
        return list(csv.reader(f))


def test_report_scenario_short_writes_outputs(tmp_path):
    summary = run_scenario(SHORT, tmp_path, plot=True)
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == [
        "events.csv",
        "events.parquet",
        "scenario.toml",
        "species.csv",
        "summary.json",
        "yield.png",
    ]
    data = json.loads((tmp_path / "summary.json").read_text())
    for key in (
        "completed",
        "yield",
        "completion_time_s",
        "sim_time_s",
        "wall_time_s",
        "real_time_factor",
        "seed",
        "robots",
        "pieces",
        "strategy",
        "version",
    ):
        assert key in data
    assert data == json.loads(json.dumps(summary))
    assert data["robots"] == 4 and data["pieces"] == {"1": 1, "2": 2, "3": 1, "4": 1}
    assert data["sim_time_s"] == pytest.approx(12.0, abs=0.032)
    species = _read(tmp_path / "species.csv")
    assert species[0] == ["time_s", "species", "count"]
    times = sorted({float(r[0]) for r in species[1:]})
    assert times[:3] == [0.0, 1.0, 2.0] and times[-1] == data["sim_time_s"]
    first = {r[1]: int(r[2]) for r in species[1:] if float(r[0]) == 0.0}
    assert first == {"1": 1, "2": 2, "3": 1, "4": 1, "5": 0, "6": 0, "7": 0, "8": 0}
    events = _read(tmp_path / "events.csv")
    assert tuple(events[0]) == EVENT_COLUMNS
    kinds = {r[1] for r in events[1:]}
    assert "robot_state" in kinds  # robots find pieces within seconds
    for r in events[1:]:
        if r[1] == "robot_state":
            row = dict(zip(EVENT_COLUMNS, r, strict=True))
            assert row["robot"] != "" and row["from_state"] and row["to_state"]
            assert row["from_state"] != row["to_state"]


def test_same_seed_byte_identical(tmp_path):
    a, b, c = tmp_path / "a", tmp_path / "b", tmp_path / "c"
    for d in (a, b, c):
        d.mkdir()
    sc = Scenario(duration_s=10.0, seed=3)
    run_scenario(sc, a, plot=False)
    run_scenario(sc, b, plot=False)
    run_scenario(sc.replace(seed=4), c, plot=False)
    for name in ("species.csv", "events.csv"):
        assert (a / name).read_bytes() == (b / name).read_bytes()
    assert (a / "events.csv").read_bytes() != (c / "events.csv").read_bytes()


@pytest.mark.parametrize(
    "sc",
    [
        Scenario(duration_s=15.0, seed=1),
        Scenario(robots=12, pieces={"1": 3, "2": 6, "3": 3, "4": 3}, duration_s=8.0, seed=5),
    ],
    ids=["report", "12-robots"],
)
def test_sleeping_pieces_match_stepping_every_piece(sc):
    out = []
    for event_driven in (True, False):
        sim = Simulation(sc, event_driven=event_driven)
        try:
            sim.run()
        finally:
            sim.close()
        out.append((sim.recorder.events_csv(), sim.recorder.species_csv(), sim.pieces.steps_taken))
    assert out[0][0] == out[1][0] and out[0][1] == out[1][1]
    assert out[0][2] < out[1][2]  # and sleeping saved piece steps


def test_no_out_dir_returns_tables():
    summary = run_scenario(Scenario(duration_s=3.0), None)
    assert list(summary["species_table"].columns) == ["time_s", "species", "count"]
    assert list(summary["events_table"].columns) == list(EVENT_COLUMNS)


def test_animation(tmp_path):
    run_scenario(Scenario(duration_s=4.0), tmp_path, plot=False, animate=True)
    gif = tmp_path / "run.gif"
    assert gif.exists() and gif.stat().st_size > 1000


def test_too_many_bodies():
    with pytest.raises(ScenarioError, match="do not fit"):
        Simulation(Scenario(robots=60, arena_radius=0.5))


def test_injected_bad_bond_is_caught():
    sim = Simulation(SHORT)
    try:
        one = sim.piece_types.index("1")
        three = sim.piece_types.index("3")
        sim.world.groups = lambda: [frozenset({one, three})]  # a 1-3 bond: not in the plan
        events = SimpleNamespace(locks=[("side", one, three)], unlocks=[])
        with pytest.raises(InvariantError) as err:
            sim._handle_events(17, 576, events)
    finally:
        sim.close()
    msg = str(err.value)
    assert "step 17" in msg and f"pieces {min(one, three)}, {max(one, three)}" in msg
    assert "plan-bonds-only" in msg


def test_injected_second_piece_on_a_bar_is_caught():
    sim = Simulation(SHORT)
    try:
        sim._handle_events(5, 192, SimpleNamespace(locks=[("bar", 0, 1)], unlocks=[]))
        with pytest.raises(InvariantError, match="one-assembly-per-robot"):
            sim._handle_events(6, 224, SimpleNamespace(locks=[("bar", 0, 2)], unlocks=[]))
    finally:
        sim.close()


def test_vectorised_directions_equal_the_worlds():
    import numpy as np

    sim = Simulation(Scenario(duration_s=8.0, seed=2))
    try:
        sim.run()
        body, world = sim.body, sim.world
        pos = body.positions()
        body.cache_forward()
        R, P = sim.n_robots, sim.n_pieces
        pts = np.array([[0.1, 0.2], [-0.3, 0.05], [0.4, -0.4]])
        for a in range(R + P):
            got = body.directions(np.full(len(pts), a), pts)
            ref = (
                world.robot_direction_to(a, pts) if a < R else world.piece_direction_to(a - R, pts)
            )
            assert np.array_equal(got, ref)
        assert np.array_equal(pos[:R], world.robot_poses()[:, :2])
    finally:
        sim.close()


def _bond_order(events):
    return [(r.reactants, r.product) for r in events[events.kind == "bond"].itertuples()]


def _first_completing(seeds, duration_s):
    for seed in seeds:
        summary = run_scenario(Scenario(seed=seed, duration_s=duration_s), None)
        if summary["completed"]:
            return summary
    return summary


def test_report_scenario_completes_quick():
    """CI version of the must-show: a seed completes the puzzle within 4 simulated minutes.

    Tries seeds in order and stops at the first that completes (usually the first).
    """
    summary = _first_completing((3, 2, 0, 5, 7), 240.0)
    assert summary["completed"] == 1 and summary["yield"] == 1.0
    # ends early, once the robots have released the final assembly
    assert summary["completion_time_s"] < summary["sim_time_s"] < summary["completion_time_s"] + 10
    events = summary["events_table"]
    order = _bond_order(events)
    assert sorted(order[:2]) == [("1+2", "5"), ("3+4", "6")]
    assert order[2:] == [("5+6", "7"), ("7+2", "8")]
    after = events[events.time_s >= summary["completion_time_s"]]
    released = after[(after.kind == "unlock") & (after.magnet == "bar")]
    assert len(released) == 2  # both robots detach after 7 + 2 -> 8 (report 3.1.9)
    assert "PIECE_8" in set(after[after.kind == "piece_state"].to_state)
    final = summary["species_table"]
    last = final[final.time_s == final.time_s.max()].set_index("species")["count"].to_dict()
    assert last == {"1": 0, "2": 0, "3": 0, "4": 0, "5": 0, "6": 0, "7": 0, "8": 1}


@pytest.mark.slow
def test_report_scenario_completes_in_8_of_10_seeds():
    """Must-show: the report's scenario completes in >= 8 of 10 seeds within 20 minutes."""
    from abm.controllers.states import PIECE_STATE_NAMES, ROBOT_STATE_NAMES

    done = 0
    robot_states, piece_states = set(), set()
    for seed in range(10):
        summary = run_scenario(Scenario(seed=seed, duration_s=1200.0), None)
        done += summary["completed"] == 1
        ev = summary["events_table"]
        robot_states |= set(ev[ev.kind == "robot_state"].to_state)
        piece_states |= set(ev[ev.kind == "piece_state"].to_state)
        if summary["completed"]:
            order = _bond_order(ev)
            assert order[-2:] == [("5+6", "7"), ("7+2", "8")]
    assert done >= 8
    assert robot_states == set(ROBOT_STATE_NAMES)  # every state visited
    assert piece_states | {"FREE"} == set(PIECE_STATE_NAMES)


def test_stochastic_strategy_is_wired():
    """The stochastic strategy is wired into the simulation (tests/test_abm_stochastic.py)."""
    sim = Simulation(Scenario(strategy="stochastic", duration_s=1.0))
    try:
        sim.run()
    finally:
        sim.close()
    assert [type(h).__name__ for h in sim.hooks] == ["StochasticAssembly"]


def test_strict_invariants_every_step_same_run():
    seed = _first_completing((3, 2, 0, 5, 7), 240.0)["seed"]
    sc = Scenario(seed=seed, duration_s=240.0)
    out = []
    for strict in (True, False):  # one world at a time (see docs/simulation.md)
        sim = Simulation(sc, strict_invariants=strict)
        try:
            sim.run()
        finally:
            sim.close()
        out.append(sim)
    a, b = out
    assert a.book.completed() == 1
    assert a.recorder.events_csv() == b.recorder.events_csv()


def test_claimed_pieces_doze_and_the_run_is_unchanged():
    """A CLAIMED piece with a free top magnet dozes (steps saved) until its lock or
    its timeout; the events equal those of stepping every piece every step."""
    sc = Scenario(duration_s=12.0, seed=1)
    runs = []
    for event_driven in (True, False):
        sim = Simulation(sc, event_driven=event_driven)
        dozed = 0

        def count(s, _k, _now):
            nonlocal dozed
            dozed += len(s.pieces.dozing_agent_ids())

        sim.step_hooks.append(count)
        try:
            sim.run()
        finally:
            sim.close()
        runs.append((sim.recorder.events_csv(), dozed))
    assert runs[0][0] == runs[1][0]
    assert "CLAIMED,FREE" in runs[0][0]  # a claim timed out while dozing
    assert runs[0][1] > 0 and runs[1][1] == 0


def test_failed_transitions_name_their_error_check():
    """``detail`` of a robot_state row: the error check that made it, only on failures."""
    from abm.controllers.states import FAILURE_REASONS

    summary = run_scenario(Scenario(robots=60, puzzles=12, duration_s=30.0, seed=3), None)
    rows = summary["events_table"]
    rows = rows[rows["kind"] == "robot_state"]
    why = rows[rows["detail"] != ""]
    assert set(why["detail"]) <= set(FAILURE_REASONS)
    assert {"claimed", "silence"} <= set(why["detail"])
    # every reason is on a transition back to a search state
    assert set(why["to_state"]) <= {"SEARCH_FOR_PIECE", "SEARCH_FOR_ROBOT"}
    # pick-ups and pairings that went on have no reason
    forward = rows[rows["to_state"].isin(["ALIGN_WITH_PIECE", "WAIT", "APPROACH_ROBOT"])]
    assert (forward["detail"] == "").all()
