"""Checks that robots keep moving and the report's scenario completes, one command each.

Run ``python -m experiments.liveness_checks CHECK [options]`` with CHECK:

- ``report``: the report's scenario (4 robots, one puzzle's worth) on
  ``--seeds`` seeds from ``--first`` (default 1000-1099), at the defaults and
  with ``--literal``, or with departures turned off one by one
  (``--off NAME``, repeatable; ``--off each`` for every one): seeds that
  complete within 20 simulated minutes, the completion rate with its 95%
  Wilson interval, the median completion time with its 95% order-statistic
  interval, APPROACH_ROBOT timeouts;
- ``pinned``: 30 robots, 6 puzzles' worth, both strategies, 1 simulated hour
  (``--duration``), every fault on, invariants re-derived every step, poses
  every second: spans in which a working robot moves less than 2 cm while
  staying in one state for more than 60 s (:func:`pinned_spans`);
- ``putdown``: 4 robots, ``--puzzles`` puzzles' worth, ``--seeds`` seeds,
  30 simulated minutes, ``--put-down`` seconds (one or more values): mean
  yield with its 95% t interval.

Prints one JSON object per line (and appends them to ``--out``).
"""

from __future__ import annotations

import argparse
import statistics
import sys

import numpy as np
import pandas as pd
from scipy import stats

from abm.controllers.deviations import DEVIATIONS
from abm.engine.simulation import Simulation
from abm.results import run_scenario
from abm.scenario import Scenario
from experiments.acceptance import ALL_FAULTS, emit
from experiments.stats import mean_finding, wilson
from reactions.plan import report_plan

PIN_WINDOW_S = 60.0
"""A robot is pinned when it stays in one state for more than this (s) ..."""
PIN_MIN_MOVE_M = 0.02
"""... while moving less than this (m) from where the span began."""
REPORT_LIMIT_S = 1200.0
"""The report's scenario must complete within 20 simulated minutes."""
# --- statistics -----------------------------------------------------------------
def median_interval(values, level: float = 0.95) -> tuple[float, float] | None:
    """Distribution-free interval of the median from order statistics (None if n < 6)."""
    x = np.sort(np.asarray(values, dtype=float))
    n = len(x)
    if n < 6:
        return None
    # k (1-based) with P(B <= k - 1) < alpha / 2, B ~ Bin(n, 1/2): [x_(k), x_(n-k+1)]
    k = int(stats.binom.ppf((1 - level) / 2, n, 0.5))
    if k < 1:
        return None
    return (float(x[k - 1]), float(x[n - k]))


def pinned_spans(
    poses: pd.DataFrame,
    window_s: float = PIN_WINDOW_S,
    min_move_m: float = PIN_MIN_MOVE_M,
) -> list[dict]:
    """Spans in which a robot stays in one state for more than ``window_s`` seconds
    while moving less than ``min_move_m`` from where the span began.

    Args:
        poses: ``poses.csv`` as a DataFrame (``Recorder.poses_table``).
        window_s: Length of the span (s); a span must be strictly longer.
        min_move_m: Largest distance from the span's first sample (m).

    Returns:
        One dict per pinned robot and state run (its first pinned span):
        ``robot``, ``state``, ``from_s``, ``to_s``, ``moved_m``. Robots in
        state ``BROKEN`` are left out.
    """
    found = []
    for robot, df in poses.sort_values(["robot", "time_s"]).groupby("robot", sort=True):
        t = df.time_s.to_numpy()
        xy = df[["x", "y"]].to_numpy()
        st = df.state.to_numpy()
        cut = np.flatnonzero(st[1:] != st[:-1]) + 1
        for a, b in zip(np.r_[0, cut], np.r_[cut, len(st)], strict=True):
            if st[a] == "BROKEN" or t[b - 1] - t[a] <= window_s:
                continue
            ts, ps = t[a:b], xy[a:b]
            end = np.searchsorted(ts, ts + window_s, side="right")  # first sample past the span
            ok = np.flatnonzero(end < len(ts))
            if not len(ok):
                continue
            worst = np.zeros(len(ok))
            for lag in range(1, int(end[ok].max() - ok.min()) + 1):
                j = ok + lag
                inside = j <= end[ok]
                jj = np.minimum(j, len(ts) - 1)
                d = np.hypot(*(ps[jj] - ps[ok]).T)
                worst = np.where(inside, np.maximum(worst, d), worst)
            bad = np.flatnonzero(worst < min_move_m)
            if len(bad):
                i = ok[bad[0]]
                found.append(
                    {
                        "robot": int(robot),
                        "state": str(st[a]),
                        "from_s": float(ts[i]),
                        "to_s": float(ts[end[i]]),
                        "moved_m": round(float(worst[bad[0]]), 4),
                    }
                )
    return found


