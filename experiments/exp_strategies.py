"""Experiment 3: planned against stochastic assembly, and both against fault level.

Two sweeps of ``configs/strategies.toml`` (strategy x fault level): one over
radio packet loss (the config's grid), one over emitter-direction noise (the
same config with :data:`NOISE_GRID`). Outputs: yield curves of both strategies
without faults, final yield and completion time against each fault level,
and where (if anywhere) the stochastic strategy's mean final yield reaches the
planned one's (``crossover.csv``).

If this build of ``abm`` lacks it, the
sweep stops at once with a one-line ``ConfigError`` saying so.

Run: ``python -m experiments.exp_strategies OUT [--small] [--workers N]``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

from experiments import plots
from experiments.exp_common import (
    experiment_main,
    load_config,
    run_experiment_sweep,
    with_overrides,
    write_findings,
)

NAME = "strategies"
NOISE_GRID = {"strategy": ["planned", "stochastic"],
              "faults.direction_noise": [0.0, 0.05, 0.1, 0.2]}
SMALL = {"replicates": 1, "base.duration_s": 20.0, "base.sample_interval_s": 5.0,
         "base.robots": 4, "base.puzzles": 1,
         "grid": {"strategy": ["planned", "stochastic"], "faults.packet_loss": [0.0, 0.5]}}
SMALL_NOISE = {"strategy": ["planned", "stochastic"], "faults.direction_noise": [0.0, 0.2]}
FAULTS = {"faults.packet_loss": "radio packet loss (probability per packet)",
          "faults.direction_noise": "emitter-direction noise (sd of each component)"}


def crossover(summary: pd.DataFrame, fault: str) -> float | None:
    """Smallest fault level where the stochastic mean yield is > 0 and >= the planned one."""
    wide = summary.pivot(index=fault, columns="strategy", values="mean").sort_index()
    if not {"planned", "stochastic"} <= set(wide.columns):
        return None
    hit = wide.index[(wide["stochastic"] >= wide["planned"]) & (wide["stochastic"] > 0)]
    return float(hit[0]) if len(hit) else None


def _analyse(tables, fault: str, out: Path, duration: float) -> tuple[pd.DataFrame, dict]:
    """Summaries, figures and crossover of one fault sweep."""
    ok = tables.replicates[tables.replicates["status"] == "ok"].copy()
    tag = fault.split(".")[-1]
    summary = plots.metric_summary(ok, fault, "yield", group="strategy")
    summary.to_csv(out / f"final_yield_vs_{tag}.csv", index=False)
    plots.plot_metric(summary, fault, out / f"final_yield_vs_{tag}.png", group="strategy",
                      xlabel=FAULTS[fault], ylabel="final yield (completed / possible)",
                      clip=(0.0, 1.0),
                      title=f"Planned vs stochastic: final yield after {duration:.0f} s")
    done = ok.dropna(subset=["completion_time_s"])
    if not done.empty:
        comp = plots.metric_summary(done, fault, "completion_time_s", group="strategy")
        comp.to_csv(out / f"completion_time_vs_{tag}.csv", index=False)
        plots.plot_metric(comp, fault, out / f"completion_time_vs_{tag}.png", group="strategy",
                          xlabel=FAULTS[fault], ylabel="time of the last completion (s)",
                          title="Completion time (replicates with a completion)")
    curves = plots.yield_curves(tables.species, ok)
    stats = plots.curve_stats(curves, by=["strategy", fault], t_end=duration)
    stats.to_csv(out / f"yield_curves_{tag}.csv", index=False)
    return summary, {"crossover": crossover(summary, fault), "stats": stats}


def run(out_dir: str | Path, small: bool = False, workers: int | None = None) -> dict:
    """Run experiment 3 into ``out_dir`` and return its metrics.

    Raises:
        ConfigError: If the stochastic strategy is not available in ``abm``.
    """
    out = Path(out_dir)
    config = load_config(NAME)
    if small:
        config = with_overrides(config, SMALL)
    noise = with_overrides(config, {"grid": SMALL_NOISE if small else NOISE_GRID})
    duration = float(config["base"]["duration_s"])
    loss_tables = run_experiment_sweep(config, out, "packet_loss", workers=workers)
    noise_tables = run_experiment_sweep(noise, out, "direction_noise", workers=workers)
    loss, loss_info = _analyse(loss_tables, "faults.packet_loss", out, duration)
    noise_sum, noise_info = _analyse(noise_tables, "faults.direction_noise", out, duration)
    stats = loss_info["stats"]
    clean_stats = stats[stats["faults.packet_loss"] == 0.0]
    plots.plot_curves({s: g for s, g in clean_stats.groupby("strategy")},
                      out / "yield_curves_no_faults.png",
                      title="Planned vs stochastic assembly, no faults")
    cross = pd.DataFrame([{"fault": "packet_loss", "crossover_level": loss_info["crossover"]},
                          {"fault": "direction_noise",
                           "crossover_level": noise_info["crossover"]}])
    cross.to_csv(out / "crossover.csv", index=False)
    metrics: dict = {}
    for name, summary, fault in (("loss", loss, "faults.packet_loss"),
                                 ("noise", noise_sum, "faults.direction_noise")):
        for _, r in summary.iterrows():
            metrics[f"{r['strategy']}_{name}{r[fault]:g}"] = f"{r['mean']:.3f} ± {r['sd']:.3f}"
    metrics["crossover_packet_loss"] = loss_info["crossover"]
    metrics["crossover_direction_noise"] = noise_info["crossover"]
    findings = []
    for fault, summary, info in (("packet_loss", loss, loss_info),
                                 ("direction_noise", noise_sum, noise_info)):
        wide = summary.pivot(index=f"faults.{fault}", columns="strategy", values="mean")
        text = "; ".join(f"{lvl:g}: " + ", ".join(f"{s} {wide.loc[lvl, s]:.2f}"
                                                  for s in wide.columns) for lvl in wide.index)
        findings.append(f"Mean final yield against {fault.replace('_', ' ')} — {text}.")
        findings.append(
            f"Stochastic reaches planned yield at {fault.replace('_', ' ')} = "
            f"{info['crossover']:g}." if info["crossover"] is not None else
            f"Stochastic does not reach the planned yield at any {fault.replace('_', ' ')} "
            "level tried.")
    write_findings(out, "Experiment 3: planned vs stochastic, and against faults",
                   f"{'small' if small else 'full'}: {config['base']['robots']} robots, "
                   f"{config['base']['puzzles']} puzzles, {duration:.0f} s, "
                   f"{config['replicates']} replicates per point", findings, metrics)
    return metrics


def main(argv: list[str] | None = None) -> int:
    """Command-line entry: ``python -m experiments.exp_strategies OUT [--small] [--workers N]``."""
    return experiment_main(run, "python -m experiments.exp_strategies", argv)


if __name__ == "__main__":
    sys.exit(main())
