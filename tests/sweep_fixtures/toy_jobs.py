"""A small python-kind job for the sweep tests: a seeded random yield curve.

``kind = "python"`` sweeps call ``function(seed=..., **base)``. This job is a
cheap one with the same output shape as the robot simulation, used to test
the sweep machinery itself (determinism, resumption, failures). It lives in
``tests/`` (``tests/conftest.py`` puts that folder on the path of the test
process and its subprocesses), not in the package.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import pandas as pd


def birth_curve(seed: int, n: int = 10, rate: float = 0.1, t_end: float = 60.0,
                points: int = 13, busy_s: float = 0.0, fail_above: float | None = None,
                ) -> dict[str, Any]:
    """Pure-birth assembly: ``n`` puzzles each completing at rate ``rate`` (1/s).

    Args:
        seed: Seed of the run's generator.
        n: Puzzles possible.
        rate: Completion rate per puzzle (1/s).
        t_end: Simulated horizon (s).
        points: Sampling points from 0 to ``t_end``.
        busy_s: Burn this much CPU time (s) first, to emulate a costly run.
        fail_above: Raise ``RuntimeError`` when ``rate`` exceeds this value.

    Returns:
        ``completed``, ``yield``, ``completion_time_s``, ``sim_time_s`` and a
        ``species_table`` (``time_s, species, count``) of species ``"8"`` and an
        ``events_table`` of its ``bond`` events.

    Raises:
        RuntimeError: When ``fail_above`` is exceeded (a deliberately failing replicate).
    """
    if fail_above is not None and rate > fail_above:
        raise RuntimeError(f"rate {rate} above fail_above {fail_above}")
    rng = np.random.default_rng(seed)
    if busy_s > 0:
        stop = time.process_time() + busy_s
        acc = 0.0
        while time.process_time() < stop:
            acc += float(np.sum(np.sqrt(np.arange(2000.0))))
    times = np.sort(rng.exponential(1.0 / rate, size=n))
    grid = np.linspace(0.0, t_end, points)
    counts = np.searchsorted(times, grid, side="right")
    done = times[times <= t_end]
    return {"completed": int(done.size), "yield": done.size / n, "possible": n,
            "completion_time_s": float(done[-1]) if done.size else None,
            "sim_time_s": t_end,
            "events_table": pd.DataFrame({"time_s": done, "kind": "bond", "product": "8"}),
            "species_table": pd.DataFrame({"time_s": grid, "species": "8",
                                           "count": counts.astype("int64")})}
