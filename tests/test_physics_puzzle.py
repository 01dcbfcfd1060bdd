"""The puzzle design: every plan bond is one side-magnet pair, in line when carried."""

import math

import numpy as np

from physics.puzzle import (
    BOND_FACES,
    CARRIED_OUTWARD,
    FACES,
    HELD_BY,
    PIECE_SIZE,
    PRODUCTS,
    face_world,
    puzzle_compatible,
    snap_pose,
)
from physics.render import render_puzzle_images


def _product_faces(species):
    return {
        (t, slot): np.array([slot * PIECE_SIZE, 0.0, yaw]) for t, slot, yaw in PRODUCTS[species]
    }


def test_every_bond_joins_faces_that_touch_in_the_final_product():
    poses = list(_product_faces("8").items())
    for faces in BOND_FACES.values():
        (ta, fa), (tb, fb) = faces
        assert fa in FACES[ta] and fb in FACES[tb]
        touching = False
        for (t1, _), p1 in poses:
            for (t2, _), p2 in poses:
                if (t1, t2) == (ta, tb):
                    a, axa = face_world(p1, fa)
                    b, axb = face_world(p2, fb)
                    if np.allclose(a, b, atol=1e-12) and np.allclose(axa, -axb, atol=1e-12):
                        touching = True
        assert touching, faces
        assert puzzle_compatible(ta, fa, tb, fb) and puzzle_compatible(tb, fb, ta, fa)
    assert not puzzle_compatible("1", "E", "3", "W")


def test_piece_2_offers_two_opposite_faces():
    assert set(FACES["2"]) == {"A", "B"}
    _, a = face_world(np.zeros(3), "A")
    _, b = face_world(np.zeros(3), "B")
    assert np.allclose(a, -b)


def test_outward_face_lies_on_the_line_through_the_held_magnet():
    for species in ("5", "6", "7"):
        held = HELD_BY[species]
        out_type, out_face = CARRIED_OUTWARD[species]
        layout = PRODUCTS[species]
        held_pose = next(np.array([s * PIECE_SIZE, 0, y]) for t, s, y in layout if t == held)
        out_pose = next(np.array([s * PIECE_SIZE, 0, y]) for t, s, y in layout if t == out_type)
        pos, axis = face_world(out_pose, out_face)
        rel = pos - held_pose[:2]
        assert abs(rel[0] * axis[1] - rel[1] * axis[0]) < 1e-12  # on the line
        assert rel @ axis > 0  # the face points away from the held magnet


def test_snap_pose_puts_faces_together():
    pa = np.array([0.1, -0.2, 0.7])
    pb = snap_pose(pa, "E", "A")
    a, axa = face_world(pa, "E")
    b, axb = face_world(pb, "A")
    assert np.allclose(a, b) and np.allclose(axa, -axb)
    assert math.isclose(math.dist(pa[:2], pb[:2]), PIECE_SIZE)


def test_pictures_render(tmp_path):
    files = render_puzzle_images(tmp_path)
    assert {f.name for f in files} >= {"piece_1.png", "product_8.png"}
    assert all(f.stat().st_size > 1000 for f in files)
