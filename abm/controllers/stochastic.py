"""Stochastic self-assembly: the controllers' side.

The report's comparison case: "the pieces will be carried by robots and form
magnetic bonds by colliding randomly. Upon collision, the pieces will
probabilistically decide whether to remain bonded or detach."

- Robots pick up pieces as in the planned strategy (report 3.1.1 - 3.1.4,
  the same handlers), then wander with the Braitenberg controller in
  SEARCH_FOR_ROBOT: they never pair, align, wait or approach.
- The simulation detects two carried assemblies touching with a plan bond
  between them and draws ``StochasticStrategy.draw_bond`` from the run's
  generator. On success the magnets snap the pair into the plan's
  configuration and it calls :meth:`StochasticRobotController.bonded` on
  both robots: the roles of report 3.1.9 follow (the robot carrying 2, 3 or
  5 detaches, backs up 25 steps, spins 25 and searches for a piece; the
  robot carrying 1, 4 or 6 carries the product on; both release a final
  product), and :meth:`StochasticPieceController.joined` on every piece of
  the new assembly. On failure the pieces just part.
- Every step, each bond of a non-final assembly breaks with probability
  ``detach_probability(bond)`` (``draw_detach``): the reverse reaction
  ``product -> a + b`` of ``reactions.builders.stochastic_network`` at rate
  ``q / dt`` (``reactions.rates.detachment_rate``). The part under the
  carrier's magnet stays with it (:meth:`StochasticRobotController.broke`
  tells it its new species); the other part falls to the floor, where its
  handle piece (the one whose top magnet a robot would hold: the piece
  itself for a base piece) turns FREE again and advertises the part's
  species, so robots pick it up like a piece (:meth:`StochasticPieceController.split`).
- A complete (final) assembly is released by both robots, never breaks and
  is never picked up again (``release_final=True``, the default); with
  ``release_final=False`` a released final breaks like any assembly (its
  parts lie on the floor, their handles FREE).

Parameters map one to one onto ``reactions.builders.stochastic_network``:
``bond_prob`` is its ``bond_probability`` (per bond name or one for all),
``detach_rate`` its ``detachment_rate`` in 1/s (or ``detach_prob``, the
probability per 32 ms step, ``detach_rate * dt``), so an optimiser's result
(``reactions.optimize.OptimizationResult.bond_probability`` /
``.detachment_rate``) runs as it is. With ``release_final`` the final bond's
detachment is 0 whatever is given.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from abm.controllers.deviations import ControllerOptions
from abm.controllers.io import PieceCommand, PieceSensors
from abm.controllers.messages import PIECE, Message
from abm.controllers.piece import CARRIER_STATE, PieceController
from abm.controllers.robot import RobotController
from abm.controllers.states import (
    CONTROL_STEP_S,
    AnyPieceState,
    PieceState,
    ProductState,
    RobotState,
)
from abm.controllers.strategy import Strategy
from abm.errors import AbmError, ScenarioError
from reactions.errors import PlanError
from reactions.plan import per_bond

if TYPE_CHECKING:
    from abm.controllers.strategy import PuzzleView
    from reactions.plan import AssemblyPlan, Bond


DEFAULT_BOND_PROB = 0.5
"""Probability that a plan bond between touching carried assemblies holds."""

DEFAULT_DETACH_RATE = 3.125e-4
"""Detachment rate of a bond (1/s): 1e-5 per step, a mean life of 53 minutes."""

PS = PieceState


def _per_bond(
    plan: AssemblyPlan, value: float | Mapping[str, float], what: str
) -> dict[str, float]:
    try:
        return per_bond(plan, value, what)
    except PlanError as err:
        raise ScenarioError(str(err)) from err


class StochasticStrategy(Strategy):
    """Random bonding by collision, per-reaction probabilities, per-bond detachment.

    Args:
        puzzle: The puzzle (plan and geometry).
        bond_prob: Bond probability on contact, one for all or per bond name.
        detach_rate: Detachment rate (1/s), one or per bond name.
        detach_prob: Instead of ``detach_rate``: probability per step.
        release_final: Final assemblies are released and leave circulation.

    Raises:
        ScenarioError: for a probability outside [0, 1], a negative rate, an
            unknown bond name, or both ``detach_rate`` and ``detach_prob``.
    """

    name = "stochastic"
    pairs_robots = False
    bonds_on_contact = True

    def __init__(
        self,
        puzzle: PuzzleView,
        bond_prob: float | Mapping[str, float] = DEFAULT_BOND_PROB,
        detach_rate: float | Mapping[str, float] | None = None,
        detach_prob: float | Mapping[str, float] | None = None,
        release_final: bool = True,
    ) -> None:
        super().__init__(puzzle)
        plan = self.plan
        self.release_final = bool(release_final)
        self._bond = _per_bond(plan, bond_prob, "bond_prob")
        if detach_rate is not None and detach_prob is not None:
            raise ScenarioError("give detach_rate (1/s) or detach_prob (per step), not both")
        if detach_prob is not None:
            self._detach = _per_bond(plan, detach_prob, "detach_prob")
        else:
            rate = DEFAULT_DETACH_RATE if detach_rate is None else detach_rate
            rates = _per_bond(plan, rate, "detach_rate")
            for name, k in rates.items():
                if k < 0:
                    raise ScenarioError(f"detach_rate of {name} = {k!r} is invalid; valid: >= 0")
            self._detach = {name: k * CONTROL_STEP_S for name, k in rates.items()}
        for what, table in (("bond_prob", self._bond), ("detach_prob", self._detach)):
            for name, p in table.items():
                if not 0.0 <= p <= 1.0:
                    raise ScenarioError(f"{what} of {name} = {p!r} is invalid; valid: 0 <= p <= 1")
        if self.release_final:
            for b in plan.bonds:
                if b.product in self._finals:
                    self._detach[b.name] = 0.0

    def accepts_piece(self, piece_type: str) -> bool:
        """Any species lying FREE: a base piece or a part dropped by a detachment."""
        return not (self.release_final and piece_type in self._finals)

    def pairing_bond(self, my_type: str, other_type: str) -> Bond | None:
        """Stochastic robots never pair: None."""
        return None

    def bond_probability(self, bond: Bond) -> float:
        """The bond's probability on contact."""
        return self._bond[bond.name]

    def detach_probability(self, bond: Bond) -> float:
        """The bond's probability of breaking per step."""
        return self._detach[bond.name]

    def detachment_rate(self, bond: Bond) -> float:
        """The bond's detachment rate (1/s) in the reaction network."""
        return self._detach[bond.name] / CONTROL_STEP_S

    def draw_bond(self, bond: Bond, rng: np.random.Generator) -> bool:
        """One draw from the run's generator: does this contact bond?"""
        return bool(rng.random() < self._bond[bond.name])

    def draw_detach(self, bonds: Sequence[Bond], rng: np.random.Generator) -> np.ndarray:
        """One draw per bond (one array draw): which of these bonds break this step."""
        q = np.array([self._detach[b.name] for b in bonds], dtype=float)
        return rng.random(len(q)) < q

    def turn_after_bond(self, product: str) -> float:
        """No turn: the magnets snap the pair into the plan's configuration."""
        return 0.0

    def aim_turn(self, my_type: str, other_type: str, role: int = 0) -> float | None:
        """No aiming turn: a stochastic robot does not know what it will meet."""
        return None

    def network_parameters(self) -> dict[str, dict[str, float]]:
        """``bond_probability`` and ``detachment_rate`` (1/s) for ``stochastic_network``."""
        return {
            "bond_probability": dict(self._bond),
            "detachment_rate": {n: q / CONTROL_STEP_S for n, q in self._detach.items()},
        }


