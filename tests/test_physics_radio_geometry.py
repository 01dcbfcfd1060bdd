"""Emitter directions in the report's frame: x right, y up, z behind."""

import math

import numpy as np
import pytest

from physics import HexArena, World
from physics.radio_geometry import distances, report_directions, turn_angle


@pytest.mark.parametrize("heading", [0.0, 0.7, -2.5])
def test_robot_reads_ahead_left_behind_right(heading):
    with World(HexArena(1.5)) as world:
        world.add_robot(0.1, -0.2, heading)
        fwd = np.array([math.cos(heading), math.sin(heading)])
        left = np.array([-fwd[1], fwd[0]])
        base = np.array([0.1, -0.2])
        pts = base + 0.3 * np.stack([fwd, left, -fwd, -left])
        d = world.robot_direction_to(0, pts)
        assert np.allclose(d, [[0, 0, -1], [-1, 0, 0], [0, 0, 1], [1, 0, 0]], atol=1e-12)
        assert np.allclose(np.linalg.norm(d, axis=1), 1.0)


def test_piece_frame_follows_its_outward_face():
    with World(HexArena(1.5)) as world:
        world.add_piece("1", 0.0, 0.0, 0.0)  # face E points along +x
        d = world.piece_direction_to(0, np.array([[0.2, 0.0], [-0.2, 0.0], [0.0, 0.2]]))
        assert np.allclose(d, [[0, 0, -1], [0, 0, 1], [-1, 0, 0]], atol=1e-12)
        world.add_piece("2", 0.5, 0.0, 0.0)  # default outward face A points along -x
        d = world.piece_direction_to(1, np.array([[0.7, 0.0]]))
        assert np.allclose(d, [[0, 0, 1]], atol=1e-12)
        world.set_outward_face(1, "E")
        assert np.allclose(world.piece_direction_to(1, np.array([[0.7, 0.0]])), [[0, 0, -1]])


def test_turn_angle_brings_the_outward_face_forward():
    # a robot at the origin facing +x holds a type-1 piece whose E face points left (+y)
    with World(HexArena(1.5)) as world:
        world.add_robot(0.0, 0.0, 0.0)
        tip = world.bar_tips()[0]
        world.add_piece("1", float(tip[0]), float(tip[1]), math.pi / 2)
        d = world.piece_direction_to(0, world.robot_poses()[:, :2])
        assert turn_angle(d)[0] == pytest.approx(-math.pi / 2)


def test_vectorised_helpers_broadcast():
    d = report_directions(np.zeros((3, 2)), np.zeros(3), np.array([[1, 0], [0, 2], [0, 0]]))
    assert np.allclose(d, [[0, 0, -1], [-1, 0, 0], [0, 0, 0]])
    assert distances(np.zeros(2), np.array([[3.0, 4.0]])).tolist() == [5.0]
