"""Identity runs: seeded runs whose files a speed change must leave byte for byte.

Two commands (docs/performance.md, "How to measure")::

    python -m abm.identity run OUT_DIR [--workers N]
    python -m abm.identity compare OUT_A OUT_B

``run`` writes each of :data:`RUNS` to ``OUT_DIR/<name>/`` as ``swarm-assembly
run --out`` does (no plot), poses included, then ``OUT_DIR/digest.txt``: the
MD5 of every data file (``events.csv``, ``events.parquet``, ``species.csv``,
``poses.csv``, ``scenario.toml``) and of ``summary.json`` less its wall-clock
fields. ``compare`` reads two such folders' digests and names every file
that differs (exit 1) or says they are identical (exit 0). The runs cover
the report's scenario with and without every fault, a crowd of 12 and one of
60 robots (the radio's and pose cache's large paths), and the stochastic
strategy with and without faults; about 15 s of CPU in all.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from abm.scenario import Faults, Scenario

ALL_FAULTS = {
    "packet_loss": 0.1,
    "direction_noise": 0.05,
    "ir_noise": True,
    "magnet_failure_rate": 0.002,
    "breakdown_rate": 0.001,
}
"""Every fault on, at rates a short run exercises."""

RUNS: dict[str, tuple[dict, float]] = {
    "report": ({"seed": 1}, 1.0),
    "report_faults": (
        {
            "seed": 5,
            "duration_s": 400.0,
            "faults": {**ALL_FAULTS, "magnet_failure_rate": 1e-4, "breakdown_rate": 1e-4},
        },
        1.0,
    ),
    "crowd12": ({"robots": 12, "puzzles": 3, "duration_s": 240.0, "seed": 2}, 2.0),
    "crowd60": ({"robots": 60, "puzzles": 12, "duration_s": 30.0, "seed": 3}, 1.0),
    "stochastic6": (
        {"strategy": "stochastic", "robots": 6, "puzzles": 2, "duration_s": 300.0, "seed": 6},
        1.0,
    ),
    "stochastic16_faults": (
        {
            "strategy": "stochastic",
            "robots": 16,
            "puzzles": 4,
            "duration_s": 200.0,
            "seed": 7,
            "faults": ALL_FAULTS,
        },
        2.0,
    ),
}
"""Run name -> (scenario keys, pose sampling interval in s)."""

DATA_FILES = ("events.csv", "events.parquet", "species.csv", "poses.csv", "scenario.toml")
WALL_CLOCK_KEYS = ("wall_time_s", "real_time_factor")
"""Summary keys that time the machine, not the run."""


def scenario(name: str) -> Scenario:
    """The scenario of identity run ``name``."""
    keys, _ = RUNS[name]
    keys = dict(keys)
    if "faults" in keys:
        keys["faults"] = Faults(**keys["faults"])
    return Scenario(**keys)


def _run_one(name: str, out_dir: str) -> str:
    from abm.results import run_scenario

    _, poses_every = RUNS[name]
    run_dir = Path(out_dir) / name
    run_dir.mkdir(parents=True, exist_ok=True)
    run_scenario(scenario(name), run_dir, plot=False, poses_every_s=poses_every)
    return name


def digests(folder: str | Path) -> dict[str, str]:
    """``"<run>/<file>" -> MD5`` of every identity file under ``folder``."""
    folder = Path(folder)
    out: dict[str, str] = {}
    for name in RUNS:
        run_dir = folder / name
        for file in DATA_FILES:
            path = run_dir / file
            if path.exists():
                out[f"{name}/{file}"] = hashlib.md5(path.read_bytes()).hexdigest()
        summary = json.loads((run_dir / "summary.json").read_text(encoding="utf-8"))
        for key in WALL_CLOCK_KEYS:
            summary.pop(key, None)
        text = json.dumps(summary, sort_keys=True).encode()
        out[f"{name}/summary.json (less wall clock)"] = hashlib.md5(text).hexdigest()
    return out


def run_all(out_dir: str | Path, workers: int = 1) -> Path:
    """Write every identity run under ``out_dir``, then ``digest.txt``; returns its path."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if workers > 1:
        with ProcessPoolExecutor(workers) as pool:
            list(pool.map(_run_one, RUNS, [str(out)] * len(RUNS)))
    else:
        for name in RUNS:
            _run_one(name, str(out))
    lines = [f"{md5}  {key}" for key, md5 in digests(out).items()]
    path = out / "digest.txt"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def read_digest(folder: str | Path) -> dict[str, str]:
    """The ``digest.txt`` a :func:`run_all` wrote, as ``key -> MD5``."""
    rows = (Path(folder) / "digest.txt").read_text(encoding="utf-8").splitlines()
    return {key: md5 for md5, key in (row.split("  ", 1) for row in rows if row)}


def compare(a: str | Path, b: str | Path) -> list[str]:
    """Keys whose digests differ between two identity folders (or are in one only)."""
    da, db = read_digest(a), read_digest(b)
    return sorted(k for k in da.keys() | db.keys() if da.get(k) != db.get(k))


def main(argv: list[str] | None = None) -> int:
    """Command line (module docstring); bad arguments exit 2 with one line."""
    parser = argparse.ArgumentParser(
        prog="python -m abm.identity", description=__doc__.split("\n")[0]
    )
    sub = parser.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="write the identity runs and their digest")
    r.add_argument("out_dir")
    r.add_argument("--workers", type=int, default=1)
    c = sub.add_parser("compare", help="compare two identity folders")
    c.add_argument("a")
    c.add_argument("b")
    args = parser.parse_args(argv)
    if args.command == "run":
        if args.workers < 1:
            parser.error(f"--workers {args.workers} is invalid; valid: an integer >= 1")
        print(run_all(args.out_dir, args.workers))
        return 0
    for folder in (args.a, args.b):
        if not (Path(folder) / "digest.txt").is_file():
            parser.error(f"{folder!r} has no digest.txt; valid: a folder `run` wrote")
    differ = compare(args.a, args.b)
    if differ:
        print(f"{len(differ)} files differ: " + ", ".join(differ))
        return 1
    print(f"identical: {len(read_digest(args.a))} files")
    return 0


if __name__ == "__main__":
    sys.exit(main())
