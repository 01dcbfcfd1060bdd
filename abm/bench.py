"""``swarm-assembly bench abm``: real-time factor of the full simulation.

For the report's scenario (4 robots, pieces 1, 2, 3, 4, 2) and for N robots
with 1.25 N pieces (in the puzzle's proportions, 1 2 3 4 2 repeated) at
N = 10, 100, 1000 it times control steps of the full simulation (physics,
sensing, radio, controllers, metrics) and, in the same run, of a twin world
with the same bodies (same scenario and seed, so the same placement):

- ``physics_ms_per_step``: the part of the full step spent in the physics
  backend (``World.step``, ``read_ir``, ``set_wheel_speeds``), measured
  inside the full run; ``abm_ms_per_step`` is the rest (controllers, radio,
  sensing glue, metrics);
- ``world_ms_per_step``: ``World.step`` of the twin alone (every robot
  driving a fixed arc, nothing carried);
- ``bare_ms_per_step``: bare Bullet, the same bodies driven by
  ``resetBaseVelocity`` and ``stepSimulation`` only (as ``bench physics``);
- ``bullet_ms_per_step``: the full run's own time inside Bullet's
  ``stepSimulation`` (its carried pieces, bonds and contacts included, which
  the bare twin lacks), and ``rtf_ceiling`` the real-time factor the run
  would have if everything else cost nothing: the bound that the physics as
  configured (time step, solver iterations) sets on this machine.

Timings are process CPU time (``time.process_time``: the wall time on an idle
core, and blind to other processes on a shared machine). Blocks of full,
world and bare steps alternate; the full simulation counts all its blocks
(its work changes as the assembly goes on: a mean over the whole stretch),
world and bare the fastest block's mean (as ``bench physics`` does).
``rtf_wall`` is the full simulation's wall-clock real-time factor, for
reference. The full run does not stop when the puzzle is complete.
``ratio`` is full over bare; ``us_per_robot_step`` the full cost per robot
and step, ``abm_us_per_robot_step`` the Python layer's (full minus physics),
``physics_share`` the physics backend's share of the full step;
``abm_cost_vs_n1000`` the Python layer's cost per robot-step over the N=1000
row's (1.0 is linear scaling); ``peak_rss_mb`` the process's peak resident
memory after the row (``ru_maxrss``: Bullet's C++ allocations included). A
benchmark, not a test.
"""

from __future__ import annotations

import json
import resource
import time
from contextlib import contextmanager

import numpy as np
import pybullet as p

from abm.engine.scheduler import CONTROL_STEP_MS
from abm.engine.simulation import Simulation, gc_tuned
from abm.scenario import Scenario
from physics.magnets import compile_searches

DEFAULT_SIZES = (10, 100, 1000)
PUZZLE_ORDER = ("1", "2", "3", "4", "2")
WARMUP_STEPS = 10
"""Untimed steps first (compiled kernels, first wake of every piece)."""
BLOCKS = 5


def pieces_for(n_robots: int) -> dict[str, int]:
    """1.25 N pieces in the puzzle's proportions (1 2 3 4 2, repeated)."""
    n = int(1.25 * n_robots + 0.5)
    counts = dict.fromkeys(("1", "2", "3", "4"), 0)
    for i in range(n):
        counts[PUZZLE_ORDER[i % len(PUZZLE_ORDER)]] += 1
    return counts


def population(n_robots: int, seed: int = 0) -> Scenario:
    """The benchmark's scenario of ``n_robots`` robots with 1.25 N pieces (default density)."""
    return Scenario(robots=n_robots, pieces=pieces_for(n_robots), seed=seed)


def steps_for(n_robots: int) -> int:
    """Control steps timed for a population (a second or two of wall time each)."""
    if n_robots <= 4:
        return 2500
    if n_robots <= 10:
        return 1000
    if n_robots <= 100:
        return 300
    if n_robots <= 1000:
        return 150
    return 50


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


class _BareBullet:
    """The same bodies stepped by Bullet alone: velocities reset, one stepSimulation."""

    def __init__(self, world, rng: np.random.Generator) -> None:
        self.world = world
        self.c = world.client_id
        n = world.n_robots
        self.v = rng.uniform(0.0, 0.2, n)
        self.w = rng.uniform(-1.0, 1.0, n)

    def step(self) -> None:
        w, c = self.world, self.c
        h = w.robot_poses()[:, 2]
        vx, vy = (self.v * np.cos(h)).tolist(), (self.v * np.sin(h)).tolist()
        for body, a, b, wz in zip(w.robot_body_ids, vx, vy, self.w.tolist(), strict=True):
            p.resetBaseVelocity(body, (a, b, 0.0), (0.0, 0.0, wz), physicsClientId=c)
        for body in w.piece_body_ids:
            p.resetBaseVelocity(body, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), physicsClientId=c)
        p.stepSimulation(physicsClientId=c)


