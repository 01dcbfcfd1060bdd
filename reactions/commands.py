"""The ``swarm-assembly crn`` command: solve a network file and write its moments.

The network file is TOML or SBML (:func:`reactions.network.load_network`).

:func:`run_crn` writes into an existing (empty) folder:

* ``moments.csv``: ``time_s,species,mean,sd``; K rows per species, times
  from 0 to T inclusive; ``sd`` is the sample standard deviation over the
  trajectories (ssa), the LNA's (lna) or 0 (ode). Floats are written with
  ``repr`` (shortest round-trip form), so the same seed gives the same bytes.
* ``summary.json``: the run's parameters and final means/sds.
* ``<method>.png``: counts against time with +/- 1 sd bands.

:func:`export_network` (``crn export``) writes a network file as SBML
and/or TOML instead.
"""

from __future__ import annotations

import json
import time
import tomllib
from pathlib import Path

import numpy as np

from reactions.errors import ReactionsError, SolverError
from reactions.network import ReactionNetwork, load_network, network_from_dict, network_to_toml
from reactions.ssa import time_grid

METHODS = ("ode", "ssa", "lna")


def _check_int(name: str, value: object, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise SolverError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


MODELS = ("planned", "stochastic", "robot")
"""Networks ``crn --plan`` builds: the plan's bonds (planned, stochastic) or its robots."""


def network_from_plan(plan_path: Path, puzzles: int, model: str = "planned", robots: int = 4,
                      arena_radius: float | None = None):  # fmt: skip
    """The reaction network of a plan file, with rate constants from geometry.

    Args:
        plan_path: Plan TOML file (the same file a robot run reads).
        puzzles: Puzzles' worth of base pieces.
        model: ``planned`` (irreversible bonds), ``stochastic`` (reversible, bond
            probability 0.5 and the robot simulation's default detachment rate)
            or ``robot`` (robot-level: idle and carrying robots).
        robots: Robots of the robot-level model.
        arena_radius: Arena circumradius (m) for the encounter constants
            (default: the report's arena).

    Raises:
        SolverError: an unknown model; PlanError: a bad plan file.
    """
    from reactions.builders import (
        DEFAULT_CIRCUMRADIUS,
        geometric_rates,
        planned_network,
        robot_network,
        stochastic_network,
    )
    from reactions.plan import load_plan

    if model not in MODELS:
        raise SolverError(f"unknown model {model!r}; valid: {', '.join(MODELS)}")
    plan = load_plan(plan_path)
    k = geometric_rates(DEFAULT_CIRCUMRADIUS if arena_radius is None else float(arena_radius))
    if model == "planned":
        return planned_network(plan, puzzles, k["bond"])
    if model == "stochastic":
        return stochastic_network(plan, puzzles, 0.5, k["bond"], DEFAULT_DETACHMENT_RATE)
    return robot_network(plan, puzzles, robots, k["pickup"], k["bond"])


DEFAULT_DETACHMENT_RATE = 3.125e-4
"""Detachment rate (1/s) of ``crn --plan --model stochastic``: the robot
simulation's default (a mean bond life of 53 minutes)."""


def solve(method: str, network_path, t_end: float, points: int, trajectories: int,
          seed: int) -> dict:  # fmt: skip
    """Validate the inputs and solve; returns times, species, mean, sd and run facts.

    Raises:
        SolverError: bad method, T, points (>= 2), trajectories or seed, or a
            solution that is not finite (an explosive network).
        NetworkError: missing, unparsable or invalid network file.
    """
    if method not in METHODS:
        raise SolverError(f"unknown method {method!r}; valid: {', '.join(METHODS)}")
    times = time_grid(t_end, points)
    trajectories = _check_int("trajectories", trajectories, 1)
    seed = _check_int("seed", seed, 0)
    net = network_path if isinstance(network_path, ReactionNetwork) else load_network(network_path)
    start = time.perf_counter()
    facts: dict = {}
    if method == "ode":
        from reactions.ode import solve_ode

        res = solve_ode(net, times)
        mean, sd = res.counts, np.zeros_like(res.counts)
        facts["ode_method"] = res.method
    elif method == "lna":
        from reactions.lna import solve_lna

        res = solve_lna(net, times)
        mean, sd = res.mean, res.sd
        facts["ode_method"] = res.method
    else:
        from reactions.ssa import simulate_ssa

        res = simulate_ssa(net, times, trajectories, seed)
        mean, sd = res.mean, res.sd
        facts["events"] = res.events
        facts["quantiles"] = {
            f"{q:g}": dict(zip(net.species, map(_num, res.quantiles[i, -1]), strict=True))
            for i, q in enumerate(res.quantile_levels)
        }
    facts["solve_s"] = time.perf_counter() - start
    bad = ~(np.isfinite(mean) & np.isfinite(sd))
    if bad.any():
        k, i = map(int, np.argwhere(bad)[0])
        raise SolverError(
            f"{method} gave a non-finite {net.species[i]} count at t = {float(times[k]):g} s "
            "(the network grows without bound); valid: a network whose counts stay finite "
            "up to t_end, or a smaller t_end"
        )
    return {"net": net, "times": times, "mean": mean, "sd": sd, "facts": facts,
            "trajectories": trajectories, "seed": seed}  # fmt: skip


def _num(v: float) -> float | None:
    return None if not np.isfinite(v) else float(v)


def write_moments(path: Path, times: np.ndarray, species: tuple[str, ...],
                  mean: np.ndarray, sd: np.ndarray) -> None:  # fmt: skip
    """Write ``moments.csv`` deterministically (``repr`` floats, time-major rows)."""
    lines = ["time_s,species,mean,sd"]
    for k, t in enumerate(times):
        for i, s in enumerate(species):
            lines.append(f"{float(t)!r},{s},{float(mean[k, i])!r},{float(sd[k, i])!r}")
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def plot_moments(path: Path, method: str, times: np.ndarray, species: tuple[str, ...],
                 mean: np.ndarray, sd: np.ndarray) -> None:  # fmt: skip
    """Counts against time, one line per species, with +/- 1 sd bands."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=100)
    for i, s in enumerate(species):
        (line,) = ax.plot(times, mean[:, i], label=s)
        if np.any(sd[:, i] > 0):
            ax.fill_between(times, mean[:, i] - sd[:, i], mean[:, i] + sd[:, i],
                            color=line.get_color(), alpha=0.2, linewidth=0)  # fmt: skip
    ax.set_xlabel("time (s)")
    ax.set_ylabel("count (molecules / pieces)")
    band = "" if method == "ode" else " (bands: ±1 sd)"
    ax.set_title(f"{method.upper()} mean counts{band}")
    ax.legend(title="species", fontsize="small", ncol=2)
    fig.tight_layout()
    fig.savefig(path, metadata={"Software": None})
    plt.close(fig)


def run_crn(method: str, network_path: Path, t_end: float, points: int, trajectories: int,
            seed: int, out_dir: Path) -> dict:  # fmt: skip
    """Solve a network file by ``ode``, ``ssa`` or ``lna`` and write the outputs.

    Args:
        method: ``"ode"``, ``"ssa"`` or ``"lna"``.
        network_path: Network TOML file.
        t_end: End time T (s), > 0.
        points: Number K of output times (>= 2), from 0 to T inclusive.
        trajectories: SSA trajectories (>= 1; checked but unused by ode/lna).
        seed: SSA seed (int >= 0).
        out_dir: Existing folder to write into.

    Returns:
        The summary dict (also written as ``summary.json``).

    Raises:
        ReactionsError: a one-line message naming the bad value (nothing is
            written before all inputs are valid).
    """
    r = solve(method, Path(network_path), t_end, points, trajectories, seed)
    return write_crn(r, method, network_path, out_dir)


def write_crn(r: dict, method: str, network_path: Path, out_dir: Path) -> dict:
    """Write the outputs of a :func:`solve` result into ``out_dir``; return the summary."""
    net, times, mean, sd = r["net"], r["times"], r["mean"], r["sd"]
    out_dir = Path(out_dir)
    write_moments(out_dir / "moments.csv", times, net.species, mean, sd)
    plot_moments(out_dir / f"{method}.png", method, times, net.species, mean, sd)
    summary = {
        "method": method,
        "network": str(network_path),
        "species": list(net.species),
        "reactions": [{"equation": x.equation, "rate": x.rate} for x in net.reactions],
        "initial": net.initial_counts(),
        "t_end_s": float(times[-1]),
        "points": int(times.size),
        "trajectories": r["trajectories"] if method == "ssa" else None,
        "seed": r["seed"] if method == "ssa" else None,
        "final_mean": dict(zip(net.species, map(float, mean[-1]), strict=True)),
        "final_sd": dict(zip(net.species, map(float, sd[-1]), strict=True)),
        **r["facts"],
        "files": ["moments.csv", "summary.json", f"{method}.png"],
    }
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    return summary


def _output_file(path: Path, flag: str) -> Path:
    path = Path(path)
    if path.is_dir():
        raise ReactionsError(f"{flag} {str(path)!r} is a folder; give a file path")
    return path


def export_network(network_path: Path, sbml: Path | None = None,
                   toml: Path | None = None) -> list[Path]:  # fmt: skip
    """Write a network file (TOML or SBML) as SBML and/or as network TOML.

    Both documents are built and checked before either file is written, and
    each file is written atomically, so an error leaves nothing half-written.

    Args:
        network_path: The network file to read, or a network.
        sbml: SBML file to write (see :mod:`reactions.sbml`), or None.
        toml: Network TOML file to write, or None.

    Returns:
        The files written.

    Raises:
        ReactionsError: no output given, an output that is a folder, or a bad network.
    """
    from reactions.sbml import network_to_sbml, write_text_atomic

    if sbml is None and toml is None:
        raise ReactionsError("crn export needs --sbml OUT.xml and/or --toml OUT.toml")
    net = network_path if isinstance(network_path, ReactionNetwork) else load_network(network_path)
    texts: list[tuple[Path, str]] = []
    if sbml is not None:
        path = _output_file(sbml, "--sbml")
        texts.append((path, network_to_sbml(net, path.stem)))
    if toml is not None:
        path = _output_file(toml, "--toml")
        text = network_to_toml(net)
        network_from_dict(tomllib.loads(text), source=f"--toml {str(path)!r}")  # reloads as is
        texts.append((path, text))
    for path, text in texts:
        write_text_atomic(path, text)
    return [path for path, _ in texts]
