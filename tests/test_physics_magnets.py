"""Bar, top and side magnets as Webots connectors: lock, snap, move as one, unlock."""

import math

import numpy as np
import pytest

from physics import ConnectorRule, HexArena, World
from physics.robot import BAR_LENGTH


def _drive_at_piece(world, robot=0, speed=5.0, steps=60):
    """Drive robot 0 forward until its bar tip passes 5 mm beyond piece 0; return lock events."""
    world.set_bar_magnet(robot, True)
    world.set_wheel_speeds(np.array([speed]), np.array([speed]))
    locks = []
    for _ in range(steps):
        locks += world.step().locks
        if locks or world.bar_tips()[robot, 0] > world.piece_poses()[0, 0] + 0.005:
            break
    return locks


def test_bar_locks_when_aligned_and_snaps_piece_under_the_magnet():
    with World(HexArena(1.0)) as world:
        world.add_robot(-0.3, 0.0, 0.0)
        world.add_piece("1", 0.0, 0.0, 0.4)
        assert _drive_at_piece(world) == [("bar", 0, 0)]
        assert world.bar_magnet_locked(0) and world.bar_piece(0) == 0
        assert world.top_locked(0) and world.carrier(0) == 0
        assert np.allclose(world.piece_poses()[0, :2], world.bar_tips()[0], atol=1e-9)


def test_bar_does_not_lock_3cm_off():
    with World(HexArena(1.0)) as world:
        world.add_robot(-0.3, 0.0, 0.0)
        world.add_piece("1", 0.0, 0.03, 0.0)
        assert _drive_at_piece(world) == []
        assert not world.bar_magnet_locked(0)


def test_bar_does_not_lock_when_heading_is_0_3_rad_off():
    with World(HexArena(1.0)) as world:
        world.add_robot(-0.25, 0.0, 0.3)
        world.add_piece("1", 0.0, 0.0, 0.0)
        assert _drive_at_piece(world) == []
        assert not world.bar_magnet_locked(0)


def _carry(world, robot, piece):
    """Put piece under robot's bar tip and lock it."""
    world.set_bar_magnet(robot, True)
    events = world.step()
    assert ("bar", robot, piece) in events.locks
    world.set_wheel_speeds(np.zeros(world.n_robots), np.zeros(world.n_robots))


def _pair(world, gap=0.1, yaw_a=0.0, yaw_b=math.pi):
    """Robot 0 carrying piece 0 (type 1, E forward) facing robot 1 carrying piece 1 (type 2).

    Piece 1's face A points at piece 0 when yaw_b = pi... (A is its -x face).
    """
    half = gap / 2 + 0.025
    world.add_robot(-half - BAR_LENGTH, 0.0, 0.0)
    world.add_robot(half + BAR_LENGTH, 0.0, math.pi)
    world.add_piece("1", -half, 0.0, yaw_a)
    world.add_piece("2", half, 0.0, yaw_b + math.pi)
    _carry(world, 0, 0)
    _carry(world, 1, 1)
    world.set_outward_face(0, "E")
    world.set_outward_face(1, "W")