class StochasticRobotController(RobotController):
    """A robot of the stochastic strategy: pick up, wander, bond when told.

    Args:
        robot_id: The robot's unique id.
        plan: The assembly plan.
        strategy: A :class:`StochasticStrategy` (default: its defaults).
        stall_escape: As :class:`~abm.controllers.robot.RobotController`.
        options: As :class:`~abm.controllers.robot.RobotController`.
    """

    def __init__(
        self,
        robot_id: int,
        plan: AssemblyPlan,
        strategy: StochasticStrategy | None = None,
        stall_escape: bool | None = None,
        options: ControllerOptions | None = None,
    ) -> None:
        if strategy is None:  # ``plan`` is then the puzzle
            strategy = StochasticStrategy(plan)
        super().__init__(robot_id, strategy.plan, strategy, stall_escape, options)

    def bonded(
        self, step: int, bond: Bond, partner_id: int = -1, keeps: bool | None = None
    ) -> None:
        """The assembly this robot carries has bonded by ``bond`` (the draw succeeded).

        The robot enters SEPARATE_ROBOTS at once; its next steps play the
        roles of report 3.1.9 (detach, back up and spin; or carry on).

        Raises:
            AbmError: if the robot carries no reactant of ``bond`` or is not
                wandering with it.
        """
        mine = self.carried_type
        if mine not in bond.reactants or self.state is not RobotState.SEARCH_FOR_ROBOT:
            raise AbmError(
                f"robot {self.robot_id} in {self.state.value} carrying {mine!r} cannot bond "
                f"by {bond.name}; valid: a robot in SEARCH_FOR_ROBOT carrying a reactant"
            )
        a, b = bond.reactants
        self._now = step
        self._maneuver.clear()  # a stall escape in progress (stall_escape) ends here
        self.partner_type = b if mine == a else a
        self.partner_id = partner_id
        self.lock_type = bond.product
        if keeps is not None:  # the simulation chose the keeper (two copies of one species)
            self.is_robot1 = keeps == (self.strategy.puzzle.bond_geometry(bond).keeper == 0)
        self._enter(RobotState.SEPARATE_ROBOTS)

    def broke(self, step: int, kept_species: str) -> None:
        """The assembly it carries broke; it still holds the part of species ``kept_species``."""
        self._now = step
        self.carried_type = kept_species


