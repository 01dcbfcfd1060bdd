"""The PyBullet world the abm drives: robots, pieces, walls, magnets, one 32 ms step at a time.

Planar world (see docs/physics.md): no gravity, no ground; robots and pieces
stay at fixed heights. Each control step sets every robot's base velocity from
the differential-drive equations (a kinematic drive) and Bullet resolves the
contacts between robots, pieces and walls. Free pieces slide only while pushed
(quasi-static floor friction). Poses are fetched once per step and cached.
"""

from __future__ import annotations

import math

import numpy as np

from physics._kernels import clamp_wheels
from physics._quiet_pybullet import pybullet as p
from physics.arena import WALL_HEIGHT, WALL_THICKNESS, HexArena
from physics.bonds import BondBook, face_arrays
from physics.display import require_display
from physics.errors import PhysicsConfigError
from physics.ir import bullet_ir_distances, ir_distances
from physics.magnets import ConnectorRule, PuzzleConnectorRule
from physics.palette import ARENA_EDGE, ROBOT_STATE_COLOURS, rgba, species_colour
from physics.placement import place_discs
from physics.puzzle import PIECE_BOUND, PIECE_MASS, PIECE_SIZE, Puzzle, report_puzzle
from physics.radio_geometry import report_directions
from physics.robot import (
    BAR_LENGTH,
    BODY_MASS,
    BODY_RADIUS,
    MAX_WHEEL_SPEED,
    ir_noise_fraction,
    ir_raw,
)
from physics.scene import Scene
from physics.stepping import (
    CONTROL_STEP,
    PIECE_HALF,
    PIECE_Z,
    ROBOT_HALF,
    ROBOT_Z,
    StepMixin,
)

ROBOT_START_COLOUR = ROBOT_STATE_COLOURS["SEARCH_FOR_PIECE"]
"""A robot's colour in the GUI until its first state change (the report's first state)."""

GUI_SIZE_PX = 640
"""Side of the GUI window in pixels."""

_FLAT_INERTIA = 1e3
"""Inertia about the horizontal axes (kg m^2): contacts cannot tip bodies over."""


def wall_shape(client: int, length: float) -> int:
    """A wall segment: a static Bullet box.

    Bullet rounds a box's edges by its collision margin (5 mm here), so segments
    overlap by :data:`physics.arena.WALL_OVERLAP`: at a seam the ray meets the
    flat face of one segment first, and the inner faces stay exact for the IR.
    (Triangle-mesh walls would be exact too, but let squeezed pieces tunnel.)
    """
    return p.createCollisionShape(
        p.GEOM_BOX, halfExtents=[WALL_THICKNESS / 2, length / 2, WALL_HEIGHT / 2],
        physicsClientId=client,
    )  # fmt: skip


def _yaw_quat(yaw: float) -> list[float]:
    return [0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0)]


def _wrap(a: np.ndarray | float) -> np.ndarray | float:
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


_INDEX_TYPES = (int, np.integer)
"""What a robot or piece index may be (bool included, as ``int``)."""


