"""Equation (1) with the Webots Khepera III weights (docs/domain_notes.md section 2)."""

from __future__ import annotations

import numpy as np
import pytest

from abm.controllers.braitenberg import (
    BRAITENBERG_RANGE,
    MAX_WHEEL_SPEED,
    SPEED_UNIT,
    WEIGHTS,
    braitenberg_speeds,
    braitenberg_wheels,
)


def reference(ir):
    """Webots braitenberg.c, written out as loops."""
    speed = [0.0, 0.0]
    for i in range(2):
        for j in range(9):
            speed[i] += SPEED_UNIT * WEIGHTS[j][i] * (1.0 - ir[j] / BRAITENBERG_RANGE)
        speed[i] = max(-MAX_WHEEL_SPEED, min(MAX_WHEEL_SPEED, speed[i]))
    return speed


def test_constants_are_domain_values():
    assert BRAITENBERG_RANGE == 2000 and SPEED_UNIT == 0.00053429 and MAX_WHEEL_SPEED == 19.1
    assert WEIGHTS.shape == (9, 2)
    assert tuple(WEIGHTS[3]) == (-70000, 70000) and tuple(WEIGHTS[4]) == (70000, -60000)


def test_nothing_in_sight_drives_straight_at_about_10_7():
    left, right = braitenberg_wheels(np.full(9, 7.0))
    assert left == pytest.approx(right)
    assert left == pytest.approx(20000 * SPEED_UNIT * (1 - 7 / 2000))
    assert 10.6 < left < 10.7


def test_obstacle_front_left_turns_right():
    ir = np.full(9, 7.0)
    ir[2] = 3000.0  # ds2, front left
    left, right = braitenberg_wheels(ir)
    assert left > right


def test_obstacle_front_right_turns_left():
    ir = np.full(9, 7.0)
    ir[5] = 3000.0
    left, right = braitenberg_wheels(ir)
    assert right > left


def test_speeds_are_clamped():
    ir = np.full(9, 7.0)
    ir[4] = 3983.0
    ir[5] = 3983.0
    ir[6] = 3983.0
    out = braitenberg_speeds(ir)
    assert np.all(np.abs(out) <= MAX_WHEEL_SPEED)
    assert np.any(np.abs(out) == MAX_WHEEL_SPEED)


def test_vectorised_matches_per_robot_and_the_reference_loop():
    rng = np.random.default_rng(0)
    ir = rng.uniform(7.0, 3983.0, size=(50, 9))
    out = braitenberg_speeds(ir)
    assert out.shape == (50, 2)
    for k in range(50):
        assert out[k] == pytest.approx(reference(ir[k]))
        assert braitenberg_wheels(ir[k]) == pytest.approx(tuple(out[k]))
