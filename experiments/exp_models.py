"""Experiment 4: phase-resolved reaction models against the robot simulation.

1. Sweep the training population (``configs/models.toml``, with event logs)
   and calibrate the phase-resolved model on it
   (:func:`reactions.phase_model.calibrate`: every phase duration and
   success probability from ``events``; encounter constants from geometry,
   the partner search's scaled by the meetings measured in the same events,
   :mod:`reactions.partner_search`; nothing fitted to a yield curve).
2. Sweep each test population of :data:`TEST_POPULATIONS` (other sizes, one
   at least 4x the training one, one in another arena) and predict it with
   three models, no constant changed: ``phase`` (calibrated),
   ``phase_nominal`` (geometry only: phases from the controllers' nominal
   speeds, distances and timeouts) and ``lumped`` (the instantaneous
   robot network of :func:`reactions.builders.robot_network` with geometric
   constants), each by ODE, SSA and LNA.
3. ``merit.csv``: per population, model and method, with 95% intervals from
   resampling the simulation's replicates: NRMSE of the mean yield curve
   (RMSE over the simulation's final mean yield), ratio of the times to half
   the simulation's final mean yield, model sd over simulation sd of the
   completed count at the simulation's time to half yield, and (SSA) the
   two-sample KS test of the completion time of each product (the k-th
   completed puzzle; not completed by the end counts as later than the end).
   ``model.toml`` is the calibrated model, ``curves.csv`` every curve,
   ``models_<R>r_<K>p[_a<radius>].png`` one figure per population.
4. ``locality.csv``: the model calibrated again on the test population of
   twice the training robots, every phase statistic (and the pairing
   factor) beside the training estimate (do the phases depend on the
   population?). ``partner_hazard.csv``: the training runs' meeting hazard
   of compatible searching robots by how long they have searched together
   (a well-mixed search has one hazard).
5. The stochastic strategy likewise (:data:`STOCHASTIC`: 900 s runs; test
   populations :data:`STOCHASTIC_TESTS`; the calibrated and the nominal
   phase model), into ``stochastic/``.

Run: ``python -m experiments.exp_models OUT [--small] [--workers N]``;
:func:`evaluate` does steps 2-3 on sweeps already run.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from scipy import stats

from abm.outputs.palette import MODEL_COLOURS, SPREAD
from experiments import model_compare as mc
from experiments import plots
from experiments import stats as st
from experiments.exp_common import (
    SweepTables,
    existing,
    experiment_main,
    load_config,
    run_experiment_sweep,
    with_overrides,
    write_findings,
)
from experiments.parallel import map_in_processes
from reactions.optimize import first_crossing

NAME = "models"
TEST_POPULATIONS: tuple[tuple[int, int, float | None], ...] = (
    (4, 1, None), (16, 4, None), (32, 8, None), (64, 16, None), (8, 2, 1.6))
"""(robots, puzzles, arena radius or None for the simulation's rule) of the test populations."""
TEST_REPLICATES: dict[tuple[int, int, float | None], int] = {
    (16, 4, None): 90, (32, 8, None): 90, (8, 2, 1.6): 160}
"""Replicates of the planned test populations that need more than the training sweep's
to decide the NRMSE target: at 30 the 97.5th percentile of their NRMSE floor (what a
perfect model shows against n replicates) reached 0.063 (16/4) and 0.115 (1.6 m), and
0.05 needs about 48 and 159 (1/sqrt(n)); 32/8's floor was below, but its NRMSE interval
was not. The others keep the training sweep's count. The first 30 runs of each are the
runs a 30-replicate sweep makes (a replicate's seed depends only on its index), but the
sweep's fingerprint holds its replicates, so a folder written with 30 is not resumed
(use a new output folder). The locality check calibrates on the 16/4 population's 90
runs, so its intervals there are narrower than the training population's 30 runs'."""
SMALL = {"replicates": 2, "base.duration_s": 40.0, "base.sample_interval_s": 4.0,
         "grid": {"robots": [4], "puzzles": [1]}}
SMALL_TESTS: tuple[tuple[int, int, float | None], ...] = ((3, 1, None), (4, 1, 1.2))
STOCHASTIC = {"base.strategy": "stochastic", "base.duration_s": 900.0,
              "base.sample_interval_s": 10.0}
"""The stochastic strategy's sweeps: the training population's settings, but its
assembly takes tens of simulated minutes."""
STOCHASTIC_TESTS: tuple[tuple[int, int, float | None], ...] = (
    (4, 1, None), (16, 4, None), (8, 2, 1.6))
"""Test populations of the stochastic strategy (fewer: its runs are four times longer)."""
SMALL_STOCHASTIC = {"base.strategy": "stochastic"}
SMALL_STOCHASTIC_TESTS: tuple[tuple[int, int, float | None], ...] = ((3, 1, None),)
MODELS = ("phase", "phase_nominal", "lumped")
STOCHASTIC_MODELS = ("phase", "phase_nominal")
"""The lumped robot network is the planned strategy's only."""
STOCHASTIC_METHODS = ("ode", "ssa")
"""No LNA for the stochastic strategy: the SSA gives the sd (the LNA's cost over its
900 s has not been measured since the stepped LNA's fix)."""
METHODS = ("ode", "ssa", "lna")
SSA_TRAJECTORIES = 1000
SMALL_TRAJECTORIES = 100
BOOTSTRAP = 1000
NRMSE_TARGET = 0.05
"""The mean yield curve's NRMSE a prediction should reach (the models' acceptance target)."""


@dataclass
class SimPopulation:
    """A simulated population: its statistics and per-replicate curves."""

    pop: mc.Population
    arena_radius: float | None
    completed: np.ndarray  # (replicates, K) completed count per replicate and time
    completion_times: np.ndarray  # (replicates, possible) time of the k-th product (NaN: not)

    @property
    def label(self) -> str:
        arena = f", arena {self.pop.circumradius:.2f} m" if self.arena_radius else ""
        return f"{self.pop.label}{arena}"

    @property
    def tag(self) -> str:
        arena = f"_a{self.arena_radius:g}" if self.arena_radius else ""
        return f"{self.pop.robots}r_{self.pop.puzzles}p{arena}"


def sim_population(tables: SweepTables, plan, robots: int, puzzles: int,
                   arena_radius: float | None, t_end: float) -> SimPopulation:
    """Statistics, per-replicate completed counts and completion times of one population."""
    pop = mc.population_stats(tables.species, tables.replicates, plan, robots, puzzles,
                              arena_radius, t_end)
    rows = tables.replicates
    runs = rows[(rows["robots"] == robots) & (rows["puzzles"] == puzzles)
                & (rows["status"] == "ok")]["run"].tolist()
    finals = set(plan.finals)
    sp = tables.species[tables.species["run"].isin(runs)
                        & tables.species["species"].astype(str).isin(finals)]
    curves = np.zeros((len(runs), pop.times.size))
    done = np.full((len(runs), max(pop.possible, 0)), np.nan)
    for i, run in enumerate(runs):
        g = sp[sp["run"] == run].groupby("time_s")["count"].sum().sort_index()
        if len(g):
            idx = np.searchsorted(g.index.to_numpy(float), pop.times, side="right") - 1
            curves[i] = np.where(idx >= 0, g.to_numpy(float)[np.clip(idx, 0, None)], 0.0)
        if tables.events is not None:
            ev = tables.events[(tables.events["run"] == run) & (tables.events["kind"] == "bond")]
            t = np.sort(ev[ev["product"].astype(str).isin(finals)]["time_s"].to_numpy(float))
            t = t[t <= t_end][: done.shape[1]]
            done[i, : t.size] = t
    return SimPopulation(pop, arena_radius, curves, done)


def _half_time(times: np.ndarray, curve: np.ndarray, level: float) -> float:
    t = first_crossing(times, curve, level)
    return math.nan if t is None else float(t)


def merit_with_intervals(sim: SimPopulation, mean: np.ndarray, sd: np.ndarray | None,
                         completion: np.ndarray | None, rng: np.random.Generator,
                         bootstrap: int = BOOTSTRAP) -> dict[str, float]:
    """Figures of merit of one model curve against one simulated population, with 95% CIs.

    Intervals resample the simulation's replicates (the model's own SSA
    error, 1000 trajectories, is small beside 30 replicates and is not
    resampled). ``nrmse_floor`` (median, ``_lo``/``_hi`` the 2.5/97.5th
    percentiles) is :func:`_sampling_nrmse` over the same resamples: the NRMSE
    a perfect model would show at this n.
    """
    pop = sim.pop
    poss = max(pop.possible, 1)
    times = pop.times
    n = sim.completed.shape[0]

    def figures(curves: np.ndarray) -> tuple[float, float, float]:
        sim_mean = curves.mean(axis=0) / poss
        final = float(sim_mean[-1])
        if final <= 0:
            return math.nan, math.nan, math.nan
        nrmse = float(np.sqrt(np.mean((mean / poss - sim_mean) ** 2))) / final
        t_sim = _half_time(times, sim_mean, 0.5 * final)
        t_mod = _half_time(times, mean / poss, 0.5 * final)
        ratio = t_mod / t_sim if t_sim > 0 else math.nan
        sd_ratio = math.nan
        if sd is not None and math.isfinite(t_sim) and curves.shape[0] > 1:
            k = int(np.searchsorted(times, t_sim))
            k = min(k, times.size - 1)
            s_sim = float(curves[:, k].std(ddof=1))
            sd_ratio = float(sd[k]) / s_sim if s_sim > 0 else math.nan
        return nrmse, ratio, sd_ratio

    point = figures(sim.completed)
    sim_mean = sim.completed.mean(axis=0) / poss
    boots, floors = [], []
    for _ in range(bootstrap):
        resample = sim.completed[rng.integers(0, n, n)]
        boots.append(figures(resample))
        floors.append(_sampling_nrmse(resample.mean(axis=0) / poss, sim_mean))
    boots = np.array(boots)
    out = {"replicates": n}
    for j, name in enumerate(("nrmse", "t_half_ratio", "sd_ratio_at_half")):
        col = boots[:, j][np.isfinite(boots[:, j])]
        out[name] = point[j]
        out[f"{name}_lo"] = float(np.quantile(col, 0.025)) if col.size else math.nan
        out[f"{name}_hi"] = float(np.quantile(col, 0.975)) if col.size else math.nan
    floors = np.array(floors)
    floors = floors[np.isfinite(floors)]
    out["nrmse_floor"] = float(np.median(floors)) if floors.size else math.nan
    out["nrmse_floor_lo"] = float(np.quantile(floors, 0.025)) if floors.size else math.nan
    out["nrmse_floor_hi"] = float(np.quantile(floors, 0.975)) if floors.size else math.nan
    out["t_half_sim_s"] = _half_time(times, sim_mean, 0.5 * sim_mean[-1]) if sim_mean[-1] else None
    out["final_yield_sim"] = float(sim_mean[-1])
    out["final_yield_model"] = float(mean[-1] / poss)
    if completion is not None and pop.possible:
        late = 10.0 * float(times[-1])  # not completed by the end: later than any completion
        ps = []
        for k in range(pop.possible):
            a = np.nan_to_num(sim.completion_times[:, k], nan=late)
            b = np.nan_to_num(completion[:, k], nan=late)
            ps.append(float(stats.ks_2samp(a, b).pvalue))
        out["ks_p_min"] = min(ps)
        out["ks_p_each"] = ";".join(f"{p:.3g}" for p in ps)
    return out


def _sampling_nrmse(resampled_mean: np.ndarray, sample_mean: np.ndarray) -> float:
    """NRMSE of a resampled mean yield curve against the sample's own mean curve.

    Over bootstrap resamples this is the NRMSE a model equal to the
    simulation's true mean curve would show against ``n`` replicates (the
    sampling error of the mean curve, normalised as the merit's NRMSE is): the
    floor below which no model's NRMSE can be told apart from zero at this n.
    The resampled mean's variance is (n - 1) / n of the sample mean's, so the
    floor reads about 2% low at n = 30. A model's resampled NRMSE is about
    ``sqrt(bias^2 + floor^2)``, which is why its interval leans high.
    """
    final = float(resampled_mean[-1])
    if final <= 0:
        return math.nan
    return float(np.sqrt(np.mean((sample_mean - resampled_mean) ** 2))) / final


def _lumped_prediction(plan, sim: SimPopulation, method: str, seed: int, trajectories: int):
    from reactions.builders import geometric_rates, robot_network

    pop = sim.pop
    geo = geometric_rates(pop.circumradius)
    net = robot_network(plan, pop.puzzles, pop.robots, geo["pickup"], geo["bond"])
    fin = [net.index[s] for s in plan.finals]
    if method == "ode":
        from reactions.ode import solve_ode

        return solve_ode(net, pop.times).counts[:, fin].sum(axis=1), None, None
    if method == "lna":
        from reactions.lna import solve_lna

        res = solve_lna(net, pop.times)
        w = np.zeros(net.n_species)
        w[fin] = 1.0
        var = np.einsum("i,kij,j->k", w, res.cov, w)
        return res.mean[:, fin].sum(axis=1), np.sqrt(np.clip(var, 0, None)), None
    from reactions.ssa import simulate_ssa

    res = simulate_ssa(net, pop.times, trajectories, seed, quantiles=None, event_log=True)
    change = net.stoichiometry[:, fin].sum(axis=1)
    curves = np.empty((trajectories, pop.times.size))
    done = np.full((trajectories, max(pop.possible, 0)), np.nan)
    for i, log in enumerate(res.event_logs):
        cum = np.concatenate([[0.0], np.cumsum(change[log.reactions])])
        curves[i] = cum[np.searchsorted(log.times, pop.times, side="right")]
        t = log.times[change[log.reactions] > 0][: done.shape[1]]
        done[i, : t.size] = t
    return curves.mean(axis=0), curves.std(axis=0, ddof=1), done


def predict_population(model_name: str, method: str, models: dict, plan, sim: SimPopulation,
                       seed: int, trajectories: int):
    """(mean completed, sd or None, SSA completion times or None) on the population's times."""
    from reactions.phase_model import predict

    if model_name == "lumped":
        return _lumped_prediction(plan, sim, method, seed, trajectories)
    pop = sim.pop
    t_end = float(pop.times[-1])
    # the simulation's sampling interval: its times also hold the end times of runs
    # that stopped early, so the smallest gap can be a few milliseconds
    step = float(np.median(np.diff(pop.times))) if pop.times.size > 1 else t_end
    points = max(2, round(t_end / step) + 1)
    pred = predict(models[model_name], pop.robots, pop.puzzles, arena_radius=pop.circumradius,
                   t_end=t_end, points=points, method=method, trajectories=trajectories,
                   seed=seed)
    mean = np.interp(pop.times, pred.times, pred.completed_mean)
    sd = None if method == "ode" else np.interp(pop.times, pred.times, pred.completed_sd)
    return mean, sd, pred.completion_times


def prediction_job(model_file: str, model_name: str, method: str, pop: mc.Population,
                   seed: int, trajectories: int, strategy: str = "planned"):
    """:func:`predict_population` from picklable inputs, for a worker process.

    The calibrated model is read from ``model_file`` (written with exact
    floats), the nominal one and the plan are rebuilt, so a prediction is the
    same in any process.
    """
    from types import SimpleNamespace

    from reactions.phase_model import load_model, nominal_model
    from reactions.plan import report_plan

    plan = report_plan()
    models = {"phase": load_model(model_file), "phase_nominal": nominal_model(plan, strategy)}
    return predict_population(model_name, method, models, plan, SimpleNamespace(pop=pop), seed,
                              trajectories)


def _plot(sim: SimPopulation, curves: dict, path: Path, title: str) -> None:
    pop = sim.pop
    poss = max(pop.possible, 1)
    t = pop.times / 60
    fig, ax = plt.subplots(figsize=(7, 4.2))
    m, s = sim.completed.mean(axis=0) / poss, sim.completed.std(axis=0, ddof=1) / poss
    ax.plot(t, m, color=MODEL_COLOURS["simulation"], lw=2,
            label=f"simulation mean (n={sim.completed.shape[0]})")
    ax.fill_between(t, np.clip(m - s, 0, 1), np.clip(m + s, 0, 1), color=SPREAD, alpha=0.3,
                    label="simulation ± 1 sd")
    for model, (mean, sd) in curves.items():
        ax.plot(t, mean / poss, color=MODEL_COLOURS[model], label=f"{model} (SSA mean)")
        ax.fill_between(t, np.clip((mean - sd) / poss, 0, 1), np.clip((mean + sd) / poss, 0, 1),
                        color=MODEL_COLOURS[model], alpha=0.12)
    ax.set_title(title, fontsize=10)
    ax.set_xlabel("simulated time (min)")
    ax.set_ylabel("yield (completed / possible)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower right")
    plots.save(fig, path)


def evaluate(train: SweepTables, tests: Sequence[tuple[SweepTables, int, int, float | None]],
             out_dir: str | Path, t_end: float, trajectories: int = SSA_TRAJECTORIES,
             bootstrap: int = BOOTSTRAP, seed: int = 0,
             workers: int | None = None, model_names: Sequence[str] = MODELS,
             methods: Sequence[str] = METHODS, strategy: str = "planned",
             training: tuple[int, int, float | None] | None = None) -> pd.DataFrame:
    """Calibrate on ``train``, predict every test population, write merit.csv and curves.csv.

    The predictions (independent, seeded per population) run in ``workers``
    local processes; the results do not depend on their number.
    ``model_names`` and ``methods`` choose among :data:`MODELS` and :data:`METHODS`;
    ``strategy`` is the training runs' (the nominal model is built for it).
    ``training`` (robots, puzzles, arena radius of ``train``) adds the training
    runs themselves as a last population, role ``training`` in merit.csv: an
    in-sample check of the calibration, not a prediction (every other row's
    role is ``test``; the test rows do not change with it).
    """
    from reactions.phase_model import calibrate, save_model
    from reactions.plan import report_plan

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    plan = report_plan()
    model = calibrate([train.folder], plan, bootstrap=bootstrap, seed=seed)
    save_model(model, out / "model.toml")
    rng = np.random.default_rng(seed)
    populations = list(tests) + ([(train, *training)] if training is not None else [])
    sims = [sim_population(tables, plan, robots, puzzles, radius, t_end)
            for tables, robots, puzzles, radius in populations]
    roles = ["test"] * len(tests) + ["training"] * (training is not None)
    calls = [(str(out / "model.toml"), model_name, method, sim.pop, seed + 1000 + i,
              trajectories, strategy)
             for i, sim in enumerate(sims) for model_name in model_names for method in methods]
    predictions = iter(map_in_processes(prediction_job, calls, workers))
    merit_rows, curve_rows = [], []
    for sim, role in zip(sims, roles, strict=True):
        robots, puzzles = sim.pop.robots, sim.pop.puzzles
        label = sim.label if role == "test" else f"{sim.label} (training runs)"
        ssa_curves = {}
        for model_name in model_names:
            for method in methods:
                mean, sd, comp = next(predictions)
                row = merit_with_intervals(sim, mean, sd, comp if method == "ssa" else None,
                                           rng, bootstrap)
                merit_rows.append({"population": label, "role": role, "robots": robots,
                                   "puzzles": puzzles, "arena_radius": sim.pop.circumradius,
                                   "model": model_name, "method": method, **row})
                curve_rows.append(pd.DataFrame({
                    "population": label, "source": f"{model_name}/{method}",
                    "time_s": sim.pop.times, "mean_completed": mean,
                    "sd_completed": sd if sd is not None else 0.0}))
                if method == "ssa":
                    ssa_curves[model_name] = (mean, sd)
        curve_rows.append(pd.DataFrame({
            "population": label, "source": "simulation", "time_s": sim.pop.times,
            "mean_completed": sim.completed.mean(axis=0),
            "sd_completed": sim.completed.std(axis=0, ddof=1) if len(sim.completed) > 1 else 0.0}))
        suffix = "" if role == "test" else "_training"
        _plot(sim, ssa_curves, out / f"models_{sim.tag}{suffix}.png", label)
    merit = pd.DataFrame(merit_rows)
    merit.to_csv(out / "merit.csv", index=False)
    pd.concat(curve_rows, ignore_index=True).to_csv(out / "curves.csv", index=False)
    return merit


PARTNER_PHASE = "PARTNER_SEARCH"
"""The locality table's name of the measured partner search (statistic ``pairing_factor``)."""


def partner_rows(a: dict, b: dict) -> list[list]:
    """The partner-search parameters of two calibrations as :func:`compare_estimates` rows:
    the pooled factor and, where both fitted them, the carrier classes (settling rate,
    settled factor, each bond's fresh factor). ``n_a``/``n_b`` are the meetings behind
    each (a bond's own for its fresh factor, all meetings for the others); a parameter
    either lacks (or has no interval) gives no row."""
    def row(name: str, va, ca, vb, cb, bond: str | None = None) -> list | None:
        if not all(isinstance(v, float | int) and math.isfinite(v) for v in (va, vb)):
            return None
        if ca is None or cb is None:
            return None
        (la, ha), (lb, hb) = ca, cb

        def meetings(check: dict) -> int:
            table = check.get("bonds", {}).get(bond, {}) if bond else check
            return int(table.get("meetings", 0))

        return [PARTNER_PHASE, name, va, la, ha, meetings(a), vb, lb, hb, meetings(b),
                bool(la <= hb and lb <= ha)]

    rows = [row("pairing_factor" if a.get("constant") != "contact_factor" else "contact_factor",
                a.get("factor", math.nan), a.get("factor_ci95"), b.get("factor", math.nan),
                b.get("factor_ci95"))]
    ka, kb = a.get("classes"), b.get("classes")
    if ka and kb:
        for name in ("settle_rate", "settled_factor"):
            rows.append(row(name, ka.get(name, math.nan), ka.get(f"{name}_ci95"),
                            kb.get(name, math.nan), kb.get(f"{name}_ci95")))
        for bond, va in ka.get("bond_factors", {}).items():
            rows.append(row(f"fresh_factor:{bond}", va, ka.get("bond_factors_ci95", {}).get(bond),
                            kb.get("bond_factors", {}).get(bond, math.nan),
                            kb.get("bond_factors_ci95", {}).get(bond), bond))
    return [r for r in rows if r is not None]


def locality(train: SweepTables, other: SweepTables, out_dir: str | Path, labels: tuple[str, str],
             bootstrap: int = BOOTSTRAP, seed: int = 0, small: bool = False,
             quantity: str = "locality") -> dict:
    """Calibrate on a second population too and compare every phase statistic.

    The training estimates are those :func:`evaluate` wrote to ``out_dir/model.toml``
    (same bootstrap and seed); ``train`` gives their run count.

    Writes ``locality.csv`` (:func:`reactions.phase_calibrate.compare_estimates`)
    and returns the finding: how many statistics agree within their 95%
    intervals, and which do not. The phases are local mechanics when they
    agree.
    """
    from reactions.phase_calibrate import compare_estimates
    from reactions.phase_model import calibrate, load_model
    from reactions.plan import report_plan

    a = load_model(Path(out_dir) / "model.toml")  # the training calibration of evaluate()
    b = calibrate([other.folder], report_plan(), bootstrap=bootstrap, seed=seed)
    table = compare_estimates(a.estimates, b.estimates)
    partner = partner_rows(a.partner_check, b.partner_check)
    if partner:
        rows = pd.DataFrame(partner, columns=table.columns)
        table = rows if table.empty else pd.concat([table, rows], ignore_index=True)
        table["agree"] = table["agree"].astype(bool)
    table.insert(0, "population_b", labels[1])
    table.insert(0, "population_a", labels[0])
    table.to_csv(Path(out_dir) / "locality.csv", index=False)
    agree, m = int(table["agree"].sum()), len(table)
    differ = table[~table["agree"]]
    listed = "; ".join(f"{r.phase} {r.statistic} {st.fmt(r.estimate_a)} [{st.fmt(r.ci_low_a)}, "
                       f"{st.fmt(r.ci_high_a)}] vs {st.fmt(r.estimate_b)} [{st.fmt(r.ci_low_b)}, "
                       f"{st.fmt(r.ci_high_b)}]" for r in differ.itertuples())
    runs = (len(train.replicates), len(other.replicates))
    claim = (f"phase statistics (and the partner search's parameters) calibrated on {labels[0]} "
             f"({runs[0]} runs) and on {labels[1]} ({runs[1]} runs) whose 95% intervals "
             f"overlap: {agree} of {m}")
    text = claim + (f"; differ: {listed}" if listed else "; none differs")
    method = (f"run-bootstrap 95% intervals of each statistic, {bootstrap} resamples, seeded; "
              "agree = intervals overlap or equal up to round-off")
    estimate = agree / m if m else None
    if small or not m:
        why = "smoke run" if small else "no phase statistics"
        return st.finding(f"{text}; {why}, not a result.", estimate, None, None, min(runs),
                          method, why, quantity=quantity)
    return st.finding(text + ".", estimate, None, None, min(runs), method, st.OK,
                      quantity=quantity)


def failures(train: SweepTables, out_dir: str | Path, bootstrap: int = BOOTSTRAP,
             seed: int = 0, small: bool = False, strategy: str = "planned") -> list[dict]:
    """Why the training runs' pick-ups and pairings failed: ``failures.csv``
    (:func:`reactions.failure_causes.failure_causes`) and one finding per attempt and
    cause (every state of the attempt together; the stochastic strategy's robots do
    not pair, so its findings are the pick-ups')."""
    from reactions.failure_causes import ANY, failure_causes
    from reactions.sbml import write_text_atomic

    events = train.events if train.events is not None else pd.DataFrame(columns=["run"])
    table = failure_causes([g for _, g in events.groupby("run", sort=True)],
                           bootstrap=bootstrap, seed=seed)
    write_text_atomic(Path(out_dir) / "failures.csv", table.to_csv(index=False))
    method = f"share of the robots' attempts; percentile bootstrap over runs, {bootstrap} resamples"
    out = []
    kinds = ("pick_up",) if strategy == "stochastic" else ("pick_up", "pairing")
    for row in table[(table["state"] == ANY) & table["attempt"].isin(kinds)].itertuples():
        what = "failed" if row.cause == ANY else f"failed by {row.cause}"
        claim = (f"{strategy}, training runs: {row.attempt.replace('_', '-')} attempts that "
                 f"{what} ({row.failures} of {row.attempts})")
        out.append(st.interval_finding(
            claim, row.share, row.share_lo, row.share_hi, int(row.runs), method, smoke=small,
            why_undefined="no attempts", n_of="runs", quantity="failure_share",
            attempt=row.attempt, cause=row.cause, strategy=strategy))
    return out


def partner_search(train: SweepTables, out_dir: str | Path, bootstrap: int = BOOTSTRAP,
                   seed: int = 0, small: bool = False, strategy: str = "planned") -> list[dict]:
    """The search for a partner in the training runs: is it well mixed?

    Writes ``partner_hazard.csv`` (:func:`reactions.partner_search.meeting_hazard`:
    meetings of compatible co-searching robots per pair-second, per co-search
    age, with the geometric constant beside: planned, the radio-range
    pairing constant; stochastic, the contact constant times the runs' mean
    bond probability; ``bond`` is ``all`` for every compatible pair, else the
    plan bond whose pairs the row counts) and returns the findings: the
    calibrated model's factor (``pairing_factor`` or ``contact_factor``, read
    from ``out_dir/model.toml``), each bond's own factor, and the hazard of
    all pairs in the first age bin from 30 s on that has exposure (30-60 s
    where the runs reach it), over the geometric constant.
    """
    from reactions.partner_search import meeting_hazard
    from reactions.phase_calibrate import read_runs
    from reactions.phase_model import arena_radius_for, load_model, run_co_searches
    from reactions.phase_network import Geometry
    from reactions.plan import per_bond, report_plan
    from reactions.rates import hexagon_area

    plan = report_plan()
    stochastic = strategy == "stochastic"
    runs = read_runs([str(train.folder)], arena_radius_for)
    pairs = run_co_searches(runs, plan)
    tables = [meeting_hazard(pairs, bootstrap=bootstrap, seed=seed).assign(bond="all")]
    for j, bond in enumerate(plan.bonds):  # each bond's own hazard by age
        mine = [x[x[:, 3] == j] for x in pairs]
        if sum(len(x) for x in mine):
            tables.append(meeting_hazard(mine, bootstrap=bootstrap, seed=seed)
                          .assign(bond=bond.name))
    table = pd.concat(tables, ignore_index=True)
    table.insert(0, "bond", table.pop("bond"))
    radii = sorted({round(r.arena_radius, 6) for r in runs})
    area = hexagon_area(radii[0])
    if stochastic:  # the contact constant times each bond's probability, over the runs
        probs = [per_bond(plan, r.bond_probability, "bond_probability") for r in runs]
        by_bond = {b.name: float(np.mean([p[b.name] for p in probs])) for b in plan.bonds}
        touch = Geometry().geometric_contact_rate(area)
        geometric = touch * float(np.mean(list(by_bond.values())))
        per_row = table["bond"].map(lambda b: touch * by_bond[b] if b in by_bond else geometric)
    else:
        geometric = Geometry().geometric_pairing_rate(area)
        per_row = geometric
    table.insert(0, "arena_radius", radii[0] if len(radii) == 1 else math.nan)
    table["geometric_per_s"] = per_row
    table.to_csv(Path(out_dir) / "partner_hazard.csv", index=False)
    why = st.SMOKE if small else st.OK
    tail = "; smoke run, not a result." if small else "."
    found = load_model(Path(out_dir) / "model.toml").partner_check
    name = found.get("constant", "contact_factor" if stochastic else "pairing_factor")
    what = ("bonds of compatible carried loads" if stochastic
            else "pairings begun by compatible searching robots")
    out = []
    f = found.get("factor", math.nan)
    lo, hi = found.get("factor_ci95", [math.nan, math.nan])
    method = (f"{what} per pair-second of robots searching together for more than "
              f"{found.get('after_s', 5.0):g} s, over the geometric constant; run-bootstrap 95% "
              f"interval, {bootstrap} resamples")
    out.append(st.finding(
        f"{strategy}: {what} over the well-mixed geometric expectation ({name}, "
        f"{'used by' if found.get('used') else 'recorded in, not used by'} the calibrated "
        f"model): {st.fmt(f)} (95% CI {st.fmt(lo)} to {st.fmt(hi)}; "
        f"{found.get('meetings', 0)} meetings in {st.fmt(found.get('exposure_pair_s'))} "
        f"pair-s; n={len(runs)} runs){tail}", f, lo, hi, len(runs), method, why,
        quantity=name))
    for bond, b in found.get("bonds", {}).items():
        blo, bhi = b.get("factor_ci95", [math.nan, math.nan])
        out.append(st.finding(
            f"{strategy}: {what} of bond {bond} over its geometric expectation: "
            f"{st.fmt(b.get('factor'))} (95% CI {st.fmt(blo)} to {st.fmt(bhi)}; "
            f"{b.get('meetings', 0)} meetings in {st.fmt(b.get('exposure_pair_s'))} pair-s; "
            f"{'used by' if found.get('bonds_used') else 'not used by'} the calibrated model; "
            f"n={len(runs)} runs){tail}", b.get("factor", math.nan), blo, bhi, len(runs),
            method + "; only the pairs whose loads this bond joins", why,
            quantity=f"{name}_{bond}"))
    classes = found.get("classes")
    if classes:
        gain = classes.get("log_likelihood", math.nan) - classes.get("log_likelihood_one_class",
                                                                     math.nan)
        used = "used by" if classes.get("used") else "not used by"
        for key, label in (("settle_rate", "settling rate of a fresh carrier (1/s)"),
                           ("settled_factor", "contact constant of two settled carriers over "
                                              "that of a pair with a fresh one")):
            v = classes.get(key, math.nan)
            clo, chi = classes.get(f"{key}_ci95", [math.nan, math.nan])
            out.append(st.finding(
                f"{strategy}: {label}, fitted to the meetings of co-searching pairs (marginal-"
                f"hazard likelihood): {st.fmt(v)} (95% CI {st.fmt(clo)} to {st.fmt(chi)}; "
                f"log-likelihood {st.fmt(gain)} above the bond factors alone; {used} the "
                f"calibrated model; n={len(runs)} runs){tail}", v, clo, chi, len(runs),
                "maximum of the marginal-hazard likelihood of the meetings per 1 s slice of "
                "co-search time "
                "(reactions.partner_search.carrier_classes); run-bootstrap 95% interval, "
                f"{classes.get('bootstrap', 0)} resamples, each a refit", why, quantity=key))
    table = table[table["bond"] == "all"]
    late = table[(table["age_low_s"] >= 30) & np.isfinite(table["age_high_s"])]
    late = late[late["exposure_pair_s"] > 0]
    if len(late):
        row = late.iloc[0]
        ratio = row.hazard_per_s / geometric
        out.append(st.finding(
            f"{strategy}: meeting hazard of pairs co-searching {row.age_low_s:g}-"
            f"{row.age_high_s:g} s, over the geometric {st.fmt(geometric)}/s: {st.fmt(ratio)} "
            f"(95% CI {st.fmt(row.ci_low / geometric)} to {st.fmt(row.ci_high / geometric)}; "
            f"{row.meetings:.0f} meetings; n={len(runs)} runs){tail}", ratio,
            row.ci_low / geometric, row.ci_high / geometric, len(runs),
            "meetings per pair-second in the age bin; run-bootstrap 95% interval", why,
            quantity=f"late_hazard_ratio_{strategy}"))
    return out


MERIT_NAMES = {"nrmse": "NRMSE of the mean yield curve",
               "t_half_ratio": "time-to-half-yield ratio (model / simulation)",
               "sd_ratio_at_half": "sd ratio at half yield (model / simulation)"}


def merit_findings(merit: pd.DataFrame, small: bool, strategy: str = "planned") -> list[dict]:
    """One finding per population, model (SSA) and figure of merit, with its 95% interval."""
    out = []
    method = (f"percentile bootstrap over the simulation's replicates, {BOOTSTRAP} resamples, "
              "seeded (the model's SSA error is not resampled)")
    floored = set()
    for row in merit[merit["method"] == "ssa"].itertuples():
        role = getattr(row, "role", "test")
        if row.population not in floored:  # one floor per population (its first model's row)
            floored.add(row.population)
            out.append(_floor_finding(row, small, strategy, method))
        for name, words in MERIT_NAMES.items():
            claim = f"{strategy}, {row.population}, {row.model} model (SSA): {words}"
            if role == "training":
                claim += " (in-sample: the calibration's own runs, not a prediction)"
            v, lo, hi = (getattr(row, name), getattr(row, f"{name}_lo"),
                         getattr(row, f"{name}_hi"))
            n = int(row.replicates)
            extra = {"quantity": name, "population": row.population, "model": row.model,
                     "strategy": strategy, "role": role}
            if not math.isfinite(v):
                why = "no completions" if row.final_yield_sim <= 0 else "undefined"
                status = f"{why}: smoke run" if small else why
                out.append(st.finding(f"{claim}: {why} (n={n}); not a result.", None, None, None,
                                      n, method, status, **extra))
            elif small or n < st.MIN_REPLICATES:
                why = "smoke run" if small else "too few replicates for an interval"
                out.append(st.finding(f"{claim}: {st.fmt(v)} (n={n}); {why}, not a result.",
                                      v, lo, hi, n, method, why, **extra))
            else:
                out.append(st.finding(f"{claim}: {st.fmt(v)} (95% CI {st.fmt(lo)} to "
                                      f"{st.fmt(hi)}; n={n}).", v, lo, hi, n, method, st.OK,
                                      **extra))
    return out


def _floor_finding(row, small: bool, strategy: str, method: str) -> dict:
    """The NRMSE a model equal to the simulation's true mean would show at this n."""
    claim = (f"{strategy}, {row.population}: NRMSE a perfect model would show against "
             f"these replicates (sampling error of the simulation's mean curve)")
    v, lo, hi = row.nrmse_floor, row.nrmse_floor_lo, row.nrmse_floor_hi
    n = int(row.replicates)
    extra = {"quantity": "nrmse_floor", "population": row.population,
             "strategy": strategy, "role": getattr(row, "role", "test")}
    how = "median and 2.5-97.5th percentiles over the same resamples; " + method
    if not math.isfinite(v) or small or n < st.MIN_REPLICATES:
        why = "smoke run" if small else ("no completions" if not math.isfinite(v)
                                         else "too few replicates for an interval")
        return st.finding(f"{claim}: {st.fmt(v)} (n={n}); {why}, not a result.", v, lo, hi,
                          n, how, why, **extra)
    def reach(x: float) -> str:
        if x <= NRMSE_TARGET:
            return f"already at n={n}"
        return f"at about {math.ceil(n * (x / NRMSE_TARGET) ** 2)} replicates"

    return st.finding(f"{claim}: median {st.fmt(v)} (95% range {st.fmt(lo)} to {st.fmt(hi)}; "
                      f"n={n}). Down to {NRMSE_TARGET:g}: the median {reach(v)}, the 97.5th "
                      f"percentile {reach(hi)} (extrapolated as 1/sqrt(n)).",
                      v, lo, hi, n, how, st.OK, **extra)


QUESTION = ("How well do rate equations calibrated on one population's event logs (no constant "
            "fitted to a yield curve) predict the yield curves of other populations?")


def settings(small: bool, strategy: str = "planned"
             ) -> tuple[dict, str, tuple[tuple[int, int, float | None], ...]]:
    """A strategy's sweep config, folder prefix and test populations (full or small)."""
    config = load_config(NAME)
    if small:
        config = with_overrides(config, SMALL)
    if strategy == "stochastic":
        return (with_overrides(config, SMALL_STOCHASTIC if small else STOCHASTIC),
                "stochastic_", SMALL_STOCHASTIC_TESTS if small else STOCHASTIC_TESTS)
    return config, "", SMALL_TESTS if small else TEST_POPULATIONS


def run(out_dir: str | Path, small: bool = False, workers: int | None = None,
        scheduler: str | None = None) -> dict:
    """Run experiment 4 into ``out_dir`` and return its metrics."""
    out = Path(out_dir)
    config, prefix, populations = settings(small)
    t_end = float(config["base"]["duration_s"])
    train, tests = _sweeps(config, out, prefix, populations,
                           workers, scheduler, None if small else TEST_REPLICATES)
    trajectories = SMALL_TRAJECTORIES if small else SSA_TRAJECTORIES
    bootstrap = 100 if small else BOOTSTRAP
    training = (int(config["grid"]["robots"][0]), int(config["grid"]["puzzles"][0]), None)
    merit = evaluate(train, tests, out, t_end, trajectories=trajectories, bootstrap=bootstrap,
                     workers=workers, training=training)
    findings = merit_findings(merit, small)
    findings += _nominal_gap(out, train, tests, t_end, training, bootstrap, workers, small)
    other, labels = _second_population(config, tests)
    findings.append(locality(train, other[0], out, labels, bootstrap=bootstrap, small=small))
    findings += partner_search(train, out, bootstrap=bootstrap, small=small)
    findings += failures(train, out, bootstrap=bootstrap, small=small)
    s_config, s_prefix, s_populations = settings(small, "stochastic")
    s_end = float(s_config["base"]["duration_s"])
    s_train, s_tests = _sweeps(s_config, out, s_prefix, s_populations, workers,
                               scheduler)
    s_merit = evaluate(s_train, s_tests, out / "stochastic", s_end, trajectories=trajectories,
                       bootstrap=bootstrap, workers=workers, model_names=STOCHASTIC_MODELS,
                       methods=STOCHASTIC_METHODS, strategy="stochastic", training=training)
    findings += merit_findings(s_merit, small, "stochastic")
    findings += _nominal_gap(out / "stochastic", s_train, s_tests, s_end, training, bootstrap,
                             workers, small, "stochastic")
    findings += partner_search(s_train, out / "stochastic", bootstrap=bootstrap, small=small,
                               strategy="stochastic")
    findings += failures(s_train, out / "stochastic", bootstrap=bootstrap, small=small,
                         strategy="stochastic")
    s_other, s_labels = _second_population(config, s_tests, "stochastic, ")
    findings.append(locality(s_train, s_other[0], out / "stochastic", s_labels,
                             bootstrap=bootstrap, small=small, quantity="locality_stochastic"))
    phase = merit[(merit["model"] == "phase") & (merit["method"] == "ssa")
                  & (merit["role"] == "test")]
    s_phase = s_merit[(s_merit["model"] == "phase") & (s_merit["method"] == "ssa")
                      & (s_merit["role"] == "test")]
    metrics = {"duration_s": t_end, "test_populations": len(tests),
               "training": f"{config['grid']['robots'][0]} robots, "
                           f"{config['grid']['puzzles'][0]} puzzles, "
                           f"{config['replicates']} replicates",
               "phase_nrmse_max": float(phase["nrmse"].max()) if len(phase) else None,
               "stochastic_duration_s": s_end,
               "stochastic_test_populations": len(s_tests),
               "stochastic_phase_nrmse_max": (float(s_phase["nrmse"].max()) if len(s_phase)
                                              else None),
               "merit_rows": int((merit["role"] == "test").sum()),
               "merit_rows_training": int((merit["role"] == "training").sum())}
    s_pops = list(s_populations)
    figures = [*sorted(p.name for p in out.glob("models_*.png")),
               *sorted(f"stochastic/{p.name}" for p in (out / "stochastic").glob("models_*.png"))]
    write_findings(out, "Experiment 4: phase-resolved reaction models against the simulation",
                   f"train {config['grid']}, {config['replicates']} replicates of {t_end:.0f} s; "
                   f"tests {_tests_text(config, small)}; stochastic: "
                   f"{s_end:.0f} s, tests {s_pops}",
                   findings, metrics, question=QUESTION, small=small, figures=figures,
                   data=existing(out, ["merit.csv", "curves.csv", "locality.csv",
                                       "partner_hazard.csv", "nominal_gap.csv", "failures.csv",
                                       "model.toml", "stochastic/merit.csv",
                                       "stochastic/curves.csv", "stochastic/partner_hazard.csv",
                                       "stochastic/nominal_gap.csv", "stochastic/failures.csv",
                                       "stochastic/model.toml"]),
                   configs=existing(out, ["train.toml",
                                          *sorted(p.name for p in out.glob("test_*.toml")),
                                          "stochastic_train.toml",
                                          *sorted(p.name for p in
                                                  out.glob("stochastic_test_*.toml"))]))
    return metrics


def _nominal_gap(out: Path, train: SweepTables, tests: list, t_end: float,
                 training: tuple[int, int, float | None], bootstrap: int,
                 workers: int | None, small: bool, strategy: str = "planned") -> list[dict]:
    """``nominal_gap.csv`` beside ``out``'s model file, and its findings
    (:mod:`experiments.nominal_gap`: the geometry-only model's gap, group by group)."""
    from experiments import nominal_gap

    sims = nominal_gap.populations(train, tests, t_end, training)
    table = nominal_gap.gap_table(out / "model.toml", sims, strategy, bootstrap=bootstrap,
                                  workers=workers)
    nominal_gap.write_gap(table, out)
    return nominal_gap.gap_findings(table, small, strategy)


def _tests_text(config: dict, small: bool) -> str:
    """The planned test populations, each with its replicates: ``4r/1p x30, ...``."""
    pops = SMALL_TESTS if small else TEST_POPULATIONS
    counts = {} if small else TEST_REPLICATES
    return ", ".join(f"{r}r/{k}p" + (f" arena {a:g} m" if a else "")
                     + f" x{counts.get((r, k, a), config['replicates'])}" for r, k, a in pops)


def _second_population(config: dict, tests: list, prefix: str = "") -> tuple[tuple, tuple]:
    """The test population the locality check calibrates on too (twice the training
    robots in the rule's arena, else the largest), and the two populations' labels."""
    robots = int(config["grid"]["robots"][0])
    twice = [t for t in tests if t[1] == 2 * robots and t[3] is None]
    other = twice[0] if twice else max(tests, key=lambda t: t[1])
    labels = (f"{prefix}{robots} robots / {config['grid']['puzzles'][0]} puzzles",
              f"{prefix}{other[1]} robots / {other[2]} puzzles"
              + (f", arena {other[3]:g} m" if other[3] else ""))
    return other, labels


def sweep_name(prefix: str, robots: int, puzzles: int, radius: float | None) -> str:
    """The folder of a test population's sweep: ``[stochastic_]test_16r_4p[_a1.6]``."""
    return f"{prefix}test_{robots}r_{puzzles}p" + (f"_a{radius:g}" if radius else "")


def _sweeps(config: dict, out: Path, prefix: str,
            populations: Sequence[tuple[int, int, float | None]], workers: int | None,
            scheduler: str | None,
            replicates: Mapping[tuple[int, int, float | None], int] | None = None,
            ) -> tuple[SweepTables, list]:
    """The training sweep (``config``) and one sweep per test population (with the
    replicates of ``replicates`` where it names the population, else the config's)."""
    train = run_experiment_sweep(config, out, f"{prefix}train", workers=workers,
                                 scheduler=scheduler)
    tests = []
    for robots, puzzles, radius in populations:
        over = {"grid": {"robots": [robots], "puzzles": [puzzles]}}
        if radius is not None:
            over["base.arena_radius"] = radius
        if replicates and (robots, puzzles, radius) in replicates:
            over["replicates"] = replicates[(robots, puzzles, radius)]
        name = sweep_name(prefix, robots, puzzles, radius)
        tables = run_experiment_sweep(with_overrides(config, over), out, name, workers=workers,
                                      scheduler=scheduler)
        tests.append((tables, robots, puzzles, radius))
    return train, tests


def main(argv: list[str] | None = None) -> int:
    """Command-line entry: ``python -m experiments.exp_models OUT [--small] [--workers N]``."""
    return experiment_main(run, "python -m experiments.exp_models", argv)


if __name__ == "__main__":
    sys.exit(main())
