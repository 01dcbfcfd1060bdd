"""The Khepera III of docs/domain_notes.md section 1: body, wheels, IR sensors, bar and servo.

Frame: x forward, y left, z up; origin on the ground under the wheel axle.
"""

from __future__ import annotations

import numpy as np

BODY_RADIUS = 0.064
"""Body cylinder radius (m)."""
BODY_HEIGHT = 0.062
"""Body cylinder height (m)."""
BODY_MASS = 0.69
"""Body mass (kg)."""
WHEEL_RADIUS = 0.0212
"""Wheel radius (m)."""
WHEEL_TRACK = 0.09156
"""Distance between the wheel centres (m)."""
MAX_WHEEL_SPEED = 19.1
"""Wheel speed limit (rad/s); commands are clamped to +/- this."""

BAR_LENGTH = 0.11
"""Distance from the robot centre to the bar magnet at the servo, forward (m).

Long enough that a piece of any heading under the magnet clears the body:
0.064 + 0.05 / sqrt(2) = 0.0994 < 0.11.
"""
SERVO_MAX_SPEED = 3.0
"""Servo angular speed limit (rad/s): a pi turn takes about 1.05 s (33 steps)."""

IR_HEIGHT = 0.027
"""Height of the IR sensors above the ground (m)."""
IR_RANGE = 0.4455
"""Length of an IR ray (m): the last entry of the response table."""

IR_POSES = np.array(
    [
        [-0.04038, +0.04956, np.deg2rad(+129.2)],
        [+0.01481, +0.06296, np.deg2rad(+76.7)],
        [+0.04885, +0.04538, np.deg2rad(+42.8)],
        [+0.06560, +0.01552, np.deg2rad(+13.3)],
        [+0.06560, -0.01552, np.deg2rad(-13.4)],
        [+0.04885, -0.04538, np.deg2rad(-42.9)],
        [+0.01481, -0.06296, np.deg2rad(-76.8)],
        [-0.04038, -0.04956, np.deg2rad(-140.8)],
        [-0.05502, 0.00000, np.deg2rad(180.0)],
    ]
)
"""IR sensor poses ds0..ds8 in the robot frame: x (m), y (m), ray heading (rad)."""

IR_TABLE = np.array(
    [
        [0.0000, 3983, 0.0015],
        [0.0045, 3967, 0.0010],
        [0.0090, 3947, 0.0024],
        [0.0135, 3561, 0.0955],
        [0.0180, 2645, 0.1913],
        [0.0225, 1945, 0.2228],
        [0.0270, 1426, 0.2336],
        [0.0315, 1093, 0.2315],
        [0.0360, 841, 0.2403],
        [0.0405, 653, 0.2669],
        [0.0495, 420, 0.2315],
        [0.0585, 284, 0.2059],
        [0.0675, 193, 0.1462],
        [0.0765, 138, 0.1477],
        [0.0855, 101, 0.1195],
        [0.0945, 78, 0.1478],
        [0.1035, 60, 0.2162],
        [0.1530, 23, 0.5235],
        [0.2520, 11, 0.8371],
        [0.3510, 10, 0.9243],
        [0.4455, 7, 1.0],
    ]
)
"""IR response: distance (m), raw value, noise standard deviation as a fraction of the value."""


try:  # np.interp's own C function: the same values, without its Python-level checks
    from numpy._core.multiarray import interp as _interp
except ImportError:  # NumPy < 2
    _interp = np.interp

_IR_DISTANCE = np.ascontiguousarray(IR_TABLE[:, 0])
_IR_VALUE = np.ascontiguousarray(IR_TABLE[:, 1])
"""The table's columns, contiguous once (``np.interp`` copies a strided column each call)."""


def ir_raw(distance: np.ndarray) -> np.ndarray:
    """Raw IR values for distances, linear between table rows, 7 beyond 0.4455 m.

    Args:
        distance: distances in metres (``inf`` for no obstacle), any shape.

    Returns:
        Raw values, same shape, float.
    """
    d = np.minimum(np.asarray(distance, dtype=float), 1e3)
    return _interp(d, _IR_DISTANCE, _IR_VALUE)


def ir_noise_fraction(distance: np.ndarray) -> np.ndarray:
    """Noise standard deviation, as a fraction of the value, for distances (interpolated)."""
    d = np.minimum(np.asarray(distance, dtype=float), 1e3)
    return np.interp(d, IR_TABLE[:, 0], IR_TABLE[:, 2])


def wheel_twist(left: np.ndarray, right: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Differential-drive kinematics.

    Args:
        left: left wheel speeds (rad/s).
        right: right wheel speeds (rad/s).

    Returns:
        ``(v, omega)``: forward speed v = r (w_l + w_r) / 2 (m/s) and turn rate
        omega = r (w_r - w_l) / L (rad/s, counter-clockwise positive).
    """
    v = WHEEL_RADIUS * (left + right) / 2.0
    omega = WHEEL_RADIUS * (right - left) / WHEEL_TRACK
    return v, omega
