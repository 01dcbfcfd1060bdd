"""The crn command: files, determinism, validation (also through the CLI)."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from reactions.builders import planned_network
from reactions.commands import run_crn
from reactions.errors import ReactionsError
from reactions.network import network_to_toml
from reactions.plan import report_plan


@pytest.fixture
def net_file(tmp_path):
    path = tmp_path / "plan.toml"
    path.write_text(network_to_toml(planned_network(report_plan(), 5, 0.01)))
    return path


@pytest.mark.parametrize("method", ["ode", "ssa", "lna"])
def test_outputs(method, net_file, tmp_path):
    out = tmp_path / method
    out.mkdir()
    summary = run_crn(method, net_file, 40.0, 11, 30, 1, out)
    df = pd.read_csv(out / "moments.csv")
    assert list(df.columns) == ["time_s", "species", "mean", "sd"]
    assert len(df) == 11 * 8
    times = np.sort(df["time_s"].unique())
    np.testing.assert_allclose(times, np.linspace(0, 40, 11))
    assert set(df["species"].astype(str)) == {str(i) for i in range(1, 9)}
    assert df.groupby("time_s").size().eq(8).all()
    if method == "ode":
        assert (df["sd"] == 0).all()
    else:
        assert (df["sd"] > 0).any()
    on_disk = json.loads((out / "summary.json").read_text())
    assert on_disk["method"] == method and on_disk["points"] == 11
    assert summary["final_mean"] == on_disk["final_mean"]
    png = (out / f"{method}.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 5000


def test_same_seed_same_bytes_other_seed_differs(net_file, tmp_path):
    outs = []
    for name, seed in (("a", 3), ("b", 3), ("c", 4)):
        out = tmp_path / name
        out.mkdir()
        run_crn("ssa", net_file, 40.0, 21, 50, seed, out)
        outs.append((out / "moments.csv").read_bytes())
    assert outs[0] == outs[1]
    assert outs[0] != outs[2]


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (("euler", None, 10.0, 5, 5, 0), "unknown method 'euler'"),
        (("ssa", None, 0.0, 5, 5, 0), "t_end"),
        (("ssa", None, -3.0, 5, 5, 0), "t_end"),
        (("ssa", None, float("nan"), 5, 5, 0), "t_end"),
        (("ode", None, 10.0, 0, 5, 0), "points"),
        (("ssa", None, 10.0, 5, 0, 0), "trajectories"),
        (("ssa", None, 10.0, 5, 5, -2), "seed"),
    ],
)
def test_validation(args, match, net_file, tmp_path):
    method, _, t_end, points, traj, seed = args
    out = tmp_path / "o"
    out.mkdir()
    with pytest.raises(ReactionsError, match=match) as err:
        run_crn(method, net_file, t_end, points, traj, seed, out)
    assert "\n" not in str(err.value)
    assert list(out.iterdir()) == []


@pytest.mark.parametrize(
    ("text", "match"),
    [
        (None, "not found"),
        ("[[reactions]\n", "not valid TOML"),
        ('[initial]\nA = -4\n[[reactions]]\nequation = "A -> B"\nrate = 1.0\n', "-4"),
        ('[[reactions]]\nequation = "A + Q ->"\nrate = 1.0\n', "empty side"),
        ('[[reactions]]\nequation = "A -> B"\nrate = -1.0\n', "rate"),
        (
            '[initial]\nZ = 1\n[[reactions]]\nequation = "A -> B"\nrate = 1.0\n',
            "unknown species 'Z'",
        ),
    ],
)
def test_bad_network_files(text, match, tmp_path):
    path = tmp_path / "net.toml"
    if text is not None:
        path.write_text(text)
    out = tmp_path / "o"
    out.mkdir()
    with pytest.raises(ReactionsError, match=match):
        run_crn("ode", path, 10.0, 5, 1, 0, out)
    assert list(out.iterdir()) == []


def test_cli_errors_are_one_line_and_leave_nothing(net_file, tmp_path, capsys):
    cli = pytest.importorskip("experiments.cli")
    out = tmp_path / "never"
    for argv in (
        ["crn", "ssa", "--network", str(tmp_path / "missing.toml"), "--t-end", "5",
         "--points", "3", "--out", str(out)],
        ["crn", "magic", "--network", str(net_file), "--t-end", "5", "--points", "3",
         "--out", str(out)],
        ["crn", "ssa", "--network", str(net_file), "--t-end", "-1", "--points", "3",
         "--out", str(out)],
    ):  # fmt: skip
        assert cli.main(argv) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err
        assert not out.exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".never")] == []
    ok = tmp_path / "ok"
    assert cli.main(["crn", "ssa", "--network", str(net_file), "--t-end", "5", "--points", "3",
                     "--trajectories", "10", "--out", str(ok)]) == 0  # fmt: skip
    assert (ok / "moments.csv").exists() and (ok / "ssa.png").exists()
