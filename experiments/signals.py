"""SIGINT and SIGTERM as exceptions, so every command unwinds and cleans up.

:func:`install` makes SIGTERM raise :class:`Terminated` (a
:class:`KeyboardInterrupt`, so code that cleans up on Ctrl-C also cleans up
on SIGTERM). The command line turns either into one line on stderr and exit
status 130 (SIGINT) or 143 (SIGTERM), the shell's 128 + signal number. A
signal that arrives while numba compiles a kernel is taken once the
compiler is done (:func:`in_compiler`).
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from types import FrameType

EXIT_SIGINT = 128 + signal.SIGINT
EXIT_SIGTERM = 128 + signal.SIGTERM


class Terminated(KeyboardInterrupt):
    """Raised in the main thread when the process receives SIGTERM."""


_received: list[int] = []
"""Signals received since :func:`install`, in order (a library may swallow the
exception a handler raises; the record survives it)."""


COMPILER_PATHS = (f"{os.sep}numba{os.sep}", f"{os.sep}llvmlite{os.sep}")
"""Code under these package folders is the JIT compiler (numba compiles the kernels
at their first call: on a fresh machine, seconds into a command)."""
DEFER_S = 0.05
"""A signal that arrives while the compiler runs is sent again after this long (s)."""


def in_compiler(frame: FrameType | None) -> bool:
    """Whether ``frame`` or a caller of it is numba's or llvmlite's code."""
    while frame is not None:
        name = frame.f_code.co_filename
        if any(part in name for part in COMPILER_PATHS):
            return True
        frame = frame.f_back
    return False


def _defer(signum: int) -> None:
    """Send ``signum`` to this process again after :data:`DEFER_S`.

    An exception raised inside the compiler can land in a ctypes callback
    (llvmlite's object-cache notification), where it is swallowed and leaves
    the half-compiled kernel behind ("no compiled object yet"): the command
    would end in that error instead of its one line. So the handler lets the
    compiler finish and takes the signal again when it has.
    """
    timer = threading.Timer(DEFER_S, os.kill, (os.getpid(), signum))
    timer.daemon = True
    timer.start()


def _raise_terminated(signum: int, frame: FrameType | None) -> None:
    _received.append(signum)
    if in_compiler(frame):
        _defer(signum)
        return
    raise Terminated()


def _raise_interrupt(signum: int, frame: FrameType | None) -> None:
    _received.append(signum)
    if in_compiler(frame):
        _defer(signum)
        return
    raise KeyboardInterrupt()


def quiet_unraisable(unraisable) -> None:
    """``sys.unraisablehook`` that keeps a handler's swallowed exception off stderr.

    A signal that arrives while C code calls back into Python (numba's
    compiler notifies its cache through a ctypes callback) raises there,
    where no exception can propagate: Python reports it as "Exception
    ignored" with a traceback. The signal is recorded (:func:`pending`), so
    the command still stops with its one line; only that report is
    dropped. Every other unraisable exception goes to the hook it replaced.
    """
    if isinstance(unraisable.exc_value, KeyboardInterrupt) and _received:
        return
    _previous_hook[0](unraisable)


_previous_hook = [sys.__unraisablehook__]
"""The hook :func:`install` replaced (the one every other unraisable exception goes to)."""


def install() -> None:
    """Make SIGTERM raise :class:`Terminated` and SIGINT raise KeyboardInterrupt
    (and keep those exceptions off stderr where C code swallows them)."""
    _received.clear()
    signal.signal(signal.SIGTERM, _raise_terminated)
    signal.signal(signal.SIGINT, _raise_interrupt)
    if sys.unraisablehook is not quiet_unraisable:
        _previous_hook[0] = sys.unraisablehook
        sys.unraisablehook = quiet_unraisable


def pending() -> KeyboardInterrupt | None:
    """The interruption of the first signal received since :func:`install`, if any.

    A handler's exception can be lost: raised while a library runs a bare
    ``except:`` (some do at import time), it is swallowed and the command
    carries on. Commit points call :func:`raise_pending` so such a signal
    still stops the command before it writes its results.
    """
    if not _received:
        return None
    return Terminated() if _received[0] == signal.SIGTERM else KeyboardInterrupt()


def raise_pending() -> None:
    """Raise the interruption of a signal received earlier, if any (see :func:`pending`)."""
    err = pending()
    if err is not None:
        raise err


def exit_status(err: KeyboardInterrupt) -> int:
    """130 for SIGINT (Ctrl-C), 143 for SIGTERM."""
    return EXIT_SIGTERM if isinstance(err, Terminated) else EXIT_SIGINT


def signal_name(err: KeyboardInterrupt) -> str:
    """``"SIGTERM"`` or ``"SIGINT"``."""
    return "SIGTERM" if isinstance(err, Terminated) else "SIGINT"


def ignore_in_worker() -> None:
    """In a pool worker: leave SIGINT to the main process, which stops the pool."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
