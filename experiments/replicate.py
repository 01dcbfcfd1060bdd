"""One replicate of a sweep: run a job with a seed, return a tidy result.

A replicate is a plain, picklable :class:`ReplicateTask`; :func:`run_replicate`
runs it in whichever process or Dask worker receives it and returns a
:class:`ReplicateResult` (one row plus long-format tables). It never raises:
an exception inside the job becomes a row with ``status = "error"``.

Job kinds (the ``kind`` of the sweep config):

- ``abm``: the robot simulation; ``base`` holds ``abm.scenario.Scenario``
  keys; the replicate runs ``abm.results.run_scenario(scenario, None)``.
- ``crn``: one stochastic trajectory of a reaction network
  (see :mod:`experiments.crn_job`).
- ``python``: ``target = "package.module:function"``; the function is called
  as ``function(seed=seed, **other_base_keys)`` and returns a mapping with at
  least ``completed``, ``yield`` and ``completion_time_s`` and optionally
  ``possible`` (finals the pieces allow), ``sim_time_s``,
  ``species_table`` (``time_s, species, count``) and ``events_table``.
"""

from __future__ import annotations

import importlib
import time
import traceback
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from experiments.errors import ConfigError

SPECIES_COLUMNS = ("time_s", "species", "count")


@dataclass(frozen=True)
class ReplicateTask:
    """Everything one replicate needs, picklable.

    Attributes:
        run: Global index ``point * replicates + replicate``.
        point: Grid point index.
        replicate: Replicate index within the point.
        seed: The replicate's seed.
        kind: Job kind.
        job: The full job (base with the grid point set).
        params: The grid point's values (for the row).
        events: Whether to keep the event log.
        base_dir: Directory that relative paths in the job resolve against.
    """

    run: int
    point: int
    replicate: int
    seed: int
    kind: str
    job: dict[str, Any]
    params: dict[str, Any]
    events: bool = False
    base_dir: str = "."


@dataclass
class ReplicateResult:
    """What a replicate returns: one row and its long tables.

    Attributes:
        row: ``run, point, replicate, <params>, seed, completed, yield,
            possible, completion_time_s, sim_time_s, wall_time_s, status, error``.
        species: Long table ``time_s, species, count`` (may be empty).
        events: Event log (``None`` unless asked for).
    """

    row: dict[str, Any]
    species: pd.DataFrame
    events: pd.DataFrame | None = None


def resolve_target(target: str) -> Callable[..., Mapping[str, Any]]:
    """Import ``"package.module:function"``.

    Raises:
        ConfigError: If the string is malformed or does not import.
    """
    module_name, _, attr = str(target).partition(":")
    if not module_name or not attr:
        raise ConfigError(f"target = {target!r}: must be 'package.module:function'")
    try:
        func = getattr(importlib.import_module(module_name), attr)
    except (ImportError, AttributeError) as err:
        raise ConfigError(f"target = {target!r} cannot be imported: {err}") from None
    if not callable(func):
        raise ConfigError(f"target = {target!r} is not callable")
    return func


def _run_python(task: ReplicateTask) -> Mapping[str, Any]:
    kwargs = dict(task.job)
    func = resolve_target(kwargs.pop("target", ""))
    return func(seed=task.seed, **kwargs)


def _run_crn(task: ReplicateTask) -> Mapping[str, Any]:
    from experiments.crn_job import run_crn_job

    return run_crn_job(task.job, task.seed, Path(task.base_dir), events=task.events)


def _run_abm(task: ReplicateTask) -> Mapping[str, Any]:
    from experiments.abm_job import run_abm_job

    return run_abm_job(task.job, task.seed, Path(task.base_dir), events=task.events)


RUNNERS: dict[str, Callable[[ReplicateTask], Mapping[str, Any]]] = {
    "python": _run_python, "crn": _run_crn, "abm": _run_abm}


def _none_if_nan(value: Any) -> Any:
    if value is None:
        return None
    value = float(value)
    return None if value != value else value


def run_replicate(task: ReplicateTask) -> ReplicateResult:
    """Run one replicate; exceptions become a row with ``status = "error"``.

    Args:
        task: The replicate.

    Returns:
        The replicate's row and tables.
    """
    row: dict[str, Any] = {"run": task.run, "point": task.point, "replicate": task.replicate,
                           **task.params, "seed": task.seed}
    start = time.perf_counter()
    try:
        out = RUNNERS[task.kind](task)
        species = out.get("species_table")
        species = (pd.DataFrame(columns=list(SPECIES_COLUMNS)) if species is None
                   else pd.DataFrame(species)[list(SPECIES_COLUMNS)])
        events = out.get("events_table") if task.events else None
        possible = out.get("possible")
        row.update(completed=int(out["completed"]), **{"yield": float(out["yield"])},
                   possible=None if possible is None else int(possible),
                   completion_time_s=_none_if_nan(out.get("completion_time_s")),
                   sim_time_s=_none_if_nan(out.get("sim_time_s")),
                   status="ok", error=None)
        result = ReplicateResult(row, species,
                                 None if events is None else pd.DataFrame(events))
    except Exception as err:  # a failing replicate is data, not a crash
        last = traceback.extract_tb(err.__traceback__)[-1] if err.__traceback__ else None
        where = f" ({Path(last.filename).name}:{last.lineno})" if last else ""
        message = f"{type(err).__name__}: {err}{where}".replace("\n", " ")
        row.update(completed=None, **{"yield": None}, possible=None, completion_time_s=None,
                   sim_time_s=None,
                   status="error", error=message)
        result = ReplicateResult(row, pd.DataFrame(columns=list(SPECIES_COLUMNS)),
                                 None)
    row["wall_time_s"] = time.perf_counter() - start
    return result
