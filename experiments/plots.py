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
                time: str = "time_s") -> pd.DataFrame:
    """Mean, sd, quantiles and n of ``value`` per group and time.

    Replicates whose samples end early (a run that stopped once complete)
    are carried forward at their last value, so every replicate counts at
    every time of the group.
    """
    keys = [*by]
    frames = []
    groups = curves.groupby(keys) if keys else [((), curves)]
    for key, group in groups:
        wide = group.pivot_table(index=time, columns="run", values=value, aggfunc="last")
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
         time: str = "time_s", scale: float = 1.0, quantiles: bool = True) -> None:
    """Draw a mean line, an sd band and (dashed) the 5-95% quantiles."""
    t = stats[time].to_numpy() * scale
    mean, sd = stats["mean"].to_numpy(), stats["sd"].to_numpy()
    (line,) = ax.plot(t, mean, color=color, label=f"{label} (mean)", lw=1.8)
    ax.fill_between(t, mean - sd, mean + sd, color=line.get_color(), alpha=0.2,
                    label=f"{label} (± 1 sd)")
    if quantiles and "q05" in stats:
        ax.plot(t, stats["q05"], color=line.get_color(), ls=":", lw=1)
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
                title: str, group: str | None = None, logx: bool = False) -> Path:
    """Mean ± sd (error bars) and the 5-95% range (shaded) of a metric against ``x``."""
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    groups = summary.groupby(group) if group else [("all", summary)]
    for key, g in groups:
        g = g.sort_values(x)
        label = f"{group} = {key}" if group else "mean ± sd"
        bars = ax.errorbar(g[x], g["mean"], yerr=g["sd"].fillna(0.0), marker="o", capsize=3,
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


def plot_event_timeline(events: pd.DataFrame, path: Path, *, title: str) -> Path:
    """Event timeline: one row per robot and per piece, a marker per event kind."""
    fig, ax = plt.subplots(figsize=(9, 4.8))
    ev = events.copy()
    labels: list[str] = []
    rows: dict[str, int] = {}

    def row_of(kind: str, idx) -> int | None:
        if idx is None or (isinstance(idx, float) and np.isnan(idx)) or idx == "":
            return None
        name = f"{kind} {int(float(idx))}"
        if name not in rows:
            rows[name] = len(rows)
            labels.append(name)
        return rows[name]

    for kind, (color, marker) in TIMELINE_KINDS.items():
        sel = ev[ev["kind"] == kind]
        if sel.empty:
            continue
        ys, ts = [], []
        for _, e in sel.iterrows():
            if kind == "piece_state":
                y = row_of("piece", e.get("piece"))
            else:
                y = row_of("robot", e.get("robot"))
            if y is None:
                y = row_of("piece", e.get("piece"))
            if y is not None:
                ys.append(y)
                ts.append(float(e["time_s"]))
        ax.scatter(ts, ys, c=color, marker=marker, s=40 if marker != "|" else 25, label=kind)
    for _, e in ev[ev["kind"] == "bond"].iterrows():
        ax.axvline(float(e["time_s"]), color="tab:red", alpha=0.25, lw=0.8)
        product = e.get("product", "")
        ax.annotate(f"{e.get('reactants', '')}→{product}", (float(e["time_s"]), len(rows) - 0.5),
                    fontsize=7, rotation=90, va="top", ha="right", color="tab:red")
    ax.set_yticks(range(len(labels)), labels, fontsize=7)
    ax.set_xlabel("simulated time (s)")
    ax.set_ylabel("agent")
    ax.set_title(title)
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
