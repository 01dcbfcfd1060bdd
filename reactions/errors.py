"""Errors of the reaction-network package; each names the bad value and what is valid."""


class ReactionsError(ValueError):
    """Base of every error the reactions package raises for bad input or failed solves."""


class PlanError(ReactionsError):
    """An assembly plan is malformed (unknown species, bad composition, cycle...)."""


class NetworkError(ReactionsError):
    """A reaction network is malformed (unknown species, bad equation, bad rate...)."""


class SolverError(ReactionsError):
    """A solver was asked something impossible or failed."""
