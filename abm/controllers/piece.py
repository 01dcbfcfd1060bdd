"""The piece controller of report section 3.2: a nine-state machine.

One handler per state, named as the report (``_free`` is 3.2.1, ...
``_null_state`` is 3.2.9). The mapping to the report and every
interpretation are in ``docs/controllers.md``.

Faces follow the lead's puzzle decision (docs/CONTRACTS.md): the final 8 is
the chain ``1 | 2a | 3 | 4 | 2b``; a carried piece arms one outward face
(1: E, 2: A, or B once its robot has turned it by pi, 3: E, 4: W); after a
bond the piece that holds the product's outward face arms it (5: 2.B,
6: 3.W, 7: 4.E). A piece's "outward-facing magnet locks" is a change of
``PieceSensors.side_locked`` to True: a reading True right after a fresh
face is armed (readings describe the face last armed), or after a reading
False; a face that stays locked from one state into the next does not lock
again.

"Lock" messages go to the two robots of the bond that formed the piece
(the robot holding the piece's group and the robot it paired with, learned
from their messages), one per step in turn, for as long as such a robot
still reports a reactant type (report 3.2.5 - 3.2.8).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, ClassVar

from abm.controllers.io import PieceCommand, PieceSensors, Received
from abm.controllers.messages import NO_ID, PIECE, ROBOT, Message
from abm.controllers.states import CLAIMED_TIMEOUT_STEPS, PIECE_ALIGN_Z_TOL, PieceState, RobotState
from abm.errors import ScenarioError

if TYPE_CHECKING:
    from reactions.plan import AssemblyPlan

PS = PieceState
CLAIMING_ROBOT_STATES = frozenset(
    s.value
    for s in (RobotState.ALIGN_WITH_PIECE, RobotState.APPROACH_PIECE, RobotState.ROTATE_PIECE)
)
"""A FREE piece is claimed by a robot in one of these states naming its id (3.2.1)."""

CARRIED_OUTWARD = {"1": "E", "2": "A", "3": "E", "4": "W"}
"""Outward face of a carried base piece."""

FLIPPED_OUTWARD = {"2": "B"}
"""Outward face of a carried piece its robot has turned by pi."""

PRODUCT_OUTWARD = {PS.PIECE_5: {"2": "B"}, PS.PIECE_6: {"3": "W"}}
"""Outward face of a product, armed by the piece (by type) that carries it."""

NULL_OUTWARD = {"4": "E"}
"""Piece 4 enters NULL_STATE at 3 + 4 -> 6 but its E face is the outward face
of 7: it arms it as it goes to sleep."""

CARRIED_NEXT = {"1": PS.NULL_STATE, "4": PS.NULL_STATE, "3": PS.PIECE_6}
"""State after the outward magnet of a CARRIED piece locks (3.2.4); piece 2 by partner."""

PIECE2_NEXT = {"1": PS.PIECE_5, "7": PS.PIECE_8}
"""A carried piece 2 enters PIECE_5 beside a 1 and PIECE_8 beside a 7 (3.2.4)."""

SIDE_LOCK_NEXT = {
    PS.PIECE_5: ("2", PS.PIECE_7),
    PS.PIECE_6: ("3", PS.PIECE_7),
    PS.PIECE_7: ("2", PS.PIECE_8),
}
"""(type, next state): 'if the piece is type t and its outward magnet locks' (3.2.5-3.2.7)."""

PRODUCT_OF = {PS.PIECE_5: "5", PS.PIECE_6: "6", PS.PIECE_7: "7", PS.PIECE_8: "8"}


class PieceController:
    """Finite state machine of one piece (report 3.2).

    Args:
        piece_id: The piece's unique id (pieces are ``R..R+P-1``).
        piece_type: Its base type, ``"1"`` .. ``"4"``.
        plan: The assembly plan (the report's: its products are 5..8).

    Raises:
        ScenarioError: if the type is not a base species of the plan, or
            the plan lacks a product of PIECE_5 .. PIECE_8.

    Attributes:
        state: The current :class:`PieceState`.
        transitions: ``(step, from, to)`` since last drained.
        claimed_by: Robot that claimed and carries the piece (-1 none).
        outward_face: The face last armed (None before the first).
    """

    def __init__(self, piece_id: int, piece_type: str, plan: AssemblyPlan) -> None:
        if piece_type not in plan.base_species:
            raise ScenarioError(
                f"piece type {piece_type!r} is not a base species; valid: {plan.base_species}"
            )
        self._reactants: dict[PieceState, frozenset[str]] = {}
        for state, product in PRODUCT_OF.items():
            bond = plan.bond_producing(product)
            if bond is None:
                raise ScenarioError(f"plan has no bond producing {product!r} (state {state.name})")
            self._reactants[state] = frozenset(bond.reactants)
        self.piece_id = piece_id
        self.piece_type = piece_type
        self.plan = plan
        self.state = PS.FREE
        self.transitions: list[tuple[int, PieceState, PieceState]] = []
        self.claimed_by = NO_ID
        self.outward_face: str | None = None
        self._now = 0
        self._entered = 0
        self._side_ready = False  # a lock now is a change: face fresh or seen unlocked
        self._carrier_msg: Message | None = None
        self._holder = NO_ID
        self._holder_msg: Message | None = None
        self._pair: set[int] = set()
        self._done: set[int] = set()  # robots of the bond that no longer need a Lock
        self._lock_turn = 0
        self._free_msg = Message(piece_id, PIECE, PS.FREE.value, piece_type, piece_id)

    # --- the step -------------------------------------------------------------
    def step(self, sensors: PieceSensors) -> PieceCommand:
        """Advance one control step.

        Args:
            sensors: This step's magnet status and inbox.

        Returns:
            The message to emit and magnet commands.
        """
        self._now = sensors.step
        if not sensors.side_locked:
            self._side_ready = True
        return self._HANDLERS[self.state](self, sensors)

    def drain_transitions(self) -> list[tuple[int, PieceState, PieceState]]:
        """Return and clear the transitions recorded since the last call."""
        out, self.transitions = self.transitions, []
        return out

    @property
    def sleeping(self) -> bool:
        """True when no step is needed until a message arrives (FREE) or ever (NULL_STATE)."""
        return self.state is PS.FREE or self.state is PS.NULL_STATE

    @property
    def beacon(self) -> Message | None:
        """The message a sleeping FREE piece repeats every step (None otherwise)."""
        return self._free_msg if self.state is PS.FREE else None

    @property
    def elapsed(self) -> int:
        """Steps spent in the current state."""
        return self._now - self._entered

    # --- 3.2.1 ----------------------------------------------------------------
    def _free(self, s: PieceSensors) -> PieceCommand:
        claimers = [
            r.message.sender
            for r in s.inbox
            if r.message.sender_kind == ROBOT
            and r.message.piece_id == self.piece_id
            and r.message.state in CLAIMING_ROBOT_STATES
        ]
        if claimers:
            self.claimed_by = self.claimed_by if self.claimed_by in claimers else claimers[0]
            self._enter(PS.CLAIMED)
            return PieceCommand(emit=self._message())
        return PieceCommand(emit=self._free_msg)

    # --- 3.2.2 ----------------------------------------------------------------
    def _claimed(self, s: PieceSensors) -> PieceCommand:
        if s.top_locked:
            self._enter(PS.ROTATING)
        elif self.elapsed > CLAIMED_TIMEOUT_STEPS:
            self._enter(PS.FREE)
            return PieceCommand(emit=self._free_msg)
        return PieceCommand(emit=self._message())

    # --- 3.2.3 ----------------------------------------------------------------
    def _rotating(self, s: PieceSensors) -> PieceCommand:
        if not s.top_locked:
            return self._back_to_free()
        rec = self._from_carrier(s)
        if rec is None:
            return PieceCommand(emit=self._message())
        x, _, z = rec.direction
        if abs(z - 1.0) < PIECE_ALIGN_Z_TOL:
            self._enter(PS.CARRIED)
            return PieceCommand(emit=self._message(), outward_face=self._arm(self._carried_face()))
        return PieceCommand(emit=self._message(angle=math.atan2(x, z)))

    # --- 3.2.4 ----------------------------------------------------------------
    def _carried(self, s: PieceSensors) -> PieceCommand:
        rec = self._from_carrier(s)
        if s.side_locked and self._side_ready:
            return self._bonded(self._carried_next())
        if not s.top_locked:
            return self._back_to_free()
        face = self._carried_face()
        command = PieceCommand(outward_face=self._arm(face) if face != self.outward_face else None)
        if rec is not None and rec.message.state == RobotState.ROTATE_PIECE.value:
            command.emit = self._message()
        return command

    # --- 3.2.5 - 3.2.8 --------------------------------------------------------
    def _piece_n(self, s: PieceSensors) -> PieceCommand:
        due = self._lock_due(s)
        rule = SIDE_LOCK_NEXT.get(self.state)
        if rule is not None and rule[0] == self.piece_type and s.side_locked and self._side_ready:
            return self._bonded(rule[1])
        if not due:
            return PieceCommand()
        robot = due[self._lock_turn % len(due)]
        self._lock_turn += 1
        product = PRODUCT_OF[self.state]
        return PieceCommand(emit=self._message(lock_type=product, lock_robot=robot))

    # --- 3.2.9 ----------------------------------------------------------------
    def _null_state(self, s: PieceSensors) -> PieceCommand:
        return PieceCommand()

    _HANDLERS: ClassVar[dict] = {
        PS.FREE: _free,
        PS.CLAIMED: _claimed,
        PS.ROTATING: _rotating,
        PS.CARRIED: _carried,
        PS.PIECE_5: _piece_n,
        PS.PIECE_6: _piece_n,
        PS.PIECE_7: _piece_n,
        PS.PIECE_8: _piece_n,
        PS.NULL_STATE: _null_state,
    }

    # --- helpers ----------------------------------------------------------------
    def _enter(self, new: PieceState) -> None:
        self.transitions.append((self._now, self.state, new))
        self.state = new
        self._entered = self._now

    def _arm(self, face: str | None) -> str | None:
        if face is not None:  # a fresh face: the next reading is of this face
            self.outward_face = face
            self._side_ready = True
        return face

    def _back_to_free(self) -> PieceCommand:
        self.claimed_by = NO_ID
        self._carrier_msg = None
        self._enter(PS.FREE)
        disarm = self.outward_face is not None
        self.outward_face = None
        return PieceCommand(emit=self._free_msg, disarm_side=disarm)

    def _from_carrier(self, s: PieceSensors) -> Received | None:
        found = None
        for r in s.inbox:
            if r.message.sender == self.claimed_by:
                found = r
        if found is not None:
            self._carrier_msg = found.message
        return found

    def _carried_face(self) -> str:
        m = self._carrier_msg
        if m is not None and m.piece_flipped and self.piece_type in FLIPPED_OUTWARD:
            return FLIPPED_OUTWARD[self.piece_type]
        return CARRIED_OUTWARD.get(self.piece_type, "E")

    def _carried_next(self) -> PieceState:
        nxt = CARRIED_NEXT.get(self.piece_type)
        if nxt is not None:
            return nxt
        m = self._carrier_msg
        partner = m.partner_type if m is not None else "0"
        if partner in PIECE2_NEXT:
            return PIECE2_NEXT[partner]
        return PS.PIECE_8 if m is not None and m.piece_flipped else PS.PIECE_5

    def _bonded(self, new: PieceState) -> PieceCommand:
        """The outward magnet locked: note the bond's robots, enter ``new``, arm the next face."""
        if self.state is PS.CARRIED:
            lead = self.claimed_by
            lead_msg = self._carrier_msg
        else:
            lead, lead_msg = self._holder, self._holder_msg
        self._pair = {lead} if lead != NO_ID else set()
        if lead_msg is not None and lead_msg.partner_id != NO_ID:
            self._pair.add(lead_msg.partner_id)
        self._holder, self._holder_msg, self._lock_turn = NO_ID, None, 0
        self._done = set()
        self._enter(new)
        if new is PS.NULL_STATE:
            return PieceCommand(outward_face=self._arm(NULL_OUTWARD.get(self.piece_type)))
        face = PRODUCT_OUTWARD.get(new, {}).get(self.piece_type)
        self._side_ready = False  # the face that just locked is still armed ...
        return PieceCommand(outward_face=self._arm(face))  # ... unless a fresh one is

    def _lock_due(self, s: PieceSensors) -> list[int]:
        """Robots of the bond, approaching and still reporting a reactant type."""
        reactants = self._reactants[self.state]
        product = PRODUCT_OF[self.state]
        approaching = RobotState.APPROACH_ROBOT.value
        due: set[int] = set()
        for r in s.inbox:
            m = r.message
            if m.sender_kind != ROBOT:
                continue
            if m.sender == self._holder:
                self._holder_msg = m
            member = m.sender in self._pair
            if not member and m.state == approaching and m.sender not in self._done:
                # a robot approaching a robot of the bond; or, robots unknown, any approaching
                unknown = not self._pair and m.piece_type in reactants
                member = m.partner_id in self._pair or unknown
                if member:
                    self._pair.add(m.sender)
            if not member:
                continue
            if m.piece_type == product:
                self._holder, self._holder_msg = m.sender, m
            if m.piece_type not in reactants:
                self._done.add(m.sender)
            elif m.state == approaching and m.sender not in self._done:
                due.add(m.sender)
        return sorted(due)

    def _message(self, **extra) -> Message:
        return Message(
            sender=self.piece_id,
            sender_kind=PIECE,
            state=self.state.value,
            piece_type=self.piece_type,
            piece_id=self.piece_id,
            claimed_by=self.claimed_by,
            **extra,
        )
