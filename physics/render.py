"""Top-down pictures: the world from its cached poses, and the puzzle's pieces and products."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon

from physics.puzzle import PIECE_SIZE, Puzzle, face_frame, report_puzzle
from physics.robot import BAR_LENGTH, BODY_RADIUS

if TYPE_CHECKING:
    from physics.world import World

PIECE_COLOURS = {"1": "#e41a1c", "2": "#377eb8", "3": "#4daf4a", "4": "#984ea3"}
"""Fill colour per piece type of the report's puzzle."""

_CYCLE = ("#e41a1c", "#377eb8", "#4daf4a", "#984ea3", "#ff7f00", "#a65628", "#f781bf", "#999999")


def piece_colour(piece_type: str, puzzle: Puzzle) -> str:
    """Fill colour of a base type: the report's, else a cycle in plan order."""
    if piece_type in PIECE_COLOURS and puzzle.plan.base_species == ("1", "2", "3", "4"):
        return PIECE_COLOURS[piece_type]
    return _CYCLE[puzzle.plan.base_species.index(piece_type) % len(_CYCLE)]


def _rot(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s], [s, c]])


def draw_piece(ax: Axes, piece_type: str, pose: np.ndarray, labels: bool = False,
               armed: str | None = None, puzzle: Puzzle | None = None) -> None:  # fmt: skip
    """Draw one square piece with its top magnet and side magnets.

    Args:
        ax: matplotlib axes.
        piece_type: "1".."4".
        pose: (x, y, yaw).
        labels: write the type and face names.
        armed: the armed face, drawn in black.
        puzzle: whose faces to draw (default: the report's).
    """
    puzzle = puzzle if puzzle is not None else report_puzzle()
    h = PIECE_SIZE / 2
    rot = _rot(pose[2])
    corners = np.array([[-h, -h], [h, -h], [h, h], [-h, h]]) @ rot.T + pose[:2]
    ax.add_patch(Polygon(corners, closed=True, fc=piece_colour(piece_type, puzzle), ec="k", lw=0.6))
    ax.add_patch(Circle(tuple(pose[:2]), PIECE_SIZE * 0.12, fc="#dddddd", ec="k", lw=0.5))
    for face in puzzle.faces[piece_type]:
        pos, axis = face_frame(face)
        mid = rot @ (pos - axis * PIECE_SIZE * 0.06) + pose[:2]
        tang = rot @ np.array([-axis[1], axis[0]]) * PIECE_SIZE * 0.18
        colour = "k" if face == armed else "#f0c000"
        ax.plot(*np.stack([mid - tang, mid + tang]).T, color=colour, lw=3, solid_capstyle="butt")
        if labels:
            lp = rot @ (pos - axis * PIECE_SIZE * 0.25) + pose[:2]
            ax.text(*lp, face, ha="center", va="center", fontsize=7)
    if labels:
        ax.text(pose[0], pose[1] - PIECE_SIZE * 0.3, piece_type, ha="center", va="center",
                fontsize=8, color="w", weight="bold")  # fmt: skip


def draw_robot(ax: Axes, pose: np.ndarray, locked: bool = False) -> None:
    """Draw a Khepera III disc with its heading and its bar (thick when locked)."""
    ax.add_patch(Circle(tuple(pose[:2]), BODY_RADIUS, fc="#bbbbbb", ec="k", lw=0.6, alpha=0.8))
    d = np.array([math.cos(pose[2]), math.sin(pose[2])])
    ax.plot(*np.stack([pose[:2], pose[:2] + d * BAR_LENGTH]).T, color="k", lw=2.5 if locked else 1)
    ax.add_patch(Circle(tuple(pose[:2] + d * BAR_LENGTH), 0.008, fc="k"))


def _figure(size_px: int, aspect: float = 1.0) -> tuple[Figure, Axes]:
    dpi = 100
    fig = Figure(figsize=(size_px / dpi, size_px / dpi / aspect), dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_aspect("equal")
    ax.axis("off")
    return fig, ax


def _finish(fig: Figure, path: str | Path | None) -> np.ndarray:
    fig.canvas.draw()
    rgb = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    if path is not None:
        fig.savefig(path)
    return rgb


def render_world(world: World, path: str | Path | None = None, size_px: int = 600) -> np.ndarray:
    """A top-down RGB image of a world, shape (size_px, size_px, 3); saved if ``path``."""
    fig, ax = _figure(size_px)
    corners = world.arena.corners
    ax.add_patch(Polygon(corners, closed=True, fc="#fafaf5", ec="#444444", lw=3))
    for q, pose in enumerate(world.piece_poses()):
        draw_piece(ax, world.piece_type(q), pose, armed=world.outward_face(q), puzzle=world.puzzle)
    for r, pose in enumerate(world.robot_poses()):
        draw_robot(ax, pose, world.bar_magnet_locked(r))
    lim = world.arena.circumradius * 1.05
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    return _finish(fig, path)


def render_puzzle_images(out_dir: str | Path, puzzle: Puzzle | None = None) -> list[Path]:
    """Write piece_<type>.png for each base type, product_<species>.png for each
    product and ``puzzle.png`` (the first final) into ``out_dir``.

    Returns:
        The files written.
    """
    puzzle = puzzle if puzzle is not None else report_puzzle()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for t in puzzle.plan.base_species:
        fig, ax = _figure(200)
        draw_piece(ax, t, np.zeros(3), labels=True, puzzle=puzzle)
        ax.set_xlim(-0.04, 0.04)
        ax.set_ylim(-0.04, 0.04)
        written.append(out_dir / f"piece_{t}.png")
        _finish(fig, written[-1])
    products = [s for s in puzzle.plan.species if s not in puzzle.plan.base_species]
    for s in products:
        written.append(out_dir / f"product_{s}.png")
        _draw_species(puzzle, s, written[-1])
    written.append(out_dir / "puzzle.png")
    _draw_species(puzzle, puzzle.plan.finals[0], written[-1])
    return written


def _draw_species(puzzle: Puzzle, species: str, path: Path) -> None:
    parts = puzzle.layout(species)
    xs = [pose[0] for _, pose in parts]
    ys = [pose[1] for _, pose in parts]
    m = 0.035
    w, h = max(xs) - min(xs) + 2 * m, max(ys) - min(ys) + 2 * m
    fig, ax = _figure(int(2400 * w), aspect=w / h)
    for t, pose in parts:
        draw_piece(ax, t, pose, labels=True, puzzle=puzzle)
    ax.set_xlim(min(xs) - m, max(xs) + m)
    ax.set_ylim(min(ys) - m, max(ys) + m)
    _finish(fig, path)
