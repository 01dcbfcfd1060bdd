"""Species bookkeeping and invariant violations (injected)."""

import pytest

from abm.engine.assemblies import AssemblyBook
from abm.errors import InvariantError
from reactions.plan import report_plan

TYPES = ["1", "2", "2", "3", "4"]  # pieces 0..4


def book():
    return AssemblyBook(report_plan(), TYPES, n_robots=4)


def test_plan_order_bonds_and_species():
    b = book()
    assert b.species_counts() == {"1": 1, "2": 2, "3": 1, "4": 1, "5": 0, "6": 0, "7": 0, "8": 0}
    bonds = b.regroup(10, [frozenset({0, 1})], [(0, 1)])
    assert [(x.reactants, x.product) for x in bonds] == [(("1", "2"), "5")]
    bonds = b.regroup(11, [frozenset({0, 1}), frozenset({3, 4})], [(4, 3)])
    assert bonds[0].reactants == ("3", "4") and bonds[0].product == "6"
    b.regroup(12, [frozenset({0, 1, 3, 4})], [(1, 3)])
    bonds = b.regroup(13, [frozenset({0, 1, 2, 3, 4})], [(2, 4)])
    assert bonds[0].reactants == ("7", "2") and bonds[0].product == "8"
    assert b.completed() == 1 and b.species_counts()["8"] == 1
    assert b.species_counts()["2"] == 0


def test_bond_outside_plan_is_caught():
    b = book()
    with pytest.raises(InvariantError) as err:
        b.regroup(42, [frozenset({0, 3})], [(0, 3)])
    msg = str(err.value)
    assert "step 42" in msg and "pieces 0, 3" in msg and "plan-bonds-only" in msg


def test_merge_that_is_no_bond_is_caught():
    b = book()
    b.regroup(1, [frozenset({0, 1})], [(0, 1)])  # 5
    # 5 + 2 has the composition of no species... but 1+2 pieces {1,2}? use 2+2: not a species
    with pytest.raises(InvariantError, match="plan-bonds-only"):
        b.regroup(2, [frozenset({0, 1}), frozenset({2, 3})], [(2, 3)])


def test_conservation_is_checked():
    b = book()
    b.piece_types.append("1")  # a piece appears from nowhere
    with pytest.raises(InvariantError, match="base-types-conserved"):
        b.regroup(5, [], [])


def test_one_assembly_per_robot():
    b = book()
    b.bar_lock(3, 0, 1)
    with pytest.raises(InvariantError, match=r"one-assembly-per-robot.*robot 0"):
        b.bar_lock(4, 0, 2)
    with pytest.raises(InvariantError, match="robots 0, 1, piece 1"):
        b.bar_lock(4, 1, 1)
    b.bar_unlock(0, 1)
    b.bar_unlock(0, 1)  # safe twice
    b.bar_lock(5, 1, 1)
    assert b.carried_assembly(1) == "2"
    b.check_holdings(6, [None, 1, None, None])  # agrees with the lock events
    with pytest.raises(
        InvariantError, match=r"robot 0.*world holds piece 3, lock events gave None"
    ):
        b.check_holdings(6, [3, 1, None, None])
