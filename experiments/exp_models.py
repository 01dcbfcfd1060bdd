"""Experiment 4: reaction models against the robot simulation (planned strategy).

Sweep ``configs/models.toml`` (robots x puzzles, with event logs); the first
grid point is the training population. For every population the geometric,
least-squares-fitted and event-log-fitted models of
:mod:`experiments.model_compare` are solved by ODE, SSA and LNA and set beside
the simulation's mean and sd. Outputs: ``merit.csv`` (NRMSE of the mean
yield curve, ratio of sds, time to half yield per population x model x
method), ``rates.csv`` (every rate constant used), ``mle_fit.csv`` (firings,
exposure and 95% intervals of the event-log fit), ``curves.csv`` and one
figure per population ``models_<R>r_<K>p.png``.

Run: ``python -m experiments.exp_models OUT [--small] [--workers N]``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from experiments import model_compare as mc
from experiments import plots
from experiments.exp_common import (
    experiment_main,
    load_config,
    run_experiment_sweep,
    with_overrides,
    write_findings,
)

NAME = "models"
SMALL = {"replicates": 2, "base.duration_s": 40.0, "base.sample_interval_s": 4.0,
         "grid": {"robots": [4, 3], "puzzles": [1]}}
MODELS = ("geometric", "fitted_lsq", "fitted_mle")
METHODS = ("ode", "ssa", "lna")


def _plot_population(pop: mc.Population, solved: dict, path: Path) -> None:
    fig, axes = plt.subplots(1, len(MODELS), figsize=(14, 4.2), sharey=True)
    poss = max(pop.possible, 1)
    t = pop.times / 60
    for ax, model in zip(axes, MODELS, strict=True):
        sim_m, sim_s = pop.finals_mean / poss, pop.finals_sd / poss
        ax.plot(t, sim_m, color="black", lw=2, label=f"simulation mean (n={pop.replicates})")
        ax.fill_between(t, np.clip(sim_m - sim_s, 0, 1), np.clip(sim_m + sim_s, 0, 1),
                        color="gray", alpha=0.3,
                        label="simulation ± 1 sd")
        styles = {"ode": ("tab:blue", "-"), "ssa": ("tab:orange", "--"), "lna": ("tab:green", ":")}
        for method in METHODS:
            res = solved[model][method]
            color, ls = styles[method]
            m, s = res["mean"] / poss, res["sd"] / poss
            ax.plot(t, m, color=color, ls=ls, label=f"{method.upper()} mean")
            if method != "ode":
                ax.fill_between(t, np.clip(m - s, 0, 1), np.clip(m + s, 0, 1), color=color,
                                alpha=0.12,
                                label=f"{method.upper()} ± 1 sd")
        ax.set_title(f"{model}: {pop.label}", fontsize=10)
        ax.set_xlabel("simulated time (min)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("yield (completed / possible)")
    axes[-1].legend(fontsize=7, loc="upper left")
    plots.save(fig, path)


def run(out_dir: str | Path, small: bool = False, workers: int | None = None) -> dict:
    """Run experiment 4 into ``out_dir`` and return its metrics."""
    from reactions.builders import geometric_rates, planned_network
    from reactions.plan import report_plan

    out = Path(out_dir)
    config = load_config(NAME)
    if small:
        config = with_overrides(config, SMALL)
    tables = run_experiment_sweep(config, out, "sweep", workers=workers)
    plan = report_plan()
    radius = config["base"].get("arena_radius")
    t_end = float(config["base"]["duration_s"])
    points = [(int(r), int(k)) for r in config["grid"]["robots"] for k in config["grid"]["puzzles"]]
    pops = [mc.population_stats(tables.species, tables.replicates, plan, r, k, radius, t_end)
            for r, k in points]
    train = pops[0]
    geo_train = geometric_rates(train.circumradius)
    lsq = mc.fit_lsq(plan, train, geo_train)
    logs = mc.event_logs(tables.events, tables.replicates,
                         planned_network(plan, train.puzzles, 1.0), plan,
                         train.robots, train.puzzles)
    piece_geo = geo_train["bond"]
    mle, mle_table = mc.fit_mle(plan, logs, train.puzzles, float(train.times[-1]), piece_geo)
    mle_table.to_csv(out / "mle_fit.csv", index=False)
    merit_rows, rate_rows, curve_rows = [], [], []
    for i, pop in enumerate(pops):
        geo = geometric_rates(pop.circumradius)
        shrink = train.area / pop.area
        nets = {
            "geometric": mc._robot_net(plan, pop, geo["pickup"], geo["bond"]),
            "fitted_lsq": mc._robot_net(plan, pop, lsq["pickup"] * shrink, lsq["bond"] * shrink),
            "fitted_mle": planned_network(plan, pop.puzzles,
                                          {k: v * shrink for k, v in mle.items()}),
        }
        for model, net in nets.items():
            for reaction in net.reactions:
                rate_rows.append({"robots": pop.robots, "puzzles": pop.puzzles, "model": model,
                                  "reaction": reaction.name, "rate": reaction.rate})
        solved = {m: mc.solve_three(plan, net, pop.times, seed=1000 + i)
                  for m, net in nets.items()}
        _plot_population(pop, solved, out / f"models_{pop.robots}r_{pop.puzzles}p.png")
        for model in MODELS:
            for method in METHODS:
                res = solved[model][method]
                merit_rows.append({"robots": pop.robots, "puzzles": pop.puzzles,
                                   "training": i == 0, "model": model, "method": method,
                                   **mc.merit(pop, res["mean"], res["sd"])})
                curve_rows.append(pd.DataFrame({
                    "robots": pop.robots, "puzzles": pop.puzzles, "source": f"{model}/{method}",
                    "time_s": pop.times, "mean_completed": res["mean"],
                    "sd_completed": res["sd"]}))
        curve_rows.append(pd.DataFrame({
            "robots": pop.robots, "puzzles": pop.puzzles, "source": "simulation",
            "time_s": pop.times, "mean_completed": pop.finals_mean,
            "sd_completed": pop.finals_sd}))
    merit = pd.DataFrame(merit_rows)
    merit.to_csv(out / "merit.csv", index=False)
    pd.DataFrame(rate_rows).to_csv(out / "rates.csv", index=False)
    pd.concat(curve_rows, ignore_index=True).to_csv(out / "curves.csv", index=False)
    ode = merit[merit["method"] == "ode"]
    lna = merit[merit["method"] == "lna"]
    metrics = {"training": train.label, "duration_s": t_end,
               "lsq_pickup_rate": lsq["pickup"], "lsq_bond_rate": lsq["bond"],
               "geometric_pickup_rate": geo_train["pickup"], "geometric_bond_rate": piece_geo}
    findings = [f"Training population: {train.label}; {len(pops)} populations, "
                f"{config['replicates']} replicates each, {t_end:.0f} s."]
    for model in MODELS:
        sel = ode[ode["model"] == model]
        test = sel[~sel["training"]]
        train_row = sel[sel["training"]].iloc[0]
        metrics[f"rmse_{model}_train"] = float(train_row["rmse_yield"])
        metrics[f"rmse_{model}_test_mean"] = (float(test["rmse_yield"].mean()) if len(test)
                                              else None)
        metrics[f"nrmse_{model}_train"] = float(train_row["nrmse"])
        metrics[f"nrmse_{model}_test_mean"] = float(test["nrmse"].mean()) if len(test) else None
        sdr = lna[lna["model"] == model]["sd_ratio"].dropna()
        metrics[f"sd_ratio_lna_{model}_median"] = float(sdr.median()) if len(sdr) else None
        text = (f"{model}: ODE mean-yield RMSE {metrics[f'rmse_{model}_train']:.2f} "
                f"(NRMSE {metrics[f'nrmse_{model}_train']:.2f}) on the training population")
        if len(test):
            text += (f", {metrics[f'rmse_{model}_test_mean']:.2f} "
                     f"(NRMSE {metrics[f'nrmse_{model}_test_mean']:.2f}) on the others (mean)")
        if metrics[f"sd_ratio_lna_{model}_median"] is not None:
            text += (f"; LNA/simulation sd ratio of completed puzzles at the end (median) "
                     f"{metrics[f'sd_ratio_lna_{model}_median']:.2f}")
        findings.append(text + ".")
    findings.append(f"Geometric pick-up constant {geo_train['pickup']:.3g} /s vs fitted "
                    f"{lsq['pickup']:.3g} /s; geometric bond constant {piece_geo:.3g} /s vs "
                    f"fitted {lsq['bond']:.3g} /s (training arena).")
    identified = mle_table[mle_table["identified"]]
    if len(identified):
        findings.append("Event-log MLE per bond (1/s per pair, 95% CI): " + "; ".join(
            f"{r.reaction} {r.rate:.3g} [{r.ci95_low:.3g}, {r.ci95_high:.3g}]"
            for r in identified.itertuples()) + ".")
    else:
        findings.append("No bond fired in the training runs: the event-log fit fell back to "
                        "the geometric constant.")
    write_findings(out, "Experiment 4: reaction models against the simulation",
                   f"{'small' if small else 'full'}: grid {config['grid']}", findings, metrics)
    metrics["merit_rows"] = len(merit)
    return metrics


def main(argv: list[str] | None = None) -> int:
    """Command-line entry: ``python -m experiments.exp_models OUT [--small] [--workers N]``."""
    return experiment_main(run, "python -m experiments.exp_models", argv)


if __name__ == "__main__":
    sys.exit(main())
