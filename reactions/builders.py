"""Reaction networks built from an assembly plan.

* :func:`planned_network`: the plan's bonds as irreversible reactions
  (pieces assembled by robots following the plan).
* :func:`stochastic_network`: every bond reversible; forward constant =
  bond probability x encounter rate, backward constant = detachment rate.
* :func:`robot_network`: tracks the robots too (idle, or carrying each
  species), with pick-ups, bonds between carrying robots and the release of
  final products; derived from the report's controllers in
  ``docs/robot_level_network.md``.

Rates are per second per reacting pair (see :mod:`reactions.rates`).
"""

from __future__ import annotations

from collections.abc import Mapping

from reactions.errors import NetworkError, PlanError
from reactions.network import ReactionNetwork, make_reaction
from reactions.plan import AssemblyPlan, per_bond
from reactions.rates import hexagon_area, robot_part_rate, robot_robot_rate

IDLE = "idle"
CARRY_PREFIX = "carrying_"

#: Report defaults: Braitenberg cruising speed (m/s), radio range (m), arena circumradius (m).
DEFAULT_SPEED = 0.23
DEFAULT_RADIO_RANGE = 0.40
DEFAULT_CIRCUMRADIUS = 0.9


def carrying(species: str) -> str:
    """Name of the robot species that carries ``species`` (``"carrying_5"``)."""
    return f"{CARRY_PREFIX}{species}"


def _base_counts(plan: AssemblyPlan, counts: int | Mapping[str, int]) -> dict[str, int]:
    if isinstance(counts, bool):
        raise PlanError(f"counts must be a puzzle count or a mapping, got {counts!r}")
    if isinstance(counts, int):
        return plan.puzzles_worth(counts)
    unknown = set(counts) - set(plan.base_species)
    if unknown:
        raise PlanError(f"unknown base species {sorted(unknown)}; valid: {list(plan.base_species)}")
    return {b: int(counts.get(b, 0)) for b in plan.base_species}


def planned_network(
    plan: AssemblyPlan, counts: int | Mapping[str, int], rate: float | Mapping[str, float]
) -> ReactionNetwork:
    """Irreversible network of the plan's bonds.

    Args:
        plan: The assembly plan.
        counts: Puzzles' worth (int) or base piece counts.
        rate: Rate constant (per second per pair), one for all bonds or per bond name.
    """
    rates = per_bond(plan, rate, "rate")
    reactions = [make_reaction(b.equation, rates[b.name], b.name) for b in plan.bonds]
    return ReactionNetwork(plan.species, reactions, _base_counts(plan, counts))


def stochastic_network(
    plan: AssemblyPlan,
    counts: int | Mapping[str, int],
    bond_probability: float | Mapping[str, float],
    encounter_rate: float,
    detachment_rate: float | Mapping[str, float],
) -> ReactionNetwork:
    """Reversible network: each bond ``a + b <-> p``.

    Reaction order: for each bond, the forward reaction (named ``"1+2->5"``)
    followed by the backward one (``"5->1+2"``).

    Args:
        plan: The assembly plan.
        counts: Puzzles' worth (int) or base piece counts.
        bond_probability: Probability that an encounter bonds (in [0, 1]), per bond or one.
        encounter_rate: Encounter rate constant (per second per pair).
        detachment_rate: Rate (1/s) at which a bond breaks, per bond or one.

    Raises:
        NetworkError: if a probability lies outside [0, 1] or a rate is negative.
    """
    probs = per_bond(plan, bond_probability, "bond_probability")
    detach = per_bond(plan, detachment_rate, "detachment_rate")
    reactions = []
    for b in plan.bonds:
        p = probs[b.name]
        if not 0.0 <= p <= 1.0:
            raise NetworkError(f"bond {b.name}: probability {p!r} must lie in [0, 1]")
        reactions.append(make_reaction(b.equation, p * float(encounter_rate), b.name))
        back = f"{b.product} -> {b.reactants[0]} + {b.reactants[1]}"
        back_name = f"{b.product}->{b.reactants[0]}+{b.reactants[1]}"
        reactions.append(make_reaction(back, detach[b.name], back_name))
    return ReactionNetwork(plan.species, reactions, _base_counts(plan, counts))


