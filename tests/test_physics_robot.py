"""Wheel kinematics, the kinematic drive and the servo of the Khepera III model."""

import math

import numpy as np
import pytest

from physics import CONTROL_STEP, HexArena, World
from physics.robot import MAX_WHEEL_SPEED, SERVO_MAX_SPEED, WHEEL_RADIUS, WHEEL_TRACK


@pytest.mark.parametrize(
    ("left", "right"), [(10.0, 10.0), (5.0, 12.0), (-8.0, 8.0), (19.1, 15.0), (-6.0, -3.0)]
)
def test_wheel_speeds_give_differential_drive_twist(left, right):
    with World(HexArena(2.0)) as world:
        world.add_robot(0.0, 0.0, 0.4)
        world.set_wheel_speeds(np.array([left]), np.array([right]))
        steps = 40
        prev = world.robot_poses()[0]
        dist, turn = 0.0, 0.0
        for _ in range(steps):
            world.step()
            pose = world.robot_poses()[0]
            dist += math.copysign(math.dist(pose[:2], prev[:2]), left + right)
            turn += (pose[2] - prev[2] + math.pi) % (2 * math.pi) - math.pi
            prev = pose
        v_expected = WHEEL_RADIUS * (left + right) / 2
        w_expected = WHEEL_RADIUS * (right - left) / WHEEL_TRACK
        t = steps * CONTROL_STEP
        assert dist / t == pytest.approx(v_expected, rel=0.05, abs=1e-9)
        assert turn / t == pytest.approx(w_expected, rel=0.05, abs=1e-9)


def test_wheel_speeds_are_clamped():
    with World(HexArena(2.0)) as world:
        world.add_robot(0.0, 0.0, 0.0)
        world.set_wheel_speeds(np.array([50.0]), np.array([50.0]))
        world.step()
        v = world.robot_velocities()[0]
        assert math.hypot(v[0], v[1]) == pytest.approx(WHEEL_RADIUS * MAX_WHEEL_SPEED, rel=1e-6)


def test_cached_poses_equal_bullet_state():
    with World(rng=np.random.default_rng(3)) as world:
        world.place_random(6, ["1", "2", "3"])
        world.set_wheel_speeds(np.linspace(3, 15, 6), np.linspace(15, 3, 6))
        for _ in range(150):
            world.step()
        cached = world.robot_poses()
        world.resync()
        fresh = world.robot_poses()
        diff = cached - fresh
        diff[:, 2] = (diff[:, 2] + np.pi) % (2 * np.pi) - np.pi
        assert np.abs(diff).max() < 1e-9


def test_servo_turns_at_bounded_speed():
    with World() as world:
        world.add_robot(0.0, 0.0, 0.0)
        world.set_servo_target(0, 2.0)
        for _ in range(5):
            world.step()
        assert world.servo_angle(0) == pytest.approx(5 * SERVO_MAX_SPEED * CONTROL_STEP)
        for _ in range(30):
            world.step()
        assert world.servo_angle(0) == pytest.approx(2.0)
