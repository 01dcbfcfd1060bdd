"""Stochastic self-assembly, the simulation's side.

The controllers' side is :mod:`abm.controllers.stochastic` (robots pick up
pieces as planned robots do and wander with what they carry; they never
pair). This module decides, each control step, from the physics:

- **Bonds by collision.** Two assemblies carried by robots that wander with
  them (``SEARCH_FOR_ROBOT``) touch in Bullet (``World.contacts``: any piece
  of one against any piece of the other) and the plan has a bond between
  their species: one draw ``StochasticStrategy.draw_bond`` per encounter
  (a contact that starts; a contact that lasts several steps is one
  encounter). On success the releasing robot's bar lets go, the magnets
  snap its assembly onto the keeper's at the bond's faces
  (``physics.puzzle.Puzzle``: the plan's configuration) and the
  controllers are told (``bonded``, ``joined``): the robot carrying 2, 3 or
  5 releases, the one carrying 1, 4 or 6 carries the product on, both
  release a final product (report 3.1.9). On failure they part. A bond
  whose snapped assembly would not lie inside the arena, or would land on a
  third robot, is not drawn while that lasts.
- **Detachment per step.** Every step each breakable assembly (a
  non-final one; a final one too with ``release_final = false``) breaks by
  the reverse of the bond that made it with probability
  ``q = detach_rate * 0.032`` (one array draw, ``draw_detach``): the
  first-order reaction ``p -> a + b`` at rate ``detach_rate`` of
  ``reactions.builders.stochastic_network``. The part under a robot's bar
  stays with it; the other falls and its handle piece turns FREE, so robots
  pick it up again. Logged as ``unbond`` with the plan bond it reverses
  (``reactants = 5+6``, ``product = 7``: 7 splits into 5 and 6).
- **Completed assemblies** are released and leave circulation (they never
  break and are never picked up) unless ``release_final = false``.

Side magnets never lock by themselves in this strategy (the world's
connector rule refuses every pair): every bond is a draw. Draws come from
the run's agent generator (``Simulation.agent_rng``) in a fixed order:
detachments, then encounters sorted by piece index.

Parameters (scenario keys ``bond_prob``, ``detach_rate``,
``release_final``) map one to one onto ``stochastic_network``'s
``bond_probability`` and ``detachment_rate``: see :func:`network_parameters`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from scipy.spatial import cKDTree

from abm.controllers.states import RobotState
from abm.mechanisms.magnet_ops import release_bar, reverse_link, rouse, snap_side, split_assembly
from physics.magnets import ConnectorRule
from physics.puzzle import PIECE_BOUND, PIECE_SIZE, snap_pose
from physics.robot import BODY_RADIUS

NEAR_M = 2 * PIECE_BOUND + 0.01
"""Pieces whose centres are farther apart than this (m) cannot be in contact."""
ROBOT_CLEARANCE = BODY_RADIUS + PIECE_SIZE / 2
"""A snapped piece closer than this to a third robot's centre (m) would land on it."""


class NoAutoLock(ConnectorRule):
    """Connector rule of the stochastic strategy: side magnets never lock by themselves."""

    def compatible(self, piece_a: int, face_a: str, piece_b: int, face_b: str) -> bool:
        """Always False: bonds are drawn by :class:`StochasticAssembly`."""
        return False


def strategy_params(scenario) -> dict:
    """The scenario's stochastic parameters as ``StochasticStrategy`` keywords (validated).

    Raises:
        ScenarioError: a probability outside [0, 1], a negative rate, or an
            unknown / missing bond name in a table.
    """
    params: dict = {"release_final": scenario.release_final}
    if scenario.bond_prob is not None:
        params["bond_prob"] = _table(scenario.bond_prob)
    if scenario.detach_rate is not None:
        params["detach_rate"] = _table(scenario.detach_rate)
    from abm.controllers.stochastic import StochasticStrategy

    StochasticStrategy(scenario.puzzle, **params)
    return params


