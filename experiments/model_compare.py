"""Reaction models of a population and their figures of merit against the simulation.

Used by experiment 4 (:mod:`experiments.exp_models`). Three models of
planned assembly, each solved three ways (ODE mean; SSA ensemble mean and sd;
LNA mean and sd):

- ``geometric``: the robot-level network of :func:`reactions.builders.robot_network`
  with pick-up and bond constants from the arena's geometry
  (:func:`reactions.builders.geometric_rates`): no free parameter;
- ``fitted_lsq``: the same network with its pick-up and bond constants fitted
  (least squares, log-parameters) to the mean species curves of the training
  population, then moved to other arenas as ``k * A_train / A`` (encounter
  constants scale with 1/area);
- ``fitted_mle``: the piece-level planned network with one constant per
  bond, fitted by maximum likelihood (firings over integrated propensity,
  :func:`reactions.fitting.fit_event_logs`) from the bond events of the
  training population's runs, moved to other arenas the same way.

Figures of merit (per population, model, method): ``nrmse`` — RMSE of the
model's mean yield curve against the simulation's mean, divided by the
simulation's final mean yield (or by 1 when that is 0); ``sd_ratio`` — model
sd over simulation sd of the completed count at the end; ``t_half`` — the
time each mean yield curve first reaches half of the simulation's final mean
yield.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import optimize

from reactions.optimize import first_crossing

SSA_TRAJECTORIES = 1000


@dataclass
class Population:
    """One population of the sweep with its simulation statistics.

    Attributes:
        robots: Robots.
        puzzles: Puzzles' worth of pieces.
        area: Arena floor area (m^2).
        circumradius: Arena circumradius (m).
        times: Sample times (s).
        species_mean: Mean count per plan species, (K, n_plan_species) DataFrame.
        finals_mean: Mean completed count over time (K,).
        finals_sd: Its sd across replicates (K,).
        possible: Finals the pieces allow.
        replicates: Replicates behind the statistics.
    """

    robots: int
    puzzles: int
    area: float
    circumradius: float
    times: np.ndarray
    species_mean: pd.DataFrame
    finals_mean: np.ndarray
    finals_sd: np.ndarray
    possible: int
    replicates: int

    @property
    def label(self) -> str:
        """``"8 robots, 2 puzzles"``."""
        return f"{self.robots} robots, {self.puzzles} puzzles"


def arena_for(robots: int, puzzles: int, arena_radius: float | None) -> tuple[float, float]:
    """(circumradius, area) of the arena the simulation uses for a population."""
    from physics.arena import HexArena
    from reactions.rates import hexagon_area

    pieces = 5 * puzzles
    radius = (arena_radius if arena_radius is not None
              else HexArena.for_population(robots, pieces).circumradius)
    return float(radius), float(hexagon_area(radius))


def population_stats(species: pd.DataFrame, rows: pd.DataFrame, plan, robots: int,
                     puzzles: int, arena_radius: float | None,
                     t_end: float | None = None) -> Population:
    """Simulation mean and sd of one population from a sweep's tables (up to ``t_end``)."""
    sel = rows[(rows["robots"] == robots) & (rows["puzzles"] == puzzles)
               & (rows["status"] == "ok")]
    sp = species[species["run"].isin(sel["run"])]
    wide = sp.pivot_table(index=["time_s", "run"], columns="species", values="count",
                          aggfunc="last").reset_index()
    # Runs that stopped early (every puzzle complete) hold their last value.
    times = np.sort(wide["time_s"].unique())
    if t_end is not None and times[-1] < t_end:
        times = np.append(times, float(t_end))
    filled = []
    for _run, g in wide.groupby("run"):
        g = g.set_index("time_s").reindex(times).ffill()
        filled.append(g)
    stacked = pd.concat(filled, keys=range(len(filled)))
    species_cols = [s for s in plan.species if s in stacked.columns]
    mean = stacked.groupby(level=1)[species_cols].mean()
    finals = stacked[list(plan.finals)].sum(axis=1)
    fmean = finals.groupby(level=1).mean().to_numpy()
    fsd = finals.groupby(level=1).std(ddof=1).fillna(0.0).to_numpy()
    radius, area = arena_for(robots, puzzles, arena_radius)
    possible = int(sel["possible"].iloc[0]) if len(sel) else plan.max_products(
        plan.puzzles_worth(puzzles))
    return Population(robots, puzzles, area, radius, times, mean, fmean, fsd, possible,
                      len(sel))


def _robot_net(plan, pop: Population, pickup: float, bond: float | Mapping[str, float]):
    from reactions.builders import robot_network

    return robot_network(plan, pop.puzzles, pop.robots, pickup, bond)


def _aggregate(plan, species: tuple[str, ...], counts: np.ndarray) -> dict[str, np.ndarray]:
    from experiments.crn_job import plan_species_counts

    return plan_species_counts(plan, species, counts)


