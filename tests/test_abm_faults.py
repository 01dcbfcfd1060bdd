"""Fault injection: breakdowns, magnet failures, radio and IR faults, logging."""

from __future__ import annotations

import pytest

from abm.engine.simulation import Simulation
from abm.errors import ScenarioError
from abm.mechanisms.faults import BROKEN, BrokenRobot, FaultInjector, fault_rngs
from abm.results import run_scenario
from abm.scenario import Faults, Scenario

PIECES = {"1": 2, "2": 4, "3": 2, "4": 2}


def _sc(strategy: str = "planned", **faults) -> Scenario:
    return Scenario(robots=8, pieces=PIECES, arena_radius=0.9, strategy=strategy,
                    duration_s=60.0, seed=2, sample_interval_s=5.0,
                    faults=Faults(**faults))  # fmt: skip


def _run(sc: Scenario):
    sim = Simulation(sc, strict_invariants=True)
    try:
        summary = sim.run()
    finally:
        sim.close()
    return sim, summary, sim.recorder.events_table()


def test_no_faults_no_hook_no_fault_rows():
    sim, _s, ev = _run(_sc())
    assert not any(isinstance(h, FaultInjector) for h in sim.hooks)
    assert not (ev.kind == "fault").any()


@pytest.mark.parametrize("strategy", ["planned", "stochastic"])
def test_breakdowns_stop_robots_for_good_and_drop_their_load(strategy):
    sim, summary, ev = _run(_sc(strategy, breakdown_rate=0.1))  # mean 10 s per robot
    rows = ev[(ev.kind == "fault") & ev.detail.str.startswith("breakdown")]
    assert summary["faults_breakdown"] == len(rows) == len(sim.broken_robots) >= 6
    assert set(rows.to_state) == {BROKEN}
    for r in sim.broken_robots:
        assert isinstance(sim.robots[r], BrokenRobot)
        assert r not in sim.book.held  # dropped what it carried
        t = rows[rows.robot == r].time_s.iloc[0]
        later = ev[(ev.time_s > t + 0.04) & (ev.robot == r)]
        assert later.empty or set(later.kind) <= {"unlock"}  # never acts again


@pytest.mark.parametrize("strategy", ["planned", "stochastic"])
def test_magnet_failures_release_locks_and_log_them(strategy):
    kw = {"bond_prob": 1.0} if strategy == "stochastic" else {}
    sc = _sc(strategy, magnet_failure_rate=0.05).replace(duration_s=150.0, seed=1, **kw)
    _sim, summary, ev = _run(sc)  # strict invariants: every step
    faults = ev[ev.kind == "fault"]
    bar = faults[faults.detail.str.startswith("magnet_bar:")]
    assert len(bar) == summary["faults_magnet_bar"] > 0
    assert set(bar.magnet) == {"bar"} and bar.robot.notna().all()
    side = faults[faults.detail.str.startswith("magnet_side:")]
    assert set(side.magnet) <= {"side"}
    assert len(side) == summary["faults_magnet_side"]
    unb = ev[ev.kind == "unbond"]
    assert len(unb) >= len(side)
    for label in side.detail:
        whole, parts = label.removeprefix("magnet_side:").split("->")
        assert (whole, parts) in {("5", "1+2"), ("6", "3+4"), ("7", "5+6")}
    for t, r in zip(bar.time_s, bar.robot, strict=True):
        same = ev[(ev.time_s == t) & (ev.kind == "unlock") & (ev.robot == r)]
        assert len(same) == 1  # the lock really went


def test_radio_and_ir_faults_are_logged():
    _sim, summary, ev = _run(_sc(packet_loss=0.2, direction_noise=0.05, ir_noise=True))
    faults = ev[ev.kind == "fault"]
    first = faults[faults.time_s == faults.time_s.min()]
    assert set(first.detail) >= {"packet_loss:0.2", "direction_noise:0.05", "ir_noise:True"}
    losses = faults[faults.detail.str.startswith("packets_lost:")]
    lost = losses.detail.str.removeprefix("packets_lost:").astype(int)
    assert lost.sum() == summary["packets_lost"] > 0


def test_same_seed_byte_identical_with_every_fault(tmp_path):
    sc = _sc("stochastic", packet_loss=0.1, direction_noise=0.05, ir_noise=True,
             magnet_failure_rate=0.02, breakdown_rate=0.02)  # fmt: skip
    sc = sc.replace(bond_prob=1.0, duration_s=40.0)
    outs = []
    for name in ("a", "b"):
        d = tmp_path / name
        d.mkdir()
        run_scenario(sc, d, plot=False)
        outs.append([(d / f).read_bytes() for f in ("events.csv", "species.csv")])
    assert outs[0] == outs[1]


def test_fault_streams_are_their_own():
    a, b = fault_rngs(3)
    a2, _ = fault_rngs(3)
    assert a.random() == a2.random() != b.random()
    # switching faults on leaves the placement alone
    s0 = Simulation(_sc())
    s1 = Simulation(_sc(breakdown_rate=1.0, magnet_failure_rate=1.0))
    try:
        assert (s0.world.robot_poses() == s1.world.robot_poses()).all()
    finally:
        s0.close()
        s1.close()


@pytest.mark.parametrize(
    "faults,match",
    [
        ({"magnet_failure_rate": -0.1}, "magnet_failure_rate"),
        ({"breakdown_rate": "often"}, "breakdown_rate"),
        ({"packet_loss": 1.5}, "packet_loss"),
    ],
)
def test_bad_fault_values_are_scenario_errors(faults, match):
    with pytest.raises(ScenarioError, match=match):
        Scenario.from_dict({"faults": faults})
