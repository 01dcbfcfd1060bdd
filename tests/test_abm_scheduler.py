"""Integer-millisecond SimPy clock."""

import pytest

from abm.engine.scheduler import CONTROL_STEP_MS, ControlClock
from abm.errors import AbmError


def test_no_drift_over_100k_steps():
    clock = ControlClock()
    seen = []

    def step(k):
        if k % 25000 == 0:
            seen.append((k, clock.now_ms))
        return k == 99_999

    clock.every_step(step)
    end = clock.run(10**9)
    assert end == 100_000 * CONTROL_STEP_MS == 3_200_000
    assert isinstance(end, int) and isinstance(clock.env.now, int)
    assert seen == [(k, (k + 1) * 32) for k in (0, 25000, 50000, 75000)]
    assert clock.steps_done == 100_000


def test_float_clock_would_drift():
    t = 0.0
    for _ in range(100_000):
        t += 0.032
    assert t != 3200.0  # why the clock is integer


def test_until_limit_runs_whole_steps():
    clock = ControlClock()
    ks = []
    clock.every_step(lambda k: ks.append(k))
    assert clock.run(320) == 320
    assert ks == list(range(10))


def test_periodic_job_sees_world_as_of_its_instant():
    clock = ControlClock()
    log = []
    clock.every(1000, lambda now: log.append((now, clock.steps_done)))
    clock.every_step(lambda k: None)
    assert clock.run(4000) == 4000
    # steps ending at or before the instant are done, no later one
    assert log == [(0, 0), (1000, 31), (2000, 62), (3000, 93), (4000, 125)]


def test_early_stop():
    clock = ControlClock()
    clock.every(1000, lambda now: None)
    clock.every_step(lambda k: k == 9)
    assert clock.run(10**6) == 320
    assert clock.steps_done == 10


@pytest.mark.parametrize("bad", [0, -32, 3.2, True])
def test_bad_step(bad):
    with pytest.raises(AbmError, match="step_ms"):
        ControlClock(bad)


def test_run_can_continue():
    clock = ControlClock()
    ks = []
    clock.every_step(lambda k: ks.append(k))
    assert clock.run(320) == 320
    assert clock.run(640) == 640
    assert ks == list(range(20))
