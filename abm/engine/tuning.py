"""Run-time helpers of the simulation: garbage-collection tuning, packet-size bound,
cheap constructors for the value objects the step loop builds."""

from __future__ import annotations

import contextlib
import dataclasses
import gc
import keyword
from collections.abc import Callable

GC_GEN0_THRESHOLD = 1_000_000
"""Net allocations between young-generation collections during a run (CPython default 700).

Above what one step's inboxes hold at 10,000 robots (about 29,000 packets as
received a step, each a named tuple holding a direction tuple, all alive when
the next step's are built; three containers each when they were dataclasses):
at 100,000 a collection ran almost every step there, scanning and promoting
every live packet, about a fifth of the step."""


@contextlib.contextmanager
def gc_tuned():
    """Cheaper garbage collection for the step loop, restored afterwards.

    A step allocates thousands of short-lived objects (packets as received,
    sensors, commands) that reference counting frees; the cyclic collector
    would still scan every long-lived object (controllers, messages) each
    700 allocations. Moving the objects alive at the start to the permanent
    generation (``gc.freeze``) and collecting the young generation less often
    halves the radio's cost at 1000 robots. Nothing is leaked: collections
    still run, and the settings are restored on exit. Only the two young
    generations are collected before the freeze (under a millisecond): a full
    collection scans every object the imports made (about 75 ms, once per run,
    several per cent of a short run's time), and garbage that old is rare.
    """
    old = gc.get_threshold()
    gc.collect(1)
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


def frozen_builder(cls: type) -> Callable:
    """A cheaper positional constructor for a plain frozen dataclass.

    A frozen dataclass's generated ``__init__`` sets each field through
    ``object.__setattr__`` (about a microsecond for a handful of fields); the
    step loop builds thousands of them (sensors every robot and step, packets
    as received). For a frozen dataclass with the generated ``__init__``, no
    ``__post_init__``, no ``__slots__``, no ``InitVar`` and every field in
    ``__init__``, the builder fills the instance's ``__dict__`` directly and
    gives an equal object (same fields, type, equality, hash and repr). It
    takes every field positionally, defaults included; anything else is
    returned unchanged (its own constructor).
    """
    if not (isinstance(cls, type) and dataclasses.is_dataclass(cls)):
        return cls
    fields = dataclasses.fields(cls)
    if (
        not cls.__dataclass_params__.frozen
        or hasattr(cls, "__post_init__")
        or "__slots__" in cls.__dict__
        or not all(f.init for f in fields)
        or getattr(getattr(cls.__init__, "__code__", None), "co_filename", "") != "<string>"
    ):
        return cls
    names = [f.name for f in fields]
    if not all(n.isidentifier() and not keyword.iskeyword(n) for n in names):
        return cls
    args = ", ".join(names)
    body = "".join(f"    d[{n!r}] = {n}\n" for n in names)
    src = f"def build({args}):\n    obj = new(cls)\n    d = obj.__dict__\n{body}    return obj\n"
    scope: dict = {"new": object.__new__, "cls": cls}
    exec(src, scope)  # the same code generation dataclasses itself uses
    build = scope["build"]
    build.__doc__ = f"Build a {cls.__name__} from its fields, positionally ({args})."
    return build
