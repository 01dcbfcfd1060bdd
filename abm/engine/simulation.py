"""The run: physics world, controllers, radio and metrics on the SimPy clock.

:func:`abm.results.run` builds a :class:`Simulation` and runs it. One SimPy
process steps everything once per 32 ms control step (see
``docs/simulation.md``):

1. robots: sensors for all robots at once (IR vectorised), each controller
   steps, commands are applied (wheels in one call);
2. awake pieces step (sleeping pieces cost nothing: a FREE piece is a radio
   beacon until a robot message names it or a magnet touches it, a piece in
   NULL_STATE never wakes);
3. the world steps; lock and unlock events update the assembly book
   (species, bonds, invariants) and the event log;
4. the radio routes this step's packets into the next step's inboxes.

A second SimPy process samples species counts every ``sample_interval_s``;
with ``poses_every_s`` a third samples every robot's pose, state and load
(``poses.csv``, :meth:`abm.outputs.recorder.Recorder.poses_table`).
"""

from __future__ import annotations

import math
import time
from importlib import metadata
from itertools import compress
from operator import attrgetter

import numpy as np

from abm.controllers.io import Received
from abm.engine.assemblies import AssemblyBook
from abm.engine.bodies import BodyInterface, PlanConnectorRule
from abm.engine.mechanism import Mechanism, MechanismContext
from abm.engine.piece_agents import PieceAgents
from abm.engine.radio import RadioFaults, RadioMedium
from abm.engine.scheduler import CONTROL_STEP_MS, ControlClock
from abm.engine.tuning import gc_tuned, message_bound
from abm.errors import InvariantError, ScenarioError
from abm.outputs.animation import Animator
from abm.outputs.palette import robot_state_colour
from abm.outputs.recorder import Recorder
from abm.scenario import Scenario

try:
    VERSION = metadata.version("swarm-assembly")
except metadata.PackageNotFoundError:  # pragma: no cover - not installed
    VERSION = "0+unknown"


RELEASE_GRACE_MS = 10_000
"""Longest wait after the last completion for the robots to release it (ms)."""
POSE_CACHE_TOLERANCE_M = 1e-4
"""``strict_invariants``: largest distance between a piece's cached and Bullet's pose (m)."""


def _controller_factories(scenario: Scenario):
    """The strategy and the robot and piece controller constructors (the registry)."""
    from abm.controllers.registry import entry
    from abm.mechanisms.collision_bonding import strategy_params

    parts = entry(scenario.strategy)
    puzzle = scenario.puzzle
    params = strategy_params(scenario) if parts.strategy.bonds_on_contact else {}
    strategy = parts.strategy(puzzle, **params)

    options = scenario.controller_options

    def robot(r: int):
        return parts.robot(r, scenario.plan, strategy, options=options)

    def piece(agent_id: int, piece_type: str):
        return parts.piece(agent_id, piece_type, puzzle)

    return strategy, robot, piece


