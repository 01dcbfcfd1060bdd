"""Robot-simulation replicates (``kind = "abm"``): one ``run_scenario`` each.

The ``[base]`` table holds the keys of ``abm.scenario.Scenario``'s TOML layout
(``robots``, ``puzzles`` or ``[pieces]``, ``arena_radius``, ``strategy``,
``duration_s``, ``sample_interval_s``, ``plan``, ``bond_prob``, ``[faults]``,
...) except ``seed``, which each replicate gets from the sweep's root seed.
Relative ``plan`` paths resolve against the sweep config's folder. The run
writes nothing (``out_dir=None``) and returns its tables.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from experiments.errors import ConfigError


def build_scenario(job: Mapping[str, Any], seed: int, base_dir: Path):
    """The ``abm.scenario.Scenario`` of a job with the replicate's seed.

    Raises:
        ConfigError: If the job sets ``seed``; scenario errors pass through.
    """
    from abm.scenario import SCENARIO_KEYS, Scenario

    if "seed" in job:
        raise ConfigError("base.seed is set per replicate from the sweep's root seed; remove it")
    unknown = sorted(set(job) - SCENARIO_KEYS)
    if unknown:  # the scenario's own message would list seed, which a sweep sets itself
        raise ConfigError(f"unknown scenario keys {unknown}; valid: "
                          f"{sorted(SCENARIO_KEYS - {'seed'})}")
    return Scenario.from_dict({**job, "seed": int(seed)}, base_dir=base_dir)


def validate_abm_job(job: Mapping[str, Any], base_dir: Path) -> None:
    """Build the job's scenario once (seed 0), raising on any bad key or value."""
    scenario = build_scenario(job, 0, base_dir)
    if scenario.strategy == "stochastic":
        require_stochastic()


def plan_key(value: Any) -> str:
    """The key of a sweep's ``plan`` value (a path string or an inline table) in
    ``sweep.json``'s ``plans``: the value as canonical JSON (``reactions.phase_calibrate``
    reads the record with the same key)."""
    import json

    return json.dumps(value, sort_keys=True, default=str)


def recorded_plans(base: Mapping[str, Any], grid: Mapping[str, Any],
                   base_dir: Path) -> dict[str, dict]:
    """Every plan a sweep's runs use, resolved and inlined, by :func:`plan_key`.

    ``sweep.json`` keeps them, so a plan file moved or edited after the sweep
    does not change what the folder says its runs used.
    """
    from abm.scenario import plan_table, resolve_plan

    values = [base.get("plan"), *grid.get("plan", [])]
    return {plan_key(v): plan_table(resolve_plan(v, base_dir)) for v in values if v is not None}


def stochastic_available() -> bool:
    """Whether this build of ``abm`` can run the stochastic strategy.

    True when ``abm.controllers.stochastic`` exists and ``abm.engine.simulation``
    lists ``"stochastic"`` among its runnable strategies (where it says).
    """
    import importlib
    import importlib.util

    if importlib.util.find_spec("abm.controllers.stochastic") is None:
        return False
    simulation = importlib.import_module("abm.engine.simulation")
    runnable = getattr(simulation, "RUNNABLE_STRATEGIES", None)
    return runnable is None or "stochastic" in runnable


def require_stochastic() -> None:
    """Raise a clear error if the stochastic strategy cannot run yet.

    Raises:
        ConfigError: If :func:`stochastic_available` is False.
    """
    if not stochastic_available():
        raise ConfigError("strategy 'stochastic' cannot run in this build of abm (its "
                          "collision bonding has not landed); valid: planned")


def run_abm_job(job: Mapping[str, Any], seed: int, base_dir: Path,
                events: bool = False) -> dict[str, Any]:
    """Run one robot simulation and return its summary with its tables.

    Args:
        job: Scenario keys.
        seed: The replicate's seed.
        base_dir: Directory that relative paths resolve against.
        events: Keep the event table.

    Returns:
        The summary of ``abm.results.run_scenario`` (``completed``,
        ``yield``, ``completion_time_s``, ``sim_time_s``, ``species_table``,
        ``events_table``).
    """
    from abm.results import run_scenario

    scenario = build_scenario(job, seed, base_dir)
    summary = dict(run_scenario(scenario, None, animate=False, plot=False, progress=False))
    summary.setdefault("possible", scenario.possible)
    if not events:
        summary.pop("events_table", None)
    return summary
