"""Stochastic strategy (issue 5), controllers' side: parameters, draws, roles, parts."""

from __future__ import annotations

import numpy as np
import pytest

from abm.controllers.io import PieceSensors, Received, RobotSensors
from abm.controllers.messages import NO_ID, NO_TYPE, PIECE, ROBOT, Message
from abm.controllers.registry import make_strategy
from abm.controllers.states import (
    SEPARATE_BACKUP_STEPS,
    SEPARATE_SPIN_STEPS,
    PieceState,
    ProductState,
    RobotState,
)
from abm.controllers.stochastic import (
    CONTROL_STEP_S,
    DEFAULT_BOND_PROB,
    DEFAULT_DETACH_RATE,
    StochasticPieceController,
    StochasticRobotController,
    StochasticStrategy,
)
from abm.controllers.strategy import PlannedStrategy
from abm.errors import AbmError, ScenarioError
from physics.puzzle import Puzzle
from reactions.builders import stochastic_network
from reactions.plan import report_plan

PLAN = report_plan()
PUZZLE = Puzzle(PLAN)
RS = RobotState


class PS:
    """The piece states by the report's names (PIECE_<p> are product states)."""

    FREE, CLAIMED, ROTATING = PieceState.FREE, PieceState.CLAIMED, PieceState.ROTATING
    CARRIED, NULL_STATE = PieceState.CARRIED, PieceState.NULL_STATE
    PIECE_5, PIECE_7 = ProductState("5"), ProductState("7")
FAR_IR = np.full(9, 7.0)
AHEAD = (0.0, 0.0, -1.0)
BOND = {b.name: b for b in PLAN.bonds}


# --- the strategy --------------------------------------------------------------------
def test_defaults_and_final_bond_never_breaks():
    s = StochasticStrategy(PUZZLE)
    assert s.name == "stochastic" and not s.pairs_robots
    assert s.bond_probability(BOND["1+2->5"]) == DEFAULT_BOND_PROB
    expected = DEFAULT_DETACH_RATE * CONTROL_STEP_S
    assert s.detach_probability(BOND["5+6->7"]) == pytest.approx(expected)
    assert s.detach_probability(BOND["7+2->8"]) == 0.0
    assert s.pairing_bond("1", "2") is None
    assert s.accepts_piece("5") and not s.accepts_piece("8")


def test_per_bond_parameters_map_onto_the_reaction_network():
    probs = {"1+2->5": 0.9, "3 + 4 -> 6": 0.8, "5+6->7": 0.7, "7+2->8": 0.6}
    rates = {"1+2->5": 0.01, "3+4->6": 0.02, "5+6->7": 0.03, "7+2->8": 0.04}
    s = StochasticStrategy(PUZZLE, bond_prob=probs, detach_rate=rates, release_final=False)
    params = s.network_parameters()
    assert params["bond_probability"]["3+4->6"] == 0.8
    assert params["detachment_rate"] == pytest.approx(rates)
    assert s.detach_probability(BOND["7+2->8"]) == pytest.approx(0.04 * CONTROL_STEP_S)
    net = stochastic_network(PLAN, 1, encounter_rate=0.1, **params)
    assert len(net.reactions) == 2 * len(PLAN.bonds)


def test_detach_prob_per_step_instead_of_rate():
    s = StochasticStrategy(PUZZLE, detach_prob=0.01)
    assert s.detachment_rate(BOND["1+2->5"]) == pytest.approx(0.01 / CONTROL_STEP_S)


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"bond_prob": 1.5}, "bond_prob"),
        ({"bond_prob": "high"}, "bond_prob"),
        ({"detach_rate": -1.0}, "detach_rate"),
        ({"bond_prob": {"1+2->5": 0.5}}, "no value for bonds"),
        ({"bond_prob": {"1+3->9": 0.5, "1+2->5": 0.5}}, "unknown bond"),
        ({"detach_rate": 0.1, "detach_prob": 0.1}, "not both"),
    ],
)
def test_bad_parameters_are_scenario_errors(kwargs, match):
    with pytest.raises(ScenarioError, match=match):
        StochasticStrategy(PUZZLE, **kwargs)


