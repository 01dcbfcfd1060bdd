"""Errors of the physics backend."""


class PhysicsError(ValueError):
    """A physical inconsistency (NaN pose, body outside the arena) or bad physics input."""


class PhysicsConfigError(PhysicsError):
    """Bad input to the physics backend: unknown piece type, non-positive size, no room."""
