"""One 32 ms control step of the world: drive, Bullet step, pose cache, guards, magnets.

Kept apart from :mod:`physics.world` (building, commands, queries); :class:`StepMixin`
is the half of :class:`physics.world.World` that advances time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pybullet as p

from physics.arena import WALL_THICKNESS
from physics.errors import PhysicsError
from physics.magnets import bar_candidates, side_candidates
from physics.puzzle import FACE_AXES, PIECE_SIZE, PIECE_THICKNESS, snap_pose
from physics.robot import BODY_HEIGHT, SERVO_MAX_SPEED, wheel_twist

CONTROL_STEP = 0.032
"""The report's control step (s)."""
ROBOT_Z = BODY_HEIGHT / 2
"""Height of a robot's centre (m)."""
PIECE_Z = PIECE_THICKNESS / 2
"""Height of a piece's centre (m)."""
ESCAPE_DEPTH = WALL_THICKNESS / 2
"""A body centre this far beyond a wall's inner face has left the arena (m)."""
DRIFT_Z = 1e-3
"""Height drift (m) beyond which a body is put back on its plane."""
DRIFT_TILT = 1e-2
"""Tilt (rad) beyond which a body is put back upright."""

_FACE_POS = {f: np.array(a) * (PIECE_SIZE / 2) for f, a in FACE_AXES.items()}
_FACE_AXIS = {f: np.array(a) for f, a in FACE_AXES.items()}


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
        diff = self._servo_target - self._servo
        moving = np.nonzero(np.abs(diff) > 0.0)[0]
        if len(moving):
            lim = SERVO_MAX_SPEED * CONTROL_STEP
            self._servo[moving] += np.clip(diff[moving], -lim, lim)
            for r in moving.tolist():
                if r in self.bonds.bar:
                    self.bonds.turn_bar(r, float(self._servo[r]))
        v, w = wheel_twist(self._left, self._right)
        h = self._rpose[:, 2] + w * (CONTROL_STEP / 2)  # midpoint heading: arcs, not chords
        vx = (v * np.cos(h)).tolist()
        vy = (v * np.sin(h)).tolist()
        rv = p.resetBaseVelocity
        for body, a, b, om in zip(self.robot_body_ids, vx, vy, w.tolist(), strict=True):
            rv(body, (a, b, 0.0), (0.0, 0.0, om), physicsClientId=c)
        p.stepSimulation(physicsClientId=c)
        self._step += 1
        self._refresh_poses()
        self._magnet_checks(events)
        self.bonds.clear_ghosts(self._rpose[:, :2], self._ppose[:, :2])
        return events

    # ---- poses and guards ---------------------------------------------------
    def _fetch(self, ids: list[int], z0: float, kind: str) -> np.ndarray:
        c = self.client_id
        if not ids:
            return np.zeros((0, 3))
        gp = p.getBasePositionAndOrientation
        states = [gp(b, physicsClientId=c) for b in ids]
        pos = np.array([s[0] for s in states])
        q = np.array([s[1] for s in states])
        yaw = np.arctan2(
            2 * (q[:, 3] * q[:, 2] + q[:, 0] * q[:, 1]), 1 - 2 * (q[:, 1] ** 2 + q[:, 2] ** 2)
        )
        pose = np.column_stack([pos[:, 0], pos[:, 1], yaw])
        bad = ~(np.isfinite(pos).all(axis=1) & np.isfinite(q).all(axis=1))
        if bad.any():
            i = int(np.nonzero(bad)[0][0])
            raise PhysicsError(
                f"step {self._step}: {kind} {i} has a non-finite pose {pos[i].tolist()}"
            )
        out = self.arena.depth_outside(pose[:, :2]) > ESCAPE_DEPTH
        if out.any():
            i = int(np.nonzero(out)[0][0])
            raise PhysicsError(
                f"step {self._step}: {kind} {i} at ({pose[i, 0]:.3f}, {pose[i, 1]:.3f}) is outside "
                f"the arena (circumradius {self.arena.circumradius:.3f} m)"
            )
        drift = (np.abs(pos[:, 2] - z0) > DRIFT_Z) | (2 * np.hypot(q[:, 0], q[:, 1]) > DRIFT_TILT)
        for i in np.nonzero(drift)[0].tolist():
            p.resetBasePositionAndOrientation(
                ids[i], [pose[i, 0], pose[i, 1], z0], _yaw_quat(pose[i, 2]), physicsClientId=c
            )
            self.drift_corrections += 1
        return pose

    def _refresh_poses(self) -> None:
        self._rprev, self._pprev = self._rpose, self._ppose
        self._rpose = self._fetch(self.robot_body_ids, ROBOT_Z, "robot")
        self._ppose = self._fetch(self.piece_body_ids, PIECE_Z, "piece")
        if len(self._ppose):
            moved = (np.abs(self._ppose - self._pprev) > 0.0).any(axis=1) & ~self._carried
            c = self.client_id
            for i in np.nonzero(moved)[0].tolist():  # floor friction: a pushed piece stops
                p.resetBaseVelocity(self.piece_body_ids[i], (0, 0, 0), (0, 0, 0), physicsClientId=c)

    # ---- magnets ------------------------------------------------------------
    def _magnet_checks(self, events: StepEvents) -> None:
        bonds = self.bonds
        cand = [r for r in np.nonzero(self._armed)[0].tolist() if r not in bonds.bar]
        if cand and self.n_pieces:
            free_mask = np.ones(self.n_pieces, dtype=bool)
            free_mask[list(bonds.top)] = False
            free = np.nonzero(free_mask)[0]
            pairs = bar_candidates(self.bar_tips()[cand], self._ppose[free, :2], self._dist_tol)
            for i, j in pairs:
                r, q = cand[i], int(free[j])
                if r in bonds.bar or q in bonds.top:
                    continue
                self._lock_bar(r, q)
                events.locks.append(("bar", r, q))
        armed = [
            (q, f)
            for q, f in enumerate(self._outward)
            if f is not None and (q, f) not in bonds.side
        ]
        if len(armed) < 2:
            return
        idx = np.array([q for q, _ in armed])
        lpos = np.array([_FACE_POS[f] for _, f in armed])
        laxis = np.array([_FACE_AXIS[f] for _, f in armed])
        yaw = self._ppose[idx, 2]
        cs, sn = np.cos(yaw), np.sin(yaw)

        def rot(v: np.ndarray) -> np.ndarray:
            return np.stack([cs * v[:, 0] - sn * v[:, 1], sn * v[:, 0] + cs * v[:, 1]], axis=1)

        wpos = self._ppose[idx, :2] + rot(lpos)
        pairs = side_candidates(wpos, rot(laxis), self._dist_tol, self._axis_tol)
        for i, j in pairs:
            (a, fa), (b, fb) = armed[i], armed[j]
            if (a, fa) in bonds.side or (b, fb) in bonds.side or b in bonds.group(a):
                continue
            if not self.rule.compatible(a, fa, b, fb):
                continue
            self._lock_side(a, fa, b, fb)
            events.locks.append(("side", a, b))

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

    def _lock_bar(self, r: int, q: int) -> None:
        group = self.bonds.group(q)
        if not self.bonds.carriers(group):
            tip = self.bar_tips()[r]
            self._move_rigidly(group, set(), self._ppose[q, :2].copy(), tip, 0.0)
        offset = _wrap(float(self._ppose[q, 2] - self._rpose[r, 2] - self._servo[r]))
        self.bonds.lock_bar(r, q, offset, float(self._servo[r]))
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
        carried = np.zeros(self.n_pieces, dtype=bool)
        carried[list(self.bonds.carried_pieces())] = True
        self._carried = carried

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
