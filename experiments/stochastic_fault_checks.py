"""Acceptance checks of the stochastic strategy and the faults, one command each.

Run ``python -m experiments.stochastic_fault_checks CHECK [--seeds N] [--out FILE]``
with CHECK one of:

- ``yield20``: default stochastic parameters, 20 robots, 4 puzzles' worth,
  30 simulated minutes, seeds 0..N-1: completed puzzles per seed;
- ``detach``: a long stochastic run (``--detach-rate``, default 0.05 /s):
  the detachment rate measured from ``events.csv`` (unbonds over the
  exposure, integrated exactly from the bond/unbond events) against the
  configured one;
- ``packet_loss``: the planned strategy on the report's scenario at packet
  loss 0, 0.1, ..., 0.5, seeds 0..N-1: seeds that complete, mean yield;
- ``soak``: 1 simulated hour (``--duration``), 30 robots, 6 puzzles' worth,
  every fault on, both strategies: invariants re-derived every step, the
  longest stay of a working robot in one state, resident memory by minute,
  jammed wandering windows (``--no-faults``: faults off; ``--stall-escape``:
  the opt-in stall escape on).

Prints one JSON object per line (and appends them to ``--out``).
"""

from __future__ import annotations

import argparse
import os
import sys
from collections import defaultdict

import numpy as np

from abm.engine.simulation import Simulation
from abm.results import run_scenario
from abm.scenario import Faults, Scenario
from experiments.acceptance import ALL_FAULTS, emit

STUCK_STEPS = 2000
"""Acceptance bound: no working robot stays longer than this (steps) in one state."""


def yield20(seeds: int, out: str | None, first: int = 0) -> None:
    """Completed puzzles in 30 minutes with the default stochastic parameters."""
    done = []
    for seed in range(first, first + seeds):
        sc = Scenario(
            robots=20,
            pieces={"1": 4, "2": 8, "3": 4, "4": 4},
            strategy="stochastic",
            duration_s=1800.0,
            seed=seed,
            sample_interval_s=10.0,
        )
        s = run_scenario(sc, None)
        first = s["events_table"].query("kind == 'bond' and product == '8'").time_s
        row = {"check": "yield20", "seed": seed, "completed": s["completed"],
               "first_completion_s": None if first.empty else float(first.iloc[0]),
               "encounters": s["encounters"], "wall_s": round(s["wall_time_s"], 1)}  # fmt: skip
        done.append(s["completed"])
        emit(row, out)
    emit({"check": "yield20", "completed_per_seed": done,
           "seeds_with_one": sum(c >= 1 for c in done)}, out)  # fmt: skip


def exposure_rates(events, plan, end_s: float, initial: dict | None = None) -> dict:
    """Unbonds and exposure (assembly-seconds) per species, from the event log.

    Args:
        events: ``events.csv`` as a DataFrame (``abm.outputs.recorder.read_events``).
        plan: The assembly plan.
        end_s: End of the run (s).
        initial: Base piece counts at the start (only the base species'
            exposures need them).
    """
    count: dict[str, int] = defaultdict(int)
    for b in plan.base_species:
        count[b] = (initial or {}).get(b, 0)
    expo: dict[str, float] = defaultdict(float)
    unb: dict[str, int] = defaultdict(int)
    last = 0.0
    rows = events[events.kind.isin(["bond", "unbond"])]
    for t, kind, reactants, product in zip(rows.time_s, rows.kind, rows.reactants, rows["product"],
                                           strict=True):  # fmt: skip
        for s, n in count.items():
            expo[s] += n * (t - last)
        last = t
        if kind == "bond":
            for s in reactants.split("+"):
                count[s] -= 1
            count[product] += 1
        else:  # the plan bond reactants -> product, reversed
            count[product] -= 1
            unb[product] += 1
            for s in reactants.split("+"):
                count[s] += 1
    for s, n in count.items():
        expo[s] += n * (end_s - last)
    return {"unbonds": dict(unb), "exposure_s": {s: v for s, v in expo.items() if v}}


def detach(seeds: int, rate: float, duration: float, out: str | None) -> None:
    """Measured against configured detachment rate (pooled over seeds)."""
    total_u: dict[str, int] = defaultdict(int)
    total_e: dict[str, float] = defaultdict(float)
    for seed in range(seeds):
        sc = Scenario(robots=20, pieces={"1": 4, "2": 8, "3": 4, "4": 4}, strategy="stochastic",
                      duration_s=duration, seed=seed, sample_interval_s=10.0, bond_prob=1.0,
                      detach_rate=rate)  # fmt: skip
        s = run_scenario(sc, None)
        r = exposure_rates(s["events_table"], sc.plan, s["sim_time_s"], dict(sc.pieces))
        for k, v in r["unbonds"].items():
            total_u[k] += v
        for k, v in r["exposure_s"].items():
            total_e[k] += v
        emit({"check": "detach", "seed": seed, **r}, out)
    breakable = [b.product for b in sc.plan.bonds if b.product not in sc.plan.finals]
    u = sum(total_u[s] for s in breakable)
    e = sum(total_e[s] for s in breakable)
    per = {s: round(total_u[s] / total_e[s], 5) for s in breakable if total_e[s]}
    emit({"check": "detach", "configured": rate, "measured": round(u / e, 5),
           "ratio": round(u / e / rate, 4), "unbonds": u, "exposure_s": round(e, 1),
           "per_species": per}, out)  # fmt: skip


