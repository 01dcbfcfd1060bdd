"""Every transition and error check of the robot controller (report 3.1), no physics.

Each test builds hand-made :class:`RobotSensors` (IR values, magnet status,
servo angle, inbox) and reads the :class:`RobotCommand` and the state.
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np
import pytest

from abm.controllers.braitenberg import braitenberg_wheels
from abm.controllers.io import PieceSensors, Received, RobotSensors
from abm.controllers.messages import NO_ID, NO_TYPE, PIECE, ROBOT, Message
from abm.controllers.robot import PAIRING_GRACE_STEPS, RobotController, is_aligned, offset_target
from abm.controllers.states import (
    APPROACH_ROBOT_BACKUP_STEPS,
    BACKUP_STEPS,
    MESSAGE_SILENCE_STEPS,
    SEPARATE_BACKUP_STEPS,
    SEPARATE_SPIN_STEPS,
    SERVO_REST_STEPS,
    SPIN_SPEED_FAST,
    SPIN_SPEED_SLOW,
    SPIN_STALL_STEPS,
    STATE_TIMEOUT_STEPS,
    WHY_CLAIMED,
    WHY_PARTNER_LEFT,
    WHY_PIECE_LOST,
    WHY_SILENCE,
    WHY_TIMEOUT,
    RobotState,
)
from abm.controllers.strategy import PlannedStrategy
from physics.puzzle import Puzzle
from reactions.plan import report_plan

PLAN = report_plan()
PUZZLE = Puzzle(PLAN)
FAR_IR = np.full(9, 7.0)
AHEAD = (0.0, 0.0, -1.0)
RIGHT = (1.0, 0.0, 0.0)
RS = RobotState


# --- hand-made messages and sensors --------------------------------------------
def robot_msg(sender, state, piece_type=NO_TYPE, piece_id=NO_ID, partner_type=NO_TYPE,
              partner_id=NO_ID, flipped=False):  # fmt: skip
    return Message(sender, ROBOT, state, piece_type, piece_id, partner_type=partner_type,
                   partner_id=partner_id, piece_flipped=flipped)  # fmt: skip


def piece_msg(sender, state, piece_type="1", angle=None, claimed_by=NO_ID, lock_type=None,
              lock_robot=None):  # fmt: skip
    return Message(sender, PIECE, state, piece_type, sender, angle=angle, claimed_by=claimed_by,
                   lock_type=lock_type, lock_robot=lock_robot)  # fmt: skip


def rec(message, direction=AHEAD, distance=0.35):  # beyond PAIRING_CLEARANCE_M
    return Received(message, tuple(direction), distance)


class Drive:
    """Feeds one robot controller a hand-made step per call."""

    def __init__(self, robot_id=0):
        self.c = RobotController(robot_id, PLAN, PlannedStrategy(PUZZLE))
        self.t = 0

    def __call__(self, *inbox, locked=False, servo=0.0, ir=FAR_IR, bb=None):
        self.t += 1
        sensors = RobotSensors(self.t, ir, locked, servo, tuple(inbox), braitenberg=bb)
        return self.c.step(sensors)

    @property
    def state(self):
        return self.c.state


PIECE_ID = 10


def to_align_with_piece(d, ptype="1", pid=PIECE_ID):
    d(rec(piece_msg(pid, "FREE", ptype), RIGHT))
    assert d.state is RS.ALIGN_WITH_PIECE


def to_approach_piece(d, ptype="1", pid=PIECE_ID):
    to_align_with_piece(d, ptype, pid)
    cmd = d(rec(piece_msg(pid, "CLAIMED", ptype, claimed_by=d.c.robot_id)))
    assert d.state is RS.APPROACH_PIECE and cmd.magnet is True


def to_rotate_piece(d, ptype="1", pid=PIECE_ID):
    to_approach_piece(d, ptype, pid)
    d(locked=True)
    assert d.state is RS.ROTATE_PIECE


def to_search_for_robot(d, ptype="1", pid=PIECE_ID):
    to_rotate_piece(d, ptype, pid)
    d(rec(piece_msg(pid, "CARRIED", ptype)), locked=True)
    assert d.state is RS.SEARCH_FOR_ROBOT


KEEPS = {"5": ("1", "2"), "6": ("4", "3"), "7": ("6", "5")}  # product: (kept, joined)


def carrying(d, species):
    """Bring the robot to SEARCH_FOR_ROBOT carrying ``species`` the way the plan does."""
    if species not in KEEPS:
        to_search_for_robot(d, species)
        return
    kept, joined = KEEPS[species]
    helper = 90 + len(d.c.transitions)
    to_approach_robot(d, helper, kept, joined)
    d(rec(lock_msg(species, d.c.robot_id)), locked=True)
    target = d(locked=True).servo_target  # a new 7 is turned by -pi
    run_until_state_changes(d, 200, locked=True, servo=target or 0.0)
    assert d.state is RS.SEARCH_FOR_ROBOT and d.c.carried_type == species


def to_align_with_robot(d, partner, ptype, partner_type):
    carrying(d, ptype)
    d(rec(robot_msg(partner, "SEARCH_FOR_ROBOT", partner_type, 20)), locked=True)
    assert d.state is RS.ALIGN_WITH_ROBOT and d.c.partner_id == partner


def partner(sender, state, ptype, me):
    return robot_msg(sender, state, ptype, 20, partner_id=me)


PAIR_DISTANCE = 0.3


def facing(d, ptype, partner_type):
    """The partner's emitter direction at which this robot is aligned for the bond: dead
    ahead, or off it by the bonding faces' offset (the 7 of the T layout, docs/puzzle.md)."""
    role = 0 if d.c.is_robot1 else 1
    x = offset_target(d.c.strategy.pair_offset(ptype, partner_type, role), PAIR_DISTANCE)
    return (x, 0.0, -math.sqrt(1.0 - x * x))


