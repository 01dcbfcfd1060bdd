"""``swarm-assembly bench abm``: real-time factor of the full simulation.

For the report's scenario (4 robots, pieces 1, 2, 3, 4, 2) and for N robots
with 1.25 N pieces (in the puzzle's proportions, 1 2 3 4 2 repeated) at
N = 10, 100, 1000, it times a fixed number of control steps of the full
simulation (physics, sensing, radio, controllers, metrics), then steps the
same world with the same bodies bare (``World.step`` only, wheels as last
commanded) for the same number of steps, and prints both real-time factors,
their ratio, the cost per robot-step and the peak resident memory of the
process (``ru_maxrss``, which includes Bullet's C++ allocations) after each
row. ``rtf_cpu`` / ``bare_rtf_cpu`` use process CPU time instead of wall
time: the figure to compare on a shared, loaded machine. Run on one core;
it is a benchmark, not a test.
"""

from __future__ import annotations

import json
import resource
import time

from abm.scenario import Scenario
from abm.scheduler import CONTROL_STEP_MS
from abm.simulation import Simulation, gc_tuned

DEFAULT_SIZES = (10, 100, 1000)
PUZZLE_ORDER = ("1", "2", "3", "4", "2")


def pieces_for(n_robots: int) -> dict[str, int]:
    """1.25 N pieces in the puzzle's proportions (1 2 3 4 2, repeated)."""
    n = int(1.25 * n_robots + 0.5)
    counts = dict.fromkeys(("1", "2", "3", "4"), 0)
    for i in range(n):
        counts[PUZZLE_ORDER[i % len(PUZZLE_ORDER)]] += 1
    return counts


def steps_for(n_robots: int) -> int:
    """Control steps timed for a population (about 1-3 s of wall time each)."""
    if n_robots <= 4:
        return 3000
    if n_robots <= 10:
        return 1500
    if n_robots <= 100:
        return 400
    return 60


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


WARMUP_STEPS = 10
"""Untimed steps first (compiled kernels, first wake of every piece)."""


def measure(scenario: Scenario, steps: int) -> dict:
    """Time ``steps`` full-simulation steps, then as many bare physics steps.

    Args:
        scenario: The scenario (its duration is ignored).
        steps: Control steps to time (after :data:`WARMUP_STEPS` untimed ones).

    Returns:
        One result row.
    """
    sim = Simulation(scenario)
    try:
        sim.clock.every_step(sim.step)
        sim.clock.run(WARMUP_STEPS * CONTROL_STEP_MS)
        t0, c0 = time.perf_counter(), time.process_time()
        with gc_tuned():
            sim.clock.run((WARMUP_STEPS + steps) * CONTROL_STEP_MS)
        full, full_cpu = time.perf_counter() - t0, time.process_time() - c0
        done = sim.clock.steps_done - WARMUP_STEPS
        pieces_stepped = sim.pieces.steps_taken
        world = sim.world
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(done):
            world.step()
        bare, bare_cpu = time.perf_counter() - t0, time.process_time() - c0
    finally:
        sim.close()
    sim_s = done * CONTROL_STEP_MS / 1000.0
    return {
        "robots": scenario.robots,
        "pieces": scenario.n_pieces,
        "steps": done,
        "sim_s": sim_s,
        "wall_s": full,
        "rtf": sim_s / full,
        "bare_wall_s": bare,
        "bare_rtf": sim_s / bare,
        "ratio": full / bare,
        "rtf_cpu": sim_s / full_cpu,
        "bare_rtf_cpu": sim_s / bare_cpu,
        "us_per_robot_step": 1e6 * full / (done * scenario.robots),
        "piece_steps": pieces_stepped,
        "peak_rss_mb": _peak_mb(),
    }


def main(as_json: bool = False, sizes: list[int] | None = None) -> list[dict]:
    """Run the benchmark and print a table (or JSON lines).

    Args:
        as_json: Print one JSON object per row instead of a table.
        sizes: Robot counts (default 10, 100, 1000); the report's scenario
            always comes first.

    Returns:
        The rows.
    """
    rows = []
    report = measure(Scenario(), steps_for(4))
    report["scenario"] = "report"
    rows.append(report)
    _print(report, as_json, header=True)
    for n in sizes or DEFAULT_SIZES:
        sc = Scenario(robots=n, pieces=pieces_for(n), seed=0)
        row = measure(sc, steps_for(n))
        row["scenario"] = f"N={n}"
        rows.append(row)
        _print(row, as_json)
    return rows


def _print(row: dict, as_json: bool, header: bool = False) -> None:
    if as_json:
        print(json.dumps({"bench": "abm", **row}, sort_keys=True), flush=True)
        return
    if header:
        print(
            f"{'scenario':>8} {'robots':>6} {'pieces':>6} {'steps':>6} {'RTF full':>9} "
            f"{'RTF bare':>9} {'full/bare':>9} {'us/robot-step':>13} {'peak MB':>8}"
        )
    print(
        f"{row['scenario']:>8} {row['robots']:>6} {row['pieces']:>6} {row['steps']:>6} "
        f"{row['rtf']:>8.1f}x {row['bare_rtf']:>8.1f}x {row['ratio']:>9.2f} "
        f"{row['us_per_robot_step']:>13.1f} {row['peak_rss_mb']:>8.0f}",
        flush=True,
    )
