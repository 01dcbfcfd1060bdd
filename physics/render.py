"""Top-down pictures and animation frames, drawn with matplotlib from a :class:`Scene`.

One renderer for every picture: the world pictures, the puzzle's pieces and
products (docs/img) and each frame of the run animation
(``abm/outputs/animation.py``). It takes a :class:`physics.scene.Scene`
(plain arrays), never the world, and its colours from
:mod:`physics.palette`. A frame shows:

- pieces filled in their type's colour, each assembly of two or more pieces
  on a halo in its species' colour, the bond between two pieces a black line;
- side magnets as short bars on the faces: off (grey), armed (gold) or locked
  (black); the top magnet as a dot, black while a bar holds it;
- robots as discs filled in their state's colour (under the pieces, so a
  held piece stays visible), the bar from the centre to its magnet (thick
  while it holds a piece), the bar magnet off, armed or
  locked;
- the arena's walls, a scale bar, the simulated time and (optionally) a
  legend panel of states, pieces, assemblies and magnets.

Drawing is by collections (one artist per kind of thing), so a frame of a
few hundred bodies draws in tens of milliseconds.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import EllipseCollection, LineCollection, PolyCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Polygon

from physics.palette import (
    ARENA_EDGE,
    ARENA_FILL,
    BOND_COLOUR,
    MAGNET_COLOURS,
    NO_STATE,
    ROBOT_EDGE,
    TOP_MAGNET_FREE,
    robot_state_colours,
    species_colours,
)
from physics.puzzle import PIECE_SIZE, Puzzle, face_frame, face_world, report_puzzle
from physics.robot import BAR_LENGTH, BODY_RADIUS
from physics.scene import Scene

HALO = 0.006
"""How far an assembly's halo reaches beyond its pieces (m)."""
MAGNET_LENGTH = 0.36 * PIECE_SIZE
"""Length of a side magnet's bar on a face (m)."""
TOP_MAGNET_RADIUS = 0.12 * PIECE_SIZE
"""Radius of the top magnet's dot (m)."""
BAR_MAGNET_RADIUS = 0.008
"""Radius of the bar magnet's dot at the bar's end (m)."""
BOND_REACH = 0.15
"""A bond's line reaches this fraction of a piece's side into each of its two pieces."""
DPI = 100
"""Pixels per inch of every figure (sizes are given in pixels)."""


def _rot(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s], [s, c]])


def _square(pose: np.ndarray, half: float) -> np.ndarray:
    corners = np.array([[-half, -half], [half, -half], [half, half], [-half, half]])
    return corners @ _rot(pose[2]).T + pose[:2]


def _pt_per_m(ax: Axes) -> float:
    """Points per metre along x of the axes (their limits must be set)."""
    fig = ax.figure
    width_pt = ax.get_position().width * fig.get_figwidth() * 72.0
    x0, x1 = ax.get_xlim()
    return width_pt / (x1 - x0)


def _width(k: float, metres: float, low: float, high: float) -> float:
    """A line width in points: ``metres`` wide at ``k`` points per metre, kept in [low, high]."""
    return min(max(low, metres * k), high)


def _magnet_segments(scene: Scene) -> tuple[list[np.ndarray], list[str]]:
    """Every side magnet's bar (on its face) and its colour: off, armed or locked."""
    locked = {(a, fa) for a, fa, _, _ in scene.side_links}
    locked |= {(b, fb) for _, _, b, fb in scene.side_links}
    segments, colours = [], []
    for q, (faces, pose) in enumerate(zip(scene.piece_faces, scene.piece_poses, strict=True)):
        rot = _rot(pose[2])
        for face in faces:
            pos, axis = face_frame(face)
            mid = rot @ (pos - axis * PIECE_SIZE * 0.06) + pose[:2]
            tang = rot @ np.array([-axis[1], axis[0]]) * (MAGNET_LENGTH / 2)
            segments.append(np.stack([mid - tang, mid + tang]))
            state = ("locked" if (q, face) in locked
                     else "armed" if scene.armed_faces[q] == face else "off")  # fmt: skip
            colours.append(MAGNET_COLOURS[state])
    return segments, colours


