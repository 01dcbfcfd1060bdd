"""Numba kernel of the radio's neighbour search: every (receiver, sender) pair in range.

Private to :mod:`abm.engine.radio`. Senders are binned in a uniform grid of
cells a little wider than the range, so each receiver is tested only against
the senders of the 3 x 3 cells around it; the pairs kept are exactly those
with ``dx^2 + dy^2 <= r^2`` (the same test, in the same floating-point
operations, as the dense and k-d tree searches it replaces), in the same order
(by receiver, then by sender).
"""

from __future__ import annotations

import numpy as np
from numba import njit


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
    lo_x = np.inf
    lo_y = np.inf
    hi_x = -np.inf
    hi_y = -np.inf
    for j in range(k):
        lo_x = min(lo_x, send_xy[j, 0])
        lo_y = min(lo_y, send_xy[j, 1])
        hi_x = max(hi_x, send_xy[j, 0])
        hi_y = max(hi_y, send_xy[j, 1])
    nx = int((hi_x - lo_x) / cell) + 1
    ny = int((hi_y - lo_y) / cell) + 1
    # counting sort of the senders by cell (stable: ascending index within a cell)
    cell_of = np.empty(k, np.int64)
    start = np.zeros(nx * ny + 1, np.int64)
    for j in range(k):
        c = int((send_xy[j, 0] - lo_x) / cell) * ny + int((send_xy[j, 1] - lo_y) / cell)
        cell_of[j] = c
        start[c + 1] += 1
    for c in range(nx * ny):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    members = np.empty(k, np.int64)
    for j in range(k):
        members[fill[cell_of[j]]] = j
        fill[cell_of[j]] += 1
    cap = max(16, 4 * m)
    ri = np.empty(cap, np.int64)
    si = np.empty(cap, np.int64)
    n = 0
    found = np.empty(k, np.int64)
    for i in range(m):
        rx = recv_xy[i, 0]
        ry = recv_xy[i, 1]
        fx = (rx - lo_x) / cell
        fy = (ry - lo_y) / cell
        if fx < -1.0 or fy < -1.0 or fx >= nx + 1.0 or fy >= ny + 1.0:
            continue  # farther than a cell from every sender
        cx = int(np.floor(fx))
        cy = int(np.floor(fy))
        nf = 0
        for gx in range(max(cx - 1, 0), min(cx + 2, nx)):
            for gy in range(max(cy - 1, 0), min(cy + 2, ny)):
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
