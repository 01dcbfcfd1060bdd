"""Collision filters of linked bodies: derived again only for the groups that changed.

The book is run beside the bookkeeping it replaced (every linked group derived on
every refresh), with Bullet's calls recorded: the same calls in the same order,
the same disabled and ghost pairs in the same order, the same carried pieces.
"""

import numpy as np
import pybullet as p
import pytest

import physics.bonds as bonds
from physics import HexArena, World
from physics.bonds import BondBook

FACES = ("N", "E", "S", "W")


class FullDerivationBook(BondBook):
    """The filter bookkeeping as it was: every linked group derived on every refresh."""

    def _wanted(self) -> dict:
        want = {}
        linked = set(self.top) | {q for q, _ in self.side}
        seen: set[int] = set()
        for q0 in sorted(linked):
            if q0 in seen:
                continue
            g = self.group(q0)
            seen |= g
            members = sorted(g)
            for i, a in enumerate(members):
                for b in members[i + 1 :]:
                    want[(self._pieces[a], self._pieces[b])] = ("piece", a, "piece", b)
            for r in self.carriers(g):
                for q in members:
                    want[(self._robots[r], self._pieces[q])] = ("robot", r, "piece", q)
        return want

    def refresh_filters(self) -> None:
        want = self._wanted()
        for key, who in want.items():
            if key not in self._disabled:
                self._ghosts.pop(key, None)
                bonds.p.setCollisionFilterPair(key[0], key[1], -1, -1, 0,
                                               physicsClientId=self._client)  # fmt: skip
                self._disabled[key] = who
        for key in [k for k in self._disabled if k not in want]:
            self._ghosts[key] = self._disabled.pop(key)

    def carried_pieces(self) -> set[int]:
        out: set[int] = set()
        for q in self.top:
            out |= self.group(q)
        return out


class RecordingBullet:
    """The few PyBullet calls a BondBook makes, recorded by client."""

    JOINT_FIXED = p.JOINT_FIXED

    def __init__(self):
        self.calls: dict[int, list] = {1: [], 2: []}
        self.fail_at: dict[int, int] = {}  # client -> raise on its filter call of this index
        self._ids = 0

    def createConstraint(self, *args, physicsClientId, **kw):
        self._ids += 1
        return self._ids

    def changeConstraint(self, *args, **kw):
        pass

    def removeConstraint(self, *args, **kw):
        pass

    def setCollisionFilterPair(self, a, b, la, lb, enable, physicsClientId):
        calls = self.calls[physicsClientId]
        if self.fail_at.get(physicsClientId) == len(calls):
            del self.fail_at[physicsClientId]
            raise p.error("not connected")
        calls.append((a, b, enable))


def _step(book, rng, n_pieces, n_robots, ops):
    """One random link change (the same draw for both books: ``ops`` is shared)."""
    rel = np.array([0.06, 0.0, 0.0])
    op, x, y, fa, fb = ops
    if op == 0:
        a, b = x % n_pieces, y % n_pieces
        if a == b or (a, fa) in book.side or (b, fb) in book.side or b in book.group(a):
            return
        book.lock_side(a, fa, b, fb, rel)
    elif op == 1 and book.side:
        keys = sorted(book.side)
        book.unlock_face(*keys[x % len(keys)])
    elif op == 2 and book.side:
        book.unlock_side(sorted(book.side)[x % len(book.side)][0])
    elif op == 3:
        r, q = x % n_robots, y % n_pieces
        if r not in book.bar and q not in book.top:
            book.lock_bar(r, q, 0.0, 0.0, 0.0, 0.0)
    elif op == 4 and book.bar:
        book.unlock_bar(sorted(book.bar)[x % len(book.bar)])


def _same(book, ref, ordered=True):
    if ordered:
        assert list(book._disabled.items()) == list(ref._disabled.items())
        assert list(book._ghosts.items()) == list(ref._ghosts.items())
    else:  # after a failed refresh: what it did before failing came in its own order
        assert book._disabled == ref._disabled
        assert book._ghosts == ref._ghosts
    assert book.carried_pieces() == ref.carried_pieces()


