"""The uniform grid the IR caster and the radio share: every point once, in its cell, in order."""

import numpy as np

from physics.grid import bounding_box, grid_bins


def test_every_point_in_its_cell_once_in_ascending_order():
    rng = np.random.default_rng(3)
    xy = rng.uniform(-2.0, 1.5, (500, 3))  # a third column (a heading) is ignored
    side = 0.4
    lo_x, lo_y, nx, ny, cell_of, start, members = grid_bins(xy, side)
    assert lo_x == xy[:, 0].min() and lo_y == xy[:, 1].min()
    cx = ((xy[:, 0] - lo_x) / side).astype(int)
    cy = ((xy[:, 1] - lo_y) / side).astype(int)
    assert (cx < nx).all() and (cy < ny).all()
    np.testing.assert_array_equal(cell_of, cx * ny + cy)
    assert start[0] == 0 and start[-1] == len(xy) and len(start) == nx * ny + 1
    assert sorted(members.tolist()) == list(range(len(xy)))
    for c in range(nx * ny):
        inside = members[start[c] : start[c + 1]]
        assert (cell_of[inside] == c).all() and (np.diff(inside) > 0).all()


def test_no_points_is_one_empty_cell():
    _, _, nx, ny, cell_of, start, members = grid_bins(np.zeros((0, 2)), 0.4)
    assert (nx, ny) == (1, 1) and len(cell_of) == len(members) == 0
    assert start.tolist() == [0, 0]


def test_bounding_box_is_numpys_min_and_max():
    rng = np.random.default_rng(3)
    for n in (1, 2, 7, 500):
        xy = rng.normal(0.0, 3.0, (n, 2))
        assert bounding_box(xy) == (*xy.min(axis=0).tolist(), *xy.max(axis=0).tolist())
        assert bounding_box(xy[::-1]) == bounding_box(xy)  # a strided view
    assert bounding_box(np.zeros((0, 2))) == (np.inf, np.inf, -np.inf, -np.inf)
