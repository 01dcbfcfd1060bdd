"""Bad input and physical guards: errors that name the problem, the body and the step."""

import math

import numpy as np
import pybullet as p
import pytest

from physics import HexArena, PhysicsConfigError, PhysicsError, World
from physics.stepping import RESYNC_STEPS


def test_unknown_piece_type():
    with World() as world, pytest.raises(PhysicsConfigError, match="unknown piece type '9'"):
        world.add_piece("9", 0.0, 0.0, 0.0)
    with World() as world, pytest.raises(PhysicsConfigError, match="unknown piece type '5'"):
        world.place_random(1, ["1", "5"])


@pytest.mark.parametrize("radius", [0.0, -1.0, math.nan, "big"])
def test_non_positive_arena_size(radius):
    with pytest.raises(PhysicsConfigError, match="circumradius"):
        HexArena(radius)


def test_too_many_bodies_for_the_arena():
    with World(HexArena(0.5), rng=np.random.default_rng(0)) as world:
        with pytest.raises(PhysicsConfigError, match=r"cannot place robot \d+ .* 50 tries"):
            world.place_random(60, [], max_tries=50)


def test_other_bad_input():
    with pytest.raises(PhysicsConfigError, match="physics_substeps"):
        World(physics_substeps=0)
    with World() as world:
        world.add_robot(0.0, 0.0, 0.0)
        world.add_piece("1", 0.3, 0.0, 0.0)
        with pytest.raises(PhysicsConfigError, match="shape"):
            world.set_wheel_speeds(np.zeros(2), np.zeros(2))
        with pytest.raises(PhysicsConfigError, match="no side magnet 'W'"):
            world.set_outward_face(0, "W")
        with pytest.raises(PhysicsConfigError, match="robot index"):
            world.set_bar_magnet(3, True)
        with pytest.raises(PhysicsConfigError, match="does not fit inside the arena"):
            world.add_robot(5.0, 0.0, 0.0)
        with pytest.raises(PhysicsConfigError, match="finite"):
            world.add_robot(math.nan, 0.0, 0.0)


def test_for_population_scales_with_bodies():
    small = HexArena.for_population(4, 5)
    big = HexArena.for_population(400, 500)
    assert small.circumradius == pytest.approx(HexArena().circumradius)
    assert big.area / small.area == pytest.approx(100.0)
    with World(big, rng=np.random.default_rng(1)) as world:
        robots, pieces = world.place_random(400, ["1", "2", "2", "3", "4"] * 100)
        assert len(robots) == 400 and len(pieces) == 500


def _step_until_error(world):
    for _ in range(RESYNC_STEPS + 1):
        world.step()


def test_nan_pose_names_body_and_step():
    with World() as world:
        world.add_robot(0.0, 0.0, 0.0)
        world.add_robot(0.3, 0.0, 0.0)
        world.step()
        p.resetBasePositionAndOrientation(
            world.robot_body_ids[1], [math.nan, 0, 0.031], [0, 0, 0, 1],
            physicsClientId=world.client_id,
        )  # fmt: skip
        with pytest.raises(PhysicsError, match=r"step \d+: robot 1 has a non-finite pose"):
            _step_until_error(world)


def test_body_outside_arena_names_body_and_step():
    with World() as world:
        world.add_piece("3", 0.0, 0.0, 0.0)
        world.step()
        p.resetBasePositionAndOrientation(
            world.piece_body_ids[0], [3.0, 0, 0.0075], [0, 0, 0, 1],
            physicsClientId=world.client_id,
        )  # fmt: skip
        with pytest.raises(PhysicsError, match=r"step \d+: piece 0 at \(3.000, 0.000\) is outside"):
            world.resync()