@pytest.fixture
def bullet(monkeypatch):
    fake = RecordingBullet()
    monkeypatch.setattr(bonds, "p", fake)
    return fake


def test_random_link_changes_give_the_full_derivations_calls_and_pairs_in_order(bullet):
    n_robots, n_pieces = 5, 14
    robots, pieces = list(range(100, 100 + n_robots)), list(range(200, 200 + n_pieces))
    book, ref = BondBook(1, robots, pieces), FullDerivationBook(2, robots, pieces)
    rng = np.random.default_rng(7)
    largest = most_held = ghosts_cleared = 0
    for _ in range(1500):
        for _ in range(int(rng.integers(1, 4))):
            ops = (int(rng.integers(5)), int(rng.integers(1000)), int(rng.integers(1000)),
                   FACES[rng.integers(4)], FACES[rng.integers(4)])  # fmt: skip
            _step(book, rng, n_pieces, n_robots, ops)
            _step(ref, rng, n_pieces, n_robots, ops)
        assert book.carried_pieces() == ref.carried_pieces()  # before the refresh too
        book.refresh_filters()
        ref.refresh_filters()
        assert bullet.calls[1] == bullet.calls[2]
        _same(book, ref)
        # bodies move apart: some ghosts are switched back on (the same for both)
        robot_xy = rng.uniform(-1.0, 1.0, (n_robots, 2)) * (rng.random() < 0.5)
        piece_xy = rng.uniform(-1.0, 1.0, (n_pieces, 2)) * (rng.random() < 0.5)
        before = len(ref._ghosts)
        book.clear_ghosts(robot_xy, piece_xy)
        ref.clear_ghosts(robot_xy, piece_xy)
        ghosts_cleared += before - len(ref._ghosts)
        assert bullet.calls[1] == bullet.calls[2]
        _same(book, ref)
        largest = max(largest, max(len(g) for g in ref.groups(n_pieces)))
        most_held = max(most_held, len(ref.bar))
    assert largest >= 5 and most_held >= 4 and ghosts_cleared > 100  # the walk went far


def test_a_refresh_that_fails_part_way_leaves_the_next_to_derive_every_group(bullet):
    """Both books fail at the same Bullet call; the next refresh of each gives the
    same disabled pairs, ghosts and carried pieces."""
    n_robots, n_pieces = 4, 10
    robots, pieces = list(range(100, 100 + n_robots)), list(range(200, 200 + n_pieces))
    book, ref = BondBook(1, robots, pieces), FullDerivationBook(2, robots, pieces)
    rng = np.random.default_rng(8)
    failures = 0
    for k in range(600):
        for _ in range(int(rng.integers(1, 4))):  # several changes: splits beside merges
            ops = (int(rng.integers(5)), int(rng.integers(1000)), int(rng.integers(1000)),
                   FACES[rng.integers(4)], FACES[rng.integers(4)])  # fmt: skip
            _step(book, rng, n_pieces, n_robots, ops)
            _step(ref, rng, n_pieces, n_robots, ops)
        if k % 5 == 3:  # the next filter call fails, whenever it comes
            bullet.fail_at = {1: len(bullet.calls[1]), 2: len(bullet.calls[2])}
        failed = []
        for b in (book, ref):
            try:
                b.refresh_filters()
            except p.error:
                failed.append(b)
        assert failed in ([], [book, ref])
        if failed:
            failures += 1
        else:
            _same(book, ref, ordered=False)
    assert failures > 20


def test_a_refresh_without_changes_calls_bullet_for_nothing(monkeypatch):
    with World(HexArena(1.2), rng=np.random.default_rng(0)) as world:
        world.add_piece("1", -0.3, 0.0, 0.0)
        world.add_piece("2", 0.3, 0.0, 0.0)
        world.snap_side(0, "E", 1, "W")
        world.step()
        calls = []
        monkeypatch.setattr(p, "setCollisionFilterPair", lambda *a, **k: calls.append(a))
        world.bonds.refresh_filters()
        assert calls == []

