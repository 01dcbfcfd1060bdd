"""The ``swarm-assembly`` command line.

Subcommands:

* ``run``: the agent-based simulation (the report's scenario by default);
* ``crn``: a reaction network by ODE, SSA or LNA, or its export to SBML / TOML;
* ``sweep``: a grid of scenarios crossed with replicates, local or on Dask;
* ``report``: one offline HTML page from a results folder;
* ``bench``: the benchmarks of the reaction, physics and robot layers;
* ``plan``: print (and validate) an assembly plan;
* ``model``: phase-resolved reaction models of the robots: ``calibrate``
  from event logs, ``nominal`` (geometry only), ``predict`` a population.

Every error a user can cause ends as one line on stderr naming the bad
value and what is valid, with exit status 2 and no traceback; input files
and output folders are checked before any work starts
(:mod:`experiments.inputs`, :mod:`experiments.outputs`). Commands that write a
folder write it atomically: on error nothing is left behind and nothing
already there is lost. SIGINT and SIGTERM end a command with one line and
exit status 130 or 143 (:mod:`experiments.signals`); a sweep stopped by a
lost machine ends with one line and exit status 1 (rerun to resume).
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from abm.errors import AbmError
from experiments import signals
from experiments.errors import ExperimentError, ResumableError
from experiments.inputs import bounded_float, bounded_int, read_input_file
from experiments.outputs import (
    atomic_output_dir,
    check_output_file,
    check_output_target,
    kept_note,
)
from physics.errors import PhysicsError
from reactions.errors import ReactionsError

USER_ERRORS = (ReactionsError, PhysicsError, AbmError, ExperimentError)
"""Error families that are the user's doing: reported in one line, exit 2."""

EXIT_USAGE = 2
EXIT_RESUMABLE = 1
MAX_WORKERS = 1024


class UsageError(ExperimentError):
    """Bad command-line usage."""


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line and exit status 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(f"{self.prog}: {message}")


def _path(option: str) -> Callable[[str], Path]:
    """An argparse type for a path option: refuses '' (which Path reads as '.')."""

    def parse(text: str) -> Path:
        if not text.strip():
            raise argparse.ArgumentTypeError(f"{option} {text!r} is empty; valid: a path")
        if "\x00" in text:
            raise argparse.ArgumentTypeError(f"{option} {text!r} holds a NUL byte; valid: a path")
        return Path(text)

    return parse