class _BulletMeter:
    """Accumulates the CPU time spent in ``pybullet.stepSimulation`` while :meth:`on`."""

    def __init__(self) -> None:
        self.total = 0.0

    @contextmanager
    def on(self):
        """Count while inside: ``pybullet.stepSimulation`` is wrapped, and put back on leaving
        (an exception included)."""
        original, clock = p.stepSimulation, time.process_time

        def timed(*args, **kwargs):
            t0 = clock()
            try:
                return original(*args, **kwargs)
            finally:
                self.total += clock() - t0

        p.stepSimulation = timed
        try:
            yield
        finally:
            p.stepSimulation = original


class _Meter:
    """Accumulates the CPU time spent in some methods of an object."""

    def __init__(self, obj, names: tuple[str, ...]) -> None:
        self.total = 0.0
        for name in names:
            setattr(obj, name, self._wrap(getattr(obj, name)))

    def start(self) -> None:
        self.total = 0.0

    def _wrap(self, fn):
        clock = time.process_time

        def timed(*args, **kwargs):
            t0 = clock()
            try:
                return fn(*args, **kwargs)
            finally:
                self.total += clock() - t0

        return timed


def _block(fn, steps: int) -> float:
    t0 = time.process_time()
    for _ in range(steps):
        fn()
    return 1e3 * (time.process_time() - t0) / steps


