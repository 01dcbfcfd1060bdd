"""Agent-based simulation of swarm-robotic assembly (Khepera III robots on PyBullet + SimPy).

The front door::

    from abm import Scenario, run

    result = run(Scenario(robots=4, puzzles=1, duration_s=60))
    result.summary["yield"], result.species, result.events
    result.write("out")

Public names: :class:`Scenario`, :class:`Faults`, :data:`STRATEGIES` (the
strategy names), :func:`run`, :class:`RunResult`, :func:`read_events`,
:func:`example_scenarios`. ``run`` and ``RunResult`` load lazily, so that
importing a submodule does not load the simulation.
"""

from __future__ import annotations

import importlib

from abm.scenario import STRATEGIES, Faults, Scenario, example_scenarios

_LAZY = {
    "run": "abm.results",
    "RunResult": "abm.results",
    "read_events": "abm.outputs.recorder",
}

__all__ = ["STRATEGIES", "Faults", "RunResult", "Scenario", "example_scenarios", "read_events",
           "run"]  # fmt: skip


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'abm' has no attribute {name!r}")
