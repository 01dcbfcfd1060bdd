"""The radio message of robots and pieces, and its compact on-air encoding.

A :class:`Message` carries what report section 3 says the agents emit:

- robot (3.1): its id, state, and the type and id of the piece it carries
  (``"0"`` and ``-1`` when none); in ALIGN_WITH_PIECE, APPROACH_PIECE and
  ROTATE_PIECE the piece it is going for (so that the piece can tell it is
  claimed, 3.2.1); ``partner_type`` / ``partner_id`` name the robot it pairs
  with (a piece 2 needs the partner's type to choose PIECE_5 or PIECE_8,
  3.2.4); ``piece_flipped`` says that its piece 2 is turned by pi (3.1.5);
- piece (3.2): its id, state and type; in ROTATING the ``angle``
  ``atan2(x, z)`` it must turn; in CLAIMED ``claimed_by``; a "Lock" message
  has ``lock_type`` (the new species) and ``lock_robot`` (the robot it is
  addressed to).

Fields added to the contract (all with defaults): ``partner_id``,
``piece_flipped``, ``claimed_by``.

Encoding (little endian, :func:`encode` / :func:`decode`, size
:attr:`Message.nbytes`)::

    uint32 sender | uint8 flags | uint8 state code
    str piece_type | int32 piece_id | str partner_type | int32 partner_id
    int32 claimed_by | [float32 angle] | [str lock_type | int32 lock_robot]

``str`` is a uint8 length and UTF-8 bytes; flags bit 0 = robot, 1 = angle
present, 2 = lock present, 3 = piece flipped; state code 0..17 indexes
:data:`STATE_CODES`, 255 is followed by the state name as a ``str``. A robot
message is 22 bytes, a piece's ROTATING message 26, a Lock message 28: the
57600 bit/s radio carries about 230 bytes per 32 ms step.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from functools import cached_property

from abm.controllers.states import PIECE_STATE_NAMES, ROBOT_STATE_NAMES

ROBOT = "robot"
PIECE = "piece"
NO_TYPE = "0"
NO_ID = -1
LOCK_WORD = "Lock"

STATE_CODES: tuple[str, ...] = ROBOT_STATE_NAMES + PIECE_STATE_NAMES
"""State names in code order (robot states 0..8, piece states 9..17)."""

_CODE_OF = {name: i for i, name in enumerate(STATE_CODES)}
_OTHER_STATE = 255
_F_ROBOT, _F_ANGLE, _F_LOCK, _F_FLIPPED = 1, 2, 4, 8
_HEAD = struct.Struct("<IBB")
_I32 = struct.Struct("<i")
_F32 = struct.Struct("<f")


@dataclass(frozen=True)
class Message:
    """One radio packet (see the module docstring for each field's meaning).

    Attributes:
        sender: Unique agent id (robots ``0..R-1``, pieces ``R..R+P-1``).
        sender_kind: ``"robot"`` or ``"piece"``.
        state: The sender's state name.
        piece_type: Robot: species it carries or goes for (``"0"`` none);
            piece: its own type.
        piece_id: Robot: id of that piece (``-1`` none); piece: its own id.
        partner_type: Robot: species carried by the robot it pairs with.
        angle: Piece in ROTATING: the angle ``atan2(x, z)`` it must turn.
        lock_type: "Lock" message: the species that was formed.
        lock_robot: "Lock" message: the robot it is addressed to.
        partner_id: Robot: id of the robot it pairs with (``-1`` none).
        piece_flipped: Robot: its piece 2 is turned by pi (report 3.1.5).
        claimed_by: Piece in CLAIMED or later: the robot that claimed it.
    """

    sender: int
    sender_kind: str
    state: str
    piece_type: str
    piece_id: int
    partner_type: str = NO_TYPE
    angle: float | None = None
    lock_type: str | None = None
    lock_robot: int | None = None
    partner_id: int = NO_ID
    piece_flipped: bool = False
    claimed_by: int = NO_ID

    @property
    def is_lock(self) -> bool:
        """True for a "Lock" message (report 3.2.5 - 3.2.8)."""
        return self.lock_type is not None

    @cached_property
    def nbytes(self) -> int:
        """Size of the packet on air in bytes (``len(encode(self))``)."""
        size = _HEAD.size + 4 + 4 + 4  # piece_id, partner_id, claimed_by
        size += 1 + len(self.piece_type.encode()) + 1 + len(self.partner_type.encode())
        if self.state not in _CODE_OF:
            size += 1 + len(self.state.encode())
        if self.angle is not None:
            size += 4
        if self.lock_type is not None:
            size += 1 + len(self.lock_type.encode()) + 4
        return size


def _put_str(out: bytearray, text: str) -> None:
    raw = text.encode()
    if len(raw) > 255:
        raise ValueError(f"message string {text!r} is longer than 255 bytes")
    out.append(len(raw))
    out += raw


def _get_str(data: bytes, pos: int) -> tuple[str, int]:
    n = data[pos]
    return data[pos + 1 : pos + 1 + n].decode(), pos + 1 + n


def encode(message: Message) -> bytes:
    """Pack a message into its compact on-air form (module docstring).

    Args:
        message: The message.

    Returns:
        The packet bytes; ``len`` equals ``message.nbytes``.
    """
    flags = _F_ROBOT if message.sender_kind == ROBOT else 0
    if message.angle is not None:
        flags |= _F_ANGLE
    if message.lock_type is not None:
        flags |= _F_LOCK
    if message.piece_flipped:
        flags |= _F_FLIPPED
    code = _CODE_OF.get(message.state, _OTHER_STATE)
    out = bytearray(_HEAD.pack(message.sender, flags, code))
    if code == _OTHER_STATE:
        _put_str(out, message.state)
    _put_str(out, message.piece_type)
    out += _I32.pack(message.piece_id)
    _put_str(out, message.partner_type)
    out += _I32.pack(message.partner_id)
    out += _I32.pack(message.claimed_by)
    if message.angle is not None:
        out += _F32.pack(message.angle)
    if message.lock_type is not None:
        _put_str(out, message.lock_type)
        out += _I32.pack(NO_ID if message.lock_robot is None else message.lock_robot)
    return bytes(out)


def decode(data: bytes) -> Message:
    """Unpack a packet made by :func:`encode` (the angle comes back as float32).

    Args:
        data: The packet bytes.

    Returns:
        The message.
    """
    sender, flags, code = _HEAD.unpack_from(data, 0)
    pos = _HEAD.size
    if code == _OTHER_STATE:
        state, pos = _get_str(data, pos)
    else:
        state = STATE_CODES[code]
    piece_type, pos = _get_str(data, pos)
    (piece_id,) = _I32.unpack_from(data, pos)
    partner_type, pos = _get_str(data, pos + 4)
    partner_id, claimed_by = struct.unpack_from("<ii", data, pos)
    pos += 8
    angle = lock_type = lock_robot = None
    if flags & _F_ANGLE:
        (angle,) = _F32.unpack_from(data, pos)
        pos += 4
    if flags & _F_LOCK:
        lock_type, pos = _get_str(data, pos)
        (lock_robot,) = _I32.unpack_from(data, pos)
    return Message(
        sender=sender,
        sender_kind=ROBOT if flags & _F_ROBOT else PIECE,
        state=state,
        piece_type=piece_type,
        piece_id=piece_id,
        partner_type=partner_type,
        angle=angle,
        lock_type=lock_type,
        lock_robot=lock_robot,
        partner_id=partner_id,
        piece_flipped=bool(flags & _F_FLIPPED),
        claimed_by=claimed_by,
    )