def measure(
    scenario: Scenario, steps: int, blocks: int = BLOCKS, warmup: int = WARMUP_STEPS
) -> dict:
    """Time the full simulation beside the physics alone and bare Bullet.

    Args:
        scenario: The scenario (its duration is ignored).
        steps: Control steps of the full simulation to time, in ``blocks``.
        blocks: Alternating timing blocks (the fastest block's mean counts).
        warmup: Untimed steps of the full simulation first.

    Returns:
        One result row.
    """
    compile_searches()  # a crowd's first grid search would compile inside a timed block
    sim = Simulation(scenario, stop_when_complete=False)
    twin = Simulation(scenario)
    per = max(1, steps // blocks)
    physics = _Meter(sim.world, ("step", "read_ir", "set_wheel_speeds"))
    bullet = _BulletMeter()
    try:
        sim.clock.every_step(sim.step)
        sim.clock.run(warmup * CONTROL_STEP_MS)
        bare = _BareBullet(twin.world, np.random.default_rng(scenario.seed))
        n = twin.n_robots
        twin.world.set_wheel_speeds(np.full(n, 6.0), np.full(n, 5.0))  # moving, turning
        world_step = twin.world.step
        for _ in range(WARMUP_STEPS):
            world_step()
        world_ms = bare_ms = np.inf
        target = warmup
        wall_full = cpu_full = cpu_phys = 0.0
        physics.start()
        with gc_tuned():
            for _ in range(blocks):
                target += per
                with bullet.on():
                    t0, c0 = time.perf_counter(), time.process_time()
                    sim.clock.run(target * CONTROL_STEP_MS)
                    cpu_full += time.process_time() - c0
                    wall_full += time.perf_counter() - t0
                world_ms = min(world_ms, _block(world_step, per))
                bare_ms = min(bare_ms, _block(bare.step, per))
        cpu_phys = physics.total
        done = sim.clock.steps_done - warmup
        full_ms, phys_ms = 1e3 * cpu_full / done, 1e3 * cpu_phys / done
        bullet_ms = 1e3 * bullet.total / done
        pieces_stepped = sim.pieces.steps_taken
    finally:
        sim.close()
        twin.close()
    step_ms = float(CONTROL_STEP_MS)
    return {
        "n": scenario.robots,
        "pieces": scenario.n_pieces,
        "steps": done,
        "ms_per_step": round(full_ms, 4),
        "physics_ms_per_step": round(phys_ms, 4),
        "abm_ms_per_step": round(full_ms - phys_ms, 4),
        "world_ms_per_step": round(world_ms, 4),
        "bare_ms_per_step": round(bare_ms, 4),
        "bullet_ms_per_step": round(bullet_ms, 4),
        "rtf_ceiling": round(step_ms / bullet_ms, 2) if bullet_ms > 0 else None,
        "ratio": round(full_ms / bare_ms, 3),
        "rtf": round(step_ms / full_ms, 2),
        "world_rtf": round(step_ms / world_ms, 2),
        "bare_rtf": round(step_ms / bare_ms, 2),
        "rtf_wall": round(done * step_ms / 1e3 / wall_full, 2),
        "us_per_robot_step": round(1e3 * full_ms / scenario.robots, 2),
        "abm_us_per_robot_step": round(1e3 * (full_ms - phys_ms) / scenario.robots, 2),
        "physics_share": round(phys_ms / full_ms, 3),
        "piece_steps_per_step": round(pieces_stepped / (done + warmup), 1),
        "peak_rss_mb": round(_peak_mb(), 1),
    }


def run(sizes: list[int] | tuple[int, ...] | None = None) -> list[dict]:
    """Benchmark rows: the report's scenario first, then N robots with 1.25 N pieces."""
    report = measure(Scenario(), steps_for(4))
    rows = [{"scenario": "report", **report}]
    for n in sizes or DEFAULT_SIZES:
        row = measure(population(n), steps_for(n))
        rows.append({"scenario": f"N={n}", **row})
    if STRATEGY_COST_N in (sizes or DEFAULT_SIZES):
        rows += strategy_cost_rows()
    add_scaling(rows)
    return rows


SCALING_REFERENCE = "N=1000"
"""The row every other row's Python-layer cost per robot-step is compared with."""


def add_scaling(rows: list[dict]) -> None:
    """Give each row ``abm_cost_vs_n1000``: its ``abm_us_per_robot_step`` over N=1000's.

    Linear cost in the population reads 1.0 (the target at N=10,000: at
    most 1.5). Nothing is added when the run has no N=1000 row.
    """
    ref = next((r for r in rows if r["scenario"] == SCALING_REFERENCE), None)
    if ref is None or ref["abm_us_per_robot_step"] <= 0:
        return
    for r in rows:
        r["abm_cost_vs_n1000"] = round(
            r["abm_us_per_robot_step"] / ref["abm_us_per_robot_step"], 3
        )


STRATEGY_COST_N = 100
"""Speed check of the stochastic strategy and faults against planned, at N = 100."""
STRATEGY_COST_WARMUP = 1500
"""Untimed steps (48 s) first, so robots carry, bond and break while timed."""
STRATEGY_COST_FAULTS = {"packet_loss": 0.1, "direction_noise": 0.05, "ir_noise": True,
                 "magnet_failure_rate": 1e-3, "breakdown_rate": 5e-5}  # fmt: skip


def strategy_cost_rows() -> list[dict]:
    """Planned, and stochastic with every fault on, at N = 100 after the same warm-up.

    The second row's ``vs_planned`` is its ``ms_per_step`` over the first's
    (the target: at most 1.2).
    """
    from abm.scenario import Faults

    n = STRATEGY_COST_N
    base = population(n)
    stoch = base.replace(strategy="stochastic", faults=Faults(**STRATEGY_COST_FAULTS))
    planned = measure(base, steps_for(n), warmup=STRATEGY_COST_WARMUP)
    other = measure(stoch, steps_for(n), warmup=STRATEGY_COST_WARMUP)
    other["vs_planned"] = round(other["ms_per_step"] / planned["ms_per_step"], 3)
    return [
        {"scenario": f"N={n} planned warm", **planned},
        {"scenario": f"N={n} stochastic+faults warm", **other},
    ]


def main(as_json: bool = False, sizes: list[int] | None = None) -> list[dict]:
    """Print the benchmark table (or, with ``as_json``, exactly ``{"rows": [...]}``).

    Args:
        as_json: Machine-readable output.
        sizes: Robot counts (default 10, 100, 1000); the report's scenario
            always comes first.

    Returns:
        The rows.
    """
    rows = run(sizes)
    if as_json:
        print(json.dumps({"rows": rows}))
        return rows
    print(
        f"{'scenario':>8} {'robots':>6} {'pieces':>6} {'ms/step':>8} {'physics':>8} "
        f"{'abm':>8} {'bare ms':>8} {'ratio':>6} {'RTF':>7} {'bare RTF':>8} "
        f"{'Bullet ms':>9} {'RTF ceil':>8} "
        f"{'us/robot-step':>13} {'abm us/r-s':>10} {'peak MB':>8}"
    )
    for r in rows:
        print(
            f"{r['scenario']:>8} {r['n']:>6} {r['pieces']:>6} {r['ms_per_step']:>8.3f} "
            f"{r['physics_ms_per_step']:>8.3f} {r['abm_ms_per_step']:>8.3f} "
            f"{r['bare_ms_per_step']:>8.3f} {r['ratio']:>6.2f} {r['rtf']:>6.1f}x "
            f"{r['bare_rtf']:>7.1f}x {r['bullet_ms_per_step']:>9.3f} "
            f"{r['rtf_ceiling'] or 0:>7.1f}x {r['us_per_robot_step']:>13.1f} "
            f"{r['abm_us_per_robot_step']:>10.1f} {r['peak_rss_mb']:>8.0f}"
        )
    return rows
