"""The radio medium: Webots emitter/receiver semantics (docs/domain_notes.md section 4).

Rules:

- range: a sphere of radius 0.40 m around the emitter (obstacles ignored);
  positions are the ground-plane (x, y) of the emitting and receiving bodies;
- a packet emitted during step ``k`` is delivered at the receiver's next
  step ``k + 1``; packets arrive whole, never to their own sender;
- order in an inbox: by emission step, then by sender id, then by the order
  each sender emitted them;
- byte budget: an emitter sends at most ``57600 bit/s * 32 ms = 230`` bytes
  per step; packets over the remaining budget wait in the emitter's queue for
  the next steps (Webots' emitter buffer), a queue beyond
  :data:`QUEUE_LIMIT_BYTES` drops the newest packet;
- direction: unit vector from receiver to emitter in the receiver's frame,
  supplied by a callback (physics ``World.robot_direction_to`` /
  ``piece_direction_to``);
- faults (off by default): packet loss per packet and Gaussian
  noise on the direction, both drawn from the run's generator.

Sleeping emitters (FREE pieces) are *beacons*: a stored message the medium
repeats each step without a Python call to the agent, with the same result
as if the agent emitted it itself. Neighbour search uses
``scipy.spatial.cKDTree``.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import math
import operator
from collections.abc import Callable, Collection, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from abm.controllers.states import CONTROL_STEP_S
from abm.engine.radio_pairs import pairs_in_range
from abm.engine.tuning import frozen_builder
from abm.errors import AbmError
from physics.grid import bounding_box

RADIO_RANGE_M = 0.40
BAUD_BIT_S = 57600
BYTES_PER_STEP = int(BAUD_BIT_S * CONTROL_STEP_S / 8)  # 230
QUEUE_LIMIT_BYTES = 4096
SMALL_PAIRS = 256
"""Up to this many (receiver, sender) candidates, routing runs in plain Python."""
DENSE_PAIRS = 4096
"""Up to this many (receiver, sender) candidates the pairs come from a dense matrix."""
HEADER_BYTES = 8
GRID_CELLS_PER_AGENT = 16
"""The grid search is used while the senders' box spans at most this many range-wide
cells per agent (always, in an arena); beyond, the k-d trees."""


def message_bytes(message) -> int:
    """Size of a packet on air: a small header plus its fields.

    A message with an ``nbytes`` attribute (``abm.controllers.messages.Message``: its
    compact encoding) reports its own size; other dataclasses count ints as 4
    bytes, floats 8, strings their UTF-8 length + 1 and ``None`` 1 byte.

    Args:
        message: A dataclass message (``abm.controllers.messages.Message``) or ``bytes``.

    Returns:
        The size in bytes.
    """
    if isinstance(message, bytes | bytearray):
        return len(message)
    nbytes = getattr(message, "nbytes", None)
    if nbytes is not None:  # abm.controllers.messages.Message knows its encoded size
        return int(nbytes)
    size = HEADER_BYTES
    for f in dataclasses.fields(message):
        v = getattr(message, f.name)
        if v is None:
            size += 1
        elif isinstance(v, str):
            size += len(v.encode()) + 1
        elif isinstance(v, float):
            size += 8
        else:
            size += 4
    return size


@dataclass(frozen=True)
class RadioFaults:
    """Radio faults, all off by default.

    Attributes:
        packet_loss: Probability that a packet is lost, per (packet, receiver).
        direction_noise: Standard deviation of Gaussian noise added to each
            component of the emitter direction before renormalising.
    """

    packet_loss: float = 0.0
    direction_noise: float = 0.0

    def __post_init__(self) -> None:
        if not 0.0 <= self.packet_loss <= 1.0:
            raise AbmError(f"packet_loss={self.packet_loss!r} is invalid; valid: 0 <= p <= 1")
        if not self.direction_noise >= 0.0:
            raise AbmError(
                f"direction_noise={self.direction_noise!r} is invalid; valid: a number >= 0"
            )


@dataclass(frozen=True)
class Delivery:
    """One packet as a receiver gets it.

    Attributes:
        message: The packet.
        direction: Unit (x, y, z) to the emitter in the receiver's frame.
        distance: Emitter distance in metres.
    """

    message: object
    direction: tuple[float, float, float]
    distance: float


DirectionFn = Callable[[int, np.ndarray], np.ndarray]
BatchDirectionFn = Callable[[np.ndarray, np.ndarray], np.ndarray]
FrameFn = Callable[[int], tuple[float, float]]


class RadioMedium:
    """Routes packets between agents with the report's radio rules.

    Agents are identified by an integer id (robots ``0..R-1``, pieces
    ``R..R+P-1``). Each step the simulation calls :meth:`send` for every
    packet emitted, sets beacons for sleeping emitters, then calls
    :meth:`route` once with the positions; the returned inboxes are what the
    receivers read at their next step.

    Args:
        rng: The run's generator (packet loss, direction noise).
        faults: Radio faults (default: none).
        radius: Range in metres.
        budget: Bytes per emitter per step.
        make_received: Builds the receiver-side object from
            ``(message, direction, distance)`` (default :class:`Delivery`).
        max_packet_bytes: A bound the caller guarantees on every packet's
            size; when it is within the budget, a step where every sender
            emits one packet skips sizing them.
        robot_only_from: Agents with an id at or above this (the pieces)
            read robots' packets only, so packets between two of them are
            not handed over (the draws of loss and noise are made for them
            all the same, so the run is unchanged). None: everyone gets
            everything in range.
    """

    def __init__(
        self,
        rng: np.random.Generator,
        faults: RadioFaults | None = None,
        *,
        radius: float = RADIO_RANGE_M,
        budget: int = BYTES_PER_STEP,
        make_received: Callable | None = None,
        max_packet_bytes: int | None = None,
        robot_only_from: int | None = None,
    ) -> None:
        self.rng = rng
        self.robot_only_from = robot_only_from
        self.max_packet_bytes = max_packet_bytes
        self.faults = faults or RadioFaults()
        self.radius = float(radius)
        self.budget = int(budget)
        self.make_received = frozen_builder(make_received or Delivery)
        self._named = _named_triple(make_received or Delivery)
        self._ids: list[int] = []
        self._msgs: list[object] = []
        self._backlog: list[tuple[int, object]] = []
        self._beacons: dict[int, object] = {}
        self._beacon_cache: tuple[np.ndarray, list] | None = None
        self.dropped_budget = 0
        self.lost = 0

    # -- emitting ------------------------------------------------------
    def send(self, sender: int, message) -> None:
        """Queue a packet from ``sender`` for this step's transmission.

        Args:
            sender: Agent id of the emitter.
            message: The packet.
        """
        self._ids.append(sender)
        self._msgs.append(message)

    def send_many(self, senders: list[int], messages: list) -> None:
        """Queue several packets at once (same as :meth:`send` for each, in order).

        Args:
            senders: Agent ids of the emitters.
            messages: Their packets.
        """
        self._ids.extend(senders)
        self._msgs.extend(messages)

    def set_beacon(self, sender: int, message) -> None:
        """Make ``sender`` repeat ``message`` every step (``None`` stops it).

        Args:
            sender: Agent id of the sleeping emitter.
            message: The packet it emits each step, or ``None``.
        """
        if message is None:
            if self._beacons.pop(sender, None) is not None:
                self._beacon_cache = None
        elif self._beacons.get(sender) is not message:
            self._beacons[sender] = message
            self._beacon_cache = None

    def _beacon_arrays(self) -> tuple[np.ndarray, list]:
        """Beacon sender ids (ascending) and their packets, rebuilt only on change."""
        if self._beacon_cache is None:
            ids = sorted(self._beacons)
            self._beacon_cache = (
                np.asarray(ids, dtype=np.int64),
                [self._beacons[i] for i in ids],
            )
        return self._beacon_cache

    @property
    def beacons(self) -> dict[int, object]:
        """Sleeping emitters and the packet each repeats (read-only use)."""
        return self._beacons

    def _transmit(self) -> tuple[list[int], list]:
        """Packets leaving their emitters this step, within budget, by sender (stable).

        Returns:
            ``(sender ids, packets)``, parallel lists.
        """
        ids, msgs = self._ids, self._msgs
        self._ids, self._msgs = [], []
        if not self._backlog:
            if not ids:
                return ids, msgs
            # Fast path (every step of the report's agents): one packet per
            # sender, senders ascending, each within the budget.
            if all(map(operator.lt, ids, itertools.islice(ids, 1, None))):
                bound = self.max_packet_bytes
                if bound is not None and bound <= self.budget:
                    return ids, msgs
                if max(map(message_bytes, msgs)) <= self.budget:
                    return ids, msgs
        items = self._backlog + list(zip(ids, msgs, strict=True))
        self._backlog = []
        items.sort(key=_first)  # stable: backlog, then this step's, per sender
        out_ids: list[int] = []
        out_msgs: list = []
        budget = self.budget
        sender, left, blocked, queued = None, 0, False, 0
        for item in items:
            sid, msg = item
            if sid != sender:
                sender, left, blocked, queued = sid, budget, False, 0
            size = message_bytes(msg)
            if size > budget:
                self.dropped_budget += 1  # can never fit in one step
            elif not blocked and size <= left:
                left -= size
                out_ids.append(sid)
                out_msgs.append(msg)
            elif queued + size > QUEUE_LIMIT_BYTES:
                self.dropped_budget += 1
            else:  # waits for the next step, keeping the sender's order
                blocked = True
                queued += size
                self._backlog.append(item)
        return out_ids, out_msgs

    # -- routing -------------------------------------------------------
    def _pairs(self, recv_xy: np.ndarray, send_xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(receiver index, sender index) pairs within range, sorted by receiver then sender.

        Small problems use one dense distance matrix; large ones a grid of
        cells of the range (:func:`abm.engine.radio_pairs.pairs_in_range`), or
        a pair of ``cKDTree``s where the senders spread over far more cells
        than there are agents. All keep exactly the pairs with
        ``dx^2 + dy^2 <= r^2``.
        """
        r2 = self.radius * self.radius
        if len(recv_xy) * len(send_xy) <= DENSE_PAIRS:
            d = recv_xy[:, None, :] - send_xy[None, :, :]
            ri, si = np.nonzero(d[..., 0] ** 2 + d[..., 1] ** 2 <= r2)
            return ri, si
        lo_x, lo_y, hi_x, hi_y = bounding_box(send_xy)
        cells = ((hi_x - lo_x) / self.radius + 1.0) * ((hi_y - lo_y) / self.radius + 1.0)
        if cells <= GRID_CELLS_PER_AGENT * (len(recv_xy) + len(send_xy)):
            return pairs_in_range(
                np.ascontiguousarray(recv_xy), np.ascontiguousarray(send_xy), self.radius, r2
            )
        a, b = cKDTree(recv_xy), cKDTree(send_xy)
        sp = a.sparse_distance_matrix(b, self.radius * (1 + 1e-9) + 1e-12, output_type="ndarray")
        ri, si = sp["i"].astype(np.int64), sp["j"].astype(np.int64)
        d = recv_xy[ri] - send_xy[si]
        ok = d[:, 0] ** 2 + d[:, 1] ** 2 <= r2
        ri, si = ri[ok], si[ok]
        order = np.lexsort((si, ri))
        return ri[order], si[order]

    def _route_small(self, positions, receivers, sent, frames, silent=()) -> dict[int, list]:
        """:meth:`route` in plain Python for a few agents (same pairs, order and draws)."""
        xy = positions.tolist()
        r2 = self.radius * self.radius
        cand = []
        senders = [(j, sid, *xy[sid]) for j, (sid, _) in enumerate(sent)]
        for rid in receivers:
            rx, ry = xy[rid]
            for j, sid, sx, sy in senders:
                if sid == rid:
                    continue
                dx, dy = sx - rx, sy - ry
                if dx * dx + dy * dy <= r2:
                    cand.append((rid, j, dx, dy))
        if not cand:
            return {}
        loss = self.faults.packet_loss
        if loss > 0.0:
            alive = (self.rng.random(len(cand)) >= loss).tolist()
            self.lost += len(cand) - sum(alive)
            cand = [c for c, a in zip(cand, alive, strict=True) if a]
            if not cand:
                return {}
        dirs = None
        noise = self.faults.direction_noise
        if noise > 0.0:  # the noise is drawn for every candidate at once
            dirs = []
            last, cs = None, (1.0, 0.0)
            for rid, _, dx, dy in cand:
                if rid != last:
                    last, cs = rid, frames(rid)
                dirs.append(_direction(cs[0], cs[1], dx, dy))
            arr = np.asarray(dirs) + self.rng.normal(0.0, noise, (len(dirs), 3))
            arr /= np.linalg.norm(arr, axis=1, keepdims=True)
            dirs = [tuple(d) for d in arr.tolist()]
        deaf = self.robot_only_from
        named, mk = self._named, self.make_received
        new, hypot = tuple.__new__, math.hypot
        inboxes: dict[int, list] = {}
        last, c, s = None, 1.0, 0.0
        for k, (rid, j, dx, dy) in enumerate(cand):
            if deaf is not None and rid >= deaf and sent[j][0] >= deaf:
                continue
            if rid in silent:
                continue
            if dirs is not None:
                d = dirs[k]
            else:
                if rid != last:
                    last, (c, s) = rid, frames(rid)
                d = _direction(c, s, dx, dy)
            if named is not None:
                rec = new(named, (sent[j][1], d, hypot(dx, dy)))
            else:
                rec = mk(sent[j][1], d, hypot(dx, dy))
            box = inboxes.get(rid)
            if box is None:
                inboxes[rid] = [rec]
            else:
                box.append(rec)
        return {rid: tuple(box) for rid, box in inboxes.items()}

    def _unread(self, pair_idx, pair_recv, sender_arr, silent, n_agents) -> np.ndarray | None:
        """Which deliveries nobody reads (None: all are read).

        A piece hears robots only (``robot_only_from``), and a silent receiver
        (a dozing piece) reads nothing this step. Dropped after every random
        draw, so every other delivery is the one it would be with them built.
        """
        unread = None
        deaf = self.robot_only_from
        if deaf is not None:
            unread = (pair_recv >= deaf) & (sender_arr[pair_idx] >= deaf)
        if silent:
            is_silent = np.zeros(n_agents, dtype=bool)
            is_silent[np.fromiter(silent, np.int64, len(silent))] = True
            quiet = is_silent[pair_recv]
            unread = quiet if unread is None else unread | quiet
        if unread is None or not unread.any():
            return None
        return unread

    def _build_many(self, messages, directions, distances) -> tuple:
        """The packets as received, ``make_received(m, d, x)`` for each triple.

        A named tuple of the three fields (``abm.controllers.io.Received``) is
        built by ``tuple.__new__`` over ``zip``: no Python call per packet. A
        tuple, so that a receiver's inbox is one slice of it.
        """
        if self._named is not None:
            new = functools.partial(tuple.__new__, self._named)
            return tuple(map(new, zip(messages, directions, distances, strict=True)))
        return tuple(map(self.make_received, messages, directions, distances))

    def route(
        self,
        positions: np.ndarray,
        receivers: Sequence[int],
        direction: DirectionFn | None = None,
        *,
        directions: BatchDirectionFn | None = None,
        frames: FrameFn | None = None,
        silent: Collection[int] = (),
    ) -> dict[int, list]:
        """Deliver this step's packets; returns the next step's inboxes.

        Args:
            positions: ``(A, 2)`` ground positions of every agent, by agent id.
            receivers: Ids of agents that listen this step (awake agents).
            direction: ``direction(receiver_id, points (K, 2)) -> (K, 3)`` unit
                vectors in the receiver's frame (one call per receiver).
            directions: Vectorised alternative, ``directions(receiver_ids (M,),
                points (M, 2)) -> (M, 3)`` for all deliveries at once.
            frames: ``frames(receiver_id) -> (cos, sin)`` of the receiver's
                forward angle; with it, small problems (at most
                :data:`SMALL_PAIRS` candidate pairs) are routed in plain
                Python with the same formula (``report_directions``), which
                is cheaper than NumPy on a handful of agents.
            silent: Receivers (among ``receivers``) whose packets are drawn
                for, loss and noise alike, but not built: agents that read
                none this step (dozing pieces), so every other delivery is
                the one they would get if these were listening.

        Returns:
            ``{receiver_id: (received, ...)}`` for receivers that got packets,
            in delivery order.
        """
        ids, messages = self._transmit()
        n_all = len(ids) + len(self._beacons)
        if n_all == 0 or len(receivers) == 0:
            return {}
        if frames is not None and n_all * len(receivers) <= SMALL_PAIRS:
            sent = list(zip(ids, messages, strict=True))
            if self._beacons:  # merged into sender order as if each emitted once
                sent.extend(self._beacons.items())
                sent.sort(key=_first)  # stable: keeps each sender's order
            return self._route_small(positions, receivers, sent, frames, silent)
        sender_arr = np.array(ids, dtype=np.int64)
        if self._beacons:  # beacons kept as arrays: no object per beacon and step
            b_ids, b_msgs = self._beacon_arrays()
            sender_arr = np.concatenate([sender_arr, b_ids])
            messages = messages + b_msgs
            order = np.argsort(sender_arr, kind="stable")
            sender_arr = sender_arr[order]
            messages = list(map(messages.__getitem__, order.tolist()))
        recv_arr = np.asarray(receivers, dtype=np.int64)
        pair_recv_i, pair_idx = self._pairs(positions[recv_arr], positions[sender_arr])
        if len(pair_idx) == 0:
            return {}
        pair_recv = recv_arr[pair_recv_i]
        keep = sender_arr[pair_idx] != pair_recv
        loss = self.faults.packet_loss
        if loss > 0.0:
            alive = self.rng.random(int(keep.sum())) >= loss
            self.lost += int((~alive).sum())
            keep[np.flatnonzero(keep)[~alive]] = False
        noise = self.faults.direction_noise
        if noise == 0.0:  # no draw left: drop the packets nobody reads before their geometry
            unread = self._unread(pair_idx, pair_recv, sender_arr, silent, len(positions))
            if unread is not None:
                keep &= ~unread
        pair_idx, pair_recv = pair_idx[keep], pair_recv[keep]
        if len(pair_idx) == 0:
            return {}
        pts = positions[sender_arr[pair_idx]]
        if directions is not None:
            dirs = np.asarray(directions(pair_recv, pts), dtype=float)
        else:
            dirs = np.empty((len(pair_idx), 3))
            bounds = np.flatnonzero(np.diff(pair_recv)) + 1
            for lo, hi in zip(
                np.r_[0, bounds].tolist(), np.r_[bounds, len(pair_recv)].tolist(), strict=True
            ):
                dirs[lo:hi] = direction(int(pair_recv[lo]), pts[lo:hi])
        if noise > 0.0:
            dirs = dirs + self.rng.normal(0.0, noise, dirs.shape)
            dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
            # after every draw: a packet nobody reads is not built
            unread = self._unread(pair_idx, pair_recv, sender_arr, silent, len(positions))
            if unread is not None:
                wanted = ~unread
                pair_idx, pair_recv = pair_idx[wanted], pair_recv[wanted]
                pts, dirs = pts[wanted], dirs[wanted]
                if len(pair_idx) == 0:
                    return {}
        dist = np.hypot(*(pts - positions[pair_recv]).T)
        msgs = map(messages.__getitem__, pair_idx.tolist())
        received = self._build_many(msgs, zip(*dirs.T.tolist(), strict=True), dist.tolist())
        cuts = (np.flatnonzero(np.diff(pair_recv)) + 1).tolist()
        starts = [0, *cuts]
        ends = [*cuts, len(received)]
        rids = pair_recv[starts].tolist()
        return {rid: received[a:b] for rid, a, b in zip(rids, starts, ends, strict=True)}


