"""Validation of a sweep's jobs, per kind, before anything runs.

Each grid point's job is checked in the submitting process so that a bad
value ends the sweep at once with one :class:`ConfigError` line, before any
replicate runs and without touching what is already finished.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from experiments.errors import ConfigError
from experiments.replicate import resolve_target


def _describe(point: dict[str, Any]) -> str:
    if not point:
        return "base"
    return "grid point " + ", ".join(f"{k}={v!r}" for k, v in point.items())


def validate_job(kind: str, job: dict[str, Any], base_dir: Path, point: dict[str, Any]) -> None:
    """Check one job; raise :class:`ConfigError` naming the grid point if bad.

    Args:
        kind: ``"abm"``, ``"crn"`` or ``"python"``.
        job: The base job with the grid point set.
        base_dir: Directory that relative paths resolve against.
        point: The grid point, for the message.

    Raises:
        ConfigError: If the job is invalid.
    """
    try:
        if kind == "python":
            if "target" not in job:
                raise ConfigError("kind 'python' needs base.target = 'package.module:function'")
            if "seed" in job:
                raise ConfigError("base.seed is set per replicate from the root seed; remove it")
            resolve_target(job["target"])
        elif kind == "crn":
            from experiments.crn_job import validate_crn_job

            validate_crn_job(job, base_dir)
        else:
            from experiments.abm_job import validate_abm_job

            validate_abm_job(job, base_dir)
    except ValueError as err:
        message = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise ConfigError(f"{_describe(point)}: {message}") from err
