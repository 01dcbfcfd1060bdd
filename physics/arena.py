"""The walled hexagonal arena: geometry, size rule and wall segments."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from physics.errors import PhysicsConfigError
from physics.puzzle import PIECE_SIZE
from physics.robot import BODY_RADIUS

DEFAULT_CIRCUMRADIUS = 0.9
"""Default circumradius (m): room for the report's 4 robots and 5 pieces (2.1 m^2)."""
MIN_CIRCUMRADIUS = 0.5
"""Smallest circumradius :meth:`HexArena.for_population` returns (m)."""
WALL_THICKNESS = 0.1
"""Wall thickness (m); thicker than Bullet's 0.04 m box margin so faces stay flat."""
WALL_HEIGHT = 0.3
"""Wall height (m), centred at z = 0.05 so the IR plane is far from the box edges."""
WALL_OVERLAP = 0.02
"""Adjacent wall segments overlap by this much (m), more than Bullet's edge rounding."""
WALL_SEGMENT = 0.6
"""Longest wall segment (m): long walls are split so each has a small bounding box."""


def _footprint(n_robots: int, n_pieces: int) -> float:
    return n_robots * math.pi * BODY_RADIUS**2 + n_pieces * PIECE_SIZE**2


@dataclass(frozen=True)
class HexArena:
    """A regular hexagon with walls, centred at the origin, two corners on the x axis.

    Attributes:
        circumradius: distance from the centre to a corner of the inner wall faces (m).
    """

    circumradius: float = DEFAULT_CIRCUMRADIUS

    def __post_init__(self) -> None:
        r = self.circumradius
        if not (isinstance(r, int | float) and math.isfinite(r) and r > 0):
            raise PhysicsConfigError(
                f"arena circumradius must be a positive number of metres, got {r!r}"
            )

    @classmethod
    def for_population(cls, n_robots: int, n_pieces: int) -> HexArena:
        """The arena for a population at the default arena's density.

        Rule: the footprint of bodies (robot discs plus piece squares) per unit of
        floor is that of the report's 4 robots and 5 pieces in the default arena,
        so the area grows linearly with the population; never below 0.5 m.

        Args:
            n_robots: number of robots (>= 0).
            n_pieces: number of pieces (>= 0).

        Returns:
            The scaled arena.
        """
        if n_robots < 0 or n_pieces < 0 or n_robots + n_pieces == 0:
            raise PhysicsConfigError(
                f"population must be non-negative and not empty, got {n_robots} robots, "
                f"{n_pieces} pieces"
            )
        scale = math.sqrt(_footprint(n_robots, n_pieces) / _footprint(4, 5))
        return cls(max(MIN_CIRCUMRADIUS, DEFAULT_CIRCUMRADIUS * scale))

    @property
    def apothem(self) -> float:
        """Distance from the centre to the middle of a wall's inner face (m)."""
        return self.circumradius * math.sqrt(3.0) / 2.0

    @property
    def area(self) -> float:
        """Floor area inside the walls (m^2)."""
        return 1.5 * math.sqrt(3.0) * self.circumradius**2

    @cached_property
    def wall_normals(self) -> np.ndarray:
        """Outward unit normals of the six walls, shape (6, 2)."""
        a = np.pi / 6 + np.arange(6) * np.pi / 3
        return np.stack([np.cos(a), np.sin(a)], axis=1)

    @property
    def corners(self) -> np.ndarray:
        """The six inner corners, counter-clockwise from +x, shape (6, 2)."""
        a = np.arange(6) * np.pi / 3
        return self.circumradius * np.stack([np.cos(a), np.sin(a)], axis=1)

    def depth_outside(self, xy: np.ndarray) -> np.ndarray:
        """How far points lie beyond the inner wall faces (m; negative inside).

        Args:
            xy: points, shape (K, 2).

        Returns:
            Shape (K,): max over walls of (n . x - apothem).
        """
        return (np.asarray(xy) @ self.wall_normals.T).max(axis=1) - self.apothem

    def wall_segments(self) -> list[tuple[np.ndarray, float, float]]:
        """Wall boxes to build: (centre xy, yaw, length) for each segment.

        Each wall is one slab outside its half-plane; it runs past the corners by a
        wall thickness so the corners are closed, and it is cut into segments of at
        most :data:`WALL_SEGMENT` metres.
        """
        out = []
        length = self.circumradius + 2 * WALL_THICKNESS
        k = max(1, math.ceil(length / WALL_SEGMENT))
        seg = length / k
        for n in self.wall_normals:
            tangent = np.array([-n[1], n[0]])
            base = n * (self.apothem + WALL_THICKNESS / 2)
            yaw = math.atan2(n[1], n[0])
            for i in range(k):
                offset = -length / 2 + seg * (i + 0.5)
                out.append((base + tangent * offset, yaw, seg + WALL_OVERLAP))
        return out
