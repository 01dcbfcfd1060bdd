"""experiments.parallel.map_in_processes: the results of a serial loop, in order."""

from __future__ import annotations

import operator

from experiments.parallel import map_in_processes


def test_results_in_input_order_whatever_the_workers():
    calls = [(i, 10 * i) for i in range(7)]
    serial = [operator.add(*c) for c in calls]
    assert map_in_processes(operator.add, calls, workers=1) == serial
    assert map_in_processes(operator.add, calls, workers=2) == serial
    assert map_in_processes(operator.add, [], workers=2) == []


def test_workers_run_one_blas_thread_each_and_the_caller_keeps_its_environment(monkeypatch):
    import os

    from experiments.parallel import THREAD_VARIABLES

    for v in THREAD_VARIABLES:
        monkeypatch.delenv(v, raising=False)
    got = map_in_processes(os.getenv, [(v,) for v in THREAD_VARIABLES], workers=2)
    assert got == ["1"] * len(THREAD_VARIABLES)
    assert not any(v in os.environ for v in THREAD_VARIABLES)
    monkeypatch.setenv("OMP_NUM_THREADS", "3")  # a setting of the user's is kept
    assert map_in_processes(os.getenv, [("OMP_NUM_THREADS",)] * 2, workers=2) == ["3", "3"]


def _blas_threads(_call: int) -> list[int]:
    """The thread count of every BLAS library loaded here (numpy's among them)."""
    import numpy as np  # noqa: F401  (loads numpy's BLAS)
    from threadpoolctl import threadpool_info

    return [lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"]


def test_a_serial_run_uses_one_blas_thread_as_a_worker_does():
    """So results that sum in BLAS do not depend on ``workers`` (last bits of a product)."""
    for workers in (1, 2):  # each process has loaded its own BLAS libraries
        got = map_in_processes(_blas_threads, [(0,), (1,)], workers=workers)
        assert all(t and set(t) == {1} for t in got), (workers, got)
    assert _blas_threads(0)  # the caller keeps its own thread count afterwards
