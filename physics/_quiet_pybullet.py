"""PyBullet, imported without the banner its C module prints on stderr.

``import pybullet`` prints "pybullet build time: ..." on file descriptor 2,
which would be the only line on stderr of a command or sweep worker that is
otherwise silent. Importing it through this module points descriptor 2 at
``/dev/null`` for the duration of the import only.
"""

from __future__ import annotations

import os
import sys


def import_pybullet_quietly():
    """Import and return the ``pybullet`` module with its banner suppressed."""
    if "pybullet" in sys.modules:
        return sys.modules["pybullet"]
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        try:
            os.dup2(devnull, 2)
        finally:
            os.close(devnull)
        import pybullet
    finally:
        os.dup2(saved, 2)
        os.close(saved)
    return pybullet


pybullet = import_pybullet_quietly()
