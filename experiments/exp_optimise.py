"""Experiment 5: the optimised stochastic network run in the robot simulation.

1. :func:`reactions.optimize.optimize_stochastic` chooses the bond
   probability (one for all bonds, as the simulation's ``bond_prob``) and
   detachment rate that maximise the expected yield at the horizon, with the
   encounter constant of the simulated arena's geometry.
2. The robot simulation runs the stochastic strategy with the default and
   with the optimised probability (``configs/optimise.toml``; its
   ``grid.bond_prob`` is replaced by ``[default, optimum]``); where the
   scenario accepts a per-step detachment probability (``detach_prob``) the
   optimised rate is passed as ``rate x 0.032 s``.
3. Outputs: ``optimum.json``, ``prediction.csv`` (rate-equation yield
   curves of both designs), ``yield_curves.csv``, ``final_yield.csv`` and the
   figure ``optimised_vs_default.png`` (simulation mean ± sd and 5-95%
   beside the predictions).

Needs the stochastic strategy (issue 5): without it, a one-line
``ConfigError`` says so before anything runs.

Run: ``python -m experiments.exp_optimise OUT [--small] [--workers N]``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pandas as pd

from experiments import plots
from experiments.abm_job import require_stochastic
from experiments.exp_common import (
    clean,
    experiment_main,
    load_config,
    run_experiment_sweep,
    with_overrides,
    write_findings,
)
from experiments.model_compare import arena_for

NAME = "optimise"
DEFAULT_BOND_PROB = 0.5
DEFAULT_DETACHMENT = 0.001
CONTROL_STEP_S = 0.032
SMALL = {"replicates": 1, "base.duration_s": 30.0, "base.sample_interval_s": 5.0,
         "base.robots": 4, "base.puzzles": 1}


def run(out_dir: str | Path, small: bool = False, workers: int | None = None) -> dict:
    """Run experiment 5 into ``out_dir`` and return its metrics.

    Raises:
        ConfigError: If the stochastic strategy is not available in ``abm``.
    """
    require_stochastic()
    from abm.scenario import _KEYS as scenario_keys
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
                               per_bond=False, max_evaluations=300 if small else 2000)
    p_opt = float(next(iter(best.bond_probability.values())))
    d_opt = float(next(iter(best.detachment_rate.values())))
    default_net = stochastic_network(plan, puzzles, DEFAULT_BOND_PROB, encounter,
                                     DEFAULT_DETACHMENT)
    default = evaluate_design(plan, default_net, horizon)
    optimum = {"bond_probability": p_opt, "detachment_rate_per_s": d_opt,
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

    values = sorted({DEFAULT_BOND_PROB, round(p_opt, 4)})
    overrides = {"grid": {"bond_prob": values}}
    if "detach_prob" in scenario_keys:
        overrides["base.detach_prob"] = min(1.0, d_opt * CONTROL_STEP_S)
    tables = run_experiment_sweep(with_overrides(config, overrides), out, "sweep",
                                  workers=workers)
    ok = tables.replicates[tables.replicates["status"] == "ok"]
    curves = plots.yield_curves(tables.species, ok, plan.finals)
    stats = plots.curve_stats(curves, by=["bond_prob"], t_end=horizon)
    stats.to_csv(out / "yield_curves.csv", index=False)
    final = plots.metric_summary(ok, "bond_prob", "yield")
    final.to_csv(out / "final_yield.csv", index=False)
    _overlay_prediction(out / "optimised_vs_default.png", prediction, stats,
                        f"{robots} robots, {puzzles} puzzles")
    sim = {float(r["bond_prob"]): r for _, r in final.iterrows()}
    opt_row, def_row = sim.get(round(p_opt, 4)), sim.get(DEFAULT_BOND_PROB)
    metrics = {**optimum,
               "simulated_yield_optimum": None if opt_row is None else float(opt_row["mean"]),
               "simulated_yield_default": None if def_row is None else float(def_row["mean"]),
               "detach_prob_passed": "detach_prob" in scenario_keys}
    findings = [
        f"Optimum (rate equations, horizon {horizon:.0f} s): bond probability {p_opt:.3f}, "
        f"detachment {d_opt:.3g} /s; predicted yield {best.yield_at_horizon:.3f} vs "
        f"{default['yield']:.3f} for the default (p = {DEFAULT_BOND_PROB}).",
        "Simulated mean final yield: optimum "
        + ("n/a" if opt_row is None else f"{opt_row['mean']:.3f} ± {opt_row['sd']:.3f}")
        + ", default "
        + ("n/a" if def_row is None else f"{def_row['mean']:.3f} ± {def_row['sd']:.3f}") + ".",
    ]
    if "detach_prob" not in scenario_keys:
        findings.append("The scenario takes no detachment parameter: only the bond "
                        "probability of the optimum was run in the simulation.")
    write_findings(out, "Experiment 5: optimised stochastic probabilities in the simulation",
                   f"{'small' if small else 'full'}: {robots} robots, {puzzles} puzzles, "
                   f"{horizon:.0f} s, {config['replicates']} replicates", findings, metrics)
    return metrics


def _overlay_prediction(path: Path, prediction: pd.DataFrame, stats: pd.DataFrame,
                        label: str) -> None:
    """Simulation yield bands of both designs with their rate-equation predictions."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    for p, g in stats.groupby("bond_prob"):
        plots.band(ax, g, f"simulation, bond_prob = {p:g}", scale=1 / 60)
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
