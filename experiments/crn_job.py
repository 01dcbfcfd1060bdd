"""Reaction-network replicates (``kind = "crn"``): one exact SSA trajectory each.

Job keys (the ``[base]`` table of a sweep, every key optional)::

    network = "planned"         # "planned" | "stochastic" | "robot" | "path/to/net.toml"
    plan = "plan.toml"          # assembly plan (default: the report's)
    puzzles = 1                 # K puzzles' worth of base pieces; or a [pieces] table
    robots = 4                  # robot network only
    arena_radius = 0.9          # m, for the geometric default rates
    rate = 0.02                 # planned: bond rate constant (1/s per pair), or a per-bond table
    bond_probability = 0.5      # stochastic: per bond (table) or one value
    encounter_rate = 0.02       # stochastic: encounter constant (1/s per pair)
    detachment_rate = 0.001     # stochastic: 1/s, per bond (table) or one value
    pickup_rate = 0.04          # robot: pick-up constant (1/s per pair)
    bond_rate = 0.02            # robot: bond constant per pair of carrying robots
    t_end = 1200.0              # simulated seconds
    points = 121                # species samples from 0 to t_end inclusive
    completion_time = "exact"   # "exact" (event log) | "grid" (first sample at the end count)
    [initial]                   # override initial counts (any network species)

Rate constants not given default to the geometric ones of
:func:`reactions.builders.geometric_rates` for ``arena_radius`` (no free
parameter). For a network file, the rates and initial counts are the file's
(``initial`` still overrides) and the yield counts the plan's final species.

A replicate reports ``completed`` (final products at ``t_end``), ``yield``
(completed over the finals the base pieces allow; null, NaN in the tables,
when they allow none: a network file without the plan's base pieces),
``completion_time_s``
(with ``completion_time = "exact"`` the time of the last reaction that made a
final product, from the event log; with ``"grid"`` the first sample at the
final count, which avoids recording every event of a long reversible run)
and a species table in which a plan species counts free and carried copies
together (as the robot simulation counts them), plus the robot
species ``idle`` and ``carrying_<s>`` of the robot network.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from experiments.errors import ConfigError

NETWORK_KINDS = ("planned", "stochastic", "robot")
KEYS = ("network", "plan", "puzzles", "pieces", "robots", "arena_radius", "rate",
        "bond_probability", "encounter_rate", "detachment_rate", "pickup_rate", "bond_rate",
        "t_end", "points", "initial", "completion_time")
DEFAULTS = {"network": "planned", "puzzles": 1, "robots": 4, "t_end": 1200.0, "points": 121,
            "bond_probability": 0.5, "detachment_rate": 0.001}


def _plan(job: Mapping[str, Any], base_dir: Path):
    from reactions.plan import load_plan, report_plan

    if "plan" not in job:
        return report_plan()
    path = Path(job["plan"])
    return load_plan(path if path.is_absolute() else base_dir / path)


def build_crn(job: Mapping[str, Any], base_dir: Path):
    """The network and plan a crn job describes.

    Args:
        job: The job keys (module docstring).
        base_dir: Directory that relative paths resolve against.

    Returns:
        ``(network, plan)``.

    Raises:
        ConfigError: Unknown keys or bad values; reaction errors pass through
            (they are ``ValueError`` and name the bad value).
    """
    from reactions import builders
    from reactions.network import load_network

    unknown = sorted(set(job) - set(KEYS))
    if unknown:
        raise ConfigError(f"unknown crn job key {unknown[0]!r}; valid: {', '.join(KEYS)}")
    if "pieces" in job and "puzzles" in job:
        raise ConfigError("give either 'puzzles' or a [pieces] table, not both")
    counts: int | dict[str, int] = (dict(job["pieces"]) if "pieces" in job
                                    else job.get("puzzles", DEFAULTS["puzzles"]))
    job = {**DEFAULTS, **job}
    plan = _plan(job, base_dir)
    kind = job["network"]
    if not isinstance(kind, str):
        raise ConfigError(f"network = {kind!r}: must be one of {NETWORK_KINDS} or a .toml path")
    geo = builders.geometric_rates(job.get("arena_radius", builders.DEFAULT_CIRCUMRADIUS))
    if kind == "planned":
        net = builders.planned_network(plan, counts, job.get("rate", geo["bond"]))
    elif kind == "stochastic":
        net = builders.stochastic_network(plan, counts, job["bond_probability"],
                                          job.get("encounter_rate", geo["bond"]),
                                          job["detachment_rate"])
    elif kind == "robot":
        net = builders.robot_network(plan, counts, job["robots"],
                                     job.get("pickup_rate", geo["pickup"]),
                                     job.get("bond_rate", geo["bond"]))
    elif kind.endswith(".toml"):
        path = Path(kind)
        net = load_network(path if path.is_absolute() else base_dir / path)
    else:
        raise ConfigError(f"network = {kind!r}: must be one of {', '.join(NETWORK_KINDS)} "
                          "or a path ending in .toml")
    if "initial" in job:
        if not isinstance(job["initial"], Mapping):
            raise ConfigError(f"initial = {job['initial']!r}: must be a table species -> count")
        net = net.with_initial({str(k): v for k, v in job["initial"].items()})
    from reactions.limits import MAX_POINTS, MAX_T_END_S, MIN_POINTS

    t_end, points = job["t_end"], job["points"]
    if isinstance(t_end, bool) or not isinstance(t_end, int | float) or not (
            0 < t_end <= MAX_T_END_S and math.isfinite(t_end)):
        raise ConfigError(f"t_end = {t_end!r}: must be a number in (0, {MAX_T_END_S:g}] "
                          "(seconds)")
    if (isinstance(points, bool) or not isinstance(points, int)
            or not MIN_POINTS <= points <= MAX_POINTS):
        raise ConfigError(f"points = {points!r}: must be an integer in [{MIN_POINTS}, "
                          f"{MAX_POINTS}]")
    if job.get("completion_time", "exact") not in ("exact", "grid"):
        raise ConfigError(f"completion_time = {job['completion_time']!r}: must be 'exact' or "
                          "'grid'")
    return net, plan


def validate_crn_job(job: Mapping[str, Any], base_dir: Path) -> None:
    """Build the job's network once, raising on any bad key or value."""
    build_crn(job, base_dir)


