"""Fault injection for both strategies, all off by default.

Scenario ``[faults]`` keys and where each is drawn:

- ``packet_loss``: a packet is lost, per (packet, receiver); drawn by
  ``abm/engine/radio.py`` (the radio's generator);
- ``direction_noise``: N(0, sd^2) on each emitter-direction component; radio;
- ``ir_noise``: IR noise of the response table's third column; drawn by the
  physics ``World.read_ir`` (the world's generator);
- ``magnet_failure_rate``: a magnet lock releases spontaneously (1/s per
  lock); here;
- ``breakdown_rate``: a robot stops for good (1/s per robot), dropping its
  load; here.

Magnet failure: every step each lock fails with probability
``rate * 0.032`` (one binomial draw for the count, then which). The locks
are the bar locks (the robot drops its assembly; its controller sees the
magnet unlocked and reverts, report 3.1.5) and, for every assembly that is
not a completed one, the link that reverses the plan bond that made it (its
parts fall apart as a detachment's do; the assembly's other links are held
by its structure: releasing one would leave an assembly of no plan species).
Breakdown: each robot's time is drawn once at the start (exponential at the
rate); the robot then stops, releases its bar, emits nothing and is never
stepped again (it stays an obstacle).

In the stochastic strategy a dropped assembly's handle piece turns FREE (it
goes back into circulation); the report's planned controllers have no such
recovery (a dropped product's pieces stay in their PIECE_n / NULL_STATE).

Every fault is logged as kind ``fault`` in ``events.csv`` with ``detail``
``name`` or ``name:value``: ``breakdown:7`` (the dropped species, none if
the robot held nothing; ``to_state = BROKEN``), ``magnet_bar:7`` (``magnet
= bar``), ``magnet_side:7->5+6`` (``magnet = side``, the split),
``packets_lost:12`` (packets lost since the last such row: one row per
sampling interval with losses), ``packet_loss:0.1``,
``direction_noise:0.05`` and ``ir_noise:True`` (the radio and IR fault
settings, one row each at the first step). A
side failure also logs its ``unbond``.

Draws come from generators spawned from the run's seed
(``SeedSequence(seed, spawn_key=(4,))``: breakdowns, magnet failures), apart
from the four the simulation spawns, so switching a fault on changes no
other draw.
"""

from __future__ import annotations

import math

import numpy as np

from abm.controllers.io import RobotCommand
from abm.controllers.states import CONTROL_STEP_S
from abm.mechanisms.magnet_ops import handle_piece, release_bar, reverse_link, rouse, split_assembly

FAULT_STREAM = 4
"""Spawn key of the faults' generators (the simulation spawns 0..3)."""
BROKEN = "BROKEN"
"""``to_state`` of a breakdown's fault row."""


class BrokenRobot:
    """Stands in for a robot's controller after it broke down: stopped, silent, magnet off.

    Args:
        ctrl: The controller it replaces (its state and id are kept).
    """

    def __init__(self, ctrl) -> None:
        self.robot_id = ctrl.robot_id
        self.state = ctrl.state
        self.strategy = ctrl.strategy
        self.carried_type = "0"
        self.transitions: list = []
        self.escapes: list = []  # a broken robot never escapes a stall
        self.n_escapes = getattr(ctrl, "n_escapes", 0)
        self._released = False

    def step(self, sensors) -> RobotCommand:
        """Wheels stopped; the bar released once; nothing emitted."""
        cmd = RobotCommand(0.0, 0.0)
        if not self._released:
            self._released = True
            cmd.magnet = False
        return cmd


def fault_rngs(seed: int) -> tuple[np.random.Generator, np.random.Generator]:
    """Breakdown and magnet-failure generators of a run (independent of the others)."""
    ss = np.random.SeedSequence(seed, spawn_key=(FAULT_STREAM,))
    return tuple(np.random.default_rng(s) for s in ss.spawn(2))


