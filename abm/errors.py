"""Errors of the agent-based simulation."""


class AbmError(ValueError):
    """Base of every error raised by the agent-based simulation."""


class ScenarioError(AbmError):
    """A scenario or its config file is invalid."""


class InvariantError(AbmError):
    """A simulation invariant was violated (names step, agents and rule)."""
