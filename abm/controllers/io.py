"""The seam between the controllers and the simulation (docs/CONTRACTS.md).

Controllers never see PyBullet. Each control step the simulation hands a
controller its sensors and applies the command it returns:

- robot: :class:`RobotSensors` -> ``RobotController.step`` -> :class:`RobotCommand`;
- piece: :class:`PieceSensors` -> ``PieceController.step`` -> :class:`PieceCommand`.

Directions follow the report's frames: x and z in the ground plane, y up,
right-handed, so for a robot z points straight behind it, x to its right,
and an emitter dead ahead reads ``(0, 0, -1)``. Servo angles are absolute,
positive counter-clockwise seen from above.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from abm.controllers.messages import Message

__all__ = [
    "Message",
    "PieceCommand",
    "PieceSensors",
    "Received",
    "RobotCommand",
    "RobotSensors",
]


class Received(NamedTuple):
    """A message as a receiver gets it (immutable).

    A named tuple rather than a frozen dataclass: the radio builds thousands
    a step, and a tuple is one allocation made in C (no per-instance
    ``__dict__``), with the same attribute access, equality and hash.

    Attributes:
        message: The packet.
        direction: Unit vector from the receiver to the emitter, in the
            receiver's frame (``receiver_get_emitter_direction()``).
        distance: Distance between emitter and receiver in metres.
    """

    message: Message
    direction: tuple[float, float, float]
    distance: float


class RobotSensors(NamedTuple):
    """What a robot senses at one control step (immutable; a named tuple, as
    :class:`Received`, since the simulation builds one per robot and step).

    Attributes:
        step: Index of the control step (32 ms each).
        ir: The nine raw IR distance values ds0..ds8, shape ``(9,)``.
        magnet_locked: The bar magnet is locked to a piece.
        servo_angle: Current absolute servo angle (rad).
        inbox: Messages delivered this step, in order.
        braitenberg: Optional ``(left, right)`` of equation (1) for this
            robot, precomputed for all robots at once with
            ``abm.controllers.braitenberg.braitenberg_speeds``; None: the controller
            computes it from ``ir``.
        stalled: In the last step the robot was commanded forward (mean
            wheel speed >= ``STALL_MIN_SPEED``) but moved less than
            ``STALL_FRACTION`` of the commanded distance. Only computed when
            the scenario's ``stall_escape`` is on (always False otherwise).
        position: The robot's position (x, y in m) by odometry, for the
            stall escape's progress check; None when ``stall_escape`` is off.
            Within a wander state's progress window (16 s) odometry drift is
            negligible, so the simulation gives the true position.
    """

    step: int
    ir: np.ndarray
    magnet_locked: bool
    servo_angle: float
    inbox: tuple[Received, ...] = ()
    braitenberg: tuple[float, float] | None = None
    stalled: bool = False
    position: tuple[float, float] | None = None


@dataclass(slots=True)  # built every step for every agent: cheaper without a __dict__
class RobotCommand:
    """What a robot does at one control step.

    Attributes:
        left: Left wheel speed (rad/s; the simulation clamps to 19.1).
        right: Right wheel speed (rad/s).
        servo_target: Absolute servo target (rad), or None to keep it.
        magnet: True arms the bar magnet (locks when a top magnet is in
            position), False releases it, None keeps it as it is.
        emit: The message to broadcast this step, or None.
    """

    left: float
    right: float
    servo_target: float | None = None
    magnet: bool | None = None
    emit: Message | None = None


class PieceSensors(NamedTuple):
    """What a piece senses at one control step (immutable; a named tuple, as
    :class:`Received`).

    Attributes:
        step: Index of the control step.
        top_locked: The magnet on its top face is locked to a robot's bar.
        side_locked: Its armed (outward-facing) side magnet is locked to
            another piece. It must describe the face last set with
            ``PieceCommand.outward_face``.
        inbox: Messages delivered this step, in order.
    """

    step: int
    top_locked: bool
    side_locked: bool
    inbox: tuple[Received, ...] = ()


@dataclass(slots=True)  # built every step for every agent: cheaper without a __dict__
class PieceCommand:
    """What a piece does at one control step.

    Attributes:
        emit: The message to broadcast this step, or None.
        outward_face: The side face to arm as outward-facing (``"W"``,
            ``"E"``, ``"A"``, ``"B"``), or None to keep the current one.
        unlock_side: Release the piece's side locks (stochastic detachment).
        disarm_side: Disarm the outward face (``World.set_outward_face(p,
            None)``): a piece back on the floor must not bond.
    """

    emit: Message | None = None
    outward_face: str | None = None
    unlock_side: bool = False
    disarm_side: bool = False
