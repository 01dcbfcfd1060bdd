"""The full-simulation benchmark's rows: columns present, consistent, scaling column."""

import pytest

from abm import bench
from abm.scenario import Scenario


def test_pieces_for_keeps_the_puzzle_proportions():
    assert bench.pieces_for(4) == {"1": 1, "2": 2, "3": 1, "4": 1}
    counts = bench.pieces_for(1000)
    assert sum(counts.values()) == 1250
    assert counts["2"] == 2 * counts["1"] == 2 * counts["3"] == 2 * counts["4"]


def test_measure_gives_a_consistent_row():
    row = bench.measure(Scenario(), steps=20, blocks=2, warmup=2)
    assert row["n"] == 4 and row["pieces"] == 5 and row["steps"] == 20
    assert row["ms_per_step"] > 0 and row["bare_ms_per_step"] > 0
    assert row["abm_ms_per_step"] == pytest.approx(
        row["ms_per_step"] - row["physics_ms_per_step"], abs=1e-3
    )
    assert row["abm_us_per_robot_step"] == pytest.approx(1e3 * row["abm_ms_per_step"] / 4, rel=1e-2)
    assert 0.0 < row["physics_share"] < 1.0
    assert row["peak_rss_mb"] > 0
    # Bullet's own time is inside the physics backend's, and bounds the real-time factor
    assert 0.0 < row["bullet_ms_per_step"] < row["physics_ms_per_step"]
    assert row["rtf_ceiling"] == pytest.approx(32.0 / row["bullet_ms_per_step"], rel=1e-2)
    assert row["rtf_ceiling"] > row["rtf"]


def test_bullet_meter_counts_only_while_on_and_restores_stepsimulation():
    import pybullet as p

    original = p.stepSimulation
    meter = bench._BulletMeter()
    c = p.connect(p.DIRECT)
    try:
        p.stepSimulation(physicsClientId=c)
        assert meter.total == 0.0
        with meter.on():
            assert p.stepSimulation is not original
            for _ in range(50):
                p.stepSimulation(physicsClientId=c)
        assert p.stepSimulation is original
        counted = meter.total
        assert counted > 0.0
        p.stepSimulation(physicsClientId=c)
        assert meter.total == counted
        with pytest.raises(RuntimeError), meter.on():
            raise RuntimeError("a failing timed block")
        assert p.stepSimulation is original
    finally:
        p.disconnect(c)


def test_scaling_column_is_relative_to_the_n1000_row():
    rows = [
        {"scenario": "report", "abm_us_per_robot_step": 50.0},
        {"scenario": "N=1000", "abm_us_per_robot_step": 20.0},
        {"scenario": "N=10000", "abm_us_per_robot_step": 30.0},
    ]
    bench.add_scaling(rows)
    assert [r["abm_cost_vs_n1000"] for r in rows] == [2.5, 1.0, 1.5]
    alone = [{"scenario": "report", "abm_us_per_robot_step": 50.0}]
    bench.add_scaling(alone)
    assert "abm_cost_vs_n1000" not in alone[0]
