"""Experiment 5: the optimised stochastic network run in the robot simulation.

1. :func:`reactions.optimize.optimize_stochastic` chooses per bond the bond
   probability and the detachment rate (1/s) that maximise the expected yield
   at the horizon, with the encounter constant of the simulated arena's
   geometry (robot-robot encounters: carried pieces meet when robots meet).
2. The robot simulation runs the stochastic strategy from
   ``configs/optimise.toml`` twice: with the default parameters (bond
   probability 0.5, the strategy's default detachment rate) and with the
   optimum's per-bond ``bond_prob`` and ``detach_rate`` tables, which map one
   to one onto the network's reactions.
3. Outputs: ``optimum.json`` (and ``optimum_per_bond.csv``), ``prediction.csv``
   (rate-equation yield curves of both designs), ``yield_curves.csv``,
   ``final_yield.csv`` and ``optimised_vs_default.png`` (simulation mean ± sd
   and 5-95% beside the predictions).

Needs the stochastic strategy: without it, a one-line
``ConfigError`` says so before anything runs.

Run: ``python -m experiments.exp_optimise OUT [--small] [--workers N]``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pandas as pd

from experiments import plots
from experiments import stats as st
from experiments.abm_job import require_stochastic
from experiments.exp_common import (
    clean,
    existing,
    experiment_main,
    load_config,
    run_experiment_sweep,
    with_overrides,
    write_findings,
)
from experiments.model_compare import arena_for

NAME = "optimise"
DEFAULT_BOND_PROB = 0.5
DEFAULT_DETACHMENT = 3.125e-4
"""The stochastic strategy's default detachment rate (1/s), abm.controllers.stochastic."""
SMALL = {"replicates": 1, "base.duration_s": 30.0, "base.sample_interval_s": 5.0,
         "base.robots": 4, "base.puzzles": 1}


QUESTION = ("Do the bond probabilities and detachment rates that maximise the stochastic "
            "network's predicted yield also raise the yield of the robot simulation?")


