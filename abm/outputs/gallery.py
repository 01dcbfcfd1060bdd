"""The pictures of docs/img, made by the code that draws every other picture.

``python -m abm.outputs.gallery docs/img`` writes the puzzle's pieces and
products (``physics.render.render_puzzle_images``), the report's scenario at
its start (``world_4_robots.png``) and one frame of its animation
(``animation_frame.png``: the first of the busiest frames, see :func:`_busy`,
and ``animation_closeup.png``, the same around its held pieces), each in the
palette of ``abm/outputs/palette.py``.
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

from abm.engine.simulation import Simulation
from abm.scenario import Scenario
from physics.render import render_puzzle_images, render_scene
from physics.scene import Scene

FRAME_SIZE_PX = 560
"""Side of the arena panel of the world pictures (as in the animation)."""
CLOSEUP_HALF_M = 0.3
"""Half width of the close-up of that frame, centred on its held pieces (m)."""


def _busy(frame: Scene) -> tuple:
    """How much a frame shows: held pieces, assembly species, robot states, bonds; earliest."""
    species = {s for s, t in zip(frame.piece_species, frame.piece_types, strict=True) if s != t}
    return (int((frame.bar_piece >= 0).sum()), len(species), len(set(frame.robot_states)),
            len(frame.side_links), -(frame.time_s or 0.0))  # fmt: skip


def write_gallery(out_dir: str | Path, scenario: Scenario | None = None) -> list[Path]:
    """Write the docs pictures into ``out_dir``; returns the files written."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = render_puzzle_images(out_dir)
    sim = Simulation(scenario or Scenario(), animate=True)
    try:
        plan = sim.plan
        legend = {"legend": True, "species": plan.species, "base": plan.base_species,
                  "states": sim.animator.states}  # fmt: skip
        start = replace(sim.world.scene(), robot_states=tuple(c.state.value for c in sim.robots),
                        piece_species=tuple(sim.book.species_of), time_s=0.0)  # fmt: skip
        written.append(out_dir / "world_4_robots.png")
        render_scene(start, written[-1], FRAME_SIZE_PX, **legend)
        sim.run()
        frames = sim.animator.frames
        best = max(frames, key=_busy)
        written.append(out_dir / "animation_frame.png")
        render_scene(best, written[-1], FRAME_SIZE_PX, **legend)
        held = best.bar_piece[best.bar_piece >= 0]
        centre = best.piece_poses[held, :2].mean(axis=0) if len(held) else (0.0, 0.0)
        written.append(out_dir / "animation_closeup.png")
        render_scene(best, written[-1], FRAME_SIZE_PX, view=(*centre, CLOSEUP_HALF_M), **legend)
    finally:
        sim.close()
    return written


if __name__ == "__main__":  # pragma: no cover
    for path in write_gallery(sys.argv[1] if len(sys.argv) > 1 else "docs/img"):
        print(path)