def test_side_magnets_lock_head_on_then_move_as_one_and_unlock_frees_both():
    with World(HexArena(1.2)) as world:
        _pair(world)
        world.set_wheel_speeds(np.array([4.0, 4.0]), np.array([4.0, 4.0]))
        events = []
        for _ in range(60):
            events += world.step().locks
            if events:
                break
        assert events == [("side", 0, 1)]
        assert world.side_locked(0) and world.side_locked(1)
        assert world.groups()[0] == frozenset({0, 1})
        assert world.side_links(0) == {"E": (1, "W")}
        pp = world.piece_poses()
        assert math.dist(pp[0, :2], pp[1, :2]) == pytest.approx(0.05, abs=1e-9)  # snapped
        world.set_bar_magnet(1, False)  # robot 1 detaches, robot 0 carries the product
        world.set_bar_magnet(1, False)  # safe twice
        world.set_wheel_speeds(np.array([-5.0, 0.0]), np.array([5.0, 0.0]))  # spin robot 0
        unlocks = []
        for _ in range(40):
            unlocks += world.step().unlocks
        assert unlocks == [("bar", 1, 1)]
        pp = world.piece_poses()
        assert math.dist(pp[0, :2], pp[1, :2]) == pytest.approx(0.05, abs=2e-3)
        dyaw = (pp[1, 2] - pp[0, 2]) % (2 * math.pi)
        assert min(dyaw, 2 * math.pi - dyaw) < 0.03
        assert world.robot_poses()[0, 2] != pytest.approx(0.0, abs=0.5)  # it did turn
        world.unlock_side(0)
        world.unlock_side(0)  # safe twice
        assert world.step().unlocks == [("side", 0, 1)]
        assert not world.side_locked(0) and not world.side_locked(1)
        assert world.groups() == [frozenset({0}), frozenset({1})]
        before = world.piece_poses()[1].copy()
        world.set_wheel_speeds(np.array([-5.0, 0.0]), np.array([-5.0, 0.0]))  # robot 0 backs off
        for _ in range(20):
            world.step()
        pp = world.piece_poses()
        assert np.allclose(pp[1], before, atol=1e-6)  # the released piece stays
        assert math.dist(pp[0, :2], world.bar_tips()[0]) < 2e-3  # piece 0 still carried


def test_side_magnets_need_opposed_axes_within_0_2_rad_and_compatibility():
    for yaw, expect in ((0.1, True), (0.3, False)):
        with World(HexArena(1.2)) as world:
            _pair(world, gap=0.01, yaw_b=math.pi + yaw)
            assert bool(world.step().locks) is expect

    class Never(ConnectorRule):
        def compatible(self, piece_a, face_a, piece_b, face_b):
            return False

    with World(HexArena(1.2), connector_rule=Never()) as world:
        _pair(world, gap=0.01)
        assert world.step().locks == []


def test_unarmed_faces_do_not_lock():
    with World(HexArena(1.2)) as world:
        _pair(world, gap=0.01)
        world.set_outward_face(1, None)
        assert world.step().locks == []


def test_servo_turns_carried_piece_to_commanded_angle():
    with World(HexArena(1.0)) as world:
        world.add_robot(0.0, 0.0, 0.5)
        tip = world.bar_tips()[0]
        world.add_piece("3", float(tip[0]), float(tip[1]), 0.2)
        _carry(world, 0, 0)
        start = world.piece_poses()[0, 2] - world.robot_poses()[0, 2]
        world.set_servo_target(0, 1.2)
        for _ in range(40):
            world.step()
        rel = world.piece_poses()[0, 2] - world.robot_poses()[0, 2] - start
        assert abs((rel - 1.2 + math.pi) % (2 * math.pi) - math.pi) < 0.03
        assert math.dist(world.piece_poses()[0, :2], world.bar_tips()[0]) < 1e-3


def test_carried_group_does_not_collide_with_its_carrier():
    with World(HexArena(1.0)) as world:
        world.add_robot(0.0, 0.0, 0.0)
        world.add_piece("4", BAR_LENGTH, 0.0, 0.0)
        _carry(world, 0, 0)
        r, q = world.robot_body_ids[0], world.piece_body_ids[0]
        assert world.bonds.collision_disabled(r, q)
        world.set_servo_target(0, math.pi)
        for _ in range(40):
            world.step()
        world.set_bar_magnet(0, False)
        world.set_wheel_speeds(np.array([-8.0]), np.array([-8.0]))
        for _ in range(40):
            world.step()
        assert not world.bonds.collision_disabled(r, q)  # re-enabled once clear


def test_released_pair_locks_again_only_after_leaving_position():
    with World(HexArena(1.2)) as world:
        _pair(world, gap=0.01)
        assert world.step().locks == [("side", 0, 1)]
        world.unlock_side(1)
        for _ in range(5):
            assert world.step().locks == []  # still in position, but just released
        world.set_wheel_speeds(np.array([0.0, -5.0]), np.array([0.0, -5.0]))
        for _ in range(10):
            world.step()  # robot 1 backs off
        world.set_wheel_speeds(np.array([0.0, 5.0]), np.array([0.0, 5.0]))
        locks = []
        for _ in range(30):
            locks += world.step().locks
        assert locks == [("side", 0, 1)]


