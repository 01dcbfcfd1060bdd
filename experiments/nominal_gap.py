"""Which measured quantity the geometry-only model lacks: experiment 4's gap, group by group.

The geometry-only model (phase durations from the controllers' nominal
speeds, distances and timeouts, no failures, a well-mixed search for a
partner) reaches half yield sooner than the robots. Each row of
``nominal_gap.csv`` predicts a population with one group of parameters
(:data:`reactions.phase_groups.GROUPS`) taken from the calibrated model into
the geometry-only one (``geometry only + group``), or from the geometry-only
model into the calibrated one (``calibrated - group``), against the same
simulated replicates as ``merit.csv`` (the same figures and percentile
bootstrap, :func:`experiments.exp_models.merit_with_intervals`, on resamples
of its own that every variant of a population shares). A group whose taking
moves the time to half yield most is what the geometry-only model misses.

``python -m experiments.nominal_gap RESULTS [--method ode|ssa] [--bootstrap N] [--workers N]``
reads a finished experiment 4 folder (``python -m experiments.exp_models
RESULTS``: its model files and sweeps) and writes ``nominal_gap.csv`` (and
``stochastic/nominal_gap.csv``) there; experiment 4 writes them itself.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd

from experiments import exp_models
from experiments.parallel import map_in_processes

NOMINAL = "geometry only"
CALIBRATED = "calibrated"
PAIRING_AND_SEARCH = ("pairing_outcome", "partner_search")
"""The two groups the planned strategy's gap is made of (``docs/reactions.md``)."""
GAP_BOOTSTRAP = 1000
COLUMNS = ("population", "role", "robots", "puzzles", "arena_radius", "variant", "base",
           "taken", "method", "replicates", "t_half_ratio", "t_half_ratio_lo",
           "t_half_ratio_hi", "nrmse", "nrmse_lo", "nrmse_hi", "final_yield_model",
           "final_yield_sim", "t_half_sim_s")


def variants() -> list[tuple[str, str, tuple[str, ...]]]:
    """``(label, base model, groups taken from the other model)`` of every row."""
    from reactions.phase_groups import GROUPS

    out = [(NOMINAL, "nominal", ())]
    out += [(f"{NOMINAL} + {g}", "nominal", (g,)) for g in GROUPS]
    out.append((f"{NOMINAL} + {' + '.join(PAIRING_AND_SEARCH)}", "nominal", PAIRING_AND_SEARCH))
    out += [(f"{CALIBRATED} - {g}", "calibrated", (g,)) for g in GROUPS]
    out.append((CALIBRATED, "calibrated", ()))
    return out


def gap_job(model_file: str, strategy: str, base: str, taken: tuple[str, ...], method: str,
            pop, seed: int, trajectories: int):
    """One variant's prediction of one population (picklable inputs, any process)."""
    from reactions.phase_groups import with_groups
    from reactions.phase_model import load_model, nominal_model

    calibrated = load_model(model_file)
    nominal = nominal_model(calibrated.plan, strategy)
    model = (with_groups(nominal, calibrated, taken) if base == "nominal"
             else with_groups(calibrated, nominal, taken))
    return exp_models.predict_population("model", method, {"model": model}, calibrated.plan,
                                         SimpleNamespace(pop=pop), seed, trajectories)


def gap_table(model_file: str | Path, sims: Sequence[tuple[exp_models.SimPopulation, str]],
              strategy: str = "planned", methods: Sequence[str] = ("ode",),
              trajectories: int = exp_models.SSA_TRAJECTORIES,
              bootstrap: int = GAP_BOOTSTRAP, seed: int = 0,
              workers: int | None = None) -> pd.DataFrame:
    """Every variant of :func:`variants` against every ``(population, role)`` of ``sims``."""
    rows = variants()
    calls = [(str(model_file), strategy, base, taken, method, sim.pop, seed + 1000 + i,
              trajectories)
             for i, (sim, _) in enumerate(sims) for _, base, taken in rows for method in methods]
    predictions = iter(map_in_processes(gap_job, calls, workers))
    out = []
    for i, (sim, role) in enumerate(sims):
        for label, base, taken in rows:
            for method in methods:
                mean, sd, _ = next(predictions)
                # every variant of a population is judged on the same resamples
                rng = np.random.default_rng([seed, i])
                merit = exp_models.merit_with_intervals(sim, mean, sd, None, rng, bootstrap)
                out.append({"population": sim.label, "role": role, "robots": sim.pop.robots,
                            "puzzles": sim.pop.puzzles, "arena_radius": sim.pop.circumradius,
                            "variant": label, "base": base, "taken": "+".join(taken),
                            "method": method, **merit})
    table = pd.DataFrame(out)
    return table[[c for c in COLUMNS if c in table.columns]]


def populations(train, tests, t_end: float, training: tuple[int, int, float | None]
                ) -> list[tuple[exp_models.SimPopulation, str]]:
    """``(population, role)``: each test sweep ``(tables, robots, puzzles, radius)``, then
    the training sweep (``training``: its robots, puzzles, radius)."""
    from reactions.plan import report_plan

    plan = report_plan()
    sims = [(exp_models.sim_population(tables, plan, r, k, a, t_end), "test")
            for tables, r, k, a in tests]
    return [*sims, (exp_models.sim_population(train, plan, *training, t_end), "training")]


