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

QUANTILES = (0.05, 0.25, 0.5, 0.75, 0.95)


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
        band(ax, stats, label, scale=scale, quantiles=quantiles)
    ax.set_xlabel(f"simulated time ({time_unit})")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2 if len(curves) > 2 else 1)
    return save(fig, path)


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
                           label=label)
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


TIMELINE_KINDS = {"bond": ("tab:red", "*"), "unbond": ("tab:purple", "x"),
                  "lock": ("tab:green", "^"), "unlock": ("tab:olive", "v"),
                  "fault": ("black", "X"), "robot_state": ("tab:blue", "|"),
                  "piece_state": ("tab:orange", "|")}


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

    State changes are ticks on the agent's row (robots' for ``robot_state``,
    pieces' for ``piece_state``); magnet and fault events sit on the robot's
    row, or the piece's when no robot is named; each plan bond is a vertical
    line labelled with its reaction above the axes.
    """
    fig, ax = plt.subplots(figsize=(9, 4.8))
    rows = _agent_rows(events)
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
        ax.axvline(t, color="tab:red", alpha=0.3, lw=0.8)
        ax.text(t, 1.01, f"{e.get('reactants', '')}→{e.get('product', '')}", fontsize=7,
                rotation=90, va="bottom", ha="center", color="tab:red",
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
    """Save a figure as PNG (150 dpi) and close it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=150, bbox_inches="tight")
    plt.close(fig)
    return path
