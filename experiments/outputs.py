"""Atomic output folders: a command's files appear whole or not at all.

A command writes into a fresh temporary folder next to its target,
``.<name>.partial-<pid>-<random>``. On success the files are moved into the
target (created if missing; files the target already holds under other names
are kept, and :func:`atomic_output_dir` reports them). On failure, including
SIGINT and SIGTERM, the temporary folder is removed, so no half-written output
is left behind and nothing that was already in the target is lost. A partial
folder left by a process that was killed outright (SIGKILL) is removed by the
next command that writes to the same target.

:func:`check_output_target` refuses, with one line and before any work, a
target that cannot become an output folder: an empty path, an existing file,
a path below a file, a read-only or virtual folder (``/proc``, ``/sys``).
A missing folder is created with its missing parents.
Created folders get the usual permissions (``0o777`` less the umask).
:func:`check_output_file` does the same for a command that writes one file
(a model file, an SBML or network TOML export): the file must be new or a
regular file, in an existing, writable folder on a real disk; a device, a
pipe or a socket is refused, never replaced.
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import stat
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from experiments import signals
from experiments.errors import ExperimentError

PSEUDO_FILESYSTEMS = ("/proc", "/sys", "/dev")
"""Roots of virtual file systems that can never hold an output folder."""

_PARTIAL_RE = re.compile(r"^\.(?P<name>.+)\.partial-(?P<pid>\d+)-[0-9a-f]+$")


class OutputTargetError(ExperimentError):
    """An output path that cannot be written (one line, exit status 2)."""


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _real_disk_path(text: str, option: str, what: str) -> tuple[Path, Path]:
    """``(path, absolute path)`` of an output path, or one line if it is empty, holds a
    NUL byte or lies on a virtual file system (``what``: "folder" or "file")."""
    if not text.strip():
        raise OutputTargetError(f"{option} {text!r} is empty; valid: a {what} path")
    if "\x00" in text:
        raise OutputTargetError(f"{option} {text!r} holds a NUL byte; valid: a {what} path")
    out = Path(text)
    resolved = Path(os.path.abspath(out))
    for root in PSEUDO_FILESYSTEMS:
        if resolved == Path(root) or resolved.is_relative_to(root):
            raise OutputTargetError(f"{option} {text!r} is on the virtual file system {root}; "
                                    f"valid: a {what} on a real disk")
    return out, resolved


def check_output_target(out: Path | str, option: str = "--out") -> Path:
    """Fail early, with one line, if ``out`` cannot be an output folder.

    Args:
        out: The target folder.
        option: The option's name, for the message.

    Returns:
        ``out`` as a :class:`~pathlib.Path`.

    Raises:
        OutputTargetError: naming the path and what is valid.
    """
    text = str(out)
    out, resolved = _real_disk_path(text, option, "folder")
    try:
        if out.exists() and not out.is_dir():
            raise OutputTargetError(f"{option} {text!r} exists and is not a folder; "
                                    "valid: a folder path")
        probe = resolved
        while not probe.exists():
            probe = probe.parent
        if not probe.is_dir():
            raise OutputTargetError(f"{option} {text!r}: {str(probe)!r} is a file, not a folder; "
                                    "valid: a path below a folder")
        if probe == resolved:
            writable = os.access(resolved, os.W_OK | os.X_OK)
            if writable and out.parent.exists():
                writable = os.access(resolved.parent, os.W_OK | os.X_OK)
        else:
            writable = os.access(probe, os.W_OK | os.X_OK)
    except OSError as err:
        raise OutputTargetError(f"{option} {text!r} cannot be used: {err.strerror or err}; "
                                "valid: a writable folder path") from None
    if not writable:
        where = probe if probe != resolved else resolved
        raise OutputTargetError(f"{option} {text!r}: {str(where)!r} is not writable; "
                                "valid: a folder you can write in")
    return out


def check_output_file(path: Path | str, option: str = "--out") -> Path:
    """Fail early, with one line, if ``path`` cannot be written as an output file.

    Valid: a new file or an existing regular file (replaced whole; not a
    symbolic link, which the write would replace), in an existing folder you
    can write in, not on a virtual file system.

    Args:
        path: The file to write.
        option: The option's name, for the message.

    Returns:
        ``path`` as a :class:`~pathlib.Path`.

    Raises:
        OutputTargetError: naming the path and what is valid.
    """
    text = str(path)
    valid = "valid: a new or regular file in an existing folder"
    out, resolved = _real_disk_path(text, option, "file")
    if text.endswith(("/", os.sep)):
        raise OutputTargetError(f"{option} {text!r} ends in a slash (a folder); {valid}")
    try:
        if out.is_symlink():  # the write would replace the link, not the file it names
            raise OutputTargetError(f"{option} {text!r} is a symbolic link; {valid} (give "
                                    "the file it points to)")
        if out.exists():
            mode = os.stat(out).st_mode
            if stat.S_ISDIR(mode):
                raise OutputTargetError(f"{option} {text!r} is a folder; {valid}")
            if not stat.S_ISREG(mode):
                raise OutputTargetError(f"{option} {text!r} exists and is not a regular file "
                                        f"(a device, pipe or socket); {valid}")
        folder = resolved.parent
        if not folder.exists():
            raise OutputTargetError(f"{option} {text!r}: folder {str(folder)!r} does not "
                                    f"exist; {valid}")
        if not folder.is_dir():
            raise OutputTargetError(f"{option} {text!r}: {str(folder)!r} is a file, not a "
                                    f"folder; {valid}")
        writable = os.access(folder, os.W_OK | os.X_OK)
    except OSError as err:
        raise OutputTargetError(f"{option} {text!r} cannot be used: {err.strerror or err}; "
                                f"{valid}") from None
    if not writable:
        raise OutputTargetError(f"{option} {text!r}: folder {str(folder)!r} is not writable; "
                                "valid: a file in a folder you can write in")
    return out


def _pid_alive(pid: int) -> bool:
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale_partials(out: Path) -> list[Path]:
    """Remove the partial folders of ``out`` whose process no longer runs.

    Returns:
        The folders removed.
    """
    removed = []
    parent = out.parent
    if not parent.is_dir():
        return removed
    for entry in parent.iterdir():
        match = _PARTIAL_RE.match(entry.name)
        if not match or match.group("name") != out.name or not entry.is_dir():
            continue
        if _pid_alive(int(match.group("pid"))):
            continue
        shutil.rmtree(entry, ignore_errors=True)
        removed.append(entry)
    return removed


def _make_dirs(path: Path) -> None:
    mode = 0o777 & ~_umask()
    path.mkdir(mode=mode, parents=True, exist_ok=True)


@contextmanager
def atomic_output_dir(out: Path | str, option: str = "--out",
                      kept: list[str] | None = None) -> Iterator[Path]:
    """Yield an empty temporary folder whose files land in ``out`` on success.

    Args:
        out: The final output folder.
        option: The option's name, for messages.
        kept: If given, filled on success with the names of the earlier files
            ``out`` still holds that this run did not rewrite.

    Yields:
        The temporary folder to write into.

    Raises:
        OutputTargetError: If ``out`` cannot be an output folder (before the
            block runs).
    """
    out = Path(os.path.abspath(check_output_target(out, option)))
    created = [p for p in reversed(out.parents) if not p.exists()]
    _make_dirs(out.parent)
    remove_stale_partials(out)
    tmp = out.parent / f".{out.name}.partial-{os.getpid()}-{uuid.uuid4().hex[:8]}"
    try:
        tmp.mkdir(mode=0o777 & ~_umask())
        yield tmp
        signals.raise_pending()  # a signal whose exception a library swallowed
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        for folder in reversed(created):  # the parents this call made, deepest first
            with contextlib.suppress(OSError):
                folder.rmdir()
        raise
    try:
        if not out.exists():
            os.replace(tmp, out)
            return
        new = {item.name for item in tmp.iterdir()}
        if kept is not None:
            kept.extend(sorted(p.name for p in out.iterdir()
                               if p.name not in new and not p.name.startswith(".")))
        for item in sorted(tmp.iterdir()):
            dest = out / item.name
            if dest.is_dir() and not dest.is_symlink():
                shutil.rmtree(dest)
            os.replace(item, dest)
    finally:
        with contextlib.suppress(FileNotFoundError):
            shutil.rmtree(tmp)


def kept_note(out: Path | str, kept: list[str]) -> str:
    """A note naming the earlier files an output folder kept ('' if none)."""
    if not kept:
        return ""
    names = ", ".join(kept[:6]) + (", ..." if len(kept) > 6 else "")
    return (f"note: {out} also holds {len(kept)} earlier file(s) this run did not "
            f"write: {names}")
