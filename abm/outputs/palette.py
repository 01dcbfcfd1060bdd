"""The project's one palette, for the abm outputs and the experiments.

The colours are defined in :mod:`physics.palette` (the renderer in
``physics/`` needs them too, and ``physics`` may not import ``abm``); this
module re-exports every name, so code above ``physics`` imports colours from
here. See docs/pictures.md.
"""

from physics.palette import (
    ARENA_EDGE,
    ARENA_FILL,
    BOND_COLOUR,
    MAGNET_COLOURS,
    REPORT_SPECIES_COLOURS,
    ROBOT_EDGE,
    ROBOT_STATE_COLOURS,
    SPECIES_CYCLE,
    STATE_CYCLE,
    STRATEGY_COLOURS,
    UNKNOWN,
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
    "MAGNET_COLOURS",
    "REPORT_SPECIES_COLOURS",
    "ROBOT_EDGE",
    "ROBOT_STATE_COLOURS",
    "SPECIES_CYCLE",
    "STATE_CYCLE",
    "STRATEGY_COLOURS",
    "UNKNOWN",
    "rgba",
    "robot_state_colour",
    "robot_state_colours",
    "species_colour",
    "species_colours",
    "strategy_colour",
]