def _named_triple(make: Callable) -> type | None:
    """``make`` when it is a named tuple of three fields (built by ``tuple.__new__``)."""
    named = isinstance(make, type) and issubclass(make, tuple)
    return make if named and len(getattr(make, "_fields", ())) == 3 else None


def _direction(c: float, s: float, dx: float, dy: float) -> tuple[float, float, float]:
    """``physics.radio_geometry.report_directions`` for one receiver and point."""
    ahead = dx * c + dy * s
    left = -dx * s + dy * c
    norm = math.hypot(ahead, left)
    if norm > 0:
        return (-left / norm, 0.0, -ahead / norm)
    return (0.0, 0.0, 0.0)


def _first(item: tuple) -> int:
    return item[0]


def brute_force_neighbours(
    positions: np.ndarray, senders: Sequence[int], receiver: int, radius: float = RADIO_RANGE_M
) -> list[int]:
    """Reference neighbour search: indices into ``senders`` within range of ``receiver``.

    Args:
        positions: ``(A, 2)`` positions by agent id.
        senders: Emitting agent ids.
        receiver: Receiving agent id.
        radius: Range in metres.

    Returns:
        Sorted indices ``i`` with ``|p[senders[i]] - p[receiver]| <= radius``.
    """
    p = positions[np.asarray(senders, dtype=np.int64)]
    d = np.hypot(*(p - positions[receiver]).T)
    return [int(i) for i in np.flatnonzero(d <= radius)]