class FaultInjector:
    """Breakdowns, magnet failures and the fault rows of one simulation.

    Args:
        sim: The simulation.
    """

    def __init__(self, sim) -> None:
        self.sim = sim
        f = sim.scenario.faults
        self.faults = f
        self.stochastic = sim.strategy.bonds_on_contact
        brk_rng, self.magnet_rng = fault_rngs(sim.scenario.seed)
        self.q_magnet = f.magnet_failure_rate * CONTROL_STEP_S
        self.breakdowns: list[tuple[int, int]] = []
        if f.breakdown_rate > 0:
            t = brk_rng.exponential(1.0 / f.breakdown_rate, sim.n_robots)
            steps = [max(0, math.ceil(x / CONTROL_STEP_S) - 1) for x in t.tolist()]
            self.breakdowns = sorted((s, r) for r, s in enumerate(steps))
        self._next = 0
        self._rows: list[tuple] = []
        self._lost_logged = 0
        self._bucket = 0
        self._first = True
        self._side_key = None
        self._side: list[tuple] = []
        self.counts = {"breakdown": 0, "magnet_bar": 0, "magnet_side": 0}

    @classmethod
    def attach(cls, sim) -> FaultInjector | None:
        """The hook when any fault is on, else None (a run without faults pays nothing)."""
        f = sim.scenario.faults
        on = (
            f.packet_loss > 0
            or f.direction_noise > 0
            or f.ir_noise
            or f.magnet_failure_rate > 0
            or f.breakdown_rate > 0
        )
        return cls(sim) if on else None

    # -- hooks -------------------------------------------------------------
    def before_step(self, k: int, now: int) -> None:
        """Breakdowns due at this step, then this step's magnet failures."""
        if self._first:
            self._first = False
            for name in ("packet_loss", "direction_noise", "ir_noise"):
                v = getattr(self.faults, name)
                if v:
                    self._rows.append(({}, f"{name}:{v}"))
        while self._next < len(self.breakdowns) and self.breakdowns[self._next][0] <= k:
            self._break(k, self.breakdowns[self._next][1])
            self._next += 1
        if self.q_magnet > 0:
            self._magnets(k)

    def after_world(self, k: int, now: int, events) -> None:
        """Nothing: faults act before the step."""

    def after_events(self, k: int, now: int) -> None:
        """Write this step's fault rows; packet losses once per sampling interval."""
        rec = self.sim.recorder
        for who, detail, *extra in self._rows:
            rec.event(now, "fault", detail=detail, **who)
            if extra:
                piece, reactants, product = extra[0]
                rec.event(now, "unbond", piece=piece, reactants=reactants, product=product)
        self._rows = []
        if self.faults.packet_loss > 0:
            bucket = now // self.sim.scenario.sample_interval_ms
            if bucket != self._bucket:
                self._bucket = bucket
                self._log_losses(now)

    def _log_losses(self, now: int) -> None:
        lost = self.sim.radio.lost
        if lost > self._lost_logged:
            self.sim.recorder.event(now, "fault", detail=f"packets_lost:{lost - self._lost_logged}")
            self._lost_logged = lost

    def summary(self) -> dict:
        """Fault counters for ``summary.json`` (and the last packet-loss row)."""
        self._log_losses(self.sim.clock.now_ms)
        return {f"faults_{k}": v for k, v in self.counts.items()}

    # -- faults ------------------------------------------------------------
    def _break(self, k: int, r: int) -> None:
        sim = self.sim
        ctrl = sim.robots[r]
        if r in sim.broken_robots:
            return
        sim.broken_robots.add(r)
        held = sim.book.held.get(r)
        species = "" if held is None else sim.book.species_of[held]
        self._rows.append(
            ({"robot": r, "piece": held, "from_state": ctrl.state.value, "to_state": BROKEN},
             f"breakdown:{species}" if species else "breakdown")
        )  # fmt: skip
        sim.robots[r] = BrokenRobot(ctrl)
        if held is not None:
            release_bar(sim, r)
            self._dropped(k, held, species)
        self.counts["breakdown"] += 1

    def _dropped(self, k: int, piece: int, species: str) -> None:
        """Stochastic strategy: a dropped assembly's handle offers it as FREE."""
        sim = self.sim
        group = sim.book.group_of[piece]
        if not self.stochastic or len(group) < 2:
            return
        handle = handle_piece(sim.book, group, species, sim.puzzle)
        sim.pieces.ctrls[handle].split(k, species, held=False, handle=True)
        rouse(sim, [handle])

    def _locks(self) -> list[tuple]:
        """Bar locks by robot, then the breakable side link of each assembly by piece."""
        sim, book = self.sim, self.sim.book
        locks: list[tuple] = [("bar", r, p) for r, p in sorted(book.held.items())]
        if self._side_key is not book.group_of:  # the groups changed
            self._side_key = book.group_of
            finals = sim.plan.finals
            seen, side = set(), []
            for g in book.group_of:
                if len(g) > 1 and g not in seen:
                    seen.add(g)
                    if book.species_of[min(g)] not in finals:
                        side.append(("side", min(g), g))
            self._side = sorted(side, key=lambda t: t[1])
        return locks + self._side

    def _magnets(self, k: int) -> None:
        locks = self._locks()
        n = len(locks)
        if n == 0:
            return
        rng = self.magnet_rng
        hits = int(rng.binomial(n, self.q_magnet))
        if hits == 0:
            return
        sim = self.sim
        for i in sorted(rng.choice(n, size=min(hits, n), replace=False).tolist()):
            kind, a, b = locks[i]
            if kind == "bar":
                if sim.book.held.get(a) != b:
                    continue
                species = sim.book.species_of[b]
                release_bar(sim, a)
                self._dropped(k, b, species)
                self._rows.append(
                    ({"robot": a, "piece": b, "magnet": "bar"}, f"magnet_bar:{species}")
                )
                self.counts["magnet_bar"] += 1
            else:
                split = reverse_link(sim.world, sim.book, sim.plan, b)
                if split is None:
                    continue
                split_assembly(sim, k, split, tell_controllers=self.stochastic)
                label = f"magnet_side:{split.species}->{split.product_label}"
                unbond = (a, split.product_label, split.species)
                self._rows.append(({"piece": a, "magnet": "side"}, label, unbond))
                self.counts["magnet_side"] += 1
