"""Magnets as Webots connectors: the rule and the vectorised search for pairs in position.

Two magnets are *in position* when their origins are closer than the rule's
distance tolerance and their outward axes are anti-parallel within its axis
tolerance (docs/domain_notes.md section 3); a pair locks only if the rule also calls it
compatible. The world searches by numba grids (:mod:`physics._kernels`) and,
for a few magnets, in plain Python; SciPy's k-d tree searches are the
references they are tested against. The world turns the pairs found into
Bullet constraints.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy.spatial import cKDTree

from physics._kernels import nearest_within, side_pairs_within

DISTANCE_TOLERANCE = 0.02
"""Report: magnets lock within 2 cm (m)."""
AXIS_TOLERANCE = 0.2
"""Report: and with their axes within 0.2 rad of anti-parallel (rad)."""
SMALL_BAR_SEARCH = 256
"""Up to this many (armed bar, piece) pairs the bar search runs in plain Python
(:func:`bar_candidates_small`)."""
SMALL_SIDE_SEARCH = 24
"""Up to this many armed side magnets the search runs in plain Python
(:func:`side_candidates_small`): NumPy's and the k-d tree's per-call overhead
dominates there."""


class ConnectorRule:
    """Which side-magnet pairs may lock, and the tolerances of being in position.

    Subclass it (or pass any object with ``compatible`` and, optionally, the two
    tolerance attributes) to make compatibility depend on the plan and the
    current species.

    Attributes:
        distance_tolerance: largest distance between magnet origins (m).
        axis_tolerance: largest angle between one axis and the other's opposite (rad).
    """

    def __init__(
        self, distance_tolerance: float = DISTANCE_TOLERANCE, axis_tolerance: float = AXIS_TOLERANCE
    ) -> None:
        self.distance_tolerance = float(distance_tolerance)
        self.axis_tolerance = float(axis_tolerance)

    def compatible(self, piece_a: int, face_a: str, piece_b: int, face_b: str) -> bool:
        """Whether side magnet ``face_a`` of ``piece_a`` may lock to ``face_b`` of ``piece_b``."""
        return True


class PuzzleConnectorRule(ConnectorRule):
    """The default rule: a pair locks if its (type, face) pair is one of the puzzle's bonds.

    Args:
        piece_type: maps a piece index to its base type.
        puzzle: the :class:`physics.puzzle.Puzzle` whose bonds' faces may lock.
        **tolerances: passed to :class:`ConnectorRule`.
    """

    def __init__(self, piece_type: Callable[[int], str], puzzle, **tolerances: float) -> None:
        super().__init__(**tolerances)
        self._piece_type = piece_type
        self._puzzle = puzzle

    def compatible(self, piece_a: int, face_a: str, piece_b: int, face_b: str) -> bool:
        """True when the two faces make one of the puzzle's bonds (``Puzzle.compatible``)."""
        return self._puzzle.compatible(
            self._piece_type(piece_a), face_a, self._piece_type(piece_b), face_b
        )


def bar_candidates(
    tips: np.ndarray, tops: cKDTree | None, distance: float
) -> list[tuple[int, int]]:
    """For each bar magnet, the nearest top magnet if it lies within ``distance``.

    The reference search, by SciPy's k-d tree: the world uses
    :func:`bar_candidates_grid` and, for a few magnets,
    :func:`bar_candidates_small`, both tested against it.

    In the planar world both axes are vertical and opposed (the bar magnet faces
    down, the top magnet up), so only the distance decides.

    Args:
        tips: bar magnet positions, shape (A, 2).
        tops: k-d tree of the free top magnet positions (None if there are none).
        distance: distance tolerance (m).

    Returns:
        ``(i, j)`` index pairs into ``tips`` and the tree's points, ordered by i.
    """
    if len(tips) == 0 or tops is None:
        return []
    dist, idx = tops.query(tips, k=1, distance_upper_bound=distance)
    hit = np.nonzero(dist < distance)[0]
    return [(int(i), int(idx[i])) for i in hit]


