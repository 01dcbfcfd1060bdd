"""Stochastic strategy, simulation side: collision bonds, detachment, parameters."""

from __future__ import annotations

import pytest

from abm.engine.simulation import Simulation
from abm.errors import ScenarioError
from abm.mechanisms.collision_bonding import (
    NoAutoLock,
    StochasticAssembly,
    network_parameters,
    strategy_params,
)
from abm.results import run_scenario
from abm.scenario import Scenario
from experiments.stochastic_fault_checks import exposure_rates
from reactions.builders import stochastic_network

SMALL = {"1": 2, "2": 4, "3": 2, "4": 2}
"""Two puzzles' worth."""


def _small(**kw) -> Scenario:
    base = dict(robots=8, pieces=SMALL, arena_radius=0.9, strategy="stochastic",
                duration_s=100.0, seed=1, sample_interval_s=5.0)  # fmt: skip
    base.update(kw)
    return Scenario(**base)


def _run(sc: Scenario):
    sim = Simulation(sc, strict_invariants=True)
    try:
        summary = sim.run()
    finally:
        sim.close()
    return sim, summary, sim.recorder.events_table()


@pytest.fixture(scope="module")
def bonded_run():
    """bond_prob 1: the first of a few seeds that builds a whole puzzle in 150 s."""
    for seed in (1, 0, 2, 3, 4, 5):
        out = _run(_small(bond_prob=1.0, seed=seed, duration_s=150.0))
        if out[1]["completed"]:
            break
    return out


def test_collisions_bond_in_plan_order_with_the_report_roles(bonded_run):
    sim, summary, ev = bonded_run
    assert isinstance(sim.world.rule, NoAutoLock)
    bonds = ev[ev.kind == "bond"]
    assert summary["completed"] >= 1 and summary["bonds_drawn_ok"] == len(bonds)
    assert {"1+2", "3+4", "5+6", "7+2"} <= set(bonds.reactants)
    keeps = {"1+2": 1, "3+4": 1, "5+6": 1, "7+2": 0}
    for t, reactants in zip(bonds.time_s, bonds.reactants, strict=True):
        same = ev[ev.time_s == t]
        sep = same[(same.kind == "robot_state") & (same.to_state == "SEPARATE_ROBOTS")]
        assert len(sep) == 2  # both robots told at once
        assert sorted(sep.from_state) == ["SEARCH_FOR_ROBOT"] * 2
        bar_unlocks = same[(same.kind == "unlock") & (same.magnet == "bar")]
        assert len(bar_unlocks) == 2 - keeps[reactants]  # the releasing robot(s) let go
        later = ev[(ev.time_s > t) & (ev.kind == "robot_state")]
        after = [later[later.robot == r].iloc[0].to_state for r in sep.robot]
        assert sorted(after).count("SEARCH_FOR_ROBOT") == keeps[reactants]
        assert sorted(after).count("SEARCH_FOR_PIECE") == 2 - keeps[reactants]


def test_completed_assembly_is_released_and_leaves_circulation(bonded_run):
    sim, _summary, ev = bonded_run
    finals = [g for g in set(sim.book.group_of) if sim.book.species_of[min(g)] == "8"]
    assert finals
    for g in finals:
        assert not set(g) & set(sim.book.holder)
        assert all(sim.pieces.ctrls[p].state.value == "PIECE_8" for p in g)
    assert not (ev.kind == "unbond").any()


def test_bond_probability_zero_never_bonds():
    _sim, summary, ev = _run(_small(bond_prob=0.0, duration_s=60.0))
    assert summary["encounters"] > 0
    assert not (ev.kind == "bond").any()
    assert not ((ev.kind == "lock") & (ev.magnet == "side")).any()


def test_detachment_reverses_plan_bonds_and_parts_go_back_into_circulation():
    sc = _small(bond_prob=1.0, detach_rate=0.5)  # mean life 2 s
    _sim, summary, ev = _run(sc)
    unb = ev[ev.kind == "unbond"]
    assert len(unb) > 0 and summary["unbonds"] == len(unb)
    allowed = {"5": "1+2", "6": "3+4", "7": "5+6"}
    assert all(allowed[p] == r for r, p in zip(unb.reactants, unb["product"], strict=True))
    # a dropped part's handle turns FREE again and robots pick it up
    freed = ev[(ev.kind == "piece_state") & (ev.to_state == "FREE") & (ev.from_state != "CLAIMED")]
    assert len(freed) > 0
    rates = exposure_rates(ev, sc.plan, summary["sim_time_s"])
    assert sum(rates["unbonds"].values()) == len(unb)


def test_same_seed_same_outputs(tmp_path):
    sc = _small(bond_prob=1.0, detach_rate=0.2, duration_s=40.0)
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    run_scenario(sc, a, plot=False)
    run_scenario(sc, b, plot=False)
    for name in ("events.csv", "species.csv"):
        assert (a / name).read_bytes() == (b / name).read_bytes()


def test_parameters_map_one_to_one_onto_the_stochastic_network():
    probs = {"1+2->5": 0.9, "3+4->6": 0.8, "5+6->7": 0.7, "7+2->8": 0.6}
    rates = {"1+2->5": 0.01, "3+4->6": 0.02, "5+6->7": 0.03, "7+2->8": 0.04}
    sc = Scenario(strategy="stochastic", bond_prob=probs, detach_rate=rates, release_final=False)
    params = network_parameters(sc)
    assert params["bond_probability"] == probs
    assert params["detachment_rate"] == pytest.approx(rates)
    net = stochastic_network(sc.plan, 1, encounter_rate=0.1, **params)
    assert [r.name for r in net.reactions][:2] == ["1+2->5", "5->1+2"]
    # release_final (default): the final bond never breaks
    assert network_parameters(sc.replace(release_final=True))["detachment_rate"]["7+2->8"] == 0


def test_toml_tables_and_command_line_override(tmp_path):
    cfg = tmp_path / "s.toml"
    cfg.write_text(
        'strategy = "stochastic"\ndetach_rate = 0.002\nrelease_final = true\n'
        'bond_prob = {"1+2->5" = 0.1, "3+4->6" = 0.2, "5+6->7" = 0.3, "7+2->8" = 0.4}\n'
    )
    sc = Scenario.from_toml(cfg)
    assert strategy_params(sc)["bond_prob"]["5+6->7"] == 0.3
    assert sc.to_dict()["detach_rate"] == 0.002
    assert Scenario.from_toml(cfg, bond_prob=0.5).bond_prob == 0.5  # --bond-prob P


@pytest.mark.parametrize(
    "kw,match",
    [
        ({"bond_prob": 1.5}, "bond_prob"),
        ({"bond_prob": {"1+2->5": 0.5}}, "no value for bonds"),
        ({"bond_prob": {"9+9->9": 0.5}}, "bond_prob"),
        ({"detach_rate": -1.0}, "detach_rate"),
        ({"release_final": "yes"}, "release_final"),
    ],
)
def test_bad_parameters_are_scenario_errors(kw, match):
    with pytest.raises(ScenarioError, match=match):
        Scenario(strategy="stochastic", **kw)


def test_planned_runs_have_no_stochastic_hook():
    sim = Simulation(Scenario(duration_s=1.0))
    try:
        assert not any(isinstance(h, StochasticAssembly) for h in sim.hooks)
    finally:
        sim.close()
