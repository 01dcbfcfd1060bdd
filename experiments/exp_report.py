"""Experiment 1: the report's scenario — yield over time, an event timeline, the animation.

4 robots, pieces 1, 2, 3, 4, 2 (one puzzle), planned strategy. One run with
seed 0 is written in full (``seed0/``: ``summary.json``, ``species.csv``,
``events.csv``, ``yield.png``, ``run.gif``) and drawn as an event timeline;
a sweep of seeds (``configs/report.toml``) gives the yield curve with its
spread and the distribution of completion times.

Run: ``python -m experiments.exp_report OUT [--small] [--workers N]``.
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
    fmt_time,
    load_config,
    run_experiment_sweep,
    with_overrides,
    write_findings,
)

NAME = "report"
SMALL = {"replicates": 2, "base.duration_s": 40.0, "base.sample_interval_s": 2.0}
SMALL_SEED0_S = 40.0


QUESTION = ("How often, and how fast, do the report's 4 robots assemble its one puzzle "
            "(pieces 1, 2, 3, 4, 2) with the planned strategy?")


def run(out_dir: str | Path, small: bool = False, workers: int | None = None,
        scheduler: str | None = None) -> dict:
    """Run experiment 1 into ``out_dir``.

    Args:
        out_dir: Results folder (created).
        small: The seconds-long setting of the test suite (a smoke test).
        workers: Sweep worker processes (default: all cores).
        scheduler: A Dask scheduler address (``tcp://HOST:PORT``) for the sweep.

    Returns:
        The metrics written to ``findings.json``.
    """
    from abm.outputs.recorder import read_events
    from abm.results import run_scenario
    from abm.scenario import Scenario

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    config = load_config(NAME)
    if small:
        config = with_overrides(config, SMALL)
    base = config["base"]
    seed0 = out / "seed0"
    seed0.mkdir(exist_ok=True)
    scenario = Scenario.from_dict({**base, "seed": 0,
                                   "duration_s": SMALL_SEED0_S if small else base["duration_s"]})
    summary0 = run_scenario(scenario, seed0, animate=True, plot=True, progress=False)
    events0 = read_events(seed0 / "events.csv")
    plots.plot_event_timeline(events0, out / "event_timeline.png",
                              title="Report scenario, seed 0: events of every robot and piece")

    tables = run_experiment_sweep(config, out, "sweep", workers=workers,
                                  scheduler=scheduler)
    rows = tables.replicates
    curves = plots.yield_curves(tables.species, rows, scenario.plan.finals)
    stats = plots.curve_stats(curves, t_end=float(base["duration_s"]))
    stats.to_csv(out / "yield_curve.csv", index=False)
    plots.plot_curves({f"{len(rows)} seeds": stats}, out / "yield_over_time.png",
                      title="Report scenario: yield over time (4 robots, 1 puzzle, planned)")
    ok = rows[rows["status"] == "ok"]
    times = ok["completion_time_s"].dropna()
    completion = pd.DataFrame({"seed": ok["seed"], "completed": ok["completed"],
                               "completion_time_s": ok["completion_time_s"]})
    completion.to_csv(out / "completion.csv", index=False)
    bonds = events0[events0["kind"] == "bond"]
    metrics = {
        "seeds": len(rows), "failed": int((rows["status"] != "ok").sum()),
        "completed_fraction": float((ok["completed"] > 0).mean()) if len(ok) else None,
        "completion_time_median_s": float(times.median()) if len(times) else None,
        "completion_time_q05_s": float(times.quantile(0.05)) if len(times) else None,
        "completion_time_q95_s": float(times.quantile(0.95)) if len(times) else None,
        "seed0_completion_time_s": summary0.get("completion_time_s"),
        "seed0_bonds": [f"{r}->{p}" for r, p in zip(bonds["reactants"], bonds["product"],
                                                    strict=True)],
        "seed0_real_time_factor": summary0.get("real_time_factor"),
    }
    duration = float(base["duration_s"])
    findings = [
        st.proportion_finding(f"seeds that complete the puzzle within {duration:.0f} s",
                              int((ok["completed"] > 0).sum()), len(ok), smoke=small,
                              quantity="completed_fraction"),
        st.median_finding("median completion time of the seeds that complete", times,
                          smoke=small, quantity="completion_time_median_s"),
        st.mean_finding("mean final yield", ok["yield"], bounded=(0.0, 1.0), smoke=small,
                        quantity="final_yield_mean"),
    ]
    metrics["seed0_note"] = (f"seed 0 bond order: {', '.join(metrics['seed0_bonds']) or 'no bond'}"
                             f"; completion at {fmt_time(metrics['seed0_completion_time_s'])}")
    write_findings(out, "Experiment 1: the report's scenario",
                   f"{len(rows)} seeds × {duration:.0f} s, 4 robots, 1 puzzle, planned",
                   findings, metrics, question=QUESTION, small=small,
                   figures=existing(out, ["yield_over_time.png", "event_timeline.png",
                                          "seed0/yield.png"]),
                   data=existing(out, ["completion.csv", "yield_curve.csv",
                                       "sweep/replicates.parquet", "seed0/run.gif",
                                       "seed0/events.csv", "seed0/species.csv",
                                       "seed0/summary.json"]),
                   configs=existing(out, ["sweep.toml", "seed0/scenario.toml"]))
    return metrics


def main(argv: list[str] | None = None) -> int:
    """Command-line entry: ``python -m experiments.exp_report OUT [--small] [--workers N]``."""
    return experiment_main(run, "python -m experiments.exp_report", argv)


if __name__ == "__main__":
    sys.exit(main())
