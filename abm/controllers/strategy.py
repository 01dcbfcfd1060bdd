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

The puzzle-specific turns (report 3.1.5, 3.1.9) are data of
:class:`PlannedStrategy`: piece 2 is turned by pi to meet a 7 (and back to
meet a 1); a new 7 is turned by -pi.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import TYPE_CHECKING

from abm.controllers.states import PI_TURN, SEVEN_TURN, RobotState
from abm.errors import ScenarioError

if TYPE_CHECKING:
    from reactions.plan import AssemblyPlan, Bond

REPORT_KEEPERS: Mapping[str, str] = {"1+2->5": "1", "3+4->6": "4", "5+6->7": "6"}
"""Report 3.1.9: the robot carrying 1, 4 or 6 carries the new piece on; the
robot carrying 2, 3 or 5 detaches; after 7 + 2 -> 8 both detach."""

FLIP_TYPE = "2"
"""The piece that is turned by pi before it meets a 7 (report 3.1.5)."""

FLIP_FOR = "7"
"""Meeting a robot carrying this species turns FLIP_TYPE by pi ..."""

UNFLIP_FOR = "1"
"""... and meeting this species turns it back."""

TURN_AFTER_BOND: Mapping[str, float] = {"7": SEVEN_TURN}
"""A keeper that now carries this species turns it by the angle (3.1.9)."""


class Strategy(ABC):
    """What a robot's controller asks its strategy.

    Args:
        plan: The assembly plan.
        keepers: For each bond name, the reactant whose robot carries the
            product on. Default: :data:`REPORT_KEEPERS` for the report's
            bonds, otherwise the larger reactant (ties: the first written).
    """

    name: str = "abstract"
    pairs_robots: bool = True
    state_after_pickup: RobotState = RobotState.SEARCH_FOR_ROBOT

    def __init__(self, plan: AssemblyPlan, keepers: Mapping[str, str] | None = None) -> None:
        self.plan = plan
        self._keepers = dict(REPORT_KEEPERS if keepers is None else keepers)
        self._base = frozenset(plan.base_species)
        self._finals = frozenset(plan.finals)

    def accepts_piece(self, piece_type: str) -> bool:
        """Whether a searching robot goes for a FREE piece of this type."""
        return piece_type in self._base

    def keeps_product(self, carried: str, bond: Bond) -> bool:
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
        keeper = self._keepers.get(bond.name)
        if keeper is None:
            a, b = bond.reactants
            keeper = b if self.plan.size(b) > self.plan.size(a) else a
        return carried == keeper

    def turn_after_bond(self, product: str) -> float:
        """Servo turn (rad) a keeper gives its new product (0.0 for none)."""
        return TURN_AFTER_BOND.get(product, 0.0)

    @abstractmethod
    def pairing_bond(self, my_type: str, other_type: str) -> Bond | None:
        """The bond a robot stops for on meeting a robot carrying ``other_type``."""

    @abstractmethod
    def bond_probability(self, bond: Bond) -> float:
        """Probability that a bond reported by the physics is kept."""

    @abstractmethod
    def detach_probability(self, bond: Bond) -> float:
        """Probability per step that an assembly made by ``bond`` breaks."""

    def flip_for(self, my_type: str, other_type: str) -> bool | None:
        """Whether the carried piece must be turned by pi before this bond.

        Returns:
            True: turned (a 2 meeting a 7); False: not turned (a 2 meeting a
            1); None: leave it as it is.
        """
        if my_type != FLIP_TYPE:
            return None
        if other_type == FLIP_FOR:
            return True
        if other_type == UNFLIP_FOR:
            return False
        return None

    @property
    def flip_angle(self) -> float:
        """The turn of report 3.1.5 (pi)."""
        return PI_TURN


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


def make_strategy(name: str, plan: AssemblyPlan, **params) -> Strategy:
    """Build a strategy by name.

    Args:
        name: ``"planned"`` or ``"stochastic"``.
        plan: The assembly plan.
        **params: Strategy parameters (stochastic: ``bond_prob``,
            ``detach_prob``, see :mod:`abm.controllers.stochastic`).

    Returns:
        The strategy.

    Raises:
        ScenarioError: for an unknown name.
    """
    if name == "planned":
        return PlannedStrategy(plan, **params)
    if name == "stochastic":
        from abm.controllers.stochastic import StochasticStrategy

        return StochasticStrategy(plan, **params)
    raise ScenarioError(f"unknown strategy {name!r}; valid: planned, stochastic")
