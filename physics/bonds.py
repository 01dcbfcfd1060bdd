"""Magnet links as Bullet constraints: bar-to-top and side-to-side, groups, collision filters.

A link is a ``JOINT_FIXED`` constraint kept with its id (the ravens suction
pattern); releasing removes it and is safe twice. Bodies that must not collide
(pieces of one group, a carried group and its carrier robot) get their pair
filter switched off; when a link goes, the pair is switched back on only once
the two bodies no longer overlap (a *ghost* pair), so a released product that
lies under its robot is not blasted away by contact recovery.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pybullet as p

from physics.puzzle import PIECE_BOUND, face_frame
from physics.robot import BAR_LENGTH, BODY_RADIUS

LINK_MAX_FORCE = 200.0
"""Largest force a magnet link applies (N): links in this world do not break."""
_GHOST_MARGIN = 0.002


def _yaw_quat(yaw: float) -> list[float]:
    return [0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0)]


@dataclass
class BarLink:
    """A robot's bar magnet locked to a piece's top magnet.

    Attributes:
        piece: index of the held piece.
        constraint: Bullet constraint id.
        offset: piece yaw minus robot yaw minus servo angle at lock time (rad).
    """

    piece: int
    constraint: int
    offset: float


@dataclass
class SideLink:
    """One end of a side-magnet link: the other piece and face, and the constraint."""

    other: int
    other_face: str
    constraint: int


class BondBook:
    """Every magnet link of a world, with the group structure they make.

    Args:
        client: PyBullet client id.
        robot_bodies: body id per robot index (shared list, grows with the world).
        piece_bodies: body id per piece index (shared list).
    """

    def __init__(self, client: int, robot_bodies: list[int], piece_bodies: list[int]) -> None:
        self._client = client
        self._robots = robot_bodies
        self._pieces = piece_bodies
        self.bar: dict[int, BarLink] = {}
        self.top: dict[int, int] = {}
        self.side: dict[tuple[int, str], SideLink] = {}
        self._adj: dict[int, set[int]] = {}
        self.refractory: set[frozenset[tuple[int, str]]] = set()
        """Released side-magnet pairs that must leave position before locking again."""
        self.version = 0
        """Counts link changes (cache key for users of the link structure)."""
        self._disabled: dict[tuple[int, int], tuple[str, int, str, int]] = {}
        self._ghosts: dict[tuple[int, int], tuple[str, int, str, int]] = {}
        self._changed: set[int] = set()
        """Pieces whose links changed since the last :meth:`refresh_filters`."""
        self._group_pairs: dict[int, tuple[set[int], dict]] = {}
        """Smallest member -> (members, the group's non-colliding pairs), for groups with any."""
        self._group_key: dict[int, int] = {}
        """Piece -> the key of its group in ``_group_pairs``."""
        self._held_groups: dict[int, set[int]] = {}
        """The groups of ``_group_pairs`` that a robot holds, by the same key."""
        self._disabled_seq: dict[tuple[int, int], int] = {}
        """Pair in ``_disabled`` -> when it entered (pairs become ghosts in this order)."""
        self._n_disabled = 0
        self._rebuild = False
        """Whether the last :meth:`refresh_filters` failed part way."""

    # ---- groups -------------------------------------------------------------
    def group(self, piece: int) -> set[int]:
        """All pieces joined to ``piece`` by side links (itself included)."""
        seen, todo = {piece}, [piece]
        while todo:
            for other in self._adj.get(todo.pop(), ()):
                if other not in seen:
                    seen.add(other)
                    todo.append(other)
        return seen

    def groups(self, n_pieces: int) -> list[frozenset[int]]:
        """Every group, singletons included, ordered by smallest member."""
        out, seen = [], set()
        for q in range(n_pieces):
            if q not in seen:
                g = self.group(q)
                seen |= g
                out.append(frozenset(g))
        return out

    def carriers(self, pieces: set[int]) -> set[int]:
        """Robots whose bar magnet holds a piece of ``pieces``."""
        return {self.top[q] for q in pieces if q in self.top}

    def carried_pieces(self) -> set[int]:
        """Pieces in a group that some robot holds.

        From the groups :meth:`refresh_filters` keeps, when no link changed since
        its last call; else derived from every held piece's group.
        """
        if not self._changed:
            return set().union(*self._held_groups.values())
        out: set[int] = set()
        for q in self.top:
            out |= self.group(q)
        return out

    # ---- constraints --------------------------------------------------------
    def lock_bar(
        self, robot: int, piece: int, offset: float, servo: float, robot_z: float, piece_z: float
    ) -> None:
        """Fix piece to the bar tip of robot, turned by ``servo + offset`` from the robot.

        ``robot_z`` and ``piece_z`` are the heights of the two bodies' centres.
        """
        c = self._client
        cid = p.createConstraint(
            self._robots[robot], -1, self._pieces[piece], -1, p.JOINT_FIXED, [0, 0, 0],
            parentFramePosition=[BAR_LENGTH, 0.0, piece_z - robot_z],
            childFramePosition=[0.0, 0.0, 0.0],
            childFrameOrientation=_yaw_quat(-(servo + offset)),
            physicsClientId=c,
        )  # fmt: skip
        p.changeConstraint(cid, maxForce=LINK_MAX_FORCE, physicsClientId=c)
        self.version += 1
        self.bar[robot] = BarLink(piece, cid, offset)
        self.top[piece] = robot
        self._changed.add(piece)

    def turn_bar(self, robot: int, servo: float) -> None:
        """Set the held piece's yaw relative to the robot to ``servo + offset``."""
        link = self.bar[robot]
        p.changeConstraint(
            link.constraint, jointChildFrameOrientation=_yaw_quat(-(servo + link.offset)),
            maxForce=LINK_MAX_FORCE, physicsClientId=self._client,
        )  # fmt: skip

    def unlock_bar(self, robot: int) -> int | None:
        """Remove the robot's bar link; returns the piece it held (None if none)."""
        link = self.bar.pop(robot, None)
        if link is None:
            return None
        p.removeConstraint(link.constraint, physicsClientId=self._client)
        del self.top[link.piece]
        self.version += 1
        self._changed.add(link.piece)
        return link.piece

    def lock_side(self, a: int, fa: str, b: int, fb: str, rel: np.ndarray) -> None:
        """Fix piece b to piece a, b at pose ``rel`` (x, y, yaw) in a's frame."""
        c = self._client
        cid = p.createConstraint(
            self._pieces[a], -1, self._pieces[b], -1, p.JOINT_FIXED, [0, 0, 0],
            parentFramePosition=[float(rel[0]), float(rel[1]), 0.0],
            childFramePosition=[0.0, 0.0, 0.0],
            parentFrameOrientation=_yaw_quat(float(rel[2])),
            physicsClientId=c,
        )  # fmt: skip
        p.changeConstraint(cid, maxForce=LINK_MAX_FORCE, physicsClientId=c)
        self.version += 1
        self.side[(a, fa)] = SideLink(b, fb, cid)
        self.side[(b, fb)] = SideLink(a, fa, cid)
        self._adj.setdefault(a, set()).add(b)
        self._adj.setdefault(b, set()).add(a)
        self._changed.update((a, b))

    def unlock_side(self, piece: int) -> list[tuple[int, int]]:
        """Remove every side link of piece; returns the (piece, other) pairs released."""
        out = []
        for key in [k for k in self.side if k[0] == piece]:
            out += self.unlock_face(piece, key[1])
        return out

    def unlock_face(self, piece: int, face: str) -> list[tuple[int, int]]:
        """Remove the side link at one face of piece (none: no-op); returns the pair released."""
        key = (piece, face)
        link = self.side.pop(key, None)
        if link is None:
            return []
        self.side.pop((link.other, link.other_face), None)
        self._adj[piece].discard(link.other)
        self._adj[link.other].discard(piece)
        p.removeConstraint(link.constraint, physicsClientId=self._client)
        self.refractory.add(frozenset({key, (link.other, link.other_face)}))
        self.version += 1
        self._changed.update((piece, link.other))
        return [(piece, link.other)]

    # ---- collision filters -------------------------------------------------
    def _group_filter_pairs(self, g: set[int]) -> dict[tuple[int, int], tuple]:
        """The body pairs of one group that must not collide: its pieces, and its carriers."""
        want = {}
        members = sorted(g)
        for i, a in enumerate(members):
            for b in members[i + 1 :]:
                want[(self._pieces[a], self._pieces[b])] = ("piece", a, "piece", b)
        for r in self.carriers(g):
            for q in members:
                want[(self._robots[r], self._pieces[q])] = ("robot", r, "piece", q)
        return want

    def refresh_filters(self) -> None:
        """Switch collisions off for pairs that must not collide; ghost the rest.

        Only the groups of pieces whose links changed since the last call are
        derived again (their old groups dropped, their new ones built, each once,
        by smallest member); every other group's pairs stand. A call that fails
        part way (a Bullet error) leaves the next call to derive every group.
        """
        rebuild = self._rebuild
        if rebuild:  # the last call failed part way: derive every group, re-check every pair
            self._group_pairs.clear()
            self._group_key.clear()
            self._held_groups.clear()
            self._changed |= set(self.top) | {q for q, _ in self.side}
        elif not self._changed:
            return
        self._rebuild = True  # until this call completes
        self._refresh_groups(self._changed, dict(self._disabled) if rebuild else {})
        self._changed = set()
        self._rebuild = False

    def _refresh_groups(self, changed: set[int], old: dict) -> None:
        """:meth:`refresh_filters` for the groups of ``changed``; ``old``: pairs to re-check."""
        todo = set(changed)
        for key in {self._group_key[q] for q in changed if q in self._group_key}:
            members, pairs = self._group_pairs.pop(key)
            self._held_groups.pop(key, None)
            todo |= members
            for q in members:
                del self._group_key[q]
            old.update(pairs)
        new: dict[tuple[int, int], tuple] = {}
        seen: set[int] = set()
        for q0 in sorted(todo):  # a group's members are all in todo: q0 is its smallest
            if q0 in seen:
                continue
            g = self.group(q0)
            seen |= g
            pairs = self._group_filter_pairs(g)
            if pairs:
                self._group_pairs[q0] = (g, pairs)
                if not g.isdisjoint(self.top):
                    self._held_groups[q0] = g
                for q in g:
                    self._group_key[q] = q0
                new.update(pairs)
        c = self._client
        for key, who in new.items():
            if key not in self._disabled:
                self._ghosts.pop(key, None)
                p.setCollisionFilterPair(key[0], key[1], -1, -1, 0, physicsClientId=c)
                self._disabled[key] = who
                self._n_disabled += 1
                self._disabled_seq[key] = self._n_disabled
        # ghosts keep the order their pairs were disabled in: the order of clear_ghosts'
        # calls to Bullet changes a run (measured: the identity runs differ without it)
        gone = [k for k in old if k not in new and k in self._disabled]
        for key in sorted(gone, key=self._disabled_seq.pop):
            self._ghosts[key] = self._disabled.pop(key)

    def clear_ghosts(self, robot_xy: np.ndarray, piece_xy: np.ndarray) -> None:
        """Switch collisions back on for ghost pairs whose bodies no longer overlap."""
        if not self._ghosts:
            return
        for key, (ka, a, _kb, b) in list(self._ghosts.items()):
            pa = robot_xy[a] if ka == "robot" else piece_xy[a]
            ra = BODY_RADIUS if ka == "robot" else PIECE_BOUND
            if math.dist(pa, piece_xy[b]) > ra + PIECE_BOUND + _GHOST_MARGIN:
                p.setCollisionFilterPair(key[0], key[1], -1, -1, 1, physicsClientId=self._client)
                del self._ghosts[key]

    def collision_disabled(self, body_a: int, body_b: int) -> bool:
        """Whether the pair's collisions are currently off (linked or ghost)."""
        key = (body_a, body_b)
        rev = (body_b, body_a)
        return any(k in self._disabled or k in self._ghosts for k in (key, rev))


def face_arrays(faces: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """Stacked piece-frame positions and axes for a list of face names."""
    pos = np.array([face_frame(f)[0] for f in faces]).reshape(-1, 2)
    axis = np.array([face_frame(f)[1] for f in faces]).reshape(-1, 2)
    return pos, axis
