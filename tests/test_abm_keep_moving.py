"""Robots that keep moving: put-down, pairing clearance, literal preset, disarm, poses.

Unit tests drive a robot controller with hand-made sensors; the disarm and
put-down tests run the real world with one robot and one piece; the poses
tests run the command line on a few simulated seconds.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from abm.controllers.deviations import DEVIATIONS, ControllerOptions
from abm.controllers.io import Received, RobotSensors
from abm.controllers.messages import NO_ID, PIECE, ROBOT, Message
from abm.controllers.robot import RobotController
from abm.controllers.states import (
    APPROACH_SPEED,
    PAIRING_BACKOFF_SPEED,
    PAIRING_BACKOFF_STEPS,
    PAIRING_CLEARANCE_M,
    SEPARATE_BACKUP_STEPS,
    SEPARATE_SPIN_STEPS,
    WHY_PUT_DOWN,
    RobotState,
)
from abm.engine.simulation import Simulation
from abm.errors import ScenarioError
from abm.outputs.recorder import POSE_COLUMNS
from abm.scenario import Scenario
from experiments.cli import main
from experiments.liveness_checks import median_interval, pinned_spans
from experiments.stats import wilson
from physics.puzzle import Puzzle
from reactions.plan import report_plan

PLAN = report_plan()
PUZZLE = Puzzle(PLAN)
FAR_IR = np.full(9, 7.0)
AHEAD = (0.0, 0.0, -1.0)
BEHIND = (0.0, 0.0, 1.0)
RS = RobotState


def _robot_msg(sender, state, ptype, partner_id=NO_ID):
    return Message(sender, ROBOT, state, ptype, 20 + sender, partner_id=partner_id)


def _free_piece(sender, ptype):
    return Message(sender, PIECE, "FREE", ptype, sender)


class Drive:
    """One robot controller fed a hand-made step per call."""

    def __init__(self, options=None, robot_id=0):
        self.c = RobotController(robot_id, PUZZLE, options=options)
        self.t = 0

    def __call__(self, *inbox, locked=True):
        self.t += 1
        return self.c.step(RobotSensors(self.t, FAR_IR, locked, 0.0, tuple(inbox)))

    def searching_for_robot(self, ptype="1"):
        c = self.c
        c.state, c.carried_type, c.carried_id, c._entered = RS.SEARCH_FOR_ROBOT, ptype, 30, self.t
        return self


# --- put-down timeout -------------------------------------------------------------
def test_put_down_after_timeout_releases_backs_up_and_avoids_the_type():
    d = Drive(ControllerOptions(put_down_steps=100)).searching_for_robot("1")
    for _ in range(100):
        cmd = d()
        assert d.c.state is RS.SEARCH_FOR_ROBOT and cmd.magnet is None
    cmd = d()  # more than 100 steps with no partner
    assert cmd.magnet is False and cmd.servo_target == 0.0 and cmd.left < 0
    assert d.c.n_put_downs == 1 and d.c.carried_type == "0"
    for _ in range(SEPARATE_BACKUP_STEPS + SEPARATE_SPIN_STEPS):  # the 3.1.9 manoeuvre
        d(locked=False)
    assert d.c.state is RS.SEARCH_FOR_PIECE
    assert d.c.transitions[-1][1:] == (RS.SEARCH_FOR_ROBOT, RS.SEARCH_FOR_PIECE, WHY_PUT_DOWN)
    d(Received(_free_piece(40, "1"), AHEAD, 0.1), locked=False)
    assert d.c.state is RS.SEARCH_FOR_PIECE  # the type it put down is not taken again
    d(Received(_free_piece(41, "2"), AHEAD, 0.2), locked=False)
    assert d.c.state is RS.ALIGN_WITH_PIECE and d.c.carried_id == 41


def test_put_down_keeps_assemblies_and_is_off_at_zero():
    kept = Drive(ControllerOptions(put_down_steps=10)).searching_for_robot("5")
    off = Drive(ControllerOptions(put_down_steps=0)).searching_for_robot("1")
    for _ in range(50):
        assert kept().magnet is None and off().magnet is None
    assert kept.c.state is RS.SEARCH_FOR_ROBOT and off.c.state is RS.SEARCH_FOR_ROBOT


def test_partner_found_resets_the_put_down_clock():
    d = Drive(ControllerOptions(put_down_steps=10)).searching_for_robot("1")
    for _ in range(8):
        d()
    d(Received(_robot_msg(4, "SEARCH_FOR_ROBOT", "2"), AHEAD, 0.35))
    assert d.c.state is RS.ALIGN_WITH_ROBOT


def test_dropped_piece_is_disarmed_and_put_down_in_the_real_world():
    """CARRIED -> FREE disarms the side magnet in the world (a put-down drops the piece)."""
    sc = Scenario(robots=2, duration_s=60.0, put_down_timeout_s=2.0, seed=3)
    sim = Simulation(sc)
    seen = []

    def watch(sim, k, now):
        for p, ctrl in enumerate(sim.pieces.ctrls):
            seen.append((p, ctrl.state.value, sim.world.outward_face(p)))

    sim.step_hooks.append(watch)
    try:
        summary = sim.run()
    finally:
        sim.close()
    assert summary["put_downs"] >= 1
    n = sc.n_pieces
    drops = [
        i for i in range(n, len(seen)) if seen[i - n][1] == "CARRIED" and seen[i][1] == "FREE"
    ]
    assert drops, "no piece was dropped"
    assert any(face is not None for _, state, face in seen if state == "CARRIED")
    assert all(face is None for _, state, face in seen if state == "FREE")
    ev = sim.recorder.events_table()
    put = ev[(ev.kind == "robot_state") & (ev.from_state == "SEARCH_FOR_ROBOT")]
    assert "SEARCH_FOR_PIECE" in set(put.to_state)


# --- pairing clearance ------------------------------------------------------------
@pytest.mark.parametrize(("where", "sign"), [(AHEAD, -1), (BEHIND, 1)])
def test_pairing_too_close_moves_away_then_aligns(where, sign):
    d = Drive().searching_for_robot("1")
    near = Received(_robot_msg(4, "SEARCH_FOR_ROBOT", "2"), where, 0.15)
    d(near)
    assert d.c.state is RS.ALIGN_WITH_ROBOT and d.c.is_robot1
    paired = Received(_robot_msg(4, "ALIGN_WITH_ROBOT", "2", partner_id=0), where, 0.2)
    cmd = d(paired)
    assert cmd.left == cmd.right == sign * PAIRING_BACKOFF_SPEED
    assert d.c.state is RS.ALIGN_WITH_ROBOT
    clear = Received(paired.message, where, PAIRING_CLEARANCE_M + 0.01)
    cmd = d(clear)
    assert cmd.left == -cmd.right  # aligning: the report's spin


def test_pairing_backoff_is_bounded_and_off_when_literal():
    d = Drive().searching_for_robot("1")
    d(Received(_robot_msg(4, "SEARCH_FOR_ROBOT", "2"), AHEAD, 0.15))
    paired = Received(_robot_msg(4, "ALIGN_WITH_ROBOT", "2", partner_id=0), AHEAD, 0.15)
    cmds = [d(paired) for _ in range(PAIRING_BACKOFF_STEPS + 1)]
    assert all(c.left < 0 and c.left == c.right for c in cmds[:PAIRING_BACKOFF_STEPS])
    assert cmds[-1].left == -cmds[-1].right
    lit = Drive(ControllerOptions.literal()).searching_for_robot("1")
    lit(Received(_robot_msg(4, "SEARCH_FOR_ROBOT", "2"), AHEAD, 0.15))
    cmd = lit(paired)
    assert lit.c.state is RS.WAIT and cmd.left == cmd.right == 0.0  # aligned: WAIT


# --- the literal preset -----------------------------------------------------------
def test_literal_approach_drives_straight_and_pairs_without_handshake():
    d = Drive(ControllerOptions.literal()).searching_for_robot("1")
    busy = Received(_robot_msg(4, "SEARCH_FOR_ROBOT", "2", partner_id=9), AHEAD, 0.35)
    d(busy)  # the handshake would refuse a robot pairing with robot 9
    assert d.c.state is RS.ALIGN_WITH_ROBOT
    cmd = d.c._forward(Received(busy.message, (0.2, 0.0, -0.98), 0.35))
    assert cmd.left == cmd.right == APPROACH_SPEED
    steered = Drive().c._forward(Received(busy.message, (0.2, 0.0, -0.98), 0.35))
    assert steered.left > steered.right


def test_literal_scenario_and_options():
    assert Scenario(literal=True).controller_options == ControllerOptions.literal()
    assert ControllerOptions.literal().is_literal
    opts = Scenario().controller_options
    assert opts.stall_escape and opts.pairing_handshake and opts.put_down_steps > 0
    one = Scenario(deviations_off=("put_down", "approach_steering")).controller_options
    assert one.put_down_steps == 0 and not one.approach_steering and one.pairing_handshake
    assert Scenario.from_dict({"deviations_off": list(DEVIATIONS)}).controller_options.is_literal
    with pytest.raises(ScenarioError, match="deviations_off"):
        Scenario(deviations_off=("steering",))
    with pytest.raises(ScenarioError, match="put_down_timeout_s"):
        Scenario(put_down_timeout_s=-1)
    with pytest.raises(ScenarioError, match="literal"):
        Scenario(literal="yes")


# --- poses.csv ----------------------------------------------------------------------
def test_run_writes_poses_csv(tmp_path, capsys):
    out = tmp_path / "run"
    rc = main(["run", "--duration", "3", "--poses-every", "1", "--literal", "--quiet",
               "--no-plot", "--out", str(out)])  # fmt: skip
    assert rc == 0
    poses = pd.read_csv(out / "poses.csv")
    assert tuple(poses.columns) == POSE_COLUMNS
    assert sorted(set(poses.time_s)) == [0.0, 1.0, 2.0, 2.976]  # and the end of the run
    assert len(poses) == 4 * 4 and set(poses.robot) == {0, 1, 2, 3}
    assert set(poses.state) <= {s.value for s in RobotState}
    assert (poses.carrying.astype(str) == "0").all()  # nothing picked up in 3 s
    assert '"literal": true' in (out / "summary.json").read_text()


def test_poses_every_invalid_is_one_line_exit_2(tmp_path, capsys):
    rc = main(["run", "--duration", "1", "--poses-every", "0", "--out", str(tmp_path / "x")])
    assert rc == 2
    err = capsys.readouterr().err
    assert "--poses-every" in err and "Traceback" not in err
    assert not (tmp_path / "x").exists()
    with pytest.raises(ScenarioError, match="poses_every_s"):
        Simulation(Scenario(duration_s=1.0), poses_every_s=0.0001)


# --- diagnostics ------------------------------------------------------------------
def _poses(robot, state, xs, dt=1.0):
    return [(i * dt, robot, x, 0.0, 0.0, state, "0") for i, x in enumerate(xs)]


def test_pinned_spans_finds_only_working_robots_that_stay_put():
    n = 70
    rows = (
        _poses(0, "SEARCH_FOR_PIECE", [0.5 + 0.0001 * i for i in range(n)])  # pinned
        + _poses(1, "SEARCH_FOR_PIECE", [0.01 * i for i in range(n)])  # moving
        + _poses(2, "BROKEN", [0.0] * n)  # broken: excepted
        + _poses(3, "WAIT", [0.0] * 30)
        + [(30.0 + i, 3, 0.0, 0.0, 0.0, "APPROACH_ROBOT", "1") for i in range(40)]
    )
    df = pd.DataFrame(rows, columns=list(POSE_COLUMNS))
    spans = pinned_spans(df)
    assert [s["robot"] for s in spans] == [0]
    assert spans[0]["state"] == "SEARCH_FOR_PIECE" and spans[0]["moved_m"] < 0.02
    short = df[df.time_s <= 60.0]  # exactly 60 s is not "more than 60 s"
    assert pinned_spans(short) == []


def test_intervals():
    lo, hi = wilson(100, 100)
    assert hi == 1.0 and 0.96 < lo < 0.97
    lo, hi = median_interval(list(range(100)))
    assert lo <= 49.5 <= hi and hi - lo < 25
    assert median_interval([1, 2, 3]) is None
