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
import re
import signal
import sys
import threading
import time
from collections.abc import Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any

from tqdm import tqdm

from experiments.errors import ConfigError, ResumableError
from experiments.replicate import ReplicateResult, ReplicateTask, run_replicate
from experiments.store import SweepStore
from experiments.sweep_config import SweepConfig, load_sweep_config

CONNECT_TIMEOUT_S = 5.0
HANDSHAKE_GRACE_S = 5.0
"""Beyond the connect timeout, how long the Dask handshake may take."""
NO_WORKERS_TIMEOUT_S = 30.0
"""A Dask sweep stops (rerun to resume) after this long with no worker connected."""
POLL_S = 0.05
"""How often the Dask loop looks at its futures and the scheduler."""
PARENT_CHECK_S = 0.5
"""How often a local pool worker checks that the sweep's main process still runs."""
MAX_RUNS = 200_000
"""Most replicates of one sweep (grid points x replicates)."""
MAX_POINTS = 10_000
"""Most grid points of one sweep (each is validated before anything runs)."""
_ADDRESS_RE = re.compile(r"^(?P<scheme>tcp)://(?P<host>\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+)"
                         r":(?P<port>[0-9]{1,5})$")


def build_tasks(config: SweepConfig) -> list[ReplicateTask]:
    """Every replicate of a sweep in canonical order, jobs validated.

    Raises:
        ConfigError: If a grid point's job is invalid for its kind.
    """
    from experiments.jobs import validate_job

    n_points = 1
    for values in config.grid.values():
        n_points *= len(values)
    if n_points > MAX_POINTS:
        raise ConfigError(f"the grid has {n_points} points; valid: at most {MAX_POINTS}")
    if n_points * config.replicates > MAX_RUNS:
        raise ConfigError(f"{n_points} grid points x {config.replicates} replicates = "
                          f"{n_points * config.replicates} runs; valid: at most {MAX_RUNS}")
    base_dir = str(config.base_dir)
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


def _parent_alive(pid: int) -> bool:
    return os.getppid() == pid


def _watch_parent(pid: int) -> None:
    while _parent_alive(pid):
        time.sleep(PARENT_CHECK_S)
    os._exit(1)  # the sweep's main process is gone: nobody will read our result


def _pool_worker_init(parent_pid: int) -> None:
    """Pool worker set-up: SIGINT is the main process's job; die with the main process."""
    from experiments.signals import ignore_in_worker

    ignore_in_worker()
    threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True,
                     name="watch-sweep-main").start()


def _stop_pool(executor: ProcessPoolExecutor) -> None:
    """Stop a pool at once: cancel what waits, terminate what runs."""
    processes = list(getattr(executor, "_processes", {}).values())
    for process in processes:
        if process.is_alive():
            process.terminate()
    executor.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        process.join(timeout=5)
        if process.is_alive():
            process.kill()


def _run_pool(tasks: list[ReplicateTask], workers: int) -> Iterator[ReplicateResult]:
    # spawn: each worker is a child of this process, so it notices when this
    # process dies (its parent changes) and exits instead of waiting for ever.
    context = multiprocessing.get_context("spawn")
    executor = ProcessPoolExecutor(max_workers=workers, mp_context=context,
                                   initializer=_pool_worker_init, initargs=(os.getpid(),))
    finished = False
    try:
        # Workers start with SIGINT ignored (inherited), so a Ctrl-C to the whole
        # process group reaches only this process, which stops the pool.
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            pending = {executor.submit(run_replicate, task) for task in tasks}
        finally:
            signal.signal(signal.SIGINT, previous)
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for future in done:
                try:
                    yield future.result()
                except BrokenProcessPool as err:
                    raise ResumableError("a sweep worker process died (out of memory or "
                                         "killed); finished replicates are kept, run the same "
                                         "command again to resume") from err
        finished = True
    finally:
        if finished:
            executor.shutdown(wait=True)
        else:
            _stop_pool(executor)


def check_scheduler_address(address: str) -> str:
    """Check that ``address`` reads ``tcp://host:port``.

    ``tls://`` is refused: a TLS scheduler needs security settings (certificates)
    that the command line does not take.

    Raises:
        ConfigError: naming the address and the valid form.
    """
    match = _ADDRESS_RE.match(str(address))
    if not match or not 1 <= int(match.group("port")) <= 65535:
        raise ConfigError(f"--scheduler {str(address)!r} is not a scheduler address; "
                          "valid: tcp://HOST:PORT with PORT in 1..65535")
    return str(address)


