"""Benchmark of the physics backend against bare Bullet stepping of the same bodies.

For N robots and 1.25 N pieces (types in the puzzle's 1:2:1:1 ratio) placed at
random in ``HexArena.for_population``, robots drive by the report's Braitenberg
obstacle avoidance. The *backend* step is ``World.read_ir()``, the Braitenberg
wheel speeds, ``World.step()`` with every bar magnet armed, and each held piece's
outward side magnet armed (as the report's CARRIED pieces do). *Bare* stepping
is a second world with the same bodies and settings that replays the same wheel
commands with one ``resetBaseVelocity`` per body per step and
``stepSimulation``: no pose cache, no sensing, no magnets. Both are timed in
alternating blocks in the same run, in CPU time of this (single-threaded)
process, so that other jobs on a shared machine do not count; each figure is
the fastest block's mean. The ratio is backend / bare, the real-time factor is
32 ms / backend ms on one core.
"""

from __future__ import annotations

import json
import time

import numpy as np
import pybullet as p

from physics.arena import HexArena
from physics.robot import MAX_WHEEL_SPEED, wheel_twist
from physics.stepping import CONTROL_STEP
from physics.world import World

SIZES = (4, 10, 100, 1000)
"""Robot counts benchmarked by default."""
_TYPES = ("1", "2", "2", "3", "4")


def _steps_for(n: int) -> int:
    return int(np.clip(50000 // max(n, 1), 100, 2000))


def _build(n: int, seed: int) -> World:
    n_pieces = round(1.25 * n)
    types = [_TYPES[i % len(_TYPES)] for i in range(n_pieces)]
    world = World(HexArena.for_population(n, n_pieces), rng=np.random.default_rng(seed))
    world.place_random(n, types, np.random.default_rng(seed))
    return world


BRAITENBERG_WEIGHTS = np.array(
    [
        [-5000, -5000], [-20000, 40000], [-30000, 50000], [-70000, 70000], [70000, -60000],
        [50000, -40000], [40000, -20000], [-5000, -5000], [-10000, -10000],
    ]
)  # fmt: skip
"""Webots' Khepera III Braitenberg weights, (left, right) per sensor (docs/domain_notes.md, 2)."""


def braitenberg(ir: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Wheel speeds of the report's obstacle avoidance from raw IR values (R, 9)."""
    speed = 0.00053429 * (1.0 - ir / 2000.0) @ BRAITENBERG_WEIGHTS
    speed = np.clip(speed, -MAX_WHEEL_SPEED, MAX_WHEEL_SPEED)
    return speed[:, 0], speed[:, 1]


class _Backend:
    """The full backend: Braitenberg driving on ``read_ir()``, ``step()``, bar magnets armed.

    The wheel commands it sends are recorded for :class:`_Bare` to replay.
    """

    def __init__(self, n: int, seed: int) -> None:
        self.world = _build(n, seed)
        self.commands: list[tuple[np.ndarray, np.ndarray]] = []
        for r in range(self.world.n_robots):
            self.world.set_bar_magnet(r, True)
        self.ir = self.world.read_ir()

    def step(self) -> None:
        left, right = braitenberg(self.ir)
        self.commands.append((left, right))
        self.world.set_wheel_speeds(left, right)
        events = self.world.step()
        for kind, _, q in events.locks:  # a held piece arms its outward face (CARRIED)
            if kind == "bar":
                face = self.world.puzzle.default_outward_face(self.world.piece_type(q))
                self.world.set_outward_face(q, face)
        self.ir = self.world.read_ir()


class _Bare:
    """Bare Bullet stepping of the same bodies: one velocity call per body, then a step.

    Replays the backend's wheel commands, turned into base velocities by dead reckoning.
    """

    def __init__(self, n: int, seed: int, commands: list[tuple[np.ndarray, np.ndarray]]) -> None:
        self.world = _build(n, seed)
        self.commands = commands
        self.k = 0
        self.heading = self.world.robot_poses()[:, 2]

    def step(self) -> None:
        w = self.world
        c = w.client_id
        v, om = wheel_twist(*self.commands[self.k])
        self.k += 1
        vx = (v * np.cos(self.heading)).tolist()
        vy = (v * np.sin(self.heading)).tolist()
        for body, a, b, wz in zip(w.robot_body_ids, vx, vy, om.tolist(), strict=True):
            p.resetBaseVelocity(body, (a, b, 0.0), (0.0, 0.0, wz), physicsClientId=c)
        for body in w.piece_body_ids:
            p.resetBaseVelocity(body, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), physicsClientId=c)
        p.stepSimulation(physicsClientId=c)
        self.heading = self.heading + om * CONTROL_STEP


def _block(runner: _Backend | _Bare, steps: int) -> float:
    """CPU milliseconds of this process per step (other load on the machine does not count)."""
    t0 = time.process_time()
    for _ in range(steps):
        runner.step()
    return 1e3 * (time.process_time() - t0) / steps


def time_pair(n: int, steps: int, seed: int = 1, blocks: int = 10) -> tuple[float, float]:
    """(backend, bare) milliseconds per control step, measured in alternating blocks.

    Each timing is the fastest block's mean, which discounts other load on the machine.
    """
    backend = _Backend(n, seed)
    bare = _Bare(n, seed, backend.commands)
    try:
        for runner in (backend, bare):
            _block(runner, 5)  # warm-up (and numba kernel load)
        per = max(1, steps // blocks)
        ms, bare_ms = np.inf, np.inf
        for _ in range(blocks):
            ms = min(ms, _block(backend, per))
            bare_ms = min(bare_ms, _block(bare, per))
        return ms, bare_ms
    finally:
        backend.world.close()
        bare.world.close()


def run(sizes: tuple[int, ...] | list[int] | None = None) -> list[dict]:
    """Benchmark rows for each robot count: n, pieces, ms_per_step, bare_ms_per_step, ratio, rtf."""
    rows = []
    for n in sizes or SIZES:
        ms, bare = time_pair(n, _steps_for(n))
        rows.append(
            {
                "n": int(n),
                "pieces": round(1.25 * n),
                "ms_per_step": round(ms, 4),
                "bare_ms_per_step": round(bare, 4),
                "ratio": round(ms / bare, 3),
                "rtf": round(1e3 * CONTROL_STEP / ms, 2),
            }
        )
    return rows


def main(as_json: bool = False, sizes: tuple[int, ...] | list[int] | None = None) -> None:
    """Print the benchmark table (or, with ``as_json``, exactly ``{"rows": [...]}``)."""
    rows = run(sizes)
    if as_json:
        print(json.dumps({"rows": rows}))
        return
    print(f"{'N':>6} {'pieces':>7} {'ms/step':>9} {'bare ms':>9} {'ratio':>6} {'RTF':>8}")
    for r in rows:
        print(
            f"{r['n']:>6} {r['pieces']:>7} {r['ms_per_step']:>9.3f} {r['bare_ms_per_step']:>9.3f} "
            f"{r['ratio']:>6.2f} {r['rtf']:>8.1f}"
        )
    if len(rows) >= 2:
        first = next((r for r in rows if r["n"] == 10), rows[0])
        last = rows[-1]
        growth = last["ms_per_step"] / first["ms_per_step"]
        print(
            f"cost grows {growth:.1f}x from N={first['n']} to N={last['n']} "
            f"({last['n'] / first['n']:.0f}x the bodies)"
        )


if __name__ == "__main__":
    main()
