"""Run outputs: species time series, event log and summary.

- ``species.csv``: ``time_s,species,count``, every plan species (free, carried
  or bonded, each assembly counted once) at every sampling instant and at the
  end;
- ``events.csv``: ``time_s,kind,robot,piece,from_state,to_state,reactants,product``
  with kinds ``robot_state``, ``piece_state``, ``lock``, ``unlock``, ``bond``
  (and ``fault``/``unbond`` from issue 5); empty fields where not applicable;
- ``summary.json``: the figures of the run;
- ``poses.csv`` (only when pose sampling is on, ``run --poses-every``):
  ``time_s,robot,x,y,yaw,state,carrying``, every robot at every pose
  sampling instant: position (m) and heading (rad, counter-clockwise from
  +x) from the physics, the controller's state (``BROKEN`` for a robot that
  broke down) and the species it carries (``0`` none).

Only ``wall_time_s`` and ``real_time_factor`` in ``summary.json`` depend on
the machine; the two CSV files are byte-identical for the same seed. Times are
written from the integer-millisecond clock with three decimals.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import pandas as pd

SPECIES_COLUMNS = ("time_s", "species", "count")
POSE_COLUMNS = ("time_s", "robot", "x", "y", "yaw", "state", "carrying")
EVENT_COLUMNS = (
    "time_s",
    "kind",
    "robot",
    "piece",
    "from_state",
    "to_state",
    "reactants",
    "product",
)


def ms_to_s(ms: int) -> str:
    """Integer milliseconds as a fixed three-decimal seconds string."""
    return f"{ms // 1000}.{ms % 1000:03d}"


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
        from_state: str = "",
        to_state: str = "",
        reactants: str = "",
        product: str = "",
    ) -> None:
        """Append one event row."""
        self.event_rows.append(
            (now_ms, kind, robot, piece, from_state, to_state, reactants, product)
        )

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

    # -- tables ------------------------------------------------------------
    def poses_table(self) -> pd.DataFrame:
        """Pose samples as a DataFrame with :data:`POSE_COLUMNS` (empty when not sampled)."""
        df = pd.DataFrame(self.pose_rows, columns=["time_ms", *POSE_COLUMNS[1:]])
        df.insert(0, "time_s", df.pop("time_ms") / 1000.0)
        df["robot"] = df["robot"].astype("int64")
        for c in ("x", "y", "yaw"):
            df[c] = df[c].astype(float)
        return df

    def species_table(self) -> pd.DataFrame:
        """Samples as a DataFrame ``time_s, species, count``."""
        df = pd.DataFrame(self.sample_rows, columns=["time_ms", "species", "count"])
        df.insert(0, "time_s", df.pop("time_ms") / 1000.0)
        return df

    def events_table(self) -> pd.DataFrame:
        """Events as a DataFrame with :data:`EVENT_COLUMNS`."""
        df = pd.DataFrame(self.event_rows, columns=["time_ms", *EVENT_COLUMNS[1:]])
        df.insert(0, "time_s", df.pop("time_ms") / 1000.0)
        for c in ("robot", "piece"):
            df[c] = df[c].astype("Int64")
        return df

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
        for ms, kind, r, p, fs, ts, re_, pr in self.event_rows:
            w.writerow(
                (ms_to_s(ms), kind, "" if r is None else r, "" if p is None else p, fs, ts, re_, pr)
            )
        return buf.getvalue()

    def poses_csv(self) -> str:
        """``poses.csv`` as text."""
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(POSE_COLUMNS)
        for ms, r, x, y, yaw, st, ca in self.pose_rows:
            w.writerow((ms_to_s(ms), r, f"{x:.5f}", f"{y:.5f}", f"{yaw:.4f}", st, ca))
        return buf.getvalue()

    def write(self, out_dir: Path, summary: dict) -> None:
        """Write ``species.csv``, ``events.csv``, ``summary.json`` (and ``poses.csv``
        when poses were sampled) into ``out_dir``."""
        out_dir = Path(out_dir)
        if self.poses_on:
            (out_dir / "poses.csv").write_text(self.poses_csv(), encoding="utf-8")
        (out_dir / "species.csv").write_text(self.species_csv(), encoding="utf-8")
        (out_dir / "events.csv").write_text(self.events_csv(), encoding="utf-8")
        (out_dir / "summary.json").write_text(
            json.dumps(summary, indent=2, sort_keys=True) + "\n", encoding="utf-8"
        )
