"""Independent calls of one function in local worker processes, results in input order.

For the experiments' model predictions (an LNA solve takes a minute and each
is independent of the others); the replicates themselves go through
:func:`experiments.sweep.run_sweep`. The pool is the sweep's: ``spawn``
workers that ignore SIGINT (the calling process stops them) and exit when the
calling process is gone. Results do not depend on the number of workers.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any

from experiments.sweep import _pool_worker_init, _stop_pool

THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
"""Set to 1 for the workers (unless set already): one process a core, so a worker's
matrix work (the LNA's ``expm``) in several BLAS threads would only oversubscribe."""


def map_in_processes(fn: Callable[..., Any], calls: Iterable[Sequence[Any]],
                     workers: int | None = None) -> list[Any]:
    """``[fn(*args) for args in calls]``, run in up to ``workers`` processes.

    Args:
        fn: A module-level function (picklable), as are its arguments and results.
        calls: The positional arguments of each call.
        workers: Processes (default: all cores); 1, or a single call, runs here,
            with one BLAS thread as in a worker (a matrix product summed by
            several threads can differ in its last bits), so the results do not
            depend on ``workers``.
    """
    from threadpoolctl import threadpool_limits

    calls = [tuple(c) for c in calls]
    n = min(workers or os.cpu_count() or 1, len(calls))
    if n <= 1:
        with threadpool_limits(limits=1):
            return [fn(*args) for args in calls]
    executor = ProcessPoolExecutor(max_workers=n, mp_context=multiprocessing.get_context("spawn"),
                                   initializer=_pool_worker_init, initargs=(os.getpid(),))
    finished = False
    try:
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
        unset = [v for v in THREAD_VARIABLES if v not in os.environ]
        os.environ.update({v: "1" for v in unset})  # inherited by the workers spawned here
        try:
            futures = [executor.submit(fn, *args) for args in calls]
        finally:
            for v in unset:
                os.environ.pop(v, None)
            signal.signal(signal.SIGINT, previous)
        results = [f.result() for f in futures]
        finished = True
        return results
    finally:
        if finished:
            executor.shutdown(wait=True)
        else:
            _stop_pool(executor)