def to_approach_robot(d, other, ptype, partner_type):
    """Run the ALIGN_WITH_ROBOT / WAIT choreography to APPROACH_ROBOT."""
    me = d.c.robot_id
    to_align_with_robot(d, other, ptype, partner_type)
    ahead = facing(d, ptype, partner_type)
    if me < other:  # robot 1 aligns, waits, follows robot 2 into APPROACH_ROBOT
        d(rec(partner(other, "ALIGN_WITH_ROBOT", partner_type, me), ahead, PAIR_DISTANCE),
          locked=True)  # fmt: skip
        assert d.state is RS.WAIT
        d(rec(partner(other, "APPROACH_ROBOT", partner_type, me), ahead, PAIR_DISTANCE),
          locked=True)  # fmt: skip
    else:  # robot 2 waits for robot 1, then aligns
        d(rec(partner(other, "ALIGN_WITH_ROBOT", partner_type, me), RIGHT), locked=True)
        assert d.state is RS.WAIT
        d(rec(partner(other, "WAIT", partner_type, me), RIGHT), locked=True)
        assert d.state is RS.ALIGN_WITH_ROBOT
        d(rec(partner(other, "WAIT", partner_type, me), ahead, PAIR_DISTANCE), locked=True)
    assert d.state is RS.APPROACH_ROBOT


def lock_msg(product, robot, sender=30):
    return piece_msg(sender, f"PIECE_{product}", "2", lock_type=product, lock_robot=robot)


def run_until_state_changes(d, limit, **kw):
    """Call ``d(**kw)`` until the state changes; return the commands issued."""
    start, commands = d.state, []
    for _ in range(limit):
        commands.append(d(**kw))
        if d.state is not start:
            return commands
    raise AssertionError(f"still {start} after {limit} steps")


# --- 3.1 messages ---------------------------------------------------------------
def test_emits_id_state_and_carried_piece_every_step():
    d = Drive(3)
    m = d().emit
    assert (m.sender, m.sender_kind, m.state, m.piece_type, m.piece_id) == (
        3, "robot", "SEARCH_FOR_PIECE", "0", -1,
    )  # fmt: skip
    to_align_with_piece(d, "4", 12)
    m = d(
        rec(piece_msg(12, "CLAIMED", "4")),
    ).emit
    assert (m.state, m.piece_type, m.piece_id) == ("APPROACH_PIECE", "4", 12)


# --- 3.1.1 SEARCH_FOR_PIECE --------------------------------------------------------
def test_search_for_piece_follows_braitenberg():
    d = Drive()
    cmd = d()
    assert (cmd.left, cmd.right) == pytest.approx(braitenberg_wheels(FAR_IR))
    assert cmd.left == pytest.approx(10.65, abs=0.01)
    assert d.state is RS.SEARCH_FOR_PIECE


def test_search_for_piece_uses_precomputed_braitenberg():
    cmd = Drive()(bb=(1.5, -2.5))
    assert (cmd.left, cmd.right) == (1.5, -2.5)


def test_search_for_piece_free_piece_stops_and_aligns_nearest():
    d = Drive()
    far = rec(piece_msg(11, "FREE", "3"), distance=0.3)
    near = rec(piece_msg(12, "FREE", "2"), distance=0.2)
    cmd = d(far, near)
    assert d.state is RS.ALIGN_WITH_PIECE
    assert (cmd.left, cmd.right) == (0.0, 0.0)
    assert (d.c.carried_type, d.c.carried_id) == ("2", 12)
    assert d.c.transitions == [(1, RS.SEARCH_FOR_PIECE, RS.ALIGN_WITH_PIECE, "")]


def test_search_for_piece_ignores_claimed_pieces_and_robots():
    d = Drive()
    d(rec(piece_msg(11, "CLAIMED")), rec(robot_msg(1, "SEARCH_FOR_PIECE")))
    assert d.state is RS.SEARCH_FOR_PIECE


# --- 3.1.2 ALIGN_WITH_PIECE ---------------------------------------------------------
def test_align_with_piece_spins_until_aligned_then_approaches():
    d = Drive()
    to_align_with_piece(d)
    cmd = d(rec(piece_msg(PIECE_ID, "CLAIMED", claimed_by=0), RIGHT))
    assert cmd.left == -cmd.right and cmd.left > 0  # emitter to the right: clockwise
    assert d.state is RS.ALIGN_WITH_PIECE
    cmd = d(rec(piece_msg(PIECE_ID, "CLAIMED", claimed_by=0), (-0.6, 0.0, 0.8)))
    assert cmd.left == -cmd.right and cmd.right > 0  # to the left, behind: counter-clockwise
    cmd = d(rec(piece_msg(PIECE_ID, "CLAIMED", claimed_by=0), AHEAD))
    assert d.state is RS.APPROACH_PIECE and cmd.magnet is True


