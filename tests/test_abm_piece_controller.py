"""Every transition of the piece controller (report 3.2), no physics.

Each test builds hand-made :class:`PieceSensors` (top and side magnet status,
inbox) and reads the :class:`PieceCommand` and the state.
"""

from __future__ import annotations

import math

import pytest

from abm.controllers.io import PieceSensors, Received
from abm.controllers.messages import NO_ID, NO_TYPE, ROBOT, Message
from abm.controllers.piece import PieceController
from abm.controllers.states import CLAIMED_TIMEOUT_STEPS, PieceState, ProductState
from abm.errors import ScenarioError
from physics.puzzle import Puzzle
from reactions.plan import report_plan

PLAN = report_plan()
PUZZLE = Puzzle(PLAN)


class PS:
    """The piece states by the report's names (PIECE_<p> are product states)."""

    FREE, CLAIMED, ROTATING = PieceState.FREE, PieceState.CLAIMED, PieceState.ROTATING
    CARRIED, NULL_STATE = PieceState.CARRIED, PieceState.NULL_STATE
    PIECE_5, PIECE_6 = ProductState("5"), ProductState("6")
    PIECE_7, PIECE_8 = ProductState("7"), ProductState("8")

PID = 10
CARRIER = 2
OTHER = 3


def robot_msg(sender, state, piece_type=NO_TYPE, piece_id=NO_ID, partner_type=NO_TYPE,
              partner_id=NO_ID, flipped=False):  # fmt: skip
    return Message(sender, ROBOT, state, piece_type, piece_id, partner_type=partner_type,
                   partner_id=partner_id, piece_flipped=flipped)  # fmt: skip


def rec(message, direction=(0.0, 0.0, 1.0), distance=0.1):
    return Received(message, tuple(direction), distance)


class Drive:
    """Feeds one piece controller a hand-made step per call."""

    def __init__(self, ptype="1", pid=PID):
        self.c = PieceController(pid, ptype, PUZZLE)
        self.t = 0

    def __call__(self, *inbox, top=False, side=False):
        self.t += 1
        return self.c.step(PieceSensors(self.t, top, side, tuple(inbox)))

    @property
    def state(self):
        return self.c.state


def carrier(state, ptype="1", **kw):
    return robot_msg(CARRIER, state, ptype, PID, **kw)


def to_claimed(d):
    d(rec(carrier("ALIGN_WITH_PIECE", d.c.piece_type)))
    assert d.state is PS.CLAIMED


def to_rotating(d):
    to_claimed(d)
    d(rec(carrier("APPROACH_PIECE", d.c.piece_type)), top=True)
    assert d.state is PS.ROTATING


def to_carried(d):
    to_rotating(d)
    cmd = d(rec(carrier("ROTATE_PIECE", d.c.piece_type), (0.0, 0.0, 1.0)), top=True)
    assert d.state is PS.CARRIED
    return cmd


def searching(ptype, partner_type=NO_TYPE, partner_id=NO_ID, flipped=False, state=None):
    return rec(
        carrier(
            state or ("APPROACH_ROBOT" if partner_id != NO_ID else "SEARCH_FOR_ROBOT"),
            ptype,
            partner_type=partner_type,
            partner_id=partner_id,
            flipped=flipped,
        )
    )


def bond(d, partner_type, flipped=False):
    """Carried piece meets the partner's piece: the outward magnet locks."""
    to_carried(d)
    ptype = d.c.piece_type
    d(searching(ptype, partner_type, OTHER, flipped), top=True)
    return d(searching(ptype, partner_type, OTHER, flipped), top=True, side=True)


def approaching(sender, ptype, partner_id, pid=50):
    return rec(robot_msg(sender, "APPROACH_ROBOT", ptype, pid, partner_id=partner_id))


# --- 3.2.1 FREE -----------------------------------------------------------------------
def test_free_emits_id_and_state_and_sleeps():
    d = Drive("3")
    cmd = d()
    m = cmd.emit
    assert (m.sender, m.sender_kind, m.state, m.piece_type, m.piece_id) == (PID, "piece", "FREE",
                                                                            "3", PID)  # fmt: skip
    assert d.c.sleeping and d.c.beacon is m
    assert d().emit is m  # the same stored message every step