def run(out_dir: str | Path, small: bool = False, workers: int | None = None,
        scheduler: str | None = None) -> dict:
    """Run experiment 5 into ``out_dir`` and return its metrics.

    Raises:
        ConfigError: If the stochastic strategy is not available in ``abm``.
    """
    require_stochastic()
    from reactions.builders import geometric_rates, stochastic_network
    from reactions.optimize import evaluate_design, optimize_stochastic
    from reactions.plan import report_plan

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    config = load_config(NAME)
    if small:
        config = with_overrides(config, SMALL)
    base = config["base"]
    plan = report_plan()
    robots, puzzles, horizon = int(base["robots"]), int(base["puzzles"]), float(base["duration_s"])
    radius, _area = arena_for(robots, puzzles, base.get("arena_radius"))
    encounter = geometric_rates(radius)["bond"]
    best = optimize_stochastic(plan, puzzles, encounter, horizon, objective="finals",
                               per_bond=True, max_evaluations=300 if small else 2000)
    default_net = stochastic_network(plan, puzzles, DEFAULT_BOND_PROB, encounter,
                                     DEFAULT_DETACHMENT)
    default = evaluate_design(plan, default_net, horizon)
    per_bond = pd.DataFrame({"bond": list(best.bond_probability),
                             "bond_prob": list(best.bond_probability.values()),
                             "detach_rate_per_s": [best.detachment_rate[b]
                                                   for b in best.bond_probability]})
    per_bond.to_csv(out / "optimum_per_bond.csv", index=False)
    optimum = {"bond_probability": best.bond_probability,
               "detachment_rate_per_s": best.detachment_rate,
               "encounter_rate_per_s": encounter, "arena_circumradius_m": radius,
               "predicted_yield_optimum": best.yield_at_horizon,
               "predicted_yield_default": default["yield"],
               "equilibrium_flux_optimum": best.equilibrium_flux,
               "equilibrium_flux_default": default["equilibrium_flux"]}
    (out / "optimum.json").write_text(json.dumps(clean(optimum), indent=2) + "\n")
    poss = max(plan.max_products(plan.puzzles_worth(puzzles)), 1)
    prediction = pd.concat([
        pd.DataFrame({"design": "optimum", "time_s": best.times, "yield": best.finals / poss}),
        pd.DataFrame({"design": "default", "time_s": default["times"],
                      "yield": default["finals"] / poss})])
    prediction.to_csv(out / "prediction.csv", index=False)

    designs = {
        "default": {"base.bond_prob": DEFAULT_BOND_PROB, "base.detach_rate": DEFAULT_DETACHMENT},
        "optimum": {"base.bond_prob": {k: round(v, 6) for k, v in best.bond_probability.items()},
                    "base.detach_rate": {k: round(v, 8)
                                         for k, v in best.detachment_rate.items()}},
    }
    rows, species = [], []
    for design, overrides in designs.items():
        tables = run_experiment_sweep(with_overrides(config, overrides), out, design,
                                      workers=workers, scheduler=scheduler)
        rows.append(tables.replicates.assign(design=design))
        species.append(tables.species.assign(design=design))
    all_rows = pd.concat(rows, ignore_index=True)
    all_rows["run"] = all_rows["design"] + "/" + all_rows["run"].astype(str)
    all_species = pd.concat(species, ignore_index=True)
    all_species["run"] = all_species["design"] + "/" + all_species["run"].astype(str)
    ok = all_rows[all_rows["status"] == "ok"]
    curves = plots.yield_curves(all_species.drop(columns="design"), ok, plan.finals)
    stats = plots.curve_stats(curves, by=["design"], t_end=horizon)
    stats.to_csv(out / "yield_curves.csv", index=False)
    final = plots.metric_summary(ok, "design", "yield")
    final.to_csv(out / "final_yield.csv", index=False)
    _overlay_prediction(out / "optimised_vs_default.png", prediction, stats,
                        f"{robots} robots, {puzzles} puzzles")
    sim = {r["design"]: r for _, r in final.iterrows()}
    opt_row, def_row = sim.get("optimum"), sim.get("default")
    metrics = {**optimum,
               "simulated_yield_optimum": None if opt_row is None else float(opt_row["mean"]),
               "simulated_yield_default": None if def_row is None else float(def_row["mean"]),
               "failed": int((all_rows["status"] != "ok").sum())}
    probs = ", ".join(f"{k} {v:.2f}" for k, v in best.bond_probability.items())
    rates = ", ".join(f"{k} {v:.2g}" for k, v in best.detachment_rate.items())
    metrics["optimum_note"] = (
        f"optimum (rate equations, horizon {horizon:.0f} s, encounter constant "
        f"{encounter:.3g} /s): bond probabilities {probs}; detachment rates (1/s) {rates}; "
        f"predicted yield {best.yield_at_horizon:.3f} against {default['yield']:.3f} for the "
        f"defaults (p = {DEFAULT_BOND_PROB}, detachment {DEFAULT_DETACHMENT:g} /s)")
    yields = {d: ok[ok["design"] == d]["yield"].to_numpy(float) for d in designs}
    findings = [
        st.mean_finding(f"simulated mean final yield after {horizon:.0f} s, {d} design",
                        yields[d], bounded=(0.0, 1.0), smoke=small, quantity="final_yield_mean",
                        design=d)
        for d in designs]
    findings.append(st.difference_finding(
        f"optimum minus default simulated mean final yield after {horizon:.0f} s",
        yields["optimum"], yields["default"], smoke=small, quantity="optimum_minus_default"))
    write_findings(out, "Experiment 5: optimised stochastic probabilities in the simulation",
                   f"{robots} robots, {puzzles} puzzles, {horizon:.0f} s, stochastic, "
                   f"{config['replicates']} replicates per design", findings, metrics,
                   question=QUESTION, small=small,
                   figures=existing(out, ["optimised_vs_default.png"]),
                   data=existing(out, ["optimum.json", "optimum_per_bond.csv",
                                       "prediction.csv", "yield_curves.csv",
                                       "final_yield.csv"]),
                   configs=existing(out, ["default.toml", "optimum.toml"]))
    return metrics


def _overlay_prediction(path: Path, prediction: pd.DataFrame, stats: pd.DataFrame,
                        label: str) -> None:
    """Simulation yield bands of both designs with their rate-equation predictions."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    for design, g in stats.groupby("design"):
        plots.band(ax, g, f"simulation, {design}", scale=1 / 60)
    for design, g in prediction.groupby("design"):
        ax.plot(g["time_s"] / 60, g["yield"], ls="--", lw=1.5,
                label=f"rate equations, {design}")
    ax.set_xlabel("simulated time (min)")
    ax.set_ylabel("yield (completed / possible)")
    ax.set_title(f"Optimised vs default stochastic assembly ({label})")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    plots.save(fig, path)


def main(argv: list[str] | None = None) -> int:
    """Command-line entry: ``python -m experiments.exp_optimise OUT [--small] [--workers N]``."""
    return experiment_main(run, "python -m experiments.exp_optimise", argv)


if __name__ == "__main__":
    sys.exit(main())
