"""Identity runs: the same seeded runs give the same digests; a changed file is named."""

import subprocess
import sys

import pytest

import abm.identity as identity
from abm.identity import compare, digests, main, read_digest, run_all, scenario

SHORT = {
    "report": ({"seed": 1, "duration_s": 6.0}, 1.0),
    "stochastic_faults": (
        {"strategy": "stochastic", "robots": 6, "puzzles": 2, "duration_s": 6.0, "seed": 7,
         "faults": identity.ALL_FAULTS},
        2.0,
    ),
}  # fmt: skip


@pytest.fixture
def short_runs(monkeypatch):
    monkeypatch.setattr(identity, "RUNS", SHORT)


def test_every_identity_scenario_is_valid():
    for name in identity.RUNS:
        sc = scenario(name)
        assert sc.seed == identity.RUNS[name][0]["seed"]
    assert scenario("stochastic16_faults").faults.ir_noise is True


def test_same_runs_same_digests_and_a_changed_file_is_named(short_runs, tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    run_all(a)
    run_all(b, workers=2)
    assert read_digest(a) == read_digest(b) == digests(a)
    keys = set(read_digest(a))
    assert "report/events.csv" in keys and "stochastic_faults/poses.csv" in keys
    assert "report/summary.json (less wall clock)" in keys
    assert compare(a, b) == []
    assert main(["compare", str(a), str(b)]) == 0
    species = b / "report" / "species.csv"
    species.write_text(species.read_text() + "\n")
    (b / "digest.txt").write_text(
        "\n".join(f"{m}  {k}" for k, m in digests(b).items()) + "\n", encoding="utf-8"
    )
    assert compare(a, b) == ["report/species.csv"]
    assert main(["compare", str(a), str(b)]) == 1


def test_bad_arguments_one_line_exit_2(tmp_path):
    bad = (["compare", str(tmp_path), str(tmp_path)], ["run", str(tmp_path), "--workers", "0"])
    for args in bad:
        proc = subprocess.run(
            [sys.executable, "-m", "abm.identity", *args], capture_output=True, text=True
        )
        assert proc.returncode == 2, proc.stderr
        assert "Traceback" not in proc.stderr
        assert "valid:" in proc.stderr.strip().splitlines()[-1]
    assert not (tmp_path / "digest.txt").exists()