def _rotated(cs, sn, v):
    """Local vectors ``v`` (K, 2) turned by each magnet's piece yaw: the reference rotation."""
    return np.stack([cs * v[:, 0] - sn * v[:, 1], sn * v[:, 0] + cs * v[:, 1]], axis=1)


def _grid_matches_tree(c, cs, sn, lpos, lax, axis_tolerance):
    """Assert the grid search gives the k-d tree's pairs, and their distances bit for bit."""
    from physics._kernels import side_pairs_within
    from physics.magnets import side_candidates, side_candidates_grid

    wpos = c + _rotated(cs, sn, lpos)
    ref = side_candidates(wpos, _rotated(cs, sn, lax), 0.02, axis_tolerance)
    assert side_candidates_grid(c, cs, sn, lpos, lax, 0.02, axis_tolerance) == ref
    i, j, d = side_pairs_within(c, cs, sn, lpos, lax, 0.02, float(np.cos(axis_tolerance)))
    assert d.tobytes() == np.linalg.norm(wpos[i] - wpos[j], axis=1).tobytes()
    return len(ref)


def test_side_candidates_small_equals_kdtree_search():
    """The plain-Python search returns the k-d tree search's pairs, in its order."""
    from physics.magnets import side_candidates, side_candidates_small
    from physics.stepping import _FACE_AXIS, _FACE_AXIS_T, _FACE_POS, _FACE_POS_T

    rng = np.random.default_rng(1)
    faces = list(_FACE_POS)
    hits = 0
    for _ in range(2000):
        k = int(rng.integers(2, 12))
        c = rng.uniform(-0.08, 0.08, (k, 2))
        yaw = rng.choice([0.0, np.pi, np.pi / 2], k) + rng.normal(0.0, 0.15, k)
        fs = rng.choice(faces, k)
        cs, sn = np.cos(yaw), np.sin(yaw)
        lpos = np.array([_FACE_POS[f] for f in fs])
        lax = np.array([_FACE_AXIS[f] for f in fs])
        ref = side_candidates(c + _rotated(cs, sn, lpos), _rotated(cs, sn, lax), 0.02, 0.2)
        got = side_candidates_small(
            c.tolist(), cs.tolist(), sn.tolist(), [_FACE_POS_T[f] for f in fs],
            [_FACE_AXIS_T[f] for f in fs], 0.02, 0.2,
        )  # fmt: skip
        assert got == ref
        hits += len(ref)
    assert hits > 100


def test_bar_candidates_small_equals_kdtree_search():
    """The plain-Python bar search returns the k-d tree query's pairs."""
    from scipy.spatial import cKDTree

    from physics.magnets import bar_candidates, bar_candidates_small

    rng = np.random.default_rng(2)
    hits = 0
    for _ in range(2000):
        tips = rng.uniform(-0.1, 0.1, (int(rng.integers(1, 5)), 2))
        tops = rng.uniform(-0.1, 0.1, (int(rng.integers(1, 8)), 2))
        ref = bar_candidates(tips, cKDTree(tops), 0.02)
        got = bar_candidates_small([tuple(t) for t in tips.tolist()], tops.tolist(), 0.02)
        assert got == ref
        hits += len(ref)
    assert hits > 100


def _bullet_xy(world, q):
    import pybullet as pb

    pos, _ = pb.getBasePositionAndOrientation(world.piece_body_ids[q],
                                              physicsClientId=world.client_id)
    return np.array(pos[:2])


def test_a_piece_put_down_while_driving_stays_where_it_was_put_down():
    with World(HexArena(1.0)) as world:
        world.add_robot(-0.3, 0.0, 0.0)
        world.add_piece("1", 0.0, 0.0, 0.0)
        assert _drive_at_piece(world) == [("bar", 0, 0)]
        for _ in range(10):  # carry it along at speed
            world.step()
        world.set_bar_magnet(0, False)  # release while still driving
        world.set_wheel_speeds(np.array([-2.0]), np.array([-2.0]))  # and back away
        world.step()
        put_down = world.piece_poses()[0, :2].copy()
        for _ in range(100):
            world.step()
        assert np.allclose(_bullet_xy(world, 0), put_down, atol=1e-6)
        assert np.allclose(world.piece_poses()[0, :2], put_down, atol=1e-6)


