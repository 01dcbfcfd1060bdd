"""``run.gif`` and ``run.mp4``: the run drawn by ``physics/render.py`` via matplotlib.animation.

Capture is cheap and happens during the run: every ``every_steps`` control
steps the :class:`Animator` keeps a :class:`physics.scene.Scene` (arrays
copied from the world's cached poses and magnet links, plus the robot
states, the species of each piece's assembly and the time). When more than
``max_frames`` accumulate, every other one is dropped and the interval
doubles, so memory, file size and render time stay bounded for any run
length. Rendering happens after the run: one figure (arena, scale bar and
legend drawn once), each frame's bodies drawn by
:func:`physics.render.draw_scene` in a :class:`~matplotlib.animation.FuncAnimation`,
saved as a GIF by :class:`QuantisedGifWriter` (Pillow, one palette for
all frames) or as an H.264 MP4 by :class:`PipedMp4Writer` (the
ffmpeg binary that the ``imageio-ffmpeg`` wheel ships). Both are
matplotlib movie writers that take the frame ``Animation.save`` has just
drawn, instead of drawing it again.
Colours come from ``abm/outputs/palette.py``; see docs/pictures.md.
"""

from __future__ import annotations

import shutil
import subprocess
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np
from matplotlib.animation import AbstractMovieWriter, FuncAnimation
from PIL import Image

from abm.controllers.states import RobotState
from abm.errors import ScenarioError
from abm.outputs.palette import every_colour
from physics.render import draw_scene, format_time, scene_figure, time_label
from physics.scene import Scene

FPS = 8
"""Frames per second of the GIF and the MP4."""


def current_rgba(fig) -> np.ndarray:
    """The figure's pixels, drawn only if something changed since the last draw.

    ``Animation.save`` has already drawn the frame when it asks a writer to
    grab it; matplotlib's own writers draw it a second time through savefig.
    """
    if fig.stale:
        fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())


def gif_palette(first: Image.Image) -> Image.Image:
    """One 256-colour palette for every frame of a GIF.

    Every colour of ``physics/palette.py`` exactly (so the GIF shows the
    palette's colours), then the most used other colours of the first frame
    (edges blended by antialiasing); the first frame shows the legend, hence
    every colour the animation uses.
    """
    fixed = [int(c[i : i + 2], 16) for c in every_colour() for i in (1, 3, 5)]
    rest = 256 - len(fixed) // 3
    blended = first.quantize(rest, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
    palette = Image.new("P", (1, 1))
    palette.putpalette(fixed + blended.getpalette()[: 3 * rest])
    return palette


class QuantisedGifWriter(AbstractMovieWriter):
    """A matplotlib movie writer for small GIFs: every frame on one fixed palette.

    matplotlib's ``PillowWriter`` keeps full RGBA frames and lets Pillow pick
    a palette per frame with dithering, which makes larger files (flat
    pictures need no dithering) and takes a quantisation per frame, and
    draws every frame twice.
    """

    def setup(self, fig, outfile, dpi=None) -> None:
        """Start a GIF at ``outfile``."""
        super().setup(fig, outfile, dpi=dpi)
        self._images: list[Image.Image] = []
        self._palette: Image.Image | None = None

    def grab_frame(self, **savefig_kwargs) -> None:
        """Keep the figure's current picture, mapped onto the GIF's palette."""
        image = Image.fromarray(np.ascontiguousarray(current_rgba(self.fig)[..., :3]))
        if self._palette is None:
            self._palette = gif_palette(image)
        self._images.append(image.quantize(palette=self._palette, dither=Image.Dither.NONE))

    def finish(self) -> None:
        """Write the GIF (looping, ``1000 / fps`` ms a frame)."""
        first, *rest = self._images
        first.save(self.outfile, save_all=True, append_images=rest,
                   duration=round(1000 / self.fps), loop=0)  # fmt: skip


class PipedMp4Writer(AbstractMovieWriter):
    """A matplotlib movie writer that pipes each frame's pixels to ffmpeg (H.264 MP4).

    Like ``FFMpegWriter``, but it sends the frame already drawn instead of
    drawing it again through savefig.

    Args:
        ffmpeg: the ffmpeg binary (:func:`ffmpeg_path`).
        fps: frames per second.
    """

    def __init__(self, ffmpeg: str, fps: int = FPS) -> None:
        super().__init__(fps=fps)
        self.ffmpeg = ffmpeg

    def setup(self, fig, outfile, dpi=None) -> None:
        """Start ffmpeg reading raw RGBA frames of the figure's size."""
        super().setup(fig, outfile, dpi=dpi)
        w, h = fig.canvas.get_width_height()
        cmd = [self.ffmpeg, "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgba",
               "-s", f"{w}x{h}", "-framerate", str(self.fps), "-i", "pipe:0",
               "-c:v", "libx264", "-preset", "veryfast", "-pix_fmt", "yuv420p",
               "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", str(outfile)]  # fmt: skip
        self._proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stderr=subprocess.PIPE)

    def grab_frame(self, **savefig_kwargs) -> None:
        """Send the figure's current pixels."""
        self._proc.stdin.write(current_rgba(self.fig).tobytes())

    def finish(self) -> None:
        """Close the pipe and wait for ffmpeg.

        Raises:
            RuntimeError: ffmpeg failed (its last message).
        """
        _, err = self._proc.communicate()
        if self._proc.returncode != 0:
            lines = err.decode(errors="replace").strip().splitlines() or ["no message"]
            raise RuntimeError(f"ffmpeg failed: {lines[-1]}")


