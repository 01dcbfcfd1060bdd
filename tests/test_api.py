"""The Python front door: abm.run / RunResult, scenario.toml, the README example, the CLI's help."""

import argparse
import json
import re
import tomllib
from pathlib import Path

import pandas as pd
import pytest

import abm
from abm import STRATEGIES, Faults, Scenario, read_events, run
from abm.errors import AbmError, ScenarioError
from abm.outputs.recorder import EVENT_COLUMNS, EVENT_DTYPES, POSE_COLUMNS
from abm.results import DATA_FILES, MACHINE_KEYS, RUN_FILES
from experiments.cli import build_parser, main

ROOT = Path(__file__).resolve().parent.parent
SHORT = Scenario(duration_s=6.0, seed=2, faults=Faults(packet_loss=0.05))


@pytest.fixture(scope="module")
def api_run():
    return run(SHORT)


def _summary_without_clock(path: Path) -> dict:
    data = json.loads(path.read_text())
    for key in MACHINE_KEYS:
        data.pop(key)
    return data


def test_exports():
    assert STRATEGIES == ("planned", "stochastic")
    assert {"Scenario", "Faults", "run", "RunResult", "STRATEGIES", "read_events"} <= set(
        abm.__all__
    )
    with pytest.raises(AttributeError):
        abm.no_such_name  # noqa: B018


def test_scenario_takes_every_toml_key():
    assert dict(Scenario(puzzles=2).pieces) == {"1": 2, "2": 4, "3": 2, "4": 2}
    assert Scenario(faults={"packet_loss": 0.1}).faults == Faults(packet_loss=0.1)
    bonds = ["1 + 2 -> 5", "3 + 4 -> 6", "5 + 6 -> 7", "7 + 2 -> 8"]
    layout = {"8": ["1 2 3 4", ". 2 . ."]}
    inline = Scenario(plan={"base": ["1", "2", "3", "4"], "bonds": bonds, "layout": layout})
    assert inline == Scenario()
    assert Scenario(plan={"base": ["1", "2", "3", "4"], "bonds": bonds}) != Scenario()
    assert Scenario(puzzles=1).replace(puzzles=3).n_pieces == 15
    with pytest.raises(ScenarioError, match="not both"):
        Scenario(puzzles=1, pieces={"1": 1})
    with pytest.raises(ScenarioError, match="unknown \\[faults\\] keys"):
        Scenario(faults={"laser": 1.0})


def test_to_toml_is_fully_resolved_and_round_trips(tmp_path):
    sc = Scenario(
        robots=5, puzzles=2, strategy="stochastic", bond_prob={"1+2->5": 0.2, "3+4->6": 0.3,
        "5+6->7": 0.4, "7+2->8": 1.0}, faults=Faults(breakdown_rate=1e-3), seed=7,
    )  # fmt: skip
    text = sc.to_toml()
    data = tomllib.loads(text)
    assert set(data) == {f for f in abm.scenario.SCENARIO_FIELDS}
    assert set(data["faults"]) == abm.scenario.FAULT_KEYS
    assert data["plan"]["bonds"] == ["1 + 2 -> 5", "3 + 4 -> 6", "5 + 6 -> 7", "7 + 2 -> 8"]
    assert data["arena_radius"] == sc.resolved_arena_radius()
    path = tmp_path / "scenario.toml"
    path.write_text(text)
    again = Scenario.from_toml(path)
    assert again == sc.replace(arena_radius=sc.resolved_arena_radius())
    assert again.to_toml() == text


def test_plan_with_a_layout_round_trips_inline(tmp_path):
    sc = Scenario(plan=ROOT / "experiments" / "plans" / "ell.toml", robots=3)
    path = tmp_path / "scenario.toml"
    path.write_text(sc.to_toml())
    data = tomllib.loads(path.read_text())
    assert "layout" in data["plan"] and data["plan"]["base"] == list(sc.plan.base_species)
    again = Scenario.from_toml(path)
    assert again.plan == sc.plan and again.to_toml() == sc.to_toml()


def test_run_result_tables(api_run):
    r = api_run
    assert r.summary["scenario"] == SHORT.to_dict()
    assert list(r.species.columns) == ["time_s", "species", "count"]
    assert r.species["count"].dtype == "int64" and r.species["time_s"].dtype == "float64"
    assert tuple(r.events.columns) == EVENT_COLUMNS
    assert {c: str(t) for c, t in r.events.dtypes.items()} == {
        c: str(pd.Series([], dtype=t).dtype) for c, t in EVENT_DTYPES.items()
    }
    assert tuple(r.poses.columns) == POSE_COLUMNS
    fig = r.plot()
    assert len(fig.axes) == 2


