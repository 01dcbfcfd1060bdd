"""The puzzle object: faces, keepers, turns and offsets derived from a plan's layout."""

from __future__ import annotations

import math

import pytest

from experiments import plans_dir
from physics.puzzle import Puzzle, PuzzleError, report_puzzle, snap_pose
from reactions.plan import load_plan, make_plan


def test_report_puzzle_keeps_the_reports_roles_and_turns():
    pz = report_puzzle()
    keepers = {n: (g.bond.reactants[g.keeper] if g.keeper is not None else None)
               for n, g in pz.bonds.items()}  # fmt: skip
    assert keepers == {"1+2->5": "1", "3+4->6": "4", "5+6->7": "6", "7+2->8": None}
    assert pz.side("2", "7").turn == pytest.approx(math.pi)  # report 3.1.5
    assert pz.side("2", "1").turn == 0.0
    assert pz.bond_geometry("5+6->7").turn == pytest.approx(-math.pi / 2)
    assert pz.bonds["7+2->8"].faces() == (("2", "S"), ("2", "E"))  # 7 + 2 bonds at piece 2
    assert pz.faces == {"1": ("E",), "2": ("E", "W", "S"), "3": ("E", "W"), "4": ("W",)}
    assert pz.side("7", "2").offset == pytest.approx(-0.10)


@pytest.mark.parametrize("name", ["report", "chain3", "twins", "two_products", "ell"])
def test_shipped_plans_build(name):
    pz = Puzzle(load_plan(plans_dir() / f"{name}.toml"))
    for g in pz.bonds.values():
        assert pz.compatible(*g.faces()[0], *g.faces()[1])


def test_bond_of_two_copies_turns_one_of_them():
    pz = Puzzle(make_plan(["a", "b"], ["a + a -> aa", "aa + b -> aab"]))
    g = pz.bonds["a+a->aa"]
    assert {s.face for s in g.sides} == {"E", "W"}
    assert pz.side("a", "a", 0).turn == 0.0 and pz.side("a", "a", 1).turn == pytest.approx(math.pi)
    assert pz.keeps("a", g.bond, g.keeper) and not pz.keeps("a", g.bond, 1 - g.keeper)


def test_layout_that_does_not_match_the_bonds_is_refused():
    with pytest.raises(PuzzleError, match="no split"):
        Puzzle(make_plan(["a", "b", "c"], ["a + b -> ab", "ab + c -> abc"],
                         layout={"abc": ["a c b"]}))  # fmt: skip


def test_product_consumed_twice_is_refused():
    with pytest.raises(PuzzleError, match="one consuming bond"):
        Puzzle(make_plan(["a", "b", "c"], ["a + b -> ab", "ab + c -> x", "ab + a -> y"]))


def test_snap_pose_puts_faces_together():
    pose = snap_pose([0.0, 0.0, 0.0], "E", "W")
    assert pose[0] == pytest.approx(0.05) and pose[1] == pytest.approx(0.0)
