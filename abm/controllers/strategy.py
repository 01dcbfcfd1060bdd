"""Assembly strategies: what differs between planned and stochastic assembly.

Both strategies share the pick-up half of the robot controller (report
3.1.1 - 3.1.4: search, align, approach, rotate). They differ in:

- ``pairs_robots``: planned robots pair up and run the report's
  ALIGN_WITH_ROBOT / WAIT / APPROACH_ROBOT choreography; stochastic robots
  wander with the Braitenberg controller while carrying and never pair;
- ``state_after_pickup``: the state a robot enters once its piece is CARRIED
  (SEARCH_FOR_ROBOT in both: in the stochastic strategy it is a pure
  Braitenberg wander);
- the bonding decision: ``pairing_bond`` (planned: the robots stop for a
  compatible partner, ``plan.bond_for``), ``bond_probability`` /
  ``detach_probability`` (stochastic: a bond reported by the physics is kept
  with the reaction's probability, an assembly breaks with a per-bond
  probability);
- ``keeps_product``: which robot carries on after a bond (the same roles in
  both strategies, report 3.1.9).

The puzzle-specific facts (keepers, the servo turn after a bond, the turns
that aim a carried species at a partner, report 3.1.5 and 3.1.9, and the
lateral offsets of bonding faces) come from the puzzle object
(``physics.puzzle.Puzzle``), which the engine builds and injects: the
controllers never import physics. :class:`PuzzleView` is what they ask of it.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import TYPE_CHECKING, Protocol

from abm.controllers.states import RobotState

if TYPE_CHECKING:
    from reactions.plan import AssemblyPlan, Bond


class PuzzleView(Protocol):
    """What the controllers ask of the puzzle object (``physics.puzzle.Puzzle``)."""

    plan: AssemblyPlan

    def keeps(self, carried: str, bond: Bond, role: int = 0) -> bool:
        """Whether the robot carrying ``carried`` keeps the product of ``bond``."""

    def bond_geometry(self, bond: Bond | str):
        """The bond's geometry: ``.turn`` (keeper's servo turn), ``.sides``."""

    def side(self, species: str, partner: str, role: int = 0):
        """``species``' side of its bond with ``partner`` (``.turn``, ``.offset``, ``.face``);
        ``role`` 0 (lower robot id) or 1 picks a side of a bond of two copies of one species."""

    def outward_face(self, base_type: str, partner: str | None = None, role: int = 0) -> str:
        """The face a carried base piece arms (for ``partner``, else its first bond)."""

    def next_face(self, species: str, cell: int):
        """(bond, face) of the next bond in which a piece of ``species`` bonds, or None."""

    def enter(self, species: str, cell: int, bond: Bond, face: str | None = None) -> int:
        """Cell in ``bond``'s product of ``species``' cell ``cell``."""


class Strategy(ABC):
    """What a robot's controller asks its strategy.

    Args:
        puzzle: The puzzle (plan and geometry), see :class:`PuzzleView`.
    """

    name: str = "abstract"
    pairs_robots: bool = True
    bonds_on_contact: bool = False
    """The engine adds collision bonding (``abm.mechanisms.collision_bonding``)."""
    state_after_pickup: RobotState = RobotState.SEARCH_FOR_ROBOT

    def __init__(self, puzzle: PuzzleView) -> None:
        self.puzzle = puzzle
        self.plan = puzzle.plan
        self._base = frozenset(self.plan.base_species)
        self._finals = frozenset(self.plan.finals)

    def accepts_piece(self, piece_type: str) -> bool:
        """Whether a searching robot goes for a FREE piece of this type."""
        return piece_type in self._base

    def keeps_product(self, carried: str, bond: Bond, role: int = 0) -> bool:
        """Whether the robot carrying ``carried`` carries the product on.

        Nobody keeps a final product: the completed assembly is released.

        Args:
            carried: The species the robot carried into the bond.
            bond: The bond that formed.

        Returns:
            True for the keeper, False for a robot that detaches.
        """
        if bond.product in self._finals:
            return False
        return self.puzzle.keeps(carried, bond, role)

    def turn_after_bond(self, product: str) -> float:
        """Servo turn (rad) a keeper gives its new product (0.0 for none, report 3.1.9)."""
        bond = self.plan.bond_producing(product)
        return 0.0 if bond is None else self.puzzle.bond_geometry(bond).turn

    @abstractmethod
    def pairing_bond(self, my_type: str, other_type: str) -> Bond | None:
        """The bond a robot stops for on meeting a robot carrying ``other_type``."""

    @abstractmethod
    def bond_probability(self, bond: Bond) -> float:
        """Probability that a bond reported by the physics is kept."""

    @abstractmethod
    def detach_probability(self, bond: Bond) -> float:
        """Probability per step that an assembly made by ``bond`` breaks."""

    def aim_turn(self, my_type: str, other_type: str, role: int = 0) -> float | None:
        """Servo angle, relative to the carried orientation, that aims ``my_type``
        at a bond with ``other_type`` (report 3.1.5: pi for a 2 meeting a 7, back
        to 0 for a 2 meeting a 1); None when the two do not bond."""
        side = self.puzzle.side(my_type, other_type, role)
        return None if side is None else side.turn

    def pair_offset(self, my_type: str, other_type: str, role: int = 0) -> float:
        """Lateral position (m, left positive) of the partner's emitter, relative to
        this robot's bar line, at which the two bonding faces meet head-on: the sum
        of both faces' offsets from their bar lines (0 for faces on the bar lines)."""
        mine = self.puzzle.side(my_type, other_type, role)
        theirs = self.puzzle.side(other_type, my_type, 1 - role)
        if mine is None or theirs is None:
            return 0.0
        return mine.offset + theirs.offset


class PlannedStrategy(Strategy):
    """The report's planned assembly: robots pair up by the plan; bonds always hold."""

    name = "planned"
    pairs_robots = True

    def pairing_bond(self, my_type: str, other_type: str) -> Bond | None:
        """``plan.bond_for(my_type, other_type)``: compatible 'according to the plan'."""
        return self.plan.bond_for(my_type, other_type)

    def bond_probability(self, bond: Bond) -> float:
        """Planned bonds always hold: 1.0."""
        return 1.0

    def detach_probability(self, bond: Bond) -> float:
        """Planned assemblies never break on purpose: 0.0."""
        return 0.0
