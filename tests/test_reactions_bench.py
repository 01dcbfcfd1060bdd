"""The crn benchmark runs (not timed); GillesPy2 is optional."""

from __future__ import annotations

import sys

from reactions import bench


def test_bench_without_gillespy2(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "gillespy2", None)  # import fails as if not installed
    monkeypatch.setattr(bench, "REPEATS", 1)
    monkeypatch.setattr(bench, "TRAJECTORIES", 20)
    bench.main(as_json=False)
    out = capsys.readouterr().out
    assert "swarm-assembly SSA" in out and "gillespy2 not installed" in out
    assert "ODE" in out and "LNA" in out
    result = bench.run_bench(trajectories=10)
    row = result["rows"][0]
    assert row["completed"] and row["events"] == 10 * 4 * bench.PUZZLES
    assert result["ratios_ours_over"] == {}
