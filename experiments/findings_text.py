"""Markdown of the experiments' findings, generated from their ``findings.json`` objects.

The README and ``docs/experiments.md`` state the findings between the
markers :data:`BEGIN` and :data:`END`; that text is written by this module
from the finding objects (:mod:`experiments.stats`), never by hand, so every
number in the docs carries the interval, n and method of its object.

Run: ``python -m experiments.findings_text RESULTS [--update FILE ...]``:
without ``--update`` the Markdown is printed; with it, the block between the
markers of each file is replaced (a file without both markers is an error).
"""

from __future__ import annotations

import argparse
import json
import re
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


def findings_markdown(results_dir: str | Path, link_base: str | None = None) -> str:
    """The findings of every experiment under ``results_dir`` as Markdown bullets.

    Findings that are results (``status == "ok"``) are listed with their text
    (estimate, 95% interval, n) and method; ones whose replicates completed
    nothing are listed as such; the others (smoke runs, too few replicates)
    are counted, not stated.

    Args:
        results_dir: The folder the experiments wrote into.
        link_base: If given, each experiment's figures are linked under this
            path prefix (e.g. ``"results/full"``), for a README beside them.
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
        if link_base is not None:
            rel = folder.relative_to(results).as_posix()
            for fig in data.get("figures", [])[:1]:
                lines += ["", f"![{title}]({link_base}/{rel}/{fig})"]
        blocks.append("\n".join(lines))
    if not blocks:
        raise FindingsTextError(f"results folder {str(results)!r} holds no findings.json")
    return "\n\n".join(blocks) + "\n"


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
    parser.add_argument("--link-base", help="path prefix of the results for figure links")
    args = parser.parse_args(argv)
    try:
        block = findings_markdown(args.results, args.link_base)
        if not args.update:
            sys.stdout.write(block)
        for path in args.update:
            try:
                text = path.read_text(encoding="utf-8")
            except OSError as err:
                raise FindingsTextError(f"{str(path)!r} cannot be read ({err.strerror})") from None
            path.write_text(replace_block(text, block, repr(str(path))), encoding="utf-8")
    except FindingsTextError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
