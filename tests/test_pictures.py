"""One palette for every picture, the animation (GIF, MP4) and the live GUI view."""

from __future__ import annotations

import ast
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from matplotlib.colors import to_hex, to_rgb
from PIL import Image

from abm.controllers.states import RobotState
from abm.engine.simulation import Simulation
from abm.outputs import palette
from abm.outputs.plots import yield_figure
from abm.results import run_scenario
from abm.scenario import Scenario
from experiments.plots import label_colour, robot_state_spans
from physics.puzzle import PIECE_SIZE
from physics.render import draw_scene, render_puzzle_images, scene_figure
from physics.robot import BODY_RADIUS

ROOT = Path(__file__).resolve().parents[1]


def _rgb255(colour: str) -> np.ndarray:
    return np.array([round(255 * c) for c in to_rgb(colour)])


@pytest.fixture(scope="module")
def short_run():
    """A 3 s run of the report's scenario with frames captured (and its species table)."""
    sim = Simulation(Scenario(duration_s=3.0), animate=True)
    try:
        sim.run()
    finally:
        sim.close()
    return sim


# -- the palette ---------------------------------------------------------------
def test_report_species_have_fixed_distinct_colours():
    colours = palette.species_colours([str(s) for s in range(1, 9)])
    assert colours == dict(palette.REPORT_SPECIES_COLOURS)
    assert len(set(colours.values())) == 8


def test_other_species_cycle_by_plan_order():
    colours = palette.species_colours(["A", "B", "1", "C"])
    cycle = palette.SPECIES_CYCLE
    assert colours == {"A": cycle[0], "B": cycle[1], "1": palette.REPORT_SPECIES_COLOURS["1"],
                       "C": cycle[2]}  # fmt: skip
    assert palette.species_colours(["A", "B", "1", "C"]) == colours  # deterministic
    many = palette.species_colours([f"s{i}" for i in range(20)])
    assert many["s8"] == cycle[0]  # the cycle repeats after eight
    assert palette.species_colour("C", ["A", "B", "1", "C"]) == cycle[2]


def test_every_robot_state_has_its_own_colour():
    names = [s.value for s in RobotState]
    colours = [palette.ROBOT_STATE_COLOURS[n] for n in names]
    assert len(set(colours)) == len(names)
    extra = palette.robot_state_colours([*names, "DANCE"])
    assert extra["DANCE"] == palette.STATE_CYCLE[0]
    assert palette.rgba("#FF0000", 0.5) == (1.0, 0.0, 0.0, 0.5)
    with pytest.raises(ValueError, match="RRGGBB"):
        palette.rgba("red")


# -- one colour per species in yield.png, the animation and the pictures -------
def test_yield_plot_uses_the_palette(short_run):
    table = short_run.recorder.species_table()
    fig = yield_figure(table, short_run.plan.finals, short_run.possible)
    top, bottom = fig.axes
    expected = palette.species_colours(short_run.plan.species)
    seen = {line.get_label().removeprefix("species "): to_hex(line.get_color()).upper()
            for line in top.get_lines()}  # fmt: skip
    assert seen == {s: c.upper() for s, c in expected.items()}
    assert to_hex(bottom.get_lines()[0].get_color()).upper() == expected["8"].upper()


def test_animation_frame_uses_the_palette(short_run):
    """Pixels inside each piece and each robot of a frame have the palette's colours."""
    frame = short_run.animator.frames[0]
    size = 800
    fig, ax = scene_figure(frame.arena_corners, size, legend=True, raster_legend=True,
                           species=short_run.plan.species, base=short_run.plan.base_species,
                           states=short_run.animator.states)  # fmt: skip
    artists = draw_scene(ax, frame, species=short_run.plan.species)
    fig.canvas.draw()
    rgb = np.asarray(fig.canvas.buffer_rgba())[..., :3].astype(int)
    to_px = ax.transData.transform

    def pixel(xy) -> np.ndarray:
        x, y = to_px(xy)
        return rgb[round(float(size - y)), round(float(x))]

    for t, pose in zip(frame.piece_types, frame.piece_poses, strict=True):
        inside = pose[:2] + 0.3 * PIECE_SIZE * np.array([-math.sin(pose[2]), math.cos(pose[2])])
        assert np.abs(pixel(inside) - _rgb255(palette.species_colour(t))).max() <= 8, t
    for state, pose in zip(frame.robot_states, frame.robot_poses, strict=True):
        behind = pose[:2] - 0.5 * BODY_RADIUS * np.array([math.cos(pose[2]), math.sin(pose[2])])
        assert np.abs(pixel(behind) - _rgb255(palette.robot_state_colour(state))).max() <= 8
    assert artists  # and the frame's artists can be removed for the next frame
    for a in artists:
        a.remove()


