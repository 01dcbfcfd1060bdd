"""Random non-overlapping placement of robots and pieces in a hexagonal arena."""

from __future__ import annotations

import numpy as np

from physics.arena import HexArena
from physics.errors import PhysicsConfigError

CLEARANCE = 0.03
"""Free gap kept between placed bodies' bounding circles (m)."""
WALL_GAP = 0.01
"""Free gap kept between a placed body and the walls (m)."""
_BATCH = 32


def place_discs(
    arena: HexArena,
    radii: list[float],
    labels: list[str],
    rng: np.random.Generator,
    max_tries: int = 2000,
    existing: np.ndarray | None = None,
    existing_radii: np.ndarray | None = None,
) -> np.ndarray:
    """Centres for discs of the given radii, uniform in the arena, none overlapping.

    Args:
        arena: the arena.
        radii: bounding radius of each body to place (m).
        labels: name of each body, for the error message ("robot 3").
        rng: the run's generator.
        max_tries: candidate positions tried per body before giving up.
        existing: centres already occupied, shape (K, 2).
        existing_radii: their radii, shape (K,).

    Returns:
        Shape (len(radii), 2).

    Raises:
        PhysicsConfigError: when a body finds no free spot in ``max_tries`` tries.
    """
    if max_tries < 1:
        raise PhysicsConfigError(f"max_tries must be a positive integer, got {max_tries!r}")
    n = len(radii)
    cap = n + (0 if existing is None else len(existing))
    centres = np.empty((cap, 2))
    rad = np.empty(cap)
    k = 0
    if existing is not None and len(existing):
        centres[: len(existing)] = existing
        rad[: len(existing)] = existing_radii
        k = len(existing)
    out = np.empty((n, 2))
    r_out = arena.circumradius
    for i, (r, label) in enumerate(zip(radii, labels, strict=True)):
        tries = 0
        placed = False
        while tries < max_tries and not placed:
            m = min(_BATCH, max_tries - tries)
            tries += m
            cand = rng.uniform(-r_out, r_out, size=(m, 2))
            ok = arena.depth_outside(cand) <= -(r + WALL_GAP)
            for c in cand[ok]:
                if k == 0 or (np.hypot(*(centres[:k] - c).T) >= rad[:k] + r + CLEARANCE).all():
                    centres[k] = c
                    rad[k] = r
                    k += 1
                    out[i] = c
                    placed = True
                    break
        if not placed:
            raise PhysicsConfigError(
                f"cannot place {label} ({i + 1} of {n} bodies) without overlap in "
                f"{max_tries} tries: "
                f"arena circumradius {arena.circumradius:.3f} m is too small; "
                "use HexArena.for_population(n_robots, n_pieces)"
            )
    return out
