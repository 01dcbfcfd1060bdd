"""One 32 ms control step of the world: drive, Bullet step, pose cache, guards, magnets.

Kept apart from :mod:`physics.world` (building, commands, queries); :class:`StepMixin`
is the half of :class:`physics.world.World` that advances time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from itertools import chain

import numpy as np
import pybullet as p

from physics._kernels import drive, pose_check, predict, take_piece_poses, take_robot_poses
from physics.arena import WALL_THICKNESS
from physics.errors import PhysicsError
from physics.magnets import (
    SMALL_BAR_SEARCH,
    SMALL_SIDE_SEARCH,
    bar_candidates_grid,
    bar_candidates_small,
    side_candidates_grid,
    side_candidates_small,
)
from physics.puzzle import FACE_AXES, PIECE_SIZE, PIECE_THICKNESS, face_world, snap_pose
from physics.robot import (
    BAR_LENGTH,
    BODY_HEIGHT,
    SERVO_MAX_SPEED,
    WHEEL_RADIUS,
    WHEEL_TRACK,
)

CONTROL_STEP = 0.032
"""The report's control step (s)."""
SHAPE_BOTTOM = -0.05
"""Bottom of every robot and piece collision shape (m).

There is no floor, so the shapes reach below z = 0: a robot and a piece then
share their bottom and meet side to side, so contact normals stay horizontal
and nothing pushes a body off its plane (with bottoms at z = 0 the robot's
rounded rim pressed pieces down). Above the floor the shapes are the bodies'.
"""
ROBOT_HALF = (BODY_HEIGHT - SHAPE_BOTTOM) / 2
"""Half height of the robot's collision cylinder (m)."""
PIECE_HALF = (PIECE_THICKNESS - SHAPE_BOTTOM) / 2
"""Half height of a piece's collision box (m)."""
ROBOT_Z = SHAPE_BOTTOM + ROBOT_HALF
"""Height of a robot's collision centre (m)."""
PIECE_Z = SHAPE_BOTTOM + PIECE_HALF
"""Height of a piece's collision centre (m)."""
ESCAPE_DEPTH = WALL_THICKNESS / 2
"""A body centre this far beyond a wall's inner face has left the arena (m)."""
DRIFT_Z = 1e-3
"""Height drift (m) beyond which a body is put back on its plane."""
DRIFT_TILT = 1e-2
"""Tilt (rad) beyond which a body is put back upright."""
RESYNC_STEPS = 64
"""Every this many steps every robot's pose is fetched from Bullet."""
SETTLED_M = 1e-9
"""A free piece that moved less than this in a step (m) rests: it is no longer fetched
from Bullet until something touches it."""
UNDISTURBED = 1e-9
"""A fetched robot pose this close to the predicted one (m, rad) means its velocity held."""

_flatten = chain.from_iterable

_FACE_POS = {f: np.array(a) * (PIECE_SIZE / 2) for f, a in FACE_AXES.items()}
_FACE_AXIS = {f: np.array(a) for f, a in FACE_AXES.items()}
_FACE_POS_T = {f: tuple(v.tolist()) for f, v in _FACE_POS.items()}
_FACE_AXIS_T = {f: tuple(v.tolist()) for f, v in _FACE_AXIS.items()}


@dataclass
class StepEvents:
    """What happened to the magnets in one control step.

    Attributes:
        step: the step number just completed (1 after the first step).
        locks: ``("bar", robot, piece)`` or ``("side", piece_a, piece_b)``.
        unlocks: same form; releases commanded since the previous step.
    """

    step: int
    locks: list[tuple[str, int, int]] = field(default_factory=list)
    unlocks: list[tuple[str, int, int]] = field(default_factory=list)


def _yaw_quat(yaw: float) -> list[float]:
    return [0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0)]


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