def ffmpeg_path() -> str:
    """The ffmpeg binary: imageio-ffmpeg's, else one on PATH.

    Raises:
        ScenarioError: neither is there (one line naming the fix).
    """
    try:
        import imageio_ffmpeg

        return imageio_ffmpeg.get_ffmpeg_exe()
    except (ImportError, RuntimeError):
        found = shutil.which("ffmpeg")
        if found is None:
            raise ScenarioError(
                "--video needs ffmpeg: pip install imageio-ffmpeg (or put ffmpeg on PATH)"
            ) from None
        return found


class Animator:
    """Collects scenes during a run and writes them as a GIF or an MP4.

    Args:
        species: The plan's species, in plan order (colours, legend).
        base: The plan's base piece types (legend).
        states: Robot states the legend lists (default: the report's nine).
        every_steps: Initial capture interval in control steps.
        max_frames: Most frames kept.
        size_px: Side of the arena panel in pixels (the legend adds 45 %).
    """

    def __init__(
        self,
        species: Sequence[str],
        base: Sequence[str],
        *,
        states: Sequence[str] = tuple(s.value for s in RobotState),
        every_steps: int = 8,
        max_frames: int = 150,
        size_px: int = 560,
    ) -> None:
        self.species = tuple(species)
        self.base = tuple(base)
        self.states = tuple(states)
        self.every = every_steps
        self.max_frames = max_frames
        self.size = size_px
        self.frames: list[Scene] = []

    def maybe_capture(self, step: int, time_ms: int, world, robot_states: Sequence[str],
                      piece_species: Sequence[str]) -> None:  # fmt: skip
        """Keep a scene at every ``every``-th step.

        Args:
            step: Control step index.
            time_ms: Simulated time (ms).
            world: The physics world (its :meth:`~physics.world.World.scene`).
            robot_states: Each robot's state name.
            piece_species: The species of each piece's assembly.
        """
        if step % self.every:
            return
        self.capture(time_ms, world, robot_states, piece_species)

    def capture(self, time_ms: int, world, robot_states: Sequence[str],
                piece_species: Sequence[str]) -> None:  # fmt: skip
        """Keep a scene now (see :meth:`maybe_capture`)."""
        self.frames.append(
            replace(world.scene(), robot_states=tuple(robot_states),
                    piece_species=tuple(piece_species), time_s=time_ms / 1000.0)
        )  # fmt: skip
        if len(self.frames) > self.max_frames:
            self.frames = self.frames[::2]
            self.every *= 2

    def animation(self) -> FuncAnimation:
        """The frames as a matplotlib animation on one figure (legend drawn once)."""
        if not self.frames:
            raise ValueError("no frame was captured")
        fig, ax = scene_figure(
            self.frames[0].arena_corners, self.size, legend=True,
            species=self.species, base=self.base, states=self.states, raster_legend=True,
        )  # fmt: skip
        clock = time_label(ax)
        drawn: list = []

        def update(i: int) -> list:
            for artist in drawn:
                artist.remove()
            frame = self.frames[i]
            drawn[:] = draw_scene(ax, frame, species=self.species)
            clock.set_text(format_time(frame.time_s or 0.0))
            return [*drawn, clock]

        return FuncAnimation(fig, update, frames=len(self.frames), interval=1000 / FPS,
                             blit=False, repeat=False, cache_frame_data=False)  # fmt: skip

    def write(self, path: str | Path) -> Path | None:
        """Write the GIF; returns its path (None when no frame was captured)."""
        if not self.frames:
            return None
        self.animation().save(str(path), writer=QuantisedGifWriter(fps=FPS))
        return Path(path)

    def write_video(self, path: str | Path) -> Path | None:
        """Write an H.264 MP4; returns its path (None when no frame was captured).

        Raises:
            ScenarioError: no ffmpeg (see :func:`ffmpeg_path`).
        """
        if not self.frames:
            return None
        self.animation().save(str(path), writer=PipedMp4Writer(ffmpeg_path(), FPS))
        return Path(path)
