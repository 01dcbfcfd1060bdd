"""Every transition and error check of the robot controller (report 3.1), no physics.

Each test builds hand-made :class:`RobotSensors` (IR values, magnet status,
servo angle, inbox) and reads the :class:`RobotCommand` and the state.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from abm.braitenberg import braitenberg_wheels
from abm.messages import NO_ID, NO_TYPE, PIECE, ROBOT, Message
from abm.robot_controller import RobotController, is_aligned
from abm.seam import Received, RobotSensors
from abm.states import (
    APPROACH_ROBOT_BACKUP_STEPS,
    BACKUP_STEPS,
    MESSAGE_SILENCE_STEPS,
    SEPARATE_BACKUP_STEPS,
    SEPARATE_SPIN_STEPS,
    SERVO_REST_STEPS,
    STATE_TIMEOUT_STEPS,
    RobotState,
)
from abm.strategy import PlannedStrategy
from reactions.plan import report_plan

PLAN = report_plan()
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


def rec(message, direction=AHEAD, distance=0.1):
    return Received(message, tuple(direction), distance)


class Drive:
    """Feeds one robot controller a hand-made step per call."""

    def __init__(self, robot_id=0):
        self.c = RobotController(robot_id, PLAN, PlannedStrategy(PLAN))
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


def to_approach_robot(d, other, ptype, partner_type):
    """Run the ALIGN_WITH_ROBOT / WAIT choreography to APPROACH_ROBOT."""
    me = d.c.robot_id
    to_align_with_robot(d, other, ptype, partner_type)
    if me < other:  # robot 1 aligns, waits, follows robot 2 into APPROACH_ROBOT
        d(rec(partner(other, "ALIGN_WITH_ROBOT", partner_type, me)), locked=True)
        assert d.state is RS.WAIT
        d(rec(partner(other, "APPROACH_ROBOT", partner_type, me)), locked=True)
    else:  # robot 2 waits for robot 1, then aligns
        d(rec(partner(other, "ALIGN_WITH_ROBOT", partner_type, me), RIGHT), locked=True)
        assert d.state is RS.WAIT
        d(rec(partner(other, "WAIT", partner_type, me), RIGHT), locked=True)
        assert d.state is RS.ALIGN_WITH_ROBOT
        d(rec(partner(other, "WAIT", partner_type, me)), locked=True)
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
    assert d.c.transitions == [(1, RS.SEARCH_FOR_PIECE, RS.ALIGN_WITH_PIECE)]


def test_search_for_piece_ignores_claimed_pieces_and_robots():
    d = Drive()
    d(rec(piece_msg(11, "CLAIMED")), rec(robot_msg(1, "SEARCH_FOR_PIECE")))
    assert d.state is RS.SEARCH_FOR_PIECE


# --- 3.1.2 ALIGN_WITH_PIECE ---------------------------------------------------------
def test_align_with_piece_spins_until_aligned_then_approaches():
    d = Drive()
    to_align_with_piece(d)
    cmd = d(rec(piece_msg(PIECE_ID, "CLAIMED", claimed_by=0), RIGHT))
    assert cmd.left == -cmd.right and cmd.right > 0
    assert d.state is RS.ALIGN_WITH_PIECE
    cmd = d(rec(piece_msg(PIECE_ID, "CLAIMED", claimed_by=0), AHEAD))
    assert d.state is RS.APPROACH_PIECE and cmd.magnet is True


def test_alignment_tolerances_are_the_reports():
    assert is_aligned((0.039, 0.0, -0.9992))
    assert not is_aligned((0.041, 0.0, -0.9991))
    assert is_aligned((0.0, 0.0, -0.971))
    assert not is_aligned((0.0, 0.24, -0.969))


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


def test_align_with_piece_no_message_for_30_steps_reverts():
    d = Drive()
    to_align_with_piece(d)
    for _ in range(MESSAGE_SILENCE_STEPS):
        d()
    assert d.state is RS.ALIGN_WITH_PIECE
    d()
    assert d.state is RS.SEARCH_FOR_PIECE


def test_align_with_piece_gives_up_a_piece_claimed_by_another_robot():
    d = Drive()
    to_align_with_piece(d)
    d(rec(piece_msg(PIECE_ID, "CLAIMED", claimed_by=5), RIGHT))
    assert d.state is RS.SEARCH_FOR_PIECE


# --- 3.1.3 APPROACH_PIECE -------------------------------------------------------------
def test_approach_piece_moves_forward_until_magnet_locks():
    d = Drive()
    to_approach_piece(d)
    cmd = d()
    assert cmd.left == cmd.right > 0
    d(locked=True)
    assert d.state is RS.ROTATE_PIECE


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


def test_align_with_robot_silence_reverts_to_search_for_robot():
    d = Drive(0)
    to_align_with_robot(d, 4, "1", "2")
    for _ in range(MESSAGE_SILENCE_STEPS):
        d(locked=True)
    assert d.state is RS.ALIGN_WITH_ROBOT
    d(locked=True)
    assert d.state is RS.SEARCH_FOR_ROBOT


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


def test_partner_pairing_with_another_robot_breaks_the_pair():
    d = Drive(0)
    to_align_with_robot(d, 4, "1", "2")
    d(rec(partner(4, "ALIGN_WITH_ROBOT", "2", 9)), locked=True)
    assert d.state is RS.SEARCH_FOR_ROBOT and d.c.partner_id == NO_ID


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
    assert d.c.transitions[-1][1:] == (RS.SEPARATE_ROBOTS, RS.SEARCH_FOR_PIECE)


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


def test_robot_carrying_6_stores_7_and_turns_it_by_minus_pi():
    d = separate(0, 4, "6", "5", "7", servo=0.2)
    cmd = d(locked=True, servo=0.2)
    assert cmd.servo_target == pytest.approx(0.2 - math.pi) and cmd.magnet is None
    assert d.c.carried_type == "7"
    for _ in range(100):  # waits while the servo has not settled
        d(locked=True, servo=0.0)
    assert d.state is RS.SEPARATE_ROBOTS
    d(locked=True, servo=0.2 - math.pi)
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
    assert d.c.drain_transitions() == [(1, RS.SEARCH_FOR_PIECE, RS.ALIGN_WITH_PIECE)]
    assert d.c.drain_transitions() == []
