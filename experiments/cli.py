"""The ``swarm-assembly`` command line.

Subcommands:

* ``run``: the agent-based simulation (the report's scenario by default);
* ``crn``: a reaction network by ODE, SSA or LNA;
* ``sweep``: a grid of scenarios crossed with replicates, local or on Dask;
* ``report``: one offline HTML page from a results folder;
* ``bench``: the benchmarks of the reaction, physics and robot layers;
* ``plan``: print (and validate) an assembly plan;
* ``model``: phase-resolved reaction models of the robots: ``calibrate``
  from event logs, ``nominal`` (geometry only), ``predict`` a population.

Every error a user can cause ends as one line on stderr naming the bad
value and what is valid, with exit status 2 and no traceback. Commands that
write a folder write it atomically (:mod:`experiments.outputs`): on error
nothing is left behind and nothing already there is lost.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from abm.errors import AbmError
from experiments.errors import ExperimentError
from experiments.outputs import atomic_output_dir
from physics.errors import PhysicsError
from reactions.errors import ReactionsError

USER_ERRORS = (ReactionsError, PhysicsError, AbmError, ExperimentError)
"""Error families that are the user's doing: reported in one line, exit 2."""

EXIT_USAGE = 2


class UsageError(ExperimentError):
    """Bad command-line usage."""


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line and exit status 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(f"{self.prog}: {message}")


def _int_at_least(low: int, name: str) -> Callable[[str], int]:
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{name} must be an integer >= {low}, got {text!r}"
            ) from None
        if value < low:
            raise argparse.ArgumentTypeError(f"{name} must be an integer >= {low}, got {value}")
        return value

    return parse


def _positive_float(name: str) -> Callable[[str], float]:
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number > 0, got {text!r}") from None
        if not math.isfinite(value) or value <= 0:
            raise argparse.ArgumentTypeError(f"{name} must be a finite number > 0, got {text}")
        return value

    return parse


