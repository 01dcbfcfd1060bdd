"""``yield.png``: species counts and yield over simulated time, in the palette's colours."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pandas as pd

from abm.outputs.palette import species_colours


def yield_figure(
    species: pd.DataFrame,
    finals: tuple[str, ...],
    possible: int,
    *,
    title: str = "",
) -> plt.Figure:
    """The figure of :func:`plot_yield` (the caller saves and closes it).

    Each species' line has its palette colour (``abm/outputs/palette.py``),
    the same as in the animation and the puzzle pictures; the yield line has
    the final product's colour when the plan has one final.
    """
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True, constrained_layout=True)
    wide = species.pivot(index="time_s", columns="species", values="count")
    order = [str(s) for s in species["species"].unique()]
    colours = species_colours(order)
    for s in order:
        ax1.step(wide.index, wide[s], where="post", label=f"species {s}", color=colours[s])
    ax1.set_ylabel("assemblies (count)")
    ax1.legend(ncol=4, fontsize=8, loc="upper right")
    ax1.grid(alpha=0.3)
    done = wide[[f for f in finals if f in wide.columns]].sum(axis=1)
    frac = done / possible if possible > 0 else done * 0.0
    colour = colours.get(finals[0], "black") if len(finals) == 1 else "black"
    label = f"yield: species {finals[0]} / possible" if len(finals) == 1 else "yield"
    ax2.step(wide.index, frac, where="post", color=colour, label=label)
    ax2.set_ylim(-0.02, 1.05)
    ax2.set_xlabel("simulated time (s)")
    ax2.set_ylabel("yield (complete / possible)")
    ax2.legend(fontsize=8, loc="upper left")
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
    """Plot every species' count and the final yield against time.

    Args:
        species: Long table ``time_s, species, count`` (species in plan order).
        finals: Final species of the plan (their sum over ``possible`` is the yield).
        possible: Number of final assemblies the pieces allow.
        path: Output PNG path.
        title: Figure title.

    Returns:
        The path written.
    """
    fig = yield_figure(species, finals, possible, title=title)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return Path(path)