def _base_content(plan, net) -> dict[str, int]:
    """Base pieces in the initial state, counting carried and bonded pieces."""
    from reactions.builders import CARRY_PREFIX

    totals = dict.fromkeys(plan.base_species, 0)
    for s, n in net.initial_counts().items():
        name = s[len(CARRY_PREFIX):] if s.startswith(CARRY_PREFIX) else s
        for b, c in plan.composition.get(name, {}).items():
            totals[b] += c * n
    return totals


def plan_species_counts(plan, species: tuple[str, ...],
                        counts: np.ndarray) -> dict[str, np.ndarray]:
    """Columns per plan species (free + carried) and per robot species."""
    from reactions.builders import CARRY_PREFIX

    index = {s: i for i, s in enumerate(species)}
    out: dict[str, np.ndarray] = {}
    for s in plan.species:
        col = np.zeros(counts.shape[0], dtype=np.int64)
        for name in (s, f"{CARRY_PREFIX}{s}"):
            if name in index:
                col = col + counts[:, index[name]]
        out[s] = col
    for s in species:
        if s not in plan.species:
            out[s] = counts[:, index[s]].astype(np.int64)
    return out


def run_crn_job(job: Mapping[str, Any], seed: int, base_dir: Path,
                events: bool = False) -> dict[str, Any]:
    """Run one SSA trajectory of a crn job.

    Args:
        job: The job keys (module docstring).
        seed: The replicate's seed.
        base_dir: Directory that relative paths resolve against.
        events: Also return the reaction firings as an event table.

    Returns:
        ``completed``, ``yield``, ``completion_time_s``, ``sim_time_s``,
        ``species_table`` and (with ``events``) ``events_table``.
    """
    from reactions.ssa import simulate_ssa, time_grid

    net, plan = build_crn(job, base_dir)
    full = {**DEFAULTS, **job}
    times = time_grid(float(full["t_end"]), int(full["points"]))
    exact = full.get("completion_time", "exact") == "exact"
    res = simulate_ssa(net, times, 1, seed, quantiles=None, event_log=exact or events)
    counts = np.rint(res.mean).astype(np.int64)
    columns = plan_species_counts(plan, net.species, counts)
    finals = [s for s in plan.finals if s in columns]
    completed = int(sum(columns[s][-1] for s in finals))
    possible = plan.max_products(_base_content(plan, net))
    final_count = sum(columns[s] for s in finals) if finals else np.zeros(times.size, int)
    completion = None
    if completed > 0 and exact:
        log = res.event_logs[0]
        final_idx = [net.index[s] for s in plan.finals if s in net.index]
        makes_final = net.stoichiometry[:, final_idx].sum(axis=1) > 0
        fired = log.times[makes_final[log.reactions]]
        completion = float(fired[-1]) if fired.size else None
    elif completed > 0:
        completion = float(times[np.argmax(final_count == final_count[-1])])
    names = list(columns)
    species_table = pd.DataFrame({
        "time_s": np.repeat(times, len(names)),
        "species": np.tile(np.array(names, dtype=object), times.size),
        "count": np.stack([columns[s] for s in names], axis=1).reshape(-1),
    })
    out: dict[str, Any] = {
        "completed": completed, "yield": completed / possible if possible else None,
        "possible": possible,
        "completion_time_s": completion, "sim_time_s": float(times[-1]),
        "species_table": species_table}
    if events:
        log = res.event_logs[0]
        out["events_table"] = pd.DataFrame({
            "time_s": log.times, "kind": "reaction",
            "reaction": np.array([net.reactions[j].name for j in log.reactions], dtype=object)})
    return out