def test_events_one_meaning_per_column(api_run, tmp_path):
    ev = api_run.events
    locks = ev[ev.kind.isin(["lock", "unlock"])]
    assert len(locks) > 0 and set(locks.magnet) <= {"bar", "side"}
    bar = locks[locks.magnet == "bar"]
    assert bar.robot.notna().all() and bar.piece.notna().all() and bar.other_piece.isna().all()
    assert (bar.reactants == "").all() and (bar["product"] == "").all()
    states = ev[ev.kind == "robot_state"]
    assert states.robot.notna().all() and states.piece.isna().all()
    assert (states.from_state != "").all() and (states.to_state != "").all()
    faults = ev[ev.kind == "fault"]
    assert faults.detail.iloc[0] == "packet_loss:0.05"
    assert faults.detail.iloc[1:].str.match(r"^packets_lost:\d+$").all() and len(faults) > 1
    # files read back with the same dtypes, CSV and Parquet alike
    api_run.write(tmp_path, plot=False)
    pd.testing.assert_frame_equal(read_events(tmp_path / "events.csv"), ev)
    pd.testing.assert_frame_equal(read_events(tmp_path / "events.parquet"), ev)
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "events.parquet"), ev)
    plain = pd.read_csv(tmp_path / "events.csv")
    assert plain.robot.dtype.kind in "iuf"  # numbers, never strings like "bar"


def test_api_and_command_line_write_the_same_bytes(api_run, tmp_path):
    api = api_run.write(tmp_path / "api", animate=True)
    cli = tmp_path / "cli"
    argv = ["run", "--config", str(api / "scenario.toml"), "--animate", "--quiet",
            "--out", str(cli)]  # fmt: skip
    assert main(argv) == 0
    names = sorted(p.name for p in api.iterdir())
    assert names == sorted([*RUN_FILES, "yield.png", "run.gif"])
    assert sorted(p.name for p in cli.iterdir()) == names
    for name in names:
        if name != "summary.json":
            assert (api / name).read_bytes() == (cli / name).read_bytes(), name
    assert _summary_without_clock(api / "summary.json") == _summary_without_clock(
        cli / "summary.json"
    )


def test_scenario_toml_repeats_a_command_line_run(tmp_path):
    """run --config DIR/scenario.toml reproduces DIR's data files byte for byte."""
    first, second = tmp_path / "first", tmp_path / "second"
    base = ["--quiet", "--no-plot"]
    assert main(["run", "--strategy", "stochastic", "--robots", "3", "--puzzles", "1",
                 "--duration", "4", "--seed", "5", "--bond-prob", "0.9", *base,
                 "--out", str(first)]) == 0  # fmt: skip
    assert main(["run", "--config", str(first / "scenario.toml"), *base,
                 "--out", str(second)]) == 0  # fmt: skip
    for name in DATA_FILES:
        assert (first / name).read_bytes() == (second / name).read_bytes(), name
    settings = tomllib.loads((first / "scenario.toml").read_text())
    assert json.loads((first / "summary.json").read_text())["scenario"] == settings
    assert settings["robots"] == 3 and settings["bond_prob"] == 0.9


def test_animate_needs_frames(tmp_path):
    r = run(Scenario(duration_s=0.1), frames=False)
    with pytest.raises(AbmError, match="frames"):
        r.animate(tmp_path / "run.gif")


def test_readme_python_example_runs(tmp_path, monkeypatch, capsys):
    text = (ROOT / "README.md").read_text()
    section = text.split("## From Python", 1)[1]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    assert len(code.strip().splitlines()) == 5
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "README.md", "exec"), {})
    assert sorted(p.name for p in (tmp_path / "results/python").iterdir()) == sorted(
        [*RUN_FILES, "yield.png"]
    )
    assert capsys.readouterr().out.strip()


def test_example_scenarios_load_and_run():
    examples = abm.example_scenarios()
    assert {"report", "stochastic", "faults", "crowd", "chain3_plan"} <= set(examples)
    assert Scenario.from_toml(examples["report"]) == Scenario()
    for path in examples.values():
        sc = Scenario.from_toml(path).replace(duration_s=1.0)
        assert run(sc, frames=False).summary["sim_time_s"] == pytest.approx(0.992)


def _actions(parser: argparse.ArgumentParser, prefix: str = ""):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _actions(sub, f"{prefix}{name} ")
        elif not isinstance(action, argparse._HelpAction):
            yield prefix, action


def test_every_option_has_help_with_its_default():
    seen = 0
    for where, action in _actions(build_parser()):
        seen += 1
        label = f"{where}{action.option_strings or action.dest}"
        assert action.help, label
        assert "default" in action.help or "required" in action.help, label
    assert seen > 25