def test_spin_slows_near_alignment_and_reverses_when_blocked():
    d = Drive()
    to_align_with_piece(d)
    near = rec(piece_msg(PIECE_ID, "CLAIMED", claimed_by=0), (0.3, 0.0, -0.95))
    fast = d(rec(piece_msg(PIECE_ID, "CLAIMED", claimed_by=0), (0.8, 0.0, 0.6))).left
    slow = d(near).left
    assert fast == SPIN_SPEED_FAST and slow == SPIN_SPEED_SLOW
    # the bearing does not change: the turn is blocked, the spin is reversed
    cmds = [d(near) for _ in range(SPIN_STALL_STEPS + 1)]
    assert cmds[-2].left > 0 and cmds[-1].left < 0
    # the bearing changes: it keeps going the new way
    turning = [(0.3 - 0.05 * k, 0.0, -math.sqrt(1 - (0.3 - 0.05 * k) ** 2)) for k in range(5)]
    for direction in turning:
        assert d(rec(piece_msg(PIECE_ID, "CLAIMED", claimed_by=0), direction)).left < 0


def test_alignment_tolerances_are_the_reports():
    assert is_aligned((0.039, 0.0, -0.9992))
    assert not is_aligned((0.041, 0.0, -0.9991))
    assert is_aligned((0.0, 0.0, -0.971))
    assert not is_aligned((0.0, 0.24, -0.969))


def last_why(d) -> str:
    """The reason recorded with the robot's last transition ("" unless an error check)."""
    return d.c.transitions[-1][3]


def test_align_with_piece_timeout_backs_up_200_then_searches():
    d = Drive()
    to_align_with_piece(d)
    not_aligned = rec(piece_msg(PIECE_ID, "CLAIMED", claimed_by=0), RIGHT)
    for _ in range(STATE_TIMEOUT_STEPS):
        d(not_aligned)
    assert d.state is RS.ALIGN_WITH_PIECE
    cmds = [d(not_aligned) for _ in range(BACKUP_STEPS)]
    assert all(c.left < 0 and c.left == c.right for c in cmds)
    assert d.state is RS.ALIGN_WITH_PIECE  # still backing up
    d()
    assert d.state is RS.SEARCH_FOR_PIECE and d.c.carried_id == NO_ID
    assert last_why(d) == WHY_TIMEOUT


def test_align_with_piece_no_message_for_30_steps_reverts():
    d = Drive()
    to_align_with_piece(d)
    for _ in range(MESSAGE_SILENCE_STEPS):
        d()
    assert d.state is RS.ALIGN_WITH_PIECE
    d()
    assert d.state is RS.SEARCH_FOR_PIECE
    assert last_why(d) == WHY_SILENCE


def test_align_with_piece_gives_up_a_piece_claimed_by_another_robot():
    d = Drive()
    to_align_with_piece(d)
    d(rec(piece_msg(PIECE_ID, "CLAIMED", claimed_by=5), RIGHT))
    assert d.state is RS.SEARCH_FOR_PIECE
    assert last_why(d) == WHY_CLAIMED


# --- 3.1.3 APPROACH_PIECE -------------------------------------------------------------
def test_approach_piece_moves_forward_until_magnet_locks():
    d = Drive()
    to_approach_piece(d)
    cmd = d()
    assert cmd.left == cmd.right > 0
    d(locked=True)
    assert d.state is RS.ROTATE_PIECE


def test_approach_steers_towards_the_target_emitter():
    d = Drive()
    to_approach_piece(d)
    right = d(rec(piece_msg(PIECE_ID, "CLAIMED", claimed_by=0), (0.1, 0.0, -0.995)))
    assert right.left > right.right > 0  # emitter to the right: veer right
    straight = d(rec(piece_msg(PIECE_ID + 1, "FREE")))  # not the target
    assert straight.left == straight.right > 0
    e = Drive(0)
    to_approach_robot(e, 4, "1", "2")
    left = e(rec(partner(4, "APPROACH_ROBOT", "2", 0), (-0.1, 0.0, -0.995)), locked=True)
    assert 0 < left.left < left.right


def test_approach_piece_timeout_backs_up_200_then_searches():
    d = Drive()
    to_approach_piece(d)
    for _ in range(STATE_TIMEOUT_STEPS):
        d()
    cmd = d()
    assert cmd.magnet is False and cmd.left < 0
    for _ in range(BACKUP_STEPS - 1):
        assert d().left < 0
    d()
    assert d.state is RS.SEARCH_FOR_PIECE
    assert last_why(d) == WHY_TIMEOUT


# --- 3.1.4 ROTATE_PIECE ---------------------------------------------------------------
def test_rotate_piece_turns_servo_by_the_piece_angle_then_searches_for_robot():
    d = Drive()
    to_rotate_piece(d)
    cmd = d(rec(piece_msg(PIECE_ID, "ROTATING", angle=0.5)), locked=True, servo=0.2)
    assert cmd.servo_target == pytest.approx(0.7)
    assert (cmd.left, cmd.right) == (0.0, 0.0)
    # servo not settled yet: the target is held
    cmd = d(rec(piece_msg(PIECE_ID, "ROTATING", angle=0.3)), locked=True, servo=0.4)
    assert cmd.servo_target is None
    # settled, but the piece has not caught up yet: the target is held
    for _ in range(SERVO_REST_STEPS):
        cmd = d(rec(piece_msg(PIECE_ID, "ROTATING", angle=-0.1)), locked=True, servo=0.7)
        assert cmd.servo_target is None
    # rested: a fresh angle sets a fresh target
    cmd = d(rec(piece_msg(PIECE_ID, "ROTATING", angle=-0.1)), locked=True, servo=0.7)
    assert cmd.servo_target == pytest.approx(0.6)
    d(rec(piece_msg(PIECE_ID, "CARRIED")), locked=True, servo=0.6)
    assert d.state is RS.SEARCH_FOR_ROBOT and d.c.carried_type == "1"


