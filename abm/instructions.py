"""Instructions a control step executes, by valgrind: an A/B that a shared VM cannot blur.

::

    python -m abm.instructions --robots 4 --warmup 300 --steps 3000
    python -m abm.instructions --robots 100 --warmup 1500 --steps 300 --against ../other-checkout

Timings on a shared machine drift by more than a small change (docs/performance.md,
"The machine"); the count of instructions a workload executes does not. For each
checkout (this one, and ``--against`` another) this runs the workload of
``python -m abm.profiling run`` under valgrind's cachegrind twice, with the
timed steps and without them (``--steps 0``), and prints a step's count: the
difference over the steps. With string hashing fixed and BLAS on one thread
(idle BLAS threads spin under valgrind), two runs of the same code agree to a
few thousand instructions in ten billion. Each checkout is first run once
more, uncounted: its numba kernels compile again for valgrind's CPU the first
time, and those instructions are not the tree's.

A count is not a time: valgrind counts a ``rep movsb`` copy once per byte, and
the interpreter runs fewer instructions a nanosecond than Bullet's loops. Needs
``valgrind`` on the path (Debian package ``valgrind``); about a minute a run for
the report's workload.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

COUNT_ENV = {"OPENBLAS_NUM_THREADS": "1", "PYTHONHASHSEED": "0"}
"""Environment of every counted run: one BLAS thread, fixed string hashing."""
_REFS = re.compile(r"I\s+refs:\s+([\d,]+)")


def parse_refs(valgrind_output: str) -> int:
    """The instruction total (``I refs``) of cachegrind's summary.

    Raises:
        ValueError: no summary in the output (the run failed).
    """
    found = _REFS.findall(valgrind_output)
    if not found:
        raise ValueError("valgrind printed no instruction total")
    return int(found[-1].replace(",", ""))


def command(robots: int, steps: int, warmup: int, seed: int) -> list[str]:
    """The counted command line (run from the checkout's root)."""
    return [
        "valgrind", "--tool=cachegrind", "--cache-sim=no", "--cachegrind-out-file=/dev/null",
        sys.executable, "-m", "abm.profiling", "run", "--robots", str(robots),
        "--steps", str(steps), "--warmup", str(warmup), "--seed", str(seed),
    ]  # fmt: skip


def count(checkout: Path, robots: int, steps: int, warmup: int, seed: int = 0) -> int:
    """Instructions of one run of the workload in ``checkout`` (its own code on the path)."""
    env = {**os.environ, **COUNT_ENV, "PYTHONPATH": str(checkout)}
    done = subprocess.run(command(robots, steps, warmup, seed), cwd=checkout, env=env,
                          capture_output=True, text=True, check=False)  # fmt: skip
    if done.returncode != 0:
        tail = (done.stderr or done.stdout).strip().splitlines()[-3:]
        raise RuntimeError(f"the counted run failed in {checkout}: {' | '.join(tail)}")
    return parse_refs(done.stderr + done.stdout)


def per_step(checkout: Path, robots: int, steps: int, warmup: int, seed: int = 0,
             prime: bool = True) -> float:  # fmt: skip
    """A timed step's instructions in ``checkout``: (with steps - without) / steps."""
    if prime:
        count(checkout, robots, steps, warmup, seed)
    with_steps = count(checkout, robots, steps, warmup, seed)
    without = count(checkout, robots, 0, warmup, seed)
    return (with_steps - without) / steps


def _checkout(path: str) -> Path:
    root = Path(path).resolve()
    if not (root / "abm" / "profiling.py").is_file():
        raise ValueError(f"--against {path!r} is not a checkout of this project "
                         "(no abm/profiling.py in it)")  # fmt: skip
    return root


def main(argv: list[str] | None = None) -> int:
    """Command line: see the module docstring."""
    ap = argparse.ArgumentParser(prog="python -m abm.instructions")
    ap.add_argument("--robots", type=int, default=4)
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--warmup", type=int, default=300)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--against", help="another checkout of this project to count beside this one")
    ap.add_argument("--no-prime", action="store_true",
                    help="skip the uncounted first run (numba already compiled under valgrind)")
    a = ap.parse_args(argv)
    if a.robots < 1 or a.steps < 1 or a.warmup < 0:
        print(f"error: --robots and --steps must be >= 1 (got {a.robots}, {a.steps}), "
              f"--warmup >= 0 (got {a.warmup})", file=sys.stderr)  # fmt: skip
        return 2
    try:
        trees = [Path(__file__).resolve().parents[1]]
        if a.against:
            trees.append(_checkout(a.against))
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if shutil.which("valgrind") is None:
        print("error: valgrind is not on the path; install it (Debian package valgrind)",
              file=sys.stderr)  # fmt: skip
        return 2
    counts = []
    for tree in trees:
        try:
            n = per_step(tree, a.robots, a.steps, a.warmup, a.seed, prime=not a.no_prime)
        except (RuntimeError, ValueError) as e:
            print(f"error: {e}", file=sys.stderr)
            return 1
        counts.append(n)
        print(f"{tree}: {n:,.0f} instructions a step (robots {a.robots}, warmup {a.warmup}, "
              f"steps {a.steps})")  # fmt: skip
    if len(counts) == 2 and counts[1] > 0:
        print(f"this / against: {counts[0] / counts[1]:.4f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
