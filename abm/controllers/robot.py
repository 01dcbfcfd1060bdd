"""The robot controller of report section 3.1: a nine-state machine.

One handler per state, named as the report (``_search_for_piece`` is 3.1.1,
... ``_separate_robots`` is 3.1.9); each does the state's action, then its
transitions in the report's order, then its error checks. The mapping to
the report and every interpretation are in ``docs/controllers.md``.

Each step the robot emits (3.1): its id, state, the type and id of the piece
it carries (or goes for, in ALIGN_WITH_PIECE / APPROACH_PIECE /
ROTATE_PIECE), and the type and id of the robot it pairs with.

Back-ups ("backs up for 200 time steps and then reverts") are manoeuvres:
the robot stays in the state that timed out while it backs up, then the
transition is made.

Departures from the report's text, each switchable
(:class:`~abm.controllers.deviations.ControllerOptions`; all off with
``literal``): approach steering, the pairing handshake, the pairing
clearance, spin reversal, the stall escape of the wander states (a robot
stalled for STALL_STEPS steps, or with less than PROGRESS_MIN_M of progress
in PROGRESS_STEPS, backs up 25 steps, spins 25 and resumes the same state)
and the put-down timeout.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from typing import TYPE_CHECKING, ClassVar

from abm.controllers.braitenberg import braitenberg_wheels
from abm.controllers.deviations import ControllerOptions
from abm.controllers.io import Received, RobotCommand, RobotSensors
from abm.controllers.messages import NO_ID, NO_TYPE, PIECE, ROBOT, Message
from abm.controllers.states import (
    ALIGN_SLOW_Z,
    ALIGN_X_TOL,
    ALIGN_Z_TOL,
    APPROACH_ROBOT_BACKUP_STEPS,
    APPROACH_SPEED,
    APPROACH_STEER_GAIN,
    BACKUP_SPEED,
    BACKUP_STEPS,
    MESSAGE_SILENCE_STEPS,
    PAIRING_BACKOFF_SPEED,
    PAIRING_BACKOFF_STEPS,
    PAIRING_CLEARANCE_M,
    PROGRESS_MIN_M,
    PROGRESS_STEPS,
    SEPARATE_BACKUP_STEPS,
    SEPARATE_SPIN_SPEED,
    SEPARATE_SPIN_STEPS,
    SERVO_REST_STEPS,
    SERVO_SETTLED_TOL,
    SPIN_SPEED_FAST,
    SPIN_SPEED_SLOW,
    SPIN_STALL_ANGLE,
    SPIN_STALL_STEPS,
    STALL_STEPS,
    STATE_TIMEOUT_STEPS,
    WHY_CLAIMED,
    WHY_PARTNER_LEFT,
    WHY_PIECE_LOST,
    WHY_PUT_DOWN,
    WHY_SILENCE,
    WHY_TIMEOUT,
    PieceState,
    RobotState,
)
from abm.controllers.strategy import PlannedStrategy, Strategy

if TYPE_CHECKING:
    from reactions.plan import AssemblyPlan

RS = RobotState
# State names as messages carry them (an enum's .value is a Python-level lookup)
_FREE = PieceState.FREE.value
_CARRIED = PieceState.CARRIED.value
_WAIT = RS.WAIT.value
_APPROACH_ROBOT = RS.APPROACH_ROBOT.value
_SEARCH_FOR_ROBOT = RS.SEARCH_FOR_ROBOT.value
_ALIGNING_OR_WAITING = (RS.ALIGN_WITH_ROBOT.value, _WAIT)
_CLAIM_STATES = (PieceState.CLAIMED.value, PieceState.ROTATING.value)
_PAIRING_STATES = frozenset(
    s.value for s in (RS.ALIGN_WITH_ROBOT, RS.WAIT, RS.APPROACH_ROBOT, RS.SEPARATE_ROBOTS)
)
PAIRING_GRACE_STEPS = 5
"""Steps a partner may still report no partner (radio delay) before it counts
as having left the pairing (it gave up, backs up or searches again)."""


def is_aligned(direction: tuple[float, float, float], x_target: float = 0.0) -> bool:
    """``|x| < 0.04`` and ``|z + 1| < 0.03``: the emitter is dead ahead (3.1.2).

    With ``x_target`` (pairing robots whose bonding faces are off their bar
    lines, docs/puzzle.md) the emitter must read ``x = x_target`` instead:
    ``|x - x_target| < 0.04`` and ``|z + sqrt(1 - x_target^2)| < 0.03``.
    """
    z_target = math.sqrt(1.0 - x_target * x_target)
    return abs(direction[0] - x_target) < ALIGN_X_TOL and abs(direction[2] + z_target) < ALIGN_Z_TOL


MAX_X_TARGET = 0.9
"""Largest |x| an offset alignment aims at (partner nearer than the offset allows)."""


def offset_target(offset: float, distance: float) -> float:
    """Emitter x reading at which a partner at ``distance`` lies ``offset`` m to the
    left of the bar line (report frame: x positive to the right)."""
    if offset == 0.0 or distance <= 0.0:
        return 0.0
    return max(-MAX_X_TARGET, min(MAX_X_TARGET, -offset / distance))


def spin_command(direction: tuple[float, float, float] | None, sign: int = 1) -> RobotCommand:
    """Spin on the spot (``phi_1 = -phi_2``), slower near alignment.

    Args:
        direction: Last known emitter direction (report frame), or None.
        sign: +1 counter-clockwise (seen from above), -1 clockwise.
    """
    near = direction is not None and direction[2] < ALIGN_SLOW_Z
    w = (SPIN_SPEED_SLOW if near else SPIN_SPEED_FAST) * sign
    return RobotCommand(-w, w)


def turn_sign(direction: tuple[float, float, float] | None, x_target: float = 0.0) -> int:
    """The shorter way round to an emitter: clockwise (-1) when it is to the right
    of where it should read (x > x_target)."""
    return -1 if direction is not None and direction[0] > x_target else 1


def _stop() -> RobotCommand:
    return RobotCommand(0.0, 0.0)


class RobotController:
    """Finite state machine of one robot (report 3.1).

    Args:
        robot_id: The robot's unique id (robots are ``0..R-1``).
        plan: The assembly plan (the puzzle when ``strategy`` is None).
        strategy: The strategy; default :class:`PlannedStrategy` of the puzzle.
        stall_escape: Escape from a stall in the wander states (not in the
            report); overrides ``options.stall_escape`` when given.
        options: The departures from the report's text (default: all the
            project's, put-down off); ``ControllerOptions.literal()`` for none.

    Attributes:
        state: The current :class:`RobotState`.
        transitions: ``(step, from, to)`` since last drained.
        carried_type: Species carried (``"0"`` none); in ALIGN_WITH_PIECE,
            APPROACH_PIECE and ROTATE_PIECE the type of the target piece.
        carried_id: Id of the piece under the magnet or targeted (-1 none).
        partner_id: Robot paired with (-1 none); ``partner_type`` its species.
        flipped: The carried species is turned away from its carried orientation
            to meet its partner (report 3.1.5: a 2 turned by pi for a 7).
        aim: That turn (rad; 0 in the carried orientation).
        escapes: Steps at which a stall escape began, since last drained
            (always empty with ``stall_escape`` off).
        n_escapes: Stall escapes in the run so far.
        n_put_downs: Base pieces put down after the put-down timeout.
    """

    def __init__(
        self,
        robot_id: int,
        plan: AssemblyPlan,
        strategy: Strategy | None = None,
        stall_escape: bool | None = None,
        options: ControllerOptions | None = None,
    ) -> None:
        self.robot_id = robot_id
        opts = options if options is not None else ControllerOptions()
        if stall_escape is not None and stall_escape != opts.stall_escape:
            opts = dataclasses.replace(opts, stall_escape=stall_escape)
        self.options = opts
        self.stall_escape = opts.stall_escape
        self._steer_gain = APPROACH_STEER_GAIN if opts.approach_steering else 0.0
        self.escapes: list[int] = []
        self.n_escapes = 0
        self.n_put_downs = 0
        self._stalled_for = 0
        self._progress_ref: tuple[float, float, int] | None = None
        self._avoid_type: str | None = None  # type put down, not picked up again ...
        self._avoid_until = 0  # ... before this step
        self._backoff_left = 0
        if strategy is None:  # ``plan`` is then the puzzle (PuzzleView)
            strategy = PlannedStrategy(plan)
        self.plan = strategy.plan
        self.strategy = strategy
        self.state = RS.SEARCH_FOR_PIECE
        self.transitions: list[tuple[int, RobotState, RobotState, str]] = []
        self.carried_type = NO_TYPE
        self.carried_id = NO_ID
        self.partner_id = NO_ID
        self.partner_type = NO_TYPE
        self.flipped = False
        self.aim = 0.0
        self._x_target = 0.0
        self.lock_type: str | None = None
        self.is_robot1 = False
        self._reentered = False  # robot 2 is back in ALIGN_WITH_ROBOT from WAIT
        self._paired_at = 0
        self._begun = False  # SEPARATE_ROBOTS has made its role decision
        self._now = 0
        self._entered: int | None = None
        self._last_heard = 0
        self._direction: tuple[float, float, float] | None = None
        self._servo_hold: float | None = None
        self._rested_since: int | None = None
        self._spin_flip = 1  # -1: the turn towards the target was blocked, go the other way
        self._stall_ref: tuple[float, int] | None = None
        self._maneuver: deque[list] = deque()
        self._after: RobotState | None = None
        self._after_why = ""
        self._message: Message | None = None
        self._message_key: tuple | None = None
        self._handler_of: RobotState | None = None
        self._handler = None

    # --- the step -------------------------------------------------------------
    def step(self, sensors: RobotSensors) -> RobotCommand:
        """Advance one control step.

        Args:
            sensors: This step's sensor readings and inbox.

        Returns:
            Wheel speeds, servo and magnet commands and the message to emit.
        """
        self._now = sensors.step
        if self._entered is None:
            self._entered = self._last_heard = sensors.step
        if self._maneuver:
            command = self._next_maneuver_command()
        else:
            if self._after is not None:
                self._enter(self._after, self._after_why)
                self._after, self._after_why = None, ""
            state = self.state
            if state is not self._handler_of:  # the state's handler, looked up on a change
                self._handler_of, self._handler = state, self._HANDLERS[state]
            command = self._handler(self, sensors)
        command.emit = self._emit()
        return command

    def drain_transitions(self) -> list[tuple[int, RobotState, RobotState, str]]:
        """Return and clear the transitions recorded since the last call:
        ``(step, from, to, why)``, ``why`` one of FAILURE_REASONS for a transition
        made by an error check, else empty."""
        out, self.transitions = self.transitions, []
        return out

    @property
    def elapsed(self) -> int:
        """Steps spent in the current state."""
        return self._now - (self._entered if self._entered is not None else self._now)

    # --- 3.1.1 ----------------------------------------------------------------
    def _search_for_piece(self, s: RobotSensors) -> RobotCommand:
        free = [
            r
            for r in s.inbox
            if r.message.sender_kind == PIECE
            and r.message.state == _FREE
            and self.strategy.accepts_piece(r.message.piece_type)
            and not (r.message.piece_type == self._avoid_type and self._now < self._avoid_until)
        ]
        if free:
            best = min(free, key=lambda r: (r.distance, r.message.sender))
            self.carried_type, self.carried_id = best.message.piece_type, best.message.sender
            self._avoid_type = None
            self._direction = best.direction
            self._enter(RS.ALIGN_WITH_PIECE)
            return _stop()
        return self._wander(s)

    # --- 3.1.2 ----------------------------------------------------------------
    def _align_with_piece(self, s: RobotSensors) -> RobotCommand:
        rec = self._heard(s, self.carried_id)
        if rec is not None:
            m = rec.message
            if m.state in _CLAIM_STATES and m.claimed_by not in (NO_ID, self.robot_id):
                return self._give_up_piece(why=WHY_CLAIMED)  # another robot claimed it first
            if is_aligned(rec.direction):
                self._enter(RS.APPROACH_PIECE)
                return RobotCommand(0.0, 0.0, magnet=True)
        if self.elapsed > STATE_TIMEOUT_STEPS:
            return self._back_up(BACKUP_STEPS, RS.SEARCH_FOR_PIECE, forget_piece=True,
                                 why=WHY_TIMEOUT)
        if self._silent():
            return self._give_up_piece(why=WHY_SILENCE)
        return self._spin()

    # --- 3.1.3 ----------------------------------------------------------------
    def _approach_piece(self, s: RobotSensors) -> RobotCommand:
        if s.magnet_locked:
            self._servo_hold = None
            self._enter(RS.ROTATE_PIECE)
            return _stop()
        if self.elapsed > STATE_TIMEOUT_STEPS:
            return self._back_up(BACKUP_STEPS, RS.SEARCH_FOR_PIECE, forget_piece=True,
                                 why=WHY_TIMEOUT)
        return self._forward(self._heard(s, self.carried_id))

    # --- 3.1.4 ----------------------------------------------------------------
    def _rotate_piece(self, s: RobotSensors) -> RobotCommand:
        command = _stop()
        rec = self._heard(s, self.carried_id)
        if rec is not None:
            m = rec.message
            if m.state == _CARRIED:
                self._enter(self.strategy.state_after_pickup)
                return command
            if m.angle is not None and self._servo_rested(s):
                self._servo_hold = s.servo_angle + m.angle
                self._rested_since = None
                command.servo_target = self._servo_hold
        if self.elapsed > STATE_TIMEOUT_STEPS:
            return self._back_up(BACKUP_STEPS, RS.SEARCH_FOR_PIECE, forget_piece=True, release=True,
                                 why=WHY_TIMEOUT)
        return command

    # --- 3.1.5 ----------------------------------------------------------------
    def _search_for_robot(self, s: RobotSensors) -> RobotCommand:
        if not s.magnet_locked:
            return self._give_up_piece(release=True, why=WHY_PIECE_LOST)  # it has come off
        rec = self._compatible_robot(s) if self.strategy.pairs_robots else None
        if rec is None:
            if self._put_down_due():
                return self._put_down()
            return self._wander(s)
        m = rec.message
        self.partner_id, self.partner_type = m.sender, m.piece_type
        self.is_robot1 = self.robot_id < m.sender
        self._reentered = False
        self._paired_at = self._now
        self._direction = rec.direction
        too_close = self.options.pairing_clearance and rec.distance < PAIRING_CLEARANCE_M
        self._backoff_left = PAIRING_BACKOFF_STEPS if too_close else 0
        command = _stop()
        aim = self.strategy.aim_turn(self.carried_type, m.piece_type, self._role)
        if aim is not None and aim != self.aim:
            self._servo_hold = self._held_servo(s) + (aim - self.aim)
            self.aim, self.flipped = aim, aim != 0.0
            command.servo_target = self._servo_hold
        self._enter(RS.ALIGN_WITH_ROBOT)
        return command

    # --- 3.1.6 ----------------------------------------------------------------
    def _align_with_robot(self, s: RobotSensors) -> RobotCommand:
        rec = self._heard(s, self.partner_id)
        if rec is not None and self._partner_left(rec):
            return self._leave_pairing()
        if rec is not None:
            self._x_target = self._pair_target(rec)
        if self._backoff_left > 0:
            command = self._back_off(rec)
            if command is not None:
                return self._robot_checks() or command
        if self.is_robot1:
            if rec is not None and is_aligned(rec.direction, self._x_target):
                self._enter(RS.WAIT)
                return _stop()
            command = self._spin()
        elif not self._reentered:
            if rec is not None and rec.message.state in _ALIGNING_OR_WAITING:
                self._enter(RS.WAIT)
                return _stop()
            command = _stop()
        else:
            waiting = rec is not None and rec.message.state == _WAIT
            if waiting and is_aligned(rec.direction, self._x_target):
                self._enter(RS.APPROACH_ROBOT)
                return _stop()
            command = self._spin()
        return self._robot_checks() or command

    # --- 3.1.7 ----------------------------------------------------------------
    def _wait(self, s: RobotSensors) -> RobotCommand:
        rec = self._heard(s, self.partner_id)
        if rec is not None:
            if self._partner_left(rec):
                return self._leave_pairing()
            state = rec.message.state
            if not self.is_robot1 and state == _WAIT:
                self._reentered = True
                self._enter(RS.ALIGN_WITH_ROBOT)
                return _stop()
            if self.is_robot1 and state == _APPROACH_ROBOT:
                self._enter(RS.APPROACH_ROBOT)
                return RobotCommand(APPROACH_SPEED, APPROACH_SPEED)
        return self._robot_checks() or _stop()

    # --- 3.1.8 ----------------------------------------------------------------
    def _approach_robot(self, s: RobotSensors) -> RobotCommand:
        for r in s.inbox:
            m = r.message
            if m.is_lock and m.lock_robot == self.robot_id:
                self.lock_type = m.lock_type
                self._enter(RS.SEPARATE_ROBOTS)
                return _stop()
        if self.elapsed > STATE_TIMEOUT_STEPS:
            return self._back_up(APPROACH_ROBOT_BACKUP_STEPS, RS.SEARCH_FOR_ROBOT,
                                 why=WHY_TIMEOUT)
        rec = self._heard(s, self.partner_id)
        if rec is not None:
            self._x_target = self._pair_target(rec)
        return self._forward(rec, self._x_target)

    # --- put-down timeout (not in the report) ---------------------------------
    def _put_down_due(self) -> bool:
        """In SEARCH_FOR_ROBOT with no partner for ``put_down_steps``, carrying a base piece."""
        limit = self.options.put_down_steps
        return (
            limit > 0
            and self.strategy.pairs_robots
            and self.elapsed > limit
            and self.carried_type in self.plan.base_species
        )

    def _put_down(self) -> RobotCommand:
        """Release the base piece, back up 25, spin 25, then SEARCH_FOR_PIECE.

        The 3.1.9 separation manoeuvre; the robot does not take a piece of the
        type it put down for the next ``put_down_steps`` steps (it found no
        partner for it).
        """
        self._avoid_type = self.carried_type
        self._avoid_until = self._now + self.options.put_down_steps
        self.n_put_downs += 1
        return self.detach_and_leave(why=WHY_PUT_DOWN)

    # --- 3.1.9 ----------------------------------------------------------------
    def _separate_robots(self, s: RobotSensors) -> RobotCommand:
        if not self._begun:
            self._begun = True
            return self._separate_begin(s)
        # A keeper stays put while the other robot backs away and its servo turns.
        settled = self._servo_settled(s) or self.elapsed > STATE_TIMEOUT_STEPS
        if self.elapsed >= SEPARATE_BACKUP_STEPS + SEPARATE_SPIN_STEPS and settled:
            self._clear_partner()
            self._enter(RS.SEARCH_FOR_ROBOT)
        return _stop()

    def _separate_begin(self, s: RobotSensors) -> RobotCommand:
        new_type = self.lock_type if self.lock_type is not None else NO_TYPE
        bond = self.plan.bond_for(self.carried_type, self.partner_type)
        if bond is None:
            bond = self.plan.bond_producing(new_type)
        keeps = bond is not None and self.strategy.keeps_product(
            self.carried_type, bond, self._role
        )
        if not keeps:
            return self.detach_and_leave()
        self.carried_type, self.flipped, self.aim = new_type, False, 0.0
        command = _stop()
        turn = self.strategy.turn_after_bond(new_type)
        if turn:
            self._servo_hold = self._held_servo(s) + turn
            command.servo_target = self._servo_hold
        return command

    def detach_and_leave(self, why: str = "") -> RobotCommand:
        """Unlock, back up 25 steps, spin 25 steps, then SEARCH_FOR_PIECE (3.1.9).

        ``why``: the transition's reason where an error check made it (the put-down)."""
        self._forget_piece()
        self._clear_partner()
        self._maneuver.extend(
            [
                [SEPARATE_BACKUP_STEPS, -BACKUP_SPEED, -BACKUP_SPEED],
                [SEPARATE_SPIN_STEPS, -SEPARATE_SPIN_SPEED, SEPARATE_SPIN_SPEED],
            ]
        )
        self._after, self._after_why = RS.SEARCH_FOR_PIECE, why
        command = self._next_maneuver_command()
        command.magnet, command.servo_target = False, 0.0
        return command

    _HANDLERS: ClassVar[dict] = {
        RS.SEARCH_FOR_PIECE: _search_for_piece,
        RS.ALIGN_WITH_PIECE: _align_with_piece,
        RS.APPROACH_PIECE: _approach_piece,
        RS.ROTATE_PIECE: _rotate_piece,
        RS.SEARCH_FOR_ROBOT: _search_for_robot,
        RS.ALIGN_WITH_ROBOT: _align_with_robot,
        RS.WAIT: _wait,
        RS.APPROACH_ROBOT: _approach_robot,
        RS.SEPARATE_ROBOTS: _separate_robots,
    }

    # --- helpers ----------------------------------------------------------------
    def _enter(self, new: RobotState, why: str = "") -> None:
        self.transitions.append((self._now, self.state, new, why))
        self.state = new
        self._entered = self._last_heard = self._now
        self._begun = False
        self._spin_flip, self._stall_ref = 1, None
        self._stalled_for = 0
        self._progress_ref = None

    def _wander(self, s: RobotSensors) -> RobotCommand:
        """Equation (1); with ``stall_escape``, back up and spin after STALL_STEPS stalled steps.

        The escape is the report's separation manoeuvre (3.1.9): back up
        SEPARATE_BACKUP_STEPS, spin SEPARATE_SPIN_STEPS; the robot stays in
        its wander state throughout and resumes it (no transition).
        """
        if self.stall_escape:
            self._stalled_for = self._stalled_for + 1 if s.stalled else 0
            if self._stalled_for >= STALL_STEPS or self._no_progress(s):
                self._stalled_for = 0
                self._progress_ref = None
                self.escapes.append(self._now)
                self.n_escapes += 1
                self._maneuver.extend(
                    [
                        [SEPARATE_BACKUP_STEPS, -BACKUP_SPEED, -BACKUP_SPEED],
                        [SEPARATE_SPIN_STEPS, -SEPARATE_SPIN_SPEED, SEPARATE_SPIN_SPEED],
                    ]
                )
                return self._next_maneuver_command()
        return RobotCommand(*self._avoid(s))

    def _no_progress(self, s: RobotSensors) -> bool:
        """Odometry: less than PROGRESS_MIN_M from the window's start after PROGRESS_STEPS."""
        pos = s.position
        if pos is None:
            return False
        ref = self._progress_ref
        if ref is None:
            self._progress_ref = (pos[0], pos[1], self._now)
            return False
        if self._now - ref[2] < PROGRESS_STEPS:
            return False
        self._progress_ref = (pos[0], pos[1], self._now)
        return math.hypot(pos[0] - ref[0], pos[1] - ref[1]) < PROGRESS_MIN_M

    def _back_off(self, rec: Received | None) -> RobotCommand | None:
        """Move straight away from a partner closer than PAIRING_CLEARANCE_M.

        Backwards when the partner is ahead (``z < 0``), forwards when it is
        behind; None once clear (or after PAIRING_BACKOFF_STEPS steps).
        """
        d = rec.direction if rec is not None else self._direction
        clear = rec is not None and rec.distance >= PAIRING_CLEARANCE_M
        if clear or d is None:
            self._backoff_left = 0
            return None
        self._backoff_left -= 1
        w = PAIRING_BACKOFF_SPEED if d[2] > 0 else -PAIRING_BACKOFF_SPEED
        return RobotCommand(w, w)

    def _spin(self) -> RobotCommand:
        """Turn towards the target's emitter; reverse if the turn is blocked.

        A spin that has not changed the emitter's bearing by SPIN_STALL_ANGLE in
        SPIN_STALL_STEPS steps (the carried piece against a wall or a body) is
        reversed for the rest of the state.
        """
        d = self._direction
        if d is not None:
            bearing = math.atan2(d[0], -d[2])
            ref = self._stall_ref
            if ref is None or abs(math.remainder(bearing - ref[0], math.tau)) > SPIN_STALL_ANGLE:
                self._stall_ref = (bearing, self._now)
            elif self._now - ref[1] > SPIN_STALL_STEPS and self.options.spin_reversal:
                self._spin_flip = -self._spin_flip
                self._stall_ref = (bearing, self._now)
        return spin_command(d, turn_sign(d, self._x_target) * self._spin_flip)

    def _forward(self, rec: Received | None, x_target: float = 0.0) -> RobotCommand:
        """Move forward, steering to keep the target's emitter dead ahead (at ``x_target``).

        Without a message from the target this step, or with approach
        steering off, it drives straight.
        """
        steer = 0.0 if rec is None else self._steer_gain * (rec.direction[0] - x_target)
        return RobotCommand(APPROACH_SPEED + steer, APPROACH_SPEED - steer)

    @property
    def _role(self) -> int:
        """0 for "robot 1" (the lower id of the pair, report 3.1.6), 1 for robot 2."""
        return 0 if self.is_robot1 else 1

    def _pair_target(self, rec: Received) -> float:
        """Emitter x at which the two robots' bonding faces meet head-on (docs/puzzle.md)."""
        offset = self.strategy.pair_offset(self.carried_type, self.partner_type, self._role)
        return offset_target(offset, rec.distance)

    def _heard(self, s: RobotSensors, sender: int) -> Received | None:
        """The last message of ``sender`` in this step's inbox (updates silence)."""
        found = None
        for r in s.inbox:
            if r.message.sender == sender and not r.message.is_lock:
                found = r
        if found is not None:
            self._last_heard = self._now
            self._direction = found.direction
        return found

    def _silent(self) -> bool:
        return self._now - self._last_heard > MESSAGE_SILENCE_STEPS

    def _robot_checks(self) -> RobotCommand | None:
        """Error checks of ALIGN_WITH_ROBOT and WAIT (3.1.6, 3.1.7)."""
        if self.elapsed > STATE_TIMEOUT_STEPS:
            return self._back_up(BACKUP_STEPS, RS.SEARCH_FOR_ROBOT, why=WHY_TIMEOUT)
        if self._silent():
            return self._leave_pairing()
        return None

    def _compatible_robot(self, s: RobotSensors) -> Received | None:
        handshake = self.options.pairing_handshake
        found = [
            r
            for r in s.inbox
            if r.message.sender_kind == ROBOT
            and r.message.state == _SEARCH_FOR_ROBOT
            and (not handshake or r.message.partner_id in (NO_ID, self.robot_id))
            and self.strategy.pairing_bond(self.carried_type, r.message.piece_type) is not None
        ]
        return min(found, key=lambda r: (r.distance, r.message.sender)) if found else None

    def _partner_left(self, rec: Received) -> bool:
        """The partner pairs with another robot, or (after the grace) with none."""
        if not self.options.pairing_handshake:
            return False
        m = rec.message
        if m.partner_id not in (NO_ID, self.robot_id):
            return True
        if self._now - self._paired_at <= PAIRING_GRACE_STEPS:
            return False
        return m.partner_id != self.robot_id or m.state not in _PAIRING_STATES

    def _leave_pairing(self) -> RobotCommand:
        """The partner left (or fell silent): back to SEARCH_FOR_ROBOT.

        Silence reverts at once (3.1.6, 3.1.7); a partner that left the
        pairing (the handshake) is treated as the report treats a pairing
        that fails, a timeout: back up BACKUP_STEPS, then SEARCH_FOR_ROBOT.
        """
        if self._silent():
            self._clear_partner()
            self._enter(RS.SEARCH_FOR_ROBOT, WHY_SILENCE)
            return _stop()
        return self._back_up(BACKUP_STEPS, RS.SEARCH_FOR_ROBOT, why=WHY_PARTNER_LEFT)

    def _give_up_piece(self, release: bool = False, why: str = "") -> RobotCommand:
        self._forget_piece()
        self._enter(RS.SEARCH_FOR_PIECE, why)
        command = _stop()
        if release:
            command.magnet, command.servo_target = False, 0.0
        return command

    def _back_up(
        self, steps: int, then: RobotState, forget_piece: bool = False, release: bool = False,
        why: str = "",
    ) -> RobotCommand:
        if forget_piece:
            self._forget_piece()
        self._clear_partner()
        self._maneuver.append([steps, -BACKUP_SPEED, -BACKUP_SPEED])
        self._after, self._after_why = then, why
        command = self._next_maneuver_command()
        if forget_piece:
            command.magnet = False
        if release:
            command.servo_target = 0.0
        return command

    def _next_maneuver_command(self) -> RobotCommand:
        phase = self._maneuver[0]
        phase[0] -= 1
        if phase[0] <= 0:
            self._maneuver.popleft()
        return RobotCommand(phase[1], phase[2])

    def _forget_piece(self) -> None:
        self.carried_type, self.carried_id = NO_TYPE, NO_ID
        self.flipped, self.lock_type, self._servo_hold, self.aim = False, None, None, 0.0

    def _clear_partner(self) -> None:
        self.partner_id, self.partner_type = NO_ID, NO_TYPE
        self._x_target = 0.0
        self._reentered = False

    def _held_servo(self, s: RobotSensors) -> float:
        return self._servo_hold if self._servo_hold is not None else s.servo_angle

    def _servo_rested(self, s: RobotSensors) -> bool:
        """Settled for SERVO_REST_STEPS: the held piece has caught up with the servo."""
        if self._servo_hold is None:
            return True
        if not self._servo_settled(s):
            self._rested_since = None
            return False
        if self._rested_since is None:
            self._rested_since = self._now
        return self._now - self._rested_since >= SERVO_REST_STEPS

    def _servo_settled(self, s: RobotSensors) -> bool:
        hold = self._servo_hold
        return hold is None or abs(s.servo_angle - hold) < SERVO_SETTLED_TOL

    def _avoid(self, s: RobotSensors) -> tuple[float, float]:
        pre = s.braitenberg
        return pre if pre is not None else braitenberg_wheels(s.ir)

    def _emit(self) -> Message:
        key = (
            self.state,
            self.carried_type,
            self.carried_id,
            self.partner_type,
            self.partner_id,
            self.flipped,
        )
        if key != self._message_key:
            self._message_key = key
            self._message = Message(
                sender=self.robot_id,
                sender_kind=ROBOT,
                state=self.state.value,
                piece_type=self.carried_type,
                piece_id=self.carried_id,
                partner_type=self.partner_type,
                partner_id=self.partner_id,
                piece_flipped=self.flipped,
            )
        return self._message
