"""Reaction networks of assembly: model objects, ODE / SSA / LNA / CME solvers, fitting, design.

Public names are re-exported lazily (importing the package stays light;
the numba SSA kernel loads on first use). See ``docs/reactions.md``.
"""

from __future__ import annotations

import importlib

_EXPORTS = {
    "ReactionNetwork": "reactions.network",
    "Reaction": "reactions.network",
    "Species": "reactions.network",
    "load_network": "reactions.network",
    "make_reaction": "reactions.network",
    "planned_network": "reactions.builders",
    "stochastic_network": "reactions.builders",
    "robot_network": "reactions.builders",
    "geometric_rates": "reactions.builders",
    "solve_ode": "reactions.ode",
    "solve_lna": "reactions.lna",
    "solve_cme": "reactions.cme",
    "simulate_ssa": "reactions.ssa",
    "simulate_path": "reactions.ssa",
    "fit_event_logs": "reactions.fitting",
    "fit_trajectory_samples": "reactions.fitting",
    "fit_mean_trajectories": "reactions.fitting",
    "optimize_stochastic": "reactions.optimize",
    "run_crn": "reactions.commands",
    "phase_network": "reactions.phase_network",
    "calibrate": "reactions.phase_model",
    "nominal_model": "reactions.phase_model",
    "load_model": "reactions.phase_model",
    "save_model": "reactions.phase_model",
    "predict": "reactions.phase_model",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'reactions' has no attribute {name!r}")


def __dir__() -> list[str]:
    return __all__