def draw_scene(ax: Axes, scene: Scene, *, species: Sequence[str] = (),
               labels: bool = False) -> list[Artist]:  # fmt: skip
    """Draw a scene's pieces, bonds, magnets and robots on axes whose limits are set.

    Args:
        ax: matplotlib axes (equal aspect, limits already set: widths scale with them).
        scene: what to draw.
        species: the plan's species in plan order (their colours; see
            :func:`physics.palette.species_colours`).
        labels: write each piece's type and face names (the puzzle pictures).

    Returns:
        The artists added (remove them to draw the next frame on the same axes).
    """
    colours = species_colours([*species, *scene.piece_types, *(scene.piece_species or ())])
    state_colours = robot_state_colours(scene.robot_states or ())
    k = _pt_per_m(ax)
    h = PIECE_SIZE / 2
    poses = np.asarray(scene.piece_poses, dtype=float).reshape(-1, 3)
    out: list[Artist] = []

    def add(collection) -> None:
        out.append(ax.add_collection(collection, autolim=False))

    if scene.piece_species is not None:
        halo = [q for q, s in enumerate(scene.piece_species) if s != scene.piece_types[q]]
        if halo:
            add(PolyCollection([_square(poses[q], h + HALO) for q in halo],
                               facecolors=[colours[scene.piece_species[q]] for q in halo],
                               edgecolors="none", zorder=1))  # fmt: skip
    if len(poses):
        add(PolyCollection([_square(pose, h) for pose in poses],
                           facecolors=[colours[t] for t in scene.piece_types],
                           edgecolors="k", linewidths=_width(k, 0.0015, 0.4, 1.2),
                           zorder=2))  # fmt: skip
        held = set(int(q) for q in np.asarray(scene.bar_piece) if q >= 0)
        top = [MAGNET_COLOURS["locked"] if q in held else TOP_MAGNET_FREE
               for q in range(len(poses))]
        d = 2 * TOP_MAGNET_RADIUS
        dots = np.full(len(poses), d)
        add(EllipseCollection(dots, dots, 0.0, units="xy", offsets=poses[:, :2],
                              offset_transform=ax.transData, facecolors=top, edgecolors="k",
                              linewidths=0.4, zorder=3))  # fmt: skip
        segments, mag = _magnet_segments(scene)
        if segments:
            add(LineCollection(segments, colors=mag, linewidths=_width(k, 0.005, 1.5, 6.0),
                               capstyle="butt", zorder=4))  # fmt: skip
    if scene.side_links:
        reach = BOND_REACH * PIECE_SIZE
        bonds = [np.stack([face_world(poses[a], fa)[0] - face_world(poses[a], fa)[1] * reach,
                           face_world(poses[b], fb)[0] - face_world(poses[b], fb)[1] * reach])
                 for a, fa, b, fb in scene.side_links]  # fmt: skip
        add(LineCollection(bonds, colors=BOND_COLOUR, linewidths=_width(k, 0.003, 1.0, 2.5),
                           zorder=5))  # fmt: skip
    robots = np.asarray(scene.robot_poses, dtype=float).reshape(-1, 3)
    if len(robots):
        states = scene.robot_states or ("",) * len(robots)
        fill = [state_colours.get(s, NO_STATE) for s in states]
        d = np.full(len(robots), 2 * BODY_RADIUS)
        add(EllipseCollection(d, d, 0.0, units="xy", offsets=robots[:, :2],
                              offset_transform=ax.transData, facecolors=fill,
                              edgecolors=ROBOT_EDGE, linewidths=_width(k, 0.002, 0.5, 1.5),
                              zorder=0.5))  # fmt: skip  # under the pieces: a held piece shows
        heading = np.stack([np.cos(robots[:, 2]), np.sin(robots[:, 2])], axis=1)
        tips = robots[:, :2] + heading * BAR_LENGTH
        holding = np.asarray(scene.bar_piece) >= 0
        bar_width = np.where(holding, _width(k, 0.008, 2.0, 5.0), _width(k, 0.003, 0.8, 2.0))
        add(LineCollection(np.stack([robots[:, :2], tips], axis=1), colors=ROBOT_EDGE,
                           linewidths=bar_width, zorder=7))  # fmt: skip
        state = np.where(holding, "locked", np.where(scene.bar_armed, "armed", "off"))
        d = np.full(len(robots), 2 * BAR_MAGNET_RADIUS)
        add(EllipseCollection(d, d, 0.0, units="xy", offsets=tips, offset_transform=ax.transData,
                              facecolors=[MAGNET_COLOURS[s] for s in state],
                              edgecolors=ROBOT_EDGE, linewidths=0.5, zorder=8))  # fmt: skip
    if labels:
        for t, faces, pose in zip(scene.piece_types, scene.piece_faces, poses, strict=True):
            rot = _rot(pose[2])
            corner = rot @ np.array([-0.3, -0.3]) * PIECE_SIZE + pose[:2]  # clear of face labels
            out.append(ax.text(*corner, t, ha="center", va="center", fontsize=8, color="w",
                               weight="bold", zorder=9))  # fmt: skip
            for face in faces:
                pos, axis = face_frame(face)
                lp = rot @ (pos - axis * PIECE_SIZE * 0.25) + pose[:2]
                out.append(ax.text(*lp, face, ha="center", va="center", fontsize=7, zorder=9))
    return out


