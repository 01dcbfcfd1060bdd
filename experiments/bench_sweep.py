"""Benchmark: parallel efficiency of a sweep with 2 workers against 1.

Runs the same sweep twice, with ``workers=1`` (in this process) and with
``workers=2`` (a process pool, start-up included), on replicates of a few
seconds each, and prints ``efficiency = T1 / (2 T2)`` (target >= 0.90).

Workloads: ``crn`` (default): exact SSA trajectories of the report's plan as a
reversible stochastic network with many pieces, the horizon calibrated so one
replicate takes ``seconds`` on this machine; ``abm``: the robot simulation
(4 robots, 2 puzzles' worth), ``80 x seconds`` simulated seconds each; ``toy``:
a job that only burns CPU time (:func:`busy_job`), the sweep machinery alone.

Run: ``swarm-assembly bench sweep`` or ``python -m experiments.bench_sweep
[--json] [--replicates N] [--seconds S] [--workload crn|abm|toy]``.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import pandas as pd

from experiments.sweep import run_sweep

ABM_SIM_S_PER_WALL_S = 80.0
"""Rough real-time factor of 4 robots with 2 puzzles' worth, to size ``abm`` replicates.

That population never completes (its robots deadlock), so every replicate
runs its full duration and the replicates take about the same time."""


def busy_job(seed: int, busy_s: float) -> dict:
    """A python-kind replicate that burns ``busy_s`` of CPU time and completes nothing.

    Returns:
        The summary keys a replicate row needs (no tables).
    """
    stop = time.process_time() + busy_s
    acc = 0.0
    while time.process_time() < stop:
        acc += float(sum(i * i for i in range(2000)))
    return {"completed": 0, "yield": 0.0, "possible": 1, "completion_time_s": None,
            "sim_time_s": 0.0}


def _calibrated_crn_job(seconds: float) -> dict:
    from experiments.crn_job import run_crn_job

    job = {"network": "stochastic", "puzzles": 200, "bond_probability": 0.5,
           "encounter_rate": 0.01, "detachment_rate": 0.05, "t_end": 20.0, "points": 51,
           "completion_time": "grid"}
    run_crn_job(job, 0, Path("."))  # numba compile / cache load outside the timing
    for _ in range(6):
        start = time.perf_counter()
        run_crn_job(job, 0, Path("."))
        wall = max(time.perf_counter() - start, 1e-3)
        job["t_end"] = round(job["t_end"] * seconds / wall, 1)
        if abs(wall - seconds) / seconds < 0.1:
            break
    return job


def _write_config(path: Path, workload: str, replicates: int, seconds: float) -> None:
    if workload == "crn":
        # Calibrate in a separate process: both timed runs then start cold (JIT included).
        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(1, mp_context=context) as pool:
            job = pool.submit(_calibrated_crn_job, seconds).result()
        base = "\n".join(f"{k} = {json.dumps(v)}" for k, v in job.items())
        kind = "crn"
    elif workload == "abm":
        base = f"robots = 4\npuzzles = 2\nduration_s = {ABM_SIM_S_PER_WALL_S * seconds:.1f}"
        kind = "abm"
    else:
        base = f'target = "experiments.bench_sweep:busy_job"\nbusy_s = {seconds}'
        kind = "python"
    path.write_text(f'name = "bench"\nkind = "{kind}"\nreplicates = {replicates}\nseed = 1\n'
                    f"[base]\n{base}\n", encoding="utf-8")


def measure(workload: str = "crn", replicates: int = 12, seconds: float = 2.5) -> dict:
    """Time the same sweep with 1 and 2 workers.

    Args:
        workload: ``"crn"``, ``"abm"`` or ``"toy"``.
        replicates: Replicates in the sweep (an even number keeps 2 workers busy).
        seconds: Target wall time of one replicate.

    Returns:
        ``workload, replicates, seconds_per_replicate, t1_s, t2_s, speedup, efficiency``,
        the mean replicate wall time of each run and the load average around them.
    """
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
        config = Path(tmp) / "bench.toml"
        _write_config(config, workload, replicates, seconds)
        times, per_rep = {}, {}
        load_before = os.getloadavg()[0]
        for workers in (1, 2):
            start = time.perf_counter()
            run_sweep(config, Path(tmp) / f"w{workers}", workers=workers, progress=False)
            times[workers] = time.perf_counter() - start
            rows = pd.read_parquet(Path(tmp) / f"w{workers}" / "replicates.parquet")
            per_rep[workers] = float(rows["wall_time_s"].mean())
    speedup = times[1] / times[2]
    return {"workload": workload, "replicates": replicates,
            "seconds_per_replicate": times[1] / replicates, "t1_s": times[1], "t2_s": times[2],
            "speedup": speedup, "efficiency": speedup / 2,
            "replicate_wall_s_1worker": per_rep[1], "replicate_wall_s_2workers": per_rep[2],
            "load_average_before": load_before, "load_average_after": os.getloadavg()[0],
            "cpus": os.cpu_count()}


def main(as_json: bool = False, workload: str = "crn", replicates: int = 12,
         seconds: float = 2.5) -> None:
    """Print the parallel efficiency of 2 workers against 1.

    Args:
        as_json: Print one JSON object instead of a table.
        workload: ``"crn"``, ``"abm"`` or ``"toy"``.
        replicates: Replicates per run.
        seconds: Target seconds per replicate.
    """
    row = measure(workload, replicates, seconds)
    if as_json:
        print(json.dumps(row))
        return
    print(f"sweep bench ({row['workload']}): {row['replicates']} replicates of "
          f"{row['seconds_per_replicate']:.2f} s")
    print(f"  1 worker : {row['t1_s']:8.2f} s")
    print(f"  2 workers: {row['t2_s']:8.2f} s   speedup {row['speedup']:.2f}x")
    print(f"  parallel efficiency (2 vs 1): {row['efficiency']:.1%}  (target >= 90%)")
    print(f"  mean replicate wall time: {row['replicate_wall_s_1worker']:.2f} s (1 worker), "
          f"{row['replicate_wall_s_2workers']:.2f} s (2 workers); load average "
          f"{row['load_average_before']:.1f} -> {row['load_average_after']:.1f} "
          f"on {row['cpus']} CPUs (other processes inflate the 2-worker time)")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(prog="python -m experiments.bench_sweep")
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--workload", choices=("crn", "abm", "toy"), default="crn")
    parser.add_argument("--replicates", type=int, default=12)
    parser.add_argument("--seconds", type=float, default=2.5)
    args = parser.parse_args()
    main(as_json=args.json, workload=args.workload, replicates=args.replicates,
         seconds=args.seconds)
