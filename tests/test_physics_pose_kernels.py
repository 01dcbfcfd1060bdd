"""The pose cache's kernels against the NumPy expressions they replace."""

import numpy as np

from physics._kernels import take_piece_poses, take_robot_poses


def test_take_robot_poses_marks_exactly_the_disturbed_robots():
    rng = np.random.default_rng(4)
    tol = 1e-9
    for _ in range(300):
        n = int(rng.integers(1, 40))
        pose = rng.uniform(-np.pi, np.pi, (n, 3))
        rows = np.sort(rng.choice(n, int(rng.integers(1, n + 1)), replace=False))
        fetched = pose[rows].copy()
        kind = rng.integers(4, size=len(rows))  # 0 equal, 1 within tol, 2 off, 3 wrapped heading
        fetched[kind == 1] += rng.uniform(-0.5, 0.5, ((kind == 1).sum(), 3)) * tol
        fetched[kind == 2] += rng.normal(0.0, 1e-3, ((kind == 2).sum(), 3))
        fetched[kind == 3, 2] -= np.sign(fetched[kind == 3, 2]) * 2 * np.pi  # same heading
        dirty = rng.random(n) < 0.2
        # the NumPy expression of the pose cache
        off = np.abs(fetched - pose[rows])
        off[:, 2] = np.minimum(off[:, 2], 2 * np.pi - off[:, 2])
        want_dirty = dirty.copy()
        want_dirty[rows[off.max(axis=1) > tol]] = True
        want_pose = pose.copy()
        want_pose[rows] = fetched
        take_robot_poses(fetched, rows.astype(np.int64), pose, dirty, tol)
        assert np.array_equal(dirty, want_dirty)
        assert np.array_equal(pose, want_pose)


def test_take_piece_poses_lists_the_free_pieces_that_moved():
    rng = np.random.default_rng(5)
    settled = 1e-9
    for _ in range(300):
        n = int(rng.integers(1, 40))
        prev = rng.uniform(-1.0, 1.0, (n, 3))
        rows = np.sort(rng.choice(n, int(rng.integers(1, n + 1)), replace=False))
        fetched = prev[rows].copy()
        kind = rng.integers(4, size=len(rows))  # 0 still, 1 creeping, 2 moving, 3 turning only
        fetched[kind == 1, :2] += 0.5 * settled
        fetched[kind == 2, :2] += rng.normal(0.0, 1e-3, ((kind == 2).sum(), 2))
        fetched[kind == 3, 2] += 0.1
        carried = rng.random(n) < 0.3
        ppose = prev.copy()
        moved = np.empty(len(rows), dtype=np.int64)
        far = np.empty(len(rows), dtype=np.bool_)
        got = take_piece_poses(fetched, rows.astype(np.int64), ppose, prev, carried, settled,
                               moved, far)  # fmt: skip
        want_pose = prev.copy()
        want_pose[rows] = fetched
        assert np.array_equal(ppose, want_pose)
        want = np.nonzero((want_pose[rows] != prev[rows]).any(axis=1) & ~carried[rows])[0]
        assert moved[:got].tolist() == want.tolist()
        step = np.abs(want_pose[rows[want], :2] - prev[rows[want], :2]).max(axis=1, initial=0.0)
        assert far[:got].tolist() == (step > settled).tolist()
