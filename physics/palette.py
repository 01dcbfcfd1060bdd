"""The one palette: a colour per species, robot state, magnet state, strategy, model, event.

Every picture, figure, animation and the live GUI view take their colours
from here, so a species or a robot state looks the same everywhere. It lives
in ``physics/`` because the renderer (``physics/render.py``) and the PyBullet
GUI tints need it and ``physics`` imports nothing of ``abm``;
``abm/outputs/palette.py`` re-exports it for the abm outputs and the
experiments. See docs/pictures.md.

Species:

- the report's species ``"1"`` .. ``"8"`` have fixed colours
  (:data:`REPORT_SPECIES_COLOURS`, Okabe-Ito colours, the final product 8
  black);
- any other species (another plan's) takes the next colour of
  :data:`SPECIES_CYCLE` (Paul Tol's "muted" scheme) in plan order, counting
  only species without a fixed colour; the cycle repeats after eight.

Both schemes are designed to stay distinguishable under the common forms of
colour blindness. Robot states use Paul Tol's "light" scheme (nine colours
for nine states, light enough to fill a robot's disc under black outlines);
a state name not listed (another strategy's) takes a colour from
:data:`STATE_CYCLE` by its position in the list of states given.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from types import MappingProxyType

REPORT_SPECIES_COLOURS: Mapping[str, str] = MappingProxyType(
    {
        "1": "#D55E00",  # vermillion
        "2": "#0072B2",  # blue
        "3": "#009E73",  # bluish green
        "4": "#CC79A7",  # reddish purple
        "5": "#E69F00",  # orange
        "6": "#56B4E9",  # sky blue
        "7": "#882255",  # wine
        "8": "#000000",  # black: the report's final product
    }
)
"""Fixed colour of each species of the report's plan (1-4 pieces, 5-8 products)."""

SPECIES_CYCLE: tuple[str, ...] = (
    "#CC6677",  # rose
    "#332288",  # indigo
    "#DDCC77",  # sand
    "#117733",  # green
    "#88CCEE",  # cyan
    "#44AA99",  # teal
    "#999933",  # olive
    "#AA4499",  # purple
)
"""Colours, in order, for species without a fixed colour (Tol's muted scheme)."""

ROBOT_STATE_COLOURS: Mapping[str, str] = MappingProxyType(
    {
        "SEARCH_FOR_PIECE": "#DDDDDD",  # pale grey: wandering
        "ALIGN_WITH_PIECE": "#EEDD88",  # light yellow
        "APPROACH_PIECE": "#EE8866",  # orange
        "ROTATE_PIECE": "#FFAABB",  # pink
        "SEARCH_FOR_ROBOT": "#99DDFF",  # light cyan: carrying, looking for a partner
        "ALIGN_WITH_ROBOT": "#77AADD",  # light blue
        "WAIT": "#AAAA00",  # olive
        "APPROACH_ROBOT": "#44BB99",  # mint
        "SEPARATE_ROBOTS": "#BBCC33",  # pear
    }
)
"""Fill colour of a robot in each of the report's nine states (Tol's light scheme)."""

STATE_CYCLE: tuple[str, ...] = ("#999999", "#E5C494", "#B3B3B3", "#FFD92F", "#A6D854")
"""Colours, in order, for robot states without a fixed colour."""

MAGNET_COLOURS: Mapping[str, str] = MappingProxyType(
    {"off": "#BBBBBB", "armed": "#F0C000", "locked": "#000000"}
)
"""A magnet drawn released (off), armed (will lock when in position) or locked."""

TOP_MAGNET_FREE = "#DDDDDD"
"""A piece's top magnet while no bar holds the piece (held: ``MAGNET_COLOURS["locked"]``)."""

NO_STATE = "#BBBBBB"
"""Fill of a robot drawn without a state (a scene that records none)."""

BOND_COLOUR = "#000000"
"""The line across a side bond (two locked side magnets)."""

STRATEGY_COLOURS: Mapping[str, str] = MappingProxyType(
    {"planned": "#0072B2", "stochastic": "#D55E00"}
)
"""Colour of each assembly strategy in the experiments' figures."""

MODEL_COLOURS: Mapping[str, str] = MappingProxyType(
    {"simulation": "#000000", "phase": "#0072B2", "phase_nominal": "#009E73",
     "lumped": "#D55E00"}
)
"""Colour of the robot simulation and of each reaction model in the experiments' figures."""