def test_pictures_use_the_palette(tmp_path):
    files = {p.stem: p for p in render_puzzle_images(tmp_path)}
    for name, species in (("piece_1", "1"), ("piece_4", "4"), ("product_7", "7"),
                          ("product_5", "5")):  # fmt: skip
        rgb = np.asarray(Image.open(files[name]).convert("RGB")).reshape(-1, 3).astype(int)
        want = _rgb255(palette.REPORT_SPECIES_COLOURS[species])
        share = (np.abs(rgb - want).max(axis=1) <= 2).mean()
        assert share > 0.03, (name, share)  # a piece's fill, or a product's halo


def test_experiment_figures_use_the_palette():
    assert label_colour("planned") == palette.STRATEGY_COLOURS["planned"]
    assert label_colour("4 robots") is None
    events = pd.DataFrame({
        "time_s": [1.0, 2.5, 3.0], "kind": ["robot_state", "robot_state", "bond"],
        "robot": [0, 0, None], "from_state": ["SEARCH_FOR_PIECE", "ALIGN_WITH_PIECE", ""],
        "to_state": ["ALIGN_WITH_PIECE", "APPROACH_PIECE", ""],
    })  # fmt: skip
    spans = robot_state_spans(events, t_end=4.0)
    assert spans.to_dict("list") == {
        "robot": [0, 0, 0], "state": ["SEARCH_FOR_PIECE", "ALIGN_WITH_PIECE", "APPROACH_PIECE"],
        "start_s": [0.0, 1.0, 2.5], "end_s": [1.0, 2.5, 4.0],
    }  # fmt: skip


# -- the animation files --------------------------------------------------------
def test_gif_of_a_short_run(tmp_path):
    run_scenario(Scenario(duration_s=3.0), tmp_path, plot=False, animate=True)
    gif = Image.open(tmp_path / "run.gif")
    assert gif.format == "GIF" and gif.n_frames > 1
    assert gif.size == (812, 560)
    assert not (tmp_path / "run.mp4").exists()


def test_mp4_of_a_short_run(tmp_path):
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg", reason="imageio-ffmpeg not installed")
    run_scenario(Scenario(duration_s=2.0), tmp_path, plot=False, video=True)
    mp4 = tmp_path / "run.mp4"
    assert mp4.read_bytes()[4:8] == b"ftyp"
    frames, _secs = imageio_ffmpeg.count_frames_and_secs(str(mp4))
    assert frames > 1
    assert not (tmp_path / "run.gif").exists()


# -- the renderer takes data, not the world --------------------------------------
def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
        elif isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
    return names


def test_render_and_world_do_not_import_each_other():
    assert "physics.world" not in _imports(ROOT / "physics" / "render.py")
    assert "physics.render" not in _imports(ROOT / "physics" / "world.py")
    assert not any(m.startswith("abm") for m in _imports(ROOT / "physics" / "palette.py"))


# -- the live view -----------------------------------------------------------------
def _cli(args: list[str], env: dict, wrap: list[str] = ()) -> subprocess.CompletedProcess:
    return subprocess.run([*wrap, sys.executable, "-m", "experiments", *args], env=env,
                          capture_output=True, text=True, timeout=300, cwd=ROOT)  # fmt: skip


def test_gui_without_a_display_is_one_line(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    out = tmp_path / "gui"
    res = _cli(["run", "--gui", "--duration", "1", "--quiet", "--out", str(out)], env)
    assert res.returncode == 2, res.stderr
    assert res.stderr.count("\n") == 1 and "DISPLAY" in res.stderr
    assert not out.exists()


@pytest.mark.skipif(shutil.which("xvfb-run") is None,
                    reason="xvfb-run not installed (Debian package xvfb): no display to open")
def test_gui_under_xvfb(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    out = tmp_path / "gui"
    res = _cli(["run", "--gui", "--duration", "0.1", "--quiet", "--no-plot", "--out", str(out)],
               env, wrap=["xvfb-run", "-a", "-s", "-screen 0 1024x768x24"])  # fmt: skip
    assert res.returncode == 0, res.stderr[-2000:]
    assert (out / "summary.json").exists()


def test_another_plans_pieces_take_the_cycle_in_plan_order(tmp_path):
    from physics.puzzle import Puzzle
    from reactions.plan import load_plan

    plan = load_plan(ROOT / "experiments" / "plans" / "ell.toml")
    files = {p.stem: p for p in render_puzzle_images(tmp_path, Puzzle(plan))}
    colours = palette.species_colours(plan.species)
    for t in plan.base_species[:3]:
        rgb = np.asarray(Image.open(files[f"piece_{t}"]).convert("RGB")).reshape(-1, 3).astype(int)
        assert (np.abs(rgb - _rgb255(colours[t])).max(axis=1) <= 2).mean() > 0.2, t
    assert colours[plan.base_species[0]] == palette.SPECIES_CYCLE[0]