@pytest.mark.parametrize("state", ["ALIGN_WITH_PIECE", "APPROACH_PIECE", "ROTATE_PIECE"])
def test_free_claimed_by_robot_naming_its_id(state):
    d = Drive()
    cmd = d(rec(carrier(state)))
    assert d.state is PS.CLAIMED and d.c.claimed_by == CARRIER
    assert cmd.emit.state == "CLAIMED" and cmd.emit.claimed_by == CARRIER
    assert not d.c.sleeping


@pytest.mark.parametrize(
    "msg",
    [
        robot_msg(CARRIER, "ALIGN_WITH_PIECE", "1", PID + 1),  # another piece's id
        robot_msg(CARRIER, "SEARCH_FOR_PIECE", "1", PID),  # not a claiming state
        robot_msg(CARRIER, "SEARCH_FOR_ROBOT", "1", PID),
    ],
)
def test_free_ignores_other_messages(msg):
    d = Drive()
    d(rec(msg))
    assert d.state is PS.FREE


def test_unknown_piece_type_is_an_error():
    with pytest.raises(ScenarioError, match="base species"):
        PieceController(1, "9", PUZZLE)


# --- 3.2.2 CLAIMED --------------------------------------------------------------------
def test_claimed_top_magnet_locks_enters_rotating():
    d = Drive()
    to_claimed(d)
    cmd = d(rec(carrier("APPROACH_PIECE")))
    assert d.state is PS.CLAIMED and cmd.emit.state == "CLAIMED"
    d(top=True)
    assert d.state is PS.ROTATING


def test_claimed_timeout_200_reverts_to_free():
    d = Drive()
    to_claimed(d)
    for _ in range(CLAIMED_TIMEOUT_STEPS):
        d()
    assert d.state is PS.CLAIMED
    cmd = d()
    assert d.state is PS.FREE and cmd.emit.state == "FREE"


# --- 3.2.3 ROTATING -------------------------------------------------------------------
def test_rotating_emits_angle_to_the_carrier_and_enters_carried_when_oriented():
    d = Drive("1")
    to_rotating(d)
    x, z = math.sin(0.6), math.cos(0.6)
    other = rec(robot_msg(7, "SEARCH_FOR_PIECE"), (1.0, 0.0, 0.0))
    cmd = d(other, rec(carrier("ROTATE_PIECE"), (x, 0.0, z)), top=True)
    assert cmd.emit.state == "ROTATING" and cmd.emit.angle == pytest.approx(0.6)
    cmd = d(rec(carrier("ROTATE_PIECE"), (-0.6, 0.0, -0.8)), top=True)
    assert cmd.emit.angle == pytest.approx(math.atan2(-0.6, -0.8))
    cmd = d(rec(carrier("ROTATE_PIECE"), (0.2, 0.0, 0.98)), top=True)  # |z - 1| = 0.02
    assert d.state is PS.CARRIED
    assert cmd.emit.state == "CARRIED" and cmd.outward_face == "E"


def test_rotating_not_oriented_at_z_0_97():
    d = Drive()
    to_rotating(d)
    d(rec(carrier("ROTATE_PIECE"), (0.243, 0.0, 0.97)), top=True)
    assert d.state is PS.ROTATING


def test_rotating_without_carrier_message_emits_no_angle():
    d = Drive()
    to_rotating(d)
    cmd = d(top=True)
    assert cmd.emit.state == "ROTATING" and cmd.emit.angle is None


def test_rotating_top_magnet_unlocks_reverts_to_free():
    d = Drive()
    to_rotating(d)
    cmd = d(rec(carrier("ROTATE_PIECE"), (1.0, 0.0, 0.0)), top=False)
    assert d.state is PS.FREE and cmd.emit.state == "FREE" and d.c.claimed_by == NO_ID


# --- 3.2.4 CARRIED --------------------------------------------------------------------
@pytest.mark.parametrize("ptype,face", [("1", "E"), ("2", "W"), ("3", "E"), ("4", "W")])
def test_carried_arms_the_outward_face(ptype, face):
    assert to_carried(Drive(ptype)).outward_face == face


def test_carried_emits_only_while_its_robot_is_in_rotate_piece():
    d = Drive()
    to_carried(d)
    assert d(rec(carrier("ROTATE_PIECE")), top=True).emit.state == "CARRIED"
    assert d(rec(carrier("SEARCH_FOR_ROBOT")), top=True).emit is None
    assert d(top=True).emit is None


