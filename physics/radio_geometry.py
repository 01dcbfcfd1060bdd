"""Emitter directions in the report's receiver frame.

The report's frame (Webots): x and z lie in the ground plane, y points up and
z points straight behind the receiver, so x points to its right. An emitter
dead ahead reads (0, 0, -1), one to the left (-1, 0, 0), one behind (0, 0, 1).
In the planar world every emitter is in the ground plane, so y = 0.
"""

from __future__ import annotations

import numpy as np


def report_directions(origin: np.ndarray, forward: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Unit directions from receivers to emitters in the receivers' report frames.

    Broadcasts: ``origin`` (..., 2), ``forward`` (...) angles of the receivers'
    forward axes (rad, counter-clockwise from world x), ``points`` (..., 2).

    Returns:
        (..., 3) unit vectors (x, y, z); zeros where a point coincides with the origin.
    """
    delta = np.asarray(points, dtype=float) - np.asarray(origin, dtype=float)
    f = np.asarray(forward, dtype=float)
    c, s = np.cos(f), np.sin(f)
    ahead = delta[..., 0] * c + delta[..., 1] * s
    left = -delta[..., 0] * s + delta[..., 1] * c
    norm = np.hypot(ahead, left)
    with np.errstate(invalid="ignore", divide="ignore"):
        x = np.where(norm > 0, -left / norm, 0.0)
        z = np.where(norm > 0, -ahead / norm, 0.0)
    return np.stack([x, np.zeros_like(x), z], axis=-1)


def distances(origin: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Euclidean distances in the ground plane, broadcasting (..., 2) arrays (m)."""
    delta = np.asarray(points, dtype=float) - np.asarray(origin, dtype=float)
    return np.hypot(delta[..., 0], delta[..., 1])


def turn_angle(direction: np.ndarray) -> np.ndarray:
    """The report's ROTATING angle atan2(x, z) for directions (..., 3) (rad)."""
    d = np.asarray(direction, dtype=float)
    return np.arctan2(d[..., 0], d[..., 2])
