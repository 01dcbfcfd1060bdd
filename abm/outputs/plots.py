"""``yield.png``: species counts and yield over simulated time."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pandas as pd


def yield_figure(
    species: pd.DataFrame,
    finals: tuple[str, ...],
    possible: int,
    *,
    title: str = "",
):
    """Every species' count and the final yield against time, as a figure.

    Args:
        species: Long table ``time_s, species, count``.
        finals: Final species of the plan (their sum over ``possible`` is the yield).
        possible: Number of final assemblies the pieces allow.
        title: Figure title.

    Returns:
        The matplotlib figure (two panels: counts, yield).
    """
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True, constrained_layout=True)
    wide = species.pivot(index="time_s", columns="species", values="count")
    for s in species["species"].unique():
        ax1.step(wide.index, wide[s], where="post", label=f"species {s}")
    ax1.set_ylabel("assemblies (count)")
    ax1.legend(ncol=4, fontsize=8, loc="upper right")
    ax1.grid(alpha=0.3)
    done = wide[[f for f in finals if f in wide.columns]].sum(axis=1)
    frac = done / possible if possible > 0 else done * 0.0
    ax2.step(wide.index, frac, where="post", color="black")
    ax2.set_ylim(-0.02, 1.05)
    ax2.set_xlabel("simulated time (s)")
    ax2.set_ylabel("yield (complete / possible)")
    ax2.grid(alpha=0.3)
    if title:
        ax1.set_title(title)
    return fig


def plot_yield(
    species: pd.DataFrame,
    finals: tuple[str, ...],
    possible: int,
    path: Path,
    *,
    title: str = "",
) -> Path:
    """Write :func:`yield_figure` as a PNG (``yield.png``); returns the path."""
    fig = yield_figure(species, finals, possible, title=title)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return Path(path)
