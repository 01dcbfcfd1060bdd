"""The strategy registry: the one place that maps a strategy name to its parts.

Each entry gives the :class:`~abm.controllers.strategy.Strategy` class and the
robot and piece controller classes that run it. The engine reads
``Strategy.bonds_on_contact`` to add collision bonding (stochastic strategy).
"""

from __future__ import annotations

from dataclasses import dataclass

from abm.controllers.piece import PieceController
from abm.controllers.robot import RobotController
from abm.controllers.stochastic import (
    StochasticPieceController,
    StochasticRobotController,
    StochasticStrategy,
)
from abm.controllers.strategy import PlannedStrategy, PuzzleView, Strategy
from abm.errors import ScenarioError


@dataclass(frozen=True)
class StrategyEntry:
    """A strategy's parts."""

    strategy: type[Strategy]
    robot: type[RobotController]
    piece: type[PieceController]


STRATEGIES: dict[str, StrategyEntry] = {
    "planned": StrategyEntry(PlannedStrategy, RobotController, PieceController),
    "stochastic": StrategyEntry(
        StochasticStrategy, StochasticRobotController, StochasticPieceController
    ),
}
"""Strategy name -> its parts."""

STRATEGY_NAMES: tuple[str, ...] = tuple(STRATEGIES)
"""The strategy names, for validation and ``--strategy`` choices."""


def entry(name: str) -> StrategyEntry:
    """The parts of strategy ``name``.

    Raises:
        ScenarioError: for an unknown name.
    """
    try:
        return STRATEGIES[name]
    except KeyError:
        raise ScenarioError(
            f"strategy={name!r} is unknown; valid: {', '.join(STRATEGY_NAMES)}"
        ) from None


def make_strategy(name: str, puzzle: PuzzleView, **params) -> Strategy:
    """Build strategy ``name`` for a puzzle (``params``: the strategy's keyword arguments)."""
    return entry(name).strategy(puzzle, **params)
