"""Species of assemblies and the simulation's invariants.

:class:`AssemblyBook` keeps, for every piece, the group (assembly) it belongs
to and that group's species, and checks the invariants whenever bodies lock
or unlock (the only moments the checked quantities can change, so checking
them on every step's events is checking them on every step):

- ``base-types-conserved``: the base pieces inside all assemblies add up to
  the pieces placed at the start, type by type;
- ``one-assembly-per-robot``: a robot's bar holds at most one piece (hence one
  assembly) at a time, and a piece hangs from at most one robot;
- ``plan-bonds-only``: every assembly's composition is a species of the plan,
  and every merge of two assemblies is a bond of the plan.

A violation raises :class:`~abm.errors.InvariantError` naming step, agents and
rule.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from abm.errors import InvariantError
from reactions.plan import AssemblyPlan

RULE_CONSERVED = "base-types-conserved"
RULE_ONE_ASSEMBLY = "one-assembly-per-robot"
RULE_PLAN_BONDS = "plan-bonds-only"


def violation(step: int, agents: str, rule: str, detail: str) -> InvariantError:
    """Build the one-line invariant error.

    Args:
        step: Control step of the violation.
        agents: The agents involved, e.g. ``"pieces 0, 3"``.
        rule: Rule name (``RULE_*``).
        detail: What was seen.

    Returns:
        The error, to raise.
    """
    return InvariantError(f"invariant {rule!r} violated at step {step} by {agents}: {detail}")


@dataclass(frozen=True)
class BondRecord:
    """A plan reaction seen in the world.

    Attributes:
        reactants: The two merged species, in the plan's order.
        product: The species formed.
        pieces: Piece indices of the new assembly, sorted.
    """

    reactants: tuple[str, str]
    product: str
    pieces: tuple[int, ...]


class AssemblyBook:
    """Groups, their species and the invariants.

    Args:
        plan: The assembly plan.
        piece_types: Base type of each piece, by piece index.
        n_robots: Number of robots.
    """

    def __init__(self, plan: AssemblyPlan, piece_types: Sequence[str], n_robots: int) -> None:
        self.plan = plan
        self.piece_types = list(piece_types)
        self.n_robots = n_robots
        self.initial = Counter(self.piece_types)
        self._by_comp = {
            tuple(plan.composition[s].get(b, 0) for b in plan.base_species): s for s in plan.species
        }
        n = len(self.piece_types)
        self.group_of: list[frozenset[int]] = [frozenset((p,)) for p in range(n)]
        self.species_of: list[str] = list(self.piece_types)
        self.holder: dict[int, int] = {}  # piece -> robot
        self.held: dict[int, int] = {}  # robot -> piece
        self.counts = Counter(self.species_of)
        self.finals_done = 0

    # -- species ---------------------------------------------------------
    def species_for(self, members: Iterable[int]) -> str | None:
        """Plan species with the base content of ``members``, or None."""
        c = Counter(self.piece_types[p] for p in members)
        return self._by_comp.get(tuple(c.get(b, 0) for b in self.plan.base_species))

    def species_counts(self) -> dict[str, int]:
        """Count of assemblies of every plan species (singletons count as base species)."""
        return {s: self.counts.get(s, 0) for s in self.plan.species}

    def completed(self) -> int:
        """Number of final assemblies present."""
        return sum(self.counts.get(s, 0) for s in self.plan.finals)

    def carried_assembly(self, robot: int) -> str | None:
        """Species of the assembly robot ``robot`` carries, or None."""
        p = self.held.get(robot)
        return None if p is None else self.species_of[p]

    # -- updates -----------------------------------------------------------
    def bar_lock(self, step: int, robot: int, piece: int) -> None:
        """A robot's bar magnet locked to a piece's top magnet."""
        if robot in self.held and self.held[robot] != piece:
            raise violation(
                step,
                f"robot {robot}, pieces {self.held[robot]}, {piece}",
                RULE_ONE_ASSEMBLY,
                "robot locked a second piece",
            )
        if piece in self.holder and self.holder[piece] != robot:
            raise violation(
                step,
                f"robots {self.holder[piece]}, {robot}, piece {piece}",
                RULE_ONE_ASSEMBLY,
                "piece locked by two robots",
            )
        self.held[robot] = piece
        self.holder[piece] = robot

    def bar_unlock(self, robot: int, piece: int) -> None:
        """A robot's bar magnet released its piece (safe twice)."""
        if self.held.get(robot) == piece:
            del self.held[robot]
        if self.holder.get(piece) == robot:
            del self.holder[piece]

    def regroup(
        self, step: int, groups: Iterable[frozenset[int]], locked_pairs: Sequence[tuple[int, int]]
    ) -> list[BondRecord]:
        """Take the world's new grouping after side locks/unlocks; check invariants.

        Args:
            step: Control step.
            groups: The world's groups of side-locked pieces (singletons optional).
            locked_pairs: ``(p, q)`` side locks formed this step.

        Returns:
            The plan bonds that formed (one per merge), in lock order.

        Raises:
            InvariantError: a composition outside the plan, a merge that is no
                plan bond, or base pieces not conserved.
        """
        old_group = self.group_of
        old_species = self.species_of
        n = len(self.piece_types)
        new_group: list[frozenset[int] | None] = [None] * n
        for g in groups:
            g = frozenset(g)
            for p in g:
                new_group[p] = g
        for p in range(n):
            if new_group[p] is None:
                new_group[p] = frozenset((p,))
        new_species: list[str] = [""] * n
        seen: set[frozenset[int]] = set()
        total: Counter = Counter()
        for g in new_group:
            if g in seen:
                continue
            seen.add(g)
            s = self.species_for(g)
            if s is None:
                names = ", ".join(str(p) for p in sorted(g))
                raise violation(
                    step,
                    f"pieces {names}",
                    RULE_PLAN_BONDS,
                    f"assembly of types {sorted(self.piece_types[p] for p in g)} "
                    "is no species of the plan",
                )
            for p in g:
                new_species[p] = s
                total[self.piece_types[p]] += 1
        if total != self.initial:
            raise violation(
                step,
                "all pieces",
                RULE_CONSERVED,
                f"have {dict(total)}, placed {dict(self.initial)}",
            )
        bonds: list[BondRecord] = []
        done: set[frozenset[int]] = set()
        for p, q in locked_pairs:
            g = new_group[p]
            if g in done or old_group[p] == old_group[q] or q not in g:
                continue
            done.add(g)
            a, b = old_species[p], old_species[q]
            bond = self.plan.bond_for(a, b)
            if bond is None or bond.product != new_species[p]:
                raise violation(
                    step,
                    f"pieces {p}, {q}",
                    RULE_PLAN_BONDS,
                    f"{a} + {b} -> {new_species[p]} is not a bond of the plan",
                )
            bonds.append(BondRecord(bond.reactants, bond.product, tuple(sorted(g))))
        self.group_of = new_group  # type: ignore[assignment]
        self.species_of = new_species
        self.counts = Counter(new_species[min(g)] for g in seen)
        return bonds

    def check_holdings(self, step: int, bar_piece: Sequence[int | None]) -> None:
        """Cross-check the bar holdings against the world's.

        Args:
            step: Control step.
            bar_piece: ``world.bar_piece(r)`` for every robot.

        Raises:
            InvariantError: a piece hanging from two robots, or holdings that
                differ from the ones the lock/unlock events gave.
        """
        seen: dict[int, int] = {}
        for r, p in enumerate(bar_piece):
            if p != self.held.get(r):
                raise violation(
                    step,
                    f"robot {r}",
                    RULE_ONE_ASSEMBLY,
                    f"world holds piece {p}, lock events gave {self.held.get(r)}",
                )
            if p is None:
                continue
            if p in seen:
                raise violation(
                    step,
                    f"robots {seen[p]}, {r}, piece {p}",
                    RULE_ONE_ASSEMBLY,
                    "piece held by two robots",
                )
            seen[p] = r
