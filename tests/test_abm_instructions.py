"""The valgrind instruction count: parsing, the arithmetic of a step, the front door's errors."""

import os
import shutil
import stat
from pathlib import Path

import pytest

from abm import instructions

ROOT = Path(__file__).resolve().parents[1]

FAKE_VALGRIND = """#!/bin/sh
# stands in for valgrind: checks the environment, prints a count of 1,000,000 + 7 a step
[ "$PYTHONHASHSEED" = "0" ] && [ "$OPENBLAS_NUM_THREADS" = "1" ] || exit 3
[ -f "$PYTHONPATH/abm/profiling.py" ] || exit 4
steps=0
while [ $# -gt 0 ]; do
  if [ "$1" = "--steps" ]; then steps=$2; fi
  shift
done
echo "$PWD" >> "$FAKE_LOG"
echo "==1== I   refs:      $((1000000 + 7 * steps))" >&2
"""


@pytest.fixture
def fake_valgrind(tmp_path, monkeypatch):
    exe = tmp_path / "bin" / "valgrind"
    exe.parent.mkdir()
    exe.write_text(FAKE_VALGRIND)
    exe.chmod(exe.stat().st_mode | stat.S_IEXEC)
    log = tmp_path / "calls.txt"
    monkeypatch.setenv("PATH", f"{exe.parent}{os.pathsep}{os.environ['PATH']}")
    monkeypatch.setenv("FAKE_LOG", str(log))
    return log


def test_parse_refs_reads_cachegrinds_total():
    out = "==12== Cachegrind, a cache profiler\n==12== \n==12== I   refs:      12,995,148,296\n"
    assert instructions.parse_refs(out) == 12_995_148_296
    with pytest.raises(ValueError, match="no instruction total"):
        instructions.parse_refs("Traceback (most recent call last): ...")


def test_a_step_is_the_difference_over_the_steps_and_the_first_run_is_not_counted(fake_valgrind):
    assert instructions.per_step(ROOT, robots=4, steps=10, warmup=1) == 7.0
    assert len(fake_valgrind.read_text().splitlines()) == 3  # the priming run, then two counted
    assert instructions.per_step(ROOT, robots=4, steps=10, warmup=1, prime=False) == 7.0
    assert len(fake_valgrind.read_text().splitlines()) == 5


def test_against_another_checkout_prints_both_and_their_ratio(fake_valgrind, capsys):
    assert instructions.main(["--steps", "10", "--warmup", "1", "--against", str(ROOT)]) == 0
    out = capsys.readouterr().out
    assert out.count("7 instructions a step") == 2 and "this / against: 1.0000" in out


def test_the_count_fixes_hashing_and_blas_threads(fake_valgrind, monkeypatch, capsys):
    monkeypatch.setenv("PYTHONHASHSEED", "1")  # the fake valgrind exits 3 unless it is 0
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "2")
    assert instructions.main(["--steps", "10", "--no-prime"]) == 0
    assert "7 instructions a step" in capsys.readouterr().out


def test_a_failed_run_is_an_error_naming_the_checkout(fake_valgrind, capsys):
    with pytest.raises(RuntimeError, match="the counted run failed in"):
        instructions.count(ROOT / "tests", robots=4, steps=1, warmup=0)  # no abm/ there
    assert instructions.main(["--steps", "10", "--no-prime", "--against", str(ROOT)]) == 0


def test_bad_input_is_a_one_line_error(monkeypatch, tmp_path, capsys):
    assert instructions.main(["--steps", "0"]) == 2
    err = capsys.readouterr().err
    assert "--steps must be >= 1 (got 4, 0)" in err and len(err.strip().splitlines()) == 1
    assert instructions.main(["--against", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "is not a checkout of this project" in err and len(err.strip().splitlines()) == 1
    monkeypatch.setattr(shutil, "which", lambda name: None)
    assert instructions.main([]) == 2
    err = capsys.readouterr().err
    assert "valgrind is not on the path" in err and len(err.strip().splitlines()) == 1


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind not installed")
def test_a_real_count_of_the_report():
    n = instructions.per_step(ROOT, robots=4, steps=20, warmup=5, prime=False)
    assert 1e5 < n < 1e8