def _file_path(option: str) -> Callable[[str], Path]:
    """An argparse type for an output file: :func:`_path`, and no trailing slash (which
    ``Path`` drops: ``new.toml/`` would write the file ``new.toml``)."""
    path = _path(option)

    def parse(text: str) -> Path:
        if text.endswith(("/", os.sep)):
            raise argparse.ArgumentTypeError(f"{option} {text!r} ends in a slash (a folder); "
                                             "valid: a file path")
        return path(text)

    return parse


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser (exposed for the docs and the tests)."""
    parser = _Parser(
        prog="swarm-assembly",
        description="Swarm-robotic assembly: robots on PyBullet + SimPy, and reaction networks.",
    )
    parser.add_argument(
        "--version", action="store_true", help="print the version and exit (default: off)"
    )
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)
    from abm.scenario import (
        MAX_DURATION_S,
        MAX_PIECES,
        MAX_ROBOTS,
        NUMERIC_BOUNDS,
        STRATEGIES,
        Scenario,
    )
    from reactions import limits

    seed = bounded_int("--seed", 0, 2**63 - 1)

    d = Scenario()
    run = sub.add_parser(
        "run",
        help="run the agent-based simulation (default: the report's scenario)",
        description="Run one scenario and write its folder: scenario.toml, summary.json, "
        "species.csv, events.csv, events.parquet, yield.png. Options override the config "
        "file's keys (docs/scenario.md lists them all); the defaults are the report's.",
    )
    run.add_argument(
        "--config",
        type=_path("--config"),
        help="scenario TOML file, e.g. a run folder's scenario.toml "
        "(default: none, the report's scenario)",
    )
    run.add_argument(
        "--robots",
        type=bounded_int("--robots", 1, MAX_ROBOTS),
        metavar="N",
        help=f"number of robots (default: the config's, else {d.robots})",
    )
    run.add_argument(
        "--puzzles",
        type=bounded_int("--puzzles", 0, MAX_PIECES),
        metavar="K",
        help="K puzzles' worth of pieces, replacing the config's pieces "
        "(default: the config's, else 1)",
    )
    low, high, _ = NUMERIC_BOUNDS["arena_radius"]
    run.add_argument(
        "--arena-radius",
        type=bounded_float("--arena-radius", low, high, unit="m"),
        metavar="M",
        help="arena circumradius in metres (default: the config's, else scaled with the "
        "population: 0.9 for the report's 4 robots and 5 pieces)",
    )
    run.add_argument(
        "--strategy",
        metavar="NAME",
        help=f"{' or '.join(STRATEGIES)} (default: the config's, else {d.strategy})",
    )
    run.add_argument(
        "--bond-prob",
        type=bounded_float("--bond-prob", 0.0, 1.0),
        metavar="P",
        help="stochastic strategy: every bond's probability "
        f"(default: the config's, else {d.bond_prob})",
    )
    low = NUMERIC_BOUNDS["duration_s"][0]
    run.add_argument(
        "--duration",
        type=bounded_float("--duration", low, MAX_DURATION_S, unit="s"),
        metavar="S",
        help=f"simulated seconds at most (default: the config's, else {d.duration_s:g})",
    )
    run.add_argument(
        "--seed",
        type=seed,
        help=f"seed of the run; same seed, same files (default: the config's, else {d.seed})",
    )
    run.add_argument(
        "--literal",
        action="store_true",
        help="the report's text only: every departure of docs/controllers.md off (default: off)",
    )
    run.add_argument(
        "--poses-every",
        type=bounded_float("--poses-every", 0.001, MAX_DURATION_S, unit="s"),
        metavar="SECONDS",
        help="write poses.csv: every robot's pose, state and load this often (default: off)",
    )
    run.add_argument("--animate", action="store_true", help="also write run.gif (default: off)")
    run.add_argument("--video", action="store_true",
                     help="also write run.mp4, H.264 with imageio-ffmpeg's ffmpeg (default: off)")
    run.add_argument("--gui", action="store_true",
                     help="show the run live in PyBullet's GUI window, paced to real time; "
                          "needs a display (default: off)")  # fmt: skip
    run.add_argument("--no-plot", action="store_true", help="do not write yield.png (default: off)")
    run.add_argument("--quiet", action="store_true", help="no progress bar (default: off)")
    run.add_argument(
        "--out", type=_path("--out"), required=True,
        help="output folder (required; replaced atomically)",
    )  # fmt: skip

    crn = sub.add_parser("crn", help="solve a reaction network (ODE, SSA or LNA), or export it")
    crn.add_argument(
        "method", help="ode, ssa or lna; or export (write --sbml and/or --toml) (required)"
    )
    crn.add_argument("--network", type=_path("--network"),
                     help="network file: TOML, or SBML (.xml, .sbml) (this or --plan "
                          "is required; default: none)")
    crn.add_argument("--plan", type=_path("--plan"),
                     help="instead of --network: build the network of this plan TOML file "
                          "(the same file a robot run reads) (default: none)")
    crn.add_argument("--puzzles", type=bounded_int("--puzzles", 0, MAX_PIECES),
                     help="with --plan: puzzles' worth of base pieces (default: none)")
    crn.add_argument("--robots", type=bounded_int("--robots", 1, MAX_ROBOTS),
                     help="with --plan --model robot: number of robots (default: 4)")
    crn.add_argument("--model",
                     help="with --plan: planned, stochastic or robot (default: planned)")
    crn.add_argument("--arena-radius", type=bounded_float("--arena-radius", 0.0, 1000.0,
                                                          low_open=True, unit="m"),
                     help="with --plan: arena circumradius for the encounter rates "
                          "(default: the report's 0.9 m)")
    crn.add_argument("--t-end", type=bounded_float("--t-end", 0.0, limits.MAX_T_END_S,
                                                   low_open=True, unit="s"),
                     help="end time, s (required for ode, ssa, lna; default: none)")
    crn.add_argument("--points", type=bounded_int("--points", limits.MIN_POINTS,
                                                  limits.MAX_POINTS),
                     help="number of output times from 0 to --t-end (required for ode, ssa, "
                     "lna; default: none)")
    crn.add_argument("--trajectories", default=1000,
                     type=bounded_int("--trajectories", 1, limits.MAX_TRAJECTORIES),
                     help="ssa: number of trajectories (default: %(default)s)")
    crn.add_argument("--seed", type=seed, default=0, help="ssa: seed (default: %(default)s)")
    crn.add_argument("--out", type=_path("--out"),
                     help="output folder (required for ode, ssa, lna; default: none)")
    crn.add_argument("--sbml", type=_file_path("--sbml"),
                     help="export: SBML file to write (default: none)")
    crn.add_argument("--toml", type=_file_path("--toml"),
                     help="export: network TOML file to write (default: none)")

    sweep = sub.add_parser("sweep", help="a parameter grid crossed with replicates")
    sweep.add_argument("config", type=_path("sweep config"), help="sweep TOML file (required)")
    sweep.add_argument("--out", type=_path("--out"), required=True,
                       help="results folder (required; resumable)")
    sweep.add_argument("--workers", type=bounded_int("--workers", 1, MAX_WORKERS),
                       help="local worker processes (default: every core)")
    sweep.add_argument("--scheduler", help="address of a running Dask scheduler, "
                       "tcp://host:port (default: none, run locally)")
    sweep.add_argument("--retry-errors", action="store_true",
                       help="run again the replicates stored with status 'error' (default: off)")
    sweep.add_argument("--quiet", action="store_true", help="no progress bar (default: off)")

    report = sub.add_parser("report", help="one offline HTML page from a results folder")
    report.add_argument("results", type=_path("results folder"), help="results folder (required)")

    bench = sub.add_parser("bench", help="benchmarks: crn, physics, abm, sweep")
    bench.add_argument("target", help="crn, physics, abm or sweep (required)")
    bench.add_argument(
        "--json", action="store_true", help="machine-readable output (default: off, a table)"
    )
    bench.add_argument(
        "--sizes",
        help="comma-separated robot counts, physics and abm (default: the benchmark's own)",
    )

    plan = sub.add_parser("plan", help="print and validate an assembly plan, with its geometry")
    plan.add_argument("--plan", type=_path("--plan"), help="plan TOML file (default: the report's)")
    plan.add_argument("--picture", type=_path("--picture"),
                      help="folder to draw each base piece and product into (PNG) "
                           "(default: none, print only)")
    _add_model_parser(sub)
    return parser


def _add_model_parser(sub) -> None:
    from abm.scenario import MAX_PIECES, MAX_ROBOTS
    from reactions import limits

    seed = bounded_int("--seed", 0, 2**63 - 1)
    model = sub.add_parser("model", help="phase-resolved reaction models of the robots")
    msub = model.add_subparsers(dest="model_command", parser_class=_Parser)
    cal = msub.add_parser("calibrate", help="measure every phase from event logs")
    cal.add_argument("runs", type=Path, nargs="+",
                     help="run folders or sweep folders with events (required)")
    cal.add_argument("--out", type=_file_path("--out"), required=True,
                     help="model file to write (TOML) (required)")
    cal.add_argument("--plan", type=_path("--plan"),
                     help="plan TOML file, checked against the plan the runs record (default: "
                          "the runs' plan)")
    cal.add_argument("--bootstrap", type=bounded_int("--bootstrap", 1, limits.MAX_TRAJECTORIES),
                     default=1000,
                     help="bootstrap resamples of the runs (default: %(default)s)")
    cal.add_argument("--seed", type=seed, default=0,
                     help="bootstrap seed (default: %(default)s)")
    cal.add_argument("--geometric-pairing", action="store_true",
                     help="keep the well-mixed geometric partner-search (planned) or "
                          "contact (stochastic) constant instead of the ones measured from "
                          "the runs (default: off)")
    nom = msub.add_parser("nominal", help="geometry-only model (nominal controller phases)")
    nom.add_argument("--out", type=_file_path("--out"), required=True,
                     help="model file to write (TOML) (required)")
    nom.add_argument("--plan", type=_path("--plan"), help="plan TOML file (default: the report's)")
    nom.add_argument("--strategy", default="planned",
                     help="planned or stochastic (default: %(default)s)")
    pre = msub.add_parser("predict", help="predict a population from a model file")
    pre.add_argument("model", type=_path("model file"), help="model file (TOML) (required)")
    pre.add_argument("--robots", type=bounded_int("--robots", 1, MAX_ROBOTS), required=True,
                     help="number of robots (required)")
    pre.add_argument("--puzzles", type=bounded_int("--puzzles", 0, MAX_PIECES),
                     help="puzzles' worth of pieces (default: none; or give --pieces)")
    pre.add_argument("--pieces",
                     help="base piece counts, e.g. 1=2,2=4,3=2,4=2 (default: none)")
    pre.add_argument("--arena-radius",
                     type=bounded_float("--arena-radius", 0.0, 1000.0, low_open=True, unit="m"),
                     help="arena circumradius, m (default: the model's arena rule)")
    pre.add_argument("--strategy", help="planned or stochastic (default: the model's)")
    pre.add_argument("--t-end", required=True,
                     type=bounded_float("--t-end", 0.0, limits.MAX_T_END_S, low_open=True,
                                        unit="s"),
                     help="end time, s (required)")
    pre.add_argument("--points", required=True,
                     type=bounded_int("--points", limits.MIN_POINTS, limits.MAX_POINTS),
                     help="output times from 0 to T (required)")
    pre.add_argument("--method", default="ssa", help="ode, ssa or lna (default: %(default)s)")
    pre.add_argument("--trajectories", default=1000,
                     type=bounded_int("--trajectories", 1, limits.MAX_TRAJECTORIES),
                     help="ssa trajectories (default: %(default)s)")
    pre.add_argument("--seed", type=seed, default=0, help="ssa seed (default: %(default)s)")
    pre.add_argument("--out", type=_path("--out"), required=True,
                     help="output folder (required)")


def run_overrides(args: argparse.Namespace) -> dict:
    """The scenario keys the ``run`` options set (options left out are absent)."""
    overrides = {
        "robots": args.robots,
        "puzzles": args.puzzles,
        "arena_radius": args.arena_radius,
        "strategy": args.strategy,
        "bond_prob": args.bond_prob,
        "duration_s": args.duration,
        "seed": args.seed,
        "literal": True if getattr(args, "literal", False) else None,
    }
    return {k: v for k, v in overrides.items() if v is not None}


def _cmd_run(args: argparse.Namespace) -> int:
    """``run``: :func:`abm.run`, then :meth:`abm.RunResult.write` into an atomic folder."""
    from abm import Scenario, run

    if args.config is not None:
        read_input_file(args.config, "--config")
    check_output_target(args.out)
    scenario = Scenario.from_toml(args.config, **run_overrides(args))
    if args.gui:
        from physics.display import require_display

        require_display()  # before PyBullet loads: without a display it exits the process
    if args.video:
        from abm.outputs.animation import ffmpeg_path

        ffmpeg_path()  # no ffmpeg: say so before the run, not after it
    result = run(scenario, progress=not args.quiet, frames=args.animate or args.video,
                 gui=args.gui, poses_every_s=args.poses_every)  # fmt: skip
    kept: list[str] = []
    with atomic_output_dir(args.out, kept=kept) as tmp:
        result.write(tmp, plot=not args.no_plot, animate=args.animate, video=args.video)
    summary = result.summary
    print(
        f"completed {summary['completed']} of {summary['possible']} "
        f"(yield {summary['yield']:.3f}) in {summary['sim_time_s']:.1f} simulated s, "
        f"{summary['real_time_factor']:.1f}x real time -> {args.out}"
    )
    _print_kept(args.out, kept)
    return 0


def _print_kept(out: Path, kept: list[str]) -> None:
    note = kept_note(out, kept)
    if note:
        print(note)


def _cmd_crn(args: argparse.Namespace) -> int:
    from reactions.commands import METHODS, solve, write_crn

    if args.method == "export":
        return _cmd_crn_export(args)
    if args.method not in METHODS:
        raise UsageError(
            f"unknown crn method {args.method!r}; valid: {', '.join(METHODS)}, export"
        )
    given = [f"--{n}" for n in ("sbml", "toml") if getattr(args, n) is not None]
    if given:
        raise UsageError(f"swarm-assembly crn {args.method}: {', '.join(given)} only with export")
    missing = [f"--{n.replace('_', '-')}" for n in ("t_end", "points", "out")
               if getattr(args, n) is None]  # fmt: skip
    if missing:
        raise UsageError(
            f"swarm-assembly crn {args.method}: the following arguments are required: "
            + ", ".join(missing)
        )
    source = _crn_source(args)
    check_output_target(args.out)
    result = solve(args.method, source, args.t_end, args.points, args.trajectories, args.seed)
    kept: list[str] = []
    label = args.network if args.network is not None else args.plan
    with atomic_output_dir(args.out, kept=kept) as tmp:
        write_crn(result, args.method, label, tmp)
    print(f"{args.method}: wrote moments.csv, summary.json and the plot to {args.out}")
    _print_kept(args.out, kept)
    return 0


DEFAULT_CRN_ROBOTS = 4
"""Robots of ``crn --plan --model robot`` without ``--robots`` (the report's)."""
DEFAULT_CRN_MODEL = "planned"
"""The network ``crn --plan`` builds without ``--model``."""


def _crn_source(args: argparse.Namespace):
    """The network file (``--network``) or the network built from ``--plan``."""
    from reactions.commands import MODELS, network_from_plan

    if (args.network is None) == (args.plan is None):
        raise UsageError("crn: give --network FILE or --plan FILE (one of them)")
    if args.network is not None:
        stray = [f"{f} {v}" for f, v in (("--puzzles", args.puzzles), ("--robots", args.robots),
                                         ("--model", args.model),
                                         ("--arena-radius", args.arena_radius))
                 if v is not None]  # fmt: skip
        if stray:
            raise UsageError(f"crn: {', '.join(stray)} only with --plan (a network file "
                             "has its own counts and rates); valid: --plan FILE, or --network "
                             "without them")
        read_input_file(args.network, "--network", fmt="network")
        return args.network
    model = DEFAULT_CRN_MODEL if args.model is None else args.model
    if model not in MODELS:
        raise UsageError(f"--model {model!r} is unknown; valid: {', '.join(MODELS)}")
    if args.puzzles is None:
        raise UsageError("crn --plan needs --puzzles K (puzzles' worth of base pieces)")
    if args.robots is not None and model != "robot":
        raise UsageError(f"crn: --robots {args.robots} only with --model robot (the "
                         f"{model} network has no robots); valid: --model robot, or no "
                         "--robots")
    read_input_file(args.plan, "--plan")
    robots = DEFAULT_CRN_ROBOTS if args.robots is None else args.robots
    return network_from_plan(args.plan, args.puzzles, model, robots, args.arena_radius)


def _cmd_crn_export(args: argparse.Namespace) -> int:
    """``crn export``: the network file as SBML (``--sbml``) and/or TOML (``--toml``)."""
    from reactions.commands import export_network

    unused = [f"--{n.replace('_', '-')}" for n in ("t_end", "points", "out")
              if getattr(args, n) is not None]  # fmt: skip
    if unused:
        raise UsageError(
            f"swarm-assembly crn export: {', '.join(unused)} not used; export writes --sbml "
            "and/or --toml"
        )
    targets = [(f"--{n}", getattr(args, n)) for n in ("sbml", "toml")
               if getattr(args, n) is not None]
    for option, path in targets:
        check_output_file(path, option)
    if len(targets) == 2 and os.path.abspath(args.sbml) == os.path.abspath(args.toml):
        raise UsageError(f"--sbml and --toml are the same file {str(args.sbml)!r}; valid: two "
                         "different files")
    source = _crn_source(args)
    written = export_network(source, sbml=args.sbml, toml=args.toml)
    print("export: wrote " + ", ".join(str(p) for p in written))
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from experiments.sweep import check_scheduler_address, closing_line, run_sweep

    read_input_file(args.config, "sweep config")
    check_output_target(args.out)
    if args.scheduler is not None:
        check_scheduler_address(args.scheduler)
        if args.workers is not None:
            raise UsageError(f"--workers {args.workers} is not used with --scheduler (the "
                             "scheduler's workers run the replicates); valid: one of them")
    summary = run_sweep(
        args.config,
        args.out,
        workers=args.workers,
        scheduler=args.scheduler,
        progress=not args.quiet,
        retry_errors=args.retry_errors,
    )
    print(closing_line(summary))
    return 0


def _check_results_folder(results: Path) -> None:
    """The report's folder exists, is writable, and its JSON files are readable objects."""
    import os

    text = str(results)
    if not text.strip():
        raise UsageError("results folder '' is empty; valid: a results folder")
    if not results.exists():
        raise UsageError(f"results folder {text!r} does not exist; valid: a results folder")
    if not results.is_dir():
        raise UsageError(f"results folder {text!r} is not a folder; valid: a results folder")
    if not os.access(results, os.W_OK | os.X_OK):
        raise UsageError(f"results folder {text!r} is not writable (report.html goes there)")
    for folder, dirs, files in os.walk(results):
        dirs[:] = [d for d in dirs if d not in ("parts", "__pycache__") and not d.startswith(".")]
        for name in ("findings.json", "summary.json", "sweep.json"):
            path = Path(folder) / name
            if name in files or name in dirs:
                data = read_input_file(path, name, fmt="json")
                if not isinstance(data, dict):
                    raise UsageError(f"{name} {str(path)!r} holds a {type(data).__name__}; "
                                     "valid: a JSON object")
                if name == "findings.json":
                    _check_findings(data, path)


FINDINGS_TYPES = {"title": str, "question": str, "settings": (str, dict, list), "findings": list,
                  "metrics": dict, "figures": list, "data": list, "configs": list, "smoke": bool}
"""Types of the findings.json keys the report shows (others are ignored)."""


def _check_findings(data: dict, path: Path) -> None:
    for key, kind in FINDINGS_TYPES.items():
        if key in data and not isinstance(data[key], kind):
            valid = kind.__name__ if isinstance(kind, type) else " or ".join(
                k.__name__ for k in kind)
            raise UsageError(f"findings.json {str(path)!r}: {key} = {data[key]!r:.40} is a "
                             f"{type(data[key]).__name__}; valid: a JSON {valid}")


def _cmd_report(args: argparse.Namespace) -> int:
    from experiments.report import build_report

    _check_results_folder(args.results)
    path = build_report(args.results)
    print(f"report: {path}")
    return 0


def _parse_sizes(text: str | None) -> list[int] | None:
    """Benchmark robot counts, each in [1, the scenario's largest population]."""
    from abm.scenario import MAX_ROBOTS as MAX_SIZE

    if text is None:
        return None
    try:
        sizes = [int(s) for s in text.split(",") if s.strip()]
    except ValueError:
        raise UsageError(f"--sizes must be comma-separated integers in [1, {MAX_SIZE}], "
                         f"got {text!r}") from None
    if not sizes or min(sizes) < 1 or max(sizes) > MAX_SIZE:
        raise UsageError(f"--sizes must be comma-separated integers in [1, {MAX_SIZE}], "
                         f"got {text!r}")
    return sizes


def _cmd_bench(args: argparse.Namespace) -> int:
    sizes = _parse_sizes(args.sizes)
    if args.target == "crn":
        from reactions.bench import main as bench_main

        bench_main(as_json=args.json)
    elif args.target == "physics":
        from physics.bench import main as bench_main

        bench_main(as_json=args.json, sizes=sizes)
    elif args.target == "abm":
        from abm.bench import main as bench_main

        bench_main(as_json=args.json, sizes=sizes)
    elif args.target == "sweep":
        from experiments.bench_sweep import main as bench_main

        bench_main()
    else:
        raise UsageError(f"unknown bench target {args.target!r}; valid: crn, physics, abm, sweep")
    return 0


def _cmd_plan(args: argparse.Namespace) -> int:
    from reactions.plan import load_plan, report_plan

    if args.plan is not None:
        read_input_file(args.plan, "--plan")
    from physics.puzzle import Puzzle, PuzzleError

    plan = load_plan(args.plan) if args.plan is not None else report_plan()
    try:
        puzzle = Puzzle(plan)
    except PuzzleError as err:
        raise UsageError(f"plan cannot be assembled by robots: {err}") from err
    if args.picture is not None:
        check_output_target(args.picture, "--picture")
    for bond in plan.bonds:
        print(bond.equation)
    for s in plan.species:
        comp = " + ".join(f"{n}x{b}" for b, n in plan.composition[s].items())
        print(f"species {s}: {comp}")
    print("finals: " + ", ".join(plan.finals))
    for t, faces in puzzle.faces.items():
        print(f"piece {t}: side magnets {', '.join(faces)}")
    for line in puzzle.describe():
        print(line)
    if args.picture is not None:
        from physics.render import render_puzzle_images

        kept: list[str] = []
        with atomic_output_dir(args.picture, kept=kept) as tmp:
            files = render_puzzle_images(tmp, puzzle)
        print(f"wrote {len(files)} pictures to {args.picture}")
        _print_kept(args.picture, kept)
    return 0


def _parse_pieces(text: str) -> dict[str, int]:
    out: dict[str, int] = {}
    for item in text.split(","):
        name, sep, count = item.partition("=")
        if not sep or not name.strip() or not count.strip().isdigit():
            raise UsageError(f"--pieces must look like 1=2,2=4 (species=count >= 0), got {text!r}")
        out[name.strip()] = int(count)
    return out


def _cmd_model(args: argparse.Namespace) -> int:
    from reactions import phase_model as pm
    from reactions.plan import load_plan

    if args.model_command is None:
        raise UsageError("swarm-assembly model: a command is required: calibrate, nominal, predict")
    if args.model_command in ("calibrate", "nominal"):
        check_output_file(args.out, "--out")
        plan = load_plan(args.plan) if args.plan else None
        if args.model_command == "calibrate":
            model = pm.calibrate(args.runs, plan, bootstrap=args.bootstrap, seed=args.seed,
                                 measure_pairing=not args.geometric_pairing)
        else:
            if args.strategy not in ("planned", "stochastic"):
                raise UsageError(
                    f"--strategy {args.strategy!r} is invalid; valid: planned, stochastic"
                )
            model = pm.nominal_model(plan, args.strategy)
        pm.save_model(model, args.out)
        print(f"model ({model.calibrated_on.get('kind')}, {model.calibrated_on.get('runs', 0)} "
              f"runs) -> {args.out}")
        print(pm.partner_summary(model))
        return 0
    if (args.puzzles is None) == (args.pieces is None):
        raise UsageError("swarm-assembly model predict: give --puzzles K or --pieces (one of them)")
    pieces = _parse_pieces(args.pieces) if args.pieces is not None else None
    model = pm.load_model(args.model)
    pred = pm.predict(model, args.robots, args.puzzles, pieces, args.arena_radius, args.strategy,
                      args.t_end, args.points, args.method, args.trajectories, args.seed)
    inputs = {"model": str(args.model), "robots": args.robots, "puzzles": args.puzzles,
              "pieces": pieces, "arena_radius": args.arena_radius,
              "strategy": args.strategy or model.strategy, "t_end": args.t_end,
              "points": args.points, "method": args.method,
              "trajectories": args.trajectories if args.method == "ssa" else None,
              "seed": args.seed}
    with atomic_output_dir(args.out) as tmp:
        pm.write_prediction(pred, tmp, inputs)
    print(f"model predict ({args.method}): completed {pred.completed_mean[-1]:.3f} "
          f"(sd {pred.completed_sd[-1]:.3f}) at {args.t_end:g} s -> {args.out}")
    return 0


COMMANDS: dict[str, Callable[[argparse.Namespace], int]] = {
    "run": _cmd_run,
    "crn": _cmd_crn,
    "sweep": _cmd_sweep,
    "report": _cmd_report,
    "bench": _cmd_bench,
    "plan": _cmd_plan,
    "model": _cmd_model,
}


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``swarm-assembly``; returns the exit status."""
    signals.install()
    try:
        args = build_parser().parse_args(argv)
        if args.version:
            from importlib.metadata import version

            print(version("swarm-assembly"))
            return 0
        if args.command is None:
            raise UsageError("swarm-assembly: a command is required: " + ", ".join(COMMANDS))
        status = COMMANDS[args.command](args)
        signals.raise_pending()  # a signal whose exception a library swallowed
        return status
    except ResumableError as err:
        print(f"error: {_one_line(err)}", file=sys.stderr)
        return EXIT_RESUMABLE
    except USER_ERRORS as err:
        print(f"error: {_one_line(err)}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt as err:
        print(f"interrupted by {signals.signal_name(err)}: {_interrupted_note(argv)}",
              file=sys.stderr)
        return signals.exit_status(err)


def _one_line(err: BaseException) -> str:
    return " ".join(str(err).split()) or type(err).__name__


def _interrupted_note(argv: Sequence[str] | None) -> str:
    words = list(sys.argv[1:] if argv is None else argv)
    if "sweep" in words[:1]:
        return "finished replicates are kept; run the same command again to resume"
    return "nothing half-written is left; files already in --out are kept"


if __name__ == "__main__":
    sys.exit(main())