def bar_candidates_grid(
    tips: np.ndarray, tops: np.ndarray, distance: float
) -> list[tuple[int, int]]:
    """:func:`bar_candidates` by a grid of the tops (no k-d tree to build): the same pairs.

    Args:
        tips: bar magnet positions, shape (A, 2).
        tops: free top magnet positions, shape (K, 2).
        distance: distance tolerance (m).

    Returns:
        ``(i, j)`` index pairs into ``tips`` and ``tops``, ordered by i.
    """
    if len(tips) == 0 or len(tops) == 0:
        return []
    best = np.empty(len(tips), dtype=np.int64)
    tips = np.ascontiguousarray(tips, dtype=float)
    if not nearest_within(tips, np.ascontiguousarray(tops, dtype=float), float(distance), best):
        return []
    hit = np.nonzero(best >= 0)[0]
    return list(zip(hit.tolist(), best[hit].tolist(), strict=True))


def compile_searches() -> None:
    """Compile the grid searches' numba kernels now (or load them from numba's cache).

    A crowd takes the grid paths only some steps into a run, when enough bars
    and side magnets are armed; a benchmark calls this before it times
    anything, so that no compilation lands in a timed stretch (on a fresh
    checkout, about a second). The inputs have the types the world passes.
    """
    xy = np.zeros((2, 2))
    bar_candidates_grid(xy, xy + 1.0, DISTANCE_TOLERANCE)
    side_candidates_grid(xy, np.ones(2), np.zeros(2), xy, xy, DISTANCE_TOLERANCE, AXIS_TOLERANCE)


def bar_candidates_small(
    tips: list[tuple[float, float]], tops: list[list[float]], distance: float
) -> list[tuple[int, int]]:
    """:func:`bar_candidates` in plain Python for a few magnets: the same pairs.

    The nearest top is the one of least squared distance (the first on a tie),
    and it is a hit when the square root of that is below ``distance``, as the
    k-d tree's query computes them; its upper bound only drops points with
    squared distance above ``distance**2``, which are no hit either (the
    square root is correctly rounded and monotone).

    Args:
        tips: bar magnet positions.
        tops: free top magnet positions, in the k-d tree's point order.
        distance: distance tolerance (m).

    Returns:
        ``(i, j)`` index pairs into ``tips`` and ``tops``, ordered by i.
    """
    if not tips or not tops:
        return []
    out = []
    for i, (tx, ty) in enumerate(tips):
        best, best_j = math.inf, -1
        for j, (x, y) in enumerate(tops):
            dx, dy = tx - x, ty - y
            d2 = dx * dx + dy * dy
            if d2 < best:
                best, best_j = d2, j
        if math.sqrt(best) < distance:
            out.append((i, best_j))
    return out


def side_candidates(
    pos: np.ndarray, axis: np.ndarray, distance: float, axis_tolerance: float
) -> list[tuple[int, int]]:
    """Pairs of side magnets in position: close origins and opposed axes.

    The reference search, by SciPy's k-d tree: the world uses
    :func:`side_candidates_grid` and, for a few magnets,
    :func:`side_candidates_small`, both tested against it.

    Args:
        pos: magnet origins, shape (K, 2).
        axis: outward unit axes, shape (K, 2).
        distance: distance tolerance (m).
        axis_tolerance: axis tolerance (rad).

    Returns:
        ``(i, j)`` with i < j, sorted by distance then indices.
    """
    if len(pos) < 2:
        return []
    pairs = cKDTree(pos).query_pairs(distance, output_type="ndarray")
    if len(pairs) == 0:
        return []
    i, j = pairs[:, 0], pairs[:, 1]
    d = np.linalg.norm(pos[i] - pos[j], axis=1)
    cos_opp = -(axis[i] * axis[j]).sum(axis=1)
    ok = (d < distance) & (cos_opp >= np.cos(axis_tolerance))
    order = np.lexsort((j[ok], i[ok], d[ok]))
    return [(int(a), int(b)) for a, b in zip(i[ok][order], j[ok][order], strict=True)]