class StochasticPieceController(PieceController):
    """A piece of the stochastic strategy: pick-up as planned, bonds and breaks when told.

    After a bond every piece of the new assembly is in ``PIECE_<species>``
    (``NULL_STATE`` for a species without such a state); such pieces and FREE
    ones sleep. A dropped part's handle piece turns FREE advertising the
    part's species.
    """

    def __init__(self, piece_id: int, piece_type: str, puzzle: PuzzleView) -> None:
        super().__init__(piece_id, piece_type, puzzle)

    @property
    def sleeping(self) -> bool:
        """FREE, NULL_STATE and every PIECE_n state wait for an event."""
        return self.state not in (PS.CLAIMED, PS.ROTATING, PS.CARRIED)

    @property
    def product_state(self) -> ProductState | None:
        """``PIECE_<species>`` when the piece is part of a product, else None."""
        return None if self.species == self.piece_type else ProductState(self.species)

    def joined(self, step: int, species: str) -> None:
        """This piece is part of a new assembly of ``species``."""
        self._now = step
        self.species = species
        self._to(self._assembly_state(species))

    def split(self, step: int, species: str, *, held: bool, handle: bool) -> None:
        """Its assembly broke; it is now in a part of ``species``.

        Args:
            step: The step.
            species: The part's species.
            held: The part hangs from a robot's bar.
            handle: This piece is the part's handle (its top magnet is the
                one a robot holds or would pick up).
        """
        self._now = step
        self.species = species
        self._free_msg = Message(self.piece_id, PIECE, PS.FREE.value, species, self.piece_id)
        if held:
            base = species == self.piece_type
            self._to(PS.CARRIED if base and handle else self._assembly_state(species))
        elif handle:
            self.claimed_by = -1
            self._to(PS.FREE)
        else:
            self._to(self._assembly_state(species))

    def _assembly_state(self, species: str) -> AnyPieceState:
        if species == self.piece_type:
            return PS.NULL_STATE
        return ProductState(species)

    def _to(self, new: AnyPieceState) -> None:
        if new != self.state:
            self._enter(new)

    def _carried(self, s: PieceSensors) -> PieceCommand:
        """CARRIED without the side-magnet rule: the simulation announces bonds."""
        rec = self._from_carrier(s)
        if not s.top_locked:
            return self._back_to_free()
        command = PieceCommand()
        if rec is not None and rec.message.state == CARRIER_STATE:
            command.emit = self._message()
        return command

    def _assembled(self, s: PieceSensors) -> PieceCommand:
        return PieceCommand()

    def _message(self, **extra) -> Message:
        msg = super()._message(**extra)
        if self.species == self.piece_type:
            return msg
        return dataclasses.replace(msg, piece_type=self.species)

    _HANDLERS: ClassVar[dict] = {**PieceController._HANDLERS, PS.CARRIED: _carried}
    _PRODUCT_HANDLER = _assembled
