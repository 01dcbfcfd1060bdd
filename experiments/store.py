"""The on-disk results of a sweep: atomic per-replicate parts and their consolidation.

Layout of a sweep's output folder::

    sweep.json            the config (plain data), its fingerprint, the digests of the
                          files it names (plan, network) and (abm) every plan its runs
                          use, inlined
    parts/r0000012/       one folder per finished replicate, renamed into place
        row.json          its row of replicates.parquet
        species.parquet   its long species table
        events.parquet    its event log (when the sweep asks for events)
    replicates.parquet    one row per replicate, sorted by run (= point, replicate)
    species.parquet       run, point, replicate, time_s, species, count
    events.parquet        run, point, replicate, <event columns> (when asked)

A replicate counts as finished exactly when its folder exists: the folder is
written under a temporary name and renamed with one ``os.rename``, so a kill
at any moment leaves either a whole part or none. Consolidated files are
written to a temporary name and moved with ``os.replace``.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import uuid
from pathlib import Path
from typing import Any

import pandas as pd

from experiments.errors import ConfigError
from experiments.replicate import SPECIES_COLUMNS, ReplicateResult
from experiments.sweep_config import SweepConfig

PART_RE = re.compile(r"^r(\d{7})$")
RESULT_COLUMNS = ("seed", "completed", "yield", "possible", "completion_time_s",
                  "sim_time_s", "wall_time_s", "status", "error")
KEY_COLUMNS = ("run", "point", "replicate")


INPUT_FILE_KEYS = ("plan", "network")
"""Job keys whose string values name files (plan files, network files) the runs read."""


def input_file_digests(config: SweepConfig) -> dict[str, str]:
    """SHA-256 of every file the config's jobs name (``plan``, ``network`` paths in
    ``[base]`` or the grid), by the value as written; relative paths are the config's.

    The fingerprint covers the config's text only: these digests let a rerun see that
    a file it names changed since the sweep ran. Values that are not files (the crn
    kind's ``network = "planned"``, inline tables) are skipped.
    """
    import hashlib

    base_dir = config.base_dir
    values = []
    for key in INPUT_FILE_KEYS:
        values.append(config.base.get(key))
        values.extend(config.grid.get(key, ()))
    out = {}
    for v in values:
        if not isinstance(v, str):
            continue
        path = Path(v) if Path(v).is_absolute() else base_dir / v
        if path.is_file():
            out[v] = hashlib.sha256(path.read_bytes()).hexdigest()
    return out


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


_ROW_TYPES = {
    **{c: ("an integer", _is_int) for c in (*KEY_COLUMNS, "seed")},
    **{c: ("an integer or null", lambda v: v is None or _is_int(v))
       for c in ("completed", "possible")},
    **{c: ("a number or null", lambda v: v is None or _is_number(v))
       for c in ("yield", "completion_time_s", "sim_time_s", "wall_time_s")},
    "error": ("a string or null", lambda v: v is None or isinstance(v, str)),
}
"""What each stored column of ``row.json`` must hold for the consolidated tables."""


def _row_type_problem(row: dict[str, Any]) -> str | None:
    """The first column of a stored row whose value the tables cannot hold, or None."""
    for column, (valid, ok) in _ROW_TYPES.items():
        if not ok(row.get(column)):
            return f"{column} = {row.get(column)!r} is not {valid}"
    return None


def part_name(run: int) -> str:
    """Folder name of run ``run`` under ``parts/``."""
    return f"r{run:07d}"


def _write_parquet(frame: pd.DataFrame, path: Path) -> None:
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex}.tmp")
    try:
        frame.to_parquet(tmp, index=False)
        os.replace(tmp, path)
    finally:  # interrupted (Ctrl-C, SIGTERM) or failed: no stray temporary file
        tmp.unlink(missing_ok=True)


def _write_json(data: Any, path: Path) -> None:
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex}.tmp")
    try:
        tmp.write_text(json.dumps(data, indent=2, sort_keys=True, default=str) + "\n",
                       encoding="utf-8")
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


class SweepStore:
    """Reads and writes one sweep's output folder.

    Args:
        out_dir: The output folder (created if missing).
        config: The sweep it holds.
    """

    def __init__(self, out_dir: str | Path, config: SweepConfig) -> None:
        self.out_dir = Path(out_dir)
        self.config = config
        self.parts = self.out_dir / "parts"

    def check(self) -> None:
        """Check, writing nothing, that the folder is new or holds this same sweep.

        Raises:
            ConfigError: If the folder holds a sweep of another config, or its
                ``sweep.json`` is unreadable.
        """
        meta_path = self.out_dir / "sweep.json"
        fingerprint = self.config.fingerprint()
        if not meta_path.exists():
            if self.parts.exists() and not self.parts.is_dir():
                raise ConfigError(f"{str(self.parts)!r} is not a folder; valid: an output "
                                  "folder of this sweep, or a new one")
            return
        try:
            meta = json.loads(meta_path.read_text(encoding="utf-8"))
            old = meta.get("fingerprint") if isinstance(meta, dict) else None
        except (OSError, ValueError) as err:
            raise ConfigError(f"{str(meta_path)!r} is unreadable ({type(err).__name__}); valid: "
                              "an output folder of this sweep, or a new one") from None
        if old != fingerprint:
            raise ConfigError(f"{str(self.out_dir)!r} holds a sweep of another config "
                              f"(fingerprint {old} != {fingerprint}); use a new output folder")
        recorded = meta.get("input_files") if isinstance(meta, dict) else None
        if isinstance(recorded, dict):  # sweeps of earlier versions record none
            now = input_file_digests(self.config)
            changed = sorted(k for k in set(recorded) | set(now) if recorded.get(k) != now.get(k))
            if changed:
                raise ConfigError(f"{str(self.out_dir)!r} holds this sweep run with another "
                                  f"content of {changed[0]!r} (a file the config names changed "
                                  "since); valid: a new output folder, or the file as it was")

    def open(self) -> None:
        """Create the folder, or check that it holds this same sweep.

        Raises:
            ConfigError: If the folder holds a sweep of another config.
        """
        self.check()
        meta_path = self.out_dir / "sweep.json"
        fingerprint = self.config.fingerprint()
        self.parts.mkdir(parents=True, exist_ok=True)
        if not meta_path.exists():
            meta = {"fingerprint": fingerprint, "config": self.config.to_dict(),
                    "source": str(self.config.source) if self.config.source else None,
                    "input_files": input_file_digests(self.config)}
            if self.config.kind == "abm":
                from experiments.abm_job import recorded_plans

                meta["plans"] = recorded_plans(self.config.base, self.config.grid,
                                               self.config.base_dir)
            _write_json(meta, meta_path)
        for stale in self.parts.glob(".tmp-*"):
            shutil.rmtree(stale, ignore_errors=True)
        for stale in self.out_dir.glob(".*.tmp"):  # of a consolidation killed outright
            stale.unlink(missing_ok=True)

    def part_problem(self, run: int) -> str | None:
        """Why the stored part of run ``run`` is unusable, or None if it is whole."""
        import pyarrow.parquet as pq

        folder = self.parts / part_name(run)
        try:
            row = json.loads((folder / "row.json").read_text(encoding="utf-8"))
        except FileNotFoundError:
            return "row.json is missing"
        except (OSError, ValueError) as err:
            return f"row.json is unreadable ({type(err).__name__})"
        if not isinstance(row, dict):
            return "row.json is not an object"
        missing = [c for c in (*KEY_COLUMNS, *RESULT_COLUMNS) if c not in row]
        if missing:
            return f"row.json lacks {missing[0]!r}"
        if row.get("run") != run or row.get("status") not in ("ok", "error"):
            return "row.json names another run or no valid status"
        wrong = _row_type_problem(row)
        if wrong is not None:
            return f"row.json: {wrong}"
        tables = ["species.parquet"]
        if self.config.events and row["status"] == "ok":
            tables.append("events.parquet")
        for name in tables:
            try:
                pq.read_metadata(folder / name)
            except FileNotFoundError:
                return f"{name} is missing"
            except Exception as err:  # pyarrow raises several types for a damaged file
                return f"{name} is unreadable ({type(err).__name__})"
        return None

    def remove_corrupted(self) -> list[str]:
        """Remove every damaged part (so it is computed again); return their names.

        A part is damaged when its ``row.json`` does not parse or lacks a
        column, or a Parquet file it should hold is missing or unreadable.
        """
        removed = []
        if not self.parts.is_dir():
            return removed
        for entry in sorted(self.parts.iterdir()):
            match = PART_RE.match(entry.name)
            if not match:
                continue
            problem = self.part_problem(int(match.group(1)))
            if problem is not None:
                shutil.rmtree(entry, ignore_errors=True)
                removed.append(f"{entry.name} ({problem})")
        return removed

    def finished(self, retry_errors: bool = False) -> set[int]:
        """Runs whose part exists (errors excluded when ``retry_errors``)."""
        done: set[int] = set()
        if not self.parts.is_dir():
            return done
        for entry in self.parts.iterdir():
            match = PART_RE.match(entry.name)
            if not match:
                continue
            run = int(match.group(1))
            if retry_errors and self.read_row(run).get("status") != "ok":
                shutil.rmtree(entry, ignore_errors=True)
                continue
            done.add(run)
        return done

    def read_row(self, run: int) -> dict[str, Any]:
        """The stored row of run ``run``."""
        path = self.parts / part_name(run) / "row.json"
        return json.loads(path.read_text(encoding="utf-8"))

    def write_part(self, result: ReplicateResult) -> None:
        """Write one finished replicate atomically (a no-op if it exists)."""
        run = int(result.row["run"])
        final = self.parts / part_name(run)
        if final.exists():
            return
        tmp = self.parts / f".tmp-{part_name(run)}-{os.getpid()}-{uuid.uuid4().hex[:8]}"
        tmp.mkdir()
        try:
            result.species.to_parquet(tmp / "species.parquet", index=False)
            if result.events is not None:
                result.events.to_parquet(tmp / "events.parquet", index=False)
            (tmp / "row.json").write_text(json.dumps(result.row, sort_keys=True) + "\n",
                                          encoding="utf-8")
            os.rename(tmp, final)
        except OSError:
            if not final.exists():
                raise
        finally:
            shutil.rmtree(tmp, ignore_errors=True)

    def consolidate(self) -> dict[str, Path]:
        """Write the consolidated Parquet files from every finished part.

        Returns:
            Name -> path of each file written.
        """
        runs = sorted(self.finished())
        param_cols = list(self.config.grid)
        rows = [self.read_row(run) for run in runs]
        columns = [*KEY_COLUMNS, *param_cols, *RESULT_COLUMNS]
        table = pd.DataFrame(rows, columns=columns)
        for col in KEY_COLUMNS:
            table[col] = table[col].astype("int64")
        table["seed"] = table["seed"].astype("int64")
        table["completed"] = table["completed"].astype("Int64")
        table["possible"] = table["possible"].astype("Int64")
        for col in ("yield", "completion_time_s", "sim_time_s", "wall_time_s"):
            table[col] = table[col].astype("float64")
        table["status"] = table["status"].astype(str)
        # one string column whether or not a replicate failed (all-null would be typeless)
        table["error"] = table["error"].astype("string")
        written = {"replicates": self.out_dir / "replicates.parquet"}
        _write_parquet(table, written["replicates"])
        written["species"] = self.out_dir / "species.parquet"
        _write_parquet(self._long("species.parquet", runs, SPECIES_COLUMNS), written["species"])
        if self.config.events:
            written["events"] = self.out_dir / "events.parquet"
            _write_parquet(self._long("events.parquet", runs, ()), written["events"])
        return written

    def _long(self, name: str, runs: list[int], columns: tuple[str, ...]) -> pd.DataFrame:
        frames = []
        per_run = {int(r["run"]): r for r in (self.read_row(run) for run in runs)}
        for run in runs:
            path = self.parts / part_name(run) / name
            if not path.exists():
                continue
            frame = pd.read_parquet(path)
            if frame.empty:
                continue
            row = per_run[run]
            frame.insert(0, "replicate", int(row["replicate"]))
            frame.insert(0, "point", int(row["point"]))
            frame.insert(0, "run", run)
            frames.append(frame)
        if not frames:
            return pd.DataFrame(columns=[*KEY_COLUMNS, *columns])
        return pd.concat(frames, ignore_index=True)