def fit_lsq(plan, pop: Population, start: Mapping[str, float]) -> dict[str, float]:
    """Least-squares pick-up and bond constants of the robot network on ``pop``'s means."""
    from reactions.ode import solve_ode

    observed = pop.species_mean.to_numpy()
    cols = list(pop.species_mean.columns)
    scale = max(1.0, float(observed.max()))

    def residuals(logk: np.ndarray) -> np.ndarray:
        net = _robot_net(plan, pop, math.exp(logk[0]), math.exp(logk[1]))
        sol = solve_ode(net, pop.times, rtol=1e-6, atol=1e-8)
        agg = _aggregate(plan, net.species, sol.counts)
        model = np.stack([agg[c] for c in cols], axis=1)
        return ((model - observed) / scale).ravel()

    x0 = np.log([start["pickup"], start["bond"]])
    res = optimize.least_squares(residuals, x0, bounds=(x0 - 8, x0 + 8), xtol=1e-6,
                                 max_nfev=200)
    return {"pickup": float(math.exp(res.x[0])), "bond": float(math.exp(res.x[1]))}


def event_logs(events: pd.DataFrame, rows: pd.DataFrame, net, plan, robots: int,
               puzzles: int) -> list:
    """Piece-level event logs (plan bonds) of one population's replicates."""
    from reactions.ssa import EventLog

    index = {r.name: j for j, r in enumerate(net.reactions)}
    sel = rows[(rows["robots"] == robots) & (rows["puzzles"] == puzzles)
               & (rows["status"] == "ok")]
    logs = []
    for run in sel["run"]:
        ev = events[(events["run"] == run) & (events["kind"] == "bond")]
        reactions = [index[plan.bond_producing(str(p)).name] for p in ev["product"]]
        logs.append(EventLog(ev["time_s"].to_numpy(float), np.asarray(reactions, np.int64)))
    return logs


def fit_mle(plan, logs: list, counts: int, t_end: float,
            fallback: float) -> tuple[dict[str, float], pd.DataFrame]:
    """Per-bond MLE constants with 95% intervals; unidentifiable bonds get ``fallback``."""
    from scipy import stats as st

    from reactions.builders import planned_network
    from reactions.fitting import integrated_propensities

    net = planned_network(plan, counts, 1.0)
    n = np.zeros(net.n_reactions)
    big_h = np.zeros(net.n_reactions)
    for log in logs:
        c, h = integrated_propensities(net, log, t_end)
        n += c
        big_h += h
    rows = []
    rates = {}
    for j, r in enumerate(net.reactions):
        if big_h[j] > 0:
            k = n[j] / big_h[j]
            lo = (st.chi2.ppf(0.025, 2 * n[j]) / 2 / big_h[j]) if n[j] > 0 else 0.0
            hi = st.chi2.ppf(0.975, 2 * n[j] + 2) / 2 / big_h[j]
            if n[j] == 0:
                k = fallback
        else:
            k, lo, hi = fallback, float("nan"), float("nan")
        rates[r.name] = float(k)
        rows.append({"reaction": r.name, "firings": int(n[j]), "exposure_pair_s": big_h[j],
                     "rate": k, "ci95_low": lo, "ci95_high": hi,
                     "identified": bool(big_h[j] > 0 and n[j] > 0)})
    return rates, pd.DataFrame(rows)


def solve_three(plan, net, times: np.ndarray, seed: int) -> dict[str, dict[str, np.ndarray]]:
    """ODE, SSA and LNA of a network: completed-count mean and sd over ``times``."""
    from reactions.lna import solve_lna
    from reactions.ode import solve_ode
    from reactions.ssa import simulate_ssa

    fin = [net.index[s] for s in plan.finals]
    ode = solve_ode(net, times)
    ssa = simulate_ssa(net, times, SSA_TRAJECTORIES, seed, quantiles=None)
    lna = solve_lna(net, times)
    w = np.zeros(net.n_species)
    w[fin] = 1.0
    lna_var = np.einsum("i,kij,j->k", w, lna.cov, w)
    ssa_sd = np.sqrt(np.clip(ssa.var[:, fin].sum(axis=1), 0, None)) if len(fin) == 1 else None
    if ssa_sd is None:  # several finals: sd of their sum needs covariances; use the sum of sds
        ssa_sd = ssa.sd[:, fin].sum(axis=1)
    return {"ode": {"mean": ode.counts[:, fin].sum(axis=1), "sd": np.zeros(times.size)},
            "ssa": {"mean": ssa.mean[:, fin].sum(axis=1), "sd": ssa_sd},
            "lna": {"mean": lna.mean[:, fin].sum(axis=1), "sd": np.sqrt(np.clip(lna_var, 0, None))}}


def merit(pop: Population, mean: np.ndarray, sd: np.ndarray) -> dict[str, float | None]:
    """NRMSE of the mean yield curve, sd ratio at the end, times to half yield."""
    poss = max(pop.possible, 1)
    sim_y, mod_y = pop.finals_mean / poss, mean / poss
    final = float(sim_y[-1])
    rmse = float(np.sqrt(np.mean((mod_y - sim_y) ** 2)))
    half = 0.5 * final
    sim_sd_end = float(pop.finals_sd[-1])
    return {"rmse_yield": rmse, "nrmse": rmse / final if final > 0 else rmse,
            "sd_ratio": float(sd[-1]) / sim_sd_end if sim_sd_end > 0 else None,
            "t_half_sim_s": first_crossing(pop.times, sim_y, half) if final > 0 else None,
            "t_half_model_s": first_crossing(pop.times, mod_y, half) if final > 0 else None,
            "final_yield_sim": final, "final_yield_model": float(mod_y[-1])}