def packet_loss(seeds: int, out: str | None) -> None:
    """Planned strategy, report's scenario, yield against packet loss."""
    for loss in (0.0, 0.1, 0.2, 0.3, 0.4, 0.5):
        ys, times = [], []
        for seed in range(seeds):
            s = run_scenario(Scenario(seed=seed, faults=Faults(packet_loss=loss)), None)
            ys.append(s["yield"])
            if s["completion_time_s"] is not None:
                times.append(s["completion_time_s"])
        emit({"check": "packet_loss", "packet_loss": loss, "completed_seeds": sum(ys),
               "seeds": seeds, "mean_yield": sum(ys) / seeds,
               "mean_completion_s": round(sum(times) / len(times), 1) if times else None},
              out)  # fmt: skip


def _rss_mb() -> float:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


WANDER_STATES = ("SEARCH_FOR_PIECE", "SEARCH_FOR_ROBOT")
"""The report's two Braitenberg states: no timeout, a robot stays in them while
there is nothing to find; held to moving instead (:data:`WANDER_MIN_PATH_M`)."""
WANDER_MIN_PATH_M = 1.0
"""A wandering robot travels at least this far (m) in every 2000 steps."""


class StateWatch:
    """A ``Simulation.step_hooks`` plug: stays in one state, wandering, memory by minute.

    A working robot is *stuck* when it stays more than :data:`STUCK_STEPS`
    steps in a state other than the wander states (the acceptance criterion), and
    *jammed* when it travels less than :data:`WANDER_MIN_PATH_M` in
    :data:`STUCK_STEPS` steps spent wandering (pushing its load against a
    wall or a body the IR does not see).
    """

    def __init__(self, sim) -> None:
        self.entry = [0] * sim.n_robots
        self.state = [c.state for c in sim.robots]
        self.longest: dict[str, int] = defaultdict(int)
        self.stuck: list = []
        self.jammed: list = []
        self.rss: list[tuple[int, float]] = []
        self.path = np.zeros(sim.n_robots)
        self.window = np.zeros(sim.n_robots)
        self.last_xy = sim.world.robot_poses()[:, :2]

    def __call__(self, sim, k: int, now: int) -> None:
        broken = getattr(sim, "broken_robots", set())
        xy = sim.world.robot_poses()[:, :2]
        self.path += np.hypot(*(xy - self.last_xy).T)
        self.last_xy = xy
        check = k % STUCK_STEPS == 0 and k > 0
        for r, ctrl in enumerate(sim.robots):
            if r in broken:
                continue
            if ctrl.state is not self.state[r]:
                self.state[r], self.entry[r] = ctrl.state, k
            dwell = k - self.entry[r]
            name = ctrl.state.value
            if dwell > self.longest[name]:
                self.longest[name] = dwell
            if name not in WANDER_STATES:
                if dwell == STUCK_STEPS + 1:
                    self.stuck.append((r, name, k))
            elif check and dwell >= STUCK_STEPS:
                moved = self.path[r] - self.window[r]
                if moved < WANDER_MIN_PATH_M:
                    self.jammed.append((r, name, k, round(float(moved), 3)))
        if check:
            self.window = self.path.copy()
        if now % 60_000 < 32:
            self.rss.append((now // 60_000, round(_rss_mb(), 1)))


def soak(
    duration: float,
    robots: int,
    out: str | None,
    strategies=("planned", "stochastic"),
    *,
    faults: bool = True,
    stall_escape: bool = False,
):
    """Both strategies (or the given ones) with every fault on (or off), invariants every step."""
    for strategy in strategies:
        sc = Scenario(robots=robots, pieces={"1": 6, "2": 12, "3": 6, "4": 6}, strategy=strategy,
                      duration_s=duration, seed=0, sample_interval_s=10.0,
                      faults=ALL_FAULTS if faults else Faults(),
                      stall_escape=stall_escape)  # fmt: skip
        sim = Simulation(sc, strict_invariants=True)
        watch = StateWatch(sim)
        sim.step_hooks.append(watch)
        try:
            s = sim.run()
        finally:
            sim.close()
        emit({"check": "soak", "strategy": strategy, "faults_on": faults,
               "stall_escape": stall_escape, "stall_escapes": s.get("stall_escapes", 0),
               "sim_time_s": s["sim_time_s"],
               "completed": s["completed"], "possible": s["possible"],
               "broken": len(getattr(sim, "broken_robots", ())),
               "longest_steps": dict(watch.longest),
               "stuck_over_2000": watch.stuck[:20], "n_stuck": len(watch.stuck),
               "jammed": watch.jammed[:20], "n_jammed": len(watch.jammed),
               "robots_jammed": len({j[0] for j in watch.jammed}),
               "rss_mb_by_minute": watch.rss, "event_rows": len(sim.recorder.event_rows),
               "faults": {k: v for k, v in s.items() if k.startswith("faults_")},
               "wall_s": round(s["wall_time_s"], 1)}, out)  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    """Command line (see the module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("check", choices=["yield20", "detach", "packet_loss", "soak"])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--detach-rate", type=float, default=0.05)
    ap.add_argument("--duration", type=float, default=None)
    ap.add_argument("--robots", type=int, default=30)
    ap.add_argument("--out", default=None)
    ap.add_argument("--strategy", default=None, help="soak: one strategy only")
    ap.add_argument("--no-faults", action="store_true", help="soak: every fault off")
    ap.add_argument("--stall-escape", action="store_true", help="soak: the opt-in stall escape")
    a = ap.parse_args(argv)
    if a.check == "yield20":
        yield20(a.seeds, a.out, a.first_seed)
    elif a.check == "detach":
        detach(a.seeds, a.detach_rate, a.duration or 1800.0, a.out)
    elif a.check == "packet_loss":
        packet_loss(a.seeds, a.out)
    else:
        strategies = (a.strategy,) if a.strategy else ("planned", "stochastic")
        soak(a.duration or 3600.0, a.robots, a.out, strategies,
             faults=not a.no_faults, stall_escape=a.stall_escape)  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
