"""Figures of the experiments: yield curves with spread, metrics against a parameter.

Every figure has labelled axes with units and a legend, and shows spread
(an sd band and the 5-95% quantile range), not only means. The data helpers
turn a sweep's long tables into tidy per-time statistics first, so that the
same numbers land in the CSV files beside the figures.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from abm.outputs.palette import (
    EVENT_KIND_COLOURS,
    STRATEGY_COLOURS,
    event_kind_colour,
    robot_state_colours,
)

QUANTILES = (0.05, 0.25, 0.5, 0.75, 0.95)
DPI = 110
"""Resolution of the experiments' figures: 7.5 x 4.5 in is 825 x 495 px, so that a report
of some thirty figures stays under 3 MB."""


def yield_curves(species: pd.DataFrame, replicates: pd.DataFrame,
                 finals: Sequence[str] = ("8",)) -> pd.DataFrame:
    """Yield over time of every replicate.

    Args:
        species: Long table ``run, time_s, species, count``.
        replicates: Rows with ``run`` and ``possible``; other columns are kept.
        finals: Final species (their counts add up to the completed products).

    Returns:
        ``run, time_s, completed, yield`` plus the replicate columns.
    """
    fin = species[species["species"].isin(list(finals))]
    done = fin.groupby(["run", "time_s"], as_index=False)["count"].sum()
    done = done.rename(columns={"count": "completed_t"})
    keep = [c for c in replicates.columns if c not in ("completed", "yield")]
    out = done.merge(replicates[keep], on="run", how="left")
    possible = out["possible"].astype(float).replace(0.0, np.nan)
    out["yield_t"] = out["completed_t"] / possible
    return out.rename(columns={"completed_t": "completed", "yield_t": "yield"})


def curve_stats(curves: pd.DataFrame, by: Sequence[str] = (), value: str = "yield",
                time: str = "time_s", t_end: float | None = None) -> pd.DataFrame:
    """Mean, sd, quantiles and n of ``value`` per group and time.

    Replicates whose samples end early (a run that stopped once every puzzle
    was complete) are carried forward at their last value, up to ``t_end``
    when given, so every replicate counts at every time of the group.
    """
    keys = [*by]
    frames = []
    groups = curves.groupby(keys) if keys else [((), curves)]
    for key, group in groups:
        wide = group.pivot_table(index=time, columns="run", values=value, aggfunc="last")
        if t_end is not None and wide.index.max() < t_end:
            wide.loc[float(t_end)] = np.nan
        wide = wide.sort_index().ffill()
        stats = pd.DataFrame({time: wide.index, "mean": wide.mean(axis=1).to_numpy(),
                              "sd": wide.std(axis=1, ddof=1).fillna(0.0).to_numpy(),
                              "n": wide.notna().sum(axis=1).to_numpy()})
        for q in QUANTILES:
            stats[f"q{int(q * 100):02d}"] = wide.quantile(q, axis=1).to_numpy()
        key = key if isinstance(key, tuple) else (key,)
        for name, val in zip(keys, key, strict=True):
            stats.insert(0, name, val)
        frames.append(stats)
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def band(ax: plt.Axes, stats: pd.DataFrame, label: str, color: str | None = None,
         time: str = "time_s", scale: float = 1.0, quantiles: bool = True,
         clip: tuple[float, float] | None = (0.0, 1.0)) -> None:
    """Draw a mean line, an sd band (clipped to ``clip``) and dotted 5-95% quantiles."""
    t = stats[time].to_numpy() * scale
    mean, sd = stats["mean"].to_numpy(), stats["sd"].to_numpy()
    low, high = mean - sd, mean + sd
    if clip is not None:
        low, high = np.clip(low, *clip), np.clip(high, *clip)
    (line,) = ax.plot(t, mean, color=color, label=f"{label} (mean)", lw=1.8)
    ax.fill_between(t, low, high, color=line.get_color(), alpha=0.2,
                    label=f"{label} (± 1 sd)")
    if quantiles and "q05" in stats:
        ax.plot(t, stats["q05"], color=line.get_color(), ls=":", lw=1)  # 5%
        ax.plot(t, stats["q95"], color=line.get_color(), ls=":", lw=1,
                label=f"{label} (5-95%)")


def plot_curves(curves: Mapping[str, pd.DataFrame], path: Path, *, title: str,
                ylabel: str = "yield (completed / possible)", time_unit: str = "min",
                quantiles: bool = True) -> Path:
    """One figure of several labelled curve statistics (from :func:`curve_stats`)."""
    scale = 1 / 60 if time_unit == "min" else 1.0
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    for label, stats in curves.items():
        band(ax, stats, label, color=label_colour(label), scale=scale, quantiles=quantiles)
    ax.set_xlabel(f"simulated time ({time_unit})")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2 if len(curves) > 2 else 1)
    return save(fig, path)


def label_colour(label: object) -> str | None:
    """The palette's colour for a strategy name (``abm/outputs/palette.py``), else None
    (matplotlib's colour cycle)."""
    return STRATEGY_COLOURS.get(str(label))


def metric_summary(table: pd.DataFrame, x: str, y: str,
                   group: str | None = None) -> pd.DataFrame:
    """Mean, sd, quantiles and n of column ``y`` per value of ``x`` (and ``group``)."""
    keys = [k for k in (group, x) if k]
    agg = table.groupby(keys)[y]
    out = pd.DataFrame({"mean": agg.mean(), "sd": agg.std(ddof=1), "n": agg.count()})
    for q in QUANTILES:
        out[f"q{int(q * 100):02d}"] = agg.quantile(q)
    return out.reset_index()


def plot_metric(summary: pd.DataFrame, x: str, path: Path, *, xlabel: str, ylabel: str,
                title: str, group: str | None = None, logx: bool = False,
                clip: tuple[float, float] | None = None) -> Path:
    """Mean ± sd (error bars, cut at ``clip``) and the 5-95% range (shaded) against ``x``."""
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    groups = summary.groupby(group) if group else [("all", summary)]
    for key, g in groups:
        g = g.sort_values(x)
        label = f"{group} = {key}" if group else "mean ± sd"
        sd = g["sd"].fillna(0.0).to_numpy()
        mean = g["mean"].to_numpy()
        yerr = (np.vstack([np.minimum(sd, mean - clip[0]), np.minimum(sd, clip[1] - mean)])
                if clip is not None else sd)
        bars = ax.errorbar(g[x], mean, yerr=np.clip(yerr, 0, None), marker="o", capsize=3,
                           label=label, color=label_colour(key))
        ax.fill_between(g[x], g["q05"], g["q95"], color=bars[0].get_color(), alpha=0.15,
                        label=f"{label}: 5-95%" if group else "5-95% of replicates")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    if logx:
        ax.set_xscale("log")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return save(fig, path)


TIMELINE_MARKERS = {"bond": "*", "unbond": "x", "lock": "^", "unlock": "v", "fault": "X",
                    "piece_state": "|"}
TIMELINE_KINDS = {kind: (EVENT_KIND_COLOURS[kind], marker)
                  for kind, marker in TIMELINE_MARKERS.items()}
"""Colour (the palette's) and marker of each event kind on the timeline (robot states are
drawn as bars)."""


def robot_state_spans(events: pd.DataFrame, t_end: float) -> pd.DataFrame:
    """Each robot's state over time: ``robot, state, start_s, end_s``.

    A robot is in its first event's ``from_state`` from 0 s, then in each
    event's ``to_state`` until its next event, the last until ``t_end``.
    """
    rows = []
    states = events[events["kind"] == "robot_state"]
    for robot, g in states.groupby(pd.to_numeric(states["robot"]), sort=True):
        times = g["time_s"].astype(float).to_list()
        names = [str(g["from_state"].iloc[0]), *map(str, g["to_state"])]
        edges = [0.0, *times, max(float(t_end), times[-1])]
        for name, a, b in zip(names, edges[:-1], edges[1:], strict=True):
            if b > a:
                rows.append((int(robot), name, a, b))
    return pd.DataFrame(rows, columns=["robot", "state", "start_s", "end_s"])


def _agent_rows(events: pd.DataFrame) -> dict[tuple[str, int], int]:
    """Row of every robot and piece: robots at the top, by id, then pieces."""
    def ids(column: str) -> list[int]:
        vals = pd.to_numeric(events.get(column, pd.Series(dtype=float)), errors="coerce")
        vals = vals.astype(float)  # nullable Int64 (read_events) -> NaN where empty
        return sorted({int(v) for v in vals.dropna()})

    agents = [("robot", i) for i in ids("robot")] + [("piece", i) for i in ids("piece")]
    return {agent: len(agents) - 1 - k for k, agent in enumerate(agents)}


def plot_event_timeline(events: pd.DataFrame, path: Path, *, title: str) -> Path:
    """Event timeline: one row per robot and per piece, a marker per event kind.

    Each robot's row is a bar coloured by its state over time (the palette's
    robot-state colours, as in the animation); piece state changes are ticks
    on the piece's row; magnet and fault events sit on the robot's
    row, or the piece's when no robot is named; each plan bond is a vertical
    line labelled with its reaction above the axes.
    """
    fig, ax = plt.subplots(figsize=(9, 4.8))
    rows = _agent_rows(events)
    t_end = float(events["time_s"].max()) if len(events) else 0.0
    spans = robot_state_spans(events, t_end)
    colours = robot_state_colours(spans["state"].unique()) if len(spans) else {}
    for state, colour in colours.items():
        sub = spans[spans["state"] == state]
        for i, (robot, g) in enumerate(sub.groupby("robot")):
            ax.broken_barh(list(zip(g["start_s"], g["end_s"] - g["start_s"], strict=True)),
                           (rows[("robot", int(robot))] - 0.3, 0.6), facecolors=colour,
                           edgecolors="none", label=state if i == 0 else None, zorder=1)
    robot = pd.to_numeric(events.get("robot"), errors="coerce").astype(float)
    piece = pd.to_numeric(events.get("piece"), errors="coerce").astype(float)
    for kind, (color, marker) in TIMELINE_KINDS.items():
        mask = (events["kind"] == kind).to_numpy()
        ys, ts = [], []
        for i in np.flatnonzero(mask):
            use_piece = kind == "piece_state" or np.isnan(robot.iloc[i])
            agent = ("piece", piece.iloc[i]) if use_piece else ("robot", robot.iloc[i])
            if np.isnan(agent[1]):
                continue
            ys.append(rows[(agent[0], int(agent[1]))])
            ts.append(float(events["time_s"].iloc[i]))
        if ts:
            ax.scatter(ts, ys, c=color, marker=marker, s=40 if marker != "|" else 25, label=kind)
    for _, e in events[events["kind"] == "bond"].iterrows():
        t = float(e["time_s"])
        ax.axvline(t, color=event_kind_colour("bond"), alpha=0.3, lw=0.8)
        ax.text(t, 1.01, f"{e.get('reactants', '')}→{e.get('product', '')}", fontsize=7,
                rotation=90, va="bottom", ha="center", color=event_kind_colour("bond"),
                transform=ax.get_xaxis_transform())
    order = sorted(rows, key=rows.get)
    ax.set_yticks([rows[a] for a in order], [f"{k} {i}" for k, i in order], fontsize=7)
    ax.set_xlabel("simulated time (s)")
    ax.set_ylabel("agent")
    ax.set_title(title, pad=36)
    ax.grid(alpha=0.2, axis="x")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    fig.tight_layout()
    return save(fig, path)


def save(fig: plt.Figure, path: Path) -> Path:
    """Save a figure as PNG (:data:`DPI`) and close it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI, bbox_inches="tight")
    plt.close(fig)
    return path
