"""Phase-resolved robot-level reaction networks (planned and stochastic strategies).

The lumped network of :func:`reactions.builders.robot_network` treats a
pick-up and a bond as instantaneous. Here every timed phase of the robot
controller is a chain of Erlang stages, so a robot that aligns, approaches,
rotates, waits or separates is neither searching nor available as a partner,
and the piece it has claimed is not free (``docs/phase_network.md``).

A phase is described by a :class:`Phase`: the probability that a visit ends
in success, the mean and coefficient of variation of the duration of
successful visits and of failed ones. The number of Erlang stages of a
duration with coefficient of variation ``cv`` is ``round(1 / cv**2)``
(an Erlang-k has ``cv = 1 / sqrt(k)``), between 1 and :data:`MAX_STAGES`
(:data:`MAX_FAIL_STAGES` for failures). Outcomes branch when a phase is
entered: with probability ``p`` the robot enters the success chain, which
leads to the next phase, otherwise the failure chain, which returns robot
and piece as the controllers do.

Species (the plan's species names are arbitrary identifiers; robot species
use lower-case prefixes and must not clash with them):

* plan species ``s``: a free piece or assembly lying on the floor (base
  pieces, released finals; in the stochastic strategy also parts dropped by
  a detachment);
* ``scan_<i>``: robots that have just entered SEARCH_FOR_PIECE (for one
  control step, :data:`SCAN_STAGES` Erlang stages, they hear the beacon of
  every free piece within radio range: the search ends at once if one is
  there); ``idle``: robots searching for a piece; ``carrying_<s>``: robots in SEARCH_FOR_ROBOT with
  load ``s``; ``scan_carrying_<s>_<i>`` (planned strategy): robots that have
  just entered SEARCH_FOR_ROBOT with load ``s`` and for one step hear every
  searching robot within radio range (a compatible one there: the pairing
  begins at once); ``settled_<s>`` (stochastic strategy, with
  :attr:`Geometry.settle_rate` > 0): robots whose search with load ``s``
  has settled (``carrying_<s>`` is then the fresh search);
* ``pk_<phase>_<s>_<i>``: a robot in stage ``i`` of pick-up phase
  ``<phase>`` (``al``, ``ap``, ``ro``) of a piece ``s`` (claimed);
  ``pkf_<phase>_<i>``: a robot in a failed pick-up phase (the piece is
  released when the phase fails);
* ``pr<j>_<phase>_<i>``: a pair of robots bonding by the plan's bond ``j``
  (0-based) in phase ``al`` (ALIGN_WITH_ROBOT), ``wt`` (WAIT), ``ap``
  (APPROACH_ROBOT), or ``f`` (a pairing that fails; both robots return to
  SEARCH_FOR_ROBOT with their loads); ``pr<j>_r``: the two robots of a
  failed pairing back in SEARCH_FOR_ROBOT near each other: after the
  PAIRING phase's ``retry_mean_s`` (exponential) they pair again with its
  ``retry`` probability, else search on;
* ``sk_<s>_<i>``: a robot in SEPARATE_ROBOTS that keeps product ``s``;
  ``sl_<i>``: a robot in SEPARATE_ROBOTS that detaches (then SEARCH_FOR_PIECE).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from reactions.errors import NetworkError, PlanError
from reactions.network import ReactionNetwork, make_reaction
from reactions.plan import AssemblyPlan, Bond, per_bond
from reactions.rates import (
    hexagon_circumradius,
    hexagon_cover_fraction,
    robot_part_rate,
    robot_robot_rate,
)

IDLE = "idle"
SCAN = "scan"
SCAN_S = 0.032
"""Mean lifetime (s) of a scan: one control step, in which a robot that has just
begun to search hears the beacons of the free pieces in range (the radio
delivers a packet at the receiver's next step)."""
SCAN_STAGES = 4
"""Erlang stages of a scan. With ``k`` stages and per-stage catch constant
``c_k = (1 - q)^(-1/k) - 1`` (times ``k / SCAN_S``), a scan among ``F``
targets each in range with probability ``q`` catches none with probability
``(1 + c_k F)^(-k)``: exactly ``1 - q`` for one target, ``(1 - q)^F`` as
``k`` grows (``k = 4``: 0.34 instead of 0.29 for ``q = 0.22``, ``F = 5``)."""
ROBOT_WALL_MARGIN = 0.074
"""Closest approach (m) of a robot's centre to a wall: body radius 0.064 plus the placement gap."""
PIECE_WALL_MARGIN = 0.045
"""Closest approach (m) of a piece's centre to a wall: half its diagonal 0.035 plus the gap."""
CARRY_PREFIX = "carrying_"
SETTLED_PREFIX = "settled_"
MAX_STAGES = 8
"""Most Erlang stages of a successful phase (cv down to about 0.35 is resolved)."""
MAX_FAIL_STAGES = 3
"""Most Erlang stages of a failed phase (failures are rare: fewer species)."""

PICKUP_PHASES = ("ALIGN_WITH_PIECE", "APPROACH_PIECE", "ROTATE_PIECE")
"""Timed phases of a pick-up, in order (report 3.1.2 - 3.1.4)."""
PAIR_PHASES = ("ALIGN_WITH_ROBOT", "WAIT", "APPROACH_ROBOT")
"""Timed phases of a pairing, in order (report 3.1.6 - 3.1.8)."""
PAIRING = "PAIRING"
"""The pairing as a whole: its success probability and the duration of failed pairings."""
SEPARATE_KEEP = "SEPARATE_KEEP"
"""SEPARATE_ROBOTS of the robot that keeps the product (report 3.1.9)."""
SEPARATE_LEAVE = "SEPARATE_LEAVE"
"""SEPARATE_ROBOTS of a robot that detaches (back up, spin, then SEARCH_FOR_PIECE)."""
ALL_PHASES = (*PICKUP_PHASES, PAIRING, *PAIR_PHASES, SEPARATE_KEEP, SEPARATE_LEAVE)
STRATEGIES = ("planned", "stochastic")

_CODES = {"ALIGN_WITH_PIECE": "al", "APPROACH_PIECE": "ap", "ROTATE_PIECE": "ro",
          "ALIGN_WITH_ROBOT": "al", "WAIT": "wt", "APPROACH_ROBOT": "ap"}

REPORT_KEEPERS: Mapping[str, str] = {"1+2->5": "1", "3+4->6": "4", "5+6->7": "6"}
"""Report 3.1.9: which reactant's robot carries the product on (the same table
as the robot controllers'); other plans: the larger reactant, ties the first."""


def stages_for_cv(cv: float, cap: int = MAX_STAGES) -> int:
    """Erlang stage count for a duration with coefficient of variation ``cv``.

    ``round(1 / cv**2)`` clipped to ``[1, cap]``; a non-finite or zero cv
    (a fixed duration) gives ``cap``.
    """
    if not math.isfinite(cv) or cv <= 0:
        return cap
    return int(min(cap, max(1, round(1.0 / cv**2))))


@dataclass(frozen=True)
class Phase:
    """One timed phase of the robot controller.

    Attributes:
        p_success: Probability that a visit ends in success.
        mean_s: Mean duration (s) of a successful visit (0: instantaneous).
        cv: Coefficient of variation of the successful duration.
        fail_mean_s: Mean duration (s) of a failed visit.
        fail_cv: Its coefficient of variation.
        retry: Probability that a failed visit is soon followed by a new one
            (a failed pairing whose two robots still hear each other).
        retry_mean_s: Mean time (s) from the failure to the new visit.
    """

    p_success: float = 1.0
    mean_s: float = 0.0
    cv: float = 1.0
    fail_mean_s: float = 0.0
    fail_cv: float = 1.0
    retry: float = 0.0
    retry_mean_s: float = 0.0

    def __post_init__(self) -> None:
        for name in ("p_success", "retry"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise NetworkError(f"phase {name}={v!r}; valid: 0 <= p <= 1")
        for name in ("mean_s", "cv", "fail_mean_s", "fail_cv", "retry_mean_s"):
            v = getattr(self, name)
            if not math.isfinite(v) or v < 0:
                raise NetworkError(f"phase {name}={v!r}; valid: a finite number >= 0")

    @property
    def stages(self) -> int:
        """Erlang stages of the success chain (0 for an instantaneous phase)."""
        return stages_for_cv(self.cv) if self.mean_s > 0 else 0

    @property
    def fail_stages(self) -> int:
        """Erlang stages of the failure chain (0 for an instantaneous failure)."""
        return stages_for_cv(self.fail_cv, MAX_FAIL_STAGES) if self.fail_mean_s > 0 else 0


@dataclass(frozen=True)
class Geometry:
    """What the encounter constants are computed from (report's robots and arena).

    Attributes:
        radio_range: Distance (m) at which a robot hears a piece or a robot.
        speed: Braitenberg cruising speed (m/s).
        contact_range: Distance (m) between the centres of two carried
            loads at which they touch (stochastic strategy's encounters).
        search_scan: A robot that begins to search hears at once every free
            piece already within radio range (``scan``); off: every search
            is a swept-strip search from scratch.
        robot_margin: Closest approach (m) of a robot's centre to a wall.
        piece_margin: Closest approach (m) of a piece's centre to a wall.
        pairing_factor: The partner-search constant over its geometric value
            (1: well mixed; a calibrated model measures it from the runs'
            search episodes, :mod:`reactions.partner_search`).
        contact_factor: The same for the stochastic strategy's bonding
            contacts: bonds per pair-second of compatible carriers over the
            geometric contact constant times the bond probability.
        bond_contact_factors: ``(bond name, factor)`` pairs: the contact
            factor of one plan bond, where it was measured per bond (the
            loads of different bonds meet at different rates); a bond not
            named takes :attr:`contact_factor`.
        settle_rate: Stochastic strategy: rate (1/s) at which a carrier that
            began its search (``carrying_<s>``, fresh) becomes settled
            (``settled_<s>``); 0: one class of carriers.
        settled_factor: The contact constant of two settled carriers over
            that of a pair with a fresh one (1: no difference).
    """

    radio_range: float = 0.40
    speed: float = 0.23
    contact_range: float = 0.10
    search_scan: bool = True
    robot_margin: float = ROBOT_WALL_MARGIN
    piece_margin: float = PIECE_WALL_MARGIN
    pairing_factor: float = 1.0
    contact_factor: float = 1.0
    bond_contact_factors: tuple[tuple[str, float], ...] = ()
    settle_rate: float = 0.0
    settled_factor: float = 1.0

    def __post_init__(self) -> None:
        pairs = self.bond_contact_factors
        if not isinstance(pairs, tuple) or not all(
                isinstance(x, tuple) and len(x) == 2 for x in pairs):
            raise NetworkError(f"bond_contact_factors={pairs!r}; valid: a tuple of "
                               "(bond name, factor) pairs")
        named = [(f"bond_contact_factors[{b!r}]", f) for b, f in pairs]
        rate = self.settle_rate
        if (isinstance(rate, bool) or not isinstance(rate, int | float) or not math.isfinite(rate)
                or rate < 0):
            raise NetworkError(f"settle_rate={rate!r}; valid: a finite number >= 0 (1/s)")
        for name, f in [(n, getattr(self, n)) for n in ("pairing_factor", "contact_factor",
                                                        "settled_factor")] + named:
            if (isinstance(f, bool) or not isinstance(f, int | float) or not math.isfinite(f)
                    or f <= 0):
                raise NetworkError(f"{name}={f!r}; valid: a finite number > 0")
        bonds = [b for b, _ in self.bond_contact_factors]
        if len(set(bonds)) != len(bonds) or not all(isinstance(b, str) for b in bonds):
            raise NetworkError(f"bond_contact_factors names {bonds!r}; valid: distinct bond names")

    def pickup_rate(self, area: float) -> float:
        """Robot-piece encounter constant ``2 R v / A`` (per s per pair)."""
        return robot_part_rate(self.radio_range, self.speed, area)

    def scan_probability(self, area: float) -> float:
        """Probability that a given free piece is within radio range of a robot
        at a uniformly random spot of the hexagonal arena of ``area`` m^2 (the
        walls clip the radio disc: below ``pi R^2 / A``)."""
        return hexagon_cover_fraction(self.radio_range, hexagon_circumradius(area),
                                      self.robot_margin, self.piece_margin)

    def partner_scan_probability(self, area: float) -> float:
        """Probability that a given robot is within radio range of another, both at
        uniformly random spots of the arena (the walls clip the radio disc)."""
        return hexagon_cover_fraction(self.radio_range, hexagon_circumradius(area),
                                      self.robot_margin, self.robot_margin)

    def geometric_pairing_rate(self, area: float) -> float:
        """Robot-robot encounter constant at radio range ``2 R (4 v / pi) / A`` (well mixed)."""
        return robot_robot_rate(self.radio_range, self.speed, area)

    def pairing_rate(self, area: float) -> float:
        """Partner-search constant: the geometric one times :attr:`pairing_factor`."""
        return self.pairing_factor * self.geometric_pairing_rate(area)

    def geometric_contact_rate(self, area: float) -> float:
        """Robot-robot encounter constant at contact range (well mixed)."""
        return robot_robot_rate(self.contact_range, self.speed, area)

    def contact_rate(self, area: float, bond: str | None = None) -> float:
        """Contact constant of the stochastic bonding: geometric times the factor of
        ``bond`` (:attr:`bond_contact_factors`), else :attr:`contact_factor`."""
        factor = dict(self.bond_contact_factors).get(bond, self.contact_factor)
        return factor * self.geometric_contact_rate(area)


@dataclass(frozen=True)
class PhaseParameters:
    """All parameters of a phase-resolved network.

    Attributes:
        phases: One :class:`Phase` per name of :data:`ALL_PHASES` (missing: instantaneous).
        geometry: Encounter geometry.
    """

    phases: Mapping[str, Phase] = field(default_factory=dict)
    geometry: Geometry = field(default_factory=Geometry)

    def phase(self, name: str) -> Phase:
        """The phase called ``name`` (instantaneous and always successful if absent)."""
        return self.phases.get(name, Phase())


def keeper_of(plan: AssemblyPlan, bond: Bond, keepers: Mapping[str, str] | None = None) -> str:
    """The reactant whose robot keeps the product of ``bond`` (the part under its magnet)."""
    table = REPORT_KEEPERS if keepers is None else keepers
    keeper = table.get(bond.name)
    if keeper in bond.reactants:
        return keeper
    a, b = bond.reactants
    return b if plan.size(b) > plan.size(a) else a


def carrying(species: str) -> str:
    """Robot species carrying ``species``."""
    return f"{CARRY_PREFIX}{species}"


def settled(species: str) -> str:
    """Robot species carrying ``species`` that has searched long enough to be settled
    (:attr:`Geometry.settle_rate`)."""
    return f"{SETTLED_PREFIX}{species}"


def scanning(species: str) -> str:
    """Stem of the robot species that have just begun to search for a partner for ``species``."""
    return f"scan_{CARRY_PREFIX}{species}"


def scan_constant(q: float, stages: int = SCAN_STAGES) -> float:
    """Per-stage catch constant (per s per target) of a scan whose targets are each
    within range with probability ``q`` (:data:`SCAN_STAGES`)."""
    q = min(max(q, 0.0), 1.0 - 1e-9)
    return stages * ((1.0 - q) ** (-1.0 / stages) - 1.0) / SCAN_S


def _scan_chain(bld: _Builder, stem: str, load: Mapping[str, int], state: str,
                after: str) -> list[str]:
    """The :data:`SCAN_STAGES` stages ``stem_1 ...`` of a scan, the last leading to ``after``."""
    if stem in bld.chains:
        return bld.chains[stem]
    names = [bld.add(f"{stem}_{i}", load, state) for i in range(1, SCAN_STAGES + 1)]
    bld.chains[stem] = names
    rate = SCAN_STAGES / SCAN_S
    for a, b in itertools.pairwise([*names, after]):
        bld.react([a], [b], rate, f"{stem}_stage")
    return names


@dataclass
class PhaseNetwork:
    """A phase-resolved network with what is needed to read it as the simulation's species.

    Attributes:
        network: The reaction network.
        plan: Its plan.
        strategy: ``"planned"`` or ``"stochastic"``.
        load: For every network species, its content in plan species (a
            robot species counts its load, a free species itself).
        robot_state: For every robot species, the controller state it stands for.
        robots_in: For every species, the robots it stands for (a pair: 2; a piece: 0).
        final_reactions: Indices of reactions that complete a final product.
    """

    network: ReactionNetwork
    plan: AssemblyPlan
    strategy: str
    load: dict[str, dict[str, int]]
    robot_state: dict[str, str]
    robots_in: dict[str, int]
    final_reactions: list[int]

    def observable_matrix(self) -> np.ndarray:
        """``W[i, j]``: count of plan species ``i`` in network species ``j``."""
        w = np.zeros((len(self.plan.species), self.network.n_species))
        idx = {s: i for i, s in enumerate(self.plan.species)}
        for j, sp in enumerate(self.network.species):
            for s, c in self.load[sp].items():
                w[idx[s], j] += c
        return w


class _Builder:
    """Collects species and reactions, skipping reactions that change nothing."""

    def __init__(self) -> None:
        self.species: list[str] = []
        self.load: dict[str, dict[str, int]] = {}
        self.state: dict[str, str] = {}
        self.robots: dict[str, int] = {}
        self.reactions: list = []
        self.chains: dict[str, list[str]] = {}

    def add(self, name: str, load: Mapping[str, int], state: str | None) -> str:
        if name not in self.load:
            self.species.append(name)
            self.load[name] = dict(load)
            if state is not None:
                self.state[name] = state
            self.robots[name] = 0 if state is None else (2 if name.startswith("pr") else 1)
        return name

    def react(self, left: list[str], right: list[str], rate: float, name: str) -> None:
        if rate <= 0 or sorted(left) == sorted(right):
            return
        self.reactions.append(make_reaction(f"{_side(left)} -> {_side(right)}", rate, name))


def _side(names: list[str]) -> str:
    counts: dict[str, int] = {}
    for n in names:
        counts[n] = counts.get(n, 0) + 1
    return " + ".join(n if c == 1 else f"{c} {n}" for n, c in counts.items())


def _chain(bld: _Builder, stem: str, stages: int, mean_s: float, load: Mapping[str, int],
           state: str, exits: list[tuple[list[str], float]], label: str) -> list[str]:
    """An Erlang chain ``stem_1 .. stem_k``; the last stage leaves to each exit at rate x prob.

    Returns the species that enter the chain (``[stem_1]``), or, for an
    instantaneous phase, nothing (the caller connects straight to the exits).
    """
    if stem in bld.chains:  # a chain shared by several entries (a failure chain) is built once
        return bld.chains[stem]
    names = [bld.add(f"{stem}_{i}", load, state) for i in range(1, stages + 1)]
    bld.chains[stem] = names
    rate = stages / mean_s
    for a, b in itertools.pairwise(names):
        bld.react([a], [b], rate, f"{label}_stage")
    for products, prob in exits:
        bld.react([names[-1]], products, rate * prob, f"{label}_exit")
    return names


def _entries(phases: list[tuple[str, str, Phase, Mapping[str, int], str]],
             fail_products: list[str], fail_keep: list[str], finish: list[str],
             bld: _Builder, label: str) -> list[tuple[list[str], float]]:
    """Build a sequence of phases; return how to enter the first: ``[(products, prob)]``.

    Args:
        phases: ``(stem, fail_stem, phase, load, state)`` in order.
        fail_products: Species a failure ends in (after its chain).
        fail_keep: Species released when a failure begins (a claimed piece).
        finish: Species after the last phase.
    """
    nxt: list[tuple[list[str], float]] = [(list(finish), 1.0)]
    for stem, fail_stem, ph, load, state in reversed(phases):
        out: list[tuple[list[str], float]] = []
        if ph.p_success > 0:
            if ph.stages:
                first = _chain(bld, stem, ph.stages, ph.mean_s, load, state, nxt, label)
                out.append(([first[0]], ph.p_success))
            else:
                out += [(p, pr * ph.p_success) for p, pr in nxt]
        if ph.p_success < 1:
            q = 1.0 - ph.p_success
            if ph.fail_stages:
                fail_load = {} if fail_keep else load
                first = _chain(bld, fail_stem, ph.fail_stages, ph.fail_mean_s, fail_load,
                               state, [(list(fail_products), 1.0)], f"{label}_fail")
                out.append(([first[0], *fail_keep], q))
            else:
                out.append(([*fail_products, *fail_keep], q))
        nxt = out
    return nxt


def _check_robot_names(plan: AssemblyPlan, names: list[str]) -> None:
    clash = set(names) & set(plan.species)
    if clash:
        raise PlanError(f"plan species {sorted(clash)} clash with the robot species names")


def phase_network(
    plan: AssemblyPlan,
    params: PhaseParameters,
    robots: int,
    counts: Mapping[str, int],
    area: float,
    strategy: str = "planned",
    bond_probability: float | Mapping[str, float] = 0.5,
    detachment_rate: float | Mapping[str, float] = 0.0,
    release_final: bool = True,
    keepers: Mapping[str, str] | None = None,
) -> PhaseNetwork:
    """Build the phase-resolved robot-level network of a population.

    Args:
        plan: The assembly plan.
        params: Phase parameters and encounter geometry.
        robots: Number of robots (all beginning SEARCH_FOR_PIECE at t = 0: in
            ``scan``, or ``idle`` without ``geometry.search_scan``).
        counts: Base piece counts (all free at t = 0).
        area: Arena floor area (m^2); encounter constants scale with 1 / area.
        strategy: ``"planned"`` (robots pair by the plan) or ``"stochastic"``
            (carried loads bond on contact with ``bond_probability`` and
            break at ``detachment_rate``).
        bond_probability: Stochastic: probability that a contact bonds (one or per bond).
        detachment_rate: Stochastic: rate (1/s) at which a non-final assembly breaks.
        release_final: Stochastic: finals never break (the simulation's default).
        keepers: Which reactant's robot keeps each bond's product (default :data:`REPORT_KEEPERS`).

    Raises:
        NetworkError: for a bad robot count, area or strategy.
        PlanError: if plan species clash with robot species names.
    """
    if strategy not in STRATEGIES:
        raise NetworkError(f"strategy {strategy!r} is invalid; valid: {', '.join(STRATEGIES)}")
    if isinstance(robots, bool) or not isinstance(robots, int) or robots < 0:
        raise NetworkError(f"robots must be an integer >= 0, got {robots!r}")
    if not (isinstance(area, int | float) and math.isfinite(area) and area > 0):
        raise NetworkError(f"area must be a number > 0 (m^2), got {area!r}")
    stochastic = strategy == "stochastic"
    bld = _Builder()
    for s in plan.species:
        bld.add(s, {s: 1}, None)
    bld.add(IDLE, {}, "SEARCH_FOR_PIECE")
    geo = params.geometry
    scan = _scan_chain(bld, SCAN, {}, "SEARCH_FOR_PIECE", IDLE) if geo.search_scan else []
    start = scan[0] if scan else IDLE
    nonfinal = [s for s in plan.species if s not in plan.finals]
    classes = stochastic and geo.settle_rate > 0
    for s in nonfinal:
        bld.add(carrying(s), {s: 1}, "SEARCH_FOR_ROBOT")
        if classes:  # fresh carriers settle; bonds and breaks begin a fresh search
            bld.add(settled(s), {s: 1}, "SEARCH_FOR_ROBOT")
            bld.react([carrying(s)], [settled(s)], geo.settle_rate, f"settle_{s}")
    k_pick = geo.pickup_rate(area)
    if scan:  # each free piece is in range with probability q (no catch: about (1 - q)^F)
        k_scan = scan_constant(geo.scan_probability(area))
    # Pick-up of every species a robot goes for: base pieces (and, stochastic, dropped parts).
    pickable = nonfinal if stochastic else list(plan.base_species)
    pair_scan = geo.search_scan and not stochastic

    def begin_search(species: str) -> str:
        """The species a robot that begins SEARCH_FOR_ROBOT with ``species`` enters."""
        if not pair_scan:
            return carrying(species)
        return _scan_chain(bld, scanning(species), {species: 1}, "SEARCH_FOR_ROBOT",
                           carrying(species))[0]

    for s in pickable:
        seq = [(f"pk_{_CODES[n]}_{s}", f"pkf_{_CODES[n]}", params.phase(n), {s: 1}, n)
               for n in PICKUP_PHASES]
        enter = _entries(seq, [start], [s], [begin_search(s)], bld, f"pickup_{s}")
        for products, prob in enter:
            bld.react([IDLE, s], products, k_pick * prob, f"pickup_{s}")
            for stage in scan:
                bld.react([stage, s], products, k_scan * prob, f"pickup_{s}_in_range")
    leave = _separate_chain(bld, params.phase(SEPARATE_LEAVE), "sl", {}, [start])
    if stochastic:
        probs = per_bond(plan, bond_probability, "bond_probability")
        detach = per_bond(plan, detachment_rate, "detachment_rate")
        unknown = sorted({b for b, _ in geo.bond_contact_factors} - set(probs))
        if unknown:
            raise NetworkError(f"bond_contact_factors names {unknown}, not bonds of the plan; "
                               f"valid: {', '.join(probs)}")
    else:
        k_pair = geo.pairing_rate(area)
    pair_entries: list[tuple[Bond, list[tuple[list[str], float]]]] = []
    for j, bond in enumerate(plan.bonds):
        a, b = bond.reactants
        left = [carrying(a), carrying(b)]
        p = bond.product
        if p in plan.finals:
            lock = [p, leave, leave]
        else:
            keep = _separate_chain(bld, params.phase(SEPARATE_KEEP), f"sk_{p}", {p: 1},
                                   [carrying(p) if stochastic else begin_search(p)])
            lock = [keep, leave]
        if stochastic:
            k_bond = geo.contact_rate(area, bond.name) * probs[bond.name]
            bld.react(left, lock, k_bond, bond.name)
            if classes:
                bld.react([settled(a), carrying(b)], lock, k_bond, bond.name)
                if a != b:
                    bld.react([carrying(a), settled(b)], lock, k_bond, bond.name)
                bld.react([settled(a), settled(b)], lock, k_bond * geo.settled_factor, bond.name)
            if p not in plan.finals or not release_final:
                kept = keeper_of(plan, bond, keepers)
                other = b if kept == a else a
                if p not in plan.finals:
                    for holder in [carrying(p), settled(p)] if classes else [carrying(p)]:
                        bld.react([holder], [carrying(kept), other], detach[bond.name],
                                  f"{bond.name}_break_carried")
                bld.react([p], [a, b], detach[bond.name], f"{bond.name}_break_free")
            continue
        pair_load = {a: 1, b: 1} if a != b else {a: 2}
        seq = [(f"pr{j}_{_CODES[n]}", f"pr{j}_f", params.phase(n), pair_load, n)
               for n in PAIR_PHASES]
        pairing = params.phase(PAIRING)
        # The pairing's outcome is drawn when it begins: the failure chain holds both loads.
        first = [(f"pr{j}_x", f"pr{j}_f", Phase(pairing.p_success, 0.0, 1.0,
                                                 pairing.fail_mean_s, pairing.fail_cv),
                  pair_load, "ALIGN_WITH_ROBOT")]
        retried = pairing.retry > 0 and pairing.p_success < 1
        after_fail = [bld.add(f"pr{j}_r", pair_load, "SEARCH_FOR_ROBOT")] if retried else left
        enter = _entries(first + seq, after_fail, [], lock, bld, f"pair_{bond.name}")
        for products, prob in enter:
            bld.react(left, products, k_pair * prob, bond.name)
        if retried:  # back in SEARCH_FOR_ROBOT, near each other: pair again, or search on
            rate = 1.0 / max(pairing.retry_mean_s, SCAN_S)
            bld.react(after_fail, left, (1.0 - pairing.retry) * rate, f"{bond.name}_no_retry")
            for products, prob in enter:
                bld.react(after_fail, products, pairing.retry * prob * rate,
                          f"{bond.name}_retry")
        pair_entries.append((bond, enter))
    if pair_scan:
        _partner_scan(bld, pair_entries, geo.partner_scan_probability(area))
    robot_names = [s for s in bld.species if s not in plan.species]
    _check_robot_names(plan, robot_names)
    initial = {s: 0 for s in bld.species}
    for s, n in counts.items():
        if s not in plan.base_species:
            raise PlanError(f"unknown base species {s!r}; valid: {list(plan.base_species)}")
        initial[s] = int(n)
    initial[start] = robots
    net = ReactionNetwork(bld.species, bld.reactions, initial)
    finals = set(plan.finals)
    fin = [j for j, r in enumerate(net.reactions)
           if any(s in finals and c > 0 for s, c in r.products)
           and not any(s in finals for s, _ in r.reactants)]
    return PhaseNetwork(net, plan, strategy, bld.load, bld.state, bld.robots, fin)


def _partner_scan(bld: _Builder, pair_entries: list[tuple[Bond, list]], q: float) -> None:
    """A robot that begins SEARCH_FOR_ROBOT pairs at once with a compatible searching
    robot within radio range (each is there with probability ``q``), else searches on.

    The scan chains ``scan_carrying_s_<i>`` end in ``carrying_s``; for every
    plan bond ``a + b`` each stage meets each searching partner at
    :func:`scan_constant` of ``q``, so a robot pairs before its scan ends
    with probability about ``1 - (1 - q)^C`` (``C`` compatible partners searching).
    """
    k_scan = scan_constant(q)
    for bond, enter in pair_entries:
        a, b = bond.reactants
        # ordered (a set of string pairs iterates in the hash seed's order)
        for me, other in dict.fromkeys([(a, b), (b, a)]):
            for stage in bld.chains.get(scanning(me), []):
                for products, prob in enter:
                    bld.react([stage, carrying(other)], products, k_scan * prob,
                              f"{bond.name}_in_range")


def _separate_chain(bld: _Builder, ph: Phase, stem: str, load: Mapping[str, int],
                    after: list[str]) -> str:
    """The SEPARATE_ROBOTS chain of one robot; returns the species a lock puts it in."""
    if not ph.stages:
        if len(after) != 1:
            raise NetworkError("a separation must end in one robot species")
        return after[0]
    state = "SEPARATE_ROBOTS"
    names = _chain(bld, stem, ph.stages, ph.mean_s, load, state, [(after, 1.0)], stem)
    return names[0]
