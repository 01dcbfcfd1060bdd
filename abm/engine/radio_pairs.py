"""Numba kernel of the radio's neighbour search: every (receiver, sender) pair in range.

Private to :mod:`abm.engine.radio`. Senders are binned in a uniform grid of
cells a little wider than the range (:func:`physics.grid.grid_bins`), so each
receiver is tested only against the senders of the 3 x 3 cells around it; the
pairs kept are exactly those with ``dx^2 + dy^2 <= r^2`` (the same test, in
the same floating-point operations, as the dense and k-d tree searches it
replaces), in the same order (by receiver, then by sender).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from physics.grid import grid_bins, neighbour_cells


@njit(cache=True)
def pairs_in_range(recv_xy, send_xy, radius, r2):
    """(receiver index, sender index) pairs with ``|recv - send|^2 <= r2``, sorted.

    Args:
        recv_xy: (M, 2) receiver positions.
        send_xy: (K, 2) sender positions.
        radius: the range (m): sets the grid's cell width.
        r2: the squared range the test uses (``radius * radius``).

    Returns:
        ``(ri, si)``, int64 arrays sorted by ``ri`` then ``si``.
    """
    m = recv_xy.shape[0]
    k = send_xy.shape[0]
    if m == 0 or k == 0:
        return np.empty(0, np.int64), np.empty(0, np.int64)
    cell = radius * (1.0 + 1e-9) + 1e-12
    lo_x, lo_y, nx, ny, _cell_of, start, members = grid_bins(send_xy, cell)
    cap = max(16, 4 * m)
    ri = np.empty(cap, np.int64)
    si = np.empty(cap, np.int64)
    n = 0
    found = np.empty(k, np.int64)
    for i in range(m):
        rx = recv_xy[i, 0]
        ry = recv_xy[i, 1]
        x0, x1, y0, y1 = neighbour_cells(rx, ry, lo_x, lo_y, cell, nx, ny)
        nf = 0
        for gx in range(x0, x1):
            for gy in range(y0, y1):
                c = gx * ny + gy
                for t in range(start[c], start[c + 1]):
                    j = members[t]
                    dx = rx - send_xy[j, 0]
                    dy = ry - send_xy[j, 1]
                    if dx * dx + dy * dy <= r2:
                        found[nf] = j
                        nf += 1
        # insertion sort: a receiver hears a handful of senders
        for a in range(1, nf):
            v = found[a]
            b = a - 1
            while b >= 0 and found[b] > v:
                found[b + 1] = found[b]
                b -= 1
            found[b + 1] = v
        if n + nf > cap:
            cap = max(2 * cap, n + nf)
            ri2 = np.empty(cap, np.int64)
            si2 = np.empty(cap, np.int64)
            ri2[:n] = ri[:n]
            si2[:n] = si[:n]
            ri = ri2
            si = si2
        for a in range(nf):
            ri[n] = i
            si[n] = found[a]
            n += 1
    return ri[:n].copy(), si[:n].copy()
