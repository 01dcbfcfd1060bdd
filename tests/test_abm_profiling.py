"""The profiling workload runs, and the py-spy summary keeps only the timed stretch."""

from abm import profiling


def test_workload_runs_and_reports_a_step_cost():
    assert profiling.run(robots=4, steps=5, warmup=2) > 0


def test_top_counts_own_and_total_time_of_timed_samples(tmp_path):
    raw = tmp_path / "prof.txt"
    raw.write_text(
        "<module> (x.py:1);_timed (abm/profiling.py:30);step (abm/a.py:5);f (abm/b.py:9) 6\n"
        "<module> (x.py:1);_timed (abm/profiling.py:30);step (abm/a.py:7) 2\n"
        "<module> (x.py:1);run (abm/profiling.py:50);step (abm/a.py:5) 100\n"
    )
    rows = {name: (own, total) for name, own, total in profiling.top(str(raw))}
    assert rows["f (abm/b.py)"] == (0.75, 0.75)
    assert rows["step (abm/a.py)"] == (0.25, 1.0)
    assert profiling.main(["top", str(raw)]) == 0


def test_top_without_timed_samples_is_an_error(tmp_path, capsys):
    raw = tmp_path / "prof.txt"
    raw.write_text("<module> (x.py:1);step (abm/a.py:5) 3\n")
    assert profiling.top(str(raw)) == []
    assert profiling.main(["top", str(raw)]) == 2
    assert "no samples" in capsys.readouterr().err


def test_zero_steps_is_the_warm_up_only_and_bad_counts_are_one_line_errors(capsys):
    assert profiling.run(robots=4, steps=0, warmup=2) == 0.0
    assert profiling.main(["run", "--robots", "4", "--steps", "0", "--warmup", "1"]) == 0
    assert "no step timed" in capsys.readouterr().out
    assert profiling.main(["run", "--steps", "-1"]) == 2
    err = capsys.readouterr().err
    assert "--steps >= 0 (got -1)" in err and len(err.strip().splitlines()) == 1


def test_functions_times_the_chosen_functions_and_puts_them_back(capsys):
    import pybullet

    original = pybullet.stepSimulation
    rows = {name: (ms, n) for name, ms, n in profiling.functions(robots=4, steps=20, warmup=5)}
    assert rows["pybullet.stepSimulation"][1] == 1.0  # one Bullet step a control step
    assert rows["world._refresh_poses"][1] == 1.0 and rows["world._refresh_poses"][0] > 0
    assert pybullet.stepSimulation is original
    assert profiling.main(["functions", "--steps", "5", "--warmup", "1"]) == 0
    assert "`body.robot_sensors`" in capsys.readouterr().out
    assert profiling.main(["functions", "--steps", "0"]) == 2
