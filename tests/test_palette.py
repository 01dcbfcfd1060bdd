"""One palette: colours are defined in physics/palette.py only, and every figure takes them."""

from __future__ import annotations

import re
from pathlib import Path

from abm.outputs import palette
from physics import palette as source

ROOT = Path(__file__).resolve().parents[1]
COLOUR_LITERAL = re.compile(
    r"#[0-9A-Fa-f]{6}\b|[\"']tab:[a-z]+[\"']|\bcolou?rs?\s*=\s*[\"'][a-z]+[\"']|\bc\s*=\s*[\"'][a-z]+[\"']")
PAGE_STYLE = {ROOT / "experiments" / "report.py"}
"""The HTML page's CSS (greys of text and borders), not a colour of anything simulated."""


def test_abm_palette_re_exports_every_public_name_of_the_source():
    def defined_here(name: str) -> bool:
        value = getattr(source, name)
        if name.isupper():
            return True
        return callable(value) and getattr(value, "__module__", "") == source.__name__

    public = {n for n in dir(source) if not n.startswith("_") and defined_here(n)}
    assert public <= set(palette.__all__)
    for name in palette.__all__:
        assert getattr(palette, name) is getattr(source, name)


def test_no_colour_is_defined_outside_the_palette():
    offenders = []
    for folder in ("abm", "experiments"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            if path in PAGE_STYLE:
                continue
            for i, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
                if COLOUR_LITERAL.search(line):
                    offenders.append(f"{path.relative_to(ROOT)}:{i}: {line.strip()}")
    assert not offenders, "colours defined outside physics/palette.py:\n" + "\n".join(offenders)


def test_the_literal_scan_finds_a_colour():
    assert COLOUR_LITERAL.search('ax.plot(t, y, color="black")')
    assert COLOUR_LITERAL.search("c = '#12AB34'")
    assert COLOUR_LITERAL.search('colors = {"phase": "tab:blue"}')
    assert not COLOUR_LITERAL.search("color=MODEL_COLOURS['phase']")


def test_figure_colours_are_distinct_within_each_table():
    for table in (palette.STRATEGY_COLOURS, palette.MODEL_COLOURS, palette.EVENT_KIND_COLOURS,
                  palette.ROBOT_STATE_COLOURS, palette.REPORT_SPECIES_COLOURS):
        values = [v.upper() for v in table.values()]
        assert len(set(values)) == len(values)
        assert all(re.fullmatch(r"#[0-9A-F]{6}", v) for v in values)


def test_experiment_figures_take_the_palette():
    from experiments import plots

    assert plots.label_colour("planned") == palette.STRATEGY_COLOURS["planned"]
    assert plots.TIMELINE_KINDS["bond"][0] == palette.EVENT_KIND_COLOURS["bond"]
    assert palette.event_kind_colour("no such kind") == palette.UNKNOWN
