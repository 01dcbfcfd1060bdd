"""Braitenberg obstacle avoidance, the report's equation (1).

``phi_i = b_i + sum_j W_ji (1 - d_j / r)``, i in {left, right}, with the
weights, range and speed unit of Webots' ``braitenberg`` controller for the
Khepera III (``docs/domain_notes.md`` section 2). The bias ``b_i`` is
implicit in the weights (with nothing in sight both wheels get about
10.7 rad/s), so it is zero here. ``d_j`` is the raw IR value.

:func:`braitenberg_speeds` works on many robots at once (``(R, 9) -> (R, 2)``),
:func:`braitenberg_wheels` on one.
"""

from __future__ import annotations

import numpy as np

BRAITENBERG_RANGE = 2000.0
"""The range r of equation (1), in raw IR units."""

SPEED_UNIT = 0.00053429
"""Wheel speed (rad/s) per weight unit."""

MAX_WHEEL_SPEED = 19.1
"""Wheel speed clamp (rad/s) of the Khepera III motors."""

BIAS = (0.0, 0.0)
"""The speed bias b_i of equation (1): implicit in the weights."""

WEIGHTS = np.array(
    [
        [-5000.0, -5000.0],  # ds0
        [-20000.0, 40000.0],  # ds1
        [-30000.0, 50000.0],  # ds2
        [-70000.0, 70000.0],  # ds3
        [70000.0, -60000.0],  # ds4
        [50000.0, -40000.0],  # ds5
        [40000.0, -20000.0],  # ds6
        [-5000.0, -5000.0],  # ds7
        [-10000.0, -10000.0],  # ds8
    ]
)
"""W[j] = (left, right) weight of sensor j, shape (9, 2)."""
WEIGHTS.flags.writeable = False

_SCALED = WEIGHTS * SPEED_UNIT
_BIAS = np.asarray(BIAS)
_LEFT = tuple(_SCALED[:, 0].tolist())
_RIGHT = tuple(_SCALED[:, 1].tolist())


def braitenberg_speeds(ir: np.ndarray) -> np.ndarray:
    """Wheel speeds of equation (1) for many robots.

    Args:
        ir: Raw IR values, shape ``(R, 9)`` (or ``(9,)`` for one robot).

    Returns:
        Wheel speeds ``(left, right)`` in rad/s, shape ``(R, 2)`` (or ``(2,)``),
        clamped to ``+/-MAX_WHEEL_SPEED``.
    """
    d = np.asarray(ir, dtype=float)
    speeds = (1.0 - d / BRAITENBERG_RANGE) @ _SCALED + _BIAS
    # np.clip's values, without its Python-level wrapper
    return np.minimum(np.maximum(speeds, -MAX_WHEEL_SPEED), MAX_WHEEL_SPEED)


def braitenberg_wheels(ir: np.ndarray) -> tuple[float, float]:
    """Wheel speeds of equation (1) for one robot (plain Python: 9 values are
    cheaper without numpy).

    Args:
        ir: The robot's nine raw IR values.

    Returns:
        ``(left, right)`` in rad/s, clamped.
    """
    values = ir.tolist() if isinstance(ir, np.ndarray) else list(ir)
    left = right = 0.0
    for d, wl, wr in zip(values, _LEFT, _RIGHT, strict=True):
        f = 1.0 - d / BRAITENBERG_RANGE
        left += wl * f
        right += wr * f
    left, right = left + BIAS[0], right + BIAS[1]
    clamp = MAX_WHEEL_SPEED
    return max(-clamp, min(clamp, left)), max(-clamp, min(clamp, right))
