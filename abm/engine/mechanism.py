"""The plug for per-step mechanisms: collision bonding and faults (``abm/mechanisms``).

A mechanism gets a :class:`MechanismContext`, the parts of the run it may read
and change, and implements :class:`Mechanism`; the simulation calls its hooks
in a fixed place of every control step (``docs/simulation.md``):
``before_step`` before the robots' sensors, ``after_world`` after the world's
step (before its lock and unlock events are booked), ``after_events`` after
them (before the radio routes), and ``summary`` for ``summary.json``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:
    import numpy as np

    from abm.controllers.strategy import Strategy
    from abm.engine.assemblies import AssemblyBook
    from abm.engine.bodies import BodyInterface
    from abm.engine.piece_agents import PieceAgents
    from abm.engine.radio import RadioMedium
    from abm.engine.scheduler import ControlClock
    from abm.outputs.recorder import Recorder
    from abm.scenario import Scenario
    from physics.puzzle import Puzzle
    from physics.world import World
    from reactions.plan import AssemblyPlan


@dataclass
class MechanismContext:
    """What a mechanism may read and change in a run.

    Attributes:
        scenario, plan, puzzle, strategy: What the run simulates.
        world, body: The physics world and its adapter.
        book: The assembly book (species, groups, holdings).
        robots: The robot controllers; ``pieces`` the piece agents.
        radio, recorder, clock: The radio medium, the outputs, the SimPy clock.
        agent_rng: The run's generator for agent-level draws.
        n_robots: Number of robots.
        broken_robots: Robots that broke down (written by the faults mechanism,
            read by the others: a broken robot takes part in nothing).
    """

    scenario: Scenario
    plan: AssemblyPlan
    puzzle: Puzzle
    strategy: Strategy
    world: World
    body: BodyInterface
    book: AssemblyBook
    robots: list
    pieces: PieceAgents
    radio: RadioMedium
    recorder: Recorder
    clock: ControlClock
    agent_rng: np.random.Generator
    n_robots: int
    broken_robots: set[int] = field(default_factory=set)


class Mechanism(Protocol):
    """The hooks of a per-step mechanism (module docstring)."""

    def before_step(self, k: int, now: int) -> None:
        """Before the robots' sensors of step ``k`` (``now`` its end, ms)."""

    def after_world(self, k: int, now: int, events: Any) -> None:
        """After the world's step, before its events are booked."""

    def after_events(self, k: int, now: int) -> None:
        """After the events are booked, before the radio routes."""

    def summary(self) -> dict:
        """Entries for ``summary.json``."""
