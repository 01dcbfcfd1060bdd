"""SimPy scheduling on an integer-millisecond clock.

SimPy keeps time as whatever number type its timeouts add up to. Starting the
environment at the integer 0 and only ever waiting integer milliseconds keeps
``env.now`` an exact ``int``: 100,000 control steps of 32 ms end at exactly
3,200,000 ms, where a float clock of 0.032 s steps drifts by parts in 1e12 and
makes "is this a sampling instant?" comparisons unreliable.

The control loop is one SimPy process (:meth:`ControlClock.every_step`) that
steps the world; sampling and other periodic jobs are further processes on the
same clock, ordered after the step that ends at the same instant.
"""

from __future__ import annotations

from collections.abc import Callable

import simpy

from abm.controllers.states import CONTROL_STEP_MS
from abm.errors import AbmError

__all__ = ["CONTROL_STEP_MS", "ControlClock"]


class ControlClock:
    """A SimPy environment with an integer-millisecond clock.

    Args:
        step_ms: Control step in integer milliseconds (default 32).

    Attributes:
        env: The underlying ``simpy.Environment`` (``env.now`` is an ``int`` of ms).
        step_ms: The control step in milliseconds.
    """

    def __init__(self, step_ms: int = CONTROL_STEP_MS) -> None:
        if not isinstance(step_ms, int) or isinstance(step_ms, bool) or step_ms <= 0:
            raise AbmError(f"step_ms={step_ms!r} is invalid; valid: a positive integer of ms")
        self.env = simpy.Environment(initial_time=0)
        self.step_ms = step_ms
        self.steps_done = 0
        self._stop = self.env.event()

    @property
    def now_ms(self) -> int:
        """Current simulated time in integer milliseconds."""
        return self.env.now

    @property
    def now_s(self) -> float:
        """Current simulated time in seconds (derived from the integer clock)."""
        return self.env.now / 1000.0

    def every_step(self, step: Callable[[int], bool | None]) -> None:
        """Start the control-loop process: ``step(k)`` once per control step.

        Step ``k`` covers ``[k step_ms, (k+1) step_ms)``; the callback runs at
        the instant the step ends, ``(k+1) step_ms``, so ``now_ms`` inside it
        is the time of the world state it produces. Returning ``True`` stops
        the run after that step.

        Args:
            step: Callable taking the step index.
        """

        def loop():
            k = 0
            while True:
                yield self.env.timeout(self.step_ms)
                done = step(k)
                k += 1
                self.steps_done = k
                if done:
                    if not self._stop.triggered:
                        self._stop.succeed()
                    return

        self.env.process(loop())

    def every(self, period_ms: int, job: Callable[[int], None], *, start_ms: int = 0) -> None:
        """Start a periodic process: ``job(now_ms)`` at ``start_ms + i * period_ms``.

        At an instant where a control step also ends, the job runs after that
        step (it waits one extra zero-delay event, queued behind the step), so
        it sees the world as of that instant.

        Args:
            period_ms: Period in integer milliseconds.
            job: Callable taking the current time in ms.
            start_ms: First time the job runs.
        """
        if not isinstance(period_ms, int) or isinstance(period_ms, bool) or period_ms <= 0:
            raise AbmError(f"period_ms={period_ms!r} is invalid; valid: a positive integer of ms")

        def loop():
            if start_ms:
                yield self.env.timeout(start_ms)
            while True:
                yield self.env.timeout(0)
                job(self.env.now)
                yield self.env.timeout(period_ms)

        self.env.process(loop())

    def run(self, until_ms: int) -> int:
        """Run the steps ending at or before ``until_ms``, or until the loop stops.

        Args:
            until_ms: Time limit in integer milliseconds.

        Returns:
            The simulated time reached: the end of the last step, in ms.
        """
        if not isinstance(until_ms, int) or isinstance(until_ms, bool) or until_ms < 0:
            raise AbmError(f"until_ms={until_ms!r} is invalid; valid: an integer >= 0 of ms")
        if self._stop.triggered:
            return self.steps_done * self.step_ms
        if simpy.core.StopSimulation.callback not in self._stop.callbacks:
            self._stop.callbacks.append(simpy.core.StopSimulation.callback)
        self.env.run(until=until_ms + 1)
        return self.steps_done * self.step_ms