def _probability(name: str) -> Callable[[str], float]:
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{name} must be a probability in [0, 1], got {text!r}"
            ) from None
        if not 0.0 <= value <= 1.0:
            raise argparse.ArgumentTypeError(f"{name} must be a probability in [0, 1], got {text}")
        return value

    return parse


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--seed must be an integer >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"--seed must be an integer >= 0, got {value}")
    return value


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser (exposed for the docs and the tests)."""
    parser = _Parser(
        prog="swarm-assembly",
        description="Swarm-robotic assembly: robots on PyBullet + SimPy, and reaction networks.",
    )
    parser.add_argument("--version", action="store_true", help="print the version and exit")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)

    run = sub.add_parser("run", help="run the agent-based simulation (default: the report's)")
    run.add_argument("--config", type=Path, help="scenario TOML file")
    run.add_argument("--robots", type=_int_at_least(1, "--robots"))
    run.add_argument("--puzzles", type=_int_at_least(0, "--puzzles"))
    run.add_argument("--arena-radius", type=_positive_float("--arena-radius"))
    run.add_argument("--strategy", help="planned (the report's) or stochastic")
    run.add_argument(
        "--bond-prob",
        type=_probability("--bond-prob"),
        help="stochastic strategy: every reaction's bond probability",
    )
    run.add_argument("--duration", type=_positive_float("--duration"), help="simulated seconds")
    run.add_argument("--seed", type=_seed)
    run.add_argument("--animate", action="store_true", help="also write run.gif")
    run.add_argument("--no-plot", action="store_true", help="do not write yield.png")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.add_argument("--out", type=Path, required=True, help="output folder")

    crn = sub.add_parser("crn", help="solve a reaction network (ODE, SSA or LNA)")
    crn.add_argument("method", help="ode, ssa or lna")
    crn.add_argument("--network", type=Path, required=True, help="network TOML file")
    crn.add_argument("--t-end", type=_positive_float("--t-end"), required=True, help="end time, s")
    crn.add_argument("--points", type=_int_at_least(1, "--points"), required=True)
    crn.add_argument("--trajectories", type=_int_at_least(1, "--trajectories"), default=1000)
    crn.add_argument("--seed", type=_seed, default=0)
    crn.add_argument("--out", type=Path, required=True, help="output folder")

    sweep = sub.add_parser("sweep", help="a parameter grid crossed with replicates")
    sweep.add_argument("config", type=Path, help="sweep TOML file")
    sweep.add_argument("--out", type=Path, required=True, help="results folder (resumable)")
    sweep.add_argument("--workers", type=_int_at_least(1, "--workers"))
    sweep.add_argument("--scheduler", help="address of a running Dask scheduler, tcp://host:port")
    sweep.add_argument("--quiet", action="store_true", help="no progress bar")

    report = sub.add_parser("report", help="one offline HTML page from a results folder")
    report.add_argument("results", type=Path)

    bench = sub.add_parser("bench", help="benchmarks: crn, physics, abm, sweep")
    bench.add_argument("target", help="crn, physics, abm or sweep")
    bench.add_argument("--json", action="store_true", help="machine-readable output")
    bench.add_argument("--sizes", help="comma-separated robot counts (physics, abm)")

    plan = sub.add_parser("plan", help="print and validate an assembly plan")
    plan.add_argument("--plan", type=Path, help="plan TOML file (default: the report's)")
    _add_model_parser(sub)
    return parser


def _add_model_parser(sub) -> None:
    model = sub.add_parser("model", help="phase-resolved reaction models of the robots")
    msub = model.add_subparsers(dest="model_command", parser_class=_Parser)
    cal = msub.add_parser("calibrate", help="measure every phase from event logs")
    cal.add_argument("runs", type=Path, nargs="+", help="run folders or sweep folders (events)")
    cal.add_argument("--out", type=Path, required=True, help="model file to write (TOML)")
    cal.add_argument("--plan", type=Path, help="plan TOML file (default: the report's)")
    cal.add_argument("--bootstrap", type=_int_at_least(1, "--bootstrap"), default=1000)
    cal.add_argument("--seed", type=_seed, default=0)
    nom = msub.add_parser("nominal", help="geometry-only model (nominal controller phases)")
    nom.add_argument("--out", type=Path, required=True, help="model file to write (TOML)")
    nom.add_argument("--plan", type=Path, help="plan TOML file (default: the report's)")
    nom.add_argument("--strategy", default="planned", help="planned or stochastic")
    pre = msub.add_parser("predict", help="predict a population from a model file")
    pre.add_argument("model", type=Path, help="model file (TOML)")
    pre.add_argument("--robots", type=_int_at_least(1, "--robots"), required=True)
    pre.add_argument("--puzzles", type=_int_at_least(0, "--puzzles"))
    pre.add_argument("--pieces", help="base piece counts, e.g. 1=2,2=4,3=2,4=2")
    pre.add_argument("--arena-radius", type=_positive_float("--arena-radius"))
    pre.add_argument("--strategy", help="planned or stochastic (default: the model's)")
    pre.add_argument("--t-end", type=_positive_float("--t-end"), required=True, help="s")
    pre.add_argument("--points", type=_int_at_least(1, "--points"), required=True)
    pre.add_argument("--method", default="ssa", help="ode, ssa or lna")
    pre.add_argument("--trajectories", type=_int_at_least(1, "--trajectories"), default=1000)
    pre.add_argument("--seed", type=_seed, default=0)
    pre.add_argument("--out", type=Path, required=True, help="output folder")


def _cmd_run(args: argparse.Namespace) -> int:
    from abm.engine.simulation import run_scenario
    from abm.scenario import Scenario

    overrides = {
        "robots": args.robots,
        "puzzles": args.puzzles,
        "arena_radius": args.arena_radius,
        "strategy": args.strategy,
        "bond_prob": args.bond_prob,
        "duration_s": args.duration,
        "seed": args.seed,
    }
    overrides = {k: v for k, v in overrides.items() if v is not None}
    scenario = Scenario.from_toml(args.config, **overrides)
    with atomic_output_dir(args.out) as tmp:
        summary = run_scenario(
            scenario, tmp, animate=args.animate, plot=not args.no_plot, progress=not args.quiet
        )
    print(
        f"completed {summary['completed']} of {summary.get('possible', '?')} "
        f"(yield {summary['yield']:.3f}) in {summary['sim_time_s']:.1f} simulated s, "
        f"{summary['real_time_factor']:.1f}x real time -> {args.out}"
    )
    return 0


def _cmd_crn(args: argparse.Namespace) -> int:
    from reactions.commands import run_crn

    with atomic_output_dir(args.out) as tmp:
        run_crn(
            args.method, args.network, args.t_end, args.points, args.trajectories, args.seed, tmp
        )
    print(f"{args.method}: wrote moments.csv, summary.json and the plot to {args.out}")
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from experiments.sweep import run_sweep

    run_sweep(
        args.config,
        args.out,
        workers=args.workers,
        scheduler=args.scheduler,
        progress=not args.quiet,
    )
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from experiments.report import build_report

    path = build_report(args.results)
    print(f"report: {path}")
    return 0


def _parse_sizes(text: str | None) -> list[int] | None:
    if text is None:
        return None
    try:
        sizes = [int(s) for s in text.split(",") if s.strip()]
    except ValueError:
        raise UsageError(f"--sizes must be comma-separated integers >= 1, got {text!r}") from None
    if not sizes or min(sizes) < 1:
        raise UsageError(f"--sizes must be comma-separated integers >= 1, got {text!r}")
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

    plan = load_plan(args.plan) if args.plan else report_plan()
    for bond in plan.bonds:
        print(bond.equation)
    for s in plan.species:
        comp = " + ".join(f"{n}x{b}" for b, n in plan.composition[s].items())
        print(f"species {s}: {comp}")
    print("finals: " + ", ".join(plan.finals))
    return 0


def _parse_pieces(text: str) -> dict[str, int]:
    out: dict[str, int] = {}
    for item in text.split(","):
        name, sep, count = item.partition("=")
        if not sep or not name.strip() or not count.strip().isdigit():
            raise UsageError(f"--pieces must look like 1=2,2=4 (species=count >= 0), got {text!r}")
        out[name.strip()] = int(count)
    return out


def _model_file_target(path: Path) -> None:
    if path.is_dir() or not path.parent.is_dir():
        raise UsageError(f"--out {str(path)!r} must be a file in an existing folder")


def _cmd_model(args: argparse.Namespace) -> int:
    from reactions import phase_model as pm
    from reactions.plan import load_plan

    if args.model_command is None:
        raise UsageError("swarm-assembly model: a command is required: calibrate, nominal, predict")
    if args.model_command in ("calibrate", "nominal"):
        _model_file_target(args.out)
        plan = load_plan(args.plan) if args.plan else None
        if args.model_command == "calibrate":
            model = pm.calibrate(args.runs, plan, bootstrap=args.bootstrap, seed=args.seed)
        else:
            if args.strategy not in ("planned", "stochastic"):
                raise UsageError(
                    f"--strategy {args.strategy!r} is invalid; valid: planned, stochastic"
                )
            model = pm.nominal_model(plan, args.strategy)
        pm.save_model(model, args.out)
        print(f"model ({model.calibrated_on.get('kind')}, {model.calibrated_on.get('runs', 0)} "
              f"runs) -> {args.out}")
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
    try:
        args = build_parser().parse_args(argv)
        if args.version:
            from importlib.metadata import version

            print(version("swarm-assembly"))
            return 0
        if args.command is None:
            raise UsageError("swarm-assembly: a command is required: " + ", ".join(COMMANDS))
        return COMMANDS[args.command](args)
    except USER_ERRORS as err:
        message = " ".join(str(err).split()) or type(err).__name__
        print(f"error: {message}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
