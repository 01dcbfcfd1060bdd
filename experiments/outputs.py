"""Atomic output folders: a command's files appear whole or not at all.

A command writes into a fresh temporary folder next to its target. On
success the files are moved into the target (created if missing; files the
target already holds under other names are kept). On failure the temporary
folder is removed, so no half-written output is left behind and nothing
that was already in the target is lost.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from experiments.errors import ExperimentError


def check_output_target(out: Path) -> None:
    """Fail early, with one line, if ``out`` cannot be an output folder."""
    if out.exists() and not out.is_dir():
        raise ExperimentError(f"--out {str(out)!r} exists and is not a folder; give a folder path")
    parent = out.parent if str(out.parent) else Path(".")
    probe = parent
    while not probe.exists():
        probe = probe.parent
    if not os.access(probe, os.W_OK):
        raise ExperimentError(f"--out {str(out)!r}: cannot write in {str(probe)!r}")


@contextmanager
def atomic_output_dir(out: Path) -> Iterator[Path]:
    """Yield an empty temporary folder whose files land in ``out`` on success.

    Args:
        out: The final output folder.

    Yields:
        The temporary folder to write into.
    """
    out = Path(out)
    check_output_target(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=out.parent))
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    if not out.exists():
        os.replace(tmp, out)
        return
    for item in sorted(tmp.iterdir()):
        dest = out / item.name
        if dest.is_dir() and not dest.is_symlink():
            shutil.rmtree(dest)
        os.replace(item, dest)
    shutil.rmtree(tmp, ignore_errors=True)