@pytest.mark.parametrize(
    "ptype,partner_type,state,face",
    [
        ("1", "2", PS.NULL_STATE, None),
        ("4", "3", PS.NULL_STATE, None),  # 4 never bonds again (docs/puzzle.md)
        ("3", "4", PS.PIECE_6, "W"),
        ("2", "1", PS.PIECE_5, "E"),
        ("2", "7", PS.PIECE_8, None),
    ],
)
def test_carried_outward_magnet_locks(ptype, partner_type, state, face):
    d = Drive(ptype)
    cmd = bond(d, partner_type, flipped=partner_type == "7")
    assert d.state == state
    assert cmd.outward_face == face
    assert d.c.sleeping is (state is PS.NULL_STATE)


def test_carried_piece_2_turned_by_pi_arms_e_and_back_arms_w():
    d = Drive("2")
    to_carried(d)
    assert d(searching("2", "7", OTHER, flipped=True), top=True).outward_face == "E"
    assert d(searching("2", "7", OTHER, flipped=True), top=True).outward_face is None
    assert d(searching("2", "1", OTHER, flipped=False), top=True).outward_face == "W"


def test_carried_piece_2_without_partner_type_goes_by_the_turn():
    d = Drive("2")
    to_carried(d)
    d(searching("2", flipped=True), top=True)
    d(searching("2", flipped=True), top=True, side=True)
    assert d.state == PS.PIECE_8


def test_carried_reading_after_arming_is_of_the_new_face():
    d = Drive("1")
    to_rotating(d)
    d(rec(carrier("ROTATE_PIECE")), top=True, side=True)  # enters CARRIED, arms E
    d(rec(carrier("SEARCH_FOR_ROBOT")), top=True, side=True)  # E locked
    assert d.state is PS.NULL_STATE


def test_carried_piece_dropped_reverts_to_free_and_disarms_its_face():
    d = Drive()
    to_carried(d)
    cmd = d(top=False)
    assert d.state is PS.FREE and cmd.emit.state == "FREE"
    assert cmd.disarm_side and d.c.outward_face is None
    to_rotating(d)
    assert not d(top=False).disarm_side  # nothing armed in ROTATING


# --- 3.2.5 - 3.2.8 PIECE_n and their Lock messages -------------------------------------
def locks(cmd):
    m = cmd.emit
    return None if m is None else (m.lock_type, m.lock_robot)


def test_piece_5_sends_lock_to_both_robots_in_turn_while_they_report_1_or_2():
    d = Drive("2")
    bond(d, "1")
    assert d.state == PS.PIECE_5
    mine = approaching(CARRIER, "2", OTHER, PID)
    theirs = approaching(OTHER, "1", CARRIER)
    stranger = approaching(8, "1", 9)  # another pair nearby
    got = {locks(d(mine, theirs, stranger, top=True)) for _ in range(4)}
    assert got == {("5", CARRIER), ("5", OTHER)}
    cmd = d(mine, theirs, top=True)
    assert cmd.emit.state == "PIECE_5" and cmd.emit.is_lock
    # the carrier has detached (type 0) and the other robot stores 5: no more Locks
    detached = rec(robot_msg(CARRIER, "SEPARATE_ROBOTS"))
    keeper = rec(robot_msg(OTHER, "SEPARATE_ROBOTS", "5", 40))
    cmd = d(detached, keeper, top=False)
    assert cmd.emit is None
    assert d(mine, theirs, top=False).emit is None  # never again to robots that moved on


def test_piece_5_learns_bond_robots_that_it_did_not_hear_before():
    d = Drive("2")
    to_carried(d)
    d(searching("2", "1", NO_ID), top=True, side=True)  # partner id unknown
    assert d.state == PS.PIECE_5
    got = {locks(d(approaching(CARRIER, "2", OTHER), approaching(OTHER, "1", CARRIER)))
           for _ in range(4)}  # fmt: skip
    assert got == {("5", CARRIER), ("5", OTHER)}


def test_piece_5_outward_magnet_locks_enters_piece_7_and_locks_5_and_6():
    d = Drive("2")
    bond(d, "1")
    holder = rec(robot_msg(OTHER, "SEARCH_FOR_ROBOT", "5", 40))
    d(holder)
    d(holder, side=False)
    six = 4
    d(rec(robot_msg(OTHER, "APPROACH_ROBOT", "5", 40, partner_type="6", partner_id=six)))
    cmd = d(side=True)
    assert d.state == PS.PIECE_7 and cmd.outward_face == "S"  # 2.S: where the second 2 bonds
    five, sixr = approaching(OTHER, "5", six, 40), approaching(six, "6", OTHER, 41)
    got = {locks(d(five, sixr, side=False)) for _ in range(4)}
    assert got == {("7", OTHER), ("7", six)}


