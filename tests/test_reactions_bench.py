"""The crn benchmark runs (not timed); GillesPy2 is optional."""

from __future__ import annotations

import sys

import pytest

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


def test_bench_reports_a_failed_gillespy2_cpp_build_in_one_line(monkeypatch, capsys):
    gillespy2 = pytest.importorskip(
        "gillespy2", reason="GillesPy2 not installed (pip install 'swarm-assembly[bench]')"
    )
    from gillespy2.core.gillespyError import BuildError

    def no_build(*_args, **_kwargs):  # what GillesPy2 raises when SCons or g++ is missing
        raise BuildError(
            "Error encountered during execution of Makefile target: 'ssa'.\n"
            "Return code: 1- stdout: \n- stderr: python3: No module named SCons\n\n- make_cmd: ..."
        )

    monkeypatch.setattr(gillespy2, "SSACSolver", no_build)
    monkeypatch.setattr(bench, "REPEATS", 1)
    monkeypatch.setattr(bench, "TRAJECTORIES", 10)
    monkeypatch.setattr(bench, "NUMPY_TRAJECTORIES", 5)
    bench.main(as_json=False)
    out = capsys.readouterr().out
    lines = [ln for ln in out.splitlines() if "C++" in ln]
    assert lines == [
        "GillesPy2's C++ solver could not be built (BuildError: python3: No module named "
        "SCons); its row is left out (it needs g++ and SCons on PATH)"
    ]
    assert "GillesPy2 NumPySSASolver" in out and "Traceback" not in out
