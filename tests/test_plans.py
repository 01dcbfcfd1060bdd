"""Any valid plan runs in the robot simulation; infeasible plans are refused in one line."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

from abm.errors import ScenarioError
from abm.results import run_scenario
from abm.scenario import Scenario
from experiments import plans_dir
from experiments.plan_checks import check_run, population
from reactions.plan import load_plan, report_plan

REPORT_32 = {
    ("FREE", "CLAIMED"), ("CLAIMED", "FREE"), ("CLAIMED", "ROTATING"), ("ROTATING", "CARRIED"),
    ("CARRIED", "NULL_STATE"), ("CARRIED", "PIECE_5"), ("CARRIED", "PIECE_6"),
    ("CARRIED", "PIECE_8"), ("PIECE_5", "PIECE_7"), ("PIECE_6", "PIECE_7"),
    ("PIECE_7", "PIECE_8"),
}  # fmt: skip
"""The transitions of report 3.2 that a completed puzzle needs (ROTATING -> FREE and
CARRIED -> FREE are error checks that a smooth run may not hit)."""


def _run(plan, seed, strategy="planned", duration_s=900.0):
    robots, pieces = population(plan, strategy)
    sc = Scenario(robots=robots, pieces=pieces, plan=plan,
                  strategy=strategy, seed=seed, duration_s=duration_s)  # fmt: skip
    return run_scenario(sc, None, plot=False)


def test_report_scenario_fires_every_rule_of_section_3_2():
    s = _run(report_plan(), seed=1)
    assert s["completed"] == 1
    ev = s["events_table"]
    pieces = ev[ev["kind"] == "piece_state"]
    seen = set(zip(pieces["from_state"], pieces["to_state"], strict=True))
    assert REPORT_32 - {("CLAIMED", "FREE")} <= seen
    bonds = ev[ev["kind"] == "bond"]
    assert list(bonds["reactants"] + "->" + bonds["product"].astype(str)) == [
        "1+2->5", "3+4->6", "5+6->7", "7+2->8"]  # fmt: skip
    assert check_run(report_plan(), s) == []


@pytest.mark.parametrize("name,seed", [("chain3", 0), ("twins", 0), ("ell", 0)])
def test_shipped_plan_completes_in_the_robot_simulation(name, seed):
    plan = load_plan(plans_dir() / f"{name}.toml")
    s = _run(plan, seed)
    assert s["completed"] == s["possible"] == 1
    assert check_run(plan, s) == []


def test_two_final_products_from_shared_base_types():
    plan = load_plan(plans_dir() / "two_products.toml")
    s = _run(plan, seed=1)
    assert s["possible"] == 2 and s["completed"] == 2
    assert check_run(plan, s) == []


@pytest.mark.parametrize("name", ["chain3", "twins"])
def test_stochastic_strategy_bonds_with_other_plans(name):
    plan = load_plan(plans_dir() / f"{name}.toml")
    s = _run(plan, seed=0, strategy="stochastic", duration_s=300.0)
    ev = s["events_table"]
    assert (ev["kind"] == "bond").any()
    assert check_run(plan, s) == []


INFEASIBLE = {
    "ahead": ('["a", "b", "c", "d"]', '["a + b -> ab", "ab + c -> abc", "abc + d -> abcd"]',
              '"abcd" = ["d c", "a b"]', "lies ahead of its bonding face"),
    "mismatch": ('["a", "b", "c"]', '["a + b -> ab", "ab + c -> abc"]', '"abc" = ["a c b"]',
                 "no split of the grid matches the bonds"),
    "count": ('["a", "b"]', '["a + b -> ab"]', '"ab" = ["a b b"]', "but the bonds give"),
    "twice": ('["a", "b", "c"]', '["a + b -> ab", "ab + c -> x", "ab + a -> y"]', "",
              "consumed by 2 bonds"),
}  # fmt: skip


@pytest.mark.parametrize("kind", sorted(INFEASIBLE))
def test_infeasible_plan_is_one_line_exit_2(tmp_path, kind):
    base, bonds, layout, words = INFEASIBLE[kind]
    plan = tmp_path / "plan.toml"
    plan.write_text(textwrap.dedent(f"""\
        [plan]
        base = {base}
        bonds = {bonds}
        """) + (f"[layout]\n{layout}\n" if layout else ""), encoding="utf-8")
    for args in (["plan", "--plan", str(plan)],
                 ["run", "--config", str(_scenario(tmp_path, plan)), "--out",
                  str(tmp_path / "out"), "--quiet"]):  # fmt: skip
        r = subprocess.run([sys.executable, "-m", "experiments.cli", *args],
                           capture_output=True, text=True, timeout=60)  # fmt: skip
        lines = r.stderr.strip().splitlines()
        assert r.returncode == 2, r.stderr
        assert len(lines) == 1 and words in lines[0] and "Traceback" not in r.stderr
    assert not (tmp_path / "out").exists()


def _scenario(tmp_path, plan):
    sc = tmp_path / "scenario.toml"
    sc.write_text(f'plan = "{plan.name}"\nrobots = 4\npuzzles = 1\n', encoding="utf-8")
    return sc


def test_scenario_refuses_pieces_that_make_nothing_and_lone_planned_robots():
    with pytest.raises(ScenarioError, match="make no final product"):
        Scenario(pieces={"1": 1, "2": 2, "3": 1, "4": 0})
    with pytest.raises(ScenarioError, match="can only deadlock"):
        Scenario(robots=1)


@pytest.mark.parametrize("model", ["planned", "stochastic", "robot"])
def test_crn_from_the_plan_file(tmp_path, model):
    out = tmp_path / model
    robots = ["--robots", "6"] if model == "robot" else []  # the others have no robots
    r = subprocess.run(
        [sys.executable, "-m", "experiments.cli", "crn", "ode", "--plan",
         str(plans_dir() / "ell.toml"), "--puzzles", "2", "--model", model, *robots,
         "--t-end", "600", "--points", "11", "--out", str(out)],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    import pandas as pd

    moments = pd.read_csv(out / "moments.csv")
    final = moments[moments["time_s"] == moments["time_s"].max()]
    assert "ell" in set(final["species"])
    assert float(final.loc[final["species"] == "ell", "mean"].iloc[0]) > 0.0
