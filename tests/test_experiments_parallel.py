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
