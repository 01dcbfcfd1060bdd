"""``run.gif``: a light top-down animation drawn with PIL.

Frames are snapshots of poses and states taken every ``every_steps`` control
steps; when more than ``max_frames`` accumulate, every other one is dropped
and the snapshot interval doubles, so memory and GIF size stay bounded for
any run length. Pieces are squares coloured by base type, robots discs
coloured by state, side bonds black lines between bonded pieces' centres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

PIECE_COLOURS = {
    "1": (230, 85, 13),
    "2": (49, 130, 189),
    "3": (49, 163, 84),
    "4": (117, 107, 177),
}
ROBOT_COLOURS = {
    "SEARCH_FOR_PIECE": (160, 160, 160),
    "ALIGN_WITH_PIECE": (255, 200, 0),
    "APPROACH_PIECE": (255, 150, 0),
    "ROTATE_PIECE": (255, 100, 0),
    "SEARCH_FOR_ROBOT": (0, 190, 220),
    "ALIGN_WITH_ROBOT": (0, 120, 255),
    "WAIT": (120, 0, 255),
    "APPROACH_ROBOT": (220, 0, 200),
    "SEPARATE_ROBOTS": (220, 0, 60),
}
ROBOT_RADIUS_M = 0.064


@dataclass
class Frame:
    """One snapshot."""

    time_ms: int
    robots: np.ndarray
    robot_states: tuple[str, ...]
    pieces: np.ndarray
    bonds: tuple[tuple[int, int], ...]


class Animator:
    """Collects frames during a run and writes a GIF.

    Args:
        arena_radius: Hexagon circumradius in metres (for scale and walls).
        piece_types: Base type of each piece.
        piece_half: Half side of a piece square in metres.
        every_steps: Initial snapshot interval in control steps.
        max_frames: Most frames kept.
        size_px: Image side in pixels.
    """

    def __init__(
        self,
        arena_radius: float,
        piece_types: list[str],
        *,
        piece_half: float = 0.025,
        every_steps: int = 8,
        max_frames: int = 150,
        size_px: int = 480,
    ) -> None:
        self.radius = float(arena_radius)
        self.piece_types = piece_types
        self.piece_half = piece_half
        self.every = every_steps
        self.max_frames = max_frames
        self.size = size_px
        self.frames: list[Frame] = []

    def maybe_capture(self, step: int, time_ms: int, world, robot_states, groups) -> None:
        """Snapshot at every ``every``-th step."""
        if step % self.every:
            return
        bonds = []
        poses = world.piece_poses()
        for g in groups:
            members = sorted(g)
            if len(members) < 2:
                continue
            xy = poses[members, :2]
            for i, p in enumerate(members):  # each piece to its nearest partner
                d = np.hypot(*(xy - xy[i]).T)
                d[i] = np.inf
                q = members[int(np.argmin(d))]
                bonds.append((min(p, q), max(p, q)))
        self.frames.append(
            Frame(
                time_ms,
                world.robot_poses().copy(),
                tuple(robot_states),
                poses.copy(),
                tuple(sorted(set(bonds))),
            )
        )
        if len(self.frames) > self.max_frames:
            self.frames = self.frames[::2]
            self.every *= 2

    def _xy(self, x: float, y: float) -> tuple[float, float]:
        s = (self.size / 2 - 6) / self.radius
        return self.size / 2 + x * s, self.size / 2 - y * s

    def render(self, f: Frame) -> Image.Image:
        """Draw one frame."""
        img = Image.new("RGB", (self.size, self.size), (250, 250, 250))
        d = ImageDraw.Draw(img)
        hexagon = [
            self._xy(self.radius * math.cos(a), self.radius * math.sin(a))
            for a in np.arange(6) * math.pi / 3
        ]
        d.polygon(hexagon, outline=(0, 0, 0), width=2)
        s = (self.size / 2 - 6) / self.radius
        h = self.piece_half
        for i, (x, y, th) in enumerate(f.pieces):
            c, sn = math.cos(th), math.sin(th)
            corners = [
                self._xy(x + c * u - sn * v, y + sn * u + c * v)
                for u, v in ((-h, -h), (h, -h), (h, h), (-h, h))
            ]
            d.polygon(corners, fill=PIECE_COLOURS.get(self.piece_types[i], (90, 90, 90)))
        for p, q in f.bonds:  # on top of the pieces, centre to centre across the bond
            d.line([self._xy(*f.pieces[p, :2]), self._xy(*f.pieces[q, :2])], fill=0, width=2)
        rr = ROBOT_RADIUS_M * s
        for (x, y, th), st in zip(f.robots, f.robot_states, strict=True):
            cx, cy = self._xy(x, y)
            col = ROBOT_COLOURS.get(st, (60, 60, 60))
            d.ellipse([cx - rr, cy - rr, cx + rr, cy + rr], outline=col, width=3)
            hx, hy = self._xy(
                x + 1.6 * ROBOT_RADIUS_M * math.cos(th), y + 1.6 * ROBOT_RADIUS_M * math.sin(th)
            )
            d.line([cx, cy, hx, hy], fill=col, width=2)
        d.text((6, 4), f"t = {f.time_ms / 1000:.1f} s", fill=(0, 0, 0))
        return img

    def write(self, path: Path) -> Path | None:
        """Write the GIF; returns its path (None when no frame was captured)."""
        if not self.frames:
            return None
        images = [
            self.render(f).convert("P", palette=Image.Palette.ADAPTIVE, colors=64)
            for f in self.frames
        ]
        duration = max(
            20,
            int(self.frames[1].time_ms - self.frames[0].time_ms) // 4
            if len(self.frames) > 1
            else 100,
        )
        images[0].save(
            path, save_all=True, append_images=images[1:], duration=duration, loop=0, optimize=False
        )
        return Path(path)
