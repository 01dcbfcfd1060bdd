"""Whole-world behaviour: determinism, placement, contacts, pictures."""

import numpy as np
import pytest

from physics import HexArena, PhysicsConfigError, World
from physics.bench import braitenberg
from physics.render import render_scene


def _run(seed, steps=1000):
    with World(HexArena(0.9), rng=np.random.default_rng(seed), ir_noise=True) as world:
        world.place_random(4, ["1", "2", "2", "3", "4"], np.random.default_rng(seed))
        for r in range(4):
            world.set_bar_magnet(r, True)
        events = []
        for k in range(steps):
            world.set_wheel_speeds(*braitenberg(world.read_ir()))
            if k == 300:
                world.set_servo_target(0, 1.0)
            ev = world.step()
            events += ev.locks + ev.unlocks
        return world.robot_poses(), world.piece_poses(), events


def test_same_commands_give_identical_poses_after_1000_steps():
    a_r, a_p, a_ev = _run(7)
    b_r, b_p, b_ev = _run(7)
    assert np.array_equal(a_r, b_r) and np.array_equal(a_p, b_p) and a_ev == b_ev
    c_r, _, _ = _run(8, steps=50)
    assert not np.array_equal(a_r, c_r)


def test_place_random_is_reproducible_and_non_overlapping():
    def placed(seed):
        with World(rng=np.random.default_rng(seed)) as world:
            world.place_random(4, ["1", "2", "2", "3", "4"], np.random.default_rng(seed))
            return world.robot_poses(), world.piece_poses()

    (r1, p1), (r2, p2) = placed(3), placed(3)
    assert np.array_equal(r1, r2) and np.array_equal(p1, p2)
    xy = np.vstack([r1[:, :2], p1[:, :2]])
    gap = np.linalg.norm(xy[:, None] - xy[None], axis=-1) + np.eye(len(xy))
    assert gap.min() > 2 * 0.0354


def test_contacts_and_render():
    with World(HexArena(0.9)) as world:
        world.add_robot(0.0, 0.0, 0.0)
        world.add_robot(0.129, 0.0, np.pi)
        world.add_piece("1", 0.0, 0.3, 0.0)
        world.set_wheel_speeds(np.full(2, 5.0), np.full(2, 5.0))
        world.step()
        assert ("robot", 0, "robot", 1) in world.contacts()
        img = render_scene(world.scene())
        assert img.shape == (600, 600, 3) and img.dtype == np.uint8
        assert len(world.groups()) == 1


def test_one_robots_bar_tip_is_its_row_of_all_tips():
    with World(HexArena(1.2), rng=np.random.default_rng(0)) as world:
        for i, h in enumerate(np.linspace(-3.1, 3.1, 7)):
            world.add_robot(-0.6 + 0.2 * i, 0.1 * (i % 3), float(h))
        tips = world.bar_tips()
        for r in range(world.n_robots):
            assert np.array_equal(world.bar_tips(r), tips[r : r + 1])
        with pytest.raises(PhysicsConfigError, match="robot index"):
            world.bar_tips(-1)


def test_robot_and_piece_indices_are_checked():
    """Plain and NumPy integers in range are accepted (as ``int``); anything else is refused."""
    with World(HexArena(0.9), rng=np.random.default_rng(0)) as world:
        world.add_robot(0.0, 0.0, 0.0)
        world.add_piece("1", 0.3, 0.0, 0.0)
        for good in (0, np.int64(0), np.int32(0), False):
            assert world._robot(good) == 0 and type(world._robot(good)) is int
            assert world._piece(good) == 0 and type(world._piece(good)) is int
        for bad in (1, -1, 0.0, "0", None, np.float64(0.0)):
            with pytest.raises(PhysicsConfigError, match=r"robot index must be in 0\.\.0, got"):
                world._robot(bad)
            with pytest.raises(PhysicsConfigError, match=r"piece index must be in 0\.\.0, got"):
                world._piece(bad)
        assert world.side_locked(np.int64(0)) is False


def test_wheel_speeds_are_clipped_as_numpy_clips_and_must_be_finite():
    from physics.robot import MAX_WHEEL_SPEED

    rng = np.random.default_rng(2)
    with World(HexArena(1.2), rng=np.random.default_rng(0)) as world:
        for i in range(8):
            world.add_robot(-0.6 + 0.15 * i, 0.0, 0.0)
        m = MAX_WHEEL_SPEED
        edge = [m, -m, np.nextafter(m, 0), np.nextafter(m, 50)]
        special = np.array([*edge, 0.0, -0.0, 1e300, -1e300])
        for left in (special, rng.normal(0, 30, 8), rng.uniform(-m, m, 8)):
            right = left[::-1] * 1.5
            world.set_wheel_speeds(left, right)
            assert world._left.tobytes() == np.clip(left, -m, m).tobytes()  # signed zeros too
            assert world._right.tobytes() == np.clip(right, -m, m).tobytes()
        before = world._left.copy()
        for bad in (np.inf, -np.inf, np.nan):
            with pytest.raises(PhysicsConfigError, match="wheel speeds must be finite"):
                world.set_wheel_speeds(np.r_[np.zeros(7), bad], np.zeros(8))
            with pytest.raises(PhysicsConfigError, match="wheel speeds must be finite"):
                world.set_wheel_speeds(np.zeros(8), np.r_[bad, np.zeros(7)])
        assert world._left.tobytes() == before.tobytes()  # a refused command changes nothing
