"""Running a scenario from Python: :func:`run` and its :class:`RunResult`.

::

    from abm import Scenario, run

    result = run(Scenario(robots=4, puzzles=1, duration_s=60))
    print(result.summary["yield"])
    result.events.query("kind == 'bond'")
    result.write("out")          # the files of `swarm-assembly run --out out`

``swarm-assembly run`` goes through the same two calls (:func:`run`, then
:meth:`RunResult.write`), so a folder written from Python and one written by
the command line hold the same bytes (``summary.json`` apart from its two
wall-clock figures).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from abm.errors import AbmError
from abm.outputs.recorder import Recorder
from abm.scenario import Scenario

RUN_FILES = (
    "scenario.toml",
    "summary.json",
    "species.csv",
    "events.csv",
    "events.parquet",
)
"""Files every run folder holds; ``yield.png`` and ``run.gif`` are optional."""

DATA_FILES = ("scenario.toml", "species.csv", "events.csv", "events.parquet")
"""Files that are byte-identical for the same scenario on any machine."""

MACHINE_KEYS = ("wall_time_s", "real_time_factor")
"""The only ``summary.json`` entries that depend on the machine."""


@dataclass
class RunResult:
    """What one run produced, in memory.

    Attributes:
        scenario: The scenario that ran.
        summary: The figures of ``summary.json`` (``completed``, ``possible``,
            ``yield``, ``completion_time_s``, ``sim_time_s``, ..., and
            ``scenario``: the fully resolved settings of ``scenario.toml``).
        species: ``species.csv`` as a DataFrame: ``time_s`` float64,
            ``species`` str, ``count`` int64.
        events: ``events.csv`` as a DataFrame with the dtypes of
            :data:`abm.outputs.recorder.EVENT_DTYPES` (integer ids as
            nullable ``Int64``).
        poses: Body poses over time (:data:`abm.outputs.recorder.POSE_COLUMNS`),
            an optional table: empty when the engine recorded none.
    """

    scenario: Scenario
    summary: dict
    species: pd.DataFrame
    events: pd.DataFrame
    poses: pd.DataFrame
    _recorder: Recorder = field(repr=False)
    _animator: object | None = field(default=None, repr=False)

    def write(self, out_dir: str | Path, *, plot: bool = True, animate: bool = False,
              video: bool = False) -> Path:  # fmt: skip
        """Write the run folder, exactly as ``swarm-assembly run --out`` does.

        Writes :data:`RUN_FILES`, ``yield.png`` (unless ``plot=False``) and
        ``run.gif`` (with ``animate``; needs a run that kept its frames).

        Args:
            out_dir: Folder, created if missing; files already there are replaced.
            plot: Also write ``yield.png``.
            animate: Also write ``run.gif``.
            video: Also write ``run.mp4`` (H.264; needs ffmpeg, see
                :func:`abm.outputs.animation.ffmpeg_path`).

        Returns:
            The folder.
        """
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        (out / "scenario.toml").write_text(self.scenario.to_toml(), encoding="utf-8")
        self._recorder.write(out, self.summary)
        if plot:
            self.plot(out / "yield.png")
        if animate:
            self.animate(out / "run.gif")
        if video:
            self.video(out / "run.mp4")
        return out

    def plot(self, path: str | Path | None = None):
        """The species counts and yield over time as a matplotlib figure.

        Args:
            path: Also save it there (PNG); the figure is then closed.

        Returns:
            The figure (``None`` once saved to ``path``).
        """
        from abm.outputs.plots import plot_yield, yield_figure

        sc = self.scenario
        title = f"{sc.robots} robots, {sc.n_pieces} pieces, seed {sc.seed}"
        if path is not None:
            plot_yield(self.species, sc.plan.finals, sc.possible, Path(path), title=title)
            return None
        return yield_figure(self.species, sc.plan.finals, sc.possible, title=title)

    def animate(self, path: str | Path) -> Path | None:
        """Write the run's animation (``run.gif``) with the package's animation writer.

        Raises:
            AbmError: the run kept no frames (``run(..., frames=False)``).
        """
        if self._animator is None:
            raise AbmError("this run kept no animation frames; valid: run(scenario, frames=True)")
        return self._animator.write(Path(path))

    def video(self, path: str | Path) -> Path | None:
        """Write the run's animation as an H.264 MP4 (``run.mp4``); see docs/pictures.md.

        Raises:
            AbmError: the run kept no frames, or no ffmpeg is installed.
        """
        if self._animator is None:
            raise AbmError("this run kept no animation frames; valid: run(scenario, frames=True)")
        return self._animator.write_video(Path(path))


def run(
    scenario: Scenario | None = None,
    progress: bool = False,
    *,
    frames: bool = True,
    gui: bool = False,
    poses_every_s: float | None = None,
) -> RunResult:
    """Run a scenario and keep its results in memory.

    Args:
        scenario: What to simulate (default: the report's scenario).
        progress: Show a tqdm progress bar.
        frames: Keep animation frames for :meth:`RunResult.animate` (a few
            snapshots per simulated second, bounded in number; no effect on
            the simulation).
        gui: Show the run live in PyBullet's GUI window, paced to real time
            (needs a display; docs/pictures.md).
        poses_every_s: Sample every robot's pose, state and load this often
            (simulated seconds) into :attr:`RunResult.poses`; None samples none.

    Returns:
        The run's :class:`RunResult`.

    Raises:
        ScenarioError: bodies that do not fit, or a bad arena.
        InvariantError: an invariant violated during the run.
    """
    from abm.engine.simulation import Simulation

    scenario = Scenario() if scenario is None else scenario
    if not isinstance(scenario, Scenario):
        raise AbmError(f"scenario={scenario!r} is invalid; valid: an abm.Scenario")
    if gui:
        from physics.display import require_display

        require_display()
    sim = Simulation(scenario, animate=frames, gui=gui, poses_every_s=poses_every_s)
    try:
        summary = sim.run(progress=progress)
    finally:
        sim.close()
    rec = sim.recorder
    return RunResult(
        scenario=scenario,
        summary=summary,
        species=rec.species_table(),
        events=rec.events_table(),
        poses=rec.poses_table(),
        _recorder=rec,
        _animator=sim.animator,
    )


def run_scenario(
    scenario: Scenario,
    out_dir: Path | None,
    *,
    animate: bool = False,
    plot: bool = True,
    progress: bool = False,
    video: bool = False,
    gui: bool = False,
    poses_every_s: float | None = None,
) -> dict:
    """Run a scenario and write its outputs (a thin wrapper of :func:`abm.run`).

    Args:
        scenario: What to simulate.
        out_dir: Existing folder for the run's files
            (:meth:`abm.RunResult.write`: ``run.gif`` if ``animate``, ``run.mp4`` if
            ``video``); ``None`` writes nothing and adds
            ``species_table`` and ``events_table`` (DataFrames) to the summary.
        animate: Also write ``run.gif``.
        plot: Write ``yield.png``.
        progress: Show a tqdm progress bar.
        video: Also write ``run.mp4`` (H.264, needs imageio-ffmpeg or ffmpeg).
        gui: Show the run live in PyBullet's GUI, paced to real time.
        poses_every_s: Sample robot poses this often (s): ``poses.csv``, or
            ``poses_table`` in the summary when ``out_dir`` is None.

    Returns:
        The summary dictionary.

    Raises:
        ScenarioError: bodies that do not fit, or a bad arena.
        InvariantError: an invariant violated during the run.
    """
    if gui:
        from physics.display import require_display

        require_display()  # before PyBullet loads: it prints a banner, then exits without one
    if video and out_dir is not None:
        from abm.outputs.animation import ffmpeg_path

        ffmpeg_path()  # no ffmpeg: fail before the run, not after it

    keep = (animate or video) and out_dir is not None
    result = run(scenario, progress, frames=keep, gui=gui, poses_every_s=poses_every_s)
    if out_dir is None:
        extra = {"poses_table": result.poses} if poses_every_s is not None else {}
        return {
            **result.summary,
            "species_table": result.species,
            "events_table": result.events,
            **extra,
        }
    result.write(out_dir, plot=plot, animate=animate, video=video)
    return result.summary