def test_rotate_piece_ignores_other_pieces():
    d = Drive()
    to_rotate_piece(d)
    cmd = d(rec(piece_msg(PIECE_ID + 1, "CARRIED", angle=0.4)), locked=True)
    assert d.state is RS.ROTATE_PIECE and cmd.servo_target is None


def test_rotate_piece_timeout_unlocks_backs_up_then_searches():
    d = Drive()
    to_rotate_piece(d)
    for _ in range(STATE_TIMEOUT_STEPS):
        d(locked=True)
    cmd = d(locked=True)
    assert cmd.magnet is False and cmd.left < 0
    cmds = run_until_state_changes(d, BACKUP_STEPS + 1)
    assert len(cmds) == BACKUP_STEPS
    assert d.state is RS.SEARCH_FOR_PIECE
    assert last_why(d) == WHY_TIMEOUT


# --- 3.1.5 SEARCH_FOR_ROBOT -----------------------------------------------------------
def test_search_for_robot_follows_braitenberg_while_carrying():
    d = Drive()
    to_search_for_robot(d)
    cmd = d(locked=True)
    assert (cmd.left, cmd.right) == pytest.approx(braitenberg_wheels(FAR_IR))
    assert d().emit is not None


def test_search_for_robot_lost_piece_reverts_to_search_for_piece():
    d = Drive()
    to_search_for_robot(d)
    cmd = d(locked=False)
    assert d.state is RS.SEARCH_FOR_PIECE and cmd.magnet is False
    assert d.c.carried_type == NO_TYPE
    assert last_why(d) == WHY_PIECE_LOST


def test_search_for_robot_stops_for_compatible_robot():
    d = Drive(0)
    to_search_for_robot(d, "1")
    cmd = d(rec(robot_msg(4, "SEARCH_FOR_ROBOT", "2", 21)), locked=True)
    assert d.state is RS.ALIGN_WITH_ROBOT
    assert (cmd.left, cmd.right) == (0.0, 0.0)
    assert (d.c.partner_id, d.c.partner_type, d.c.is_robot1) == (4, "2", True)
    m = d(locked=True).emit
    assert (m.partner_id, m.partner_type) == (4, "2")


@pytest.mark.parametrize(
    "other",
    [
        robot_msg(4, "SEARCH_FOR_ROBOT", "3", 21),  # 1 + 3 is not in the plan
        robot_msg(4, "ALIGN_WITH_ROBOT", "2", 21),  # not searching
        robot_msg(4, "SEARCH_FOR_ROBOT", "2", 21, partner_id=7),  # pairing with another
        robot_msg(4, "SEARCH_FOR_PIECE"),
    ],
)
def test_search_for_robot_ignores_incompatible_or_busy_robots(other):
    d = Drive(0)
    to_search_for_robot(d, "1")
    d(rec(other), locked=True)
    assert d.state is RS.SEARCH_FOR_ROBOT


def test_piece_2_turned_by_pi_for_a_7_and_back_for_a_1():
    d = Drive(0)
    to_search_for_robot(d, "2")
    cmd = d(rec(robot_msg(5, "SEARCH_FOR_ROBOT", "7", 22)), locked=True, servo=0.3)
    assert cmd.servo_target == pytest.approx(0.3 + math.pi) and d.c.flipped
    assert d(locked=True, servo=0.3 + math.pi).emit.piece_flipped
    # fails to lock to the 7: back to SEARCH_FOR_ROBOT, still turned
    for _ in range(MESSAGE_SILENCE_STEPS + 1):
        d(locked=True, servo=0.3 + math.pi)
    assert d.state is RS.SEARCH_FOR_ROBOT and d.c.flipped
    # meets a 7 again: no second turn
    cmd = d(rec(robot_msg(5, "SEARCH_FOR_ROBOT", "7", 22)), locked=True, servo=0.3 + math.pi)
    assert cmd.servo_target is None
    for _ in range(MESSAGE_SILENCE_STEPS + 1):
        d(locked=True, servo=0.3 + math.pi)
    # meets a 1: turned back
    cmd = d(rec(robot_msg(6, "SEARCH_FOR_ROBOT", "1", 23)), locked=True, servo=0.3 + math.pi)
    assert cmd.servo_target == pytest.approx(0.3) and not d.c.flipped


def test_piece_2_meeting_a_1_unturned_is_not_turned():
    d = Drive(0)
    to_search_for_robot(d, "2")
    cmd = d(rec(robot_msg(6, "SEARCH_FOR_ROBOT", "1", 23)), locked=True)
    assert cmd.servo_target is None and d.state is RS.ALIGN_WITH_ROBOT


# --- 3.1.6 ALIGN_WITH_ROBOT and 3.1.7 WAIT ----------------------------------------------
def test_robot_1_aligns_with_robot_2_then_waits():
    d = Drive(0)
    to_align_with_robot(d, 4, "1", "2")
    cmd = d(rec(partner(4, "ALIGN_WITH_ROBOT", "2", 0), RIGHT), locked=True)
    assert cmd.left == -cmd.right != 0 and d.state is RS.ALIGN_WITH_ROBOT
    d(rec(partner(4, "WAIT", "2", 0), AHEAD), locked=True)
    assert d.state is RS.WAIT


