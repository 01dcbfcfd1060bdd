"""Experiments, sweeps and the command line of swarm-assembly."""

from pathlib import Path


def plans_dir() -> Path:
    """The folder of the shipped assembly plans (``experiments/plans/*.toml``)."""
    return Path(__file__).resolve().parent / "plans"
