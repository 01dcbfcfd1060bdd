"""Shared plumbing of the five experiments: configs, sweeps, tables, findings.

Each experiment ``experiments/exp_<name>.py`` has a sweep config
``experiments/configs/<name>.toml`` (its full setting) and a ``SMALL`` table
of overrides for the setting the test suite runs. :func:`run_experiment_sweep`
writes the effective config beside the results (so every result folder says
exactly what produced it), runs it with :func:`experiments.sweep.run_sweep`
and returns the consolidated tables.
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import os
import sys
import tomllib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import tomli_w

from experiments.sweep import run_sweep
from experiments.sweep_config import set_dotted

CONFIG_DIR = Path(__file__).resolve().parent / "configs"


@dataclass
class SweepTables:
    """The consolidated tables of one sweep.

    Attributes:
        folder: The sweep's output folder.
        replicates: ``replicates.parquet``.
        species: ``species.parquet``.
        events: ``events.parquet`` or ``None``.
    """

    folder: Path
    replicates: pd.DataFrame
    species: pd.DataFrame
    events: pd.DataFrame | None


def load_config(name: str) -> dict[str, Any]:
    """The full-setting sweep config ``configs/<name>.toml`` as plain data."""
    return tomllib.loads((CONFIG_DIR / f"{name}.toml").read_text(encoding="utf-8"))


def with_overrides(config: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """A copy of a config with dotted-key overrides (``"base.duration_s"``, ``"grid"``)."""
    out = copy.deepcopy(dict(config))
    for key, value in overrides.items():
        set_dotted(out, key, copy.deepcopy(value))
    return out


def toml_dumps(data: Mapping[str, Any]) -> str:
    """Write plain data (scalars, lists, nested tables; ``inf`` and ``nan`` too) as TOML.

    Written by tomli-w; a value TOML cannot hold (``None``, an object)
    raises ``TypeError``.
    """
    return tomli_w.dumps(_plain_tables(data))


def _plain_tables(value: Any) -> Any:
    """Tuples as lists and numpy scalars as Python ones, at any depth, for tomli-w."""
    if isinstance(value, Mapping):
        return {str(k): _plain_tables(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain_tables(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def run_experiment_sweep(config: Mapping[str, Any], out_dir: Path, name: str,
                         workers: int | None = None, progress: bool = False,
                         scheduler: str | None = None) -> SweepTables:
    """Write ``<out_dir>/<name>.toml``, run it into ``<out_dir>/<name>/``, load the tables.

    ``scheduler`` (``tcp://HOST:PORT``) runs the replicates on a Dask cluster
    instead of the local pool; the results are the same.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / f"{name}.toml"
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(toml_dumps(config), encoding="utf-8")
    os.replace(tmp, path)
    folder = out_dir / name
    run_sweep(path, folder, workers=workers, scheduler=scheduler, progress=progress)
    events = folder / "events.parquet"
    return SweepTables(folder, pd.read_parquet(folder / "replicates.parquet"),
                       pd.read_parquet(folder / "species.parquet"),
                       pd.read_parquet(events) if events.exists() else None)


def clean(value: Any) -> Any:
    """JSON-safe scalars (NaN -> None, numpy -> Python)."""
    if isinstance(value, dict):
        return {str(k): clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [clean(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_findings(out_dir: Path, title: str, settings: str, findings: list[dict],
                   metrics: Mapping[str, Any], *, question: str, small: bool,
                   figures: Sequence[str] = (), data: Sequence[str] = (),
                   configs: Sequence[str] = ()) -> Path:
    """Write ``findings.json`` (read by :func:`experiments.report.build_report`).

    Args:
        out_dir: The experiment's folder.
        title: ``"Experiment N: ..."``.
        settings: The settings in words.
        findings: Finding objects of :mod:`experiments.stats` (``text``,
            ``estimate``, ``ci_low``, ``ci_high``, ``n``, ``method``, ``status``).
        metrics: Further numbers (plain data).
        question: The question the experiment answers.
        small: Whether this was the small (smoke-test) setting.
        figures: The figures to show, relative to ``out_dir`` (PNG).
        data: Data files to link, relative to ``out_dir``.
        configs: Sweep configs to link, relative to ``out_dir``.
    """
    out_dir = Path(out_dir)
    for item in findings:
        missing = {"text", "estimate", "ci_low", "ci_high", "n", "method", "status"} - set(item)
        if missing:
            raise ValueError(f"finding {item.get('text', item)!r} lacks {sorted(missing)}")
    for rel in (*figures, *data, *configs):
        if not (out_dir / rel).is_file():
            raise ValueError(f"findings.json names {rel!r}, which {str(out_dir)!r} does not hold")
    path = out_dir / "findings.json"
    body = {"title": title, "question": question,
            "settings": f"{'small (smoke test, not a result)' if small else 'full'}: {settings}",
            "smoke": bool(small), "findings": clean(list(findings)),
            "figures": list(figures), "data": list(data), "configs": list(configs),
            "metrics": clean(dict(metrics))}
    path.write_text(json.dumps(body, indent=2) + "\n", encoding="utf-8")
    return path


def existing(out_dir: Path, names: Sequence[str]) -> list[str]:
    """The names of ``names`` that are files in ``out_dir``, in order."""
    return [n for n in names if (Path(out_dir) / n).is_file()]


def fmt_time(value: float | None) -> str:
    """Seconds as ``'123 s'`` or ``'not reached'``."""
    return "not reached" if value is None or not math.isfinite(value) else f"{value:.0f} s"


def experiment_main(run: Callable[..., dict], prog: str, argv: list[str] | None = None,
                    model_option: bool = False) -> int:
    """Command line of an experiment module: ``OUT [--small] [--workers N] [--scheduler URL]``.

    ``model_option`` adds ``--model MODEL.toml [MODEL.toml ...]`` (phase model
    files, at most one per strategy), passed to ``run`` as ``model`` (a list).

    User errors (the project's ``ValueError`` families) end as one line on
    stderr and exit status 2.
    """
    parser = argparse.ArgumentParser(prog=prog)
    parser.add_argument("out", type=Path, help="results folder")
    parser.add_argument("--small", action="store_true",
                        help="the test suite's quick setting (a smoke test, not a result)")
    parser.add_argument("--workers", type=int, help="sweep worker processes (default: all cores)")
    parser.add_argument("--scheduler", help="run the sweeps on a Dask scheduler, tcp://HOST:PORT")
    if model_option:
        parser.add_argument("--model", type=Path, nargs="+",
                            help="phase model files for the prediction, at most one per "
                                 "strategy; a strategy without its own takes the first "
                                 "(default: the nominal one)")
    args = parser.parse_args(argv)
    try:
        if args.workers is not None and args.workers < 1:
            raise ValueError(f"--workers {args.workers} is invalid; valid: an integer >= 1")
        if args.scheduler is not None:
            from experiments.sweep import check_scheduler_address

            check_scheduler_address(args.scheduler)
        extra = {"model": args.model} if model_option else {}
        metrics = run(args.out, small=args.small, workers=args.workers,
                      scheduler=args.scheduler, **extra)
    except ValueError as err:
        print(f"error: {str(err).splitlines()[0] if str(err) else type(err).__name__}",
              file=sys.stderr)
        return 2
    print(json.dumps(clean(metrics), indent=2))
    return 0
