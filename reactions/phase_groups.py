"""Groups of a phase model's parameters, and models that take one group from another.

The geometry-only model (:func:`reactions.phase_model.nominal_model`) and a
calibrated one differ in every phase and in the encounter factors. To say
which measured quantity the geometry-only model lacks, a group of parameters
is taken from the calibrated model into the nominal one (or the other way
round) and the two predictions are compared (``experiments.nominal_gap``).

A group is either a set of controller phases (each :class:`Phase` whole:
success probability, durations of successes and failures, retries) or a set
of :class:`Geometry` fields (the encounter factors; the geometry's lengths
and speeds are the same in both models).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping

from reactions.errors import ReactionsError
from reactions.phase_network import (
    PAIR_PHASES,
    PAIRING,
    PICKUP_PHASES,
    SEPARATE_KEEP,
    SEPARATE_LEAVE,
    PhaseParameters,
)

PHASE_GROUPS: Mapping[str, tuple[str, ...]] = {
    "pick_up": PICKUP_PHASES,
    "pairing_outcome": (PAIRING,),
    "pairing_phases": PAIR_PHASES,
    "separation": (SEPARATE_KEEP, SEPARATE_LEAVE),
}
"""Controller phases by group: a pick-up's three phases (with their failures);
a pairing's success probability, its failures' durations and retries; the
durations of a successful pairing's three phases; the separation."""

GEOMETRY_GROUPS: Mapping[str, tuple[str, ...]] = {
    "partner_search": ("pairing_factor", "contact_factor", "bond_contact_factors",
                       "settle_rate", "settled_factor"),
}
"""Encounter factors by group: the search for a partner over its well-mixed
geometric constant (planned: ``pairing_factor``; stochastic: the contact
factors and the settling of carriers)."""

GROUPS: tuple[str, ...] = (*PHASE_GROUPS, *GEOMETRY_GROUPS)


def with_groups(base, donor, groups: Iterable[str]):
    """``base`` with the parameters of ``groups`` taken from ``donor``.

    Both are :class:`reactions.phase_model.PhaseModel`; everything else
    (plan, strategy, the other phases and geometry fields, the stochastic
    constants) is ``base``'s.

    Raises:
        ReactionsError: naming an unknown group.
    """
    groups = list(groups)
    bad = [g for g in groups if g not in GROUPS]
    if bad:
        raise ReactionsError(f"unknown parameter group {bad[0]!r}; valid: {', '.join(GROUPS)}")
    phases = dict(base.params.phases)
    fields = {}
    for group in groups:
        for name in PHASE_GROUPS.get(group, ()):
            if name in donor.params.phases:
                phases[name] = donor.params.phases[name]
            else:
                phases.pop(name, None)
        for name in GEOMETRY_GROUPS.get(group, ()):
            fields[name] = getattr(donor.params.geometry, name)
    geometry = dataclasses.replace(base.params.geometry, **fields)
    return dataclasses.replace(base, params=PhaseParameters(phases, geometry))