def test_piece_6_sends_lock_6_and_enters_piece_7_when_its_w_face_locks():
    d = Drive("3")
    bond(d, "4")
    assert d.state == PS.PIECE_6
    got = {locks(d(approaching(CARRIER, "3", OTHER), approaching(OTHER, "4", CARRIER)))
           for _ in range(4)}  # fmt: skip
    assert got == {("6", CARRIER), ("6", OTHER)}
    d(rec(robot_msg(OTHER, "APPROACH_ROBOT", "6", 40, partner_type="5", partner_id=5)))
    d(side=True)
    assert d.state == PS.PIECE_7


def test_piece_5_arms_e_and_its_lock_enters_piece_7():
    d = Drive("2")
    assert bond(d, "1").outward_face == "E"
    d(side=False)
    assert d.state == PS.PIECE_5
    d(side=True)
    assert d.state == PS.PIECE_7


def test_piece_7_type_2_outward_lock_enters_piece_8():
    d = Drive("2")
    bond(d, "1")
    d(side=False)
    d(side=True)
    assert d.state == PS.PIECE_7  # and 2.S is armed: the next True reading is its lock
    d(side=False)
    d(side=True)
    assert d.state == PS.PIECE_8


def test_piece_3_in_piece_7_stays():
    d = Drive("3")
    bond(d, "4")
    d(side=False)
    d(side=True)
    assert d.state == PS.PIECE_7
    d(side=False)
    d(side=True)
    assert d.state == PS.PIECE_7


def test_piece_8_sends_lock_8_to_the_robots_carrying_2_and_7():
    d = Drive("2")
    bond(d, "7", flipped=True)
    assert d.state == PS.PIECE_8
    got = {locks(d(approaching(CARRIER, "2", OTHER), approaching(OTHER, "7", CARRIER)))
           for _ in range(4)}  # fmt: skip
    assert got == {("8", CARRIER), ("8", OTHER)}
    cmd = d(rec(robot_msg(CARRIER, "SEPARATE_ROBOTS")), rec(robot_msg(OTHER, "SEPARATE_ROBOTS")))
    assert cmd.emit is None


# --- 3.2.9 NULL_STATE -----------------------------------------------------------------
def test_null_state_does_nothing_forever():
    d = Drive("1")
    bond(d, "2")
    assert d.state is PS.NULL_STATE and d.c.sleeping
    for _ in range(5):
        cmd = d(approaching(CARRIER, "1", OTHER), top=False, side=False)
        assert cmd.emit is None and cmd.outward_face is None
    assert d.state is PS.NULL_STATE


def test_transitions_are_recorded_in_order_and_drained():
    d = Drive("2")
    bond(d, "1")
    path = [(a, b) for _, a, b in d.c.drain_transitions()]
    assert path == [
        (PS.FREE, PS.CLAIMED),
        (PS.CLAIMED, PS.ROTATING),
        (PS.ROTATING, PS.CARRIED),
        (PS.CARRIED, PS.PIECE_5),
    ]
    assert d.c.drain_transitions() == []


def test_rotating_follows_the_robot_that_holds_it_not_a_later_claimer():
    """Two robots approached the piece; the one that did not claim it locked it first.
    The piece turns for the robot in ROTATE_PIECE naming it, not for its claimer."""
    d = Drive("1")
    to_rotating(d)  # claimed by CARRIER, which is still approaching elsewhere
    claimer = rec(carrier("APPROACH_PIECE"), (1.0, 0.0, 0.0))
    holder = rec(robot_msg(OTHER, "ROTATE_PIECE", "1", PID), (math.sin(0.3), 0.0, math.cos(0.3)))
    cmd = d(claimer, holder, top=True)
    assert d.c.claimed_by == OTHER
    assert cmd.emit.angle == pytest.approx(0.3)
    cmd = d(claimer, rec(holder.message, (0.1, 0.0, 0.995)), top=True)
    assert d.state is PS.CARRIED and d.c.claimed_by == OTHER
    # carried: a robot in ROTATE_PIECE naming it no longer takes it over
    d(rec(robot_msg(7, "ROTATE_PIECE", "1", PID)), top=True)
    assert d.c.claimed_by == OTHER
