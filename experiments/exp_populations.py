"""Experiment 2: yield and time to completion against robot and piece populations (planned).

The grid of ``configs/populations.toml`` crosses robot counts with puzzles'
worth of pieces. Outputs: ``yield_curves.csv`` (mean, sd, quantiles of the
yield over time per population), ``final.csv`` (final yield and completion
time per population), and the figures ``yield_curves_<K>_puzzles.png``,
``final_yield_vs_robots.png``, ``final_yield_vs_puzzles.png``,
``completion_time_vs_robots.png``.

Run: ``python -m experiments.exp_populations OUT [--small] [--workers N]``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

from experiments import plots
from experiments import stats as st
from experiments.exp_common import (
    existing,
    experiment_main,
    load_config,
    run_experiment_sweep,
    with_overrides,
    write_findings,
)

NAME = "populations"
SMALL = {"replicates": 2, "base.duration_s": 30.0, "base.sample_interval_s": 5.0,
         "grid": {"robots": [2, 4], "puzzles": [1]}}


QUESTION = ("How do the final yield and the time to completion of planned assembly depend "
            "on the number of robots and of puzzles' worth of pieces?")


def run(out_dir: str | Path, small: bool = False, workers: int | None = None,
        scheduler: str | None = None) -> dict:
    """Run experiment 2 into ``out_dir`` and return its metrics."""
    out = Path(out_dir)
    config = load_config(NAME)
    if small:
        config = with_overrides(config, SMALL)
    tables = run_experiment_sweep(config, out, "sweep", workers=workers,
                                  scheduler=scheduler)
    rows = tables.replicates
    ok = rows[rows["status"] == "ok"].copy()
    curves = plots.yield_curves(tables.species, ok)
    stats = plots.curve_stats(curves, by=["robots", "puzzles"],
                              t_end=float(config["base"]["duration_s"]))
    stats.to_csv(out / "yield_curves.csv", index=False)
    for puzzles, group in stats.groupby("puzzles"):
        plots.plot_curves({f"{r} robots": g for r, g in group.groupby("robots")},
                          out / f"yield_curves_{puzzles}_puzzles.png",
                          title=f"Planned assembly, {puzzles} puzzles' worth of pieces")
    ok["completion_time_s"] = ok["completion_time_s"].astype(float)
    final = plots.metric_summary(ok, "robots", "yield", group="puzzles")
    final.to_csv(out / "final_yield.csv", index=False)
    plots.plot_metric(final, "robots", out / "final_yield_vs_robots.png", group="puzzles",
                      xlabel="robots", ylabel="final yield (completed / possible)", clip=(0.0, 1.0),
                      title=f"Final yield after {config['base']['duration_s']:.0f} s")
    by_pieces = plots.metric_summary(ok, "puzzles", "yield", group="robots")
    plots.plot_metric(by_pieces, "puzzles", out / "final_yield_vs_puzzles.png", group="robots",
                      xlabel="puzzles' worth of pieces (5 pieces each)",
                      ylabel="final yield (completed / possible)", clip=(0.0, 1.0),
                      title=f"Final yield after {config['base']['duration_s']:.0f} s")
    done = ok.dropna(subset=["completion_time_s"])
    if not done.empty:
        comp = plots.metric_summary(done, "robots", "completion_time_s", group="puzzles")
        comp.to_csv(out / "completion_time.csv", index=False)
        plots.plot_metric(comp, "robots", out / "completion_time_vs_robots.png", group="puzzles",
                          xlabel="robots", ylabel="time of the last completion (s)",
                          title="Completion time (replicates with at least one puzzle)")
    duration = float(config["base"]["duration_s"])
    findings = []
    for (robots, puzzles), g in ok.groupby(["robots", "puzzles"]):
        findings.append(st.mean_finding(
            f"mean final yield after {duration:.0f} s, {robots} robots, {puzzles} puzzles' worth",
            g["yield"], bounded=(0.0, 1.0), smoke=small, quantity="final_yield_mean",
            robots=int(robots), puzzles=int(puzzles)))
    for (robots, puzzles), g in done.groupby(["robots", "puzzles"]):
        findings.append(st.median_finding(
            f"median time of the last completion, {robots} robots, {puzzles} puzzles' worth "
            "(replicates with a completion)", g["completion_time_s"], smoke=small,
            quantity="completion_time_median_s", robots=int(robots), puzzles=int(puzzles)))
    metrics = {"replicates": len(rows), "populations": len(final),
               "failed": int((rows["status"] != "ok").sum())}
    pd.DataFrame(rows).to_csv(out / "replicates.csv", index=False)
    figures = [f"yield_curves_{k}_puzzles.png" for k in sorted(stats["puzzles"].unique())]
    write_findings(out, "Experiment 2: yield against robot and piece populations (planned)",
                   f"grid {config['grid']}, {config['replicates']} replicates per point, "
                   f"{duration:.0f} s", findings, metrics, question=QUESTION, small=small,
                   figures=existing(out, ["final_yield_vs_robots.png",
                                          "final_yield_vs_puzzles.png",
                                          "completion_time_vs_robots.png", *figures]),
                   data=existing(out, ["final_yield.csv", "completion_time.csv",
                                       "yield_curves.csv", "replicates.csv"]),
                   configs=existing(out, ["sweep.toml"]))
    return metrics


def main(argv: list[str] | None = None) -> int:
    """Command-line entry: ``python -m experiments.exp_populations OUT [--small] [--workers N]``."""
    return experiment_main(run, "python -m experiments.exp_populations", argv)


if __name__ == "__main__":
    sys.exit(main())
