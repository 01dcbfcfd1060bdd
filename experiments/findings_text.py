"""Markdown of the experiments' findings, generated from their ``findings.json`` objects.

The README and ``docs/experiments.md`` state the findings between the
markers :data:`BEGIN` and :data:`END`; that text is written by this module
from the finding objects (:mod:`experiments.stats`), never by hand, so every
number in the docs carries the interval, n and method of its object.

Run: ``python -m experiments.findings_text RESULTS [--update FILE ...]
[--figures DIR]``: without ``--update`` the Markdown is printed; with it, the
block between the markers of each file is replaced (a file without both
markers is an error). ``--figures DIR`` copies each experiment's first figure
(experiment 6: yield against population) into ``DIR`` and shows it under the
experiment's findings.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import sys
from pathlib import Path

BEGIN = "<!-- findings:begin -->"
END = "<!-- findings:end -->"


class FindingsTextError(ValueError):
    """A results folder or Markdown file that cannot be used (one line, exit status 2)."""


def _experiments(results: Path) -> list[tuple[Path, dict]]:
    found = []
    for path in sorted(results.rglob("findings.json")):
        if "parts" in path.relative_to(results).parts:
            continue
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as err:
            raise FindingsTextError(f"{str(path)!r} is not readable JSON ({err})") from None
        found.append((path.parent, data))

    def number(item: tuple[Path, dict]) -> tuple[int, str]:
        match = re.match(r"\s*Experiment\s+(\d+)", str(item[1].get("title", "")))
        return (int(match.group(1)) if match else 10**6, str(item[0]))

    return sorted(found, key=number)


def findings_markdown(results_dir: str | Path, figures: dict[Path, Path] | None = None,
                      relative_to: Path | None = None) -> str:
    """The findings of every experiment under ``results_dir`` as Markdown bullets.

    Findings that are results (``status == "ok"``) are listed with their text
    (estimate, 95% interval, n) and method; ones whose replicates completed
    nothing are listed as such; the others (smoke runs, too few replicates)
    are counted, not stated.

    Args:
        results_dir: The folder the experiments wrote into.
        figures: Per experiment folder, a copy of its first figure to show
            (from :func:`copy_figures`).
        relative_to: The folder of the Markdown file (figure links are
            relative to it).
    """
    results = Path(results_dir)
    if not results.is_dir():
        raise FindingsTextError(f"results folder {str(results)!r} does not exist")
    blocks = []
    for folder, data in _experiments(results):
        title = str(data.get("title", folder.name))
        settings = str(data.get("settings", ""))
        lines = [f"**{title}** ({settings})", ""]
        if data.get("question"):
            lines += [f"*{data['question']}*", ""]
        skipped = 0
        for item in data.get("findings", []):
            if not isinstance(item, dict):
                skipped += 1
                continue
            status = item.get("status")
            if status == "ok":
                lines.append(f"- {item['text']} *[{item['method']}]*")
            elif status == "no completions":
                lines.append(f"- {item['text']}")
            else:
                skipped += 1
        if skipped:
            lines.append(f"- {skipped} further finding(s) are not results (smoke run or too "
                         "few replicates); see findings.json.")
        if figures and folder in figures:
            target = Path(os.path.relpath(figures[folder], relative_to or Path.cwd()))
            lines += ["", f"![{title}]({target.as_posix()})"]
        blocks.append("\n".join(lines))
    if not blocks:
        raise FindingsTextError(f"results folder {str(results)!r} holds no findings.json")
    return "\n\n".join(blocks) + "\n"


def copy_figures(results_dir: str | Path, dest: str | Path) -> dict[Path, Path]:
    """Copy each experiment's first figure to ``dest/<folder>_<name>``; return the copies.

    A figure whose name already begins with ``<folder>_`` keeps its name
    (``models/models_16r_4p.png`` becomes ``models_16r_4p.png``).
    """
    results, dest = Path(results_dir), Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    out = {}
    for folder, data in _experiments(results):
        names = [f for f in data.get("figures", []) if (folder / f).is_file()]
        if names:
            rel = folder.relative_to(results).as_posix().replace("/", "_") or "results"
            name = Path(names[0]).name
            target = dest / (name if name.startswith(f"{rel}_") else f"{rel}_{name}")
            shutil.copyfile(folder / names[0], target)
            out[folder] = target.resolve()
    return out


def replace_block(text: str, block: str, where: str = "the file") -> str:
    """``text`` with the part between :data:`BEGIN` and :data:`END` replaced by ``block``."""
    start, end = text.find(BEGIN), text.find(END)
    if start < 0 or end < start:
        raise FindingsTextError(f"{where} lacks the markers {BEGIN} ... {END}; valid: a "
                                "Markdown file holding both, in that order")
    return text[: start + len(BEGIN)] + "\n" + block + text[end:]


def main(argv: list[str] | None = None) -> int:
    """Command-line entry (see the module docstring)."""
    parser = argparse.ArgumentParser(prog="python -m experiments.findings_text")
    parser.add_argument("results", type=Path, help="the experiments' results folder")
    parser.add_argument("--update", type=Path, nargs="*", default=[],
                        help="Markdown files whose findings block to replace")
    parser.add_argument("--figures", type=Path,
                        help="copy each experiment's first figure here and show it")
    args = parser.parse_args(argv)
    try:
        figures = copy_figures(args.results, args.figures) if args.figures else None
        if not args.update:
            sys.stdout.write(findings_markdown(args.results, figures))
        for path in args.update:
            try:
                text = path.read_text(encoding="utf-8")
            except OSError as err:
                raise FindingsTextError(f"{str(path)!r} cannot be read ({err.strerror})") from None
            block = findings_markdown(args.results, figures, path.resolve().parent)
            path.write_text(replace_block(text, block, repr(str(path))), encoding="utf-8")
    except FindingsTextError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