def test_robot_2_stops_and_waits_when_robot_1_aligns():
    d = Drive(4)
    to_align_with_robot(d, 0, "2", "1")
    assert not d.c.is_robot1
    cmd = d(rec(partner(0, "SEARCH_FOR_ROBOT", "1", -1), RIGHT), locked=True)
    assert (cmd.left, cmd.right) == (0.0, 0.0) and d.state is RS.ALIGN_WITH_ROBOT
    d(rec(partner(0, "ALIGN_WITH_ROBOT", "1", 4), RIGHT), locked=True)
    assert d.state is RS.WAIT


def test_robot_2_realigns_when_robot_1_waits_then_approaches():
    d = Drive(4)
    to_align_with_robot(d, 0, "2", "1")
    d(rec(partner(0, "ALIGN_WITH_ROBOT", "1", 4), RIGHT), locked=True)
    cmd = d(rec(partner(0, "ALIGN_WITH_ROBOT", "1", 4), RIGHT), locked=True)
    assert d.state is RS.WAIT and (cmd.left, cmd.right) == (0.0, 0.0)
    d(rec(partner(0, "WAIT", "1", 4), RIGHT), locked=True)
    assert d.state is RS.ALIGN_WITH_ROBOT
    cmd = d(rec(partner(0, "WAIT", "1", 4), RIGHT), locked=True)
    assert cmd.left == -cmd.right != 0  # aligning with robot 1's emitter
    d(rec(partner(0, "WAIT", "1", 4), AHEAD), locked=True)
    assert d.state is RS.APPROACH_ROBOT


def test_robot_1_in_wait_follows_robot_2_into_approach():
    d = Drive(0)
    to_approach_robot(d, 4, "1", "2")
    cmd = d(locked=True)
    assert cmd.left == cmd.right > 0


def test_robot_1_wait_ignores_robot_2_still_aligning():
    d = Drive(0)
    to_align_with_robot(d, 4, "1", "2")
    d(rec(partner(4, "WAIT", "2", 0)), locked=True)
    d(rec(partner(4, "ALIGN_WITH_ROBOT", "2", 0)), locked=True)
    d(rec(partner(4, "WAIT", "2", 0)), locked=True)
    assert d.state is RS.WAIT


@pytest.mark.parametrize("me,other", [(0, 4), (4, 0)])
def test_align_with_robot_timeout_backs_up_200(me, other):
    d = Drive(me)
    to_align_with_robot(d, other, "1" if me < other else "2", "2" if me < other else "1")
    keep = rec(partner(other, "SEARCH_FOR_ROBOT", "2", me), RIGHT)
    keep = rec(partner(other, "ALIGN_WITH_ROBOT" if me < other else "APPROACH_ROBOT",
                       "2", me), RIGHT)  # fmt: skip
    for _ in range(STATE_TIMEOUT_STEPS):
        d(keep, locked=True)
    assert d.state is RS.ALIGN_WITH_ROBOT
    cmds = run_until_state_changes(d, BACKUP_STEPS + 2, locked=True)
    assert len(cmds) == BACKUP_STEPS + 1 and all(c.left < 0 for c in cmds[:-1])
    assert d.state is RS.SEARCH_FOR_ROBOT and d.c.partner_id == NO_ID
    assert last_why(d) == WHY_TIMEOUT


def test_align_with_robot_silence_reverts_to_search_for_robot():
    d = Drive(0)
    to_align_with_robot(d, 4, "1", "2")
    for _ in range(MESSAGE_SILENCE_STEPS):
        d(locked=True)
    assert d.state is RS.ALIGN_WITH_ROBOT
    d(locked=True)
    assert d.state is RS.SEARCH_FOR_ROBOT
    assert last_why(d) == WHY_SILENCE


def test_wait_timeout_backs_up_200_then_searches_for_robot():
    d = Drive(0)
    to_align_with_robot(d, 4, "1", "2")
    d(rec(partner(4, "WAIT", "2", 0)), locked=True)
    assert d.state is RS.WAIT
    for _ in range(STATE_TIMEOUT_STEPS):
        d(rec(partner(4, "ALIGN_WITH_ROBOT", "2", 0)), locked=True)
    assert d.state is RS.WAIT
    cmds = run_until_state_changes(d, BACKUP_STEPS + 2, locked=True)
    assert len(cmds) == BACKUP_STEPS + 1
    assert d.state is RS.SEARCH_FOR_ROBOT
    assert last_why(d) == WHY_TIMEOUT


def test_wait_silence_reverts_to_search_for_robot():
    d = Drive(4)
    to_align_with_robot(d, 0, "2", "1")
    d(rec(partner(0, "ALIGN_WITH_ROBOT", "1", 4)), locked=True)
    assert d.state is RS.WAIT
    for _ in range(MESSAGE_SILENCE_STEPS):
        d(locked=True)
    assert d.state is RS.WAIT
    d(locked=True)
    assert d.state is RS.SEARCH_FOR_ROBOT
    assert last_why(d) == WHY_SILENCE


def _backs_up_then_searches_for_robot(d, first):
    """A robot leaving a pairing its partner left: backs up BACKUP_STEPS, as after a timeout."""
    assert first.left < 0 and first.right < 0 and d.c.partner_id == NO_ID
    cmds = run_until_state_changes(d, BACKUP_STEPS + 2, locked=True)
    assert len(cmds) == BACKUP_STEPS
    assert all(c.left < 0 and c.right < 0 for c in cmds[:-1])
    assert d.state is RS.SEARCH_FOR_ROBOT and d.c.carried_type == "1"
    assert last_why(d) == WHY_PARTNER_LEFT