def _table(v):
    if isinstance(v, Mapping):
        return {str(k): x for k, x in v.items()}
    return v


def network_parameters(scenario) -> dict[str, dict[str, float]]:
    """``bond_probability`` and ``detachment_rate`` tables for ``stochastic_network``.

    ``reactions.builders.stochastic_network(plan, counts, encounter_rate=k,
    **network_parameters(scenario))`` is the reaction network the scenario's
    simulation plays; an optimiser's tables go the other way unchanged
    (scenario keys ``bond_prob`` and ``detach_rate``).
    """
    from abm.controllers.stochastic import StochasticStrategy

    return StochasticStrategy(scenario.puzzle, **strategy_params(scenario)).network_parameters()


class StochasticAssembly:
    """Collision bonding and per-step detachment for one :class:`~abm.engine.simulation.Simulation`.

    Args:
        sim: The simulation (stochastic strategy).
    """

    def __init__(self, sim) -> None:
        self.sim = sim
        self.world = sim.world
        self.book = sim.book
        self.plan = sim.plan
        self.strategy = sim.robots[0].strategy if sim.robots else None
        self.rng = sim.agent_rng
        self.world.rule = NoAutoLock()
        self._finals = frozenset(self.plan.finals)
        self._groups_key = None
        self._breakable: list = []
        self._bonds: list = []
        self._drawn: set = set()
        self._carried_cache = None
        self._carried_arrays = None
        species = self.plan.species
        self._species_index = {sp: i for i, sp in enumerate(species)}
        self._bondable = np.array(
            [[self.plan.bond_for(a, b) is not None for b in species] for a in species]
        )
        self._q = np.zeros(0)
        self._locks: list[tuple[str, int, int]] = []
        self._rows: list[tuple] = []
        self.encounters = 0
        self.bonds_formed = 0
        self.unbonds = 0

    @classmethod
    def attach(cls, sim) -> StochasticAssembly | None:
        """The hook for a stochastic run, None for any other strategy."""
        return cls(sim) if sim.strategy.bonds_on_contact else None

    # -- hooks -------------------------------------------------------------
    def before_step(self, k: int, now: int) -> None:
        """Detachments, then encounters (from the contacts the last step left)."""
        split = self._detach(k)
        self._encounters(k, split)

    def after_world(self, k: int, now: int, events) -> None:
        """Report this step's snap locks ahead of the world's own events."""
        if self._locks:
            events.locks[:0] = self._locks
            self._locks = []

    def after_events(self, k: int, now: int) -> None:
        """Log this step's unbonds (after the step's locks, unlocks and bonds)."""
        rec = self.sim.recorder
        for piece, reactants, product in self._rows:
            rec.event(now, "unbond", piece=piece, reactants=reactants, product=product)
        self._rows = []

    def summary(self) -> dict:
        """Counters for ``summary.json``."""
        return {
            "encounters": self.encounters,
            "bonds_drawn_ok": self.bonds_formed,
            "unbonds": self.unbonds,
        }

    # -- detachment --------------------------------------------------------
    def _breakable_groups(self) -> tuple[list, list]:
        book = self.book
        if self._groups_key is not book.group_of:
            self._groups_key = book.group_of
            keep_finals = not self.strategy.release_final
            seen, groups, bonds = set(), [], []
            for g in book.group_of:
                if len(g) < 2 or g in seen:
                    continue
                seen.add(g)
                s = book.species_of[min(g)]
                if s in self._finals and not keep_finals:
                    continue
                bond = self.plan.bond_producing(s)
                if bond is not None:
                    groups.append(g)
                    bonds.append(bond)
            order = sorted(range(len(groups)), key=lambda i: min(groups[i]))
            self._breakable = [groups[i] for i in order]
            self._bonds = [bonds[i] for i in order]
            self._q = np.array([self.strategy.detach_probability(b) for b in self._bonds])
        return self._breakable, self._bonds

    def _detach(self, k: int) -> set[int]:
        groups, _bonds = self._breakable_groups()
        if not groups:
            return set()
        hit = self.rng.random(len(self._q)) < self._q  # = strategy.draw_detach(bonds, rng)
        if not hit.any():
            return set()
        touched: set[int] = set()
        for i in np.flatnonzero(hit).tolist():
            g = groups[i]
            split = reverse_link(self.world, self.book, self.plan, g)
            if split is None:
                continue
            split_assembly(self.sim, k, split, tell_controllers=True)
            touched |= g
            self.unbonds += 1
            self._rows.append((min(g), split.product_label, split.species))
        return touched

    # -- bonding -----------------------------------------------------------
    def _carriers(self, skip: set[int]) -> dict[int, int]:
        """Piece -> robot for every piece of an assembly a wandering robot carries.

        Cached: it changes only with the groups, the bar holdings, the
        robots' states and breakdowns.
        """
        sim, book = self.sim, self.book
        broken = sim.broken_robots
        key = (
            book.group_of,
            tuple(book.held.items()),
            tuple([c.state for c in sim.robots]),
            len(broken),
            tuple(sorted(skip)),
        )
        cached = self._carried_cache
        if cached is not None and cached[0][0] is key[0] and cached[0][1:] == key[1:]:
            return cached[1]
        out: dict[int, int] = {}
        for r, p in book.held.items():
            if r in broken or p in skip:
                continue
            ctrl = sim.robots[r]
            if ctrl.state is not RobotState.SEARCH_FOR_ROBOT:
                continue
            if ctrl.carried_type != book.species_of[p]:
                continue
            for q in book.group_of[p]:
                out[q] = r
        self._carried_cache = (key, out)
        index = self._species_index
        self._carried_arrays = (
            np.fromiter(out, dtype=np.int64, count=len(out)),
            np.fromiter(out.values(), dtype=np.int64, count=len(out)),
            np.array([index[book.species_of[q]] for q in out], dtype=np.int64),
        )
        return out

    def _near(self, carried: dict[int, int]) -> bool:
        """Whether two pieces of different carriers, with a bond between them, are close.

        Bounding circles within :data:`NEAR_M`: a cheap test on the cached
        poses that spares the Bullet contact query on most steps.
        """
        pieces, robot, species = self._carried_arrays
        xy = self.world.piece_poses()[pieces, :2]
        pairs = cKDTree(xy).query_pairs(NEAR_M, output_type="ndarray")
        if len(pairs) == 0:
            return False
        i, j = pairs[:, 0], pairs[:, 1]
        return bool((self._bondable[species[i], species[j]] & (robot[i] != robot[j])).any())

    def _encounters(self, k: int, skip: set[int]) -> None:
        carried = self._carriers(skip)
        if len(set(carried.values())) < 2 or not self._near(carried):
            self._drawn.clear()
            return
        book = self.book
        touching: dict[frozenset, tuple[int, int]] = {}
        for ka, a, kb, b in self.world.contacts():
            if ka != "piece" or kb != "piece":
                continue
            ra, rb = carried.get(a), carried.get(b)
            if ra is None or rb is None or ra == rb:
                continue
            key = frozenset((book.group_of[a], book.group_of[b]))
            if key not in touching:
                touching[key] = (min(a, b), max(a, b))
        self._drawn &= touching.keys()
        used: set[int] = set()
        for key, (a, b) in sorted(touching.items(), key=lambda kv: kv[1]):
            if key in self._drawn:
                continue
            ra, rb = carried[a], carried[b]
            if ra in used or rb in used:
                continue
            bond = self.plan.bond_for(book.species_of[a], book.species_of[b])
            if bond is None:
                self._drawn.add(key)
                continue
            move = self._bond_move(bond, ra, rb)
            if move is None:
                continue  # no room to snap: not drawn while that lasts
            self._drawn.add(key)
            self.encounters += 1
            if not self.strategy.draw_bond(bond, self.rng):
                continue
            self._bond(k, bond, move)
            used |= {ra, rb}

    def _bond_move(self, bond, ra: int, rb: int):
        """``(keeper, mover, (a, fa, b, fb))`` for a bond between robots' loads, or None.

        The mover's assembly is released and snapped onto the keeper's: the
        robot that detaches (report 3.1.9) is the mover; for a final product
        (both detach) the smaller assembly moves (ties: the higher robot id).
        """
        book, strategy = self.book, self.strategy
        sa = book.species_of[book.held[ra]]
        sb = book.species_of[book.held[rb]]
        if bond.product in self._finals:
            size_a, size_b = self.plan.size(sa), self.plan.size(sb)
            keeper, mover = (ra, rb) if (size_a, rb) > (size_b, ra) else (rb, ra)
        elif strategy.keeps_product(sa, bond):
            keeper, mover = ra, rb
        else:
            keeper, mover = rb, ra
        faces = self._faces(bond, keeper, mover)
        if faces is None or not self._fits(keeper, mover, faces):
            return None
        return keeper, mover, faces

    def _faces(self, bond, keeper: int, mover: int):
        book, world = self.book, self.world
        pair = self.world.puzzle.bond_geometry(bond).faces()
        gk = book.group_of[book.held[keeper]]
        gm = book.group_of[book.held[mover]]
        sk = book.species_of[book.held[keeper]]
        order = (0, 1) if sk == bond.reactants[0] else (1, 0)
        (tk, fk), (tm, fm) = pair[order[0]], pair[order[1]]
        a = _free_face(world, book, gk, tk, fk)
        b = _free_face(world, book, gm, tm, fm)
        if a is None or b is None:
            return None
        return a, fk, b, fm

    def _fits(self, keeper: int, mover: int, faces) -> bool:
        """The mover's assembly, snapped, lies inside the arena and off third robots."""
        a, fa, b, fb = faces
        world, book = self.world, self.book
        poses = world.piece_poses()
        target = snap_pose(poses[a], fa, fb)
        members = sorted(book.group_of[b])
        dyaw = target[2] - poses[b, 2]
        c, s = math.cos(dyaw), math.sin(dyaw)
        d = poses[members, :2] - poses[b, :2]
        xy = target[:2] + np.stack([c * d[:, 0] - s * d[:, 1], s * d[:, 0] + c * d[:, 1]], axis=1)
        if (world.arena.depth_outside(xy) > -PIECE_BOUND).any():
            return False
        robots = world.robot_poses()[:, :2]
        others = np.ones(len(robots), dtype=bool)
        others[[keeper, mover]] = False
        if others.any():
            gap = np.linalg.norm(robots[others][:, None, :] - xy[None, :, :], axis=2)
            if (gap < ROBOT_CLEARANCE).any():
                return False
        return True

    def _bond(self, k: int, bond, move) -> None:
        keeper, mover, (a, fa, b, fb) = move
        sim, book = self.sim, self.book
        release_bar(sim, mover)
        snap_side(self.world, a, fa, b, fb)
        self._locks.append(("side", a, b))
        sim.robots[keeper].bonded(k, bond, mover, keeps=True)
        sim.robots[mover].bonded(k, bond, keeper, keeps=False)
        members = book.group_of[a] | book.group_of[b]
        for q in sorted(members):
            sim.pieces.ctrls[q].joined(k, bond.product)
        rouse(sim, members)
        self.bonds_formed += 1


def _free_face(world, book, group, piece_type: str, face: str) -> int | None:
    """The piece of ``group`` of ``piece_type`` whose side magnet ``face`` is free."""
    for p in sorted(group):
        if book.piece_types[p] == piece_type and face not in world.side_links(p):
            return p
    return None
