"""States, timeouts, tolerances and speeds of the robot and piece controllers.

Every number the report's section 3 names lives here under one name, so that
``abm/controllers/robot.py`` and ``abm/controllers/piece.py`` read like the
report. All durations are in control steps of 32 ms (the report's time step).

Speeds the report leaves open (spin, approach, back-up) are documented
constants chosen for the Khepera III model of ``docs/domain_notes.md``:
wheel radius 0.0212 m, track 0.09156 m, so a spin at ``w`` rad/s turns the
robot at ``0.463 w`` rad/s, and a straight drive at ``w`` rad/s moves it at
``0.0212 w`` m/s.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass


class RobotState(enum.Enum):
    """The nine robot states of report section 3.1 (3.1.1 ... 3.1.9)."""

    SEARCH_FOR_PIECE = "SEARCH_FOR_PIECE"
    ALIGN_WITH_PIECE = "ALIGN_WITH_PIECE"
    APPROACH_PIECE = "APPROACH_PIECE"
    ROTATE_PIECE = "ROTATE_PIECE"
    SEARCH_FOR_ROBOT = "SEARCH_FOR_ROBOT"
    ALIGN_WITH_ROBOT = "ALIGN_WITH_ROBOT"
    WAIT = "WAIT"
    APPROACH_ROBOT = "APPROACH_ROBOT"
    SEPARATE_ROBOTS = "SEPARATE_ROBOTS"


class PieceState(enum.Enum):
    """The piece states of report section 3.2 that every plan has (3.2.1 - 3.2.4, 3.2.9).

    The report's PIECE_5 ... PIECE_8 (3.2.5 - 3.2.8) are :class:`ProductState`
    values: one ``PIECE_<p>`` per product ``p`` of the plan.
    """

    FREE = "FREE"
    CLAIMED = "CLAIMED"
    ROTATING = "ROTATING"
    CARRIED = "CARRIED"
    NULL_STATE = "NULL_STATE"


@dataclass(frozen=True)
class ProductState:
    """``PIECE_<product>``: the piece is part of ``product`` (report 3.2.5 - 3.2.8).

    Attributes:
        product: The plan's product species.
    """

    product: str

    @property
    def value(self) -> str:
        """The state's name, e.g. ``"PIECE_5"``."""
        return f"PIECE_{self.product}"

    @property
    def name(self) -> str:
        """Same as :attr:`value` (as for :class:`PieceState`)."""
        return self.value


AnyPieceState = PieceState | ProductState


# --- Time step (report 3.1, 3.2) -----------------------------------------------
CONTROL_STEP_MS = 32
"""The report's time step, 32 ms: every controller, the scheduler and the radio use it."""

CONTROL_STEP_S = CONTROL_STEP_MS / 1000.0
"""The time step in seconds (0.032)."""

# --- Robot error checks (report 3.1.2 - 3.1.8) --------------------------------
STATE_TIMEOUT_STEPS = 700
"""A robot that 'remains in this state for more than 700 time steps' gives up."""

BACKUP_STEPS = 200
"""Back-up after a 700-step timeout in ALIGN_*/APPROACH_PIECE/ROTATE_PIECE/WAIT."""

APPROACH_ROBOT_BACKUP_STEPS = 350
"""Back-up after a 700-step timeout in APPROACH_ROBOT (report 3.1.8)."""

MESSAGE_SILENCE_STEPS = 30
"""'Receives no messages for more than 30 time steps' reverts (3.1.2, 3.1.6, 3.1.7)."""

SEPARATE_BACKUP_STEPS = 25
"""SEPARATE_ROBOTS: a detaching robot backs up for 25 steps ..."""

SEPARATE_SPIN_STEPS = 25
"""... and then spins for 25 steps (report 3.1.9)."""

# --- Why a robot left a state by an error check (``detail`` of ``robot_state``) --
WHY_TIMEOUT = "timeout"
"""More than STATE_TIMEOUT_STEPS in the state (3.1.2 - 3.1.8)."""

WHY_SILENCE = "silence"
"""No message from the piece or partner for more than MESSAGE_SILENCE_STEPS."""

WHY_CLAIMED = "claimed"
"""ALIGN_WITH_PIECE: another robot claimed the piece first."""

WHY_PARTNER_LEFT = "partner_left"
"""ALIGN_WITH_ROBOT / WAIT: the partner pairs with another robot or with none
(the pairing handshake)."""

WHY_PIECE_LOST = "piece_lost"
"""SEARCH_FOR_ROBOT: the carried piece has come off the magnet."""

WHY_PUT_DOWN = "put_down"
"""SEARCH_FOR_ROBOT: the put-down timeout released the base piece."""

FAILURE_REASONS = (WHY_TIMEOUT, WHY_SILENCE, WHY_CLAIMED, WHY_PARTNER_LEFT, WHY_PIECE_LOST,
                   WHY_PUT_DOWN)
"""Every ``detail`` a ``robot_state`` event can carry (empty: not an error check)."""

