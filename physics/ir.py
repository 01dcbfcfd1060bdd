"""The nine IR distance sensors, by a vectorised ray caster equal to Bullet's.

Rays lie in the IR plane (0.027 m above the ground). In this world only robot
bodies (circles of radius 0.064 m in that plane) and the walls (the six inner
faces of the hexagon) reach the plane: pieces are 0.015 m thick, so rays pass
over them. A ray never sees its own robot (as in Webots). Robots that could be
hit are culled with a k-d tree, then all rays are intersected at once.
"""

from __future__ import annotations

import numpy as np
import pybullet as p
from scipy.spatial import cKDTree

from physics._kernels import ray_distances
from physics.arena import HexArena
from physics.robot import BODY_RADIUS, IR_HEIGHT, IR_POSES, IR_RANGE

_SENSOR_REACH = float(np.hypot(IR_POSES[:, 0], IR_POSES[:, 1]).max())
CULL_RADIUS = _SENSOR_REACH + IR_RANGE + BODY_RADIUS
"""Robots farther apart than this (m) cannot see each other."""


def sensor_rays(poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World origins and unit directions of every robot's nine rays.

    Args:
        poses: robot poses (x, y, heading), shape (R, 3).

    Returns:
        ``(origins (R, 9, 2), directions (R, 9, 2))``.
    """
    c = np.cos(poses[:, 2])[:, None]
    s = np.sin(poses[:, 2])[:, None]
    sx, sy = IR_POSES[None, :, 0], IR_POSES[None, :, 1]
    ox = poses[:, 0:1] + c * sx - s * sy
    oy = poses[:, 1:2] + s * sx + c * sy
    ang = poses[:, 2:3] + IR_POSES[None, :, 2]
    return np.stack([ox, oy], axis=-1), np.stack([np.cos(ang), np.sin(ang)], axis=-1)


def _wall_distances(origins: np.ndarray, dirs: np.ndarray, arena: HexArena) -> np.ndarray:
    normals = arena.wall_normals  # (6, 2)
    on = origins @ normals.T  # (R, 9, 6)
    dn = dirs @ normals.T
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(dn > 1e-12, (arena.apothem - on) / dn, np.inf)
    t = t.min(axis=-1)
    outside = (on > arena.apothem).any(axis=-1)
    return np.where(outside, 0.0, t)


def _robot_distances(origins: np.ndarray, dirs: np.ndarray, centres: np.ndarray) -> np.ndarray:
    n = len(centres)
    out = np.full((n, 9), np.inf)
    if n < 2:
        return out
    pairs = cKDTree(centres).query_pairs(CULL_RADIUS, output_type="ndarray")
    if len(pairs) == 0:
        return out
    src = np.concatenate([pairs[:, 0], pairs[:, 1]])
    dst = np.concatenate([pairs[:, 1], pairs[:, 0]])
    f = origins[src] - centres[dst][:, None, :]  # (Q, 9, 2)
    d = dirs[src]
    b = (f * d).sum(-1)
    cc = (f * f).sum(-1) - BODY_RADIUS**2
    disc = b * b - cc
    root = np.sqrt(np.maximum(disc, 0.0))
    t = -b - root
    t = np.where(cc <= 0.0, 0.0, np.where((disc >= 0.0) & (t >= 0.0), t, np.inf))
    flat = out.reshape(-1)
    idx = (src[:, None] * 9 + np.arange(9)[None, :]).reshape(-1)
    np.minimum.at(flat, idx, t.reshape(-1))
    return out


def ir_distances_numpy(poses: np.ndarray, arena: HexArena) -> np.ndarray:
    """Distance along each IR ray to the first wall or other robot (NumPy, k-d tree culling).

    Args:
        poses: robot poses (x, y, heading), shape (R, 3).
        arena: the arena whose walls the rays see.

    Returns:
        Shape (R, 9), metres; ``inf`` where nothing lies within :data:`IR_RANGE`.
    """
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    origins, dirs = sensor_rays(poses)
    dist = np.minimum(
        _wall_distances(origins, dirs, arena), _robot_distances(origins, dirs, poses[:, :2])
    )
    return np.where(dist <= IR_RANGE, dist, np.inf)


def ir_distances(poses: np.ndarray, arena: HexArena) -> np.ndarray:
    """Distance along each IR ray to the first wall or other robot (compiled kernel).

    Same result as :func:`ir_distances_numpy`, with grid culling in one numba call.

    Args:
        poses: robot poses (x, y, heading), shape (R, 3).
        arena: the arena whose walls the rays see.

    Returns:
        Shape (R, 9), metres; ``inf`` where nothing lies within :data:`IR_RANGE`.
    """
    poses = np.ascontiguousarray(poses, dtype=float).reshape(-1, 3)
    out = np.empty((len(poses), len(IR_POSES)))
    ray_distances(
        poses, IR_POSES, arena.wall_normals, arena.apothem, BODY_RADIUS, IR_RANGE, CULL_RADIUS, out
    )
    return out


def bullet_ir_distances(client: int, robot_bodies: list[int], poses: np.ndarray) -> np.ndarray:
    """The same distances by Bullet's ``rayTestBatch`` (the reference; slow).

    Each robot's own body is masked out of its rays with a collision filter group.

    Args:
        client: PyBullet client id.
        robot_bodies: body id of each robot.
        poses: robot poses, shape (R, 3).

    Returns:
        Shape (R, 9), metres; ``inf`` where the ray hits nothing.
    """
    origins, dirs = sensor_rays(np.asarray(poses, dtype=float))
    out = np.full((len(robot_bodies), 9), np.inf)
    own_group = 4
    for r, body in enumerate(robot_bodies):
        start = np.concatenate([origins[r], np.full((9, 1), IR_HEIGHT)], axis=1)
        end = start.copy()
        end[:, :2] += dirs[r] * IR_RANGE
        p.setCollisionFilterGroupMask(body, -1, own_group, -1, physicsClientId=client)
        hits = p.rayTestBatch(
            start.tolist(), end.tolist(), collisionFilterMask=~own_group, physicsClientId=client
        )
        p.setCollisionFilterGroupMask(body, -1, 1, -1, physicsClientId=client)
        for k, hit in enumerate(hits):
            if hit[0] >= 0:
                out[r, k] = hit[2] * IR_RANGE
    return out
