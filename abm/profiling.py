"""Profile the step loop: a fixed workload to sample, and a summary of the samples.

Three commands (docs/performance.md gives the figures they produced)::

    py-spy record -r 300 -f raw -o prof.txt -- \\
        python -m abm.profiling run --robots 1000 --steps 150 --warmup 20
    python -m abm.profiling top prof.txt --k 20
    python -m abm.profiling functions --robots 1000 --steps 150 --warmup 20

``run`` builds the report's scenario (``--robots 4``) or N robots with
1.25 N pieces (the benchmark's populations, :func:`abm.bench.pieces_for`),
runs ``--warmup`` untimed steps, then ``--steps`` steps inside
:func:`abm.engine.tuning.gc_tuned` (as a run does) and prints the CPU time a
step. ``top`` reads py-spy's raw (collapsed-stack) output, keeps the samples
taken in the timed stretch, and prints each function's share of them: its
own time (``own``) and with its callees (``total``). A native call such as
Bullet's ``stepSimulation`` counts as its Python caller's own time.
``functions`` runs the same workload with a timer around each of
:data:`TIMED_FUNCTIONS` (the physics step's parts, the link bookkeeping, the
Bullet calls, the sensors, pieces and radio) and prints each one's wall time
and calls a timed step, with its callees (a timer costs about 0.2 us a call).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import Counter


def _timed(sim, until_ms: int) -> None:
    """The timed stretch (its frame marks the samples :func:`top` keeps)."""
    from abm.engine.tuning import gc_tuned

    with gc_tuned():
        sim.clock.run(until_ms)


def run(robots: int, steps: int, warmup: int, seed: int = 0) -> float:
    """Run the workload; returns the CPU milliseconds a timed step (0.0 for no step)."""
    from abm.bench import population
    from abm.engine.scheduler import CONTROL_STEP_MS
    from abm.engine.simulation import Simulation
    from abm.scenario import Scenario
    from physics.magnets import compile_searches

    sc = Scenario(seed=seed) if robots == 4 else population(robots, seed)
    compile_searches()  # not inside the timed stretch
    sim = Simulation(sc, stop_when_complete=False)
    try:
        sim.clock.every_step(sim.step)
        sim.clock.run(warmup * CONTROL_STEP_MS)
        if not steps:
            return 0.0
        t0 = time.process_time()
        _timed(sim, (warmup + steps) * CONTROL_STEP_MS)
        return 1e3 * (time.process_time() - t0) / steps
    finally:
        sim.close()


TIMED_FUNCTIONS: tuple[tuple[str, str], ...] = (
    ("world", "_refresh_poses"), ("world", "_fetch"), ("world", "_magnet_checks"),
    ("world", "_free_tops"), ("world", "_lock_bar"), ("world", "_lock_side"),
    ("world", "_links_changed"), ("bonds", "refresh_filters"), ("bonds", "carried_pieces"),
    ("bonds", "clear_ghosts"), ("pybullet", "stepSimulation"), ("pybullet", "resetBaseVelocity"),
    ("pybullet", "getContactPoints"), ("pybullet", "getBasePositionAndOrientation"),
    ("body", "robot_sensors"), ("body", "apply_robots"), ("pieces", "step_awake"),
    ("pieces", "wake_named"), ("radio", "route"), ("sim", "_log_transitions"),
)  # fmt: skip
"""``(owner, name)`` of the functions :func:`functions` times: an owner is a part of
the simulation (``sim``, ``world``, ``bonds``, ``body``, ``pieces``, ``radio``) or
the ``pybullet`` module."""


def functions(
    robots: int, steps: int, warmup: int, seed: int = 0
) -> list[tuple[str, float, float]]:
    """Wall milliseconds and calls a timed step of each of :data:`TIMED_FUNCTIONS`.

    Returns:
        ``(owner.name, ms a step, calls a step)``, most time first.
    """
    import pybullet

    from abm.bench import population
    from abm.engine.scheduler import CONTROL_STEP_MS
    from abm.engine.simulation import Simulation
    from abm.scenario import Scenario
    from physics.magnets import compile_searches

    sc = Scenario(seed=seed) if robots == 4 else population(robots, seed)
    compile_searches()  # not inside the timed stretch
    sim = Simulation(sc, stop_when_complete=False)
    owners = {"sim": sim, "world": sim.world, "bonds": sim.world.bonds, "body": sim.body,
              "pieces": sim.pieces, "radio": sim.radio, "pybullet": pybullet}  # fmt: skip
    spent: Counter[str] = Counter()
    calls: Counter[str] = Counter()
    clock = time.perf_counter

    def timer(label, fn):
        def timed(*args, **kwargs):
            t = clock()
            try:
                return fn(*args, **kwargs)
            finally:
                spent[label] += clock() - t
                calls[label] += 1

        return timed

    patched = []
    try:
        sim.clock.every_step(sim.step)
        sim.clock.run(warmup * CONTROL_STEP_MS)
        for owner, name in TIMED_FUNCTIONS:
            obj = owners[owner]
            patched.append((obj, name, getattr(obj, name), name in vars(obj)))
            setattr(obj, name, timer(f"{owner}.{name}", getattr(obj, name)))
        _timed(sim, (warmup + steps) * CONTROL_STEP_MS)
    finally:
        for obj, name, original, own in reversed(patched):
            if own:
                setattr(obj, name, original)
            else:  # an instance's method: drop the shadowing attribute
                delattr(obj, name)
        sim.close()
    return sorted(((k, 1e3 * spent[k] / steps, calls[k] / steps) for k in spent),
                  key=lambda row: -row[1])  # fmt: skip


def _function(frame: str) -> str:
    """``name (path:line)`` -> ``name (path)``."""
    name, _, where = frame.rpartition(" (")
    return f"{name} ({where.split(':')[0]})" if name else frame


def top(path: str, k: int = 20) -> list[tuple[str, float, float]]:
    """The ``k`` functions with the most own time in the timed stretch.

    Returns:
        ``(function, own share, total share)``, shares of the timed samples.
    """
    own: Counter[str] = Counter()
    total: Counter[str] = Counter()
    n = 0
    with open(path, encoding="utf-8") as fh:
        for line in fh:
            stack, _, count = line.rstrip("\n").rpartition(" ")
            frames = stack.split(";")
            if not any(f.startswith("_timed (") and "profiling.py" in f for f in frames):
                continue
            c = int(count)
            n += c
            names = [_function(f) for f in frames]
            own[names[-1]] += c
            for name in set(names):
                total[name] += c
    if n == 0:
        return []
    return [(name, own[name] / n, total[name] / n) for name, _ in own.most_common(k)]


def main(argv: list[str] | None = None) -> int:
    """Command line: see the module docstring."""
    ap = argparse.ArgumentParser(prog="python -m abm.profiling")
    sub = ap.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="the workload to sample")
    r.add_argument("--robots", type=int, default=4)
    r.add_argument("--steps", type=int, default=3000)
    r.add_argument("--warmup", type=int, default=300)
    r.add_argument("--seed", type=int, default=0)
    f = sub.add_parser("functions", help="the workload with a timer around chosen functions")
    f.add_argument("--robots", type=int, default=4)
    f.add_argument("--steps", type=int, default=3000)
    f.add_argument("--warmup", type=int, default=300)
    f.add_argument("--seed", type=int, default=0)
    t = sub.add_parser("top", help="summarise py-spy raw samples")
    t.add_argument("path")
    t.add_argument("--k", type=int, default=20)
    a = ap.parse_args(argv)
    if a.command == "run":
        if a.robots < 1 or a.steps < 0 or a.warmup < 0:
            print(f"error: --robots must be >= 1 (got {a.robots}), --steps >= 0 (got "
                  f"{a.steps}) and --warmup >= 0 (got {a.warmup})", file=sys.stderr)  # fmt: skip
            return 2
        from abm.engine.scheduler import CONTROL_STEP_MS

        ms = run(a.robots, a.steps, a.warmup, a.seed)
        if a.steps == 0:  # the baseline of an instruction count (docs/performance.md)
            print(f"robots {a.robots}: built and warmed up, no step timed")
            return 0
        print(f"robots {a.robots}: {ms:.3f} ms a step (CPU), "
              f"{CONTROL_STEP_MS / ms:.2f}x real time")
        return 0
    if a.command == "functions":
        if a.robots < 1 or a.steps < 1 or a.warmup < 0:
            print(f"error: --robots and --steps must be >= 1 (got {a.robots}, {a.steps}), "
                  f"--warmup >= 0 (got {a.warmup})", file=sys.stderr)  # fmt: skip
            return 2
        print("| function | ms a step | calls a step | us a call |\n| --- | ---: | ---: | ---: |")
        for name, ms, n in functions(a.robots, a.steps, a.warmup, a.seed):
            print(f"| `{name}` | {ms:.3f} | {n:.2f} | {1e3 * ms / n if n else 0.0:.2f} |")
        return 0
    rows = top(a.path, a.k)
    if not rows:
        print(f"error: no samples of the timed stretch in {a.path}", file=sys.stderr)
        return 2
    print("| own | total | function |\n| ---: | ---: | --- |")
    for name, own_share, total_share in rows:
        print(f"| {100 * own_share:.1f}% | {100 * total_share:.1f}% | `{name}` |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