class Simulation:
    """One run of a scenario.

    Args:
        scenario: What to simulate.
        animate: Collect frames for ``run.gif`` / ``run.mp4`` (``abm/outputs/animation.py``).
        gui: Show the run live in PyBullet's GUI (needs a display), robots tinted
            by state, paced to real time.
        event_driven: Let FREE / NULL_STATE pieces sleep (default). ``False``
            steps every piece every step (the reference the sleeping agents
            must match byte for byte).
        strict_invariants: Also re-derive every group from ``World.groups``,
            compare the bar holdings with the world and every piece's cached
            pose with Bullet's after every step (the
            default checks them on every lock/unlock event, the only moments
            they can change, and at every sample).
        stop_when_complete: End the run once every possible final is complete
            and released (default); ``False`` runs to the duration (benchmarks).
        poses_every_s: Sample every robot's pose, state and load this often
            (simulated seconds, a multiple of 1 ms; ``poses.csv``); ``None``
            (default) samples none.

    Raises:
        ScenarioError: a ``poses_every_s`` that is not a number of at least 0.001.
    """

    def __init__(
        self,
        scenario: Scenario,
        *,
        animate: bool = False,
        gui: bool = False,
        event_driven: bool = True,
        strict_invariants: bool = False,
        stop_when_complete: bool = True,
        poses_every_s: float | None = None,
    ) -> None:
        from physics import HexArena, World
        from physics.errors import PhysicsConfigError

        self.poses_every_ms = _poses_interval_ms(poses_every_s)
        self.scenario = scenario
        self.strategy, make_robot, make_piece = _controller_factories(scenario)
        self.puzzle = scenario.puzzle
        seeds = np.random.SeedSequence(scenario.seed).spawn(4)
        world_rng, place_rng, radio_rng, self.agent_rng = (np.random.default_rng(s) for s in seeds)
        R, P = scenario.robots, scenario.n_pieces
        self.n_robots, self.n_pieces = R, P
        self.piece_types = scenario.piece_types
        self.plan = scenario.plan
        self.book = AssemblyBook(self.plan, self.piece_types, R)
        try:
            arena = (
                HexArena(circumradius=float(scenario.arena_radius))
                if scenario.arena_radius is not None
                else HexArena.for_population(R, P)
            )
        except PhysicsConfigError as err:
            raise ScenarioError(f"arena_radius={scenario.arena_radius!r}: {err}") from err
        self.arena = arena
        self.rule = PlanConnectorRule(
            self.plan,
            self.piece_types,
            lambda p: self.book.species_of[p],
            lambda p: self.book.group_of[p],
            self.puzzle.face_pairs(),
        )
        self.world = World(
            arena,
            rng=world_rng,
            ir_noise=scenario.faults.ir_noise,
            connector_rule=self.rule,
            puzzle=self.puzzle,
            gui=gui,
        )
        try:
            self.world.place_random(R, self.piece_types, place_rng)
        except PhysicsConfigError as err:
            self.world.close()
            raise ScenarioError(
                f"{R} robots and {P} pieces do not fit in an arena of circumradius "
                f"{arena.circumradius:.3f} m; valid: fewer bodies or a larger arena_radius"
            ) from err
        self.options = scenario.controller_options
        self.body = BodyInterface(self.world, R, P, stall_escape=self.options.stall_escape)
        self.robots = [make_robot(r) for r in range(R)]
        self.pieces = PieceAgents(
            [make_piece(R + p, t) for p, t in enumerate(self.piece_types)], R, event_driven
        )
        self.radio = RadioMedium(
            radio_rng,
            RadioFaults(scenario.faults.packet_loss, scenario.faults.direction_noise),
            make_received=Received,
            max_packet_bytes=message_bound(self.plan),
            robot_only_from=R,  # piece controllers read robot packets only (report 3.2)
        )
        self.recorder = Recorder(self.plan.species)
        self.clock = ControlClock(CONTROL_STEP_MS)
        self.inboxes: dict[int, tuple] = {}
        self.possible = scenario.possible
        self.completion_ms: int | None = None
        self.animator = (
            Animator(self.plan.species, self.plan.base_species) if animate else None
        )
        self.gui = gui
        self._robot_state = [c.state.value for c in self.robots]
        self.wall_time_s = 0.0
        self.strict_invariants = strict_invariants
        self.stop_when_complete = stop_when_complete
        self.step_hooks: list = []
        """Callables ``hook(sim, k, now_ms)`` run after each world step's events
        (before the radio): the plug for fault injection and the stochastic
        strategy's bonding. They draw from ``sim.agent_rng`` and log
        with ``sim.recorder.event(now_ms, "fault", ...)``."""
        self.context = MechanismContext(
            scenario=scenario, plan=self.plan, puzzle=self.puzzle, strategy=self.strategy,
            world=self.world, body=self.body, book=self.book, robots=self.robots,
            pieces=self.pieces, radio=self.radio, recorder=self.recorder, clock=self.clock,
            agent_rng=self.agent_rng, n_robots=R,
        )  # fmt: skip
        self.hooks: list[Mechanism] = _mechanism_hooks(self.context)

    @property
    def broken_robots(self) -> set[int]:
        """Robots broken down by the faults mechanism (empty without faults)."""
        return self.context.broken_robots

    # -- the control step ------------------------------------------------
    def step(self, k: int) -> bool:
        """One control step (the SimPy control loop's callback).

        Args:
            k: Step index; the step ends at ``now = (k + 1) * 32`` ms.

        Returns:
            True when every possible final assembly is complete.
        """
        now = self.clock.now_ms
        body, radio, book = self.body, self.radio, self.book
        hooks = self.hooks
        for h in hooks:
            h.before_step(k, now)
        inboxes = self.inboxes
        # 1. robots
        sensors = body.robot_sensors(k, book.held, inboxes)
        commands = [ctrl.step(s) for ctrl, s in zip(self.robots, sensors, strict=True)]
        body.apply_robots(commands)
        ids = [r for r, c in enumerate(commands) if c.emit is not None]
        msgs = [commands[r].emit for r in ids]
        radio.send_many(ids, msgs)
        named = [(r, m.piece_id) for r, m in zip(ids, msgs, strict=True) if m.piece_id >= 0]
        # 2. awake pieces
        self.pieces.step_awake(k, body, book.holder, inboxes, radio)
        # 3. world
        events = body.step()
        for h in hooks:
            h.after_world(k, now, events)
        self._log_transitions(now)
        self._handle_events(k, now, events)
        for h in hooks:
            h.after_events(k, now)
        for hook in self.step_hooks:
            hook(self, k, now)
        if self.strict_invariants:
            book.regroup(k, self.world.groups(), [])
            world = self.world
            book.check_holdings(k, [world.bar_piece(r) for r in range(self.n_robots)])
            error, piece = world.pose_cache_error()
            if error > POSE_CACHE_TOLERANCE_M:
                raise InvariantError(f"step {k}: piece {piece}'s cached pose is {error:.3g} m "
                                     "from Bullet's (a body moved that the step loop did not "
                                     "fetch)")
        # 4. radio
        positions = body.positions()
        self.pieces.wake_named(named, positions, radio.radius)
        body.cache_forward()
        receivers = list(range(self.n_robots)) + self.pieces.listening_agent_ids()
        self.inboxes = radio.route(
            positions, receivers, directions=body.directions, frames=body.frame,
            silent=self.pieces.dozing_agent_ids(),
        )  # fmt: skip
        if self.animator is not None:
            self.animator.maybe_capture(
                k, now, self.world, self._robot_state, self.book.species_of
            )
        return self._finished(now)

    def _finished(self, now: int) -> bool:
        """Every possible final is complete and released (or the grace time is over).

        The run goes on after the last bond until no robot holds a final
        assembly any more, so the log shows the robots detaching (report
        3.1.9) and the pieces' last transitions; at most
        :data:`RELEASE_GRACE_MS` after the last completion.
        """
        book = self.book
        if not self.stop_when_complete or self.possible == 0:
            return False
        if book.completed() < self.possible:
            return False
        if self.completion_ms is not None and now - self.completion_ms >= RELEASE_GRACE_MS:
            return True
        finals = self.plan.finals
        return not any(book.species_of[p] in finals for p in book.held.values())

    def _log_transitions(self, now: int) -> None:
        rec = self.recorder
        stall = self.options.stall_escape
        robots = self.robots
        # the robots with something to log, in robot order (the filter runs in C)
        active = list(compress(range(len(robots)), map(_TRANSITIONS, robots)))
        if stall:
            escaped = list(compress(range(len(robots)), map(_ESCAPES, robots)))
            if escaped:
                active = sorted(set(active).union(escaped))
        for r in active:
            ctrl = robots[r]
            tr = ctrl.transitions
            if tr:
                for _step, a, b, why in tr:
                    rec.event(now, "robot_state", robot=r, from_state=_name(a), to_state=_name(b),
                              detail=why)
                tr.clear()
                self._robot_state[r] = ctrl.state.value
                if self.gui:
                    self.world.tint_robot(r, robot_state_colour(ctrl.state.value))
            esc = ctrl.escapes if stall else None
            if esc:
                for _step in esc:
                    rec.event(now, "escape", robot=r, from_state=ctrl.state.value)
                esc.clear()
        for p, a, b in self.pieces.drain_transitions():
            rec.event(now, "piece_state", piece=p, from_state=a, to_state=b)

    def _handle_events(self, k: int, now: int, events) -> None:
        book, rec = self.book, self.recorder
        side_locks: list[tuple[int, int]] = []
        side_changed = False
        # Releases were commanded before the step and locks formed during it: book the
        # releases first, or a piece dropped by one robot and caught by another in the
        # same step reads as held by two.
        for kind, a, b in events.unlocks:
            if kind == "bar":
                book.bar_unlock(a, b)
                self.pieces.touch(b)
                rec.event(now, "unlock", robot=a, piece=b, magnet="bar")
            else:
                side_changed = True
                self.pieces.touch(a)
                self.pieces.touch(b)
                rec.event(now, "unlock", piece=a, other_piece=b, magnet="side")
        for kind, a, b in events.locks:
            if kind == "bar":
                book.bar_lock(k, a, b)
                self.pieces.touch(b)
                rec.event(now, "lock", robot=a, piece=b, magnet="bar")
            else:
                side_locks.append((a, b))
                side_changed = True
                self.pieces.touch(a)
                self.pieces.touch(b)
                rec.event(now, "lock", piece=a, other_piece=b, magnet="side")
        if side_changed:
            for bond in book.regroup(k, self.world.groups(), side_locks):
                rec.event(
                    now,
                    "bond",
                    piece=min(bond.pieces),
                    reactants="+".join(bond.reactants),
                    product=bond.product,
                )
                if bond.product in self.plan.finals:
                    self.completion_ms = now

    def _sample(self, now: int) -> None:
        """Sampler process job: species counts, and bar holdings checked against the world."""
        self.recorder.sample(now, self.book.species_counts())
        world = self.world
        self.book.check_holdings(
            self.clock.steps_done, [world.bar_piece(r) for r in range(self.n_robots)]
        )

    def _sample_poses(self, now: int) -> None:
        """Pose sampler job: every robot's pose, state (``BROKEN`` if broken) and load."""
        broken = self.broken_robots
        book = self.book
        states = ["BROKEN" if r in broken else c.state.value for r, c in enumerate(self.robots)]
        species = book.species_of
        carrying = [species[book.held[r]] if r in book.held else "0" for r in range(self.n_robots)]
        self.recorder.poses(now, self.world.robot_poses(), states, carrying)

    # -- running -----------------------------------------------------------
    def run(self, progress: bool = False) -> dict:
        """Run to the scenario's duration or to completion; returns the summary."""
        sc = self.scenario
        clock = self.clock
        clock.every(sc.sample_interval_ms, self._sample)
        if self.poses_every_ms is not None:
            clock.every(self.poses_every_ms, self._sample_poses)
        bar = None
        step = self.step
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=sc.duration_ms // CONTROL_STEP_MS, unit="step", leave=False)

            def step(k: int) -> bool:
                done = self.step(k)
                if k % 100 == 99:
                    bar.update(100)
                return done

        if self.gui:
            step = _paced(step)
        clock.every_step(step)
        t0 = time.perf_counter()
        try:
            with gc_tuned():
                end_ms = clock.run(sc.duration_ms)
        finally:
            self.wall_time_s = time.perf_counter() - t0
            if bar is not None:
                bar.close()
        self._sample(end_ms)
        if self.animator is not None:  # the last frame shows how the run ended
            self.animator.capture(end_ms, self.world, self._robot_state, self.book.species_of)
        if self.poses_every_ms is not None:
            self._sample_poses(end_ms)
        return self.summary(end_ms)

    def summary(self, end_ms: int) -> dict:
        """The run's summary dictionary (``summary.json``)."""
        completed = self.book.completed()
        sim_s = end_ms / 1000.0
        wall = self.wall_time_s
        return {
            "completed": completed,
            "possible": self.possible,
            "yield": completed / self.possible if self.possible else 0.0,
            "completion_time_s": None if self.completion_ms is None else self.completion_ms / 1000,
            "sim_time_s": sim_s,
            "steps": self.clock.steps_done,
            "wall_time_s": wall,
            "real_time_factor": sim_s / wall if wall > 0 else None,
            "seed": self.scenario.seed,
            "robots": self.n_robots,
            "pieces": dict(self.scenario.pieces),
            "strategy": self.scenario.strategy,
            "arena_radius": self.arena.circumradius,
            "species_final": self.book.species_counts(),
            "packets_lost": self.radio.lost,
            "version": VERSION,
            "scenario": self.scenario.to_dict(),
            **(
                {"stall_escapes": sum(c.n_escapes for c in self.robots)}
                if self.options.stall_escape
                else {}
            ),
            **(
                {"put_downs": sum(getattr(c, "n_put_downs", 0) for c in self.robots)}
                if self.options.put_down_steps
                else {}
            ),
            "literal": self.options.is_literal,
            **{key: v for h in self.hooks for key, v in h.summary().items()},
        }

    def close(self) -> None:
        """Release the physics world."""
        self.world.close()


