"""The puzzle: an assembly plan with its geometry, the one object every package reads.

:class:`Puzzle` is built from an :class:`~reactions.plan.AssemblyPlan`. Every
base piece is a square of side :data:`PIECE_SIZE` with its top magnet at the
centre and side magnets at the centres of the faces that bond. Faces are named
by compass direction in the piece frame (x forward, y left): ``E`` (+x),
``N`` (+y), ``W`` (-x), ``S`` (-y).

Each final product is a grid of base pieces: the plan's ``[layout]`` grid, or
without one a chain along x (each bond puts the first reactant's chain west
of the second's: the first reactant's east end joins the second's west end).
From the grids the puzzle derives, for every bond (docs/puzzle.md):

- the two side faces that join (the first adjacent pair of cells in row-major
  order between the two reactants' parts of the grid);
- the keeper, the reactant whose robot carries the product on: the robot
  whose held top magnet lies on the line of the product's next bonding face
  (two robots aligned on each other's emitters then meet face to face); where
  both qualify the one holding the piece farther behind the face (the report's
  robots carrying 1, 4 and 6), where neither qualifies the one with the
  smaller lateral offset; remaining ties go to the first reactant;
- the servo turn the keeper gives the product so that its next face points
  forward, and for every carried species the turn that aims it at each
  partner (the report's pi turn of piece 2 before it meets a 7);
- the lateral offset of each carried species' bonding face from its robot's
  bar line, which the pairing robots allow for when they align.

A plan the robots cannot assemble is refused with a one-line
:class:`PuzzleError` naming the bond and why.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache
from types import MappingProxyType

import numpy as np

from physics.errors import PhysicsConfigError
from reactions.plan import EMPTY_CELL, AssemblyPlan, Bond, report_plan

PIECE_SIZE = 0.05
"""Side of a square piece (m)."""
PIECE_THICKNESS = 0.015
"""Piece thickness (m): below the IR plane (0.027 m), so IR rays pass over pieces."""
PIECE_MASS = 0.1
"""Piece mass (kg).