class StepMixin:
    """Time stepping for :class:`physics.world.World` (uses its attributes)."""

    def step(self) -> StepEvents:
        """Advance one 32 ms control step: servo, drive, Bullet, guards, magnet checks.

        Returns:
            The magnet events of the step.

        Raises:
            PhysicsError: a NaN pose or a body outside the arena (names body and step).
        """
        if self._closed:
            raise PhysicsError("the world is closed; build a new World")
        c = self.client_id
        events = StepEvents(self._step + 1, unlocks=self._pending_unlocks)
        self._pending_unlocks = []
        # finite doubles: target - servo is nonzero exactly where they differ
        if self._servo_busy:  # a servo may be short of its target
            if (self._servo_target != self._servo).any():
                diff = self._servo_target - self._servo
                moving = np.nonzero(np.abs(diff) > 0.0)[0]
                lim = SERVO_MAX_SPEED * CONTROL_STEP
                self._servo[moving] += np.minimum(np.maximum(diff[moving], -lim), lim)
                for r in moving.tolist():
                    if r in self.bonds.bar:
                        self.bonds.turn_bar(r, float(self._servo[r]))
            else:
                self._servo_busy = False  # every servo at its target: no test until a new one
        # Midpoint heading (arcs, not chords). Bullet keeps a body's velocity unless a
        # contact or a link changed it, so only robots whose velocity changed or that
        # were disturbed get a call.
        send_mask = np.empty(self.n_robots, dtype=np.bool_)
        drive(self._left, self._right, WHEEL_RADIUS, WHEEL_TRACK, self._rpose[:, 2],
              self._sent_vel, self._vel_dirty, CONTROL_STEP / 2, send_mask)  # fmt: skip
        send = np.nonzero(send_mask)[0]
        rv = p.resetBaseVelocity
        ids = self.robot_body_ids
        for r, (a, b, om) in zip(send.tolist(), self._sent_vel[send].tolist(), strict=True):
            rv(ids[r], (a, b, 0.0), (0.0, 0.0, om), c)  # positional: cheaper to parse
        p.stepSimulation(physicsClientId=c)
        self._step += 1
        self._refresh_poses()
        self._magnet_checks(events)
        self.bonds.clear_ghosts(self._rpose[:, :2], self._ppose[:, :2])
        return events

    # ---- poses and guards ---------------------------------------------------
    def _fetch(self, ids: list[int], z0: float, kind: str, index: list[int]) -> np.ndarray:
        """Poses of bodies ``ids`` (world indices ``index``), checked and put back on the plane."""
        c = self.client_id
        if not ids:
            return np.zeros((0, 3))
        gp = p.getBasePositionAndOrientation
        # ((x, y, z), (qx, qy, qz, qw)); the client id positional: cheaper to parse
        rows = [gp(b, c) for b in ids]
        flat = np.fromiter(_flatten(_flatten(rows)), float, 7 * len(ids)).reshape(-1, 7)
        pose = np.empty((len(ids), 3))
        status = np.empty(len(ids), dtype=np.int64)
        arena = self.arena
        n_bad = pose_check(flat, z0, arena.wall_normals, arena.apothem, ESCAPE_DEPTH, DRIFT_Z,
                           DRIFT_TILT, pose, status)  # fmt: skip
        if n_bad:
            for i in np.nonzero(status)[0].tolist():
                if status[i] == 1:
                    raise PhysicsError(
                        f"step {self._step}: {kind} {index[i]} has a non-finite pose "
                        f"{flat[i, :3].tolist()}"
                    )
                if status[i] == 2:
                    raise PhysicsError(
                        f"step {self._step}: {kind} {index[i]} at ({pose[i, 0]:.3f}, "
                        f"{pose[i, 1]:.3f}) is outside the arena "
                        f"(circumradius {arena.circumradius:.3f} m)"
                    )
                p.resetBasePositionAndOrientation(
                    ids[i], [pose[i, 0], pose[i, 1], z0], _yaw_quat(pose[i, 2]), physicsClientId=c
                )
                self.drift_corrections += 1
        return pose

    def _refresh_poses(self) -> None:
        """Update the pose cache with one Bullet call per body that can have been disturbed.

        With no gravity and no damping, a body that no contact and no link touched
        moved exactly as its velocity says: a robot by its commanded twist (Bullet's
        exponential-map integration, replicated here), a free piece not at all (it
        is at rest; see below). So only bodies in Bullet's contact list (with every
        piece side-linked to one of them: the links move the whole assembly),
        carriers and carried pieces are fetched, and every robot every
        :data:`RESYNC_STEPS` steps. A free piece that moved is stopped again
        (quasi-static floor friction), and so is a part the moment no bar holds it
        any more (:meth:`_links_changed`): else it would keep its carrier's velocity,
        unseen by the cache.
        """
        c = self.client_id
        self._rprev = self._rpose
        self._pprev = self._ppose.copy()
        touched = {b for cp in p.getContactPoints(physicsClientId=c) for b in cp[1:3]}
        if self.n_robots:
            rob = self._robot_of_body
            if self._step % RESYNC_STEPS == 0:
                ridx = list(range(self.n_robots))
            else:
                ridx = sorted({rob[b] for b in touched if b in rob} | set(self.bonds.bar))
            pose = self._rpose.copy()
            n_sub = self.physics_substeps
            predict(pose, self._sent_vel, CONTROL_STEP / n_sub, n_sub)
            if ridx:
                fetched = self._fetch(
                    [self.robot_body_ids[r] for r in ridx], ROBOT_Z, "robot", ridx
                )
                # a robot whose pose is the predicted one kept the velocity it was sent
                take_robot_poses(fetched, np.array(ridx, dtype=np.int64), pose, self._vel_dirty,
                                 UNDISTURBED)  # fmt: skip
            self._rpose = pose
        if not self.n_pieces:
            return
        pib = self._piece_of_body
        pushed = {pib[b] for b in touched if b in pib}
        if pushed and self.bonds.side:
            # side links move a pushed piece's whole assembly: fetch it all, and stop it all
            group, whole = self.bonds.group, set()
            for q in pushed:
                if q not in whole:  # an assembly's pieces are found once
                    whole |= group(q)
            pushed = whole
        settling = self._settling
        if not pushed and not self._carried_list and not settling:
            return
        touched = set(pushed)
        touched.update(self._carried_list)
        touched.update(settling)
        idx = sorted(touched)
        ids = [self.piece_body_ids[i] for i in idx]
        fetched = self._fetch(ids, PIECE_Z, "piece", idx)
        # only free pieces can have been pushed; carried ones move with their carrier
        moved = np.empty(len(idx), dtype=np.int64)
        far = np.empty(len(idx), dtype=np.bool_)
        n_moved = take_piece_poses(fetched, np.array(idx, dtype=np.int64), self._ppose,
                                   self._pprev, self._carried, SETTLED_M, moved, far)  # fmt: skip
        if not n_moved:
            self._settling = set()
            return
        self._pose_version += 1
        moved = moved[:n_moved].tolist()
        for k in moved:  # floor friction: a pushed piece stops
            p.resetBaseVelocity(ids[k], (0, 0, 0), (0, 0, 0), c)
        # a piece that moved is fetched again next step, until it rests: its side links
        # can still be pulling it into place (their error correction), unseen by contacts
        self._settling = {idx[k] for k, f in zip(moved, far[:n_moved].tolist(), strict=True) if f}

    def resync(self) -> None:
        """Re-read every body's pose from Bullet, with the guards.

        Needed only after moving bodies through the PyBullet client directly;
        the world's own steps keep the cache equal to Bullet's state.
        """
        self._rpose = self._fetch(self.robot_body_ids, ROBOT_Z, "robot", range(self.n_robots))
        self._ppose = self._fetch(self.piece_body_ids, PIECE_Z, "piece", range(self.n_pieces))
        self._vel_dirty[:] = True
        self._pose_version += 1

    # ---- magnets ------------------------------------------------------------
    def _magnet_checks(self, events: StepEvents) -> None:
        bonds = self.bonds
        if self._bar_cand is None:  # armed bars that hold nothing: changes with commands
            self._bar_cand = np.nonzero(self._armed & ~self._holding)[0]
        cand = self._bar_cand
        if len(cand) and self.n_pieces:
            h = self._rpose[cand, 2]
            cos_h, sin_h = np.cos(h), np.sin(h)
            if len(cand) * int(self.n_pieces) <= SMALL_BAR_SEARCH:
                free = np.nonzero(~self._carried)[0]
                tips = [
                    (x + BAR_LENGTH * c, y + BAR_LENGTH * s)
                    for (x, y), c, s in zip(
                        self._rpose[cand, :2].tolist(), cos_h.tolist(), sin_h.tolist(), strict=True
                    )
                ]  # fmt: skip
                pairs = bar_candidates_small(tips, self._ppose[free, :2].tolist(), self._dist_tol)
            else:
                tips = self._rpose[cand, :2] + BAR_LENGTH * np.stack([cos_h, sin_h], axis=1)
                free, tops = self._free_tops()
                pairs = bar_candidates_grid(tips, tops, self._dist_tol)
            cand = cand.tolist()
            for i, j in pairs:
                r, q = cand[i], int(free[j])
                if r in bonds.bar or q in bonds.top:
                    continue
                self._lock_bar(r, q)
                events.locks.append(("bar", r, q))
        if bonds.refractory:
            self._clear_refractory()
        armed, idx, lpos, laxis = self._armed_side_magnets()
        if len(armed) < 2:
            return
        yaw = self._ppose[idx, 2]
        cs, sn = np.cos(yaw), np.sin(yaw)
        if len(armed) <= SMALL_SIDE_SEARCH:
            pairs = side_candidates_small(
                self._ppose[idx, :2].tolist(), cs.tolist(), sn.tolist(), lpos, laxis,
                self._dist_tol, self._axis_tol,
            )  # fmt: skip
        else:
            pairs = side_candidates_grid(
                self._ppose[idx, :2], cs, sn, lpos, laxis, self._dist_tol, self._axis_tol
            )
        for i, j in pairs:
            (a, fa), (b, fb) = armed[i], armed[j]
            if (a, fa) in bonds.side or (b, fb) in bonds.side or b in bonds.group(a):
                continue
            if frozenset({(a, fa), (b, fb)}) in bonds.refractory:
                continue
            if not self.rule.compatible(a, fa, b, fb):
                continue
            self._lock_side(a, fa, b, fb)
            events.locks.append(("side", a, b))

    def _armed_side_magnets(self) -> tuple[list[tuple[int, str]], np.ndarray, object, object]:
        """The armed side magnets not locked, ``(piece, face)`` by piece, and their frames.

        Returns ``(armed, pieces, local origins, local axes)``: the origins and
        axes as tuples for the plain-Python search (up to
        :data:`~physics.magnets.SMALL_SIDE_SEARCH` magnets), else as arrays of
        shape (K, 2). Taken again only when a face was armed or a link changed.
        """
        key = (self._faces_version, self.bonds.version)
        if self._armed_cache is None or self._armed_cache[0] != key:
            side = self.bonds.side
            armed = [(q, f) for q, f in sorted(self._armed_faces.items()) if (q, f) not in side]
            idx = np.array([q for q, _ in armed], dtype=np.int64)
            if len(armed) <= SMALL_SIDE_SEARCH:
                lpos = [_FACE_POS_T[f] for _, f in armed]
                laxis = [_FACE_AXIS_T[f] for _, f in armed]
            else:
                lpos = np.array([_FACE_POS[f] for _, f in armed])
                laxis = np.array([_FACE_AXIS[f] for _, f in armed])
            self._armed_cache = (key, armed, idx, lpos, laxis)
        return self._armed_cache[1:]

    def _clear_refractory(self) -> None:
        """Forget released magnet pairs that have been out of position."""
        cos_tol = math.cos(self._axis_tol)
        for pair in list(self.bonds.refractory):
            (a, fa), (b, fb) = sorted(pair)
            pa, xa = face_world(self._ppose[a], fa)
            pb, xb = face_world(self._ppose[b], fb)
            if math.dist(pa, pb) >= self._dist_tol or -(xa @ xb) < cos_tol:
                self.bonds.refractory.discard(pair)

    def _free_tops(self) -> tuple[np.ndarray, np.ndarray]:
        """Pieces whose top magnet a bar may take, and their centres, shape (K, 2).

        Those are the pieces of groups no robot holds (a piece of a carried group
        hangs from its carrier's bar and is out of other bars' reach). Taken again
        only when such a piece moved or a link changed since the last call.
        """
        key = (self._pose_version, self.bonds.version, self.n_pieces)
        if self._tops_cache is None or self._tops_cache[0] != key:
            free = np.nonzero(~self._carried)[0]
            self._tops_cache = (key, free, np.ascontiguousarray(self._ppose[free, :2]))
        return self._tops_cache[1], self._tops_cache[2]

    def _move_rigidly(self, pieces: set[int], robots: set[int], src: np.ndarray, dst: np.ndarray,
                      dyaw: float) -> None:  # fmt: skip
        """Turn bodies by ``dyaw`` about ``src`` and carry ``src`` to ``dst`` (the snap)."""
        c = self.client_id
        cs, sn = math.cos(dyaw), math.sin(dyaw)
        for kind, items in (("piece", pieces), ("robot", robots)):
            poses = self._ppose if kind == "piece" else self._rpose
            ids = self.piece_body_ids if kind == "piece" else self.robot_body_ids
            z0 = PIECE_Z if kind == "piece" else ROBOT_Z
            for k in sorted(items):
                dx, dy = poses[k, 0] - src[0], poses[k, 1] - src[1]
                poses[k] = (dst[0] + cs * dx - sn * dy, dst[1] + sn * dx + cs * dy,
                            _wrap(poses[k, 2] + dyaw))  # fmt: skip
                p.resetBasePositionAndOrientation(
                    ids[k],
                    [poses[k, 0], poses[k, 1], z0],
                    _yaw_quat(poses[k, 2]),
                    physicsClientId=c,
                )
                p.resetBaseVelocity(ids[k], (0, 0, 0), (0, 0, 0), physicsClientId=c)
                if kind == "robot":
                    self._vel_dirty[k] = True
        self._pose_version += 1

    def _lock_bar(self, r: int, q: int) -> None:
        group = self.bonds.group(q)
        if not self.bonds.carriers(group):
            tip = self.bar_tips(r)[0]
            self._move_rigidly(group, set(), self._ppose[q, :2].copy(), tip, 0.0)
        offset = _wrap(float(self._ppose[q, 2] - self._rpose[r, 2] - self._servo[r]))
        self.bonds.lock_bar(r, q, offset, float(self._servo[r]), ROBOT_Z, PIECE_Z)
        self._links_changed()

    def _lock_side(self, a: int, fa: str, b: int, fb: str) -> None:
        ga, gb = self.bonds.group(a), self.bonds.group(b)
        ca, cb = self.bonds.carriers(ga), self.bonds.carriers(gb)
        if len(ca) < len(cb):  # move the side that fewer robots hold
            a, fa, b, fb, gb, cb = b, fb, a, fa, ga, ca
        target = snap_pose(self._ppose[a], fa, fb)
        cur = self._ppose[b].copy()
        self._move_rigidly(gb, cb, cur[:2], target[:2], _wrap(float(target[2] - cur[2])))
        pa, pb = self._ppose[a], self._ppose[b]
        cs, sn = math.cos(pa[2]), math.sin(pa[2])
        dx, dy = pb[0] - pa[0], pb[1] - pa[1]
        rel = np.array([cs * dx + sn * dy, -sn * dx + cs * dy, _wrap(float(pb[2] - pa[2]))])
        self.bonds.lock_side(a, fa, b, fb, rel)
        self._links_changed()

    def _links_changed(self) -> None:
        self.bonds.refresh_filters()
        holding = np.zeros(self.n_robots, dtype=bool)
        holding[list(self.bonds.bar)] = True
        self._holding = holding
        carried = np.zeros(self.n_pieces, dtype=bool)
        carried[list(self.bonds.carried_pieces())] = True
        if len(self._carried) == len(carried):
            # floor friction: a part that no bar holds any more stops where it was put down
            # (and is watched until it rests: see _refresh_poses)
            c = self.client_id
            for q in np.nonzero(self._carried & ~carried)[0].tolist():
                p.resetBaseVelocity(self.piece_body_ids[q], (0, 0, 0), (0, 0, 0),
                                    physicsClientId=c)
                self._settling.add(q)
        self._carried = carried
        self._carried_list = np.nonzero(carried)[0].tolist()
        self._bar_cand = None

    # ---- contacts and life cycle -------------------------------------------
    def contacts(self) -> list[tuple[str, int, str, int]]:
        """Pairs of bodies in contact now: ``(kind_a, index_a, kind_b, index_b)``.

        Kinds are "robot", "piece" and "wall" (a wall segment index); each pair once.
        """
        names = {b: ("robot", i) for i, b in enumerate(self.robot_body_ids)}
        names.update({b: ("piece", i) for i, b in enumerate(self.piece_body_ids)})
        names.update({b: ("wall", i) for i, b in enumerate(self.wall_body_ids)})
        seen = set()
        for cp in p.getContactPoints(physicsClientId=self.client_id):
            a, b = names.get(cp[1]), names.get(cp[2])
            if a is None or b is None:
                continue
            seen.add(tuple(sorted([a, b])))
        return [(a[0], a[1], b[0], b[1]) for a, b in sorted(seen)]

    def close(self) -> None:
        """Disconnect the Bullet client (safe to repeat)."""
        if not self._closed:
            p.disconnect(physicsClientId=self.client_id)
            self._closed = True