def test_draws_come_from_the_generator_only():
    s0, s1 = StochasticStrategy(PUZZLE, bond_prob=0.0), StochasticStrategy(PUZZLE, bond_prob=1.0)
    rng = np.random.default_rng(1)
    assert not any(s0.draw_bond(BOND["1+2->5"], rng) for _ in range(200))
    assert all(s1.draw_bond(BOND["1+2->5"], rng) for _ in range(200))
    half = StochasticStrategy(PUZZLE, bond_prob=0.5)
    a = [half.draw_bond(BOND["3+4->6"], np.random.default_rng(7)) for _ in range(3)]
    b = [half.draw_bond(BOND["3+4->6"], np.random.default_rng(7)) for _ in range(3)]
    assert a == b


def test_detach_draws_match_the_probability():
    s = StochasticStrategy(PUZZLE, detach_prob=0.2)
    bonds = [BOND["1+2->5"], BOND["5+6->7"]] * 10000
    broke = s.draw_detach(bonds, np.random.default_rng(3))
    assert broke.shape == (20000,)
    assert broke.mean() == pytest.approx(0.2, abs=0.01)  # 4.5 sigma


def test_make_strategy_by_name():
    assert isinstance(make_strategy("planned", PUZZLE), PlannedStrategy)
    s = make_strategy("stochastic", PUZZLE, bond_prob=0.25)
    assert isinstance(s, StochasticStrategy) and s.bond_probability(BOND["5+6->7"]) == 0.25
    with pytest.raises(ScenarioError, match="is unknown"):
        make_strategy("random", PUZZLE)


# --- the robot -----------------------------------------------------------------------
def rec(message, direction=AHEAD, distance=0.1):
    return Received(message, direction, distance)


class Drive:
    def __init__(self, robot_id=0, **params):
        self.c = StochasticRobotController(robot_id, PLAN, StochasticStrategy(PUZZLE, **params))
        self.t = 0

    def __call__(self, *inbox, locked=False, servo=0.0):
        self.t += 1
        return self.c.step(RobotSensors(self.t, FAR_IR, locked, servo, tuple(inbox)))


def wandering(ptype="1", pid=10, robot_id=0):
    d = Drive(robot_id)
    d(rec(Message(pid, PIECE, "FREE", ptype, pid)))
    d(rec(Message(pid, PIECE, "CLAIMED", ptype, pid)))
    d(locked=True)
    d(rec(Message(pid, PIECE, "CARRIED", ptype, pid)), locked=True)
    assert d.c.state is RS.SEARCH_FOR_ROBOT and d.c.carried_type == ptype
    return d


def test_robot_picks_up_any_free_species_and_wanders_without_pairing():
    d = wandering("5")
    other = Message(1, ROBOT, "SEARCH_FOR_ROBOT", "6", 11)
    for _ in range(50):
        cmd = d(rec(other), locked=True)
        assert cmd.left == pytest.approx(cmd.right) and cmd.left > 10
    assert d.c.state is RS.SEARCH_FOR_ROBOT and d.c.partner_id == NO_ID


def test_robot_wandering_loses_its_piece_reverts():
    d = wandering("2")
    d(locked=False)
    assert d.c.state is RS.SEARCH_FOR_PIECE


def test_keeper_carries_the_product_on():
    d = wandering("1")
    d.c.bonded(d.t, BOND["1+2->5"], partner_id=3)
    assert d.c.state is RS.SEPARATE_ROBOTS
    cmds = [d(locked=True) for _ in range(SEPARATE_BACKUP_STEPS + SEPARATE_SPIN_STEPS + 1)]
    assert all(c.magnet is None and c.servo_target is None for c in cmds)
    assert d.c.state is RS.SEARCH_FOR_ROBOT and d.c.carried_type == "5"


