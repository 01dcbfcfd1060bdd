"""What a top-down picture shows, as plain arrays: the renderer's input.

:meth:`physics.world.World.scene` fills one from the world's cached poses and
magnet links; the abm adds what only it knows (robot states, the species of
each piece's assembly, the simulated time). ``physics/render.py`` draws a
:class:`Scene` and never sees the world, so the renderer and the world do not
import each other, and an animation can keep cheap scenes during a run and
draw them afterwards.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Scene:
    """One instant of a world, top-down.

    Attributes:
        arena_corners: The hexagon's corners, shape (6, 2), metres.
        robot_poses: (x, y, heading) per robot, shape (R, 3).
        bar_armed: Whether each robot's bar magnet is armed, shape (R,).
        bar_piece: The piece each robot's bar magnet holds, -1 for none, shape (R,).
        piece_types: Base type of each piece.
        piece_poses: (x, y, yaw) per piece, shape (P, 3).
        armed_faces: Each piece's armed side magnet, or None.
        piece_faces: Each piece's side-magnet faces (its type's, from the puzzle).
        side_links: Each side bond once: (piece a, face a, piece b, face b), a < b.
        robot_states: Each robot's controller state (None: not known; drawn plain).
        piece_species: The species of each piece's assembly (None: its own type).
        time_s: Simulated time, written on the picture (None: not written).
    """

    arena_corners: np.ndarray
    robot_poses: np.ndarray
    bar_armed: np.ndarray
    bar_piece: np.ndarray
    piece_types: tuple[str, ...]
    piece_poses: np.ndarray
    armed_faces: tuple[str | None, ...]
    piece_faces: tuple[tuple[str, ...], ...]
    side_links: tuple[tuple[int, str, int, str], ...] = ()
    robot_states: tuple[str, ...] | None = None
    piece_species: tuple[str, ...] | None = None
    time_s: float | None = None

    @property
    def n_robots(self) -> int:
        """Number of robots."""
        return len(self.robot_poses)

    @property
    def n_pieces(self) -> int:
        """Number of pieces."""
        return len(self.piece_poses)

    @property
    def circumradius(self) -> float:
        """Distance from the arena's centre to its farthest corner (m)."""
        return float(np.hypot(*np.asarray(self.arena_corners).T).max())