def test_a_pushed_assembly_moves_as_one_in_the_pose_cache():
    with World(HexArena(1.0)) as world:
        world.add_robot(-0.4, 0.0, 0.0)
        world.add_piece("3", 0.0, 0.0, 0.0)
        world.add_piece("4", 0.05, 0.0, 0.0)
        world.snap_side(0, "E", 1, "W")
        world.step()
        world.set_wheel_speeds(np.array([10.0]), np.array([10.0]))  # push piece 0 from the west
        for _ in range(120):
            world.step()
        world.set_wheel_speeds(np.zeros(1), np.zeros(1))
        for _ in range(50):
            world.step()
        moved = world.piece_poses()[:, 0]
        assert moved.min() > 0.0  # the assembly was pushed east
        for q in range(2):  # the cache is Bullet's state, for the piece never touched too
            assert np.allclose(world.piece_poses()[q, :2], _bullet_xy(world, q), atol=1e-6)


def test_bar_candidates_grid_equals_kdtree_search():
    """The grid bar search returns the k-d tree query's pairs (crowds, tips outside
    the tops' extent, hits at the tolerance); on an exact tie, co-located tops that
    solid pieces never are, it takes the lowest index, as the plain-Python search
    does (the tree's pick there is its own)."""
    from scipy.spatial import cKDTree

    from physics.magnets import bar_candidates, bar_candidates_grid, bar_candidates_small

    rng = np.random.default_rng(3)
    hits = 0
    for trial in range(600):
        n_tops = int(rng.integers(1, 400))
        span = float(rng.choice([0.05, 0.3, 2.0]))
        tops = rng.uniform(-span, span, (n_tops, 2))
        tips = np.vstack([
            tops[rng.integers(len(tops), size=20)] + rng.normal(0.0, 0.015, (20, 2)),
            rng.uniform(-span - 0.1, span + 0.1, (10, 2)),
        ])  # fmt: skip
        ref = bar_candidates(tips, cKDTree(tops), 0.02)
        assert bar_candidates_grid(tips, tops, 0.02) == ref
        if trial % 50 == 0:
            small = bar_candidates_small([tuple(t) for t in tips.tolist()], tops.tolist(), 0.02)
            assert small == ref
        hits += len(ref)
    assert hits > 5000
    tops = rng.uniform(-0.05, 0.05, (40, 2))
    tops = np.vstack([tops, tops])  # every top twice
    tips = tops[:40] + rng.normal(0.0, 0.005, (40, 2))
    got = bar_candidates_grid(tips, tops, 0.02)
    assert got == bar_candidates_small([tuple(t) for t in tips.tolist()], tops.tolist(), 0.02)
    assert len(got) > 30 and all(j < 40 for _, j in got)
    # a top exactly at the tolerance is no hit, just inside it is
    tops = np.array([[0.0, 0.0], [1.0, 0.0]])
    assert bar_candidates_grid(np.array([[0.02, 0.0]]), tops, 0.02) == []
    assert bar_candidates_grid(np.array([[0.0199, 0.0]]), tops, 0.02) == [(0, 0)]
    assert bar_candidates_grid(np.zeros((0, 2)), tops, 0.02) == []
    assert bar_candidates_grid(np.zeros((1, 2)), np.zeros((0, 2)), 0.02) == []


