"""Whether PyBullet's GUI can open: it needs an X display, and exits the process without one."""

from __future__ import annotations

import os

from physics.errors import PhysicsConfigError


def require_display() -> None:
    """Check that a display is set for the GUI (before PyBullet is even imported).

    Raises:
        PhysicsConfigError: ``DISPLAY`` is not set (PyBullet would print
            "cannot connect to X server" and exit the whole process).
    """
    if not os.environ.get("DISPLAY"):
        raise PhysicsConfigError(
            "the GUI needs a display and DISPLAY is not set; run under xvfb-run, or without the GUI"
        )
