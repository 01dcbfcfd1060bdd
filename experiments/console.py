"""The ``swarm-assembly`` console entry point.

Importing the command line takes a few tenths of a second (PyBullet, NumPy,
SciPy); :func:`main` imports it inside a guard, so a Ctrl-C during those
imports ends as one during a command does: one line, exit status 130, and
nothing written (no command has started).
"""

from __future__ import annotations

import sys

EXIT_SIGINT = 130
"""128 + SIGINT, the status :mod:`experiments.cli` gives an interrupted command."""


def main() -> int:
    """Run ``swarm-assembly`` with the process's arguments; returns the exit status."""
    try:
        from experiments.cli import main as cli_main
    except KeyboardInterrupt:
        print("interrupted by SIGINT before the command started: nothing was written",
              file=sys.stderr)
        return EXIT_SIGINT
    return cli_main()


if __name__ == "__main__":
    sys.exit(main())
