"""The stall escape (``stall_escape``; not in the report, on by default, docs/controllers.md).

Unit tests drive a controller with hand-made sensors; an integration test
drives one robot with a load into a wall of the real world; off (or
``literal``) the robot jams as the report's controller does.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from abm.controllers.braitenberg import braitenberg_wheels
from abm.controllers.deviations import ControllerOptions
from abm.controllers.io import RobotSensors
from abm.controllers.robot import RobotController
from abm.controllers.states import (
    BACKUP_SPEED,
    PROGRESS_MIN_M,
    PROGRESS_STEPS,
    SEPARATE_BACKUP_STEPS,
    SEPARATE_SPIN_SPEED,
    SEPARATE_SPIN_STEPS,
    STALL_STEPS,
    RobotState,
)
from abm.controllers.stochastic import StochasticRobotController
from abm.engine.bodies import BodyInterface
from abm.errors import ScenarioError
from abm.results import run_scenario
from abm.scenario import Scenario
from physics.puzzle import Puzzle
from reactions.plan import report_plan

PLAN = report_plan()
PUZZLE = Puzzle(PLAN)
FAR_IR = np.full(9, 7.0)
WANDER = braitenberg_wheels(FAR_IR)
BACK = (-BACKUP_SPEED, -BACKUP_SPEED)
SPIN = (-SEPARATE_SPIN_SPEED, SEPARATE_SPIN_SPEED)


def _wanderer(state: RobotState, stall_escape: bool = True, cls=RobotController):
    c = cls(0, PUZZLE, stall_escape=stall_escape)
    c.state = state
    c.carried_type = "1"
    return c


def _drive(c: RobotController, stalled, locked: bool = True) -> list[tuple[float, float]]:
    """Step ``c`` once per entry of ``stalled``; the wheel speeds of each step."""
    out = []
    for k, st in enumerate(stalled):
        cmd = c.step(RobotSensors(k, FAR_IR, locked, 0.0, (), stalled=st))
        out.append((cmd.left, cmd.right))
    return out


@pytest.mark.parametrize("state", [RobotState.SEARCH_FOR_ROBOT, RobotState.SEARCH_FOR_PIECE])
def test_stalled_wanderer_backs_up_spins_and_resumes(state):
    c = _wanderer(state)
    n = STALL_STEPS + SEPARATE_BACKUP_STEPS + SEPARATE_SPIN_STEPS + 3
    wheels = _drive(c, [True] * n, locked=state is RobotState.SEARCH_FOR_ROBOT)
    k0 = STALL_STEPS - 1
    assert all(np.allclose(w, WANDER) for w in wheels[:k0])
    assert wheels[k0 : k0 + SEPARATE_BACKUP_STEPS] == [BACK] * SEPARATE_BACKUP_STEPS
    k1 = k0 + SEPARATE_BACKUP_STEPS
    assert wheels[k1 : k1 + SEPARATE_SPIN_STEPS] == [SPIN] * SEPARATE_SPIN_STEPS
    assert all(np.allclose(w, WANDER) for w in wheels[k1 + SEPARATE_SPIN_STEPS :])
    assert c.state is state
    assert c.drain_transitions() == []
    assert c.escapes == [k0] and c.n_escapes == 1


def test_stall_count_needs_consecutive_steps():
    c = _wanderer(RobotState.SEARCH_FOR_ROBOT)
    pattern = ([True] * (STALL_STEPS - 1) + [False]) * 4
    wheels = _drive(c, pattern)
    assert all(np.allclose(w, WANDER) for w in wheels)
    assert c.n_escapes == 0


def test_escape_repeats_while_stalled():
    c = _wanderer(RobotState.SEARCH_FOR_ROBOT)
    cycle = STALL_STEPS + SEPARATE_BACKUP_STEPS + SEPARATE_SPIN_STEPS - 1
    _drive(c, [True] * (2 * cycle + 1))
    assert c.escapes == [STALL_STEPS - 1, STALL_STEPS - 1 + cycle]


def test_on_by_default_off_when_literal():
    c = RobotController(0, PUZZLE)
    c.state, c.carried_type = RobotState.SEARCH_FOR_ROBOT, "1"
    _drive(c, [True] * (STALL_STEPS + 1))
    assert c.n_escapes == 1
    for off in (
        _wanderer(RobotState.SEARCH_FOR_ROBOT, stall_escape=False),
        RobotController(0, PUZZLE, options=ControllerOptions.literal()),
    ):
        off.state, off.carried_type = RobotState.SEARCH_FOR_ROBOT, "1"
        assert all(np.allclose(w, WANDER) for w in _drive(off, [True] * (3 * STALL_STEPS)))
        assert off.escapes == [] and off.n_escapes == 0


def _drive_at(c: RobotController, positions) -> list[tuple[float, float]]:
    """Step ``c`` once per odometry position, never stalled."""
    out = []
    for k, xy in enumerate(positions):
        cmd = c.step(RobotSensors(k, FAR_IR, True, 0.0, (), position=xy))
        out.append((cmd.left, cmd.right))
    return out


def test_no_progress_escapes_once_per_window():
    """A wanderer that gets nowhere (equation (1) balanced between neighbours) escapes."""
    c = _wanderer(RobotState.SEARCH_FOR_PIECE)
    still = [(0.3, 0.2)] * (PROGRESS_STEPS + 2)
    wheels = _drive_at(c, still)
    assert c.escapes == [PROGRESS_STEPS] and wheels[-1] == BACK
    assert c.state is RobotState.SEARCH_FOR_PIECE


def test_progress_resets_the_window():
    c = _wanderer(RobotState.SEARCH_FOR_PIECE)
    step = 2 * PROGRESS_MIN_M / PROGRESS_STEPS  # twice the minimum per window
    moving = [(k * step, 0.0) for k in range(3 * PROGRESS_STEPS)]
    _drive_at(c, moving)
    assert c.n_escapes == 0
    slow = [(k * step / 4, 0.0) for k in range(PROGRESS_STEPS + 1)]
    _drive_at(_wanderer(RobotState.SEARCH_FOR_PIECE), slow)  # half the minimum
    d = _wanderer(RobotState.SEARCH_FOR_PIECE)
    _drive_at(d, slow)
    assert d.n_escapes == 1


def test_no_escape_outside_wander_states():
    c = _wanderer(RobotState.APPROACH_PIECE)
    c.carried_id = 7
    wheels = _drive(c, [True] * (3 * STALL_STEPS), locked=False)
    assert all(w[0] > 0 and w[1] > 0 for w in wheels)  # drives on, no back-up
    assert c.n_escapes == 0 and c.state is RobotState.APPROACH_PIECE


def test_stochastic_wanderer_escapes_and_bonding_ends_the_escape():
    c = _wanderer(RobotState.SEARCH_FOR_ROBOT, cls=StochasticRobotController)
    wheels = _drive(c, [True] * (STALL_STEPS + 3))
    assert wheels[-1] == BACK and c.n_escapes == 1
    bond = PLAN.bond_for("1", "2")
    c.bonded(STALL_STEPS + 3, bond, partner_id=1)
    assert c.state is RobotState.SEPARATE_ROBOTS
    assert not c._maneuver  # the separation of 3.1.9 takes over


def test_scenario_key_validated_and_described():
    assert Scenario().stall_escape is True
    assert Scenario().to_dict()["stall_escape"] is True
    assert Scenario.from_dict({"stall_escape": False}).to_dict()["stall_escape"] is False
    assert Scenario(literal=True).controller_options.stall_escape is False
    with pytest.raises(ScenarioError, match="stall_escape"):
        Scenario(stall_escape="yes")


def _load_into_wall(stall_escape: bool, steps: int = 1200) -> tuple[float, int]:
    """One robot carrying a piece heads for a wall; path after step 400 and escapes."""
    from physics import HexArena, World

    heading = math.pi / 6  # straight at a wall: a jam without the escape
    world = World(HexArena(circumradius=0.6))
    try:
        world.add_robot(0.0, 0.0, heading)
        tip = world.bar_tips()[0]
        world.add_piece("1", float(tip[0]), float(tip[1]), heading)
        world.set_bar_magnet(0, True)
        for _ in range(5):
            world.step()
        assert world.bar_piece(0) == 0
        body = BodyInterface(world, 1, 1, stall_escape=stall_escape)
        c = RobotController(0, PUZZLE, stall_escape=stall_escape)
        c.state, c.carried_type = RobotState.SEARCH_FOR_ROBOT, "1"
        body.positions()
        path, last = 0.0, world.robot_poses()[0, :2].copy()
        for k in range(steps):
            s = body.robot_sensors(k, {0: 0}, {})[0]
            assert stall_escape or not s.stalled
            cmd = c.step(s)
            body.apply_robots([cmd])
            body.step()
            body.positions()
            xy = world.robot_poses()[0, :2].copy()
            if k >= 400:
                path += float(np.hypot(*(xy - last)))
            last = xy
        assert c.state is RobotState.SEARCH_FOR_ROBOT
        return path, c.n_escapes
    finally:
        world.close()


def test_real_world_load_against_wall_escapes_only_with_option():
    path_off, esc_off = _load_into_wall(False)
    assert esc_off == 0 and path_off < 0.05  # jammed
    path_on, esc_on = _load_into_wall(True)
    assert esc_on >= 1 and path_on > 1.0


def _outputs(tmp_path, name: str, **changes) -> tuple[str, str]:
    out = tmp_path / name
    out.mkdir()
    run_scenario(Scenario(duration_s=120.0, **changes), out, plot=False)
    return (out / "events.csv").read_text(), (out / "species.csv").read_text()


def test_default_on_outputs_deterministic(tmp_path):
    default = _outputs(tmp_path, "default")
    explicit = _outputs(tmp_path, "explicit", stall_escape=True)
    assert default == explicit  # same seed twice, and explicit True is the default


def test_stall_kernel_equals_the_numpy_expression():
    """The compiled stall test gives the flags of the NumPy expression it replaced,
    clamped speeds, exact-threshold moves and zero moves included."""
    from abm.controllers.states import CONTROL_STEP_S, STALL_FRACTION, STALL_MIN_SPEED
    from abm.engine.bodies import _stall_flags
    from physics.robot import MAX_WHEEL_SPEED, WHEEL_RADIUS

    rng = np.random.default_rng(12)
    for _ in range(200):
        n = int(rng.integers(1, 40))
        left, right = rng.uniform(-25, 25, n), rng.uniform(-25, 25, n)
        prev = rng.uniform(-1, 1, (n, 2))
        step = rng.normal(0, 0.004, (n, 2))
        step[: n // 4] = 0.0
        xy = prev + step
        lo, hi = -MAX_WHEEL_SPEED, MAX_WHEEL_SPEED
        clamped = np.minimum(np.maximum(np.stack([left, right]), lo), hi)
        forward = 0.5 * (clamped[0] + clamped[1])
        expected = forward * WHEEL_RADIUS * CONTROL_STEP_S
        moved = np.hypot(*(xy - prev).T)
        want = (forward >= STALL_MIN_SPEED) & (moved < STALL_FRACTION * expected)
        out = np.empty(n, dtype=np.bool_)
        limits = (MAX_WHEEL_SPEED, WHEEL_RADIUS, CONTROL_STEP_S, STALL_MIN_SPEED, STALL_FRACTION)
        got = _stall_flags(left, right, xy, prev, *limits, out)
        np.testing.assert_array_equal(got, want)
