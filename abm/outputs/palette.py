"""The project's one palette, for the abm outputs and the experiments.

The colours are defined in :mod:`physics.palette` (the renderer in
``physics/`` needs them too, and ``physics`` may not import ``abm``); this
module re-exports every name, so code above ``physics`` imports colours from
here and defines none of its own (``tests/test_palette.py`` checks both).
See docs/pictures.md.
"""

from physics.palette import (
    ARENA_EDGE,
    ARENA_FILL,
    BOND_COLOUR,
    EVENT_KIND_COLOURS,
    MAGNET_COLOURS,
    MODEL_COLOURS,
    NO_STATE,
    REPORT_SPECIES_COLOURS,
    ROBOT_EDGE,
    ROBOT_STATE_COLOURS,
    SPECIES_CYCLE,
    SPREAD,
    STATE_CYCLE,
    STRATEGY_COLOURS,
    TOP_MAGNET_FREE,
    UNKNOWN,
    event_kind_colour,
    every_colour,
    rgba,
    robot_state_colour,
    robot_state_colours,
    species_colour,
    species_colours,
    strategy_colour,
)

__all__ = [
    "ARENA_EDGE",
    "ARENA_FILL",
    "BOND_COLOUR",
    "EVENT_KIND_COLOURS",
    "MAGNET_COLOURS",
    "MODEL_COLOURS",
    "NO_STATE",
    "REPORT_SPECIES_COLOURS",
    "ROBOT_EDGE",
    "ROBOT_STATE_COLOURS",
    "SPECIES_CYCLE",
    "SPREAD",
    "STATE_CYCLE",
    "STRATEGY_COLOURS",
    "TOP_MAGNET_FREE",
    "UNKNOWN",
    "event_kind_colour",
    "every_colour",
    "rgba",
    "robot_state_colour",
    "robot_state_colours",
    "species_colour",
    "species_colours",
    "strategy_colour",
]
