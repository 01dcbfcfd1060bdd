"""Numba kernels: the IR ray caster, the per-step pose checks and the magnets' searches.

Private to :mod:`physics.ir`, :mod:`physics.stepping`, :mod:`physics.magnets` and
:mod:`physics.world` (the wheel-speed clamp).
For the IR, robots are binned in a uniform grid of cells as wide as the cull
radius; each robot's rays are tested only against the robots within that radius
of it, found in the 3 x 3 cells around it. The result equals
:func:`physics.ir.ir_distances_numpy` to rounding (~1e-15 m), and the same
arithmetic without any culling exactly (tested).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from physics.grid import grid_bins, neighbour_cells


@njit(cache=True)
def ray_distances(poses, sensors, normals, apothem, radius, ray_range, cull, out):
    """Fill ``out`` (R, 9) with the distance to the first wall or other robot (inf: none).

    Args:
        poses: (R, 3) robot x, y, heading.
        sensors: (9, 3) sensor x, y, heading in the robot frame.
        normals: (6, 2) outward wall normals.
        apothem: distance from the centre to each wall's inner face.
        radius: robot disc radius.
        ray_range: ray length; hits beyond it read inf.
        cull: robots farther apart than this cannot see each other.
        out: (R, 9) output.
    """
    n = poses.shape[0]
    ns = sensors.shape[0]
    # ---- grid of robots --------------------------------------------------
    _lo_x, _lo_y, gx, gy, cell, count, order = grid_bins(poses, cull)
    r2 = radius * radius
    sc = np.empty(ns)
    ss = np.empty(ns)
    for k in range(ns):
        sc[k] = math.cos(sensors[k, 2])
        ss[k] = math.sin(sensors[k, 2])
    # robots within the cull radius of robot i (a little slack: the bound is exact)
    reach2 = (cull * (1.0 + 1e-9)) ** 2
    near = np.empty(n, dtype=np.int64)
    for i in range(n):
        c = math.cos(poses[i, 2])
        s = math.sin(poses[i, 2])
        cx = cell[i] // gy
        cy = cell[i] % gy
        n_near = 0
        for ux in range(max(cx - 1, 0), min(cx + 2, gx)):
            for uy in range(max(cy - 1, 0), min(cy + 2, gy)):
                u = ux * gy + uy
                for m in range(count[u], count[u + 1]):
                    j = order[m]
                    ex = poses[j, 0] - poses[i, 0]
                    ey = poses[j, 1] - poses[i, 1]
                    if j != i and ex * ex + ey * ey <= reach2:
                        near[n_near] = j
                        n_near += 1
        depth = -np.inf
        for w in range(normals.shape[0]):
            depth = max(depth, poses[i, 0] * normals[w, 0] + poses[i, 1] * normals[w, 1])
        near_wall = depth > apothem - cull
        for k in range(ns):
            ox = poses[i, 0] + c * sensors[k, 0] - s * sensors[k, 1]
            oy = poses[i, 1] + s * sensors[k, 0] + c * sensors[k, 1]
            dx = c * sc[k] - s * ss[k]
            dy = s * sc[k] + c * ss[k]
            # walls: exit through the first inner face the ray crosses
            best = np.inf
            if near_wall:
                outside = False
                for w in range(normals.shape[0]):
                    on = ox * normals[w, 0] + oy * normals[w, 1]
                    dn = dx * normals[w, 0] + dy * normals[w, 1]
                    if on > apothem:
                        outside = True
                    if dn > 1e-12:
                        t = (apothem - on) / dn
                        if t < best:
                            best = t
                if outside:
                    best = 0.0
            # the other robots near robot i (the nearest hit: order does not matter)
            for m in range(n_near):
                j = near[m]
                fx = ox - poses[j, 0]
                fy = oy - poses[j, 1]
                b = fx * dx + fy * dy
                cc = fx * fx + fy * fy - r2
                if cc <= 0.0:
                    t = 0.0
                else:
                    disc = b * b - cc
                    if disc < 0.0:
                        continue
                    t = -b - math.sqrt(disc)
                    if t < 0.0:
                        continue
                if t < best:
                    best = t
            out[i, k] = best if best <= ray_range else np.inf


@njit(cache=True)
def pose_check(flat, z0, normals, apothem, escape, drift_z, drift_tilt, pose, status):
    """Turn (K, 7) position+quaternion rows into planar poses and flag bad bodies.

    Args:
        flat: (K, 7) x, y, z, qx, qy, qz, qw.
        z0: the bodies' plane height.
        normals: (6, 2) outward wall normals.
        apothem: distance from the centre to a wall's inner face.
        escape: depth beyond a wall face that counts as outside the arena.
        drift_z: height error that needs a correction.
        drift_tilt: tilt that needs a correction.
        pose: (K, 3) output x, y, yaw.
        status: (K,) output: 0 fine, 1 non-finite, 2 outside the arena, 3 drifted.

    Returns:
        The number of bodies whose status is not 0.
    """
    n_bad = 0
    for i in range(flat.shape[0]):
        finite = True
        for j in range(7):
            if not math.isfinite(flat[i, j]):
                finite = False
        qx, qy, qz, qw = flat[i, 3], flat[i, 4], flat[i, 5], flat[i, 6]
        pose[i, 0] = flat[i, 0]
        pose[i, 1] = flat[i, 1]
        pose[i, 2] = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        if not finite:
            status[i] = 1
            n_bad += 1
            continue
        depth = -np.inf
        for w in range(normals.shape[0]):
            depth = max(depth, flat[i, 0] * normals[w, 0] + flat[i, 1] * normals[w, 1] - apothem)
        if depth > escape:
            status[i] = 2
            n_bad += 1
        elif abs(flat[i, 2] - z0) > drift_z or 2.0 * math.sqrt(qx * qx + qy * qy) > drift_tilt:
            status[i] = 3
            n_bad += 1
        else:
            status[i] = 0
    return n_bad


@njit(cache=True)
def clamp_wheels(left, right, limit, out_left, out_right):
    """Wheel speeds clamped to ``+/-limit`` into the outputs, as ``np.clip`` gives them.

    Args:
        left, right: (R,) commanded wheel speeds (rad/s).
        limit: the largest speed magnitude.
        out_left, out_right: (R,) outputs.

    Returns:
        False (the outputs then partly filled) if any speed is not finite.
    """
    for i in range(left.shape[0]):
        a = left[i]
        b = right[i]
        if not (math.isfinite(a) and math.isfinite(b)):
            return False
        out_left[i] = min(max(a, -limit), limit)
        out_right[i] = min(max(b, -limit), limit)
    return True


@njit(cache=True)
def drive(left, right, wheel_radius, track, heading, sent, dirty, half_dt, send):
    """Base velocities of the kinematic drive; marks which robots need a Bullet call.

    Args:
        left: (R,) left wheel speeds (rad/s, clamped).
        right: (R,) right wheel speeds.
        wheel_radius: wheel radius (m).
        track: distance between the wheels (m).
        heading: (R,) headings at the start of the step.
        sent: (R, 3) velocities Bullet has (updated in place for the robots sent).
        dirty: (R,) robots whose Bullet velocity may differ from ``sent``.
        half_dt: half the control step (midpoint heading).
        send: (R,) output, True where a call is needed.

    The forward speed and turn rate are :func:`physics.robot.wheel_twist`'s,
    the same operations in the same order.

    Returns:
        Number of robots to send.
    """
    n = 0
    for i in range(left.shape[0]):
        v = wheel_radius * (left[i] + right[i]) / 2.0
        w = wheel_radius * (right[i] - left[i]) / track
        h = heading[i] + w * half_dt
        vx = v * math.cos(h)
        vy = v * math.sin(h)
        if dirty[i] or vx != sent[i, 0] or vy != sent[i, 1] or w != sent[i, 2]:
            sent[i, 0] = vx
            sent[i, 1] = vy
            sent[i, 2] = w
            send[i] = True
            n += 1
        else:
            send[i] = False
        dirty[i] = False
    return n


@njit(cache=True)
def predict(pose, sent, dt, n_sub):
    """Advance undisturbed robots by their velocities, ``n_sub`` Bullet substeps of ``dt``."""
    for i in range(pose.shape[0]):
        for _ in range(n_sub):
            pose[i, 0] += sent[i, 0] * dt
            pose[i, 1] += sent[i, 1] * dt
            pose[i, 2] += sent[i, 2] * dt
        pose[i, 2] = (pose[i, 2] + math.pi) % (2.0 * math.pi) - math.pi


@njit(cache=True)
def nearest_within(tips, tops, distance, best_j):
    """For each tip, the nearest top if the root of its squared distance is below ``distance``.

    The nearest is the top of least ``dx * dx + dy * dy`` (the lowest index on a
    tie), as :func:`physics.magnets.bar_candidates_small` and the k-d tree query
    compute it; tops are binned in cells wider than ``distance`` (about one top
    a cell), so a tip is tested against the 3 x 3 cells around it only (a top
    outside them is farther than ``distance``).

    Args:
        tips: (A, 2) bar magnet positions.
        tops: (K, 2) free top magnet positions.
        distance: distance tolerance (m).
        best_j: (A,) int64 output: the top's index, or -1 for no hit.

    Returns:
        The number of hits.
    """
    a = tips.shape[0]
    k = tops.shape[0]
    if k == 0:
        best_j[:] = -1
        return 0
    # cells at least a little wider than the tolerance, and about one top a cell
    span = max(tops[:, 0].max() - tops[:, 0].min(), tops[:, 1].max() - tops[:, 1].min())
    cell = max(distance * (1.0 + 1e-9) + 1e-12, span / math.sqrt(k))
    lo_x, lo_y, nx, ny, _cell_of, start, members = grid_bins(tops, cell)
    hits = 0
    for i in range(a):
        tx = tips[i, 0]
        ty = tips[i, 1]
        best_j[i] = -1
        x0, x1, y0, y1 = neighbour_cells(tx, ty, lo_x, lo_y, cell, nx, ny)
        best = np.inf
        bj = -1
        for gx in range(x0, x1):
            for gy in range(y0, y1):
                c = gx * ny + gy
                for t in range(start[c], start[c + 1]):
                    j = members[t]
                    dx = tx - tops[j, 0]
                    dy = ty - tops[j, 1]
                    d2 = dx * dx + dy * dy
                    if d2 < best or (d2 == best and j < bj):
                        best = d2
                        bj = j
        if bj >= 0 and math.sqrt(best) < distance:
            best_j[i] = bj
            hits += 1
    return hits


@njit(cache=True)
def side_pairs_within(centre, cos_yaw, sin_yaw, local_pos, local_axis, distance, cos_tol):
    """Side magnets in position: origins closer than ``distance``, axes opposed.

    Each magnet's world origin is ``centre + R(yaw) local_pos`` and its axis
    ``R(yaw) local_axis``, computed with the operations, in the order, of the
    NumPy rotation the tests give the reference search (``cs * x - sn * y``,
    ``sn * x + cs * y``, then the centre added); ``d`` is
    ``sqrt(dx * dx + dy * dy)`` of ``i``'s origin minus ``j``'s, as
    ``np.linalg.norm`` computes it, and a pair is kept
    when ``d < distance`` and ``-(axis_i . axis_j) >= cos_tol``. Magnets are
    binned in cells wider than ``distance`` (about one a cell), so each is
    tested against the 3 x 3 cells around it only.

    Args:
        centre: (K, 2) each magnet's piece centre.
        cos_yaw, sin_yaw: (K,) cosine and sine of each magnet's piece yaw.
        local_pos, local_axis: (K, 2) origin and outward axis in the piece frame.
        distance: distance tolerance (m).
        cos_tol: cosine of the axis tolerance.

    Returns:
        ``(i, j, d)``: the pairs with ``i < j``, unordered, and their distances.
    """
    k = centre.shape[0]
    pos = np.empty((k, 2))
    axis = np.empty((k, 2))
    for m in range(k):
        cs = cos_yaw[m]
        sn = sin_yaw[m]
        lx = local_pos[m, 0]
        ly = local_pos[m, 1]
        pos[m, 0] = centre[m, 0] + (cs * lx - sn * ly)
        pos[m, 1] = centre[m, 1] + (sn * lx + cs * ly)
        ux = local_axis[m, 0]
        uy = local_axis[m, 1]
        axis[m, 0] = cs * ux - sn * uy
        axis[m, 1] = sn * ux + cs * uy
        if not (math.isfinite(pos[m, 0]) and math.isfinite(pos[m, 1])):
            raise ValueError("magnet positions must be finite")  # as the k-d tree refuses them
    out_i = np.empty(0, dtype=np.int64)
    out_j = np.empty(0, dtype=np.int64)
    out_d = np.empty(0)
    if k < 2:
        return out_i, out_j, out_d
    span = max(pos[:, 0].max() - pos[:, 0].min(), pos[:, 1].max() - pos[:, 1].min())
    cell = max(distance * (1.0 + 1e-9) + 1e-12, span / math.sqrt(k))
    lo_x, lo_y, nx, ny, _cell_of, start, members = grid_bins(pos, cell)
    for rnd in range(2):  # count, then fill
        n = 0
        for i in range(k):
            x0, x1, y0, y1 = neighbour_cells(pos[i, 0], pos[i, 1], lo_x, lo_y, cell, nx, ny)
            for gx in range(x0, x1):
                for gy in range(y0, y1):
                    c = gx * ny + gy
                    for t in range(start[c], start[c + 1]):
                        j = members[t]
                        if j <= i:
                            continue
                        dx = pos[i, 0] - pos[j, 0]
                        dy = pos[i, 1] - pos[j, 1]
                        d = math.sqrt(dx * dx + dy * dy)
                        opposed = -(axis[i, 0] * axis[j, 0] + axis[i, 1] * axis[j, 1])
                        if d < distance and opposed >= cos_tol:
                            if rnd == 1:
                                out_i[n] = i
                                out_j[n] = j
                                out_d[n] = d
                            n += 1
        if rnd == 0:
            if n == 0:
                break
            out_i = np.empty(n, dtype=np.int64)
            out_j = np.empty(n, dtype=np.int64)
            out_d = np.empty(n)
    return out_i, out_j, out_d


@njit(cache=True)
def take_robot_poses(fetched, rows, pose, dirty, tol):
    """Put fetched robot poses into the predicted ``pose``; mark those that were disturbed.

    A robot whose fetched pose differs from its prediction by more than ``tol``
    (metres, or radians of heading the short way round) kept no velocity it was
    sent: ``dirty[r]`` is set so the next step sends it again.

    Args:
        fetched: (K, 3) poses from Bullet.
        rows: (K,) robot index of each fetched row.
        pose: (R, 3) predicted poses, updated in place with the fetched rows.
        dirty: (R,) bool, set in place.
        tol: the largest difference that counts as undisturbed.
    """
    two_pi = 2 * np.pi
    for k in range(rows.shape[0]):
        r = rows[k]
        oh = abs(fetched[k, 2] - pose[r, 2])
        off = max(abs(fetched[k, 0] - pose[r, 0]), abs(fetched[k, 1] - pose[r, 1]),
                  min(oh, two_pi - oh))  # fmt: skip
        if off > tol:
            dirty[r] = True
        pose[r, 0] = fetched[k, 0]
        pose[r, 1] = fetched[k, 1]
        pose[r, 2] = fetched[k, 2]


@njit(cache=True)
def take_piece_poses(fetched, rows, ppose, pprev, carried, settled_m, moved, settling):
    """Put fetched piece poses into ``ppose``; list the free ones that moved.

    Args:
        fetched: (K, 3) poses from Bullet.
        rows: (K,) piece index of each fetched row.
        ppose: (P, 3) the pose cache, updated in place.
        pprev: (P, 3) the poses before this step.
        carried: (P,) bool, pieces a robot holds (they move with it: not listed).
        settled_m: a step shorter than this (m) means the piece came to rest.
        moved: (K,) output: row numbers ``k`` of the free pieces that moved, first.
        settling: (K,) output: for each of those, whether it moved ``settled_m`` or more.

    Returns:
        How many free pieces moved.
    """
    n = 0
    for k in range(rows.shape[0]):
        q = rows[k]
        ppose[q, 0] = fetched[k, 0]
        ppose[q, 1] = fetched[k, 1]
        ppose[q, 2] = fetched[k, 2]
        if carried[q]:
            continue
        if ppose[q, 0] != pprev[q, 0] or ppose[q, 1] != pprev[q, 1] or ppose[q, 2] != pprev[q, 2]:
            moved[n] = k
            step = max(abs(ppose[q, 0] - pprev[q, 0]), abs(ppose[q, 1] - pprev[q, 1]))
            settling[n] = step > settled_m
            n += 1
    return n
