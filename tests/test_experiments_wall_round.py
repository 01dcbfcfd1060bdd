"""The wall-round measurement: ring, direction, traffic and meetings by class."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from abm.results import run_scenario
from abm.scenario import Scenario
from experiments import wall_round as wr
from physics.arena import HexArena
from reactions.plan import report_plan

R = 1.2
ARENA = HexArena(R)


def test_wall_distance_is_the_apothem_at_the_centre_and_zero_on_a_wall():
    inner = ARENA.wall_normals[0] * ARENA.apothem
    d = wr.wall_distance(np.array([[0.0, 0.0], inner, 0.5 * inner]), ARENA)
    assert d == pytest.approx([ARENA.apothem, 0.0, ARENA.apothem / 2])


def test_ring_status_has_hysteresis():
    d = np.array([0.25, 0.15, 0.25, 0.29, 0.31, 0.25, 0.19, 0.35])
    assert wr.ring_status(d).tolist() == [True, True, True, True, False, False, True, False]


def _events(rows):
    cols = ["time_s", "kind", "robot", "from_state", "to_state"]
    return pd.DataFrame(rows, columns=cols)


def test_meetings_pair_two_robots_within_the_window_only():
    ev = _events([
        (10.0, "robot_state", 0, wr.SEARCH, wr.ALIGN),
        (10.064, "robot_state", 1, wr.SEARCH, wr.ALIGN),
        (20.0, "robot_state", 2, wr.SEARCH, wr.ALIGN),  # alone: no meeting
        (30.0, "robot_state", 0, wr.SEARCH, wr.ALIGN),  # three at once: unknown pairs
        (30.032, "robot_state", 1, wr.SEARCH, wr.ALIGN),
        (30.064, "robot_state", 2, wr.SEARCH, wr.ALIGN),
        (40.0, "robot_state", 3, "WAIT", wr.ALIGN),  # not from the search
        (40.0, "robot_state", 2, wr.SEARCH, wr.ALIGN),
    ])
    assert wr.meetings(ev) == [(10.064, 0, 1)]


def _ring_point(angle: float, gap: float = 0.15) -> tuple[float, float]:
    """A point ``gap`` from the wall at polar ``angle`` (on the apothem's line of a wall)."""
    k = round((angle - math.pi / 6) / (math.pi / 3))
    a = math.pi / 6 + k * math.pi / 3
    r = ARENA.apothem - gap
    return r * math.cos(a), r * math.sin(a)


def _poses(times, tracks):
    rows = []
    for i, t in enumerate(times):
        for robot, (xy, state, load) in tracks.items():
            x, y = xy[i]
            rows.append((t, robot, x, y, 0.0, state[i], load[i]))
    return pd.DataFrame(rows, columns=["time_s", "robot", "x", "y", "yaw", "state", "carrying"])


def test_run_counts_split_exposure_and_meetings_by_class():
    times = np.arange(0.0, 8.0, 0.5)
    n = len(times)
    # robot 0 on the ring, moving counter-clockwise along one wall's face
    apo = ARENA.apothem - 0.15
    ring = [(apo * math.cos(math.pi / 6) - (0.04 * i - 0.3) * math.sin(math.pi / 6),
             apo * math.sin(math.pi / 6) + (0.04 * i - 0.3) * math.cos(math.pi / 6))
            for i in range(n)]
    # robot 1 in the middle, far from everyone
    inner = [(0.0, -0.01 * i) for i in range(n)]
    search = [wr.SEARCH] * n
    poses = _poses(times, {0: (ring, search, ["1"] * n), 1: (inner, search, ["2"] * n)})
    ev = _events([(7.2, "robot_state", 0, wr.SEARCH, wr.ALIGN),
                  (7.232, "robot_state", 1, wr.SEARCH, wr.ALIGN)])
    c = wr.run_counts(poses, ev, report_plan(), R)
    dt = 0.5
    assert c.search_s == pytest.approx(2 * (n - 1) * dt)
    assert c.ring_s == pytest.approx((n - 1) * dt)
    assert (c.ccw, c.cw) == (n - 1, 0)
    assert c.leaves_quiet == c.leaves_traffic == c.entries == 0
    assert c.ring_traffic_s == 0.0  # the two are 1 m apart
    # co-searching from t = 0; exposure counts from PAIR_SCAN_S on, until the last sample
    assert c.exposure_ring_interior == pytest.approx((n - 1) * dt - wr.PAIR_SCAN_S)
    assert c.exposure_ring_ring == c.exposure_interior_interior == 0.0
    assert c.meetings_ring_interior == 1.0
    assert c.meetings_ring_ring == c.meetings_interior_interior == 0.0
    assert c.robots == 2 and c.wall_m == pytest.approx(6 * R)


def test_run_counts_count_leaving_with_traffic_and_entering():
    times = np.arange(0.0, 3.0, 0.5)
    n = len(times)
    x0, y0 = _ring_point(math.pi / 6)
    ux, uy = math.cos(math.pi / 6), math.sin(math.pi / 6)
    # robot 0 leaves the ring inwards at the third sample, robot 1 beside it (traffic)
    leaving = [(x0 - ux * d, y0 - uy * d) for d in (0, 0, 0.3, 0.3, 0.3, 0.3)]
    beside = [(x + 0.2 * uy, y - 0.2 * ux) for x, y in leaving[:2]] + [(0.0, 0.0)] * 4
    # robot 2 enters the ring from the middle at the fifth sample
    entering = [(0.0, 0.5)] * 4 + [_ring_point(math.pi / 2)] * 2
    search = [wr.SEARCH] * n
    poses = _poses(times, {0: (leaving, search, ["1"] * n),
                           1: (beside, ["SEARCH_FOR_PIECE"] * n, ["0"] * n),
                           2: (entering, search, ["3"] * n)})
    c = wr.run_counts(poses, _events([]), report_plan(), R)
    assert c.leaves_traffic == 1 and c.leaves_quiet == 0
    assert c.ring_traffic_s == pytest.approx(1.0)  # two samples on the ring beside robot 1
    assert c.entries == 1
    assert c.exposure_ring_interior == c.meetings_ring_ring == 0.0  # 1 and 3: no bond


def test_population_table_pools_runs_and_gives_intervals():
    a = wr.RunCounts(search_s=10, ring_s=6, ccw=8, cw=2, exposure_ring_ring=100,
                     meetings_ring_ring=2, geometric_rate=0.05, robots=8, wall_m=8)
    b = wr.RunCounts(search_s=30, ring_s=6, ccw=2, cw=8, exposure_ring_ring=100,
                     meetings_ring_ring=8, geometric_rate=0.05, robots=8, wall_m=8)
    t = wr.population_table("x", [a, b], bootstrap=200).set_index("statistic")
    assert t.loc["ring_share", "estimate"] == pytest.approx(12 / 40)
    assert t.loc["ccw_share", "estimate"] == pytest.approx(0.5)
    assert t.loc["factor_ring_ring", "estimate"] == pytest.approx(10 / (200 * 0.05))
    assert t.loc["ring_share", "ci_low"] <= 0.3 <= t.loc["ring_share", "ci_high"]
    assert t.loc["ring_share", "ci_low"] == pytest.approx(0.2)  # b resampled twice
    assert t.loc["ring_share", "ci_high"] == pytest.approx(0.6)  # a twice
    assert math.isnan(t.loc["factor_interior_interior", "estimate"])  # no exposure
    assert (t["runs"] == 2).all() and (t["robots_per_m_wall"] == 1.0).all()


def test_the_command_measures_a_real_run(tmp_path, capsys):
    scenario = Scenario(robots=4, seed=3, duration_s=40.0)
    folder = tmp_path / "runs" / "a"
    folder.mkdir(parents=True)
    run_scenario(scenario, folder, plot=False, poses_every_s=0.5)
    out = tmp_path / "wall.csv"
    assert wr.main(["--measure", str(out), f"report={tmp_path / 'runs'}"]) == 0
    table = pd.read_csv(out).set_index("statistic")
    assert set(table.index) == set(wr.STATISTICS) | {"enter_rate_geometric",
                                                     "factor_ring_ring_opposite_geometric"}
    assert 0.0 < table.loc["ring_share", "estimate"] < 1.0
    assert table.loc["ring_share", "runs"] == 1
    assert "ring_share" in capsys.readouterr().out


@pytest.mark.parametrize("args, message", [
    (["--measure", "{tmp}/only.csv"], "usage"),
    (["--measure", "{tmp}/x.csv", "no-equals"], "usage"),
    (["--measure", "{tmp}/x.csv", "p=/nonexistent/folder"], "is not a folder"),
    (["--measure", "{tmp}/no/such/x.csv", "p={tmp}"], "OUT.csv"),
    (["{tmp}/x", "--workers", "0"], "--workers '0' is invalid"),
    (["{tmp}/x", "--workers", "two"], "--workers 'two' is invalid"),
    (["{tmp}/x", "--threads", "2"], "usage"),
    (["{tmp}/x", "{tmp}/y"], "usage"),
    ([], "usage"),
])
def test_the_command_refuses_bad_arguments_in_one_line(tmp_path, capsys, args, message):
    assert wr.main([a.format(tmp=tmp_path) for a in args]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") <= 2  # the usage has two lines
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_the_command_refuses_a_run_without_poses(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    assert wr.main(["--measure", str(tmp_path / "x.csv"), f"p={tmp_path / 'empty'}"]) == 2
    assert "holds no run with poses.csv" in capsys.readouterr().err


def _two_on_the_ring(step_b: float):
    """Robots 0 and 1 on one wall's ring, 0 moving counter-clockwise and 1 by ``step_b``
    a sample (positive: the same way), compatible loads, meeting at t = 7.2 s."""
    times = np.arange(0.0, 8.0, 0.5)
    n = len(times)
    apo = ARENA.apothem - 0.15
    c, s = math.cos(math.pi / 6), math.sin(math.pi / 6)

    def track(offset, step):
        return [(apo * c - (offset + step * i) * s, apo * s + (offset + step * i) * c)
                for i in range(n)]

    search = [wr.SEARCH] * n
    poses = _poses(times, {0: (track(-0.5, 0.04), search, ["1"] * n),
                           1: (track(0.0, step_b), search, ["2"] * n)})
    ev = _events([(7.2, "robot_state", 0, wr.SEARCH, wr.ALIGN),
                  (7.232, "robot_state", 1, wr.SEARCH, wr.ALIGN)])
    return wr.run_counts(poses, ev, report_plan(), R), (n - 1) * 0.5 - wr.PAIR_SCAN_S


@pytest.mark.parametrize("step_b, same", [(0.04, True), (-0.04, False), (0.005, False)])
def test_ring_pairs_are_split_by_their_sense_round_the_centre(step_b, same):
    c, exposure = _two_on_the_ring(step_b)
    assert c.exposure_ring_ring == pytest.approx(exposure)
    assert c.meetings_ring_ring == 1.0
    assert c.exposure_ring_ring_same == pytest.approx(exposure if same else 0.0)
    assert c.meetings_ring_ring_same == (1.0 if same else 0.0)


def test_predicted_factor_weights_the_reference_factors_by_the_target_shares():
    g = 0.05
    ref = wr.RunCounts(exposure_ring_ring=300, exposure_ring_ring_same=200,
                       meetings_ring_ring=1 + 3, meetings_ring_ring_same=1,
                       exposure_ring_interior=100, meetings_ring_interior=3,
                       exposure_interior_interior=100, meetings_interior_interior=4,
                       geometric_rate=g)
    # reference factors: same 1/(200 g) = 0.1, other 3/(100 g) = 0.6, RI 0.6, II 0.8
    target = wr.RunCounts(exposure_ring_ring=50, exposure_ring_ring_same=50,
                          exposure_ring_interior=25, exposure_interior_interior=25,
                          geometric_rate=2 * g)
    est, lo, hi = wr.predicted_factor([ref], [target], bootstrap=50)
    assert est == pytest.approx(0.5 * 0.1 + 0.25 * 0.6 + 0.25 * 0.8)
    assert lo == pytest.approx(est) and hi == pytest.approx(est)  # one run each


def test_geometric_entry_rate_is_speed_over_the_mean_chord():
    arena = HexArena(1.0 + wr.RING_ENTER_M / math.cos(math.pi / 6))  # interior circumradius 1
    area, perimeter = 1.5 * math.sqrt(3.0), 6.0
    assert wr.geometric_entry_rate(arena, 0.2) == pytest.approx(0.2 * perimeter / (math.pi * area))
    assert math.isnan(wr.geometric_entry_rate(HexArena(0.2), 0.2))  # no interior


def test_make_runs_writes_each_population_once_and_predicts_from_the_reference(tmp_path):
    pops = (wr.PosePopulation("a", 4, 1, None, 2), wr.PosePopulation("b", 4, 1, 1.1, 1))
    folders = wr.make_runs(tmp_path, pops, workers=1, duration_s=15.0)
    assert {k: [f.name for f in v] for k, v in folders.items()} == {"a": ["run1", "run2"],
                                                                    "b": ["run1"]}
    poses = (tmp_path / "a" / "run1" / "poses.csv").read_bytes()
    stamp = (tmp_path / "a" / "run1" / "poses.csv").stat().st_mtime_ns
    wr.make_runs(tmp_path, pops, workers=1, duration_s=15.0)  # finished runs are kept
    assert (tmp_path / "a" / "run1" / "poses.csv").stat().st_mtime_ns == stamp
    assert poses != (tmp_path / "a" / "run2" / "poses.csv").read_bytes()  # seeds differ
    counts = {k: [wr.read_run(f) for f in v] for k, v in folders.items()}
    table = wr.prediction_table(counts, "a")
    assert table["population"].tolist() == ["a", "b"]
    assert (table["reference"] == "a").all() and (table["runs"] == [2, 1]).all()
    assert table["robots_per_m_wall"].iloc[1] == pytest.approx(4 / (6 * 1.1))


def _along_wall(offsets):
    apo = ARENA.apothem - 0.15
    c, s = math.cos(math.pi / 6), math.sin(math.pi / 6)
    return [(apo * c - o * s, apo * s + o * c) for o in offsets]


@pytest.mark.parametrize("oncoming", [True, False])
def test_turning_round_on_the_ring_is_counted_through_a_stop(oncoming):
    # robot 0 goes counter-clockwise, stops one sample, comes back: one reversal
    offsets = [0.0, 0.05, 0.10, 0.15, 0.15, 0.10, 0.05, 0.0]
    times = np.arange(0.0, 0.5 * len(offsets), 0.5)
    n = len(times)
    # robot 1 comes the other way and is beside robot 0 when it stops, or stays far off
    other = (_along_wall([0.45 - 0.05 * i for i in range(n)]) if oncoming
             else [(0.0, 0.0)] * n)
    poses = _poses(times, {0: (_along_wall(offsets), [wr.SEARCH] * n, ["1"] * n),
                           1: (other, ["SEARCH_FOR_PIECE"] * n, ["0"] * n)})
    c = wr.run_counts(poses, _events([]), report_plan(), R)
    assert c.reversals_opposed + c.reversals_unopposed == 1
    assert c.reversals_opposed == int(oncoming)
    assert c.reversals_alone == int(not oncoming)
    # sense known from the first interval's end: every later interval on the ring counts
    assert c.ring_opposed_s + c.ring_unopposed_s == pytest.approx(0.5 * (n - 2))


def test_opposite_ring_factor_is_one_meeting_a_half_lap_over_the_well_mixed_constant():
    from reactions.phase_network import Geometry

    geo = Geometry()
    ring = 6 * (R - wr.RING_LINE_M / math.cos(math.pi / 6))
    per_pair = 2 * geo.speed / ring  # one meeting every L / (2 v)
    expected = per_pair / geo.geometric_pairing_rate(ARENA.area)
    assert wr.opposite_ring_factor(ARENA, geo.radio_range) == pytest.approx(expected)
    assert math.isnan(wr.opposite_ring_factor(HexArena(0.1), geo.radio_range))


def test_stochastic_meetings_are_bonds_weighted_by_their_probability():
    full = ["time_s", "kind", "robot", "piece", "other_piece", "magnet", "from_state",
            "to_state"]

    def row(**kw):
        return {**dict.fromkeys(full, pd.NA), **kw}

    ev = pd.DataFrame([
        row(time_s=0.2, kind="lock", robot=0, piece=0, magnet="bar"),
        row(time_s=0.2, kind="lock", robot=1, piece=2, magnet="bar"),
        row(time_s=0.4, kind="robot_state", robot=0, from_state="ROTATE_PIECE",
            to_state=wr.SEARCH),
        row(time_s=0.4, kind="robot_state", robot=1, from_state="ROTATE_PIECE",
            to_state=wr.SEARCH),
        row(time_s=7.2, kind="robot_state", robot=1, from_state=wr.SEARCH,
            to_state="SEPARATE_ROBOTS"),
        row(time_s=7.2, kind="lock", piece=0, other_piece=2, magnet="side"),
        row(time_s=7.2, kind="unlock", robot=1, piece=2, magnet="bar"),
    ], columns=full).astype({"robot": "Int64", "piece": "Int64", "other_piece": "Int64"})
    pieces = {"1": 2, "2": 2, "3": 1}  # piece ids 0, 1: type 1; 2, 3: type 2; 4: type 3
    assert wr.bonds(ev, ["1", "1", "2", "2", "3"], report_plan(), 10.0) == [(7.2, 0, 1)]
    times = np.arange(0.5, 8.0, 0.5)
    n = len(times)
    search = [wr.SEARCH] * n
    poses = _poses(times, {0: (_along_wall([0.04 * i for i in range(n)]), search, ["1"] * n),
                           1: ([(0.0, 0.0)] * n, search, ["2"] * n)})
    c = wr.run_counts(poses, ev, report_plan(), R, strategy="stochastic", pieces=pieces,
                      bond_prob={"1 + 2 -> 5": 0.25, "3 + 4 -> 6": 1.0, "5 + 6 -> 7": 1.0,
                                 "7 + 2 -> 8": 1.0})
    from reactions.phase_network import Geometry

    assert c.geometric_rate == pytest.approx(Geometry().geometric_contact_rate(ARENA.area))
    # no scan: exposure from the first sample, weighted by the bond's probability
    assert c.exposure_ring_interior == pytest.approx(0.25 * 0.5 * (n - 1))
    assert c.meetings_ring_interior == 1.0
    with pytest.raises(ValueError, match="strategy 'random' is invalid"):
        wr.run_counts(poses, ev, report_plan(), R, strategy="random")


def test_the_swarm_order_counts_every_pair_of_robots_on_the_ring():
    times = np.array([0.0, 0.5, 1.0])
    # robots 0 and 1 counter-clockwise, robot 2 clockwise, robot 3 in the middle
    tracks = {0: _along_wall([0.0, 0.05, 0.10]), 1: _along_wall([0.3, 0.35, 0.40]),
              2: _along_wall([-0.3, -0.35, -0.40]), 3: [(0.0, 0.0)] * 3}
    poses = _poses(times, {r: (xy, ["SEARCH_FOR_PIECE"] * 3, ["0"] * 3)
                           for r, xy in tracks.items()})
    c = wr.run_counts(poses, _events([]), report_plan(), R)
    # two intervals with a sense (the last sample has none): 3 ring pairs each, 1 same way
    assert c.swarm_ring_pairs == 6.0 and c.swarm_same_way == 2.0
    assert c.search_s == 0.0  # nobody searched for a partner


def test_ring_order_chain_without_turning_gives_independent_senses():
    co, ring = wr.ring_order_chain(6, enter_rate=0.2, leave_rate=0.3, ccw_share=0.7,
                                   oncoming_pair_rate=0.0, turn_rate=0.0)
    assert co == pytest.approx(0.7**2 + 0.3**2, abs=1e-9)
    assert ring == pytest.approx(0.2 / (0.2 + 0.3), abs=1e-9)


def test_ring_order_chain_orders_the_swarm_when_oncoming_robots_turn_round():
    weak, _ = wr.ring_order_chain(8, 0.2, 0.05, 0.5, 0.001, 0.0)
    strong, _ = wr.ring_order_chain(8, 0.2, 0.05, 0.5, 5.0, 0.0)
    assert weak == pytest.approx(0.5, abs=0.05)  # about independent senses
    assert strong > 0.95
    with pytest.raises(ValueError, match=r"valid: 1\.\.64 robots"):
        wr.ring_order_chain(65, 0.2, 0.05, 0.5, 0.0, 0.0)


def _measured(robots, radius, **kw):
    arena = HexArena(radius)
    return wr.RunCounts(robots=robots, wall_m=6 * radius,
                        geometric_entry_rate=wr.geometric_entry_rate(arena, 0.23), **kw)


def test_order_table_runs_the_chain_with_the_reference_rates_and_each_geometry():
    rates = dict(ccw=70, cw=30, leaves_quiet=10, ring_quiet_s=100, leaves_traffic=0,
                 ring_traffic_s=0, reversals_opposed=1, ring_opposed_s=10,
                 reversals_unopposed=1, ring_unopposed_s=100, swarm_same_way=6,
                 swarm_ring_pairs=10)
    runs = {"ref": [_measured(8, 1.27, **rates)], "big": [_measured(16, 1.8, **rates)],
            "none": [_measured(4, 0.9)]}
    order = wr.order_table(runs, "ref").set_index("population")
    assert order.loc["ref", "bias_alone"] == pytest.approx(0.7**2 + 0.3**2)
    assert order.loc["ref", "co_rotating"] == pytest.approx(0.6)
    ring_m = 6 * (1.8 - wr.RING_LINE_M / math.cos(math.pi / 6))
    expected = wr.ring_order_chain(16, wr.geometric_entry_rate(HexArena(1.8), 0.23), 0.1, 0.7,
                                   0.1 * 2 * wr.TRAFFIC_RADIUS_M / ring_m, 0.01)
    assert (order.loc["big", "chain_co_rotating"], order.loc["big", "chain_ring_share"]) == (
        pytest.approx(expected[0]), pytest.approx(expected[1]))
    assert math.isnan(order.loc["none", "co_rotating"])  # no ring pairs measured there
    assert order.loc["ref", "runs_mostly_clockwise"] == 0
    assert order.loc["ref", "run_ccw_min"] == order.loc["ref", "run_ccw_max"] == 0.7
    clockwise = wr.order_table({"ref": [_measured(8, 1.27, **rates),
                                        _measured(8, 1.27, **{**rates, "ccw": 20, "cw": 80})]},
                               "ref").iloc[0]
    assert clockwise["runs_mostly_clockwise"] == 1
    assert (clockwise["run_ccw_min"], clockwise["run_ccw_max"]) == (0.2, 0.7)
    assert math.isnan(order.loc["none", "run_ccw_min"])
    unknown = wr.order_table({"ref": [_measured(8, 1.27)]}, "ref")  # no rates to run it with
    assert math.isnan(unknown["chain_co_rotating"].iloc[0])


@pytest.mark.parametrize("entry_step, took_ccw", [(0.05, 1), (-0.05, 0)])
def test_entries_are_counted_with_the_sense_taken_and_the_ring_majority(entry_step, took_ccw):
    times = np.arange(0.0, 2.5, 0.5)
    n = len(times)
    # robots 0 and 1 go counter-clockwise on one wall; robot 2 comes from the middle
    entering = [(0.0, 0.0), (0.0, 0.0),
                *_along_wall([-0.5 + entry_step * i for i in range(n - 2)])]
    tracks = {0: _along_wall([0.0 + 0.05 * i for i in range(n)]),
              1: _along_wall([0.3 + 0.05 * i for i in range(n)]), 2: entering}
    poses = _poses(times, {r: (xy, ["SEARCH_FOR_PIECE"] * n, ["0"] * n)
                           for r, xy in tracks.items()})
    got = wr.run_counts(poses, _events([]), report_plan(), R)
    assert (got.entries_after_ccw, got.ccw_after_ccw) == (1, took_ccw)
    assert got.entries_after_cw == got.entries_after_none == 0


def test_plot_wall_round_writes_a_png(tmp_path):
    rates = dict(ccw=70, cw=30, leaves_quiet=10, ring_quiet_s=100, reversals_opposed=1,
                 ring_opposed_s=10, reversals_unopposed=1, ring_unopposed_s=100,
                 swarm_same_way=6, swarm_ring_pairs=10, exposure_ring_interior=100,
                 meetings_ring_interior=3, geometric_rate=0.05)
    runs = {"a": [_measured(8, 1.27, **rates)], "b": [_measured(16, 1.8, **rates)]}
    table = pd.concat([wr.population_table(k, v, bootstrap=20) for k, v in runs.items()])
    order = wr.order_table(runs, "a")
    path = wr.plot_wall_round(table, order, {"a": "planned", "b": "stochastic"},
                              tmp_path / "wall_round.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_ring_order_chain_with_a_flow_that_entering_robots_join():
    plain = wr.ring_order_chain(6, 0.2, 0.3, 0.6, 0.01, 0.02)
    same = wr.ring_order_chain(6, 0.2, 0.3, 0.6, 0.01, 0.02, follow=(0.6, 0.6))
    assert same == pytest.approx(plain)  # joining with no preference is the plain chain
    joined, _ = wr.ring_order_chain(6, 0.2, 0.3, 0.6, 0.01, 0.02, follow=(0.9, 0.1))
    assert joined > plain[0] + 0.1
