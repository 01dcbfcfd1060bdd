"""Experiment 3: planned against stochastic assembly, and both against fault level.

Two sweeps of ``configs/strategies.toml`` (strategy x fault level): one over
radio packet loss (the config's grid), one over emitter-direction noise (the
same config with :data:`NOISE_GRID`, whose level 0 is the packet-loss sweep's
fault-free runs). Outputs: yield curves of both strategies without faults,
final yield and completion time against each fault level, and findings with
95% intervals (:mod:`experiments.stats`): each strategy's mean final yield
and planned minus stochastic at every level, and per axis where the
difference reaches zero, with its interval, or the interval that excludes a
crossover over the levels tried (``crossover.csv``).

If this build of ``abm`` lacks the stochastic strategy, the sweep stops at
once with a one-line ``ConfigError`` saying so.

Run: ``python -m experiments.exp_strategies OUT [--small] [--workers N]``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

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

NAME = "strategies"
NOISE_GRID = {"strategy": ["planned", "stochastic"], "faults.direction_noise": [0.2]}
"""The direction-noise sweep's grid; its fault-free level is the packet-loss sweep's level 0
(the same scenario), shared by both axes rather than run twice."""
SMALL = {"replicates": 1, "base.duration_s": 20.0, "base.sample_interval_s": 5.0,
         "base.robots": 4, "base.puzzles": 1,
         "grid": {"strategy": ["planned", "stochastic"], "faults.packet_loss": [0.0, 0.5]}}
SMALL_NOISE = {"strategy": ["planned", "stochastic"], "faults.direction_noise": [0.2]}
FAULTS = {"faults.packet_loss": "radio packet loss (probability per packet)",
          "faults.direction_noise": "emitter-direction noise (sd of each component)"}


QUESTION = ("Does the planned or the stochastic strategy assemble more, and does the order "
            "change as radio packet loss or emitter-direction noise grows?")


def fault_findings(ok: pd.DataFrame, fault: str, duration: float, small: bool) -> list[dict]:
    """Per level: each strategy's mean final yield and planned minus stochastic; the crossover.

    Every finding carries its 95% interval (:mod:`experiments.stats`); the
    crossover is where planned minus stochastic first reaches zero along the
    fault axis, with its bootstrap interval, or the interval that excludes it.
    """
    tag = fault.split(".")[-1].replace("_", " ")
    levels = sorted(ok[fault].unique())
    out = []
    per = {s: [ok[(ok["strategy"] == s) & (ok[fault] == lvl)]["yield"].to_numpy(float)
               for lvl in levels] for s in ("planned", "stochastic")}
    for j, lvl in enumerate(levels):
        for strategy in ("planned", "stochastic"):
            out.append(st.mean_finding(
                f"mean final yield after {duration:.0f} s, {strategy}, {tag} {lvl:g}",
                per[strategy][j], bounded=(0.0, 1.0), smoke=small, quantity="final_yield_mean",
                strategy=strategy, fault=fault, level=float(lvl)))
        out.append(st.difference_finding(
            f"planned minus stochastic mean final yield, {tag} {lvl:g}", per["planned"][j],
            per["stochastic"][j], smoke=small, quantity="planned_minus_stochastic",
            fault=fault, level=float(lvl)))
    if len(levels) >= 2 and all(len(v) for v in per["planned"] + per["stochastic"]):
        out.append(st.crossover_finding(
            f"crossover of planned and stochastic final yield along {tag}", levels,
            per["planned"], per["stochastic"], smoke=small, quantity="crossover", fault=fault))
    return out


def with_fault_free_level(noise: SweepTables, loss: SweepTables) -> SweepTables:
    """The direction-noise sweep with the packet-loss sweep's fault-free runs as level 0.

    Runs are renamed ``noise/<run>`` and ``loss/<run>`` so that they stay apart.
    """
    free = loss.replicates[loss.replicates["faults.packet_loss"] == 0.0]
    free = free.drop(columns="faults.packet_loss").assign(**{"faults.direction_noise": 0.0})
    rows = pd.concat([free.assign(run="loss/" + free["run"].astype(str)),
                      noise.replicates.assign(run="noise/" + noise.replicates["run"].astype(str))],
                     ignore_index=True)
    sp_free = loss.species[loss.species["run"].isin(free["run"])]
    species = pd.concat([sp_free.assign(run="loss/" + sp_free["run"].astype(str)),
                         noise.species.assign(run="noise/" + noise.species["run"].astype(str))],
                        ignore_index=True)
    return SweepTables(noise.folder, rows, species, None)


def _analyse(tables, fault: str, out: Path, duration: float,
             small: bool) -> tuple[pd.DataFrame, dict]:
    """Summaries, figures, findings and crossover of one fault sweep."""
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
    findings = fault_findings(ok, fault, duration, small)
    cross = next((f for f in findings if f.get("quantity") == "crossover"), None)
    return summary, {"crossover": cross, "stats": stats, "findings": findings}


def run(out_dir: str | Path, small: bool = False, workers: int | None = None,
        scheduler: str | None = None) -> dict:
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
    loss_tables = run_experiment_sweep(config, out, "packet_loss", workers=workers,
                                       scheduler=scheduler)
    noise_tables = run_experiment_sweep(noise, out, "direction_noise", workers=workers,
                                        scheduler=scheduler)
    _loss, loss_info = _analyse(loss_tables, "faults.packet_loss", out, duration, small)
    _noise, noise_info = _analyse(with_fault_free_level(noise_tables, loss_tables),
                                  "faults.direction_noise", out, duration, small)
    stats = loss_info["stats"]
    clean_stats = stats[stats["faults.packet_loss"] == 0.0]
    plots.plot_curves({s: g for s, g in clean_stats.groupby("strategy")},
                      out / "yield_curves_no_faults.png",
                      title="Planned vs stochastic assembly, no faults")
    cross_rows = []
    for fault, info in (("packet_loss", loss_info), ("direction_noise", noise_info)):
        c = info["crossover"] or {}
        cross_rows.append({"fault": fault, "verdict": c.get("crossover", "located")
                           if c.get("status") == st.OK else c.get("status", "not run"),
                           "estimate": c.get("estimate"), "ci_low": c.get("ci_low"),
                           "ci_high": c.get("ci_high"), "n": c.get("n"),
                           "text": c.get("text")})
    pd.DataFrame(cross_rows).to_csv(out / "crossover.csv", index=False)
    metrics = {"replicates_per_point": config["replicates"],
               "failed": int((loss_tables.replicates["status"] != "ok").sum()
                             + (noise_tables.replicates["status"] != "ok").sum())}
    findings = loss_info["findings"] + noise_info["findings"]
    write_findings(out, "Experiment 3: planned vs stochastic, and against faults",
                   f"{config['base']['robots']} robots, {config['base']['puzzles']} puzzles, "
                   f"{duration:.0f} s, {config['replicates']} replicates per point",
                   findings, metrics, question=QUESTION, small=small,
                   figures=existing(out, ["final_yield_vs_packet_loss.png",
                                          "final_yield_vs_direction_noise.png",
                                          "yield_curves_no_faults.png",
                                          "completion_time_vs_packet_loss.png",
                                          "completion_time_vs_direction_noise.png"]),
                   data=existing(out, ["crossover.csv", "final_yield_vs_packet_loss.csv",
                                       "final_yield_vs_direction_noise.csv",
                                       "completion_time_vs_packet_loss.csv",
                                       "completion_time_vs_direction_noise.csv",
                                       "yield_curves_packet_loss.csv",
                                       "yield_curves_direction_noise.csv"]),
                   configs=existing(out, ["packet_loss.toml", "direction_noise.toml"]))
    return metrics


def main(argv: list[str] | None = None) -> int:
    """Command-line entry: ``python -m experiments.exp_strategies OUT [--small] [--workers N]``."""
    return experiment_main(run, "python -m experiments.exp_strategies", argv)


if __name__ == "__main__":
    sys.exit(main())
