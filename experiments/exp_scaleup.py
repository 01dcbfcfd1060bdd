"""Experiment 6: the scale-up — yield against population at constant density, both strategies.

Robots from 4 to 256 (:data:`POPULATIONS`), one puzzles' worth of pieces per
4 robots (the report's ratio), in an arena that grows with the population so
that robots per square metre stay those of the report's scenario (4 robots in
the 0.9 m hexagon: ``physics.arena.HexArena.for_population``, the rule
``abm.scenario.Scenario.resolved_arena_radius`` applies; the radius is
written into each sweep's config). One sweep per population from
``configs/scaleup.toml`` (its grid: both strategies); :data:`REPLICATES`
gives each population's replicates (fewer from 128 robots up, where one run
already averages over many products).

Outputs:

- ``yield_curves.csv``: mean, sd, quantiles and n of the yield per
  population, strategy and time; ``yield_curves_<strategy>.png``;
- ``final.csv``: per population and strategy, the final yield's mean, sd,
  quantiles and n, its 95% interval, the median completion time, the wall
  time per simulated second, the arena and the density;
- ``prediction.csv``: the rate-equation prediction of each population and
  strategy (mean and sd of the yield over time, LNA of the phase-resolved
  model: the calibrated ones given by ``--model FILE [FILE]``, each used for
  the strategy it was calibrated on and the first for a strategy without its
  own, else the geometry-only nominal model,
  :func:`reactions.phase_model.nominal_model`);
- ``yield_vs_population.png`` (final yield, mean with its 95% interval, 5-95%
  of replicates, the prediction beside), ``completion_time_vs_population.png``,
  ``wall_time_per_sim_s.png``.

Run: ``python -m experiments.exp_scaleup OUT [--small] [--workers N]
[--scheduler URL] [--model MODEL.toml [MODEL.toml]]``.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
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
from experiments.parallel import map_in_processes

NAME = "scaleup"
POPULATIONS = (4, 8, 16, 32, 64, 128, 256)
"""Robots of each population (the full setting)."""
ROBOTS_PER_PUZZLE = 4
"""Robots per puzzles' worth of pieces: the report's 4 robots and one puzzle."""
LARGE = 128
"""From this many robots on, :data:`LARGE_REPLICATES` replicates a population."""
LARGE_REPLICATES = 10
SMALL_POPULATIONS = (4, 8)
SMALL = {"replicates": 2, "base.duration_s": 24.0, "base.sample_interval_s": 4.0}
STRATEGIES = ("planned", "stochastic")
QUESTION = ("As the swarm grows from 4 to 256 robots at constant density, with pieces in "
            "proportion, how do the mean and spread of the yield, the completion time and the "
            "cost of simulating change, for both strategies, and do the rate equations "
            "follow?")


def replicates_for(robots: int, base: int) -> int:
    """Replicates of a population: ``base`` below :data:`LARGE` robots, fewer from there."""
    return min(base, LARGE_REPLICATES) if robots >= LARGE else base


def arena_radius(robots: int) -> float:
    """Circumradius (m) that keeps the report's density for ``robots`` and their pieces."""
    from physics.arena import HexArena

    puzzles = max(1, robots // ROBOTS_PER_PUZZLE)
    return HexArena.for_population(robots, 5 * puzzles).circumradius


def density(robots: int) -> float:
    """Robots per square metre of floor at :func:`arena_radius`."""
    return robots / (1.5 * math.sqrt(3.0) * arena_radius(robots) ** 2)


def population_config(config: dict, robots: int) -> dict:
    """The sweep config of one population: robots, puzzles, arena and replicates set."""
    return with_overrides(config, {
        "base.robots": robots, "base.puzzles": max(1, robots // ROBOTS_PER_PUZZLE),
        "base.arena_radius": round(arena_radius(robots), 6),
        "replicates": replicates_for(robots, int(config["replicates"])),
        "name": f"{config.get('name', NAME)}-{robots}r"})


def predict_population(model, robots: int, strategy: str, t_end: float,
                       points: int) -> pd.DataFrame:
    """LNA prediction of one population: ``time_s, yield_mean, yield_sd``."""
    from reactions.phase_model import predict

    puzzles = max(1, robots // ROBOTS_PER_PUZZLE)
    pred = predict(model, robots, puzzles, arena_radius=arena_radius(robots), strategy=strategy,
                   t_end=t_end, points=points, method="lna")
    possible = max(model.plan.max_products(model.plan.puzzles_worth(puzzles)), 1)
    return pd.DataFrame({"robots": robots, "strategy": strategy, "time_s": pred.times,
                         "yield_mean": pred.completed_mean / possible,
                         "yield_sd": pred.completed_sd / possible})


def prediction_job(model_file: str | None, robots: int, strategy: str, t_end: float,
                   points: int) -> pd.DataFrame:
    """:func:`predict_population` from picklable inputs (the model rebuilt), for a worker."""
    return predict_population(_model(model_file)[0], robots, strategy, t_end, points)


def _model_name(path: str | Path | None) -> str:
    """``nominal (geometry only)`` or ``calibrated (<folder>/<file>)``."""
    if path is None:
        return "nominal (geometry only)"
    path = Path(path)
    return f"calibrated ({path.parent.name}/{path.name})"


def _model(path: str | Path | None):
    from reactions.phase_model import load_model, nominal_model
    from reactions.plan import report_plan

    model = nominal_model(report_plan()) if path is None else load_model(path)
    return model, _model_name(path)


def model_files(model: str | Path | Sequence[str | Path] | None) -> dict[str, str | None]:
    """The model file each strategy's prediction uses (None: the nominal model).

    ``model`` is one file or several, at most one per strategy (each file
    records the strategy it was calibrated on); a strategy without its own
    file takes the first. Every file is read here, so a bad one stops the run
    before any sweep.
    """
    if model is None:
        return dict.fromkeys(STRATEGIES)
    paths = [model] if isinstance(model, str | Path) else list(model)
    if not paths:
        return dict.fromkeys(STRATEGIES)
    by_strategy: dict[str, str] = {}
    for path in paths:
        found = _model(path)[0].strategy
        if found in by_strategy:
            raise ValueError(f"--model: two model files of the {found} strategy "
                             f"({by_strategy[found]!r}, {str(path)!r}); give at most one each")
        by_strategy[found] = str(Path(path).resolve())
    first = str(Path(paths[0]).resolve())
    return {s: by_strategy.get(s, first) for s in STRATEGIES}


def _final_table(ok: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for (robots, strategy), g in ok.groupby(["robots", "strategy"]):
        y = g["yield"].to_numpy(float)
        wall = (g["wall_time_s"] / g["sim_time_s"]).to_numpy(float)
        done = g["completion_time_s"].astype(float).dropna()
        row = {"robots": int(robots), "strategy": strategy,
               "puzzles": int(g["puzzles"].iloc[0]),
               "arena_radius_m": float(g["arena_radius"].iloc[0]),
               "robots_per_m2": density(int(robots)), "n": len(y),
               "mean": float(y.mean()), "sd": float(y.std(ddof=1)) if len(y) > 1 else math.nan}
        for q in plots.QUANTILES:
            row[f"q{int(q * 100):02d}"] = float(np.quantile(y, q))
        ci = st.mean_finding("final yield", y, bounded=(0.0, 1.0))
        row["ci_low"], row["ci_high"] = ci["ci_low"], ci["ci_high"]
        row["completed_replicates"] = len(done)
        row["completion_time_median_s"] = float(done.median()) if len(done) else math.nan
        row["wall_s_per_sim_s_mean"] = float(wall.mean())
        rows.append(row)
    return pd.DataFrame(rows)


def _robot_axis(ax, robots) -> None:
    """A log2 axis of robots with the populations as plain tick labels."""
    ticks = sorted({int(r) for r in robots})
    ax.set_xscale("log", base=2)
    ax.set_xticks(ticks, [str(t) for t in ticks])
    ax.minorticks_off()


def _plot_yield(final: pd.DataFrame, prediction: pd.DataFrame, path: Path,
                duration: float, note: str = "") -> None:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.2, 4.4))
    for strategy, g in final.groupby("strategy"):
        g = g.sort_values("robots")
        colour = plots.label_colour(strategy)
        x = g["robots"].to_numpy(float)
        mean = g["mean"].to_numpy(float)
        lo = np.where(np.isfinite(g["ci_low"].astype(float)), g["ci_low"].astype(float), mean)
        hi = np.where(np.isfinite(g["ci_high"].astype(float)), g["ci_high"].astype(float), mean)
        ax.errorbar(x, mean, yerr=np.clip(np.vstack([mean - lo, hi - mean]), 0, None),
                    marker="o", capsize=3, color=colour,
                    label=f"{strategy}: simulation mean, 95% CI")
        ax.fill_between(x, g["q05"], g["q95"], color=colour, alpha=0.15,
                        label=f"{strategy}: 5-95% of replicates")
        p = prediction[(prediction["strategy"] == strategy)]
        p_end = p[p["time_s"] == p["time_s"].max()].sort_values("robots")
        ax.plot(p_end["robots"], p_end["yield_mean"], ls="--", marker="x", color=colour,
                label=f"{strategy}: rate equations (LNA mean)")
    _robot_axis(ax, final["robots"])
    ax.set_xlabel("robots (puzzles' worth = robots / 4, constant density)")
    ax.set_ylabel(f"final yield after {duration:.0f} s")
    ax.set_ylim(-0.03, 1.03)
    ax.set_title(f"Scale-up: yield against population{note}")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    plots.save(fig, path)


def _plot_xy(final: pd.DataFrame, column: str, path: Path, ylabel: str, title: str,
             logy: bool = False, note: str = "") -> None:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4.0))
    for strategy, g in final.groupby("strategy"):
        g = g.sort_values("robots")
        ax.plot(g["robots"], g[column], marker="o", color=plots.label_colour(strategy),
                label=strategy)
    _robot_axis(ax, final["robots"])
    if logy:
        ax.set_yscale("log")
    ax.set_xlabel("robots (constant density)")
    ax.set_ylabel(ylabel)
    ax.set_title(f"{title}{note}")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    plots.save(fig, path)


