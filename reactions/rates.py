"""Reaction-rate constants from robot geometry (kinetic gas theory for robots).

The bridge of ``docs/domain_notes.md`` section 5: robots moving at speed ``v`` with
uniformly random headings in an arena of area ``A`` encounter each other and
static parts at rates that play the part of mass-action rate constants.

Units: lengths in metres, speeds in m/s, areas in m^2, times in seconds.
Every rate constant returned here is **per second per pair** (per
robot-robot pair, or per robot-part pair); multiplied by the two counts it
is the rate of encounters (1/s) in the well-mixed limit.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from reactions.errors import ReactionsError


def _positive(name: str, value: float) -> float:
    try:
        value = float(value)
    except (TypeError, ValueError) as err:
        raise ReactionsError(f"{name} must be a number > 0, got {value!r}") from err
    if not math.isfinite(value) or value <= 0:
        raise ReactionsError(f"{name} must be finite and > 0, got {value!r}")
    return value


def _probability(name: str, value: float) -> float:
    value = float(value)
    if not 0.0 <= value <= 1.0:
        raise ReactionsError(f"{name} must lie in [0, 1], got {value!r}")
    return value


def hexagon_area(circumradius: float) -> float:
    """Area (m^2) of a regular hexagon of circumradius ``R`` (m): ``3 sqrt(3) / 2 R^2``."""
    r = _positive("circumradius", circumradius)
    return 1.5 * math.sqrt(3.0) * r * r


def mean_relative_speed(speed: float) -> float:
    """Mean relative speed (m/s) of two robots with uniform random headings: ``4 v / pi``."""
    return 4.0 * _positive("speed", speed) / math.pi


def robot_robot_rate(detection_range: float, speed: float, area: float) -> float:
    """Encounter rate constant of two moving robots, per second per pair.

    ``k_rr = 2 d (4 v / pi) / A`` with ``d`` the distance at which an
    encounter counts (the body diameter for contact, the radio range when
    the encounter is sensed).

    Args:
        detection_range: ``d`` (m).
        speed: Robot speed ``v`` (m/s).
        area: Arena area ``A`` (m^2).
    """
    d = _positive("detection_range", detection_range)
    return 2.0 * d * mean_relative_speed(speed) / _positive("area", area)


def robot_part_rate(detection_range: float, speed: float, area: float) -> float:
    """Encounter rate constant of a moving robot and a static part, per second per pair.

    ``k_rp = 2 R v / A`` with ``R`` the distance at which the robot detects the part.
    """
    r = _positive("detection_range", detection_range)
    return 2.0 * r * _positive("speed", speed) / _positive("area", area)


def total_robot_encounters(
    n_robots: int, detection_range: float, speed: float, area: float
) -> float:
    """Total encounter rate (1/s) among ``n_robots``: ``(4/pi) d v N (N-1) / A``."""
    k = robot_robot_rate(detection_range, speed, area)
    return k * n_robots * (n_robots - 1) / 2.0


def step_probability(rate: float, step: float) -> float:
    """Probability of an event of rate ``k`` (1/s) in one step ``dt`` (s): ``1 - exp(-k dt)``."""
    return -math.expm1(-float(rate) * _positive("step", step))


def reaction_rate(probability: float, encounter_rate: float) -> float:
    """Rate constant (per s per pair) of a reaction firing with ``probability`` per encounter."""
    return _probability("probability", probability) * float(encounter_rate)


def detachment_rate(probability_per_step: float, step: float) -> float:
    """Rate (1/s) of a bond breaking with probability ``q`` per step of ``dt`` s: ``q / dt``."""
    return _probability("probability_per_step", probability_per_step) / _positive("step", step)


def hexagon_circumradius(area: float) -> float:
    """Circumradius (m) of the regular hexagon of floor area ``A`` (m^2)."""
    return math.sqrt(_positive("area", area) / (1.5 * math.sqrt(3.0)))


COVER_LATTICE = (48, 144)
"""Lattice points across the hexagon's width for the robot and the part positions
of :func:`hexagon_cover_fraction` (about 1,500 x 13,500 point pairs; error < 0.5%)."""


def _hexagon_lattice(circumradius: float, margin: float, across: int) -> np.ndarray:
    """Points of a square lattice inside the hexagon shrunk by ``margin`` (corners on x)."""
    apothem = circumradius * math.sqrt(3.0) / 2.0 - margin
    xs = np.linspace(-circumradius, circumradius, across)
    grid = np.stack(np.meshgrid(xs, xs), axis=-1).reshape(-1, 2)
    angles = np.deg2rad(30.0 + 60.0 * np.arange(6))
    normals = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    return grid[(grid @ normals.T).max(axis=1) <= apothem]


@functools.lru_cache(maxsize=256)
def hexagon_cover_fraction(detection_range: float, circumradius: float,
                           robot_margin: float = 0.0, part_margin: float = 0.0) -> float:
    """Probability that a part lies within ``detection_range`` of a robot, both uniform.

    The robot's centre is uniform in the hexagon shrunk by ``robot_margin``
    (its body and the placement gap keep it off the walls), the part's in the
    hexagon shrunk by ``part_margin``; the walls clip the detection disc, so
    the fraction is below ``pi R^2 / A``. Deterministic lattice quadrature
    (:data:`COVER_LATTICE`). Margins are capped at a quarter of the apothem
    (a tiny arena); a range that spans the arena gives 1.

    Args:
        detection_range: ``R`` (m), e.g. the radio range at which a robot hears a piece.
        circumradius: The arena's circumradius (m).
        robot_margin: Closest distance (m) of a robot's centre to a wall.
        part_margin: Closest distance (m) of a part's centre to a wall.
    """
    r = _positive("detection_range", detection_range)
    c = _positive("circumradius", circumradius)
    if r >= 2.0 * c:
        return 1.0
    cap = c * math.sqrt(3.0) / 8.0
    robots = _hexagon_lattice(c, min(max(robot_margin, 0.0), cap), COVER_LATTICE[0])
    parts = _hexagon_lattice(c, min(max(part_margin, 0.0), cap), COVER_LATTICE[1])
    from scipy.spatial import cKDTree

    inside = int(cKDTree(parts).query_ball_point(robots, r, return_length=True).sum())
    return min(1.0, inside / (robots.shape[0] * parts.shape[0]))
