"""Reaction networks of assembly: model objects, ODE / SSA / LNA / CME solvers, fitting, design.

Public names are re-exported lazily (importing the package stays light;
the numba SSA kernel and libsbml load on first use)::

    from reactions import planned_network, report_plan, simulate_ssa, time_grid

    net = planned_network(report_plan(), 10, 0.01)
    table = simulate_ssa(net, time_grid(600.0, 61), 200, seed=1).to_pandas()

See ``docs/reactions.md``.
"""

from __future__ import annotations

import importlib

_EXPORTS = {
    # networks
    "ReactionNetwork": "reactions.network",
    "Reaction": "reactions.network",
    "Species": "reactions.network",
    "make_reaction": "reactions.network",
    "load_network": "reactions.network",
    "network_from_dict": "reactions.network",
    "network_to_toml": "reactions.network",
    # exchange with other tools (SBML)
    "read_sbml": "reactions.sbml",
    "write_sbml": "reactions.sbml",
    "network_from_sbml": "reactions.sbml",
    "network_to_sbml": "reactions.sbml",
    # assembly plans and the networks built from them
    "AssemblyPlan": "reactions.plan",
    "load_plan": "reactions.plan",
    "report_plan": "reactions.plan",
    "planned_network": "reactions.builders",
    "stochastic_network": "reactions.builders",
    "robot_network": "reactions.builders",
    "geometric_rates": "reactions.builders",
    # solvers and their results (each result has .to_pandas())
    "time_grid": "reactions.ssa",
    "solve_ode": "reactions.ode",
    "OdeResult": "reactions.ode",
    "solve_lna": "reactions.lna",
    "LnaResult": "reactions.lna",
    "solve_cme": "reactions.cme",
    "CmeResult": "reactions.cme",
    "simulate_ssa": "reactions.ssa",
    "simulate_path": "reactions.ssa",
    "EnsembleResult": "reactions.ssa",
    # fitting and design
    "fit_event_logs": "reactions.fitting",
    "fit_trajectory_samples": "reactions.fitting",
    "fit_mean_trajectories": "reactions.fitting",
    "optimize_stochastic": "reactions.optimize",
    # the crn command
    "run_crn": "reactions.commands",
    # phase-resolved robot models
    "calibrate": "reactions.phase_model",
    "nominal_model": "reactions.phase_model",
    "load_model": "reactions.phase_model",
    "save_model": "reactions.phase_model",
    "predict": "reactions.phase_model",
    # errors
    "ReactionsError": "reactions.errors",
    "NetworkError": "reactions.errors",
    "SolverError": "reactions.errors",
    "PlanError": "reactions.errors",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'reactions' has no attribute {name!r}")


def __dir__() -> list[str]:
    return __all__