def _poses_interval_ms(value) -> int | None:
    """``poses_every_s`` in whole milliseconds (None: off); ScenarioError when invalid."""
    if value is None:
        return None
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    if not ok or not math.isfinite(value) or round(value * 1000) < 1:
        raise ScenarioError(
            f"poses_every_s={value!r} is invalid; valid: a number of seconds >= 0.001"
        )
    return round(value * 1000)


def _mechanism_hooks(context: MechanismContext) -> list[Mechanism]:
    """The run's mechanisms: collision bonding and faults (``abm/mechanisms/``);
    empty for a planned run without faults."""
    from abm.mechanisms.collision_bonding import StochasticAssembly
    from abm.mechanisms.faults import FaultInjector

    hooks = (FaultInjector.attach(context), StochasticAssembly.attach(context))
    return [h for h in hooks if h is not None]


def _paced(step):
    """``step`` slowed to real time: control step k returns no earlier than (k + 1) x 32 ms."""
    start = time.perf_counter()

    def paced(k: int) -> bool:
        done = step(k)
        wait = start + (k + 1) * CONTROL_STEP_MS / 1000.0 - time.perf_counter()
        if wait > 0:
            time.sleep(wait)
        return done

    return paced


_TRANSITIONS = attrgetter("transitions")
_ESCAPES = attrgetter("escapes")


def _name(state) -> str:
    return getattr(state, "value", state)
