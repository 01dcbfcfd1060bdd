"""Parameter sweeps: a grid of jobs crossed with replicates, on all cores or on Dask.

:func:`run_sweep` reads a sweep config (:mod:`experiments.sweep_config`), gives
every replicate a seed from the root seed in canonical order (grid point, then
replicate), runs what is not finished yet on a local process pool or on a
running Dask distributed scheduler, stores each finished replicate atomically
(:mod:`experiments.store`) and consolidates ``replicates.parquet``,
``species.parquet`` and, when asked, ``events.parquet``.

Run it as ``python -m experiments.sweep CONFIG.toml OUT_DIR [--workers N]
[--scheduler tcp://host:port]`` or through ``swarm-assembly sweep``.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import sys
from collections.abc import Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any

from tqdm import tqdm

from experiments.errors import ConfigError, ExperimentError
from experiments.replicate import ReplicateResult, ReplicateTask, run_replicate
from experiments.store import SweepStore
from experiments.sweep_config import SweepConfig, load_sweep_config

CONNECT_TIMEOUT_S = 5.0


def build_tasks(config: SweepConfig) -> list[ReplicateTask]:
    """Every replicate of a sweep in canonical order, jobs validated.

    Raises:
        ConfigError: If a grid point's job is invalid for its kind.
    """
    from experiments.jobs import validate_job

    base_dir = str(config.source.parent) if config.source is not None else os.getcwd()
    seeds = config.seeds()
    tasks = []
    for p, point in enumerate(config.points):
        job = config.job(point)
        validate_job(config.kind, job, Path(base_dir), point)
        for r in range(config.replicates):
            run = p * config.replicates + r
            tasks.append(ReplicateTask(run=run, point=p, replicate=r, seed=seeds[run],
                                       kind=config.kind, job=job, params=dict(point),
                                       events=config.events, base_dir=base_dir))
    return tasks


def _failed_result(task: ReplicateTask, err: BaseException) -> ReplicateResult:
    import pandas as pd

    row = {"run": task.run, "point": task.point, "replicate": task.replicate, **task.params,
           "seed": task.seed, "completed": None, "yield": None, "possible": None,
           "completion_time_s": None,
           "sim_time_s": None, "wall_time_s": None, "status": "error",
           "error": f"{type(err).__name__}: {err}".replace("\n", " ")}
    return ReplicateResult(row, pd.DataFrame(columns=["time_s", "species", "count"]))


def _run_serial(tasks: list[ReplicateTask]) -> Iterator[ReplicateResult]:
    for task in tasks:
        yield run_replicate(task)


def _run_pool(tasks: list[ReplicateTask], workers: int) -> Iterator[ReplicateResult]:
    methods = multiprocessing.get_all_start_methods()
    context = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
    executor = ProcessPoolExecutor(max_workers=workers, mp_context=context)
    try:
        pending = {executor.submit(run_replicate, task) for task in tasks}
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for future in done:
                try:
                    yield future.result()
                except BrokenProcessPool as err:
                    raise ExperimentError("a sweep worker process died (out of memory or "
                                          "killed); finished replicates are kept, run the same "
                                          "command again to resume") from err
    finally:
        executor.shutdown(wait=True, cancel_futures=True)


def connect_scheduler(address: str, timeout_s: float = CONNECT_TIMEOUT_S) -> Any:
    """Connect a ``distributed.Client`` to a running scheduler.

    Raises:
        ConfigError: If Dask is not installed or the scheduler does not answer.
    """
    try:
        from distributed import Client
    except ImportError:
        raise ConfigError("--scheduler needs dask[distributed]: pip install "
                          "'swarm-assembly[dask]'") from None
    try:
        return Client(address, timeout=timeout_s, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as err:
        reason = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise ConfigError(f"scheduler {address!r} is unreachable within {timeout_s:g} s: "
                          f"{reason}") from None


def _run_dask(tasks: list[ReplicateTask], client: Any,
              fingerprint: str) -> Iterator[ReplicateResult]:
    from distributed import as_completed

    by_key = {}
    futures = []
    for task in tasks:
        future = client.submit(run_replicate, task, key=f"replicate-{fingerprint}-{task.run}",
                               pure=False, retries=0)
        by_key[future.key] = task
        futures.append(future)
    try:
        for future in as_completed(futures, loop=client.loop):
            try:
                yield future.result()
            except Exception as err:  # a lost worker fails one replicate
                yield _failed_result(by_key[future.key], err)
    finally:
        client.cancel(futures)


def run_sweep(config_path: str | Path, out_dir: str | Path, workers: int | None = None,
              scheduler: str | None = None, progress: bool = True,
              retry_errors: bool = False) -> dict[str, Any]:
    """Run (or resume) a sweep and consolidate its results.

    Args:
        config_path: The sweep config TOML.
        out_dir: Output folder; created if missing. If it already holds parts
            of the same sweep, those replicates are skipped.
        workers: Local worker processes (default: all cores; 1 runs in this
            process). Ignored with ``scheduler``.
        scheduler: Address of a running Dask scheduler (``tcp://host:port``).
        progress: Show a progress bar on stderr.
        retry_errors: Run again the replicates stored with ``status = "error"``.

    Returns:
        ``{"out_dir", "runs", "ran", "skipped", "failed", "files"}``: ``ran`` this
        time, ``skipped`` as already finished, ``failed`` in all (stored errors).

    Raises:
        ConfigError: Invalid config, workers < 1, an unreachable scheduler or an
            output folder of another sweep; nothing finished is touched.
    """
    config = load_sweep_config(config_path)
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):
        raise ConfigError(f"workers = {workers!r}: must be an integer >= 1")
    tasks = build_tasks(config)
    client = connect_scheduler(scheduler) if scheduler else None
    try:
        store = SweepStore(out_dir, config)
        store.open()
        done = store.finished(retry_errors=retry_errors)
        todo = [task for task in tasks if task.run not in done]
        n_workers = workers or os.cpu_count() or 1
        if client is not None:
            results = _run_dask(todo, client, config.fingerprint())
        elif n_workers == 1 or len(todo) <= 1:
            results = _run_serial(todo)
        else:
            results = _run_pool(todo, min(n_workers, len(todo)))
        failed_before = sum(store.read_row(run).get("status") != "ok" for run in done)
        failed = _drain(results, store, total=len(tasks), initial=len(done),
                        failed=failed_before, desc=config.name, progress=progress)
    finally:
        if client is not None:
            client.close()
    files = store.consolidate()
    return {"out_dir": Path(out_dir), "runs": len(tasks), "ran": len(todo),
            "skipped": len(done), "failed": failed, "files": files}


def _drain(results: Iterator[ReplicateResult], store: SweepStore, *, total: int, initial: int,
           failed: int, desc: str, progress: bool) -> int:
    with tqdm(total=total, initial=initial, desc=desc, unit="rep", disable=not progress,
              file=sys.stderr, dynamic_ncols=True) as bar:
        bar.set_postfix(failed=failed, refresh=False)
        for result in results:
            store.write_part(result)
            if result.row["status"] != "ok":
                failed += 1
            bar.update(1)
            bar.set_postfix(failed=failed, refresh=False)
    return failed


def main(argv: list[str] | None = None) -> int:
    """Command-line entry: ``python -m experiments.sweep CONFIG OUT_DIR``."""
    parser = argparse.ArgumentParser(prog="python -m experiments.sweep", description=__doc__)
    parser.add_argument("config", type=Path)
    parser.add_argument("out", type=Path)
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--scheduler", default=None)
    parser.add_argument("--no-progress", action="store_true")
    parser.add_argument("--retry-errors", action="store_true")
    args = parser.parse_args(argv)
    try:
        summary = run_sweep(args.config, args.out, workers=args.workers,
                            scheduler=args.scheduler, progress=not args.no_progress,
                            retry_errors=args.retry_errors)
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(f"{summary['runs']} replicates ({summary['skipped']} already done, "
          f"{summary['failed']} failed) -> {summary['out_dir']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
