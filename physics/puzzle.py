"""The five-piece puzzle of Figure 2 (our design; the report's figure is missing).

The final product 8 is a straight chain of five square pieces along x:
``1 | 2a | 3 | 4 | 2b`` (the lead's binding decision, docs/CONTRACTS.md).
Each piece is a square of side :data:`PIECE_SIZE` with its top magnet at the
centre and its side magnets at the centres of the faces that bond. Faces are
named in the piece frame (x forward, y left): ``W`` at -x, ``E`` at +x; piece 2
calls them ``A`` (-x, the face that bonds 1) and ``B`` (+x). See docs/puzzle.md.
"""

from __future__ import annotations

import math

import numpy as np

PIECE_SIZE = 0.05
"""Side of a square piece (m)."""
PIECE_THICKNESS = 0.015
"""Piece thickness (m): below the IR plane (0.027 m), so IR rays pass over pieces."""
PIECE_MASS = 0.1
"""Piece mass (kg).

In the planar world mass matters only in contacts (there is no moment about
the bar, the report's reason for very light pieces). At 0.02 kg, a robot
driving its held piece into a wall squeezed it up to 4.7 cm deep: Bullet's
sequential-impulse solver converges slowly at a robot:piece mass ratio of 35.
At 0.1 kg (ratio 7) the squeeze stays under 6 mm.
"""
PIECE_BOUND = PIECE_SIZE / math.sqrt(2.0)
"""Radius of the circle around a piece (m)."""

PIECE_TYPES = ("1", "2", "3", "4")
"""The base piece types."""

FACE_AXES = {"W": (-1.0, 0.0), "E": (1.0, 0.0), "A": (-1.0, 0.0), "B": (1.0, 0.0)}
"""Outward axis of each face in the piece frame."""

FACES = {"1": ("E",), "2": ("A", "B"), "3": ("W", "E"), "4": ("W", "E")}
"""The faces that carry a side magnet, per piece type."""

BOND_FACES = {
    "1+2->5": (("1", "E"), ("2", "A")),
    "3+4->6": (("3", "E"), ("4", "W")),
    "5+6->7": (("2", "B"), ("3", "W")),
    "7+2->8": (("4", "E"), ("2", "B")),
}
"""For each plan bond, the pair of (piece type, face) side magnets it joins."""

CARRIED_OUTWARD = {
    "1": ("1", "E"),
    "2": ("2", "A"),
    "2_turned": ("2", "B"),
    "3": ("3", "E"),
    "4": ("4", "W"),
    "5": ("2", "B"),
    "6": ("3", "W"),
    "7": ("4", "E"),
}
"""Outward (piece type, face) when a piece or product is carried.

``2_turned`` is piece 2 after its pi turn (it meets 7). Product 5 is held by
piece 1, 6 and 7 by piece 4 (7 after its -pi turn).
"""

HELD_BY = {"1": "1", "2": "2", "3": "3", "4": "4", "5": "1", "6": "4", "7": "4"}
"""Type of the piece whose top magnet the robot holds, per carried species."""

PRODUCTS = {
    "5": (("1", 0, 0.0), ("2", 1, 0.0)),
    "6": (("3", 0, 0.0), ("4", 1, 0.0)),
    "7": (("1", 0, 0.0), ("2", 1, 0.0), ("3", 2, 0.0), ("4", 3, 0.0)),
    "8": (("1", 0, 0.0), ("2", 1, 0.0), ("3", 2, 0.0), ("4", 3, 0.0), ("2", 4, math.pi)),
}
"""Layout of each product: (piece type, slot along x in piece sizes, yaw)."""


def face_frame(face: str) -> tuple[np.ndarray, np.ndarray]:
    """Position and outward axis of a face's magnet in the piece frame.

    Args:
        face: ``"W"``, ``"E"``, ``"A"`` or ``"B"``.

    Returns:
        ``(position (2,), axis (2,))``.
    """
    axis = np.array(FACE_AXES[face])
    return axis * (PIECE_SIZE / 2.0), axis


def face_world(pose: np.ndarray, face: str) -> tuple[np.ndarray, np.ndarray]:
    """World position and outward axis of a face of a piece at ``pose`` (x, y, yaw)."""
    pos, axis = face_frame(face)
    c, s = math.cos(pose[2]), math.sin(pose[2])
    rot = np.array([[c, -s], [s, c]])
    return pose[:2] + rot @ pos, rot @ axis


def snap_pose(pose_a: np.ndarray, face_a: str, face_b: str) -> np.ndarray:
    """Pose of piece b that puts its ``face_b`` on ``face_a`` of piece a, axes opposed.

    Args:
        pose_a: (x, y, yaw) of piece a.
        face_a: face of piece a.
        face_b: face of piece b.

    Returns:
        (x, y, yaw) of piece b, yaw in (-pi, pi].
    """
    pa, axis_a = face_world(pose_a, face_a)
    _, axis_b = face_frame(face_b)
    yaw = math.atan2(-axis_a[1], -axis_a[0]) - math.atan2(axis_b[1], axis_b[0])
    yaw = math.atan2(math.sin(yaw), math.cos(yaw))
    pos_b, _ = face_frame(face_b)
    c, s = math.cos(yaw), math.sin(yaw)
    centre = pa - np.array([c * pos_b[0] - s * pos_b[1], s * pos_b[0] + c * pos_b[1]])
    return np.array([centre[0], centre[1], yaw])


def default_outward_face(piece_type: str) -> str:
    """The face that points outward when a lone piece of this type is carried."""
    return CARRIED_OUTWARD[piece_type][1]


def puzzle_compatible(type_a: str, face_a: str, type_b: str, face_b: str) -> bool:
    """Whether two (type, face) side magnets form one of the plan's bonds (order-free)."""
    pair = {(type_a, face_a), (type_b, face_b)}
    return any(set(faces) == pair for faces in BOND_FACES.values())