def side_candidates_grid(
    centre: np.ndarray,
    cos_yaw: np.ndarray,
    sin_yaw: np.ndarray,
    local_pos: np.ndarray,
    local_axis: np.ndarray,
    distance: float,
    axis_tolerance: float,
) -> list[tuple[int, int]]:
    """:func:`side_candidates` from piece frames by a numba grid: the same pairs, in order.

    The magnets' world origins and axes are computed as the NumPy rotation
    of the reference tests computes them (``centre + R(yaw) local``), then binned in cells
    wider than ``distance`` (:func:`physics._kernels.side_pairs_within`); the
    kept pairs are those of ``d < distance`` and opposed axes, ``d`` and the
    axis cosine computed as :func:`side_candidates` does (its k-d tree only
    preselects a superset, see :func:`side_candidates_small`), sorted by
    distance, then indices.

    Args:
        centre: per magnet, its piece's (x, y), shape (K, 2).
        cos_yaw: per magnet, ``np.cos`` of its piece's yaw, shape (K,).
        sin_yaw: per magnet, ``np.sin`` of its piece's yaw, shape (K,).
        local_pos: per magnet, its origin in the piece frame, shape (K, 2).
        local_axis: per magnet, its outward unit axis in the piece frame, shape (K, 2).
        distance: distance tolerance (m).
        axis_tolerance: axis tolerance (rad).

    Returns:
        ``(i, j)`` with i < j, sorted by distance then indices.
    """
    if len(centre) < 2:
        return []
    i, j, d = side_pairs_within(
        np.ascontiguousarray(centre, dtype=float), np.ascontiguousarray(cos_yaw, dtype=float),
        np.ascontiguousarray(sin_yaw, dtype=float), np.ascontiguousarray(local_pos, dtype=float),
        np.ascontiguousarray(local_axis, dtype=float), float(distance),
        float(np.cos(axis_tolerance)),
    )  # fmt: skip
    if len(i) == 0:
        return []
    order = np.lexsort((j, i, d))
    return list(zip(i[order].tolist(), j[order].tolist(), strict=True))


def side_candidates_small(
    centre: list[list[float]],
    cos_yaw: list[float],
    sin_yaw: list[float],
    local_pos: list[tuple[float, float]],
    local_axis: list[tuple[float, float]],
    distance: float,
    axis_tolerance: float,
) -> list[tuple[int, int]]:
    """:func:`side_candidates` in plain Python for a few magnets, from piece frames.

    Every magnet's world origin and axis are computed with the same operations,
    in the same order, as the grid search's kernel and the reference tests'
    NumPy rotation (``centre + R(yaw) local``),
    and the pairs kept are those with ``d < distance`` and opposed axes, ``d``
    and the axis cosine computed as :func:`side_candidates` does. The k-d tree
    there only preselects pairs with ``d**2 <= distance**2`` (a superset of
    ``d < distance``: the square root is correctly rounded and monotone), so the
    result is the same list, in the same order.

    Args:
        centre: per magnet, its piece's (x, y).
        cos_yaw: per magnet, ``np.cos`` of its piece's yaw.
        sin_yaw: per magnet, ``np.sin`` of its piece's yaw.
        local_pos: per magnet, its origin in the piece frame.
        local_axis: per magnet, its outward unit axis in the piece frame.
        distance: distance tolerance (m).
        axis_tolerance: axis tolerance (rad).

    Returns:
        ``(i, j)`` with i < j, sorted by distance then indices.
    """
    k = len(centre)
    if k < 2:
        return []
    px, py, ax, ay = [], [], [], []
    for (x, y), cs, sn, (lx, ly), (ux, uy) in zip(
        centre, cos_yaw, sin_yaw, local_pos, local_axis, strict=True
    ):
        px.append(x + (cs * lx - sn * ly))
        py.append(y + (sn * lx + cs * ly))
        ax.append(cs * ux - sn * uy)
        ay.append(sn * ux + cs * uy)
    # d < distance implies d**2 <= fl(distance**2) (see above): a cheap superset first
    lim2 = distance * distance
    cos_tol = None
    found = []
    for i in range(k - 1):
        xi, yi = px[i], py[i]
        for j in range(i + 1, k):
            dx, dy = xi - px[j], yi - py[j]
            d2 = dx * dx + dy * dy
            if d2 > lim2:
                continue
            d = math.sqrt(d2)
            if cos_tol is None:
                cos_tol = float(np.cos(axis_tolerance))
            if d < distance and -(ax[i] * ax[j] + ay[i] * ay[j]) >= cos_tol:
                found.append((d, i, j))
    found.sort()
    return [(i, j) for _, i, j in found]
