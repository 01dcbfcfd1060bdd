"""SIGINT and SIGTERM as exceptions, so every command unwinds and cleans up.

:func:`install` makes SIGTERM raise :class:`Terminated` (a
:class:`KeyboardInterrupt`, so code that cleans up on Ctrl-C also cleans up
on SIGTERM). The command line turns either into one line on stderr and exit
status 130 (SIGINT) or 143 (SIGTERM), the shell's 128 + signal number.
"""

from __future__ import annotations

import signal
from types import FrameType

EXIT_SIGINT = 128 + signal.SIGINT
EXIT_SIGTERM = 128 + signal.SIGTERM


class Terminated(KeyboardInterrupt):
    """Raised in the main thread when the process receives SIGTERM."""


def _raise_terminated(signum: int, frame: FrameType | None) -> None:
    raise Terminated()


def install() -> None:
    """Make SIGTERM raise :class:`Terminated` and SIGINT raise KeyboardInterrupt."""
    signal.signal(signal.SIGTERM, _raise_terminated)
    signal.signal(signal.SIGINT, signal.default_int_handler)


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