def geometric_rates(
    circumradius: float = DEFAULT_CIRCUMRADIUS,
    speed: float = DEFAULT_SPEED,
    radio_range: float = DEFAULT_RADIO_RANGE,
) -> dict[str, float]:
    """Pick-up and robot-robot encounter constants of the report's arena (per s per pair).

    Returns:
        ``{"pickup": k_rp, "bond": k_rr}`` with ``k_rp = 2 R v / A`` and
        ``k_rr = 2 R (4 v / pi) / A``, ``R`` the radio range (robots stop on a
        piece's or a partner's radio message), ``A`` the hexagon's area.
    """
    area = hexagon_area(circumradius)
    return {
        "pickup": robot_part_rate(radio_range, speed, area),
        "bond": robot_robot_rate(radio_range, speed, area),
    }


def robot_network(
    plan: AssemblyPlan,
    counts: int | Mapping[str, int],
    robots: int,
    pickup_rate: float,
    bond_rate: float | Mapping[str, float],
    drop_rate: float = 0.0,
) -> ReactionNetwork:
    """Robot-level network of planned assembly (see ``docs/robot_level_network.md``).

    Species: the free base pieces, the released final products, ``idle``
    robots and ``carrying_<s>`` robots for every non-final species ``s``.
    Reactions:

    * pick-up ``idle + b -> carrying_b`` for every base piece ``b``;
    * bond ``carrying_a + carrying_b -> carrying_p + idle`` for a
      non-final product ``p`` (one robot keeps ``p``, the other detaches);
    * bond ``carrying_a + carrying_b -> p + 2 idle`` for a final ``p``
      (the product is released and both robots search for pieces again);
    * only with ``drop_rate > 0`` (not in the report's controllers, which
      never give up in ``SEARCH_FOR_ROBOT``): ``carrying_b -> idle + b`` for
      base pieces, a way out of the deadlock in which every robot carries a
      piece that no other carried piece bonds with.

    Args:
        plan: The assembly plan.
        counts: Puzzles' worth (int) or base piece counts (all free at t = 0).
        robots: Number of robots (all idle at t = 0).
        pickup_rate: Robot-piece rate constant (per second per pair), e.g.
            encounter rate x probability that the pick-up succeeds.
        bond_rate: Rate constant per pair of carrying robots, one or per bond.
        drop_rate: Rate (1/s) at which a robot puts a carried base piece back.
    """
    if isinstance(robots, bool) or not isinstance(robots, int) or robots < 0:
        raise NetworkError(f"robots must be an integer >= 0, got {robots!r}")
    robot_species = [IDLE] + [carrying(s) for s in plan.species if s not in plan.finals]
    clash = set(robot_species) & set(plan.species)
    if clash:
        raise PlanError(f"plan species {sorted(clash)} clash with the robot species names")
    rates = per_bond(plan, bond_rate, "bond_rate")
    reactions = [
        make_reaction(f"{IDLE} + {b} -> {carrying(b)}", pickup_rate, f"pickup_{b}")
        for b in plan.base_species
    ]
    for bond in plan.bonds:
        a, b = bond.reactants
        left = f"2 {carrying(a)}" if a == b else f"{carrying(a)} + {carrying(b)}"
        if bond.product in plan.finals:
            right = f"{bond.product} + 2 {IDLE}"
        else:
            right = f"{carrying(bond.product)} + {IDLE}"
        reactions.append(make_reaction(f"{left} -> {right}", rates[bond.name], bond.name))
    if drop_rate:
        reactions += [
            make_reaction(f"{carrying(b)} -> {IDLE} + {b}", drop_rate, f"drop_{b}")
            for b in plan.base_species
        ]
    pieces = list(plan.base_species) + list(plan.finals)
    initial = _base_counts(plan, counts)
    initial[IDLE] = robots
    return ReactionNetwork(robot_species + pieces, reactions, initial)


def species_composition(plan: AssemblyPlan, net: ReactionNetwork) -> dict[str, dict[str, int]]:
    """Base-piece content of every species of a network built here (robots count their load)."""
    out: dict[str, dict[str, int]] = {}
    for s in net.species:
        if s == IDLE:
            out[s] = {}
        elif s.startswith(CARRY_PREFIX) and s[len(CARRY_PREFIX) :] in plan.composition:
            out[s] = dict(plan.composition[s[len(CARRY_PREFIX) :]])
        else:
            out[s] = dict(plan.composition[s])
    return out
