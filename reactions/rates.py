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

import math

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