def nice_length(span: float) -> float:
    """A round scale-bar length (1, 2 or 5 times a power of ten) of about a fifth of ``span``."""
    target = span / 5.0
    base = 10.0 ** math.floor(math.log10(target))
    return max(m * base for m in (1.0, 2.0, 5.0) if m * base <= target)


def draw_scale_bar(ax: Axes) -> list[Artist]:
    """A scale bar in the lower-left corner of the axes, labelled in m or cm."""
    x0, x1 = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    length = nice_length(x1 - x0)
    x, y = x0 + 0.04 * (x1 - x0), y0 + 0.04 * (y1 - y0)
    (bar,) = ax.plot([x, x + length], [y, y], color="k", lw=3, solid_capstyle="butt", zorder=10)
    text = f"{length:g} m" if length >= 0.1 else f"{length * 100:g} cm"
    label = ax.text(x + length / 2, y + 0.015 * (y1 - y0), text, ha="center", va="bottom",
                    fontsize=8, zorder=10)  # fmt: skip
    return [bar, label]


def legend_handles(species: Sequence[str], base: Sequence[str],
                   states: Sequence[str]) -> tuple[list[Artist], list[str], set[int]]:  # fmt: skip
    """Legend entries: robot states, piece types, assemblies, magnets and bonds.

    Args:
        species: every species of the plan, in plan order.
        base: the base piece types (the rest of ``species`` are assemblies).
        states: robot states to list.

    Returns:
        ``(handles, labels, header rows)``.
    """
    colours = species_colours([*species, *base])
    blank = Line2D([], [], ls="")
    handles: list[Artist] = []
    labels: list[str] = []
    headers: set[int] = set()

    def header(text: str) -> None:
        headers.add(len(labels))
        handles.append(blank)
        labels.append(text)

    if states:
        header("robot state")
        for s, c in robot_state_colours(states).items():
            handles.append(Line2D([], [], ls="", marker="o", ms=8, mfc=c, mec=ROBOT_EDGE))
            labels.append(s)
    header("piece type")
    for t in base:
        handles.append(Line2D([], [], ls="", marker="s", ms=7, mfc=colours[t], mec="k"))
        labels.append(f"piece {t}")
    products = [s for s in species if s not in base]
    if products:
        header("assembly (halo)")
        for s in products:
            handles.append(Line2D([], [], ls="", marker="s", ms=7, mfc="white",
                                  mec=colours[s], mew=2.5))  # fmt: skip
            labels.append(f"species {s}")
    header("magnets, bar, bond")
    for state in ("off", "armed", "locked"):
        handles.append(Line2D([], [], color=MAGNET_COLOURS[state], lw=4, solid_capstyle="butt"))
        labels.append(f"magnet {state}")
    handles.append(Line2D([], [], color=ROBOT_EDGE, lw=1))
    labels.append("bar")
    handles.append(Line2D([], [], color=ROBOT_EDGE, lw=3))
    labels.append("bar holding a piece")
    handles.append(Line2D([], [], color=BOND_COLOUR, lw=1.5))
    labels.append("bond between pieces")
    return handles, labels, headers