class World(StepMixin):
    """One PyBullet world with its own client (DIRECT, or the GUI for a live view).

    Args:
        arena: the walled hexagon (default: ``HexArena()``).
        rng: the run's generator (IR noise, default placement).
        ir_noise: add the response table's Gaussian noise to IR readings.
        physics_substeps: Bullet steps per 32 ms control step (>= 1).
        connector_rule: decides which side-magnet pairs may lock (default: the
            puzzle's face pairs, :class:`physics.magnets.PuzzleConnectorRule`).
        puzzle: the pieces' types and side magnets (default: the report's).
        gui: open PyBullet's GUI (a window; needs a display) instead of DIRECT,
            with a top-down camera, pieces in their species colours and robots
            tinted by :meth:`tint_robot`. The physics is the same.

    Raises:
        PhysicsConfigError: for a non-positive or non-integer substep count.
    """

    def __init__(
        self,
        arena: HexArena | None = None,
        rng: np.random.Generator | None = None,
        ir_noise: bool = False,
        physics_substeps: int = 1,
        connector_rule: ConnectorRule | None = None,
        puzzle: Puzzle | None = None,
        gui: bool = False,
    ) -> None:
        if not isinstance(physics_substeps, int) or physics_substeps < 1:
            raise PhysicsConfigError(
                f"physics_substeps must be a positive integer, got {physics_substeps!r}"
            )
        self.arena = arena if arena is not None else HexArena()
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.ir_noise = bool(ir_noise)
        self.physics_substeps = physics_substeps
        self.puzzle = puzzle if puzzle is not None else report_puzzle()
        self._faces = self.puzzle.faces
        self.rule = (
            connector_rule
            if connector_rule is not None
            else PuzzleConnectorRule(self.piece_type, self.puzzle)
        )
        self._dist_tol = float(getattr(self.rule, "distance_tolerance", 0.02))
        self._axis_tol = float(getattr(self.rule, "axis_tolerance", 0.2))
        self.gui = bool(gui)
        if self.gui:
            require_display()  # without one PyBullet would exit the process
        self.client_id = (p.connect(p.GUI, options=f"--width={GUI_SIZE_PX} --height={GUI_SIZE_PX}")
                          if self.gui else p.connect(p.DIRECT))  # fmt: skip
        if self.client_id < 0:
            raise PhysicsConfigError("cannot open the PyBullet GUI; run without it")
        c = self.client_id
        if self.gui:
            for flag in (p.COV_ENABLE_GUI, p.COV_ENABLE_SHADOWS, p.COV_ENABLE_RGB_BUFFER_PREVIEW,
                         p.COV_ENABLE_DEPTH_BUFFER_PREVIEW,
                         p.COV_ENABLE_SEGMENTATION_MARK_PREVIEW):  # fmt: skip
                p.configureDebugVisualizer(flag, 0, physicsClientId=c)
            # draw once per stepSimulation, not once per API call (each call would wait for a frame)
            p.configureDebugVisualizer(p.COV_ENABLE_SINGLE_STEP_RENDERING, 1, physicsClientId=c)
            p.resetDebugVisualizerCamera(
                cameraDistance=2.2 * self.arena.circumradius, cameraYaw=0.0, cameraPitch=-89.9,
                cameraTargetPosition=[0.0, 0.0, 0.0], physicsClientId=c,
            )  # fmt: skip
        p.setGravity(0, 0, 0, physicsClientId=c)
        p.setPhysicsEngineParameter(
            fixedTimeStep=CONTROL_STEP, numSubSteps=physics_substeps,
            deterministicOverlappingPairs=1, numSolverIterations=50, physicsClientId=c,
        )  # fmt: skip
        self._robot_shape = p.createCollisionShape(
            p.GEOM_CYLINDER, radius=BODY_RADIUS, height=2 * ROBOT_HALF, physicsClientId=c
        )
        h = PIECE_SIZE / 2
        self._piece_shape = p.createCollisionShape(
            p.GEOM_BOX, halfExtents=[h, h, PIECE_HALF], physicsClientId=c
        )
        self._visual_kw = {
            self._robot_shape: {"shapeType": p.GEOM_CYLINDER, "radius": BODY_RADIUS,
                                "length": 2 * ROBOT_HALF},
            self._piece_shape: {"shapeType": p.GEOM_BOX, "halfExtents": [h, h, PIECE_HALF]},
        }  # fmt: skip
        self.wall_body_ids: list[int] = []
        for centre, yaw, length in self.arena.wall_segments():
            shape = wall_shape(c, length)
            visual = -1
            if self.gui:
                half = [WALL_THICKNESS / 2, length / 2, WALL_HEIGHT / 2]
                visual = p.createVisualShape(p.GEOM_BOX, halfExtents=half,
                                             rgbaColor=rgba(ARENA_EDGE), physicsClientId=c)
            self.wall_body_ids.append(
                p.createMultiBody(0, shape, visual, [centre[0], centre[1], 0.05], _yaw_quat(yaw),
                                  physicsClientId=c)
            )  # fmt: skip
        self.robot_body_ids: list[int] = []
        self.piece_body_ids: list[int] = []
        self._piece_of_body: dict[int, int] = {}
        self._robot_of_body: dict[int, int] = {}
        self._sent_vel = np.zeros((0, 3))
        self._vel_dirty = np.zeros(0, dtype=bool)
        self._types: list[str] = []
        self._rpose = np.zeros((0, 3))
        self._ppose = np.zeros((0, 3))
        self._rprev = np.zeros((0, 3))
        self._pprev = np.zeros((0, 3))
        self._left = np.zeros(0)
        self._right = np.zeros(0)
        self._servo = np.zeros(0)
        self._servo_target = np.zeros(0)
        self._servo_busy = False
        """Whether a servo may still be short of its target (set by a new target)."""
        self._armed = np.zeros(0, dtype=bool)
        self._holding = np.zeros(0, dtype=bool)
        self._outward: list[str | None] = []
        self._armed_faces: dict[int, str] = {}
        self._pose_version = 0
        self._tops_cache = None
        self.bonds = BondBook(c, self.robot_body_ids, self.piece_body_ids)
        self._carried = np.zeros(0, dtype=bool)
        self._carried_list: list[int] = []
        self._settling: set[int] = set()
        """Free pieces that moved in the last step: fetched again until they rest."""
        self._bar_cand: np.ndarray | None = None
        self._faces_version = 0
        self._armed_cache: tuple | None = None
        """``(key, armed, pieces, local origins, local axes)``: the armed side magnets."""
        self._pending_unlocks: list[tuple[str, int, int]] = []
        self._step = 0
        self._ir_cache: tuple[int, np.ndarray] | None = None
        self.drift_corrections = 0
        self._closed = False

    # ---- building -----------------------------------------------------------
    @property
    def n_robots(self) -> int:
        """Number of robots."""
        return len(self.robot_body_ids)

    @property
    def n_pieces(self) -> int:
        """Number of pieces."""
        return len(self.piece_body_ids)

    @property
    def step_count(self) -> int:
        """Control steps completed."""
        return self._step

    def _check_spot(self, what: str, x: float, y: float, heading: float, radius: float) -> None:
        vals = (x, y, heading)
        if not all(isinstance(v, int | float) and math.isfinite(v) for v in vals):
            raise PhysicsConfigError(f"{what} pose must be finite numbers, got {vals!r}")
        if self.arena.depth_outside(np.array([[x, y]]))[0] > -radius:
            raise PhysicsConfigError(
                f"{what} at ({x:.3f}, {y:.3f}) does not fit inside the arena "
                f"(circumradius {self.arena.circumradius:.3f} m)"
            )

    def _new_body(self, mass: float, shape: int, x: float, y: float, z: float, heading: float,
                  izz: float, colour: str = ROBOT_START_COLOUR) -> int:  # fmt: skip
        c = self.client_id
        visual = -1
        if self.gui:  # a visual shape of the collision shape's geometry, in the palette's colour
            kw = self._visual_kw[shape]
            visual = p.createVisualShape(rgbaColor=rgba(colour), physicsClientId=c, **kw)
        body = p.createMultiBody(mass, shape, visual, [x, y, z], _yaw_quat(heading),
                                 physicsClientId=c)  # fmt: skip
        p.changeDynamics(
            body, -1, linearDamping=0.0, angularDamping=0.0, restitution=0.0, lateralFriction=0.3,
            localInertiaDiagonal=[_FLAT_INERTIA, _FLAT_INERTIA, izz],
            activationState=p.ACTIVATION_STATE_DISABLE_SLEEPING, physicsClientId=c,
        )  # fmt: skip
        return body

    def add_robot(self, x: float, y: float, heading: float) -> int:
        """Add a Khepera III at (x, y) facing ``heading`` (rad); returns its index."""
        self._check_spot(f"robot {self.n_robots}", x, y, heading, BODY_RADIUS)
        izz = 0.5 * BODY_MASS * BODY_RADIUS**2
        body = self._new_body(BODY_MASS, self._robot_shape, x, y, ROBOT_Z, heading, izz)
        self.robot_body_ids.append(body)
        pose = np.array([[x, y, float(_wrap(heading))]])
        self._rpose = np.vstack([self._rpose, pose])
        self._rprev = np.vstack([self._rprev, pose])
        self._left = np.append(self._left, 0.0)
        self._right = np.append(self._right, 0.0)
        self._servo = np.append(self._servo, 0.0)
        self._servo_target = np.append(self._servo_target, 0.0)
        self._armed = np.append(self._armed, False)
        self._holding = np.append(self._holding, False)
        self._sent_vel = np.vstack([self._sent_vel, np.zeros((1, 3))])
        self._vel_dirty = np.append(self._vel_dirty, True)
        self._robot_of_body[body] = self.n_robots - 1
        self._ir_cache = None
        self._bar_cand = None
        return self.n_robots - 1

    def add_piece(self, piece_type: str, x: float, y: float, heading: float) -> int:
        """Add a piece of type "1".."4" at (x, y) with yaw ``heading``; returns its index."""
        if piece_type not in self._faces:
            raise PhysicsConfigError(
                f"unknown piece type {piece_type!r}; valid types are {', '.join(self._faces)}"
            )
        self._check_spot(f"piece {self.n_pieces}", x, y, heading, PIECE_BOUND)
        izz = PIECE_MASS * PIECE_SIZE**2 / 6
        body = self._new_body(PIECE_MASS, self._piece_shape, x, y, PIECE_Z, heading, izz,
                              species_colour(piece_type, self.puzzle.plan.species))  # fmt: skip
        self.piece_body_ids.append(body)
        self._piece_of_body[body] = self.n_pieces - 1
        self._types.append(piece_type)
        pose = np.array([[x, y, float(_wrap(heading))]])
        self._ppose = np.vstack([self._ppose, pose])
        self._pprev = np.vstack([self._pprev, pose])
        self._outward.append(None)
        self._carried = np.append(self._carried, False)
        return self.n_pieces - 1

    def place_random(
        self,
        n_robots: int,
        piece_types: list[str],
        rng: np.random.Generator | None = None,
        max_tries: int = 2000,
    ) -> tuple[list[int], list[int]]:
        """Add robots and pieces at random non-overlapping spots with random headings.

        Args:
            n_robots: robots to add.
            piece_types: the type of each piece to add.
            rng: generator to draw from (default: the world's).
            max_tries: candidate spots per body before giving up.

        Returns:
            ``(robot indices, piece indices)``.

        Raises:
            PhysicsConfigError: unknown piece type, negative count, or no room.
        """
        if not isinstance(n_robots, int) or n_robots < 0:
            raise PhysicsConfigError(f"n_robots must be a non-negative integer, got {n_robots!r}")
        for t in piece_types:
            if t not in self._faces:
                raise PhysicsConfigError(
                    f"unknown piece type {t!r}; valid types are {', '.join(self._faces)}"
                )
        rng = rng if rng is not None else self.rng
        radii = [BODY_RADIUS] * n_robots + [PIECE_BOUND] * len(piece_types)
        labels = [f"robot {i}" for i in range(n_robots)] + [
            f"piece {i} (type {t})" for i, t in enumerate(piece_types)
        ]
        existing = np.vstack([self._rpose[:, :2], self._ppose[:, :2]])
        ex_r = np.array([BODY_RADIUS] * self.n_robots + [PIECE_BOUND] * self.n_pieces)
        xy = place_discs(self.arena, radii, labels, rng, max_tries, existing, ex_r)
        headings = rng.uniform(-np.pi, np.pi, size=len(radii))
        robots = [self.add_robot(*xy[i], headings[i]) for i in range(n_robots)]
        pieces = [
            self.add_piece(t, *xy[n_robots + i], headings[n_robots + i])
            for i, t in enumerate(piece_types)
        ]
        return robots, pieces

    # ---- commands -----------------------------------------------------------
    def _robot(self, r: int) -> int:
        if type(r) is int and 0 <= r < self.n_robots:  # the common case, tested first
            return r
        if not (isinstance(r, _INDEX_TYPES) and 0 <= r < self.n_robots):
            raise PhysicsConfigError(f"robot index must be in 0..{self.n_robots - 1}, got {r!r}")
        return int(r)

    def _piece(self, q: int) -> int:
        if type(q) is int and 0 <= q < self.n_pieces:  # the common case, tested first
            return q
        if not (isinstance(q, _INDEX_TYPES) and 0 <= q < self.n_pieces):
            raise PhysicsConfigError(f"piece index must be in 0..{self.n_pieces - 1}, got {q!r}")
        return int(q)

    def set_wheel_speeds(self, left: np.ndarray, right: np.ndarray) -> None:
        """Set every robot's wheel speeds (rad/s, shape (R,)), clamped to +/-19.1."""
        left = np.asarray(left, dtype=float).reshape(-1)
        right = np.asarray(right, dtype=float).reshape(-1)
        if left.shape != (self.n_robots,) or right.shape != (self.n_robots,):
            raise PhysicsConfigError(
                f"wheel speeds need shape ({self.n_robots},), got {left.shape} and {right.shape}"
            )
        out_left, out_right = np.empty(self.n_robots), np.empty(self.n_robots)
        if not clamp_wheels(left, right, MAX_WHEEL_SPEED, out_left, out_right):
            raise PhysicsConfigError("wheel speeds must be finite")
        self._left, self._right = out_left, out_right

    def set_servo_target(self, r: int, angle: float) -> None:
        """Command robot r's servo to an absolute angle (rad; turns at most 3 rad/s)."""
        r = self._robot(r)
        if not math.isfinite(angle):
            raise PhysicsConfigError(f"servo angle must be finite, got {angle!r}")
        self._servo_target[r] = float(angle)
        self._servo_busy = True

    def servo_angle(self, r: int) -> float:
        """Robot r's current servo angle (rad)."""
        return float(self._servo[self._robot(r)])

    def set_bar_magnet(self, r: int, armed: bool) -> None:
        """Arm (lock when a top magnet is in position) or release robot r's bar magnet.

        Releasing takes effect at once and is safe to repeat.
        """
        r = self._robot(r)
        self._armed[r] = bool(armed)
        self._bar_cand = None
        if not armed:
            q = self.bonds.unlock_bar(r)
            if q is not None:
                self._pending_unlocks.append(("bar", r, q))
                self._links_changed()

    def bar_magnet_locked(self, r: int) -> bool:
        """Whether robot r's bar magnet holds a piece."""
        return self._robot(r) in self.bonds.bar

    def bar_piece(self, r: int) -> int | None:
        """The piece robot r holds, or None."""
        link = self.bonds.bar.get(self._robot(r))
        return None if link is None else link.piece

    def set_outward_face(self, q: int, face: str | None) -> None:
        """Arm side magnet ``face`` of piece q (autoLock), or none with ``None``."""
        q = self._piece(q)
        if face is not None and face not in self._faces[self._types[q]]:
            raise PhysicsConfigError(
                f"piece {q} (type {self._types[q]}) has no side magnet {face!r}; "
                f"its faces are {', '.join(self._faces[self._types[q]])}"
            )
        self._outward[q] = face
        self._faces_version += 1
        if face is None:
            self._armed_faces.pop(q, None)
        else:
            self._armed_faces[q] = face

    def outward_face(self, q: int) -> str | None:
        """The armed side magnet of piece q, or None."""
        return self._outward[self._piece(q)]

    def unlock_side(self, q: int) -> None:
        """Release every side link of piece q (safe to repeat).

        The armed faces stay armed, but a released pair of magnets cannot lock
        again until it has been out of position once (moved apart beyond the
        distance tolerance or turned beyond the axis tolerance), so an unlock is
        not undone by the next step's check.
        """
        q = self._piece(q)
        released = self.bonds.unlock_side(q)
        for a, b in released:
            self._pending_unlocks.append(("side", a, b))
        if released:
            self._links_changed()

    def unlock_link(self, q: int, face: str) -> None:
        """Release only the side link at ``face`` of piece q (safe to repeat).

        Like :meth:`unlock_side` for one magnet: the released pair is refractory
        until out of position, and the unlock is reported by the next step.
        """
        q = self._piece(q)
        released = self.bonds.unlock_face(q, face)
        for a, b in released:
            self._pending_unlocks.append(("side", a, b))
        if released:
            self._links_changed()

    def snap_side(self, a: int, fa: str, b: int, fb: str) -> None:
        """Lock face ``fb`` of piece b to face ``fa`` of piece a now, snapping them together.

        The group held by fewer robots is moved rigidly (with its carriers) so the
        two faces coincide with opposed axes, as a magnet lock with Webots' snap
        does. No lock event is reported: the caller decided this bond.

        Raises:
            PhysicsConfigError: an unknown piece, a face the piece does not have,
                or a face that is already locked.
        """
        a, b = self._piece(a), self._piece(b)
        for q, f in ((a, fa), (b, fb)):
            if f not in self._faces[self._types[q]]:
                raise PhysicsConfigError(
                    f"piece {q} (type {self._types[q]}) has no face {f!r}; "
                    f"valid: {list(self._faces[self._types[q]])}"
                )
            if (q, f) in self.bonds.side:
                raise PhysicsConfigError(f"face {f!r} of piece {q} is already locked")
        self._lock_side(a, fa, b, fb)

    def side_locked(self, q: int) -> bool:
        """Whether piece q's armed side magnet is locked (any side link if none is armed)."""
        q = self._piece(q)
        face = self._outward[q]
        if face is None:
            return any(k[0] == q for k in self.bonds.side)
        return (q, face) in self.bonds.side

    def side_links(self, q: int) -> dict[str, tuple[int, str]]:
        """Piece q's locked side magnets: face -> (other piece, other face)."""
        q = self._piece(q)
        return {f: (ln.other, ln.other_face) for (a, f), ln in self.bonds.side.items() if a == q}

    def top_locked(self, q: int) -> bool:
        """Whether a bar magnet holds piece q's top magnet."""
        return self._piece(q) in self.bonds.top

    def carrier(self, q: int) -> int | None:
        """The robot holding piece q's top magnet, or None."""
        return self.bonds.top.get(self._piece(q))

    def piece_type(self, q: int) -> str:
        """Base type of piece q."""
        return self._types[q]

    def groups(self) -> list[frozenset[int]]:
        """Pieces joined by side locks: every group, singletons included."""
        return self.bonds.groups(self.n_pieces)

    def group_of(self, q: int) -> frozenset[int]:
        """The group of piece q."""
        return frozenset(self.bonds.group(self._piece(q)))

    # ---- queries ------------------------------------------------------------
    def robot_poses(self) -> np.ndarray:
        """Robot poses (x, y, heading), shape (R, 3), as of the last step (a copy)."""
        return self._rpose.copy()

    def piece_poses(self) -> np.ndarray:
        """Piece poses (x, y, yaw), shape (P, 3), as of the last step (a copy)."""
        return self._ppose.copy()

    def pose_cache_error(self) -> tuple[float, int]:
        """Largest distance (m) between a piece's cached pose and Bullet's, and that piece.

        The step loop fetches from Bullet only the bodies that can have moved
        (:meth:`_refresh_poses`); this reads every piece, for checks (the
        simulation's ``strict_invariants``), not for the step loop. ``(0.0, -1)``
        without pieces.
        """
        c = self.client_id
        gp = p.getBasePositionAndOrientation
        worst, which = 0.0, -1
        for q, (body, (x, y, _h)) in enumerate(zip(self.piece_body_ids, self._ppose.tolist(),
                                                    strict=True)):
            bx, by, _bz = gp(body, physicsClientId=c)[0]
            d = math.hypot(bx - x, by - y)
            if d > worst:
                worst, which = d, q
        return worst, which

    def robot_velocities(self) -> np.ndarray:
        """Robot (vx, vy, omega) over the last step, from the cached poses, shape (R, 3)."""
        d = self._rpose - self._rprev
        d[:, 2] = _wrap(d[:, 2])
        return d / CONTROL_STEP

    def piece_velocities(self) -> np.ndarray:
        """Piece (vx, vy, omega) over the last step, shape (P, 3)."""
        d = self._ppose - self._pprev
        d[:, 2] = _wrap(d[:, 2])
        return d / CONTROL_STEP

    def bar_tips(self, robot: int | None = None) -> np.ndarray:
        """World positions of the bar magnets, shape (R, 2); of one robot's, shape (1, 2)."""
        if robot is None:
            pose = self._rpose
        else:
            r = self._robot(robot)
            pose = self._rpose[r : r + 1]
        h = pose[:, 2]
        return pose[:, :2] + BAR_LENGTH * np.stack([np.cos(h), np.sin(h)], axis=1)

    def ir_distances(self) -> np.ndarray:
        """Distance along each IR ray to the first obstacle (m, inf if none), shape (R, 9)."""
        return ir_distances(self._rpose, self.arena)

    def ir_distances_bullet(self) -> np.ndarray:
        """The same by Bullet's ``rayTestBatch`` (reference for tests; slow)."""
        return bullet_ir_distances(self.client_id, self.robot_body_ids, self._rpose)

    def read_ir(self) -> np.ndarray:
        """Raw IR values per docs/domain_notes.md section 1, shape (R, 9); noisy if ``ir_noise``.

        Computed once per step (the noise too): repeated calls in a step agree.
        """
        if self._ir_cache is not None and self._ir_cache[0] == self._step:
            return self._ir_cache[1].copy()
        dist = self.ir_distances()
        raw = ir_raw(dist)
        if self.ir_noise:
            sigma = ir_noise_fraction(dist) * raw
            raw = np.maximum(raw + sigma * self.rng.standard_normal(raw.shape), 0.0)
        self._ir_cache = (self._step, raw)
        return raw.copy()

    def robot_direction_to(self, r: int, points: np.ndarray) -> np.ndarray:
        """Unit directions (K, 3) from robot r to points (K, 2) in its report frame.

        x right, y up (0 here), z behind: a point dead ahead reads (0, 0, -1).
        """
        r = self._robot(r)
        pose = self._rpose[r]
        return report_directions(pose[:2], pose[2], np.asarray(points, dtype=float).reshape(-1, 2))

    def piece_forward(self, q: int, face: str | None = None) -> float:
        """World angle of the -z axis of piece q's report frame: its outward face's axis.

        The face is ``face``, else the armed face, else the type's carried outward face.
        """
        q = self._piece(q)
        face = face or self._outward[q] or self.puzzle.default_outward_face(self._types[q])
        _, axis = face_arrays([face])
        return float(self._ppose[q, 2] + math.atan2(axis[0, 1], axis[0, 0]))

    def piece_direction_to(self, q: int, points: np.ndarray, face: str | None = None) -> np.ndarray:
        """Unit directions (K, 3) from piece q to points in its report frame.

        The frame is the robot's with forward (-z) along the outward face's axis,
        so an emitter straight behind that face (the carrying robot once the piece
        is turned right) reads z = +1, and atan2(x, z) is the turn it still needs.
        See docs/puzzle.md.
        """
        pose = self._ppose[self._piece(q)]
        fwd = self.piece_forward(q, face)
        return report_directions(pose[:2], fwd, np.asarray(points, dtype=float).reshape(-1, 2))

    def scene(self) -> Scene:
        """What a top-down picture shows now (poses, magnets, bonds), as plain arrays.

        Draw it with :func:`physics.render.render_scene`; the abm adds robot
        states, assembly species and the time with ``dataclasses.replace``.
        """
        bar_piece = np.full(self.n_robots, -1, dtype=np.int64)
        for r, link in self.bonds.bar.items():
            bar_piece[r] = link.piece
        links = tuple(
            sorted((a, f, ln.other, ln.other_face)
                   for (a, f), ln in self.bonds.side.items() if a < ln.other)
        )  # fmt: skip
        return Scene(
            arena_corners=self.arena.corners,
            robot_poses=self._rpose.copy(),
            bar_armed=self._armed.copy(),
            bar_piece=bar_piece,
            piece_types=tuple(self._types),
            piece_poses=self._ppose.copy(),
            armed_faces=tuple(self._outward),
            piece_faces=tuple(self._faces[t] for t in self._types),
            side_links=links,
        )

    def tint_robot(self, r: int, colour: str) -> None:
        """Colour robot r's body in the GUI view (``"#RRGGBB"``; no-op without a GUI)."""
        if self.gui:
            p.changeVisualShape(self.robot_body_ids[self._robot(r)], -1,
                                rgbaColor=rgba(colour), physicsClientId=self.client_id)  # fmt: skip

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