def experiment_sims(folder: Path, strategy: str) -> list[tuple[exp_models.SimPopulation, str]]:
    """The test populations of a finished experiment 4 folder (full settings, or
    ``--small`` ones as its ``findings.json`` says), then its training runs."""
    import json

    from experiments.model_evaluate import sweep_tables

    try:
        small = bool(json.loads((folder / "findings.json").read_text(encoding="utf-8"))
                     .get("smoke"))
    except (OSError, ValueError, AttributeError):
        raise ValueError(f"{str(folder / 'findings.json')!r} cannot be read; valid: a "
                         "finished experiment 4 folder (python -m experiments.exp_models)"
                         ) from None
    config, prefix, tests = exp_models.settings(small, strategy)
    tables = [(sweep_tables(folder / exp_models.sweep_name(prefix, r, k, a)), r, k, a)
              for r, k, a in tests]
    training = (int(config["grid"]["robots"][0]), int(config["grid"]["puzzles"][0]), None)
    return populations(sweep_tables(folder / f"{prefix}train"), tables,
                       float(config["base"]["duration_s"]), training)


KEY_TAKEN: dict[str, tuple[tuple[str, ...], ...]] = {
    "planned": ((), ("pairing_outcome",), ("partner_search",), PAIRING_AND_SEARCH),
    "stochastic": ((), ("partner_search",)),
}
"""The geometry-only rows the findings state (the groups that move it; the others
are in ``nominal_gap.csv``)."""


def gap_findings(table: pd.DataFrame, small: bool, strategy: str = "planned") -> list[dict]:
    """Time to half yield of the geometry-only model, alone and with the measured
    groups that move it, per test population (``experiments.stats.finding``)."""
    from experiments import stats as st

    method = ("model's time to half the simulation's final mean yield over the "
              "simulation's; percentile bootstrap over its replicates, seeded")
    keys = {"+".join(t) for t in KEY_TAKEN[strategy]}
    rows = table[(table["base"] == "nominal") & (table["role"] == "test")
                 & table["taken"].isin(keys)]
    out = []
    for row in rows.itertuples():
        claim = (f"{strategy}, {row.population}, {row.variant} ({row.method.upper()}): "
                 "time to half yield, model / simulation")
        out.append(st.interval_finding(
            claim, row.t_half_ratio, row.t_half_ratio_lo, row.t_half_ratio_hi,
            int(row.replicates), method, smoke=small, quantity="nominal_gap_t_half_ratio",
            population=row.population, variant=row.variant, strategy=strategy, role="test"))
    return out


def main(argv: list[str] | None = None) -> int:
    """Command-line entry (exit 2 with one line for bad input)."""
    parser = argparse.ArgumentParser(prog="python -m experiments.nominal_gap",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("results", type=Path, help="a finished experiment 4 folder")
    parser.add_argument("--method", choices=("ode", "ssa"), default="ode",
                        help="solver of every variant (default ode)")
    parser.add_argument("--trajectories", type=int, default=exp_models.SSA_TRAJECTORIES,
                        help=f"SSA trajectories (default {exp_models.SSA_TRAJECTORIES})")
    parser.add_argument("--bootstrap", type=int, default=GAP_BOOTSTRAP,
                        help=f"resamples of the replicates (default {GAP_BOOTSTRAP})")
    parser.add_argument("--workers", type=int, default=None, help="processes (default: cores)")
    args = parser.parse_args(argv)
    try:
        if args.trajectories < 2:
            raise ValueError(f"--trajectories {args.trajectories}; valid: an integer >= 2")
        if args.bootstrap < 1:
            raise ValueError(f"--bootstrap {args.bootstrap}; valid: an integer >= 1")
        if args.workers is not None and args.workers < 1:
            raise ValueError(f"--workers {args.workers}; valid: an integer >= 1")
        jobs = []  # every input read before anything is written
        for strategy, sub in (("planned", ""), ("stochastic", "stochastic")):
            model_file = args.results / sub / "model.toml"
            if not model_file.is_file():
                raise ValueError(f"{str(model_file)!r} is not a file; valid: a finished "
                                 "experiment 4 folder (python -m experiments.exp_models)")
            jobs.append((strategy, model_file, experiment_sims(args.results, strategy)))
        tables = [(strategy, model_file.parent,
                   gap_table(model_file, sims, strategy, (args.method,), args.trajectories,
                             bootstrap=args.bootstrap, workers=args.workers))
                  for strategy, model_file, sims in jobs]
        for strategy, out, table in tables:
            write_gap(table, out)
            print(summary(table, strategy))
    except ValueError as err:
        print(f"error: {str(err).splitlines()[0]}", file=sys.stderr)
        return 2
    return 0


def write_gap(table: pd.DataFrame, out_dir: Path) -> Path:
    """``nominal_gap.csv`` in ``out_dir`` (written whole or not at all)."""
    from reactions.sbml import write_text_atomic

    path = Path(out_dir) / "nominal_gap.csv"
    write_text_atomic(path, table.to_csv(index=False))
    return path


def summary(table: pd.DataFrame, strategy: str) -> str:
    """Time to half yield, model over simulation, of every variant (rows) and population."""
    wide = table.pivot_table(index="variant", columns="population", values="t_half_ratio",
                             sort=False)
    return f"{strategy}: time to half yield, model / simulation\n" + wide.round(2).to_string()


if __name__ == "__main__":
    sys.exit(main())