In the planar world mass matters only in contacts (there is no moment about
the bar, the report's reason for very light pieces). At 0.02 kg, a robot
driving its held piece into a wall squeezed it up to 4.7 cm deep: Bullet's
sequential-impulse solver converges slowly at a robot:piece mass ratio of 35.
At 0.1 kg (ratio 7) the squeeze stays under 6 mm.
"""
PIECE_BOUND = PIECE_SIZE / math.sqrt(2.0)
"""Radius of the circle around a piece (m)."""

FACE_NAMES = ("E", "N", "W", "S")
"""Face names in quarter turns from +x (counter-clockwise)."""
FACE_QUARTER = {f: i for i, f in enumerate(FACE_NAMES)}
FACE_AXES = {f: (round(math.cos(i * math.pi / 2)), round(math.sin(i * math.pi / 2)))
             for i, f in enumerate(FACE_NAMES)}  # fmt: skip
"""Outward axis of each face in the piece frame."""

MAX_PAIR_OFFSET = 0.12
"""Largest lateral offset (m) of a bonding face from its robot's bar line that
pairing robots can allow for (the aligning robot must stay farther from its
partner than the combined offset; the radio reaches 0.40 m)."""

_STEP = {0: (1, 0), 1: (0, 1), 2: (-1, 0), 3: (0, -1)}


class PuzzleError(PhysicsConfigError):
    """A plan the robots cannot assemble (one line, naming the bond and why)."""


@dataclass(frozen=True)
class Cell:
    """One base piece of a species, in the species frame.

    Attributes:
        type: Base type.
        col, row: Grid position (x = col, y = row, in piece sizes).
        turn: Quarter turns (counter-clockwise) of the piece frame.
    """

    type: str
    col: int
    row: int
    turn: int

    def world_face(self, face: str) -> int:
        """Direction (quarter turns) in the species frame of the piece face ``face``."""
        return (FACE_QUARTER[face] + self.turn) % 4

    def local_face(self, quarter: int) -> str:
        """The piece face that points in direction ``quarter`` of the species frame."""
        return FACE_NAMES[(quarter - self.turn) % 4]


@dataclass(frozen=True)
class Side:
    """One reactant's side of a bond.

    Attributes:
        species: The reactant.
        cell: Index (in the reactant's cells) of the piece whose face bonds.
        face: That piece's face.
        offset: Lateral offset (m, left of the bar positive) of the face from the
            bar line of a robot carrying the reactant aimed at this bond.
        turn: Servo turn (rad) from the reactant's carried orientation (aimed
            at its first consuming bond) to this bond's.
    """

    species: str
    cell: int
    face: str
    offset: float
    turn: float


@dataclass(frozen=True)
class BondGeometry:
    """What the puzzle derives for one bond.

    Attributes:
        bond: The plan's bond.
        sides: The two reactants' sides, in the bond's order.
        keeper: Index (0 or 1) of the reactant whose robot keeps the product;
            None for a final product (both robots detach).
        turn: Servo turn (rad) the keeper gives the new product.
        maps: For each side, reactant cell index -> product cell index.
    """

    bond: Bond
    sides: tuple[Side, Side]
    keeper: int | None
    turn: float
    maps: tuple[tuple[int, ...], tuple[int, ...]]

    @property
    def name(self) -> str:
        """The bond's name, e.g. ``"1+2->5"``."""
        return self.bond.name

    def faces(self) -> tuple[tuple[str, str], tuple[str, str]]:
        """The two (piece type, face) side magnets that join."""
        return ((self.types[0], self.sides[0].face), (self.types[1], self.sides[1].face))

    types: tuple[str, str] = ("", "")


class Puzzle:
    """An assembly plan with its geometry (module docstring).

    Args:
        plan: The validated plan (its ``layout`` grids are used).

    Raises:
        PuzzleError: a plan the robots cannot assemble.

    Attributes:
        plan: The plan.
        cells: Species -> its cells in its own frame.
        held: Species -> index of the cell whose top magnet its robot holds
            (None for final products).
        faces: Base type -> the faces that carry a side magnet.
        bonds: Bond name -> :class:`BondGeometry`.
    """

    def __init__(self, plan: AssemblyPlan) -> None:
        self.plan = plan
        self._outward: dict[tuple[str, str | None, int], str] = {}
        for s in plan.species:
            used = plan.consumers(s)
            if len(used) > 1 and s not in plan.base_species:
                raise PuzzleError(
                    f"product {s!r} is consumed by {len(used)} bonds "
                    f"({', '.join(b.name for b in used)}); valid: one consuming bond per "
                    f"product (its pieces arm the faces of that bond)"
                )
        cells = _derive_cells(plan)
        self._bond_pairs: dict[str, tuple[tuple[int, int], tuple[int, int]]] = {}
        self._maps: dict[str, tuple[tuple[int, ...], tuple[int, ...]]] = {}
        for bond in plan.bonds:
            self._maps[bond.name], self._bond_pairs[bond.name] = _bond_cells(plan, cells, bond)
        cells = _assign_turns(plan, cells, self._bond_pairs, self._maps)
        self.cells: Mapping[str, tuple[Cell, ...]] = MappingProxyType(cells)
        faces: dict[str, set[str]] = {t: set() for t in plan.base_species}
        raw: dict[str, tuple[tuple[int, str], tuple[int, str]]] = {}
        for bond in plan.bonds:
            (ca, qa), (cb, qb) = self._bond_pairs[bond.name]
            ma, mb = self._maps[bond.name]
            pa = cells[bond.product][ma[ca]]  # the bonding pieces as placed in the product
            pb = cells[bond.product][mb[cb]]
            fa, fb = pa.local_face(qa), pb.local_face(qb)
            raw[bond.name] = ((ca, fa), (cb, fb))
            faces[pa.type].add(fa)
            faces[pb.type].add(fb)
        self.faces: Mapping[str, tuple[str, ...]] = MappingProxyType(
            {t: tuple(f for f in FACE_NAMES if f in fs) for t, fs in faces.items()}
        )
        self._raw = raw
        self.held: dict[str, int | None] = {t: 0 for t in plan.base_species}
        self.bonds: Mapping[str, BondGeometry] = MappingProxyType(self._derive_bonds())
        self._check_faces()

    # -- derivation ---------------------------------------------------------------
    def _face_quarter(self, species: str, bond_name: str) -> tuple[int, int]:
        """(cell, direction in the species frame) of ``species``' face in a bond."""
        bond = self.plan.bond_named(bond_name)
        side = 0 if bond.reactants[0] == species else 1
        cell, face = self._raw[bond_name][side]
        return cell, self.cells[species][cell].world_face(face)

    def _offset(self, species: str, held: int, bond_name: str) -> tuple[float, float]:
        """(forward, lateral) of the face from the held piece, the face pointing forward."""
        cell, q = self._face_quarter(species, bond_name)
        c, h = self.cells[species][cell], self.cells[species][held]
        fx, fy = _STEP[q]
        px = c.col + fx * 0.5 - h.col
        py = c.row + fy * 0.5 - h.row
        # rotate so that the face direction becomes +x
        ang = -q * math.pi / 2
        fwd = px * math.cos(ang) - py * math.sin(ang)
        lat = px * math.sin(ang) + py * math.cos(ang)
        return round(fwd, 9) * PIECE_SIZE, round(lat, 9) * PIECE_SIZE

    def _derive_bonds(self) -> dict[str, BondGeometry]:
        plan = self.plan
        out: dict[str, BondGeometry] = {}
        for bond in plan.bonds:  # plan order: reactants are derived before products
            for r in bond.reactants:
                if self.held.get(r) is None:
                    raise PuzzleError(
                        f"bond {bond.name}: {r!r} is a final product or was not yet formed"
                    )
            a, b = bond.reactants
            maps = self._maps[bond.name]
            keeper: int | None = None
            turn = 0.0
            nxt = plan.consumers(bond.product)
            if nxt:
                keeper = self._choose_keeper(bond, nxt[0].name)
                kept = bond.reactants[keeper]
                self.held[bond.product] = maps[keeper][self.held[kept]]
                # the kept reactant was aimed at this bond: its face pointed forward
                k_cell, k_face = self._raw[bond.name][keeper]
                q_in = self.cells[bond.product][maps[keeper][k_cell]].world_face(k_face)
                _, q_next = self._face_quarter(bond.product, nxt[0].name)
                turn = _quarter_turn(q_in - q_next)
            else:
                self.held[bond.product] = None
            sides = []
            for i, r in enumerate((a, b)):
                cell, face = self._raw[bond.name][i]
                fwd, lat = self._offset(r, self.held[r], bond.name)
                if fwd <= 0:
                    raise PuzzleError(
                        f"bond {bond.name}: the face of {r!r} lies behind the piece its robot "
                        f"holds, so the robots cannot bring the faces together"
                    )
                if abs(lat) > MAX_PAIR_OFFSET + 1e-9:
                    raise PuzzleError(
                        f"bond {bond.name}: the face of {r!r} is {abs(lat):.3f} m off its robot's "
                        f"bar line; valid: at most {MAX_PAIR_OFFSET} m"
                    )
                self._check_front(r, bond.name)
                first = plan.consumers(r)[0].name
                _, q_first = self._face_quarter(r, first)
                q_this = self.cells[r][cell].world_face(face)
                sides.append(Side(r, cell, face, lat, _quarter_turn(q_first - q_this)))
            types = (self.cells[a][sides[0].cell].type, self.cells[b][sides[1].cell].type)
            out[bond.name] = BondGeometry(bond, (sides[0], sides[1]), keeper, turn, maps, types)
        return out

    def _choose_keeper(self, bond: Bond, next_bond: str) -> int:
        """The reactant whose robot keeps the product (module docstring)."""
        product = bond.product
        maps = self._maps[bond.name]
        scores = []
        for i, r in enumerate(bond.reactants):
            held = maps[i][self.held[r]]
            fwd, lat = self._offset(product, held, next_bond)
            scores.append((abs(lat) > 1e-9, -fwd, i))
        on_line = [sc for sc in scores if not sc[0]]
        if len(on_line) == 1:
            return on_line[0][2]
        if len(on_line) == 2:  # both: the one farther behind the face; tie: the first
            return min(on_line)[2]
        # neither: the larger reactant; tie: the second written (report 3.1.9, 5 + 6 -> 7)
        a, b = bond.reactants
        return 0 if self.plan.size(a) > self.plan.size(b) else 1

    def _check_front(self, species: str, bond_name: str) -> None:
        """No piece of the carried species sticks out ahead of its bonding face."""
        cell, q = self._face_quarter(species, bond_name)
        c = self.cells[species][cell]
        fx, fy = _STEP[q]
        face_line = (c.col * fx + c.row * fy)
        for other in self.cells[species]:
            if other.col * fx + other.row * fy > face_line + 1e-9:
                raise PuzzleError(
                    f"bond {bond_name}: a piece of {species!r} lies ahead of its bonding face, "
                    f"so it would hit the partner before the faces meet"
                )

    def _check_faces(self) -> None:
        """A product whose consuming bonds need two faces of one piece cannot arm both."""
        for s in self.plan.species:
            used: dict[int, str] = {}
            for bond in self.plan.consumers(s):
                cell, _ = self._face_quarter(s, bond.name)
                if cell in used and s not in self.plan.base_species:
                    raise PuzzleError(
                        f"bond {bond.name}: {s!r} needs a second outward face on the piece that "
                        f"bonds in {used[cell]}; a piece of a product arms one face"
                    )
                used.setdefault(cell, bond.name)

    # -- queries ------------------------------------------------------------------
    def bond_geometry(self, bond: Bond | str) -> BondGeometry:
        """The geometry of a bond (by object or name)."""
        name = bond if isinstance(bond, str) else bond.name
        return self.bonds[self.plan.bond_named(name).name]

    def side(self, species: str, partner: str, role: int = 0) -> Side | None:
        """``species``' side of its bond with ``partner`` (None: no such bond).

        ``role`` picks the side of a bond of two copies of one species: 0 for
        the robot with the lower id ("robot 1", report 3.1.6), 1 for the other.
        """
        bond = self.plan.bond_for(species, partner)
        if bond is None:
            return None
        g = self.bonds[bond.name]
        if bond.reactants[0] == bond.reactants[1]:
            return g.sides[role]
        return g.sides[0] if g.sides[0].species == species else g.sides[1]

    def keeps(self, carried: str, bond: Bond, role: int = 0) -> bool:
        """Whether the robot carrying ``carried`` keeps the product of ``bond``
        (``role`` as in :meth:`side`, for a bond of two copies of one species)."""
        g = self.bonds[bond.name]
        if g.keeper is None:
            return False
        if bond.reactants[0] == bond.reactants[1]:
            return role == g.keeper
        return bond.reactants[g.keeper] == carried

    def outward_face(self, base_type: str, partner: str | None = None, role: int = 0) -> str:
        """The face a carried base piece arms: for its bond with ``partner`` if
        given and bonding (``role`` as in :meth:`side`), else for its first bond."""
        key = (base_type, partner, role)
        face = self._outward.get(key)
        if face is None:  # derived once per key: the puzzle does not change
            side = self.side(base_type, partner, role) if partner is not None else None
            if side is None:
                first = _partner_of(self.plan.consumers(base_type)[0], base_type)
                side = self.side(base_type, first)
            face = self._outward[key] = side.face
        return face

    def default_outward_face(self, base_type: str) -> str:
        """The face a lone carried piece of this type arms (its first consuming bond)."""
        return self.outward_face(base_type)

    def compatible(self, type_a: str, face_a: str, type_b: str, face_b: str) -> bool:
        """Whether two (type, face) side magnets form one of the plan's bonds (order-free)."""
        pair = {(type_a, face_a), (type_b, face_b)}
        return any(set(g.faces()) == pair for g in self.bonds.values())

    def face_pairs(self) -> dict[str, set[tuple[str, str, str, str]]]:
        """Bond name -> allowed (type_a, face_a, type_b, face_b) pairings."""
        return {n: {(*g.faces()[0], *g.faces()[1])} for n, g in self.bonds.items()}

    def layout(self, species: str) -> list[tuple[str, np.ndarray]]:
        """(type, pose (x, y, yaw)) of each piece of ``species`` in its frame."""
        return [
            (c.type, np.array([c.col * PIECE_SIZE, c.row * PIECE_SIZE, c.turn * math.pi / 2]))
            for c in self.cells[species]
        ]

    def enter(self, species: str, cell: int, bond: Bond, face: str | None = None) -> int:
        """Cell in ``bond``'s product of ``species``' cell ``cell``.

        ``face`` (the face that locked) tells the sides of a bond of two copies
        of one species apart.
        """
        g = self.bonds[bond.name]
        side = 0 if bond.reactants[0] == species else 1
        if bond.reactants[0] == bond.reactants[1] and face is not None:
            side = 1 if (g.sides[1].cell == cell and g.sides[1].face == face
                         and not (g.sides[0].cell == cell and g.sides[0].face == face)) else 0
        return g.maps[side][cell]

    def next_face(self, species: str, cell: int) -> tuple[Bond, str] | None:
        """The first bond downstream of ``species`` in which piece ``cell`` bonds, and
        its face (None: the piece never bonds again)."""
        while True:
            nxt = self.plan.consumers(species)
            if not nxt:
                return None
            bond = nxt[0]
            g = self.bonds[bond.name]
            for side in g.sides:
                if side.species == species and side.cell == cell:
                    return bond, side.face
            i = 0 if g.sides[0].species == species else 1
            species, cell = bond.product, g.maps[i][cell]

    def describe(self) -> list[str]:
        """Lines describing every bond's faces, keeper, turns and offsets."""
        lines = []
        for name, g in self.bonds.items():
            (ta, fa), (tb, fb) = g.faces()
            keeper = "none (final: both detach)" if g.keeper is None else g.bond.reactants[g.keeper]
            lines.append(
                f"{name}: faces {ta}.{fa} + {tb}.{fb}; keeper {keeper}; "
                f"turn after bond {g.turn:+.3f} rad; "
                + "; ".join(
                    f"{s.species} aim turn {s.turn:+.3f} rad, offset {s.offset:+.3f} m"
                    for s in g.sides
                )
            )
        return lines


@cache
def report_puzzle() -> Puzzle:
    """The report's puzzle (``reactions.plan.report_plan`` with its layout)."""
    return Puzzle(report_plan())


def _partner_of(bond: Bond, species: str) -> str:
    a, b = bond.reactants
    return b if a == species else a


def _quarter_turn(quarters: int) -> float:
    """A turn of ``quarters`` quarter turns wrapped to (-pi, pi]."""
    q = quarters % 4
    return {0: 0.0, 1: math.pi / 2, 2: math.pi, 3: -math.pi / 2}[q]


# -- layout derivation ----------------------------------------------------------------
def _derive_cells(plan: AssemblyPlan) -> dict[str, list[Cell]]:
    """Cells (turn 0) of every species, in the frame of the first final containing it."""
    cells: dict[str, list[Cell]] = {t: [Cell(t, 0, 0, 0)] for t in plan.base_species}
    for final in plan.finals:
        grid = plan.layout.get(final)
        if grid is None:
            placed = _chain(plan, final, 0)
        else:
            pos = [(c, -r, t) for r, row in enumerate(grid) for c, t in enumerate(row)
                   if t != EMPTY_CELL]  # fmt: skip
            if not _connected({(x, y) for x, y, _ in pos}):
                raise PuzzleError(f"[layout] {final!r}: the pieces do not form one connected shape")
            placed = _split(plan, final, frozenset(pos))
            if placed is None:
                raise PuzzleError(
                    f"[layout] {final!r}: no split of the grid matches the bonds "
                    f"(each bond must join two connected parts with the reactants' pieces)"
                )
        for species, part in placed.items():
            if species in plan.base_species:
                continue
            new = [Cell(t, x, y, 0) for x, y, t in sorted(part, key=lambda p: (-p[1], p[0]))]
            if species in cells and _canon(cells[species]) != _canon(new):
                raise PuzzleError(
                    f"species {species!r} has different shapes in two final products; "
                    f"valid: one shape per species"
                )
            cells.setdefault(species, new)
    return cells


def _chain(plan: AssemblyPlan, species: str, x0: int) -> dict[str, frozenset]:
    """Chain layout: the first reactant west of the second."""
    bond = plan.bond_producing(species)
    if bond is None:
        return {species: frozenset({(x0, 0, species)})}
    a, b = bond.reactants
    left = _chain(plan, a, x0)
    right = _chain(plan, b, x0 + plan.size(a))
    out = {**right, **left}
    out[species] = left[a] | right[b]
    return out


def _split(plan: AssemblyPlan, species: str, part: frozenset) -> dict[str, frozenset] | None:
    """Assign grid cells to every species of ``species``' bond tree (first match wins)."""
    bond = plan.bond_producing(species)
    if bond is None:
        return {species: part}
    a, b = bond.reactants
    cells = sorted(part, key=lambda p: (-p[1], p[0]))
    need = plan.composition[a]
    for chosen in itertools.combinations(cells, plan.size(a)):
        counts: dict[str, int] = {}
        for _, _, t in chosen:
            counts[t] = counts.get(t, 0) + 1
        if counts != dict(need):
            continue
        left = frozenset(chosen)
        right = part - left
        joined = _connected({(x, y) for x, y, _ in left}) and _connected(
            {(x, y) for x, y, _ in right}
        )
        if not joined:
            continue
        if not _adjacent_pairs(left, right):
            continue
        sub_a = _split(plan, a, left)
        sub_b = _split(plan, b, right) if sub_a is not None else None
        if sub_a is None or sub_b is None:
            continue
        out = {**sub_b, **sub_a}
        out[species] = part
        return out
    return None


def _connected(points: set[tuple[int, int]]) -> bool:
    if not points:
        return False
    start = next(iter(points))
    seen, todo = {start}, [start]
    while todo:
        x, y = todo.pop()
        for dx, dy in _STEP.values():
            n = (x + dx, y + dy)
            if n in points and n not in seen:
                seen.add(n)
                todo.append(n)
    return seen == points


def _adjacent_pairs(left, right) -> list[tuple[tuple, tuple, int]]:
    """(cell in left, cell in right, direction left -> right), row-major on the left cell."""
    rpos = {(x, y): (x, y, t) for x, y, t in right}
    out = []
    for cl in sorted(left, key=lambda p: (-p[1], p[0])):
        for q, (dx, dy) in _STEP.items():
            cr = rpos.get((cl[0] + dx, cl[1] + dy))
            if cr is not None:
                out.append((cl, cr, q))
    return out


def _canon(cells: list[Cell]) -> tuple:
    """Shape of a cell list up to rotation and translation."""
    forms = []
    for k in range(4):
        pts = []
        for c in cells:
            x, y = c.col, c.row
            for _ in range(k):
                x, y = -y, x
            pts.append((x, y, c.type))
        mx, my = min(p[0] for p in pts), min(p[1] for p in pts)
        forms.append(tuple(sorted((x - mx, y - my, t) for x, y, t in pts)))
    return min(forms)


def _bond_cells(plan, cells, bond):
    """Index maps reactant -> product cells and the bonding (cell, direction) of each side."""
    product = cells[bond.product]
    index = {(c.col, c.row): i for i, c in enumerate(product)}
    maps, parts = [], []
    for r in bond.reactants:
        rc = cells[r]
        shift = _place(rc, product, parts)
        if shift is None:
            raise PuzzleError(
                f"bond {bond.name}: {r!r} does not fit in the shape of {bond.product!r}"
            )
        m = tuple(index[(c.col + shift[0], c.row + shift[1])] for c in rc)
        maps.append(m)
        parts.append(set(m))
    left = frozenset((product[i].col, product[i].row, i) for i in maps[0])
    right = frozenset((product[i].col, product[i].row, i) for i in maps[1])
    pairs = _adjacent_pairs(left, right)
    if not pairs:
        raise PuzzleError(f"bond {bond.name}: the reactants do not touch in {bond.product!r}")
    cl, cr, q = pairs[0]
    a_cell = maps[0].index(cl[2])
    b_cell = maps[1].index(cr[2])
    return (maps[0], maps[1]), ((a_cell, q), (b_cell, (q + 2) % 4))


def _place(rc: list[Cell], product: list[Cell], taken: list[set[int]]):
    """Translation that puts reactant cells onto free product cells of the same types."""
    used = set().union(*taken) if taken else set()
    where = {(c.col, c.row): (i, c.type) for i, c in enumerate(product)}
    first = rc[0]
    for i, c in enumerate(product):
        if i in used or c.type != first.type:
            continue
        dx, dy = c.col - first.col, c.row - first.row
        ok = True
        for r in rc:
            hit = where.get((r.col + dx, r.row + dy))
            if hit is None or hit[0] in used or hit[1] != r.type:
                ok = False
                break
        if ok:
            return dx, dy
    return None


def _assign_turns(plan, cells, pairs, maps) -> dict[str, tuple[Cell, ...]]:
    """Turn each piece so that its types need as few distinct faces as possible.

    The first piece of each type (finals in plan order, row-major) keeps turn 0;
    each later piece takes the turn adding the fewest new faces to its type
    (ties: the smallest turn). Every species' cells share these turns.
    """
    # directions each final cell bonds in, found through the bonds
    needs: dict[tuple[str, int], set[int]] = {}
    for bond in plan.bonds:
        final, index = _final_of(plan, cells, bond.product)
        for side, (cell, q) in enumerate(pairs[bond.name]):
            product_cell = maps[bond.name][side][cell]
            needs.setdefault((final, index[product_cell]), set()).add(q)
    faces: dict[str, set[int]] = {t: set() for t in plan.base_species}
    turns: dict[tuple[str, int], int] = {}
    for final in plan.finals:
        for i, c in enumerate(cells[final]):
            dirs = needs.get((final, i), set())
            best = None
            for k in range(4):
                local = {(d - k) % 4 for d in dirs}
                new = len(local - faces[c.type])
                if not faces[c.type] and k:
                    continue
                if best is None or new < best[0]:
                    best = (new, k, local)
            turns[(final, i)] = best[1]
            faces[c.type] |= best[2]
    out: dict[str, tuple[Cell, ...]] = {}
    for s, cs in cells.items():
        if s in plan.base_species:
            out[s] = tuple(cs)
            continue
        final, index = _final_of(plan, cells, s)
        out[s] = tuple(
            Cell(c.type, c.col, c.row, turns[(final, index[i])]) for i, c in enumerate(cs)
        )
    return out


def _final_of(plan, cells, species):
    """A final containing ``species``, and its cells' indices in that final."""
    for final in plan.finals:
        if species == final or _contains(plan, final, species):
            pos = {(c.col, c.row): i for i, c in enumerate(cells[final])}
            idx = [pos[(c.col, c.row)] for c in cells[species]]
            return final, idx
    raise PuzzleError(f"species {species!r} is in no final product")


def _contains(plan, top, species) -> bool:
    bond = plan.bond_producing(top)
    if bond is None:
        return False
    return any(r == species or _contains(plan, r, species) for r in bond.reactants)


def face_frame(face: str) -> tuple[np.ndarray, np.ndarray]:
    """Position and outward axis of a face's magnet in the piece frame.

    Args:
        face: ``"E"``, ``"N"``, ``"W"`` or ``"S"``.

    Returns:
        ``(position (2,), axis (2,))``.
    """
    axis = np.array(FACE_AXES[face], dtype=float)
    return axis * (PIECE_SIZE / 2.0), axis


def face_world(pose: np.ndarray, face: str) -> tuple[np.ndarray, np.ndarray]:
    """World position and outward axis of a face of a piece at ``pose`` (x, y, yaw)."""
    pos, axis = face_frame(face)
    c, s = math.cos(pose[2]), math.sin(pose[2])
    rot = np.array([[c, -s], [s, c]])
    return pose[:2] + rot @ pos, rot @ axis


def snap_pose(pose_a: np.ndarray, face_a: str, face_b: str) -> np.ndarray:
    """Pose of piece b that puts its ``face_b`` on ``face_a`` of piece a, axes opposed.

    Args:
        pose_a: (x, y, yaw) of piece a.
        face_a: face of piece a.
        face_b: face of piece b.

    Returns:
        (x, y, yaw) of piece b, yaw in (-pi, pi].
    """
    pa, axis_a = face_world(pose_a, face_a)
    _, axis_b = face_frame(face_b)
    yaw = math.atan2(-axis_a[1], -axis_a[0]) - math.atan2(axis_b[1], axis_b[0])
    yaw = math.atan2(math.sin(yaw), math.cos(yaw))
    pos_b, _ = face_frame(face_b)
    c, s = math.cos(yaw), math.sin(yaw)
    centre = pa - np.array([c * pos_b[0] - s * pos_b[1], s * pos_b[0] + c * pos_b[1]])
    return np.array([centre[0], centre[1], yaw])