def test_partner_pairing_with_another_robot_breaks_the_pair():
    d = Drive(0)
    to_align_with_robot(d, 4, "1", "2")
    first = d(rec(partner(4, "ALIGN_WITH_ROBOT", "2", 9)), locked=True)
    _backs_up_then_searches_for_robot(d, first)


@pytest.mark.parametrize("state", ["SEARCH_FOR_ROBOT", "WAIT"])
def test_partner_without_partner_after_the_grace_breaks_the_pair(state):
    d = Drive(0)
    to_align_with_robot(d, 4, "1", "2")
    gone = rec(robot_msg(4, state, "2", 20), RIGHT)  # no partner: searching, or backing up
    for _ in range(PAIRING_GRACE_STEPS):
        d(gone, locked=True)
    assert d.state is not RS.SEARCH_FOR_ROBOT and d.c.partner_id == 4
    _backs_up_then_searches_for_robot(d, d(gone, locked=True))


# --- 3.1.8 APPROACH_ROBOT ----------------------------------------------------------------
def test_approach_robot_lock_addressed_to_me_separates():
    d = Drive(0)
    to_approach_robot(d, 4, "1", "2")
    d(rec(lock_msg("5", 4)), locked=True)  # addressed to the other robot
    assert d.state is RS.APPROACH_ROBOT
    cmd = d(rec(lock_msg("5", 0)), locked=True)
    assert d.state is RS.SEPARATE_ROBOTS and (cmd.left, cmd.right) == (0.0, 0.0)
    assert d.c.lock_type == "5"


def test_approach_robot_timeout_backs_up_350():
    d = Drive(0)
    to_approach_robot(d, 4, "1", "2")
    for _ in range(STATE_TIMEOUT_STEPS):
        d(locked=True)
    assert d.state is RS.APPROACH_ROBOT
    cmds = run_until_state_changes(d, APPROACH_ROBOT_BACKUP_STEPS + 2, locked=True)
    assert len(cmds) == APPROACH_ROBOT_BACKUP_STEPS + 1
    assert all(c.left < 0 and c.magnet is None for c in cmds[:-1])
    assert d.state is RS.SEARCH_FOR_ROBOT and d.c.carried_type == "1"
    assert last_why(d) == WHY_TIMEOUT


# --- 3.1.9 SEPARATE_ROBOTS ---------------------------------------------------------------
def separate(me, other, ptype, partner_type, product, servo=0.0):
    d = Drive(me)
    to_approach_robot(d, other, ptype, partner_type)
    d(rec(lock_msg(product, me)), locked=True, servo=servo)
    assert d.state is RS.SEPARATE_ROBOTS
    return d


@pytest.mark.parametrize(
    "ptype,partner_type,product", [("2", "1", "5"), ("3", "4", "6"), ("5", "6", "7")]
)
def test_robot_carrying_2_3_or_5_detaches_backs_spins_and_searches_for_piece(
    ptype, partner_type, product
):
    d = separate(4, 0, ptype, partner_type, product)
    cmd = d(locked=True)
    assert cmd.magnet is False
    cmds = [cmd, *run_until_state_changes(d, 60, locked=False)]
    back = cmds[:SEPARATE_BACKUP_STEPS]
    spin = cmds[SEPARATE_BACKUP_STEPS : SEPARATE_BACKUP_STEPS + SEPARATE_SPIN_STEPS]
    assert all(c.left == c.right < 0 for c in back)
    assert all(c.left == -c.right != 0 for c in spin)
    assert len(cmds) == SEPARATE_BACKUP_STEPS + SEPARATE_SPIN_STEPS + 1
    assert d.state is RS.SEARCH_FOR_PIECE and d.c.carried_type == NO_TYPE
    assert d.c.transitions[-1][1:] == (RS.SEPARATE_ROBOTS, RS.SEARCH_FOR_PIECE, "")


@pytest.mark.parametrize("ptype,partner_type,product", [("1", "2", "5"), ("4", "3", "6")])
def test_robot_carrying_1_or_4_stores_new_type_and_searches_for_robot(ptype, partner_type, product):
    d = separate(0, 4, ptype, partner_type, product)
    cmds = run_until_state_changes(d, 200, locked=True)
    assert all(c.magnet is None and (c.left, c.right) == (0, 0) for c in cmds)
    assert all(c.servo_target is None for c in cmds)
    assert len(cmds) == SEPARATE_BACKUP_STEPS + SEPARATE_SPIN_STEPS
    assert d.state is RS.SEARCH_FOR_ROBOT
    assert d.c.carried_type == product and d.c.partner_id == NO_ID
    assert d.c.carried_id == PIECE_ID


def test_robot_carrying_6_stores_7_and_turns_it_by_minus_half_pi():
    """Report 3.1.9 turns the new 7 by -pi (its chain design); the T layout that makes
    3.2.7 fire needs -pi/2 to point 2.S forward (docs/puzzle.md)."""
    d = separate(0, 4, "6", "5", "7", servo=0.2)
    cmd = d(locked=True, servo=0.2)
    assert cmd.servo_target == pytest.approx(0.2 - math.pi / 2) and cmd.magnet is None
    assert d.c.carried_type == "7"
    for _ in range(100):  # waits while the servo has not settled
        d(locked=True, servo=0.0)
    assert d.state is RS.SEPARATE_ROBOTS
    d(locked=True, servo=0.2 - math.pi / 2)
    assert d.state is RS.SEARCH_FOR_ROBOT and d.c.carried_type == "7"


