"""PyBullet backend of the swarm-assembly simulator: arena, Khepera III robots, pieces, magnets."""

from physics.arena import HexArena
from physics.errors import PhysicsConfigError, PhysicsError
from physics.magnets import ConnectorRule, PuzzleConnectorRule
from physics.stepping import CONTROL_STEP, StepEvents
from physics.world import World

__all__ = [
    "CONTROL_STEP",
    "ConnectorRule",
    "HexArena",
    "PhysicsConfigError",
    "PhysicsError",
    "PuzzleConnectorRule",
    "StepEvents",
    "World",
]
