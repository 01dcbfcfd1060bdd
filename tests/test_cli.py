"""The command line: one-line errors with exit status 2, atomic output folders."""

import subprocess
import sys

import pytest

from experiments.cli import main
from experiments.errors import ExperimentError
from experiments.outputs import atomic_output_dir


def _one_line_error(capsys, argv):
    status = main(argv)
    err = capsys.readouterr().err
    assert status == 2
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        ([], "a command is required"),
        (["run", "--robots", "x", "--out", "o"], "integer in [1, 10000], got 'x'"),
        (["run", "--robots", "0", "--out", "o"], "--robots must be an integer in [1, 10000]"),
        (["run", "--puzzles", "-1", "--out", "o"], "--puzzles must be an integer in [0, 12500]"),
        (["run", "--duration", "0", "--out", "o"], "--duration must be a finite number in [0.032"),
        (["run", "--bond-prob", "1.5", "--out", "o"], "finite number in [0, 1]"),
        (["run"], "--out"),
        (["bench", "nothing"], "unknown bench target 'nothing'"),
        (["bench", "physics", "--sizes", "a,b"], "--sizes must be comma-separated"),
        (["nonsense"], "invalid choice"),
        (["plan", "--plan", "/no/such/plan.toml"], "'/no/such/plan.toml' does not exist"),
    ],
)
def test_bad_input_is_one_line_exit_2(capsys, tmp_path, argv, fragment):
    argv = [a if a != "o" else str(tmp_path / "o") for a in argv]
    line = _one_line_error(capsys, argv)
    assert fragment in line
    assert not (tmp_path / "o").exists()


def test_plan_command_prints_the_report_plan(capsys):
    assert main(["plan"]) == 0
    out = capsys.readouterr().out
    assert "7 + 2 -> 8" in out
    assert "finals: 8" in out


def test_console_entry_point_runs():
    done = subprocess.run(
        [sys.executable, "-m", "experiments", "plan"], capture_output=True, text=True, check=False
    )
    assert done.returncode == 0
    assert "1 + 2 -> 5" in done.stdout


def test_atomic_output_dir_success_keeps_existing_files(tmp_path):
    out = tmp_path / "res"
    out.mkdir()
    (out / "keep.txt").write_text("old")
    (out / "replace.txt").write_text("old")
    with atomic_output_dir(out) as tmp:
        (tmp / "replace.txt").write_text("new")
        (tmp / "added.txt").write_text("new")
    assert (out / "keep.txt").read_text() == "old"
    assert (out / "replace.txt").read_text() == "new"
    assert (out / "added.txt").read_text() == "new"
    assert [p.name for p in tmp_path.iterdir()] == ["res"]


def test_atomic_output_dir_failure_leaves_nothing(tmp_path):
    out = tmp_path / "res"
    with pytest.raises(RuntimeError), atomic_output_dir(out) as tmp:
        (tmp / "half.csv").write_text("x")
        raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []


def test_atomic_output_dir_rejects_a_file_target(tmp_path):
    target = tmp_path / "file"
    target.write_text("x")
    with pytest.raises(ExperimentError, match="is not a folder"), atomic_output_dir(target):
        pass
    assert target.read_text() == "x"
