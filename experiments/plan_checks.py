"""Acceptance checks of the shipped plans in the robot simulation.

``python -m experiments.plan_checks [--seeds 10] [--duration 1800] [PLAN ...]`` runs
every shipped plan (``experiments/plans/*.toml``) with both strategies (the
populations of :func:`population`), and prints one line
per (plan, strategy): completed seeds, median completion time and bonds formed.
Every run checks that its bonds are all in the plan and that the base pieces
are conserved at every sample (species.csv).
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

from abm.results import run_scenario
from abm.scenario import Scenario
from experiments import plans_dir
from reactions.plan import AssemblyPlan, load_plan


def robots_needed(plan: AssemblyPlan) -> int:
    """Robots for one puzzle's worth: two per bond that can happen at once, at least 4."""
    return max(4, 2 * max(1, len(plan.base_species) // 2))


def check_run(plan: AssemblyPlan, summary: dict) -> list[str]:
    """Problems of one run: bonds outside the plan, base pieces not conserved."""
    problems = []
    events = summary["events_table"]
    names = {"+".join(b.reactants) + "->" + b.product for b in plan.bonds}
    bonds = events[events["kind"] == "bond"]
    for r, p in zip(bonds["reactants"], bonds["product"], strict=True):
        if f"{r}->{p}" not in names:
            problems.append(f"bond {r}->{p} is not in the plan")
    species = summary["species_table"]
    total = sum(summary["pieces"].values())
    for t, rows in species.groupby("time_s"):
        pieces = sum(int(c) * plan.size(str(s)) for s, c in zip(rows["species"], rows["count"],
                                                                strict=True))
        if pieces != total:
            problems.append(f"t={t}: {pieces} base pieces counted, {total} placed")
            break
    return problems


STOCHASTIC_PUZZLES = 3
"""Puzzles' worth of the stochastic runs: bonds form only where carried loads touch,
so a lone puzzle's few carriers may wander for minutes without meeting."""


def population(plan: AssemblyPlan, strategy: str) -> tuple[int, dict[str, int]]:
    """Robots and pieces of a check: one puzzle's worth with the robots it needs
    (planned); three puzzles' worth and twice the robots (stochastic)."""
    if strategy == "planned":
        return robots_needed(plan), plan.puzzles_worth(1)
    return 2 * robots_needed(plan), plan.puzzles_worth(STOCHASTIC_PUZZLES)


def run_plan(path: Path, strategy: str, seeds: range, duration_s: float) -> dict:
    """Run one plan over ``seeds``; returns counts and completion times."""
    plan = load_plan(path)
    done, times, bonded, problems = 0, [], 0, []
    robots, pieces = population(plan, strategy)
    for seed in seeds:
        sc = Scenario(robots=robots, pieces=pieces, plan=plan,
                      strategy=strategy, seed=seed, duration_s=duration_s)  # fmt: skip
        s = run_scenario(sc, None, plot=False)
        problems += check_run(plan, s)
        ev = s["events_table"]
        bonded += int((ev["kind"] == "bond").any())
        if s["completed"] == s["possible"] and s["possible"] > 0:
            done += 1
            times.append(s["completion_time_s"])
    return {"plan": path.stem, "strategy": strategy, "seeds": len(seeds), "completed": done,
            "with_a_bond": bonded, "median_s": statistics.median(times) if times else None,
            "problems": problems}  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    """Print one line per (plan, strategy); exit 1 if a run broke a rule."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("plans", nargs="*", help="plan names (default: every shipped plan)")
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--duration", type=float, default=1800.0)
    ap.add_argument("--strategies", default="planned,stochastic")
    args = ap.parse_args(argv)
    names = args.plans or sorted(p.stem for p in plans_dir().glob("*.toml"))
    bad = 0
    for strategy in args.strategies.split(","):
        for name in names:
            seeds = range(args.first_seed, args.first_seed + args.seeds)
            r = run_plan(plans_dir() / f"{name}.toml", strategy, seeds, args.duration)
            med = "-" if r["median_s"] is None else f"{r['median_s']:.0f} s"
            print(f"{r['plan']:<14} {strategy:<10} completed {r['completed']}/{r['seeds']}, "
                  f"median {med}, a bond in {r['with_a_bond']}/{r['seeds']}, "
                  f"problems {len(r['problems'])}", flush=True)  # fmt: skip
            bad += len(r["problems"])
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
