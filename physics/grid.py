"""A uniform grid of points for neighbour searches (numba).

The IR ray caster and the magnets' searches (:mod:`physics._kernels`) and
the radio's pairs in range (:mod:`abm.engine.radio_pairs`) bin points the
same way: square cells of a given side over the points' bounding box, filled
by a stable counting sort, so a search visits the 3 x 3 cells around a query
point only (:func:`neighbour_cells`).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def bounding_box(xy):
    """``(lo_x, lo_y, hi_x, hi_y)`` of points ``xy`` (N, >= 2); infinities for no points.

    The exact extremes, as ``xy.min(axis=0)`` and ``xy.max(axis=0)`` give them
    (NaN aside), without NumPy's slow reduction over a long first axis.
    """
    lo_x = np.inf
    lo_y = np.inf
    hi_x = -np.inf
    hi_y = -np.inf
    for i in range(xy.shape[0]):
        lo_x = min(lo_x, xy[i, 0])
        lo_y = min(lo_y, xy[i, 1])
        hi_x = max(hi_x, xy[i, 0])
        hi_y = max(hi_y, xy[i, 1])
    return lo_x, lo_y, hi_x, hi_y


@njit(cache=True)
def grid_bins(xy, side):
    """Bin points ``xy`` (N, >= 2: x and y in the first two columns) in cells of ``side``.

    Returns:
        ``(lo_x, lo_y, nx, ny, cell_of, start, members)``: the grid's corner
        (the points' smallest x and y), its size in cells, each point's cell
        ``cx * ny + cy`` with ``cx = int((x - lo_x) / side)``, and the points
        of cell ``c`` as ``members[start[c]:start[c + 1]]`` in ascending order.
        No points: a 1 x 1 grid with no members.
    """
    n = xy.shape[0]
    lo_x, lo_y, hi_x, hi_y = bounding_box(xy)
    nx = int((hi_x - lo_x) / side) + 1 if n else 1
    ny = int((hi_y - lo_y) / side) + 1 if n else 1
    cell_of = np.empty(n, dtype=np.int64)
    start = np.zeros(nx * ny + 1, dtype=np.int64)
    for i in range(n):
        cx = int((xy[i, 0] - lo_x) / side)
        cy = int((xy[i, 1] - lo_y) / side)
        cell_of[i] = cx * ny + cy
        start[cell_of[i] + 1] += 1
    for k in range(nx * ny):
        start[k + 1] += start[k]
    members = np.empty(n, dtype=np.int64)
    fill = start[:-1].copy()
    for i in range(n):
        members[fill[cell_of[i]]] = i
        fill[cell_of[i]] += 1
    return lo_x, lo_y, nx, ny, cell_of, start, members


@njit(cache=True)
def neighbour_cells(x, y, lo_x, lo_y, side, nx, ny):
    """The 3 x 3 cells around point (x, y) of a :func:`grid_bins` grid, as index ranges.

    Returns:
        ``(x0, x1, y0, y1)``: visit ``cx * ny + cy`` for ``x0 <= cx < x1`` and
        ``y0 <= cy < y1``; empty ranges for a point farther than a cell from the grid.
    """
    fx = (x - lo_x) / side
    fy = (y - lo_y) / side
    if fx < -1.0 or fy < -1.0 or fx >= nx + 1.0 or fy >= ny + 1.0:
        return 0, 0, 0, 0
    cx = int(np.floor(fx))
    cy = int(np.floor(fy))
    return max(cx - 1, 0), min(cx + 2, nx), max(cy - 1, 0), min(cy + 2, ny)