def connect_scheduler(address: str, timeout_s: float = CONNECT_TIMEOUT_S,
                      grace_s: float = HANDSHAKE_GRACE_S) -> Any:
    """Connect a ``distributed.Client`` to a running scheduler.

    Raises:
        ConfigError: If the address is malformed, Dask is not installed or the
            scheduler does not answer within ``timeout_s``.
    """
    check_scheduler_address(address)
    try:
        from distributed import Client
    except ImportError:
        raise ConfigError("--scheduler needs dask[distributed]: pip install "
                          "'swarm-assembly[dask]'") from None
    _quiet_dask_logs()
    import threading

    # Client's timeout bounds the TCP connect only; a listener that accepts and then
    # never answers (or answers with something that is not Dask) would hang or fail
    # in the handshake, so the whole connection gets the deadline, in a daemon thread
    # (one that never returns does not hold the process at exit).
    outcome: dict[str, Any] = {}

    def attempt() -> None:
        outcome["client"], outcome["error"] = _new_client(Client, address, timeout_s)

    thread = threading.Thread(target=attempt, name="dask-connect", daemon=True)
    thread.start()
    thread.join(timeout_s + grace_s)
    if outcome.get("client") is not None:
        return outcome["client"]
    reason = outcome.get("error") or (f"no Dask handshake within {timeout_s + grace_s:g}"
                                      " s (is it a Dask scheduler?)")
    raise ConfigError(f"scheduler {address!r} is unreachable: {reason}; valid: the address "
                      "of a running Dask scheduler") from None


def _new_client(client_cls, address: str, timeout_s: float) -> tuple[Any, str | None]:
    """``(client, None)``, or ``(None, why)``: a peer that is not a Dask scheduler can
    raise anything, and leaves a half-built client whose ``__del__`` raises again;
    that one is collected here, with its noise silenced."""
    import gc

    previous = sys.unraisablehook

    def quiet(unraisable) -> None:
        if "Client" not in repr(getattr(unraisable, "object", "")):
            previous(unraisable)

    sys.unraisablehook = quiet
    try:
        try:
            return client_cls(address, timeout=timeout_s, set_as_default=False), None
        except BaseException as err:  # reported as one line by the caller
            why = str(err).splitlines()[0][:200] if str(err) else type(err).__name__
            if not isinstance(err, OSError | TimeoutError | ValueError):
                why = f"it answered, but not as a Dask scheduler ({why})"
        gc.collect()  # the failed client and its traceback, while the hook is quiet
        return None, why
    finally:
        sys.unraisablehook = previous


def _quiet_dask_logs() -> None:
    """Silence Dask's loggers in this process: the sweep reports a lost scheduler
    or worker in one line of its own (the scheduler and workers keep their logs)."""
    import logging

    for name in [*logging.root.manager.loggerDict, "distributed", "tornado", "asyncio"]:
        if name in ("distributed", "tornado", "asyncio") or name.startswith(
                ("distributed.", "tornado.")):
            logging.getLogger(name).setLevel(logging.CRITICAL + 1)


def _lost_scheduler(address: str, why: str) -> ResumableError:
    return ResumableError(f"lost the Dask scheduler {address} ({why}); finished replicates "
                          "are kept and the unfinished ones are not recorded: start the "
                          "scheduler again and rerun the same command to resume")


def _worker_count(client: Any) -> int | None:
    """Workers the scheduler knows, or None if it does not answer."""
    try:
        info = client.sync(client.scheduler.identity, callback_timeout=CONNECT_TIMEOUT_S)
    except Exception:  # any failure to answer means the scheduler is gone
        return None
    return len(info.get("workers", {}))


