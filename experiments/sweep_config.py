"""Sweep configs: a base job, a parameter grid, replicates and a root seed.

A sweep config is a TOML file::

    name = "planned-populations"   # optional, free text
    kind = "abm"                   # "abm" | "crn" | "python"
    replicates = 10                # per grid point, >= 1
    seed = 2026                    # root seed of numpy.random.SeedSequence
    events = false                 # also write events.parquet

    [base]                         # the job every replicate runs
    robots = 4
    puzzles = 1
    duration_s = 600

    [grid]                         # cartesian product, in the order written
    robots = [4, 8, 16]
    "faults.packet_loss" = [0.0, 0.1]

``base`` holds the keys of the job: for ``kind = "abm"`` those of
``abm.scenario.Scenario``; for ``kind = "crn"`` a reaction-network job (see
:mod:`experiments.replicate`); for ``kind = "python"`` a ``target =
"module:function"`` and free keyword arguments. A grid key names a base key;
a dotted key (``faults.packet_loss``) sets a key of a nested table.

Every problem raises :class:`experiments.errors.ConfigError` with a one-line
message that names the bad value and what is valid. Nothing is run or written
while loading.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from experiments.errors import ConfigError

KINDS = ("abm", "crn", "python")
TOP_KEYS = ("name", "kind", "replicates", "seed", "events", "base", "grid")
MAX_SEED = 2**63 - 1


@dataclass(frozen=True)
class SweepConfig:
    """A validated sweep: what to run, over which grid, how many times.

    Attributes:
        name: Free-text name of the sweep.
        kind: ``"abm"``, ``"crn"`` or ``"python"``.
        base: The base job (nested dict, TOML values).
        grid: Grid axes in file order: key -> tuple of values.
        replicates: Replicates per grid point (>= 1).
        seed: Root seed of the ``numpy.random.SeedSequence``.
        events: Whether replicates keep their event log (``events.parquet``).
        source: The file the config was read from (``None`` if built in code).
    """

    name: str
    kind: str
    base: dict[str, Any]
    grid: dict[str, tuple[Any, ...]]
    replicates: int
    seed: int
    events: bool = False
    source: Path | None = field(default=None, compare=False)

    @property
    def points(self) -> list[dict[str, Any]]:
        """Grid points in canonical order (cartesian product, last axis fastest)."""
        keys = list(self.grid)
        return [dict(zip(keys, values, strict=True))
                for values in itertools.product(*(self.grid[k] for k in keys))]

    @property
    def base_dir(self) -> Path:
        """The folder relative paths of the config resolve against: the config file's,
        else the working directory."""
        return self.source.parent if self.source is not None else Path.cwd()

    @property
    def n_runs(self) -> int:
        """Total number of replicates of the sweep."""
        return len(self.points) * self.replicates

    def job(self, point: Mapping[str, Any]) -> dict[str, Any]:
        """The base job with a grid point's values set (dotted keys nest)."""
        job = copy.deepcopy(self.base)
        for key, value in point.items():
            set_dotted(job, key, value)
        return job

    def seeds(self) -> list[int]:
        """Replicate seeds in canonical order (grid point, then replicate).

        Run ``i = point * replicates + replicate`` gets the first 63 bits of
        ``SeedSequence(seed, spawn_key=(i,))``, which is the ``i``-th child of
        ``SeedSequence(seed).spawn(n_runs)``; so a seed never depends on how
        many workers run the sweep, or in which order they finish.
        """
        return [int(np.random.SeedSequence(self.seed, spawn_key=(i,))
                    .generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))
                for i in range(self.n_runs)]

    def fingerprint(self) -> str:
        """A hash of everything that decides the results (not the file name)."""
        payload = json.dumps(self.to_dict(), sort_keys=True, default=str)
        return hashlib.sha256(payload.encode()).hexdigest()[:16]

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form of the config (for ``sweep.json``)."""
        return {"name": self.name, "kind": self.kind, "replicates": self.replicates,
                "seed": self.seed, "events": self.events, "base": self.base,
                "grid": {k: list(v) for k, v in self.grid.items()}}


def set_dotted(table: dict[str, Any], key: str, value: Any) -> None:
    """Set ``table["a"]["b"] = value`` for ``key = "a.b"``, creating tables."""
    *parents, leaf = key.split(".")
    node = table
    for part in parents:
        child = node.get(part)
        if child is None:
            child = node[part] = {}
        elif not isinstance(child, dict):
            raise ConfigError(f"grid key {key!r}: base key {part!r} is not a table")
        node = child
    node[leaf] = value


def _check_int(name: str, value: Any, low: int, high: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(f"{name} = {value!r}: must be an integer >= {low}")
    if value < low or (high is not None and value > high):
        bound = f"in [{low}, {high}]" if high is not None else f">= {low}"
        raise ConfigError(f"{name} = {value!r}: must be an integer {bound}")
    return value


INT64_MAX = 2**63 - 1
"""Grid integers are stored in int64 columns (``replicates.parquet``)."""


def _check_value(key: str, value: Any) -> None:
    if isinstance(value, float) and not math.isfinite(value):
        raise ConfigError(f"grid key {key!r}: value {value!r} is not finite; valid: a finite "
                          "number, a string or a bool")
    if isinstance(value, list | dict):
        raise ConfigError(f"grid key {key!r}: value {value!r} must be a number, string or bool")
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > INT64_MAX:
        raise ConfigError(f"grid key {key!r}: value {value!r} is beyond 64-bit integers; valid: "
                          f"an integer in [-{INT64_MAX}, {INT64_MAX}], or a float")


def _value_kind(value: Any) -> str:
    """The column type a grid value needs: bool, number (int and float share one), string."""
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, int | float):
        return "number"
    return "string"


def _check_axis(key: str, values: list) -> None:
    """One column type per axis, and no value twice (``3`` and ``3.0`` are one value)."""
    kinds = sorted({_value_kind(v) for v in values})
    if len(kinds) > 1:
        raise ConfigError(f"grid key {key!r} = {values!r} mixes {' and '.join(kinds)} values; "
                          "valid: values of one kind (numbers, strings or bools)")
    seen: list = []
    for v in values:
        if v in seen:  # one kind per axis (above), so == compares like with like
            raise ConfigError(f"grid key {key!r} repeats a value: {values!r} ({v!r}); valid: "
                              "each value once")
        seen.append(v)


def config_from_dict(data: Mapping[str, Any], source: Path | None = None) -> SweepConfig:
    """Validate a parsed TOML mapping into a :class:`SweepConfig`.

    Args:
        data: The TOML document as a mapping.
        source: Where it came from, for messages and relative paths.

    Returns:
        The validated config.

    Raises:
        ConfigError: On unknown keys, an empty grid axis, replicates < 1, a
            bad seed or kind, or grid values that are not scalars.
    """
    where = f"{source}: " if source is not None else ""
    unknown = sorted(set(data) - set(TOP_KEYS))
    if unknown:
        raise ConfigError(f"{where}unknown sweep key {unknown[0]!r}; valid: {', '.join(TOP_KEYS)}")
    kind = data.get("kind", "abm")
    if kind not in KINDS:
        raise ConfigError(f"{where}kind = {kind!r}: must be one of {', '.join(KINDS)}")
    try:
        replicates = _check_int("replicates", data.get("replicates", 1), 1)
        seed = _check_int("seed", data.get("seed", 0), 0, MAX_SEED)
    except ConfigError as err:
        raise ConfigError(f"{where}{err}") from None
    events = data.get("events", False)
    if not isinstance(events, bool):
        raise ConfigError(f"{where}events = {events!r}: must be true or false")
    name = data.get("name", source.stem if source is not None else "sweep")
    if not isinstance(name, str):
        raise ConfigError(f"{where}name = {name!r}: must be a string")
    base = data.get("base", {})
    if not isinstance(base, dict):
        raise ConfigError(f"{where}base must be a table, got {type(base).__name__}")
    grid_raw = data.get("grid", {})
    if not isinstance(grid_raw, dict):
        raise ConfigError(f"{where}grid must be a table of lists, got {type(grid_raw).__name__}")
    grid: dict[str, tuple[Any, ...]] = {}
    for key, values in grid_raw.items():
        if not isinstance(values, list):
            raise ConfigError(f"{where}grid key {key!r} = {values!r}: must be a list of values")
        if not values:
            raise ConfigError(f"{where}grid key {key!r} is empty: give at least one value")
        for value in values:
            try:
                _check_value(key, value)
            except ConfigError as err:
                raise ConfigError(f"{where}{err}") from None
        try:
            _check_axis(key, values)
        except ConfigError as err:
            raise ConfigError(f"{where}{err}") from None
        grid[key] = tuple(values)
    if "grid" in data and not grid:
        raise ConfigError(f"{where}grid is empty: give at least one key with values, "
                          "or leave the table out for a single point")
    return SweepConfig(name=name, kind=kind, base=copy.deepcopy(base), grid=grid,
                       replicates=replicates, seed=seed, events=events, source=source)


def load_sweep_config(path: str | Path) -> SweepConfig:
    """Read and validate a sweep config TOML file.

    Args:
        path: The TOML file.

    Returns:
        The validated config; the job-level keys are checked by
        :func:`experiments.replicate.validate_jobs`.

    Raises:
        ConfigError: If the file is missing, unparsable or invalid.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"sweep config {str(path)!r} does not exist") from None
    except (OSError, UnicodeDecodeError) as err:
        raise ConfigError(f"sweep config {str(path)!r} cannot be read: {err}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"sweep config {str(path)!r} is not valid TOML: {err}") from None
    return config_from_dict(data, source=path.resolve())
