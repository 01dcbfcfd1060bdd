"""Experiment 4's evaluation on sweeps already run: calibrate on one, predict others.

``python -m experiments.model_evaluate OUT --train SWEEP --test SWEEP:ROBOTS:PUZZLES[:RADIUS] ...``
calibrates the phase-resolved model on the training sweep's event logs and
writes ``merit.csv``, ``curves.csv``, ``model.toml`` and one figure per test
population (:func:`experiments.exp_models.evaluate`). A sweep folder that
was stopped before it consolidated its tables is read from its finished
parts (``parts/*/row.json``), so the figures carry the replicates actually
run.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import pandas as pd

from experiments import exp_models
from experiments.exp_common import SweepTables


def sweep_tables(folder: str | Path) -> SweepTables:
    """A sweep's tables: consolidated, or gathered from its finished parts."""
    folder = Path(folder)
    if (folder / "replicates.parquet").is_file():
        events = folder / "events.parquet"
        return SweepTables(folder, pd.read_parquet(folder / "replicates.parquet"),
                           pd.read_parquet(folder / "species.parquet"),
                           pd.read_parquet(events) if events.is_file() else None)
    rows, species, events = [], [], []
    for part in sorted((folder / "parts").glob("*/row.json")):
        row = json.loads(part.read_text(encoding="utf-8"))
        if row.get("status") != "ok" or not (part.parent / "species.parquet").is_file():
            continue
        rows.append(row)
        sp = pd.read_parquet(part.parent / "species.parquet")
        species.append(sp.assign(run=row["run"]))
        if (part.parent / "events.parquet").is_file():
            events.append(pd.read_parquet(part.parent / "events.parquet").assign(run=row["run"]))
    if not rows:
        raise ValueError(f"{str(folder)!r} is not a sweep folder with finished runs")
    return SweepTables(folder, pd.DataFrame(rows), pd.concat(species, ignore_index=True),
                       pd.concat(events, ignore_index=True) if events else None)


def parse_test(spec: str) -> tuple[str, int, int, float | None]:
    """``SWEEP:ROBOTS:PUZZLES[:RADIUS]`` -> (folder, robots, puzzles, radius or None)."""
    parts = spec.rsplit(":", 3) if spec.count(":") >= 3 else spec.rsplit(":", 2)
    try:
        folder, robots, puzzles = parts[0], int(parts[1]), int(parts[2])
        radius = float(parts[3]) if len(parts) == 4 else None
    except (IndexError, ValueError):
        raise ValueError(f"test {spec!r} is invalid; valid: SWEEP:ROBOTS:PUZZLES[:RADIUS], "
                         "e.g. runs/test16:16:4 or runs/big:8:2:1.6") from None
    if robots < 1 or puzzles < 1 or (radius is not None and not radius > 0):
        raise ValueError(f"test {spec!r}: robots and puzzles must be >= 1, radius > 0")
    return folder, robots, puzzles, radius


def main(argv: list[str] | None = None) -> int:
    """Command-line entry (exit 2 with one line for bad input)."""
    parser = argparse.ArgumentParser(prog="python -m experiments.model_evaluate")
    parser.add_argument("out", type=Path, help="results folder")
    parser.add_argument("--train", required=True, help="training sweep folder (events = true)")
    parser.add_argument("--test", required=True, nargs="+",
                        help="SWEEP:ROBOTS:PUZZLES[:RADIUS] (radius only where the sweep set it)")
    parser.add_argument("--t-end", type=float, default=600.0, help="horizon (s); default 600")
    parser.add_argument("--trajectories", type=int, default=exp_models.SSA_TRAJECTORIES,
                        help=f"SSA trajectories (default {exp_models.SSA_TRAJECTORIES})")
    parser.add_argument("--bootstrap", type=int, default=300, help="bootstrap resamples (300)")
    parser.add_argument("--models", default="phase,phase_nominal",
                        help=f"comma-separated of {','.join(exp_models.MODELS)}")
    parser.add_argument("--methods", default="ssa,ode",
                        help=f"comma-separated of {','.join(exp_models.METHODS)}")
    parser.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    args = parser.parse_args(argv)
    try:
        models = [m for m in args.models.split(",") if m]
        methods = [m for m in args.methods.split(",") if m]
        bad = [m for m in models if m not in exp_models.MODELS]
        bad += [m for m in methods if m not in exp_models.METHODS]
        if bad or not models or not methods:
            raise ValueError(f"unknown model or method {bad}; valid models "
                             f"{','.join(exp_models.MODELS)}, methods "
                             f"{','.join(exp_models.METHODS)}")
        if args.trajectories < 2 or args.bootstrap < 1 or not args.t_end > 0:
            raise ValueError("--trajectories must be >= 2, --bootstrap >= 1, --t-end > 0")
        tests = [parse_test(t) for t in args.test]
        train = sweep_tables(args.train)
        tables = [(sweep_tables(f), r, k, a) for f, r, k, a in tests]
        merit = exp_models.evaluate(train, tables, args.out, args.t_end, args.trajectories,
                                    args.bootstrap, args.seed, workers=1,
                                    model_names=models, methods=methods)
    except ValueError as err:
        print(f"error: {str(err).splitlines()[0]}", file=sys.stderr)
        return 2
    cols = ["population", "role", "model", "method", "replicates", "nrmse", "nrmse_lo",
            "nrmse_hi", "nrmse_floor", "nrmse_floor_hi",
            "t_half_ratio", "t_half_ratio_lo", "t_half_ratio_hi", "sd_ratio_at_half",
            "sd_ratio_at_half_lo", "sd_ratio_at_half_hi", "ks_p_min", "t_half_sim_s"]
    with pd.option_context("display.width", 250, "display.max_columns", 30):
        print(merit[[c for c in cols if c in merit.columns]].round(3).to_string(index=False))
    return 0


if __name__ == "__main__":
    sys.exit(main())
