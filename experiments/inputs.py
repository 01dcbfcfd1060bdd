"""Checks of the command line's inputs, before any work starts.

* :func:`read_input_file` checks a file option (``--config``, ``--plan``,
  ``--network``, a sweep config, a ``findings.json``): it must exist, be a
  regular file of at most :data:`MAX_INPUT_BYTES`, be UTF-8 text and parse as
  TOML (or JSON). Any failure is one :class:`InputError` line naming the file
  and what is valid; the loaders then only see well-formed documents.
* :func:`bounded_int` and :func:`bounded_float` build argparse types that
  refuse NaN, infinities, values out of range and non-numbers with one line.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import stat
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any

from experiments.errors import ExperimentError

MAX_INPUT_BYTES = 1 << 20
"""Largest input file read (1 MiB): configs, plans and networks are a few kB."""


SBML_SUFFIXES = (".xml", ".sbml")
"""Suffixes of network files read as SBML."""


class InputError(ExperimentError):
    """An input file that cannot be used (one line, exit status 2)."""


def read_input_file(path: Path | str, option: str, fmt: str = "toml") -> Any:
    """Read and parse an input file, or fail with one line.

    Args:
        path: The file.
        option: How the command line names it (``--config``, ``sweep config``).
        fmt: ``"toml"``, ``"json"``, or ``"network"`` (SBML by suffix ``.xml``
            / ``.sbml`` or XML content, left to the network loader to parse;
            TOML otherwise).

    Returns:
        The parsed document (the text, for an SBML network).

    Raises:
        InputError: if the file is missing, not a regular file, too large, not
            UTF-8, or does not parse; the message names the file.
    """
    text = str(path)
    label = "TOML or SBML" if fmt == "network" else fmt.upper()
    valid = f"valid: a UTF-8 {label} file"
    if not text.strip():
        raise InputError(f"{option} {text!r} is empty; {valid}")
    try:
        info = os.stat(text)
    except FileNotFoundError:
        raise InputError(f"{option} {text!r} does not exist; {valid}") from None
    except (OSError, ValueError) as err:
        reason = getattr(err, "strerror", None) or str(err)
        raise InputError(f"{option} {text!r} cannot be read ({reason}); {valid}") from None
    if stat.S_ISDIR(info.st_mode):
        raise InputError(f"{option} {text!r} is a folder; {valid}")
    if not stat.S_ISREG(info.st_mode):
        raise InputError(f"{option} {text!r} is not a regular file; {valid}")
    if info.st_size > MAX_INPUT_BYTES:
        raise InputError(f"{option} {text!r} has {info.st_size} bytes; "
                         f"valid: a {label} file of at most {MAX_INPUT_BYTES} bytes")
    try:
        data = Path(text).read_bytes()
    except OSError as err:
        raise InputError(f"{option} {text!r} cannot be read ({err.strerror}); {valid}") from None
    if b"\x00" in data:
        raise InputError(f"{option} {text!r} is a binary file (holds NUL bytes); {valid}")
    try:
        decoded = data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise InputError(f"{option} {text!r} is not UTF-8 text (byte {err.start}: "
                         f"{data[err.start:err.start + 1]!r}); {valid}") from None
    if fmt == "network":
        if Path(text).suffix.lower() in SBML_SUFFIXES or decoded.lstrip().startswith("<"):
            return decoded
        fmt = "toml"
    try:
        return tomllib.loads(decoded) if fmt == "toml" else json.loads(decoded)
    except (tomllib.TOMLDecodeError, json.JSONDecodeError, RecursionError) as err:
        reason = " ".join(str(err).split()) or type(err).__name__
        raise InputError(f"{option} {text!r} is not valid {fmt.upper()} ({reason}); "
                         f"{valid}") from None


def _number_text(text: str) -> str:
    return repr(text) if len(text) <= 40 else repr(text[:40] + "...")


def bounded_int(name: str, low: int, high: int) -> Callable[[str], int]:
    """An argparse type: an integer in ``[low, high]``."""

    def parse(text: str) -> int:
        valid = f"an integer in [{low}, {high}]"
        try:
            value = int(text.strip())
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{name} must be {valid}, got {_number_text(text)}") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"{name} must be {valid}, got {value}")
        return value

    return parse


def bounded_float(name: str, low: float, high: float, *, low_open: bool = False,
                  unit: str = "") -> Callable[[str], float]:
    """An argparse type: a finite number in ``[low, high]`` (``(low, high]`` if ``low_open``)."""
    left = "(" if low_open else "["
    suffix = f" {unit}" if unit else ""

    def parse(text: str) -> float:
        valid = f"a finite number in {left}{low:g}, {high:g}]{suffix}"
        try:
            value = float(text.strip())
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{name} must be {valid}, got {_number_text(text)}") from None
        ok = math.isfinite(value) and (low < value if low_open else low <= value) and value <= high
        if not ok:
            raise argparse.ArgumentTypeError(f"{name} must be {valid}, got {text.strip()}")
        return value

    return parse
