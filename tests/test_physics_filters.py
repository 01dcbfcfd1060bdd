"""Collision filters of linked bodies: derived again only for the groups that changed."""

import numpy as np
import pybullet as p
import pytest

from physics import HexArena, World
from physics.bonds import BondBook

FACES = ("N", "E", "S", "W")


def _from_scratch(book: BondBook) -> dict:
    """Every pair that must not collide, derived from the whole link structure."""
    want = {}
    for g in book.groups(len(book._pieces)):
        members = sorted(g)
        for i, a in enumerate(members):
            for b in members[i + 1 :]:
                want[(book._pieces[a], book._pieces[b])] = ("piece", a, "piece", b)
        for r in book.carriers(set(g)):
            for q in members:
                want[(book._robots[r], book._pieces[q])] = ("robot", r, "piece", q)
    return want


@pytest.fixture
def world():
    w = World(HexArena(1.2), rng=np.random.default_rng(0))
    for i in range(4):
        w.add_robot(-0.6 + 0.4 * i, 0.6, 0.0)
    for i in range(10):
        w.add_piece("1234"[i % 4], -0.7 + 0.15 * i, -0.2 + 0.1 * (i % 3), 0.0)
    yield w
    w.close()


def test_random_link_changes_keep_the_filters_of_a_full_derivation(world):
    """Locks and releases in random order: after every refresh the disabled pairs are
    exactly those of a derivation from scratch, released pairs become ghosts, and
    the carried pieces are those of the held pieces' groups."""
    book = world.bonds
    rng = np.random.default_rng(7)
    n_pieces, n_robots = world.n_pieces, world.n_robots
    rel = np.array([0.06, 0.0, 0.0])
    checked, largest, most_held = 0, 0, 0
    for _ in range(400):
        op = rng.integers(4)
        if op == 0:
            a, b = (int(x) for x in rng.choice(n_pieces, 2, replace=False))
            fa, fb = FACES[rng.integers(4)], FACES[rng.integers(4)]
            if (a, fa) in book.side or (b, fb) in book.side or b in book.group(a):
                continue
            book.lock_side(a, fa, b, fb, rel)
        elif op == 1 and book.side:
            keys = sorted(book.side)
            q, f = keys[rng.integers(len(keys))]
            book.unlock_face(q, f)
        elif op == 2:
            r, q = int(rng.integers(n_robots)), int(rng.integers(n_pieces))
            if r in book.bar or q in book.top:
                continue
            book.lock_bar(r, q, 0.0, 0.0, 0.0, 0.0)
        elif op == 3 and book.bar:
            book.unlock_bar(sorted(book.bar)[rng.integers(len(book.bar))])
        before = dict(book._disabled)
        held = set().union(*(book.group(q) for q in book.top))
        assert book.carried_pieces() == held  # derived: a link changed
        book.refresh_filters()
        assert book.carried_pieces() == held  # from the kept groups
        want = _from_scratch(book)
        assert book._disabled == want
        for key in before.keys() - want.keys():
            assert key in book._ghosts  # switched back on only once the bodies are apart
        assert not want.keys() & book._ghosts.keys()
        checked += 1
        largest = max(largest, max(len(g) for g in book.groups(n_pieces)))
        most_held = max(most_held, len(book.bar))
    assert checked > 200
    assert largest >= 4 and most_held >= 3  # the walk reached large, carried groups


def test_a_refresh_without_changes_calls_bullet_for_nothing(world, monkeypatch):
    world.snap_side(0, "E", 1, "W")
    world.step()
    calls = []
    monkeypatch.setattr(p, "setCollisionFilterPair", lambda *a, **k: calls.append(a))
    world.bonds.refresh_filters()
    assert calls == []
