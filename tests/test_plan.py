"""The assembly plan: the report's plan, TOML loading and validation."""

import pytest

from reactions.errors import PlanError
from reactions.plan import Bond, load_plan, make_plan, plan_from_dict, report_plan


def test_report_plan_species_bonds_and_composition():
    plan = report_plan()
    assert plan.base_species == ("1", "2", "3", "4")
    assert plan.species == ("1", "2", "3", "4", "5", "6", "7", "8")
    assert [b.name for b in plan.bonds] == ["1+2->5", "3+4->6", "5+6->7", "7+2->8"]
    assert plan.finals == ("8",)
    assert dict(plan.composition["7"]) == {"1": 1, "2": 1, "3": 1, "4": 1}
    assert dict(plan.composition["8"]) == {"1": 1, "2": 2, "3": 1, "4": 1}
    assert plan.size("8") == 5


def test_lookup_helpers():
    plan = report_plan()
    assert plan.bond_for("2", "7") == Bond(("7", "2"), "8")
    assert plan.bond_for("2", "3") is None
    assert plan.bond_producing("6").reactants == ("3", "4")
    assert plan.bond_producing("1") is None
    assert plan.bond_named("5 + 6 -> 7").product == "7"
    with pytest.raises(PlanError, match="unknown bond"):
        plan.bond_named("1+3->9")


def test_puzzles_worth_and_max_products():
    plan = report_plan()
    assert plan.puzzles_worth(3) == {"1": 3, "2": 6, "3": 3, "4": 3}
    assert plan.max_products(plan.puzzles_worth(3)) == 3
    assert plan.max_products({"1": 5, "2": 3, "3": 5, "4": 5}) == 1
    with pytest.raises(PlanError, match="unknown base species"):
        plan.max_products({"9": 1})


def test_two_final_products():
    plan = make_plan(["a", "b", "c"], ["a + b -> ab", "ab + c -> P", "b + c -> bc", "bc + b -> Q"])
    assert plan.finals == ("P", "Q")
    # 2 a, 4 b, 2 c: P uses a,b,c; Q uses 2b, c -> best is 1 P + 1 Q or 2 P
    assert plan.max_products({"a": 2, "b": 4, "c": 2}) == 2
    assert plan.max_products({"a": 0, "b": 4, "c": 2}) == 2


@pytest.mark.parametrize(
    ("base", "bonds", "message"),
    [
        (["1", "2"], ["1 + 3 -> 5"], "unknown species '3'"),
        (["1", "2"], ["1 + 2 -> 5", "5 + 6 -> 6"], "cycle"),
        (["1", "2"], ["1 -> 2"], "malformed bond"),
        (["1", "2"], ["1 + 2 -> 2"], "is a base species"),
        (["1", "2"], ["1 + 2 -> 5", "2 + 2 -> 5"], "produced by two bonds"),
        ([], ["1 + 2 -> 5"], "no base species"),
        (["1", "2"], [], "no bonds"),
        (["1", "1"], ["1 + 1 -> 5"], "duplicate base"),
    ],
)
def test_invalid_plans_name_the_problem(base, bonds, message):
    with pytest.raises(PlanError, match=message):
        make_plan(base, bonds)


def test_composition_must_add_up():
    with pytest.raises(PlanError, match="does not add up"):
        make_plan(["1", "2"], ["1 + 2 -> 5"], {"5": {"1": 2, "2": 1}})
    plan = make_plan(["1", "2"], ["1 + 2 -> 5"], {"5": {"1": 1, "2": 1}})
    assert plan.finals == ("5",)


def test_load_plan_from_toml(tmp_path):
    path = tmp_path / "plan.toml"
    path.write_text(
        '[plan]\nbase = ["1", "2", "3", "4"]\n'
        'bonds = ["1 + 2 -> 5", "3 + 4 -> 6", "5 + 6 -> 7", "7 + 2 -> 8"]\n'
        '[composition]\n"8" = { "1" = 1, "2" = 2, "3" = 1, "4" = 1 }\n'
        '[layout]\n"8" = ["1 2 3 4", ". 2 . ."]\n'
    )
    assert load_plan(path) == report_plan()
    round_trip = plan_from_dict(report_plan().to_dict())
    assert round_trip == report_plan()


def test_load_plan_errors(tmp_path):
    with pytest.raises(PlanError, match="cannot read"):
        load_plan(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[plan\n")
    with pytest.raises(PlanError, match="not valid TOML"):
        load_plan(bad)
    with pytest.raises(PlanError, match="unknown plan keys"):
        plan_from_dict({"plan": {"base": ["1"], "bonds": []}, "extra": 1})
    with pytest.raises(PlanError, match="needs 'bonds'"):
        plan_from_dict({"plan": {"base": ["1"]}})


def test_per_bond_values():
    from reactions.plan import per_bond

    plan = report_plan()
    assert per_bond(plan, 0.5, "p") == dict.fromkeys([b.name for b in plan.bonds], 0.5)
    table = {"1 + 2 -> 5": 1, "3+4->6": 2, "5+6->7": 3, "7+2->8": 4}
    assert list(per_bond(plan, table, "p").values()) == [1.0, 2.0, 3.0, 4.0]
    with pytest.raises(PlanError, match="no value for bonds"):
        per_bond(plan, {"1+2->5": 1}, "p")
    with pytest.raises(PlanError, match="p: unknown bond"):
        per_bond(plan, {**table, "1+3->9": 1}, "p")
    with pytest.raises(PlanError, match="is invalid; valid: a number"):
        per_bond(plan, "x", "p")
    with pytest.raises(PlanError, match=r"p\['1\+2->5'\]='x' is invalid"):
        per_bond(plan, {**table, "1+2->5": "x"}, "p")


@pytest.mark.parametrize("stated", ['{ a = "x", b = 1 }', "3", "{ a = 1.5, b = 1 }",
                                    "{ a = -1, b = 1 }", "{ a = true, b = 1 }"])
def test_a_composition_of_the_wrong_type_is_a_plan_error(tmp_path, stated):
    path = tmp_path / "plan.toml"
    path.write_text('[plan]\nbase = ["a", "b"]\nbonds = ["a + b -> ab"]\n'
                    f"[composition]\nab = {stated}\n")
    with pytest.raises(PlanError, match=r"composition of 'ab'.*valid"):
        load_plan(path)