def draw_legend(ax: Axes, species: Sequence[str], base: Sequence[str],
                states: Sequence[str]) -> Artist:  # fmt: skip
    """The legend panel (see :func:`legend_handles`) on its own axes."""
    ax.axis("off")
    handles, labels, headers = legend_handles(species, base, states)
    leg = ax.legend(handles, labels, loc="upper left", frameon=False, fontsize=6.5,
                    handlelength=1.6, borderaxespad=0.2, labelspacing=0.45)  # fmt: skip
    for i, text in enumerate(leg.get_texts()):
        if i in headers:
            text.set_weight("bold")
    return leg


def legend_image(width_px: int, height_px: int, species: Sequence[str], base: Sequence[str],
                 states: Sequence[str]) -> np.ndarray:  # fmt: skip
    """The legend panel drawn once, as an RGB array of shape (height_px, width_px, 3)."""
    fig = Figure(figsize=(width_px / DPI, height_px / DPI), dpi=DPI, facecolor="white")
    FigureCanvasAgg(fig)
    draw_legend(fig.add_axes((0, 0, 1, 1)), species, base, states)
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()


def scene_figure(corners: np.ndarray, size_px: int = 600, *, legend: bool = False,
                 species: Sequence[str] = (), base: Sequence[str] = (),
                 states: Sequence[str] = (), raster_legend: bool = False,
                 view: tuple[float, float, float] | None = None,
                 ) -> tuple[Figure, Axes]:  # fmt: skip
    """A figure with the arena, its scale bar and (optionally) the legend panel.

    Args:
        corners: the arena's corners, shape (K, 2).
        size_px: side of the square arena panel in pixels (the legend adds 45 %).
        legend: add the legend panel on the right.
        species, base, states: what the legend lists (see :func:`legend_handles`).
        raster_legend: draw the legend once into an image and show that (the
            animation: a legend of some thirty texts would otherwise be laid
            out again for every frame, most of a frame's drawing time).
        view: ``(x, y, half width)`` of a close-up in metres (default: the
            whole arena).

    Returns:
        ``(figure, arena axes)``; draw frames with :func:`draw_scene`.
    """
    width = size_px + (int(0.45 * size_px) // 2 * 2 if legend else 0)
    fig = Figure(figsize=(width / DPI, size_px / DPI), dpi=DPI, facecolor="white")
    FigureCanvasAgg(fig)
    frac = size_px / width
    ax = fig.add_axes((0, 0, frac, 1))
    ax.set_aspect("equal")
    ax.axis("off")
    corners = np.asarray(corners, dtype=float)
    lim = float(np.hypot(*corners.T).max()) * 1.04
    cx, cy, half = view if view is not None else (0.0, 0.0, lim)
    ax.add_patch(Polygon(corners, closed=True, fc=ARENA_FILL, ec=ARENA_EDGE, lw=3, zorder=0))
    ax.set_xlim(cx - half, cx + half)
    ax.set_ylim(cy - half, cy + half)
    draw_scale_bar(ax)
    if legend:
        if raster_legend:  # pixels placed as they are: no resampling per frame
            fig.figimage(legend_image(width - size_px, size_px, species, base, states),
                         xo=size_px, yo=0, origin="upper")  # fmt: skip
        else:
            draw_legend(fig.add_axes((frac, 0, 1 - frac, 1)), species, base, states)
    return fig, ax


def time_label(ax: Axes) -> Artist:
    """The simulated-time text in the top-left corner (set its text per frame)."""
    return ax.text(0.02, 0.98, "", transform=ax.transAxes, ha="left", va="top", fontsize=10,
                   family="monospace", zorder=10)  # fmt: skip


def format_time(time_s: float) -> str:
    """``t = 12.3 s`` (under 100 s) or ``t = 3 min 05 s``."""
    if time_s < 100:
        return f"t = {time_s:5.1f} s"
    m, s = divmod(round(time_s), 60)
    return f"t = {m} min {s:02d} s"


def _finish(fig: Figure, path: str | Path | None) -> np.ndarray:
    fig.canvas.draw()
    rgb = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    if path is not None:
        fig.savefig(path)
    return rgb


def render_scene(scene: Scene, path: str | Path | None = None, size_px: int = 600, *,
                 legend: bool = False, species: Sequence[str] = (),
                 base: Sequence[str] = ("1", "2", "3", "4"),
                 states: Sequence[str] = (),
                 view: tuple[float, float, float] | None = None) -> np.ndarray:  # fmt: skip
    """A top-down RGB image of a scene, shape (size_px, width, 3); saved if ``path``.

    Args:
        scene: what to draw (e.g. ``world.scene()``).
        path: PNG to write, or None.
        size_px: side of the arena panel in pixels.
        legend: add the legend panel (the image is then 45 % wider).
        species: the plan's species (colours and the legend's assemblies).
        base: the base piece types (the legend's pieces).
        states: robot states for the legend.
        view: ``(x, y, half width)`` of a close-up in metres (default: the arena).
    """
    fig, ax = scene_figure(scene.arena_corners, size_px, legend=legend, species=species,
                           base=base, states=states, view=view)  # fmt: skip
    draw_scene(ax, scene, species=species)
    if scene.time_s is not None:
        time_label(ax).set_text(format_time(scene.time_s))
    return _finish(fig, path)


def product_scene(species: str, puzzle: Puzzle | None = None) -> Scene:
    """A species laid out in its own frame (``Puzzle.layout``), every bond locked.

    Two pieces are bonded where a side magnet of one sits on a side magnet of
    the other with opposed axes.
    """
    puzzle = puzzle if puzzle is not None else report_puzzle()
    parts = puzzle.layout(species)
    faces = [puzzle.faces[t] for t, _ in parts]
    ends = [[(f, *face_world(pose, f)) for f in fs] for (_, pose), fs in zip(parts, faces,
                                                                              strict=True)]
    links = []
    for a in range(len(parts)):
        for b in range(a + 1, len(parts)):
            for fa, pa, xa in ends[a]:
                for fb, pb, xb in ends[b]:
                    if np.hypot(*(pa - pb)) < 1e-6 and float(xa @ xb) < -0.99:
                        links.append((a, fa, b, fb))
    n = len(parts)
    return Scene(
        arena_corners=np.zeros((0, 2)),
        robot_poses=np.zeros((0, 3)),
        bar_armed=np.zeros(0, dtype=bool),
        bar_piece=np.zeros(0, dtype=np.int64),
        piece_types=tuple(t for t, _ in parts),
        piece_poses=np.array([pose for _, pose in parts]).reshape(-1, 3),
        armed_faces=(None,) * n,
        piece_faces=tuple(faces),
        side_links=tuple(links),
        piece_species=(species,) * n,
    )


def _piece_figure(width_px: int, height_px: int) -> tuple[Figure, Axes]:
    fig = Figure(figsize=(width_px / DPI, height_px / DPI), dpi=DPI)
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_aspect("equal")
    ax.axis("off")
    return fig, ax


def render_species(species: str, path: str | Path, puzzle: Puzzle | None = None) -> Path:
    """Write one species' picture (a piece, or a product on its halo) to ``path``."""
    puzzle = puzzle if puzzle is not None else report_puzzle()
    scene = product_scene(species, puzzle)
    xs, ys = scene.piece_poses[:, 0], scene.piece_poses[:, 1]
    m = 0.04 if len(xs) == 1 else 0.035
    w, h = float(np.ptp(xs)) + 2 * m, float(np.ptp(ys)) + 2 * m
    fig, ax = _piece_figure(round(2400 * w), round(2400 * h))
    ax.set_xlim(xs.min() - m, xs.max() + m)
    ax.set_ylim(ys.min() - m, ys.max() + m)
    draw_scene(ax, scene, species=puzzle.plan.species, labels=True)
    _finish(fig, path)
    return Path(path)


def render_puzzle_images(out_dir: str | Path, puzzle: Puzzle | None = None) -> list[Path]:
    """Write piece_<type>.png for each base type, product_<species>.png for each
    product and ``puzzle.png`` (the first final) into ``out_dir``.

    Pieces are drawn in their type's colour, products on a halo in the
    product's colour, exactly as in the animation.

    Returns:
        The files written.
    """
    puzzle = puzzle if puzzle is not None else report_puzzle()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    plan = puzzle.plan
    written = [render_species(t, out_dir / f"piece_{t}.png", puzzle) for t in plan.base_species]
    for s in plan.species:
        if s not in plan.base_species:
            written.append(render_species(s, out_dir / f"product_{s}.png", puzzle))
    written.append(render_species(plan.finals[0], out_dir / "puzzle.png", puzzle))
    return written