@pytest.mark.parametrize("me,ptype,partner_type", [(0, "7", "2"), (4, "2", "7")])
def test_both_robots_detach_after_7_plus_2(me, ptype, partner_type):
    d = separate(me, 4 - me, ptype, partner_type, "8")
    assert d(locked=True).magnet is False
    run_until_state_changes(d, 60)
    assert d.state is RS.SEARCH_FOR_PIECE and d.c.carried_type == NO_TYPE


def test_new_piece_carried_on_to_the_next_bond():
    """A robot that formed a 5 pairs for 5 + 6 and keeps nothing after it."""
    d = separate(0, 4, "1", "2", "5")
    run_until_state_changes(d, 200, locked=True)
    d(rec(robot_msg(6, "SEARCH_FOR_ROBOT", "6", 25)), locked=True)
    assert d.state is RS.ALIGN_WITH_ROBOT and d.c.partner_type == "6"


def test_transitions_are_drained():
    d = Drive()
    to_align_with_piece(d)
    assert d.c.drain_transitions() == [(1, RS.SEARCH_FOR_PIECE, RS.ALIGN_WITH_PIECE, "")]
    assert d.c.drain_transitions() == []


# --- scripted choreography: two robots, two pieces, a fake radio and kinematics ----------
class FakeWorld:
    """Planar kinematics, bar and side magnets and a radio, just enough for 1 + 2 -> 5.

    Geometry as physics/ (bar 0.11 m, square pieces of side 0.05 m, faces W at
    -x, E at +x); radio delivers every packet at the next step to every other
    agent, with the emitter direction in the receiver's report frame.
    """

    DT, WHEEL_R, TRACK, BAR, HALF = 0.032, 0.0212, 0.09156, 0.11, 0.025
    FACE_ANGLE: ClassVar = {"E": 0.0, "N": math.pi / 2, "W": math.pi, "S": -math.pi / 2}
    DEFAULT_FACE: ClassVar = {"1": "E", "2": "W", "3": "E", "4": "W"}
    BONDS = ({("1", "E"), ("2", "W")}, {("3", "E"), ("4", "W")})

    def __init__(self, robots, pieces):
        from abm.controllers.piece import PieceController

        self.rpose = [list(p) for p in robots]
        self.ppose = [list(p[1:]) for p in pieces]
        self.ptype = [p[0] for p in pieces]
        n = len(robots)
        self.robots = [RobotController(r, PLAN, PlannedStrategy(PUZZLE)) for r in range(n)]
        self.pieces = [PieceController(n + q, t, PUZZLE) for q, t in enumerate(self.ptype)]
        self.servo = [0.0] * n
        self.servo_target = [0.0] * n
        self.armed = [False] * n
        self.held: list[tuple[int, float] | None] = [None] * n
        self.outward: list[str | None] = [None] * len(pieces)
        self.side: set[tuple[int, str]] = set()
        self.packets: list[tuple[int, Message]] = []
        self.log: list[tuple[int, str, str, str]] = []
        self.t = 0

    def position(self, agent):
        n = len(self.rpose)
        return self.rpose[agent][:2] if agent < n else self.ppose[agent - n][:2]

    def forward(self, agent):
        n = len(self.rpose)
        if agent < n:
            return self.rpose[agent][2]
        q = agent - n
        face = self.outward[q] or self.DEFAULT_FACE[self.ptype[q]]
        return self.ppose[q][2] + self.FACE_ANGLE[face]

    def direction(self, receiver, emitter):
        (x0, y0), (x1, y1), f = (
            self.position(receiver),
            self.position(emitter),
            self.forward(receiver),
        )
        dx, dy = x1 - x0, y1 - y0
        ahead = dx * math.cos(f) + dy * math.sin(f)
        left = -dx * math.sin(f) + dy * math.cos(f)
        n = math.hypot(ahead, left)
        return (-left / n, 0.0, -ahead / n), n

    def inbox(self, me):
        out = []
        for sender, msg in self.packets:
            if sender != me:
                d, dist = self.direction(me, sender)
                out.append(Received(msg, d, dist))
        return tuple(out)

    def step(self):
        self.t += 1
        n = len(self.robots)
        emitted, wheels = [], []
        for r, c in enumerate(self.robots):
            before = c.state
            s = RobotSensors(self.t, FAR_IR, self.held[r] is not None, self.servo[r], self.inbox(r))
            cmd = c.step(s)
            if c.state is not before:
                self.log.append((self.t, f"robot{r}", before.value, c.state.value))
            wheels.append((cmd.left, cmd.right))
            if cmd.servo_target is not None:
                self.servo_target[r] = cmd.servo_target
            if cmd.magnet is not None:
                self.armed[r] = cmd.magnet
                if not cmd.magnet:
                    self.held[r] = None
            emitted.append((r, cmd.emit))
        for q, c in enumerate(self.pieces):
            before = c.state
            top = any(h is not None and h[0] == q for h in self.held)
            side = (q, self.outward[q]) in self.side
            cmd = c.step(PieceSensors(self.t, top, side, self.inbox(n + q)))
            if c.state is not before:
                self.log.append((self.t, f"piece{n + q}", before.value, c.state.value))
            if cmd.outward_face is not None:
                self.outward[q] = cmd.outward_face
            emitted.append((n + q, cmd.emit))
        self._move(wheels)
        self._magnets()
        self.packets = [(a, m) for a, m in emitted if m is not None]

    def _move(self, wheels):
        for r, (left, right) in enumerate(wheels):
            x, y, h = self.rpose[r]
            v = self.WHEEL_R * (left + right) / 2
            w = self.WHEEL_R * (right - left) / self.TRACK
            self.rpose[r] = [x + v * math.cos(h) * self.DT, y + v * math.sin(h) * self.DT,
                             h + w * self.DT]  # fmt: skip
            step = max(-3.0 * self.DT, min(3.0 * self.DT, self.servo_target[r] - self.servo[r]))
            self.servo[r] += step
            if self.held[r] is not None:
                q, offset = self.held[r]
                if not any(key[0] == q for key in self.side):  # bonded groups stop here
                    self.ppose[q] = [*self.tip(r), self.rpose[r][2] + self.servo[r] + offset]

    def tip(self, r):
        x, y, h = self.rpose[r]
        return x + self.BAR * math.cos(h), y + self.BAR * math.sin(h)

    def _magnets(self):
        for r in range(len(self.robots)):
            if self.armed[r] and self.held[r] is None:
                for q, (px, py, yaw) in enumerate(self.ppose):
                    tx, ty = self.tip(r)
                    if math.hypot(px - tx, py - ty) < 0.02:
                        self.held[r] = (q, yaw - self.rpose[r][2] - self.servo[r])
        carried = [h[0] for h in self.held if h is not None]
        for a in carried:
            for b in carried:
                fa, fb = self.outward[a], self.outward[b]
                if a >= b or fa is None or fb is None:
                    continue
                if {(self.ptype[a], fa), (self.ptype[b], fb)} not in self.BONDS:
                    continue
                pa, pb = self.face_point(a), self.face_point(b)
                turn = self.forward(len(self.robots) + a) - self.forward(len(self.robots) + b)
                anti = abs((turn % (2 * math.pi)) - math.pi) < 0.2
                if anti and math.dist(pa, pb) < 0.02:
                    self.side |= {(a, fa), (b, fb)}

    def face_point(self, q):
        f = self.forward(len(self.robots) + q)
        x, y, _ = self.ppose[q]
        return x + self.HALF * math.cos(f), y + self.HALF * math.sin(f)


