"""Event-driven piece agents: sleeping pieces cost nothing.

Every piece is stepped once at the start. After a step in which its
controller reports ``sleeping`` (FREE: nothing happens until a message names
it; NULL_STATE: nothing ever happens), the piece goes to sleep:

- a FREE piece becomes a radio *beacon*: the medium repeats the message it
  emitted in that step to everyone in range, every step, without calling the
  controller (the FREE state has no clock, so this is exactly what the
  controller would have emitted);
- a piece that emitted nothing (NULL_STATE) sleeps for good;
- a CLAIMED piece (its controller's ``wakes_at``) whose top magnet is not
  locked dozes: a beacon of its CLAIMED packet that no robot's packet wakes
  (the state reads none), woken by a magnet event or at the step its
  timeout fires.

A beacon wakes, and is stepped from the next step on with the inbox the
radio delivers to it, when a robot's packet of this step names it
(``piece_id``) from within radio range, or when one of its magnets locks or
unlocks. A packet that does not name it could not change a FREE piece, so
the run is the same as stepping every piece every step
(``event_driven=False``), which the tests check byte for byte.
"""

from __future__ import annotations

import heapq
from collections.abc import Sequence
from operator import itemgetter

import numpy as np

from abm.engine.radio import RADIO_RANGE_M

SMALL_WAKE = 16
"""Up to this many named pieces a step, the wake test runs in plain Python."""


