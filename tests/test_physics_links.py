"""Public link operations: snapping two pieces by faces, releasing one link."""

import numpy as np
import pytest

from physics import HexArena, PhysicsConfigError, World


@pytest.fixture
def world():
    w = World(HexArena(0.9), rng=np.random.default_rng(0))
    w.add_piece("2", -0.2, 0.0, 0.0)
    w.add_piece("3", 0.0, 0.1, 0.5)
    w.add_piece("4", 0.2, -0.1, 1.0)
    w.step()
    yield w
    w.close()


def test_snap_side_joins_faces_and_unlock_link_releases_only_that_one(world):
    world.snap_side(1, "E", 2, "W")  # 3 + 4 -> 6
    world.snap_side(0, "E", 1, "W")  # 5 + 6 -> 7 (piece 2's E face to 3's W)
    world.step()
    assert frozenset({0, 1, 2}) in world.groups()
    poses = world.piece_poses()
    # 4 sits one piece width along 3's +x, 2 one width along 3's -x: a straight chain.
    assert np.allclose(poses[1, :2] - poses[0, :2], poses[2, :2] - poses[1, :2], atol=1e-3)
    world.unlock_link(1, "W")
    world.unlock_link(1, "W")  # safe twice
    events = world.step()
    assert ("side", 1, 0) in events.unlocks
    groups = world.groups()
    assert frozenset({1, 2}) in groups
    assert not any(0 in g and len(g) > 1 for g in groups)


def test_snap_side_rejects_bad_faces(world):
    with pytest.raises(PhysicsConfigError, match="has no face 'Q'"):
        world.snap_side(0, "Q", 1, "W")
    world.snap_side(1, "E", 2, "W")
    with pytest.raises(PhysicsConfigError, match="already locked"):
        world.snap_side(0, "W", 2, "W")
