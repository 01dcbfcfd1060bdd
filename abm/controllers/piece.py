"""The piece controller of report section 3.2, for any plan.

One handler per state, named as the report (``_free`` is 3.2.1, ...
``_null_state`` is 3.2.9); the report's PIECE_5 ... PIECE_8 (3.2.5 - 3.2.8)
are one handler, ``_piece_n``, for every product state ``PIECE_<p>``. The
mapping to the report and every interpretation are in ``docs/controllers.md``.

The faces come from the puzzle object (``docs/puzzle.md``). A carried base
piece arms the face of its bond with its robot's partner once the robot has
turned it for that partner (report 3.1.5), else the face of its first bond.
When the armed face locks, a CARRIED piece enters ``PIECE_<q>`` of the new
product ``q`` if it bonds again later or ``q`` is final, else NULL_STATE
(3.2.4: 1 and 4 sleep, 3 enters PIECE_6, 2 enters PIECE_5 or PIECE_8); a
piece in ``PIECE_<p>`` enters ``PIECE_<q>`` when the face of its bond to
``q`` locks (3.2.5 - 3.2.7). On entering a state a piece arms the face of its
next bond, if it has one.

A piece's "outward-facing magnet locks" is a change of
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
from abm.controllers.states import (
    CLAIMED_TIMEOUT_STEPS,
    PIECE_ALIGN_Z_TOL,
    AnyPieceState,
    PieceState,
    ProductState,
    RobotState,
)
from abm.errors import ScenarioError

if TYPE_CHECKING:
    from abm.controllers.strategy import PuzzleView

PS = PieceState
CLAIMING_ROBOT_STATES = frozenset(
    s.value
    for s in (RobotState.ALIGN_WITH_PIECE, RobotState.APPROACH_PIECE, RobotState.ROTATE_PIECE)
)
"""A FREE piece is claimed by a robot in one of these states naming its id (3.2.1)."""
CARRIER_STATE = RobotState.ROTATE_PIECE.value
"""A robot in this state naming a ROTATING piece holds it on its bar (3.1.4)."""
APPROACHING_STATE = RobotState.APPROACH_ROBOT.value
"""A robot of the bond in this state is due a Lock message (3.2.5 - 3.2.8)."""

class PieceController:
    """Finite state machine of one piece (report 3.2).

    Args:
        piece_id: The piece's unique id (pieces are ``R..R+P-1``).
        piece_type: Its base type.
        puzzle: The puzzle (plan and faces), see
            :class:`~abm.controllers.strategy.PuzzleView`.

    Raises:
        ScenarioError: if the type is not a base species of the plan.

    Attributes:
        state: The current :class:`PieceState` or :class:`ProductState`.
        transitions: ``(step, from, to)`` since last drained.
        claimed_by: Robot that claimed and carries the piece (-1 none).
        outward_face: The face last armed (None before the first).
        species: The species the piece belongs to (its type until it bonds).
        cell: Its index among that species' pieces (``puzzle.cells``).
    """

    def __init__(self, piece_id: int, piece_type: str, puzzle: PuzzleView) -> None:
        plan = puzzle.plan
        if piece_type not in plan.base_species:
            raise ScenarioError(
                f"piece type {piece_type!r} is not a base species; valid: {plan.base_species}"
            )
        self.piece_id = piece_id
        self.piece_type = piece_type
        self.puzzle = puzzle
        self.plan = plan
        self.species = piece_type
        self.cell = 0
        self.state: AnyPieceState = PS.FREE
        self.transitions: list[tuple[int, AnyPieceState, AnyPieceState]] = []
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
        self._next = None  # (bond, face) of the piece's next bond while in a product
        self._free_msg = Message(piece_id, PIECE, PS.FREE.value, piece_type, piece_id)
        self._plain_key: tuple | None = None
        self._reactant_sets: dict[str, frozenset[str]] = {}
        self._handler_of: AnyPieceState | None = None
        self._handler = None
        self._plain_message: Message | None = None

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
        state = self.state
        if state is not self._handler_of:  # the state's handler, looked up on a change
            self._handler_of = state
            self._handler = self._HANDLERS.get(state, type(self)._PRODUCT_HANDLER)  # PIECE_<p>
        return self._handler(self, sensors)

    def drain_transitions(self) -> list[tuple[int, AnyPieceState, AnyPieceState]]:
        """Return and clear the transitions recorded since the last call."""
        out, self.transitions = self.transitions, []
        return out

    @property
    def sleeping(self) -> bool:
        """True when no step is needed until a message arrives (FREE) or ever (NULL_STATE)."""
        return self.state is PS.FREE or self.state is PS.NULL_STATE

    @property
    def wakes_at(self) -> int | None:
        """The step at which a CLAIMED piece's timeout fires (None in any other state).

        A CLAIMED piece reads no message (3.2.2): until that step only its top
        magnet locking changes it, so it can sleep until then, repeating its
        packet, unless a magnet event wakes it first.
        """
        if self.state is PS.CLAIMED:
            return self._entered + CLAIMED_TIMEOUT_STEPS + 1
        return None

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
        if rec is not None and rec.message.state == CARRIER_STATE:
            command.emit = self._message()
        return command

    # --- 3.2.5 - 3.2.8 --------------------------------------------------------
    def _piece_n(self, s: PieceSensors) -> PieceCommand:
        due = self._lock_due(s)
        if self._next is not None and s.side_locked and self._side_ready:
            bond, face = self._next  # "if the piece is type t and its outward magnet locks"
            self.cell = self._cell_after(bond, face)
            self.species = bond.product
            return self._bonded(ProductState(bond.product))
        if not due:
            return PieceCommand()
        robot = due[self._lock_turn % len(due)]
        self._lock_turn += 1
        product = self.state.product
        return PieceCommand(emit=self._message(lock_type=product, lock_robot=robot))

    # --- 3.2.9 ----------------------------------------------------------------
    def _null_state(self, s: PieceSensors) -> PieceCommand:
        return PieceCommand()

    _HANDLERS: ClassVar[dict] = {
        PS.FREE: _free,
        PS.CLAIMED: _claimed,
        PS.ROTATING: _rotating,
        PS.CARRIED: _carried,
        PS.NULL_STATE: _null_state,
    }
    _PRODUCT_HANDLER = _piece_n
    """Handler of every ``PIECE_<p>`` state."""

    # --- helpers ----------------------------------------------------------------
    def _enter(self, new: AnyPieceState) -> None:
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
        self.species, self.cell, self._next = self.piece_type, 0, None
        self._carrier_msg = None
        self._enter(PS.FREE)
        disarm = self.outward_face is not None
        self.outward_face = None
        return PieceCommand(emit=self._free_msg, disarm_side=disarm)

    def _from_carrier(self, s: PieceSensors) -> Received | None:
        """This step's packet from the robot carrying the piece (None if none came).

        The carrier is the robot whose bar locked the piece (3.2.3: "the
        robot's emitter"; 3.2.4: "the robot carrying it"). It is the claimer
        unless two robots approached the piece and the other one locked it
        first (3.2.2 checks only that the top magnet locked): while ROTATING,
        a packet from a robot in ROTATE_PIECE naming this piece comes from the
        robot that holds it, and its sender becomes the carrier. Without this
        the piece would turn towards the wrong robot and be carried with its
        bonding face backwards, never to bond.
        """
        found = None
        rotating = self.state is PS.ROTATING
        for r in s.inbox:
            m = r.message
            if m.sender == self.claimed_by:
                found = r
            elif (
                rotating
                and m.state == CARRIER_STATE
                and m.piece_id == self.piece_id
                and m.sender_kind == ROBOT
            ):
                self.claimed_by = m.sender
                found = r
        if found is not None:
            self._carrier_msg = found.message
        return found

    def _carried_face(self) -> str:
        """The face aimed at the robot's partner once it turned the piece, else the first."""
        m = self._carrier_msg
        if m is not None and m.piece_flipped:
            if self.plan.bond_for(self.piece_type, m.partner_type) is not None:
                role = 0 if m.partner_id < 0 or self.claimed_by < m.partner_id else 1
                return self.puzzle.outward_face(self.piece_type, m.partner_type, role)
            turned = self._turned_faces()
            if len(turned) == 1:  # partner unknown, but only one bond needs a turn
                return turned.pop()
            if self.outward_face is not None:
                return self.outward_face
        return self.puzzle.outward_face(self.piece_type)

    def _turned_faces(self) -> set[str]:
        """Faces other than the default that the piece's bonds need."""
        default = self.puzzle.outward_face(self.piece_type)
        faces = set()
        for bond in self.plan.consumers(self.piece_type):
            for role, other in enumerate(bond.reactants[::-1]):
                if bond.reactants[role] == self.piece_type:
                    faces.add(self.puzzle.outward_face(self.piece_type, other, role))
        return faces - {default}

    def _carried_bond(self):
        """The bond the locked face belongs to: with the robot's partner, else by face."""
        m = self._carrier_msg
        partner = m.partner_type if m is not None else "0"
        bond = self.plan.bond_for(self.piece_type, partner)
        if bond is not None:
            return bond
        for bond in self.plan.consumers(self.piece_type):
            other = bond.reactants[1] if bond.reactants[0] == self.piece_type else bond.reactants[0]
            if self.puzzle.outward_face(self.piece_type, other) == self.outward_face:
                return bond
        return self.plan.consumers(self.piece_type)[0]

    def _carried_next(self) -> AnyPieceState:
        """3.2.4: PIECE_<q> if the piece bonds again later or q is final, else NULL_STATE."""
        bond = self._carried_bond()
        self.cell = self._cell_after(bond, self.outward_face)
        self.species = bond.product
        if bond.product in self.plan.finals:
            return ProductState(bond.product)
        if self.puzzle.next_face(self.species, self.cell) is None:
            return PS.NULL_STATE
        return ProductState(bond.product)

    def _cell_after(self, bond, face: str | None) -> int:
        return self.puzzle.enter(self.species, self.cell, bond, face)

    def _bonded(self, new: AnyPieceState) -> PieceCommand:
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
        nxt = None if new is PS.NULL_STATE else self.puzzle.next_face(self.species, self.cell)
        self._next = nxt
        face = None if self._next is None else self._next[1]
        self._side_ready = False  # the face that just locked is still armed ...
        return PieceCommand(outward_face=self._arm(face))  # ... unless a fresh one is

    def _lock_due(self, s: PieceSensors) -> list[int]:
        """Robots of the bond, approaching and still reporting a reactant type."""
        product = self.state.product
        reactants = self._reactants(product)
        approaching = APPROACHING_STATE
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

    def _reactants(self, product: str) -> frozenset[str]:
        """The two species that bond into ``product`` (none for a base piece), kept."""
        got = self._reactant_sets.get(product)
        if got is None:
            bond = self.plan.bond_producing(product)
            got = frozenset(bond.reactants) if bond is not None else frozenset()
            self._reactant_sets[product] = got
        return got

    def _message(self, **extra) -> Message:
        """The piece's packet: state, type, claimer (and ``extra`` fields).

        Without extra fields the last packet is sent again while its content
        holds (messages are immutable), as robots do: a CLAIMED piece emits
        the same packet every step of its wait."""
        if not extra:
            key = (self.state, self.piece_type, self.claimed_by)
            if key == self._plain_key:
                return self._plain_message
        msg = Message(
            sender=self.piece_id,
            sender_kind=PIECE,
            state=self.state.value,
            piece_type=self.piece_type,
            piece_id=self.piece_id,
            claimed_by=self.claimed_by,
            **extra,
        )
        if not extra:
            self._plain_key, self._plain_message = key, msg
        return msg
