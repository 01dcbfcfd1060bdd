"""PyBullet backend of the swarm-assembly simulator: arena, Khepera III robots, pieces, magnets.

Public names are re-exported lazily, so that importing ``physics.errors``
(as the command line does for every subcommand) does not load PyBullet.
"""

from __future__ import annotations

import importlib

_EXPORTS = {
    "CONTROL_STEP": "physics.stepping",
    "ConnectorRule": "physics.magnets",
    "HexArena": "physics.arena",
    "PhysicsConfigError": "physics.errors",
    "PhysicsError": "physics.errors",
    "PuzzleConnectorRule": "physics.magnets",
    "Scene": "physics.scene",
    "StepEvents": "physics.stepping",
    "World": "physics.world",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'physics' has no attribute {name!r}")


def __dir__() -> list[str]:
    return __all__