class PieceAgents:
    """The pieces' controllers with sleep and wake bookkeeping.

    Args:
        controllers: Piece controllers by piece index.
        n_robots: Number of robots (piece ``p`` has agent id ``n_robots + p``).
        event_driven: Let pieces sleep; ``False`` steps all pieces every step.
    """

    def __init__(self, controllers: Sequence, n_robots: int, event_driven: bool = True) -> None:
        self.ctrls = list(controllers)
        self.offset = n_robots
        self.event_driven = event_driven
        n = len(self.ctrls)
        self.awake = np.ones(n, dtype=bool)
        self.forever = np.zeros(n, dtype=bool)
        self._awake_list: list[int] | None = None
        self._listening: tuple[list[int], set[int]] | None = None  # reset with _awake_list
        self._woken: list[int] = []
        self._transitions: list[tuple[int, str, str]] = []
        self._doze_until: dict[int, int] = {}
        self._alarms: list[tuple[int, int]] = []  # heap of (wake step, piece)
        self.steps_taken = 0

    def awake_pieces(self) -> list[int]:
        """Indices of awake pieces, ascending."""
        if self._awake_list is None:
            self._awake_list = np.flatnonzero(self.awake).tolist()
        return self._awake_list

    def awake_agent_ids(self) -> list[int]:
        """Agent ids of awake pieces, ascending."""
        off = self.offset
        return [off + p for p in self.awake_pieces()]

    def listening_agent_ids(self) -> list[int]:
        """Agent ids of awake and dozing pieces, ascending: the radio's piece receivers
        (a dozing piece reads nothing, but the radio's draws are made for it)."""
        if self._listening is None:
            off = self.offset
            pieces = sorted(set(self.awake_pieces()).union(self._doze_until))
            self._listening = ([off + p for p in pieces], {off + p for p in self._doze_until})
        return self._listening[0]

    def dozing_agent_ids(self) -> set[int]:
        """Agent ids of dozing pieces (CLAIMED, top magnet free)."""
        self.listening_agent_ids()
        return self._listening[1]

    def _wake(self, p: int) -> None:
        if not self.awake[p] and not self.forever[p]:
            self.awake[p] = True
            self._awake_list = self._listening = None
            self._woken.append(p)
            self._doze_until.pop(p, None)

    def touch(self, p: int) -> None:
        """A magnet of piece ``p`` locked or unlocked: wake it (unless asleep for good)."""
        self._wake(p)

    def wake_named(
        self,
        named: Sequence[tuple[int, int]],
        positions: np.ndarray,
        radius: float = RADIO_RANGE_M,
    ) -> None:
        """Wake beacons that robot packets of this step name from within range.

        Args:
            named: ``(robot agent id, piece agent id)`` from this step's robot
                packets (``Message.piece_id``).
            positions: Agent positions by agent id.
            radius: Radio range.
        """
        off, n = self.offset, len(self.ctrls)
        if len(named) > SMALL_WAKE:  # the same tests on arrays, then the wakes in order
            senders = np.fromiter(map(itemgetter(0), named), np.int64, len(named))
            agents = np.fromiter(map(itemgetter(1), named), np.int64, len(named))
            p = agents - off
            ok = (p >= 0) & (p < n)
            q = np.where(ok, p, 0)
            ok &= ~self.awake[q] & ~self.forever[q]
            if self._doze_until:
                dozing = np.zeros(n, dtype=bool)
                dozing[np.fromiter(self._doze_until, np.int64, len(self._doze_until))] = True
                ok &= ~dozing[q]
            idx = np.flatnonzero(ok)
            d = positions[agents[idx]] - positions[senders[idx]]
            near = d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] <= radius * radius
            for piece in p[idx[near]].tolist():
                self._wake(piece)  # a piece named twice wakes once, at its first packet
            return
        for sender, agent in named:
            p = agent - off
            dozing = self._doze_until
            if 0 <= p < n and not self.awake[p] and not self.forever[p] and p not in dozing:
                dx, dy = positions[agent] - positions[sender]
                if dx * dx + dy * dy <= radius * radius:
                    self._wake(p)

    def step_awake(self, k: int, body, holder: dict[int, int], inboxes: dict, radio) -> None:
        """Step every awake piece once; put sleepers to sleep.

        Args:
            k: Step index.
            body: The :class:`~abm.engine.bodies.BodyInterface`.
            holder: Piece -> robot whose bar holds it.
            inboxes: Agent id -> messages delivered this step.
            radio: The radio medium.
        """
        off = self.offset
        alarms = self._alarms
        while alarms and alarms[0][0] <= k:  # dozing pieces whose timeout fires now
            t, p = heapq.heappop(alarms)
            if self._doze_until.get(p) == t:
                self._wake(p)
        for p in self._woken:
            radio.set_beacon(off + p, None)
        self._woken.clear()
        asleep = []
        empty = ()
        ids, msgs = [], []
        sensors, apply_piece, ctrls = body.piece_sensors, body.apply_piece, self.ctrls
        event_driven = self.event_driven
        awake = self.awake_pieces()
        self.steps_taken += len(awake)
        for p in awake:
            ctrl = ctrls[p]
            aid = off + p
            cmd = ctrl.step(sensors(k, p, p in holder, inboxes.get(aid, empty)))
            apply_piece(p, cmd)
            if event_driven and ctrl.sleeping:
                asleep.append((p, cmd.emit, None))
            elif (
                event_driven
                and cmd.emit is not None
                and p not in holder
                and (wake_step := ctrl.wakes_at) is not None
            ):
                asleep.append((p, cmd.emit, wake_step))  # CLAIMED, top magnet free: dozes
            elif cmd.emit is not None:
                ids.append(aid)
                msgs.append(cmd.emit)
            tr = ctrl.transitions
            if tr:
                for _s, a, b in tr:
                    self._transitions.append((p, _name(a), _name(b)))
                tr.clear()
        radio.send_many(ids, msgs)
        for p, beacon, wake_step in asleep:
            self.awake[p] = False
            self._awake_list = self._listening = None
            if beacon is None:
                self.forever[p] = True
                continue
            radio.set_beacon(off + p, beacon)  # this step's packet, repeated
            if wake_step is not None:
                self._doze_until[p] = wake_step
                heapq.heappush(self._alarms, (wake_step, p))

    def drain_transitions(self) -> list[tuple[int, str, str]]:
        """Piece state transitions since the last call: ``(piece, from, to)``."""
        out, self._transitions = self._transitions, []
        return out

    def states(self) -> list[str]:
        """Current state name of every piece."""
        return [_name(c.state) for c in self.ctrls]


def _name(state) -> str:
    return getattr(state, "value", state)