def test_detacher_releases_backs_up_spins_and_searches():
    d = wandering("2")
    d.c.bonded(d.t, BOND["1+2->5"])
    first = d(locked=True)
    assert first.magnet is False
    for _ in range(SEPARATE_BACKUP_STEPS + SEPARATE_SPIN_STEPS):
        d()
    assert d.c.state is RS.SEARCH_FOR_PIECE and d.c.carried_type == NO_TYPE


@pytest.mark.parametrize("ptype", ["7", "2"])
def test_both_release_a_final_product(ptype):
    d = wandering(ptype)
    d.c.bonded(d.t, BOND["7+2->8"])
    assert d(locked=True).magnet is False


def test_bonded_needs_a_wandering_robot_carrying_a_reactant():
    d = wandering("3")
    with pytest.raises(AbmError, match="cannot bond"):
        d.c.bonded(d.t, BOND["1+2->5"])
    with pytest.raises(AbmError, match="SEARCH_FOR_PIECE"):
        Drive().c.bonded(0, BOND["1+2->5"])


def test_broken_assembly_leaves_the_robot_its_part():
    d = wandering("1")
    d.c.bonded(d.t, BOND["1+2->5"])
    for _ in range(60):
        d(locked=True)
    d.c.broke(d.t, "1")
    assert d.c.carried_type == "1" and d(locked=True).emit.piece_type == "1"


# --- the piece -----------------------------------------------------------------------
class PDrive:
    def __init__(self, ptype="1", pid=10):
        self.c = StochasticPieceController(pid, ptype, PUZZLE)
        self.t = 0

    def __call__(self, *inbox, top=False, side=False):
        self.t += 1
        return self.c.step(PieceSensors(self.t, top, side, tuple(inbox)))


def carried_piece(ptype="1"):
    p = PDrive(ptype)
    robot = Message(2, ROBOT, "ALIGN_WITH_PIECE", ptype, 10)
    p(rec(robot))
    p(top=True)
    p(rec(Message(2, ROBOT, "ROTATE_PIECE", ptype, 10), (0.0, 0.0, 1.0)), top=True)
    assert p.c.state is PS.CARRIED
    return p


def test_piece_pick_up_is_the_planned_one_and_side_locks_are_the_simulations():
    p = carried_piece("2")
    p(top=True, side=True)
    assert p.c.state is PS.CARRIED
    p.c.joined(p.t, "5")
    assert p.c.state == PS.PIECE_5 and p.c.sleeping
    assert p(top=True, side=True).emit is None


def test_dropped_part_handle_turns_free_advertising_its_species():
    p = carried_piece("1")
    p.c.joined(p.t, "5")
    p.c.split(p.t, "5", held=False, handle=True)
    assert p.c.state is PS.FREE and p.c.beacon.piece_type == "5"
    cmd = p(rec(Message(4, ROBOT, "ALIGN_WITH_PIECE", "5", 10)))
    assert p.c.state is PS.CLAIMED and cmd.emit.piece_type == "5"


def test_split_parts_on_robots_and_on_the_floor():
    p = carried_piece("2")
    p.c.joined(p.t, "7")
    p.c.split(p.t, "5", held=False, handle=False)
    assert p.c.state == PS.PIECE_5
    q = carried_piece("1")
    q.c.joined(q.t, "5")
    q.c.split(q.t, "1", held=True, handle=True)
    assert q.c.state is PS.CARRIED and q.c.species == "1"
    r = carried_piece("2")
    r.c.joined(r.t, "5")
    r.c.split(r.t, "2", held=False, handle=True)
    assert r.c.state is PS.FREE and r.c.beacon.piece_type == "2"
    path = [(a, b) for _, a, b in r.c.drain_transitions()][-2:]
    assert path == [(PS.CARRIED, PS.PIECE_5), (PS.PIECE_5, PS.FREE)]
