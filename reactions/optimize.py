"""Design of the stochastic network: bond probabilities and detachment rates.

The report's stochastic scenario lets pieces decide on each encounter
whether to stay bonded; "the probabilities will be designed to maximize
convergence to a large number of complete assemblies while minimizing the
number of reactions still occurring at equilibrium". :func:`optimize_stochastic`
chooses, per bond (or one for all bonds), the bond probability ``p`` in
[0, 1] and the detachment rate ``d`` (1/s) of
:func:`~reactions.builders.stochastic_network`, with the rate equations as
the model of the expected counts:

* ``objective="finals"``: maximise the expected yield at the horizon
  ``T`` (finals / the most the pieces allow);
* ``objective="time"``: minimise the time at which the expected finals
  reach ``target_yield`` (searched up to ``T``; a shortfall is penalised).

Both subtract ``flux_weight`` times the equilibrium flux, the number of
reactions (forward + backward, all bonds) per second still firing at
equilibrium, scaled to "reactions per achievable final product over the
horizon": ``flux * T / max_products``. Equilibrium is the rate-equation
state at ``equilibrium_factor * T``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from scipy import optimize

from reactions.builders import _base_counts, stochastic_network
from reactions.errors import SolverError
from reactions.network import ReactionNetwork
from reactions.ode import solve_ode
from reactions.plan import AssemblyPlan

OBJECTIVES = ("finals", "time")
#: Starting points (p, d / max_detachment) of the local searches.
STARTS = ((1.0, 0.0), (1.0, 0.05), (0.5, 0.2))


@dataclass
class OptimizationResult:
    """Optimum of :func:`optimize_stochastic`.

    Attributes:
        bond_probability: Optimal probability per bond name.
        detachment_rate: Optimal detachment rate (1/s) per bond name.
        objective: Value of the minimised objective.
        expected_finals: Expected finals at the horizon (rate equations).
        yield_at_horizon: ``expected_finals / max_products``.
        time_to_target: First time (s) the expected yield reaches the target, or None.
        equilibrium_flux: Reactions per second still firing at equilibrium.
        times: Times (s) of the yield curve, 0..T.
        finals: Expected finals at ``times`` (the yield curve, in products).
        network: The optimal network.
        evaluations: Objective evaluations used.
    """

    bond_probability: dict[str, float]
    detachment_rate: dict[str, float]
    objective: float
    expected_finals: float
    yield_at_horizon: float
    time_to_target: float | None
    equilibrium_flux: float
    times: np.ndarray
    finals: np.ndarray
    network: ReactionNetwork
    evaluations: int


def _finals_index(plan: AssemblyPlan, net: ReactionNetwork) -> list[int]:
    return [net.index[s] for s in plan.finals]


def first_crossing(times: np.ndarray, values: np.ndarray, level: float) -> float | None:
    """First time a curve reaches ``level`` (linear interpolation), or ``None``."""
    times, values = np.asarray(times, float), np.asarray(values, float)
    above = np.flatnonzero(values >= level)
    if above.size == 0:
        return None
    i = int(above[0])
    if i == 0:
        return float(times[0])
    v0, v1 = values[i - 1], values[i]
    frac = (level - v0) / (v1 - v0) if v1 != v0 else 0.0
    return float(times[i - 1] + frac * (times[i] - times[i - 1]))


def evaluate_design(
    plan: AssemblyPlan,
    net: ReactionNetwork,
    horizon: float,
    points: int = 101,
    equilibrium_factor: float = 100.0,
    target_yield: float = 0.9,
) -> dict:
    """Yield curve, horizon yield, time to target and equilibrium flux of a network."""
    times = np.linspace(0.0, horizon, points)
    fin = _finals_index(plan, net)
    sol = solve_ode(net, times, rtol=1e-7, atol=1e-9)
    finals = sol.counts[:, fin].sum(axis=1)
    best = plan.max_products(_counts_of(plan, net))
    eq = solve_ode(net, np.array([0.0, equilibrium_factor * horizon]), rtol=1e-7, atol=1e-9)
    from reactions.ode import RateEquations

    flux = float(RateEquations(net).rates(np.clip(eq.counts[-1], 0.0, None)).sum())
    return {
        "times": times,
        "finals": finals,
        "max_products": best,
        "yield": float(finals[-1] / best) if best else 0.0,
        "time_to_target": first_crossing(times, finals, target_yield * best) if best else None,
        "equilibrium_flux": flux,
    }


def _counts_of(plan: AssemblyPlan, net: ReactionNetwork) -> dict[str, int]:
    totals = dict.fromkeys(plan.base_species, 0)
    for s, n in net.initial_counts().items():
        for b, c in plan.composition.get(s, {}).items():  # robot species hold nothing at t = 0
            totals[b] += c * n
    return totals


def optimize_stochastic(
    plan: AssemblyPlan,
    counts: int | Mapping[str, int],
    encounter_rate: float,
    horizon: float,
    objective: str = "finals",
    target_yield: float = 0.9,
    flux_weight: float = 0.01,
    max_detachment: float = 1.0,
    per_bond: bool = True,
    equilibrium_factor: float = 100.0,
    points: int = 101,
    max_evaluations: int = 2000,
    phase_params=None,
    robots: int | None = None,
    area: float | None = None,
) -> OptimizationResult:
    """Bond probabilities and detachment rates that optimise the assembly.

    Args:
        plan: The assembly plan.
        counts: Puzzles' worth (int) or base piece counts.
        encounter_rate: Encounter rate constant (per second per pair).
        horizon: Horizon T (s).
        objective: ``"finals"`` (max yield at T) or ``"time"`` (min time to target).
        target_yield: Target yield for ``"time"`` (fraction of the most possible).
        flux_weight: Weight of the equilibrium-flux penalty (0: none).
        max_detachment: Upper bound of the detachment rates (1/s).
        per_bond: One (p, d) per bond; False: one pair shared by all bonds.
        equilibrium_factor: Equilibrium is taken at this multiple of T.
        points: Points of the yield curve.
        max_evaluations: Budget of objective evaluations.
        phase_params: Optional :class:`reactions.phase_network.PhaseParameters`
            (e.g. ``load_model(path).params``): the model of the expected counts
            is then the phase-resolved robot network of the stochastic strategy
            (:func:`reactions.phase_network.phase_network`) with ``robots``
            robots in an arena of ``area`` m^2; ``encounter_rate`` is unused
            (its contact constant comes from the parameters' geometry).
        robots: Robots (with ``phase_params``).
        area: Arena area in m^2 (with ``phase_params``).

    Raises:
        SolverError: on a bad objective, horizon, weight or bound, or
            ``phase_params`` without ``robots`` and ``area``.
    """
    if objective not in OBJECTIVES:
        raise SolverError(f"unknown objective {objective!r}; valid: {', '.join(OBJECTIVES)}")
    if not (np.isfinite(horizon) and horizon > 0):
        raise SolverError(f"horizon must be finite and > 0 (s), got {horizon!r}")
    if not 0 < target_yield <= 1:
        raise SolverError(f"target_yield must lie in (0, 1], got {target_yield!r}")
    if flux_weight < 0 or not max_detachment > 0:
        raise SolverError("flux_weight must be >= 0 and max_detachment > 0")
    if phase_params is not None and (robots is None or area is None):
        raise SolverError("the phase-resolved model needs robots and area (m^2)")
    base = _base_counts(plan, counts)
    names = [b.name for b in plan.bonds]
    nb = len(names) if per_bond else 1
    evals = 0

    def design(v: np.ndarray) -> ReactionNetwork:
        p = np.clip(v[:nb], 0.0, 1.0)
        d = np.clip(v[nb:], 0.0, max_detachment)
        if not per_bond:
            p, d = np.repeat(p, len(names)), np.repeat(d, len(names))
        probs = dict(zip(names, p.tolist(), strict=True))
        detach = dict(zip(names, d.tolist(), strict=True))
        if phase_params is not None:
            from reactions.phase_network import phase_network

            return phase_network(plan, phase_params, robots, base, area, "stochastic",
                                 probs, detach).network
        return stochastic_network(plan, base, probs, encounter_rate, detach)

    def score(v: np.ndarray) -> float:
        nonlocal evals
        evals += 1
        ev = evaluate_design(plan, design(v), horizon, points, equilibrium_factor, target_yield)
        best = max(ev["max_products"], 1)
        penalty = flux_weight * ev["equilibrium_flux"] * horizon / best
        if objective == "finals":
            return -ev["yield"] + penalty
        t = ev["time_to_target"]
        if t is None:  # not reached: beyond the horizon, graded by the shortfall
            return 1.0 + (target_yield - ev["yield"]) + penalty
        return t / horizon + penalty

    bounds = [(0.0, 1.0)] * nb + [(0.0, max_detachment)] * nb
    opts = {"maxfev": max_evaluations // len(STARTS), "xtol": 1e-4, "ftol": 1e-7}
    res = None
    for p0, d0 in STARTS:  # a few starts: the landscape has plateaus (p = 0, no reactions)
        x0 = np.concatenate([np.full(nb, p0), np.full(nb, d0 * max_detachment)])
        trial = optimize.minimize(score, x0, method="Powell", bounds=bounds, options=opts)
        if res is None or trial.fun < res.fun:
            res = trial
    net = design(res.x)
    ev = evaluate_design(plan, net, horizon, points, equilibrium_factor, target_yield)
    k = len(names)
    p = np.repeat(res.x[:nb], k // nb) if not per_bond else res.x[:nb]
    d = np.repeat(res.x[nb:], k // nb) if not per_bond else res.x[nb:]
    return OptimizationResult(
        bond_probability={n: float(np.clip(v, 0, 1)) for n, v in zip(names, p, strict=True)},
        detachment_rate={
            n: float(np.clip(v, 0, max_detachment)) for n, v in zip(names, d, strict=True)
        },
        objective=float(res.fun),
        expected_finals=float(ev["finals"][-1]),
        yield_at_horizon=ev["yield"],
        time_to_target=ev["time_to_target"],
        equilibrium_flux=ev["equilibrium_flux"],
        times=ev["times"],
        finals=ev["finals"],
        network=net,
        evaluations=evals,
    )