def _run_dask(tasks: list[ReplicateTask], client: Any, fingerprint: str,
              no_workers_timeout_s: float | None = None) -> Iterator[ReplicateResult]:
    """Run replicates on Dask; yield each result as it finishes.

    A replicate whose worker dies is rescheduled by Dask on another worker;
    one that kills ``distributed.scheduler.allowed-failures`` workers
    (``KilledWorker``) is recorded as an error. Losing the scheduler, or having
    no worker for ``no_workers_timeout_s``, stops the sweep with
    :class:`ResumableError` and records nothing for the unfinished replicates.
    """
    from distributed import KilledWorker

    if no_workers_timeout_s is None:
        no_workers_timeout_s = NO_WORKERS_TIMEOUT_S
    address = client.scheduler.address
    by_key = {}
    futures = []
    for task in tasks:
        future = client.submit(run_replicate, task, key=f"replicate-{fingerprint}-{task.run}",
                               pure=False, retries=0)
        by_key[future.key] = task
        futures.append(future)
    pending = list(futures)
    last_check = time.monotonic()
    workers_seen = time.monotonic()
    try:
        while pending:
            waiting = []
            for future in pending:
                status = future.status
                if status == "finished":
                    yield future.result()
                elif status == "error":
                    err = future.exception()
                    if not isinstance(err, KilledWorker):
                        raise _lost_scheduler(address, f"{type(err).__name__}: {err}")
                    yield _failed_result(by_key[future.key], err)
                elif status in ("cancelled", "lost"):
                    raise _lost_scheduler(address, f"replicate {status}")
                else:
                    waiting.append(future)
            progressed = len(waiting) < len(pending)
            pending = waiting
            now = time.monotonic()
            if progressed:
                workers_seen = now
            if pending and now - last_check >= 1.0:
                last_check = now
                if client.status != "running":
                    raise _lost_scheduler(address, f"client {client.status}")
                n_workers = _worker_count(client)
                if n_workers is None:
                    raise _lost_scheduler(address, "no answer")
                if n_workers > 0:
                    workers_seen = now
                elif now - workers_seen > no_workers_timeout_s:
                    raise ResumableError(
                        f"no Dask worker connected to {address} for "
                        f"{no_workers_timeout_s:g} s; finished replicates are kept: start "
                        "workers and rerun the same command to resume")
            if pending and not progressed:
                time.sleep(POLL_S)
    finally:
        if client.status == "running":
            try:
                client.cancel(futures)
            except Exception:  # cancelling on a dying connection is best effort
                pass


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
        ``{"out_dir", "name", "runs", "ran", "skipped", "failed", "ok",
        "corrupted", "files"}``: ``ran`` this time, ``skipped`` as already
        finished, ``failed`` and ``ok`` in all (``failed`` counts stored errors),
        ``corrupted`` the parts found damaged and recomputed.

    Raises:
        ConfigError: Invalid config, workers < 1, a malformed or unreachable
            scheduler address, an unusable output folder or one of another
            sweep; nothing finished is touched.
        ResumableError: The Dask scheduler or every worker was lost, or a local
            worker process died; finished replicates are kept, unfinished ones
            are not recorded, and the same call resumes.
    """
    from experiments.outputs import check_output_target

    config = load_sweep_config(config_path)
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):
        raise ConfigError(f"workers = {workers!r}: must be an integer >= 1")
    check_output_target(out_dir)
    if scheduler is not None:
        check_scheduler_address(scheduler)
    tasks = build_tasks(config)
    store = SweepStore(out_dir, config)
    store.check()
    client = connect_scheduler(scheduler) if scheduler else None
    try:
        store.open()
        corrupted = store.remove_corrupted()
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
    return {"out_dir": Path(out_dir), "name": config.name, "runs": len(tasks), "ran": len(todo),
            "skipped": len(done), "failed": failed, "ok": len(tasks) - failed,
            "corrupted": corrupted, "files": files}


def closing_line(summary: dict[str, Any]) -> str:
    """The line a finished sweep prints: runs, ok, failed, and what this call did."""
    line = (f"sweep {summary.get('name', '')}: {summary['runs']} runs, {summary['ok']} ok, "
            f"{summary['failed']} failed ({summary['ran']} run now, {summary['skipped']} "
            f"already done")
    corrupted = summary.get("corrupted") or []
    if corrupted:
        line += f", {len(corrupted)} corrupted part(s) recomputed: " + ", ".join(corrupted[:5])
        line += ", ..." if len(corrupted) > 5 else ""
    return line + f") -> {summary['out_dir']}"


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
    from experiments import signals

    signals.install()
    try:
        summary = run_sweep(args.config, args.out, workers=args.workers,
                            scheduler=args.scheduler, progress=not args.no_progress,
                            retry_errors=args.retry_errors)
    except ResumableError as err:
        print(f"error: {' '.join(str(err).split())}", file=sys.stderr)
        return 1
    except ValueError as err:
        print(f"error: {' '.join(str(err).split())}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as err:
        print(f"interrupted by {signals.signal_name(err)}: finished replicates are kept; "
              "run the same command again to resume", file=sys.stderr)
        return signals.exit_status(err)
    print(closing_line(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