def test_side_candidates_grid_equals_kdtree_search():
    """The numba grid search returns the k-d tree search's pairs, in its order.

    Crowds of magnets, near ties at the tolerance and repeated origins included;
    the axes are mostly opposed, so many pairs qualify on both tests.
    """
    from physics.magnets import side_candidates, side_candidates_grid
    from physics.stepping import _FACE_AXIS, _FACE_POS

    rng = np.random.default_rng(7)
    faces = list(_FACE_POS)
    hits = 0
    for trial in range(600):
        k = int(rng.integers(2, 400))
        half = float(rng.choice([0.05, 0.3, 2.0]))
        c = rng.uniform(-half, half, (k, 2))
        if trial % 5 == 0:  # pieces side by side on a lattice: exact ties in distance
            c = np.round(c / 0.04) * 0.04
        yaw = rng.choice([0.0, np.pi, np.pi / 2, -np.pi / 2], k) + rng.normal(0.0, 0.1, k)
        fs = rng.choice(faces, k)
        cs, sn = np.cos(yaw), np.sin(yaw)
        lpos = np.array([_FACE_POS[f] for f in fs])
        lax = np.array([_FACE_AXIS[f] for f in fs])
        hits += _grid_matches_tree(c, cs, sn, lpos, lax, 0.2)
    assert hits > 1000
    # local frames off the piece's axes: the rotation's rounding shows in every distance
    off_axis = 0
    for _ in range(100):
        k = int(rng.integers(2, 300))
        c = rng.uniform(-0.3, 0.3, (k, 2))
        cs, sn = np.cos(yaw := rng.uniform(-np.pi, np.pi, k)), np.sin(yaw)
        lpos = rng.uniform(-0.03, 0.03, (k, 2))
        ang = rng.uniform(-np.pi, np.pi, k)
        lax = np.column_stack([np.cos(ang), np.sin(ang)])
        off_axis += _grid_matches_tree(c, cs, sn, lpos, lax, 3.0)
    assert off_axis > 1000
    # origins on a 1 cm lattice: many pairs at exactly (or a rounding from) the tolerance
    boundary = 0
    for _ in range(200):
        k = int(rng.integers(2, 60))
        c = rng.integers(-6, 6, (k, 2)) * 0.01
        ax = np.zeros((k, 2))
        ax[:, 0] = rng.choice([-1.0, 1.0], k)
        zero = np.zeros((k, 2))
        ref = side_candidates(c, ax, 0.02, 0.2)
        assert side_candidates_grid(c, np.ones(k), np.zeros(k), zero, ax, 0.02, 0.2) == ref
        d = np.hypot(*(c[:, None, :] - c[None, :, :]).transpose(2, 0, 1))
        boundary += int((d == 0.02).sum())
    assert boundary > 100
    assert side_candidates_grid(np.zeros((1, 2)), [1.0], [0.0], [[0.02, 0.0]], [[1.0, 0.0]],
                                0.02, 0.2) == []  # fmt: skip
    for bad in (np.nan, np.inf):  # refused, as the k-d tree refuses them
        c = np.array([[0.0, 0.0], [bad, 0.0], [0.01, 0.0]])
        with pytest.raises(ValueError, match="finite"):
            side_candidates(c, np.array([[1.0, 0.0], [-1.0, 0.0], [-1.0, 0.0]]), 0.02, 0.2)
        with pytest.raises(ValueError, match="magnet positions must be finite"):
            side_candidates_grid(c, np.ones(3), np.zeros(3), np.zeros((3, 2)), np.zeros((3, 2)),
                                 0.02, 0.2)  # fmt: skip


def test_compile_searches_compiles_what_the_world_calls():
    """After ``compile_searches``, a world's grid searches (many armed bars and side
    magnets) compile nothing more: the warm-up has the world's argument types."""
    from physics import HexArena, World
    from physics._kernels import nearest_within, side_pairs_within
    from physics.magnets import SMALL_BAR_SEARCH, SMALL_SIDE_SEARCH, compile_searches

    compile_searches()
    compiled = (list(nearest_within.signatures), list(side_pairs_within.signatures))
    with World(HexArena(2.5), rng=np.random.default_rng(0)) as world:
        for i in range(12):
            world.add_robot(-1.1 + 0.18 * i, -0.8, 1.57)
        for i in range(40):
            q = world.add_piece("1", -1.0 + 0.25 * (i % 9), -0.3 + 0.25 * (i // 9), 0.0)
            world.set_outward_face(q, world.puzzle.default_outward_face("1"))
        for r in range(12):
            world.set_bar_magnet(r, True)
        assert 12 * 40 > SMALL_BAR_SEARCH and 40 > SMALL_SIDE_SEARCH
        world.step()
    assert (list(nearest_within.signatures), list(side_pairs_within.signatures)) == compiled
    assert compiled[0] and compiled[1]