# --- Stall escape (not in the report; on by default, docs/controllers.md) ------
STALL_STEPS = 50
"""Consecutive stalled steps (1.6 s) in a wander state before the escape manoeuvre
(back up SEPARATE_BACKUP_STEPS, spin SEPARATE_SPIN_STEPS) when ``stall_escape`` is on."""

STALL_MIN_SPEED = 2.0
"""A step counts as stalled only when the commanded forward wheel speed (the mean
of the two wheels, rad/s) is at least this: 1.4 mm per step."""

STALL_FRACTION = 0.2
"""... and the robot moved less than this fraction of the commanded distance."""

PROGRESS_STEPS = 500
"""Progress window of a wander state (16 s): a robot that has got less than
PROGRESS_MIN_M from where the window began (odometry) escapes as from a stall.
Catches what the stall rule cannot: a robot whose equation (1) balances to no
forward command between neighbours, or that pushes a load sideways."""

PROGRESS_MIN_M = 0.05
"""Net distance (m) a wandering robot must cover in PROGRESS_STEPS: at the
slowest Braitenberg cruise a free robot covers it in under a second."""

# --- Pairing clearance (not in the report; docs/controllers.md) ----------------
PAIRING_CLEARANCE_M = 0.30
"""A robot that pairs (SEARCH_FOR_ROBOT -> ALIGN_WITH_ROBOT) with a partner
closer than this (radio distance, m) first moves away from it: two loads of
up to about 15 cm each then clear each other while the robots spin to align."""

PAIRING_BACKOFF_STEPS = 80
"""At most this many steps (2.6 s) of moving away before aligning anyway."""

PAIRING_BACKOFF_SPEED = 4.0
"""Wheel speed of the move away (rad/s): 2.7 mm per step, 80 steps 22 cm."""

# --- Put-down timeout (not in the report; docs/controllers.md) -----------------
PUT_DOWN_TIMEOUT_S = 120.0
"""Default ``put_down_timeout_s``: a robot that has found no compatible partner
in SEARCH_FOR_ROBOT for this long puts its base piece down (0 turns it off)."""

# --- Piece error check (report 3.2.2) ------------------------------------------
CLAIMED_TIMEOUT_STEPS = 200
"""A CLAIMED piece that stays unlocked for more than 200 steps reverts to FREE."""

# --- Alignment tolerances -------------------------------------------------------
ALIGN_X_TOL = 0.04
"""Robot aligned with an emitter when ``|x| < 0.04`` ..."""

ALIGN_Z_TOL = 0.03
"""... and ``|z + 1| < 0.03`` (emitter dead ahead reads ``(0, 0, -1)``)."""

PIECE_ALIGN_Z_TOL = 0.03
"""Piece oriented (ROTATING -> CARRIED) when ``|z - 1| < 0.03`` (report 3.2.3)."""

# --- Speeds (rad/s of the wheels; the report gives none) ------------------------
SPIN_SPEED_FAST = 4.0
"""Spin while the emitter is not in front (z > ALIGN_SLOW_Z): 0.059 rad per step."""

SPIN_STALL_STEPS = 40
"""A spin that has not turned the emitter's bearing by SPIN_STALL_ANGLE in this
many steps is blocked (the carried piece against a wall): it is reversed."""

SPIN_STALL_ANGLE = 0.02
"""Bearing change (rad) that shows a spin is turning the robot."""

SPIN_SPEED_SLOW = 1.5
"""Spin near alignment: 0.022 rad per step, several samples inside the |x| < 0.04 window."""

ALIGN_SLOW_Z = -0.8
"""Below this z (emitter within about 37 degrees of dead ahead) the robot spins slowly."""

APPROACH_SPEED = 2.0
"""Forward speed in APPROACH_PIECE and APPROACH_ROBOT: 4.2 cm/s, 1.4 mm per step."""

APPROACH_STEER_GAIN = 3.0
"""While approaching, wheels get ``APPROACH_SPEED +/- gain * x`` of the target's
emitter direction (turning towards it): a robot bumped off line after it
aligned still meets its target. 0 drives straight, the report's literal
'moves forward'."""

BACKUP_SPEED = 2.0
"""Reverse speed of every back-up (wheels at -BACKUP_SPEED): 200 steps is 27 cm."""

SEPARATE_SPIN_SPEED = 4.0
"""Spin of a detaching robot in SEPARATE_ROBOTS: 25 steps turn it about 85 degrees."""

# --- Servo ----------------------------------------------------------------------
SERVO_SETTLED_TOL = 0.01
"""A servo within this many radians of its target is settled."""

SERVO_REST_STEPS = 15
"""ROTATE_PIECE takes a fresh angle from the piece only after the servo has been
settled this long (0.48 s): the piece follows the servo with a lag, and an
angle measured while it catches up would make the servo overshoot."""


ROBOT_STATE_NAMES: tuple[str, ...] = tuple(s.value for s in RobotState)
PIECE_STATE_NAMES: tuple[str, ...] = (
    "FREE", "CLAIMED", "ROTATING", "CARRIED",
    "PIECE_5", "PIECE_6", "PIECE_7", "PIECE_8", "NULL_STATE",
)  # fmt: skip
"""The report's nine piece state names, in its order (the radio's compact state codes)."""
