"""The radio message and its compact encoding (57600 bit/s budget)."""

from __future__ import annotations

import pytest

from abm.controllers.messages import Message, decode, encode

BYTES_PER_STEP = 57600 * 0.032 / 8


@pytest.mark.parametrize(
    "message,size",
    [
        (Message(0, "robot", "SEARCH_FOR_PIECE", "0", -1), 22),
        (Message(3, "robot", "APPROACH_ROBOT", "5", 17, partner_type="6", partner_id=2), 22),
        (Message(2, "robot", "SEARCH_FOR_ROBOT", "2", 9, piece_flipped=True), 22),
        (Message(9, "piece", "ROTATING", "2", 9, angle=0.25, claimed_by=2), 26),
        (Message(9, "piece", "PIECE_5", "2", 9, lock_type="5", lock_robot=3), 28),
        (Message(9, "robot", "WANDER", "2", 9), 29),  # a state outside the report's
    ],
)
def test_encoding_round_trips_and_nbytes_is_its_length(message, size):
    raw = encode(message)
    assert len(raw) == message.nbytes == size
    assert decode(raw) == message
    assert size < BYTES_PER_STEP


def test_lock_message_is_recognised():
    assert Message(9, "piece", "PIECE_8", "2", 9, lock_type="8", lock_robot=0).is_lock
    assert not Message(9, "piece", "FREE", "2", 9).is_lock


def test_overlong_string_is_rejected():
    with pytest.raises(ValueError, match="longer than 255"):
        encode(Message(0, "robot", "SEARCH_FOR_PIECE", "x" * 300, -1))