# --- checks ---------------------------------------------------------------------
def report_runs(seeds, **keys) -> dict:
    """The report's scenario on ``seeds``: completions, rate, median time, timeouts."""
    times, done, timeouts = [], 0, 0
    per_seed = {}
    for seed in seeds:
        sc = Scenario(seed=seed, duration_s=REPORT_LIMIT_S, **keys)
        s = run_scenario(sc, None)
        t = s["completion_time_s"]
        if s["completed"] == s["possible"] and t is not None and t <= REPORT_LIMIT_S:
            done += 1
            times.append(t)
        ev = s["events_table"]
        timeouts += int(
            ((ev.kind == "robot_state") & (ev.from_state == "APPROACH_ROBOT")
             & (ev.to_state == "SEARCH_FOR_ROBOT")).sum()
        )  # fmt: skip
        per_seed[seed] = t
        print(f"seed {seed}: {t}", file=sys.stderr, flush=True)
    n = len(per_seed)
    lo, hi = wilson(done, n)
    med = statistics.median(times) if times else None
    mci = median_interval(times)
    return {
        "n": n,
        "completed": done,
        "rate": done / n if n else None,
        "rate_ci95": [round(lo, 3), round(hi, 3)],
        "median_s": med,
        "median_ci95": None if mci is None else [round(mci[0], 2), round(mci[1], 2)],
        "approach_robot_failures": timeouts,
        "failed_seeds": [k for k, v in per_seed.items() if v is None],
    }


def pinned_run(strategy: str, duration: float, seed: int = 0, poses_every: float = 1.0) -> dict:
    """One long run with every fault on: pinned spans from its poses, invariants every step."""
    sc = Scenario(
        robots=30,
        pieces=report_plan().puzzles_worth(6),
        strategy=strategy,
        duration_s=duration,
        seed=seed,
        sample_interval_s=10.0,
        faults=ALL_FAULTS,
    )
    sim = Simulation(sc, strict_invariants=True, poses_every_s=poses_every)
    try:
        summary = sim.run()
    finally:
        sim.close()
    poses = sim.recorder.poses_table()
    spans = pinned_spans(poses)
    return {
        "strategy": strategy,
        "seed": seed,
        "sim_time_s": summary["sim_time_s"],
        "completed": summary["completed"],
        "possible": summary["possible"],
        "broken_robots": len(getattr(sim, "broken_robots", ())),
        "stall_escapes": summary.get("stall_escapes"),
        "put_downs": summary.get("put_downs"),
        "pinned": spans,
        "invariants": "held every step",
        "wall_s": round(summary["wall_time_s"], 1),
    }


def putdown_runs(puzzles: int, seeds, put_down: float, duration: float = 1800.0) -> dict:
    """4 robots, ``puzzles`` puzzles' worth: mean yield within ``duration``."""
    ys = []
    for seed in seeds:
        sc = Scenario(
            robots=4,
            pieces=report_plan().puzzles_worth(puzzles),
            duration_s=duration,
            seed=seed,
            sample_interval_s=10.0,
            put_down_timeout_s=put_down,
        )
        ys.append(run_scenario(sc, None)["yield"])
        print(f"seed {seed}: yield {ys[-1]}", file=sys.stderr, flush=True)
    mean = mean_finding(f"mean yield, 4 robots, {puzzles} puzzles' worth, put-down {put_down:g} s",
                        ys, bounded=(0.0, 1.0))
    lo, hi = mean["ci_low"], mean["ci_high"]
    return {
        "puzzles": puzzles,
        "put_down_timeout_s": put_down,
        "n": len(ys),
        "mean_yield": round(float(np.mean(ys)), 4),
        "mean_yield_ci95": [None if lo is None else round(lo, 3),
                            None if hi is None else round(hi, 3)],
        "ci_method": mean["method"],
        "yields": ys,
    }


def main(argv=None) -> int:
    """Command line: see the module docstring."""
    ap = argparse.ArgumentParser(prog="python -m experiments.liveness_checks")
    ap.add_argument("check", choices=("report", "pinned", "putdown"))
    ap.add_argument("--seeds", type=int, default=100)
    ap.add_argument("--first", type=int, default=1000)
    ap.add_argument("--literal", action="store_true")
    ap.add_argument("--off", action="append", default=[], help="a departure, or 'each'")
    ap.add_argument("--duration", type=float, default=3600.0)
    ap.add_argument("--strategy", action="append", help="planned and/or stochastic")
    ap.add_argument("--puzzles", type=int, default=2)
    ap.add_argument("--put-down", type=float, action="append")
    ap.add_argument("--out")
    a = ap.parse_args(argv)
    seeds = range(a.first, a.first + a.seeds)
    if a.check == "report":
        if a.off == ["each"]:
            variants = [(name, {"deviations_off": (name,)}) for name in DEVIATIONS]
        elif a.off:
            variants = [("+".join(a.off), {"deviations_off": tuple(a.off)})]
        elif a.literal:
            variants = [("literal", {"literal": True})]
        else:
            variants = [("defaults", {})]
        for label, keys in variants:
            emit({"check": "report", "variant": label, **report_runs(seeds, **keys)}, a.out)
    elif a.check == "pinned":
        for strategy in a.strategy or ["planned", "stochastic"]:
            emit({"check": "pinned", **pinned_run(strategy, a.duration, a.first)}, a.out)
    else:
        for value in a.put_down or [120.0]:
            row = putdown_runs(a.puzzles, seeds, value)
            emit({"check": "putdown", **row}, a.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
