"""Run outputs: species time series, event log and summary.

- ``species.csv``: ``time_s,species,count``, every plan species (free, carried
  or bonded, each assembly counted once) at every sampling instant and at the
  end;
- ``events.csv`` (and the same table as ``events.parquet``): one row per
  event, :data:`EVENT_COLUMNS`, each column with one meaning (below); empty
  fields where not applicable;
- ``summary.json``: the figures of the run (:mod:`abm.results`);
- ``poses.csv`` (only when pose sampling is on, ``run --poses-every``):
  :data:`POSE_COLUMNS`, every robot at every pose sampling instant:
  position (m) and heading (rad, counter-clockwise from +x) from the
  physics, the controller's state (``BROKEN`` for a robot that broke down)
  and the species its magnet holds (``0`` none).

Event columns:

============  ========  ====================================================
column        dtype     meaning
============  ========  ====================================================
time_s        float64   simulated time of the event (s, written with 3 decimals)
kind          str       ``robot_state``, ``piece_state``, ``lock``, ``unlock``,
                        ``bond``, ``unbond``, ``fault``, ``escape``
robot         Int64     the robot concerned
piece         Int64     the piece concerned (a bond's: its smallest piece)
other_piece   Int64     the second piece of a side-magnet lock or unlock
magnet        str       ``bar`` (robot's bar magnet) or ``side`` (piece to piece)
from_state    str       state before a ``robot_state``/``piece_state``/``fault``
to_state      str       state after it
reactants     str       the plan bond's two reactants, ``"1+2"``
product       str       the plan bond's product, ``"5"``
detail        str       what else the row says (faults: ``name`` or ``name:value``;
                        a robot's error check: its reason)
============  ========  ====================================================

Which kinds fill which columns:

- ``lock``/``unlock`` of a bar: ``robot``, ``piece``, ``magnet = bar``; of a
  side magnet: ``piece``, ``other_piece``, ``magnet = side``;
- ``bond``/``unbond``: ``piece``, ``reactants``, ``product``. Both name the
  plan bond ``reactants -> product``: a bond forms the product, an unbond
  splits it back into the reactants;
- ``robot_state``/``piece_state``: ``robot`` or ``piece``, ``from_state``,
  ``to_state``; a robot's transition made by one of the report's error
  checks has ``detail``: ``timeout``, ``silence``, ``claimed`` (another robot
  claimed the piece), ``partner_left`` (the pairing handshake),
  ``piece_lost`` (the load came off) or ``put_down`` (the put-down timeout)
  (``abm.controllers.states.FAILURE_REASONS``; after a back-up the reason is
  on the transition the back-up ends in);
- ``fault``: ``robot`` and/or ``piece``, ``detail`` (``breakdown:7`` with
  ``to_state = BROKEN``; ``magnet_bar:7`` with ``magnet = bar``;
  ``magnet_side:7->5+6`` with ``magnet = side``; ``packets_lost:12``, the
  packets lost since the last such row; the settings ``packet_loss:0.1``,
  ``direction_noise:0.05`` and ``ir_noise:True`` once at the start);
  ``escape``: ``robot``, ``from_state``.

Integer columns are pandas' nullable ``Int64`` (an empty cell is ``<NA>``);
text columns (pandas' ``str`` dtype) hold ``""`` where not applicable. Read the files with
:func:`read_events`, which gives exactly these dtypes.

Only ``wall_time_s`` and ``real_time_factor`` in ``summary.json`` depend on
the machine; the data files are byte-identical for the same seed. Times are
written from the integer-millisecond clock with three decimals.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import pandas as pd

SPECIES_COLUMNS = ("time_s", "species", "count")
SPECIES_DTYPES = {"time_s": "float64", "species": "str", "count": "int64"}
"""Column dtypes of the species table (``species`` holds names such as ``"8"``)."""

EVENT_COLUMNS = (
    "time_s",
    "kind",
    "robot",
    "piece",
    "other_piece",
    "magnet",
    "from_state",
    "to_state",
    "reactants",
    "product",
    "detail",
)
EVENT_INT_COLUMNS = ("robot", "piece", "other_piece")
"""Integer columns of the event table: pandas nullable ``Int64``."""
EVENT_DTYPES = {
    c: "float64" if c == "time_s" else "Int64" if c in EVENT_INT_COLUMNS else "str"
    for c in EVENT_COLUMNS
}
"""Column dtypes of the event table as :func:`read_events` gives it."""

POSE_COLUMNS = ("time_s", "robot", "x", "y", "yaw", "state", "carrying")
"""Columns of the optional pose table (``poses.csv``, :meth:`Recorder.poses_table`):
one row per robot per pose-sampling instant (:meth:`Recorder.poses`)."""


def ms_to_s(ms: int) -> str:
    """Integer milliseconds as a fixed three-decimal seconds string."""
    return f"{ms // 1000}.{ms % 1000:03d}"


def _typed_events(df: pd.DataFrame) -> pd.DataFrame:
    """The event table with :data:`EVENT_DTYPES` (text columns ``""`` where empty)."""
    out = pd.DataFrame(index=df.index)
    for c in EVENT_COLUMNS:
        col = df[c]
        if c == "time_s":
            out[c] = col.astype("float64")
        elif c in EVENT_INT_COLUMNS:
            out[c] = pd.array(col.tolist(), dtype="Int64") if len(col) else col.astype("Int64")
        else:
            out[c] = col.fillna("").astype(str)
    return out.reset_index(drop=True)


def read_events(path: str | Path) -> pd.DataFrame:
    """Read ``events.csv`` or ``events.parquet`` with the documented dtypes.

    Args:
        path: The file, or a run folder (its ``events.csv``).

    Returns:
        A DataFrame with :data:`EVENT_COLUMNS` and :data:`EVENT_DTYPES`:
        ``time_s`` float64, ``robot``/``piece``/``other_piece`` nullable
        ``Int64``, the rest text (``""`` where not applicable).
    """
    path = Path(path)
    if path.is_dir():
        path = path / "events.csv"
    if path.suffix == ".parquet":
        df = pd.read_parquet(path)
    else:
        text = {c: str for c, t in EVENT_DTYPES.items() if t == "str"}
        df = pd.read_csv(
            path, dtype={**text, "time_s": "float64", **dict.fromkeys(EVENT_INT_COLUMNS, "Int64")},
            keep_default_na=False, na_values={c: [""] for c in EVENT_INT_COLUMNS},
        )  # fmt: skip
    return _typed_events(df)


def read_species(path: str | Path) -> pd.DataFrame:
    """Read ``species.csv`` (a file or a run folder) with :data:`SPECIES_DTYPES`."""
    path = Path(path)
    if path.is_dir():
        path = path / "species.csv"
    return pd.read_csv(path, dtype={"time_s": "float64", "species": str, "count": "int64"})


class Recorder:
    """Collects samples and events in memory (rows of strings and ints).

    Args:
        species: Plan species, in the order they are written.
    """

    def __init__(self, species: tuple[str, ...]) -> None:
        self.species = species
        self.sample_rows: list[tuple[int, str, int]] = []
        self.event_rows: list[tuple] = []
        self.last_sample_ms: int | None = None
        self.pose_rows: list[tuple[int, int, float, float, float, str, str]] = []
        """Optional ``(time_ms, robot, x, y, yaw, state, carrying)`` rows (:data:`POSE_COLUMNS`)."""
        self.last_pose_ms: int | None = None
        self.poses_on = False

    def sample(self, now_ms: int, counts: dict[str, int]) -> None:
        """Record the species counts at ``now_ms`` (once per instant)."""
        if self.last_sample_ms == now_ms:
            return
        self.last_sample_ms = now_ms
        for s in self.species:
            self.sample_rows.append((now_ms, s, int(counts.get(s, 0))))

    def event(
        self,
        now_ms: int,
        kind: str,
        robot: int | None = None,
        piece: int | None = None,
        other_piece: int | None = None,
        magnet: str = "",
        from_state: str = "",
        to_state: str = "",
        reactants: str = "",
        product: str = "",
        detail: str = "",
    ) -> None:
        """Append one event row (columns as in the module docstring)."""
        self.event_rows.append(
            (now_ms, kind, robot, piece, other_piece, magnet, from_state, to_state,
             reactants, product, detail)
        )  # fmt: skip

    # -- tables ------------------------------------------------------------
    def species_table(self) -> pd.DataFrame:
        """Samples as a DataFrame ``time_s, species, count`` (:data:`SPECIES_DTYPES`)."""
        df = pd.DataFrame(self.sample_rows, columns=["time_ms", "species", "count"])
        df.insert(0, "time_s", df.pop("time_ms") / 1000.0)
        return df.astype({"time_s": "float64", "count": "int64"})

    def events_table(self) -> pd.DataFrame:
        """Events as a DataFrame with :data:`EVENT_COLUMNS` and :data:`EVENT_DTYPES`."""
        df = pd.DataFrame(self.event_rows, columns=["time_ms", *EVENT_COLUMNS[1:]], dtype=object)
        df.insert(0, "time_s", df.pop("time_ms").astype("int64") / 1000.0)
        return _typed_events(df)

    def poses(self, now_ms: int, xyyaw, states, carrying) -> None:
        """Record every robot's pose, state and load at ``now_ms`` (once per instant).

        Args:
            now_ms: Simulated time (ms).
            xyyaw: Robot poses, shape ``(R, 3)``: x, y (m), yaw (rad).
            states: State name of each robot.
            carrying: Species each robot carries (``"0"`` none).
        """
        self.poses_on = True
        if self.last_pose_ms == now_ms:
            return
        self.last_pose_ms = now_ms
        rows = self.pose_rows
        for r, ((x, y, yaw), st, ca) in enumerate(
            zip(xyyaw.tolist(), states, carrying, strict=True)
        ):
            rows.append((now_ms, r, round(x, 5), round(y, 5), round(yaw, 4), st, ca))

    def poses_table(self) -> pd.DataFrame:
        """Pose samples as a DataFrame with :data:`POSE_COLUMNS` (empty when not sampled)."""
        df = pd.DataFrame(self.pose_rows, columns=["time_ms", *POSE_COLUMNS[1:]])
        df.insert(0, "time_s", df.pop("time_ms").astype("int64") / 1000.0)
        return df.astype({"robot": "int64", "x": "float64", "y": "float64", "yaw": "float64",
                          "state": str, "carrying": str})  # fmt: skip

    # -- files -------------------------------------------------------------
    def species_csv(self) -> str:
        """``species.csv`` as text."""
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(SPECIES_COLUMNS)
        for ms, s, n in self.sample_rows:
            w.writerow((ms_to_s(ms), s, n))
        return buf.getvalue()

    def events_csv(self) -> str:
        """``events.csv`` as text."""
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(EVENT_COLUMNS)
        for ms, kind, r, p, q, *text in self.event_rows:
            w.writerow((ms_to_s(ms), kind, *("" if v is None else v for v in (r, p, q)), *text))
        return buf.getvalue()

    def events_parquet(self, path: Path) -> None:
        """Write the event table as Parquet (same rows and dtypes as ``events.csv`` read back)."""
        self.events_table().to_parquet(path, index=False)

    def poses_csv(self) -> str:
        """``poses.csv`` as text (:data:`POSE_COLUMNS`)."""
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(POSE_COLUMNS)
        for ms, r, x, y, yaw, st, ca in self.pose_rows:
            w.writerow((ms_to_s(ms), r, f"{x:.5f}", f"{y:.5f}", f"{yaw:.4f}", st, ca))
        return buf.getvalue()

    def write(self, out_dir: Path, summary: dict) -> None:
        """Write ``species.csv``, ``events.csv``, ``events.parquet``, ``summary.json``
        (and ``poses.csv`` when the engine recorded poses)."""
        out_dir = Path(out_dir)
        (out_dir / "species.csv").write_text(self.species_csv(), encoding="utf-8")
        (out_dir / "events.csv").write_text(self.events_csv(), encoding="utf-8")
        self.events_parquet(out_dir / "events.parquet")
        if self.poses_on or self.pose_rows:
            (out_dir / "poses.csv").write_text(self.poses_csv(), encoding="utf-8")
        (out_dir / "summary.json").write_text(
            json.dumps(summary, indent=2, sort_keys=True) + "\n", encoding="utf-8"
        )