EVENT_KIND_COLOURS: Mapping[str, str] = MappingProxyType(
    {"bond": "#CC3311", "unbond": "#AA4499", "lock": "#117733", "unlock": "#999933",
     "fault": "#000000", "piece_state": "#EE7733"}
)
"""Marker colour of each event kind on the experiments' event timeline."""

SPREAD = "#888888"
"""Bands of a reference curve's spread (the simulation's ± 1 sd beside a model)."""

ROBOT_EDGE = "#333333"
"""Outline of a robot's disc and its bar."""
ARENA_FILL = "#FAFAF5"
"""Floor of the arena."""
ARENA_EDGE = "#444444"
"""Arena walls."""
UNKNOWN = "#777777"
"""Colour of anything the palette was given no name for."""


def every_colour() -> tuple[str, ...]:
    """Every colour of the pictures and the animation, once each, in a fixed order.

    The animation's GIF palette starts with these; the figure-only colours
    (:data:`MODEL_COLOURS`, :data:`EVENT_KIND_COLOURS`, :data:`SPREAD`) are
    not among them.
    """
    named = [*REPORT_SPECIES_COLOURS.values(), *SPECIES_CYCLE, *ROBOT_STATE_COLOURS.values(),
             *STATE_CYCLE, *MAGNET_COLOURS.values(), BOND_COLOUR, *STRATEGY_COLOURS.values(),
             ROBOT_EDGE, ARENA_FILL, ARENA_EDGE, UNKNOWN, "#FFFFFF", TOP_MAGNET_FREE,
             NO_STATE]  # fmt: skip
    return tuple(dict.fromkeys(c.upper() for c in named))


def species_colours(species: Iterable[str]) -> dict[str, str]:
    """A colour for every species, in the order given (plan order).

    Args:
        species: Species names, e.g. ``plan.species`` (base first, then products).

    Returns:
        ``{species: "#RRGGBB"}``: the fixed colour of a report species, else the
        next colour of :data:`SPECIES_CYCLE` (counting only species without a
        fixed one), so the same plan always gets the same colours.
    """
    out: dict[str, str] = {}
    k = 0
    for s in species:
        s = str(s)
        if s in out:
            continue
        if s in REPORT_SPECIES_COLOURS:
            out[s] = REPORT_SPECIES_COLOURS[s]
        else:
            out[s] = SPECIES_CYCLE[k % len(SPECIES_CYCLE)]
            k += 1
    return out


def species_colour(name: str, species: Sequence[str] = ()) -> str:
    """The colour of one species within a plan's species list (see :func:`species_colours`)."""
    colours = species_colours([*species, name])
    return colours[str(name)]


def robot_state_colours(states: Iterable[str] = ROBOT_STATE_COLOURS) -> dict[str, str]:
    """A fill colour for every robot state given, fixed ones first, others by order."""
    out: dict[str, str] = {}
    k = 0
    for s in states:
        s = str(s)
        if s in out:
            continue
        if s in ROBOT_STATE_COLOURS:
            out[s] = ROBOT_STATE_COLOURS[s]
        else:
            out[s] = STATE_CYCLE[k % len(STATE_CYCLE)]
            k += 1
    return out


def robot_state_colour(state: str) -> str:
    """The fill colour of a robot state (:data:`UNKNOWN` for a state not listed)."""
    return ROBOT_STATE_COLOURS.get(str(state), UNKNOWN)


def event_kind_colour(kind: str) -> str:
    """The timeline colour of an event kind (:data:`UNKNOWN` for another)."""
    return EVENT_KIND_COLOURS.get(str(kind), UNKNOWN)


def strategy_colour(strategy: str) -> str:
    """The colour of an assembly strategy (:data:`UNKNOWN` for another)."""
    return STRATEGY_COLOURS.get(str(strategy), UNKNOWN)


def rgba(colour: str, alpha: float = 1.0) -> tuple[float, float, float, float]:
    """``"#RRGGBB"`` as an (r, g, b, a) tuple of floats in [0, 1] (PyBullet's form)."""
    h = colour.lstrip("#")
    if len(h) != 6:
        raise ValueError(f"colour must be '#RRGGBB', got {colour!r}")
    r, g, b = (int(h[i : i + 2], 16) / 255.0 for i in (0, 2, 4))
    return (r, g, b, float(alpha))