def test_two_robots_build_a_5_in_the_reports_order():
    world = FakeWorld(
        robots=[(-0.15, 0.0, 0.0), (0.15, 0.0, math.pi)],  # symmetric about the origin
        pieces=[("1", -0.15, 0.2, 1.0), ("2", 0.15, -0.2, 1.0 + math.pi)],
    )
    for _ in range(3000):
        world.step()
        if world.robots[0].state is RS.SEARCH_FOR_ROBOT and world.robots[0].carried_type == "5":
            break
    r0 = [b for _, who, _, b in world.log if who == "robot0"]
    r1 = [b for _, who, _, b in world.log if who == "robot1"]
    p1 = [b for _, who, _, b in world.log if who == "piece2"]
    p2 = [b for _, who, _, b in world.log if who == "piece3"]
    pickup = ["ALIGN_WITH_PIECE", "APPROACH_PIECE", "ROTATE_PIECE", "SEARCH_FOR_ROBOT"]
    assert r0 == [*pickup, "ALIGN_WITH_ROBOT", "WAIT", "APPROACH_ROBOT", "SEPARATE_ROBOTS",
                  "SEARCH_FOR_ROBOT"]  # fmt: skip
    assert r1[:8] == [*pickup, "ALIGN_WITH_ROBOT", "WAIT", "ALIGN_WITH_ROBOT", "APPROACH_ROBOT"]
    assert p1 == ["CLAIMED", "ROTATING", "CARRIED", "NULL_STATE"]
    assert p2 == ["CLAIMED", "ROTATING", "CARRIED", "PIECE_5"]
    for _ in range(60):
        world.step()
    r1 = [b for _, who, _, b in world.log if who == "robot1"]
    assert r1[8:] == ["SEPARATE_ROBOTS", "SEARCH_FOR_PIECE"]

    def when(who, to, nth=0):
        return [t for t, w, _, b in world.log if w == who and b == to][nth]

    # report 3.1.6 / 3.1.7: robot 1 (lower id) aligns first and waits; robot 2 waits,
    # re-aligns once robot 1 waits; robot 1 approaches once robot 2 approaches
    assert when("robot1", "WAIT") <= when("robot0", "WAIT") < when("robot1", "ALIGN_WITH_ROBOT", 1)
    assert when("robot1", "APPROACH_ROBOT") < when("robot0", "APPROACH_ROBOT")
    # 3.2.4 / 3.2.5 -> 3.1.8: the bond forms, piece 2 sends Lock 5, both robots separate
    assert when("piece3", "PIECE_5") < min(when("robot0", "SEPARATE_ROBOTS"),
                                           when("robot1", "SEPARATE_ROBOTS"))  # fmt: skip
    # 3.1.9: the robot carrying 2 detaches; the one carrying 1 carries the 5 on
    assert world.robots[0].carried_type == "5" and world.held[0] is not None
    assert world.robots[1].carried_type == NO_TYPE and world.held[1] is None
