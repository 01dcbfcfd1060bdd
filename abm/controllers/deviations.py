"""The controllers' departures from the report's text, each one switchable.

Every behaviour the robot controller adds to report section 3.1 (as opposed
to an interpretation of an ambiguous sentence) is one field of
:class:`ControllerOptions`. The defaults are the project's controllers;
:meth:`ControllerOptions.literal` turns every one off: the report's text only
(scenario key ``literal = true``, ``swarm-assembly run --literal``). The
table of what each does, why it is on, and what the report's scenario
measures without it is in ``docs/controllers.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from abm.controllers.states import CONTROL_STEP_MS

DEVIATIONS = (
    "approach_steering",
    "pairing_handshake",
    "pairing_clearance",
    "spin_reversal",
    "stall_escape",
    "put_down",
)
"""Names of the switchable departures from the report (``deviations_off`` keys)."""


@dataclass(frozen=True)
class ControllerOptions:
    """Which departures from the report a robot controller makes.

    Attributes:
        approach_steering: APPROACH_PIECE / APPROACH_ROBOT steer towards the
            target's emitter while moving forward (off: straight ahead).
        pairing_handshake: Pair only with a robot that is free or pairs with
            this one, and leave a pairing the partner has left (backing up as
            after a timeout).
        pairing_clearance: Back away from a partner closer than
            ``PAIRING_CLEARANCE_M`` before aligning with it.
        spin_reversal: Reverse an alignment spin that is blocked.
        stall_escape: Contact and progress sensing in the wander states:
            back up and turn when stalled or when not getting anywhere.
        put_down_steps: Put a carried base piece down after this many steps
            in SEARCH_FOR_ROBOT with no compatible partner; 0 is off.
    """

    approach_steering: bool = True
    pairing_handshake: bool = True
    pairing_clearance: bool = True
    spin_reversal: bool = True
    stall_escape: bool = True
    put_down_steps: int = 0

    @classmethod
    def literal(cls) -> ControllerOptions:
        """The report's text only: every departure off."""
        return cls(False, False, False, False, False, 0)

    @classmethod
    def build(
        cls,
        *,
        literal: bool = False,
        stall_escape: bool = True,
        put_down_timeout_s: float = 0.0,
        off: tuple[str, ...] = (),
    ) -> ControllerOptions:
        """Options from a scenario's keys.

        Args:
            literal: The report's text only (overrides everything else).
            stall_escape: The wander states' contact and progress sensing.
            put_down_timeout_s: Put-down timeout in simulated seconds (0 off).
            off: Names of :data:`DEVIATIONS` to turn off.
        """
        if literal:
            return cls.literal()
        opts = cls(stall_escape=stall_escape, put_down_steps=seconds_to_steps(put_down_timeout_s))
        changes = {name: False for name in off if name != "put_down"}
        if "put_down" in off:
            changes["put_down_steps"] = 0
        return replace(opts, **changes)

    @property
    def is_literal(self) -> bool:
        """True when every departure is off."""
        return self == ControllerOptions.literal()


def seconds_to_steps(seconds: float) -> int:
    """Simulated seconds as whole control steps (rounded)."""
    return round(seconds * 1000 / CONTROL_STEP_MS)