def run(out_dir: str | Path, small: bool = False, workers: int | None = None,
        scheduler: str | None = None,
        model: str | Path | Sequence[str | Path] | None = None) -> dict:
    """Run experiment 6 into ``out_dir`` and return its metrics.

    Args:
        out_dir: Results folder (created).
        small: The test suite's setting (4 and 8 robots, seconds; a smoke test).
        workers: Sweep worker processes (default: all cores).
        scheduler: A Dask scheduler address for the sweeps.
        model: Calibrated phase model files (``swarm-assembly model calibrate``),
            at most one per strategy (:func:`model_files`); default the
            geometry-only nominal model.
    """
    from experiments.abm_job import require_stochastic

    require_stochastic()
    files = model_files(model)  # a bad model file stops the run here
    model_name = "; ".join(f"{s}: {_model_name(f)}" for s, f in files.items())
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    config = load_config(NAME)
    if small:
        config = with_overrides(config, SMALL)
    duration = float(config["base"]["duration_s"])
    populations = SMALL_POPULATIONS if small else POPULATIONS
    rows, species = [], []
    for robots in populations:
        tables = run_experiment_sweep(population_config(config, robots), out, f"pop_{robots}r",
                                      workers=workers, scheduler=scheduler)
        tag = f"{robots}r/"
        rows.append(tables.replicates.assign(run=tag + tables.replicates["run"].astype(str),
                                             robots=robots,
                                             puzzles=max(1, robots // ROBOTS_PER_PUZZLE),
                                             arena_radius=arena_radius(robots)))
        species.append(tables.species.assign(run=tag + tables.species["run"].astype(str)))
    all_rows = pd.concat(rows, ignore_index=True)
    all_species = pd.concat(species, ignore_index=True)
    ok = all_rows[all_rows["status"] == "ok"].copy()
    ok["completion_time_s"] = ok["completion_time_s"].astype(float)
    curves = plots.yield_curves(all_species, ok)
    stats = plots.curve_stats(curves, by=["robots", "strategy"], t_end=duration)
    stats.to_csv(out / "yield_curves.csv", index=False)
    for strategy, g in stats.groupby("strategy"):
        plots.plot_curves({f"{r} robots": gr for r, gr in g.groupby("robots")},
                          out / f"yield_curves_{strategy}.png", quantiles=False,
                          title=f"Scale-up, {strategy}: yield over time (mean ± sd)"
                          + (" (smoke test)" if small else ""))
    sample = float(config["base"]["sample_interval_s"])
    points = round(duration / sample) + 1
    calls = [(files[s], r, s, duration, points) for r in populations for s in STRATEGIES]
    prediction = pd.concat(map_in_processes(prediction_job, calls, workers),
                           ignore_index=True)
    prediction.to_csv(out / "prediction.csv", index=False)
    final = _final_table(ok)
    end = prediction[prediction["time_s"] == prediction["time_s"].max()]
    final = final.merge(end[["robots", "strategy", "yield_mean", "yield_sd"]].rename(
        columns={"yield_mean": "predicted_mean", "yield_sd": "predicted_sd"}),
        on=["robots", "strategy"], how="left")
    final.to_csv(out / "final.csv", index=False)
    note = " (smoke test)" if small else ""
    _plot_yield(final, prediction, out / "yield_vs_population.png", duration, note)
    if final["completion_time_median_s"].notna().any():
        _plot_xy(final, "completion_time_median_s", out / "completion_time_vs_population.png",
                 "median completion time (s), replicates that complete",
                 "Scale-up: completion time", note=note)
    _plot_xy(final, "wall_s_per_sim_s_mean", out / "wall_time_per_sim_s.png",
             "wall seconds per simulated second (mean)", "Scale-up: cost of simulating",
             logy=True, note=note)
    findings = []
    for (robots, strategy), g in ok.groupby(["robots", "strategy"]):
        pred = final[(final["robots"] == robots) & (final["strategy"] == strategy)]
        p = float(pred["predicted_mean"].iloc[0]) if len(pred) else math.nan
        findings.append(st.mean_finding(
            f"mean final yield after {duration:.0f} s, {robots} robots, {strategy} "
            f"(rate equations predict {p:.3f})", g["yield"], bounded=(0.0, 1.0),
            smoke=small, quantity="final_yield_mean", robots=int(robots), strategy=strategy,
            predicted=p))
        done = g["completion_time_s"].dropna()
        findings.append(st.median_finding(
            f"median completion time, {robots} robots, {strategy} (the {len(done)} of "
            f"{len(g)} replicates that complete)", done, smoke=small,
            quantity="completion_time_median_s", robots=int(robots), strategy=strategy))
        findings.append(st.mean_finding(
            f"wall seconds per simulated second, {robots} robots, {strategy}",
            g["wall_time_s"] / g["sim_time_s"], smoke=small, completions=False,
            quantity="wall_s_per_sim_s", robots=int(robots), strategy=strategy))
    metrics = {"populations": list(populations), "duration_s": duration,
               "robots_per_m2": density(populations[0]), "prediction_model": model_name,
               "failed": int((all_rows["status"] != "ok").sum())}
    reps = ", ".join(f"{r}: {replicates_for(r, int(config['replicates']))}" for r in populations)
    write_findings(out, "Experiment 6: the scale-up at constant density",
                   f"robots {list(populations)} (puzzles = robots / 4, "
                   f"{density(populations[0]):.2f} robots per m^2), both strategies, "
                   f"{duration:.0f} s; replicates per strategy {{{reps}}}; prediction: "
                   f"{model_name} phase model, LNA", findings, metrics,
                   question=QUESTION, small=small,
                   figures=existing(out, ["yield_vs_population.png", "yield_curves_planned.png",
                                          "yield_curves_stochastic.png",
                                          "completion_time_vs_population.png",
                                          "wall_time_per_sim_s.png"]),
                   data=existing(out, ["final.csv", "yield_curves.csv", "prediction.csv"]),
                   configs=[f"pop_{r}r.toml" for r in populations])
    return metrics


def main(argv: list[str] | None = None) -> int:
    """``python -m experiments.exp_scaleup OUT [--small] [--workers N] [--scheduler URL]
    [--model MODEL.toml [MODEL.toml]]``."""
    return experiment_main(run, "python -m experiments.exp_scaleup", argv, model_option=True)


if __name__ == "__main__":
    sys.exit(main())
