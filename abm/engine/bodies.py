"""The adapter between the physics ``World`` and the controllers' seam.

:class:`BodyInterface` is the only place in ``abm/`` that calls the physics
backend during a run. Per control step it

- reads the IR sensors of all robots at once (one vectorised call) and the
  servo angles, and builds each robot's :class:`~abm.controllers.io.RobotSensors`
  (with ``stall_escape`` on, also each robot's ``stalled`` flag and its
  position, from the poses cached for the radio: no extra physics call);
- builds :class:`~abm.controllers.io.PieceSensors` for the awake pieces;
- applies the commands: all wheel speeds in one call, servo targets and
  magnet arm/release only when they change;
- steps the world and returns its lock/unlock events.

:class:`PlanConnectorRule` is the ``connector_rule`` handed to the world: two
side magnets may lock only when the plan has a bond between the species of
the two pieces' current groups and the faces are that bond's faces in the
puzzle geometry (``physics/puzzle.py``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from functools import partial
from itertools import repeat
from operator import attrgetter

import numpy as np
from numba import njit

from abm.controllers.braitenberg import braitenberg_speeds
from abm.controllers.io import PieceCommand, PieceSensors, Received, RobotCommand, RobotSensors
from abm.controllers.states import CONTROL_STEP_S, STALL_FRACTION, STALL_MIN_SPEED
from physics.magnets import ConnectorRule
from physics.puzzle import FACE_AXES
from physics.radio_geometry import report_directions
from physics.robot import MAX_WHEEL_SPEED, WHEEL_RADIUS
from reactions.plan import AssemblyPlan


@njit(cache=True)
def _stall_flags(left, right, xy, prev, max_speed, wheel_radius, dt, min_speed, fraction, out):
    """:meth:`BodyInterface.stalled`'s test for every robot, in one compiled loop.

    The staged wheel speeds clamped to ``+/-max_speed`` (as the world clamps
    them), ``forward`` their mean; stalled: ``forward >= min_speed`` and the
    displacement ``hypot(xy - prev)`` below ``fraction`` of ``forward *
    wheel_radius * dt``. The same operations in the same order as the NumPy
    expression it replaced (numba's ``hypot`` is libm's, as NumPy's is).
    """
    for i in range(left.shape[0]):
        lv = min(max(left[i], -max_speed), max_speed)
        rv = min(max(right[i], -max_speed), max_speed)
        forward = 0.5 * (lv + rv)
        expected = forward * wheel_radius * dt
        moved = math.hypot(xy[i, 0] - prev[i, 0], xy[i, 1] - prev[i, 1])
        out[i] = forward >= min_speed and moved < fraction * expected
    return out


_new = tuple.__new__
"""Builds a named tuple from one tuple of its fields, in C (the sensors)."""
_LEFT = attrgetter("left")
_RIGHT = attrgetter("right")
"""A command's wheel speeds, read in C (``apply_robots``)."""

FACE_ANGLE = {f: math.atan2(a[1], a[0]) for f, a in FACE_AXES.items()}
"""Angle of each face's outward axis in the piece frame (rad)."""

FacePairs = dict[str, set[tuple[str, str, str, str]]]
"""Bond name -> allowed (type_a, face_a, type_b, face_b) side-magnet pairings."""


class PlanConnectorRule(ConnectorRule):
    """Which side-magnet pairs may lock: only the plan's bonds, at their faces.

    Tolerances are the report's (2 cm, 0.2 rad), from ``physics.magnets``.

    Args:
        plan: The assembly plan.
        piece_types: Base type of each piece, by index.
        species_of: Callable giving the current species of a piece's group.
        group_of: Callable giving a piece's current group (frozenset).
        face_pairs: Bond name -> allowed ``(type_a, face_a, type_b, face_b)``
            (either order is accepted); ``None`` allows any faces for a plan
            bond.
    """

    def __init__(
        self,
        plan: AssemblyPlan,
        piece_types: Sequence[str],
        species_of: Callable[[int], str],
        group_of: Callable[[int], frozenset],
        face_pairs: FacePairs | None = None,
    ) -> None:
        super().__init__()
        self.plan = plan
        self.piece_types = list(piece_types)
        self.species_of = species_of
        self.group_of = group_of
        self.face_pairs = face_pairs

    def compatible(self, piece_a: int, face_a: str, piece_b: int, face_b: str) -> bool:
        """True when pieces a and b may lock faces ``face_a`` / ``face_b`` now."""
        if self.group_of(piece_a) == self.group_of(piece_b):
            return False
        bond = self.plan.bond_for(self.species_of(piece_a), self.species_of(piece_b))
        if bond is None:
            return False
        if self.face_pairs is None:
            return True
        allowed = self.face_pairs.get(bond.name, ())
        ta, tb = self.piece_types[piece_a], self.piece_types[piece_b]
        return (ta, face_a, tb, face_b) in allowed or (tb, face_b, ta, face_a) in allowed


class BodyInterface:
    """Sensors from, and commands to, a physics ``World``.

    Args:
        world: The physics world (``physics.World``).
        n_robots: Number of robots.
        n_pieces: Number of pieces.
        stall_escape: Compute :attr:`~abm.controllers.io.RobotSensors.stalled`
            and ``position`` (the stall escape); off, every robot reads
            ``stalled=False`` and no position, at no cost.
    """

    def __init__(self, world, n_robots: int, n_pieces: int, stall_escape: bool = False) -> None:
        self.world = world
        self.stall_escape = stall_escape
        self._stall_xy: np.ndarray | None = None
        self.n_robots = n_robots
        self.n_pieces = n_pieces
        self._servo_target = [None] * n_robots
        self._magnet = [None] * n_robots
        self._outward: list[str | None] = [None] * n_pieces
        self._left = np.zeros(n_robots)
        self._right = np.zeros(n_robots)
        self.servo_angles = np.zeros(n_robots)
        self._servo_moving = np.ones(n_robots, dtype=bool)
        self._origin = np.zeros((n_robots + n_pieces, 2))
        if n_robots:
            self._origin[:n_robots] = world.robot_poses()[:, :2]
        self._forward = np.zeros(n_robots + n_pieces)
        self._pposes = np.zeros((n_pieces, 3))
        types = [world.piece_type(q) for q in range(n_pieces)]
        self._face_angle = np.array(
            [FACE_ANGLE[world.puzzle.default_outward_face(t)] for t in types], dtype=float
        )

    # -- sensors -----------------------------------------------------------
    def robot_sensors(
        self, step: int, held: dict[int, int], inboxes: dict[int, tuple[Received, ...]]
    ) -> list[RobotSensors]:
        """Sensors of every robot for this step.

        Args:
            step: Control step index.
            held: Robot -> piece its bar magnet is locked to.
            inboxes: Robot id -> messages delivered this step.
        """
        ir = self.world.read_ir()
        wheels = braitenberg_speeds(ir).T.tolist()
        angles = self._read_servos()
        n = self.n_robots
        if self.stall_escape:
            stalled = self.stalled().tolist()
            xy = map(tuple, self._origin[:n].tolist())
        else:  # the field defaults: no stall, no odometry
            stalled, xy = repeat(False, n), repeat(None, n)
        agents = range(n)
        fields = zip(
            repeat(step, n), ir, map(held.__contains__, agents), angles,
            map(inboxes.get, agents, repeat((), n)), zip(*wheels, strict=True), stalled, xy,
            strict=True,
        )  # fmt: skip
        return list(map(partial(_new, RobotSensors), fields))

    def stalled(self) -> np.ndarray:
        """Which robots stalled in the last step, shape ``(R,)`` of bool.

        A robot stalled when its commanded forward speed (mean of the staged
        wheel speeds, clamped as the world clamps them) was at least
        ``STALL_MIN_SPEED`` and it moved less than ``STALL_FRACTION`` of the
        commanded distance. The displacement comes from the robot positions
        cached by :meth:`positions` (the radio's poses of the last step); the
        first call only records them (all False). Call it once per step,
        before :meth:`apply_robots`.
        """
        R = self.n_robots
        xy = self._origin[:R].copy()
        prev, self._stall_xy = self._stall_xy, xy
        if prev is None:
            return np.zeros(R, dtype=bool)
        return _stall_flags(
            self._left, self._right, xy, prev, MAX_WHEEL_SPEED, WHEEL_RADIUS, CONTROL_STEP_S,
            STALL_MIN_SPEED, STALL_FRACTION, np.empty(R, dtype=np.bool_),
        )  # fmt: skip

    def _read_servos(self) -> list[float]:
        world = self.world
        for r in self._servo_moving.nonzero()[0].tolist():
            a = world.servo_angle(r)
            if a == self.servo_angles[r]:  # at rest: read again once a new target is set
                self._servo_moving[r] = False
            self.servo_angles[r] = a
        return self.servo_angles.tolist()

    def piece_sensors(
        self, step: int, piece: int, top_locked: bool, inbox: tuple[Received, ...]
    ) -> PieceSensors:
        """Sensors of one awake piece."""
        side = self.world.side_locked(piece) if self._outward[piece] is not None else False
        return _new(PieceSensors, (step, top_locked, side, inbox))

    # -- commands ----------------------------------------------------------
    def apply_robots(self, commands: Sequence[RobotCommand]) -> None:
        """Stage every robot's wheels; apply the servo and magnet commands given."""
        n = len(commands)
        self._left = np.fromiter(map(_LEFT, commands), float, n)
        self._right = np.fromiter(map(_RIGHT, commands), float, n)
        for r, cmd in enumerate(commands):
            if cmd.servo_target is not None or cmd.magnet is not None:
                self._apply_actuators(r, cmd)

    def apply_robot(self, r: int, cmd: RobotCommand) -> None:
        """Stage one robot's wheels; apply its servo and magnet commands."""
        self._left[r] = cmd.left
        self._right[r] = cmd.right
        self._apply_actuators(r, cmd)

    def _apply_actuators(self, r: int, cmd: RobotCommand) -> None:
        if cmd.servo_target is not None and cmd.servo_target != self._servo_target[r]:
            self._servo_target[r] = cmd.servo_target
            self._servo_moving[r] = True
            self.world.set_servo_target(r, cmd.servo_target)
        if cmd.magnet is not None and cmd.magnet != self._magnet[r]:
            self._magnet[r] = cmd.magnet
            self.world.set_bar_magnet(r, cmd.magnet)

    def release_bar(self, r: int) -> None:
        """Release and disarm robot ``r``'s bar magnet outside its controller (faults, bonding).

        A magnet failure or the releasing robot of a stochastic bond; the
        command cache is kept in step so the controller's next arm is sent.
        """
        self._magnet[r] = False
        self.world.set_bar_magnet(r, False)

    def apply_piece(self, p: int, cmd: PieceCommand) -> None:
        """Apply one piece's outward face, disarm and unlock commands.

        ``disarm_side`` (a piece back on the floor, CARRIED -> FREE) disarms
        its side magnet in the world, so it cannot bond lying on the floor;
        its report-frame forward falls back to the type's carried face.
        """
        if cmd.outward_face is not None and cmd.outward_face != self._outward[p]:
            self._outward[p] = cmd.outward_face
            self.world.set_outward_face(p, cmd.outward_face)
            self._face_angle[p] = FACE_ANGLE[cmd.outward_face]
        elif cmd.disarm_side and self._outward[p] is not None:
            self._outward[p] = None
            self.world.set_outward_face(p, None)
            default = self.world.puzzle.default_outward_face(self.world.piece_type(p))
            self._face_angle[p] = FACE_ANGLE[default]
        if cmd.unlock_side:
            self.world.unlock_side(p)

    def step(self):
        """Send the staged wheel speeds and advance the world one control step."""
        self.world.set_wheel_speeds(self._left, self._right)
        return self.world.step()

    # -- radio geometry ------------------------------------------------------
    def positions(self) -> np.ndarray:
        """Ground positions of every agent by agent id (robots, then pieces).

        Also caches the poses and the robots' headings for :meth:`directions`.
        """
        rp = self.world.robot_poses()
        pp = self.world.piece_poses()
        R = self.n_robots
        out = np.empty((R + self.n_pieces, 2))
        out[:R] = rp[:, :2]
        out[R:] = pp[:, :2]
        fwd = np.zeros(R + self.n_pieces)
        fwd[:R] = rp[:, 2]
        self._origin, self._forward, self._pposes = out, fwd, pp
        return out

    def cache_forward(self) -> None:
        """Cache every piece's report-frame forward angle (``World.piece_forward``).

        ``World.piece_forward`` is the piece's yaw plus the angle of its armed
        face's axis (the type's carried outward face when none is armed); the
        armed faces are the ones this interface commanded, so one vector
        addition gives all of them.
        """
        self._forward[self.n_robots :] = self._pposes[:, 2] + self._face_angle

    def frame(self, agent: int) -> tuple[float, float]:
        """``(cos, sin)`` of an agent's report-frame forward angle (cached this step)."""
        f = float(self._forward[agent])
        return math.cos(f), math.sin(f)

    def directions(self, receivers: np.ndarray, points: np.ndarray) -> np.ndarray:
        """Unit directions from each receiver to its point, in the receiver's report frame.

        Vectorised form of ``World.robot_direction_to`` / ``piece_direction_to``
        (same function, ``physics.radio_geometry.report_directions``), using the
        poses and forward angles cached by :meth:`positions`.

        Args:
            receivers: Agent ids, shape ``(M,)``.
            points: Emitter positions, shape ``(M, 2)``.

        Returns:
            Shape ``(M, 3)``.
        """
        return report_directions(self._origin[receivers], self._forward[receivers], points)

    def direction(self, agent: int, points: np.ndarray) -> np.ndarray:
        """Unit directions from agent ``agent`` to ``points`` in its own frame."""
        if agent < self.n_robots:
            return self.world.robot_direction_to(agent, points)
        return self.world.piece_direction_to(agent - self.n_robots, points)
