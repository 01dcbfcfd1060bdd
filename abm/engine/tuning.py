"""Run-time helpers of the simulation: garbage-collection tuning, packet-size bound."""

from __future__ import annotations

import contextlib
import gc

GC_GEN0_THRESHOLD = 100_000
"""Allocations between young-generation collections during a run (CPython default 700)."""


@contextlib.contextmanager
def gc_tuned():
    """Cheaper garbage collection for the step loop, restored afterwards.

    A step allocates thousands of short-lived objects (packets as received,
    sensors, commands) that reference counting frees; the cyclic collector
    would still scan every long-lived object (controllers, messages) each
    700 allocations. Moving the objects alive at the start to the permanent
    generation (``gc.freeze``) and collecting the young generation less often
    halves the radio's cost at 1000 robots. Nothing is leaked: collections
    still run, and the settings are restored on exit.
    """
    old = gc.get_threshold()
    gc.collect()
    gc.freeze()
    gc.set_threshold(GC_GEN0_THRESHOLD, old[1], old[2])
    try:
        yield
    finally:
        gc.set_threshold(*old)
        gc.unfreeze()


def message_bound(plan) -> int:
    """An upper bound on the encoded size of any message of this plan's agents.

    ``abm.controllers.messages`` packs a 6-byte header, three int32 ids, an optional
    float32 angle, and at most three species strings (piece type, partner
    type, lock type: length byte + UTF-8) plus an int32 lock robot; state
    names are one-byte codes. Species names of a few characters give about
    40 bytes, far inside the radio's 230 bytes per step.
    """
    longest = max(len(s.encode()) for s in (*plan.species, "0"))
    return 6 + 12 + 4 + 3 * (1 + longest) + 4 + 64  # slack: an uncoded state name
