"""Phase-resolved robot networks: construction, calibration from events, model file, CLI."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from experiments.cli import main
from reactions.errors import ReactionsError
from reactions.phase_calibrate import estimate_phases, robot_visits, run_samples
from reactions.phase_model import (
    arena_radius_for,
    calibrate,
    load_model,
    model_to_toml,
    nominal_model,
    predict,
    save_model,
)
from reactions.phase_network import (
    MAX_STAGES,
    Phase,
    PhaseParameters,
    phase_network,
    stages_for_cv,
)
from reactions.plan import make_plan, report_plan

PARAMS = PhaseParameters({
    "ALIGN_WITH_PIECE": Phase(0.8, 1.0, 0.5, 0.4, 1.0),
    "APPROACH_PIECE": Phase(0.9, 5.0, 0.6, 28.8, 0.0),
    "ROTATE_PIECE": Phase(1.0, 0.7, 0.45),
    "PAIRING": Phase(0.7, 0.0, 1.0, 17.0, 1.0),
    "ALIGN_WITH_ROBOT": Phase(1.0, 0.9, 0.7),
    "WAIT": Phase(1.0, 1.0, 0.5),
    "APPROACH_ROBOT": Phase(1.0, 1.4, 1.5),
    "SEPARATE_KEEP": Phase(1.0, 1.6, 0.0),
    "SEPARATE_LEAVE": Phase(1.0, 1.6, 0.0),
})
LETTERS = make_plan(["A", "B", "C"], ["A + B -> D", "D + C -> E"])


def _conserved(pn) -> None:
    net = pn.network
    robots = np.array([pn.robots_in[s] for s in net.species], float)
    assert np.all(net.stoichiometry @ robots == 0)
    comp = np.array([[pn.plan.composition[s].get(b, 0) for s in pn.plan.species]
                     for b in pn.plan.base_species], float)
    base = comp @ pn.observable_matrix()  # base pieces in every network species
    assert np.all(np.abs(net.stoichiometry @ base.T) < 1e-12)


def test_settled_carriers_conserve_robots_and_pieces_also_for_a_same_species_bond():
    import dataclasses

    from reactions.phase_network import Geometry

    twins = make_plan(["A", "B"], ["A + A -> C", "C + B -> D"])
    params = dataclasses.replace(PARAMS, geometry=Geometry(settle_rate=0.02, settled_factor=0.2))
    for plan in (report_plan(), LETTERS, twins):
        pn = phase_network(plan, params, 6, plan.puzzles_worth(2), 2.0, "stochastic",
                           detachment_rate=0.01)
        _conserved(pn)
        assert any(s.startswith("settled_") for s in pn.network.species)
    pn = phase_network(twins, params, 6, twins.puzzles_worth(2), 2.0, "stochastic")
    bonds = sorted(tuple(sorted(s for s, _ in r.reactants)) for r in pn.network.reactions
                   if r.name == "A+A->C")
    # fresh-fresh, settled-fresh, settled-settled: each unordered pair once
    assert bonds == [("carrying_A",), ("carrying_A", "settled_A"), ("settled_A",)]


@pytest.mark.parametrize("strategy", ["planned", "stochastic"])
@pytest.mark.parametrize("plan", [report_plan(), LETTERS], ids=["report", "letters"])
def test_network_conserves_robots_and_pieces(plan, strategy):
    pn = phase_network(plan, PARAMS, 6, plan.puzzles_worth(2), 2.0, strategy,
                       detachment_rate=0.01)
    _conserved(pn)
    assert pn.network.initial[pn.network.index["scan_1"]] == 6  # all begin searching
    assert pn.final_reactions
    times = np.linspace(0, 600, 7)
    from reactions.ode import solve_ode

    x = solve_ode(pn.network, times).counts
    done = x @ pn.observable_matrix()[[plan.species.index(f) for f in plan.finals]].sum(0)
    assert done[0] == 0 and done[-1] > 0.5


def test_erlang_stage_count_and_rates():
    assert stages_for_cv(1.0) == 1 and stages_for_cv(0.5) == 4 and stages_for_cv(0.0) == MAX_STAGES
    assert stages_for_cv(0.01) == MAX_STAGES and stages_for_cv(3.0) == 1
    pn = phase_network(report_plan(), PARAMS, 4, report_plan().puzzles_worth(1), 2.0)
    species = pn.network.species
    align = [s for s in species if s.startswith("pk_al_1_")]
    assert len(align) == 4  # cv 0.5
    assert len([s for s in species if s.startswith("sl_")]) == MAX_STAGES  # fixed 1.6 s
    stage = [r for r in pn.network.reactions if r.equation == "pk_al_1_1 -> pk_al_1_2"]
    assert stage and stage[0].rate == pytest.approx(4 / 1.0)
    # every stage chain of an approach ends in a branch success / failure with the phase's p
    exits = [r for r in pn.network.reactions if r.reactants == (("pk_al_1_4", 1),)]
    total = sum(r.rate for r in exits)
    ok = sum(r.rate for r in exits if any(s.startswith("pk_ap_1") for s, _ in r.products))
    assert ok / total == pytest.approx(0.9)


def test_claimed_piece_is_not_free_and_mean_duration_is_kept():
    # One robot, one piece, a plan that needs nothing else: the ODE mean time in the
    # pick-up phases equals the sum of the phase means.
    plan = make_plan(["a", "b"], ["a + b -> c"])
    params = PhaseParameters({"ALIGN_WITH_PIECE": Phase(1.0, 2.0, 0.5),
                              "APPROACH_PIECE": Phase(1.0, 3.0, 0.3),
                              "ROTATE_PIECE": Phase(1.0, 1.0, 1.0)})
    pn = phase_network(plan, params, 1, {"a": 1, "b": 0}, 0.001)  # pick-up at once
    net = pn.network
    from reactions.ode import solve_ode

    times = np.unique(np.concatenate([np.linspace(0, 0.2, 2001), np.linspace(0.2, 400, 4001)]))
    x = solve_ode(net, times, rtol=1e-10, atol=1e-12).counts
    free = x[:, net.index["a"]]
    busy = x[:, [net.index[s] for s in net.species if s.startswith("pk_")]].sum(axis=1)
    carried = x[:, [net.index[s] for s in net.species if "carrying_a" in s]].sum(axis=1)
    np.testing.assert_allclose(free + busy + carried, 1.0, atol=1e-8)
    assert np.trapezoid(busy, times) == pytest.approx(6.0, rel=1e-3)


def _events(rows):
    return pd.DataFrame(rows, columns=["time_s", "kind", "robot", "from_state", "to_state"])


def _synthetic_run(offset: float = 0.0) -> pd.DataFrame:
    """Two robots with known phase durations: align 1.0 s, approach 5.0 s, rotate 0.5 s."""
    rows = []
    for robot in (0, 1):
        t = 2.0 + offset + robot
        for a, b, d in [("SEARCH_FOR_PIECE", "ALIGN_WITH_PIECE", 0.3),  # an align that fails
                        ("ALIGN_WITH_PIECE", "SEARCH_FOR_PIECE", 1.0),
                        ("SEARCH_FOR_PIECE", "ALIGN_WITH_PIECE", 1.0),
                        ("ALIGN_WITH_PIECE", "APPROACH_PIECE", 5.0),
                        ("APPROACH_PIECE", "ROTATE_PIECE", 0.5),
                        ("ROTATE_PIECE", "SEARCH_FOR_ROBOT", 10.0)]:
            rows.append((t, "robot_state", robot, a, b))
            t += d
    # the pair: robot 0 is robot 1 of the report (align 0.8, wait 1.2, approach 2.0)
    t0 = 40.0 + offset
    rows += [(t0, "robot_state", 0, "SEARCH_FOR_ROBOT", "ALIGN_WITH_ROBOT"),
             (t0 + 0.8, "robot_state", 0, "ALIGN_WITH_ROBOT", "WAIT"),
             (t0 + 2.0, "robot_state", 0, "WAIT", "APPROACH_ROBOT"),
             (t0 + 4.0, "robot_state", 0, "APPROACH_ROBOT", "SEPARATE_ROBOTS"),
             (t0 + 5.6, "robot_state", 0, "SEPARATE_ROBOTS", "SEARCH_FOR_ROBOT"),
             (t0, "robot_state", 1, "SEARCH_FOR_ROBOT", "ALIGN_WITH_ROBOT"),
             (t0 + 0.032, "robot_state", 1, "ALIGN_WITH_ROBOT", "WAIT"),
             (t0 + 0.8, "robot_state", 1, "WAIT", "ALIGN_WITH_ROBOT"),
             (t0 + 1.9, "robot_state", 1, "ALIGN_WITH_ROBOT", "APPROACH_ROBOT"),
             (t0 + 4.0, "robot_state", 1, "APPROACH_ROBOT", "SEPARATE_ROBOTS"),
             (t0 + 5.632, "robot_state", 1, "SEPARATE_ROBOTS", "SEARCH_FOR_PIECE")]
    return _events(rows)


def test_calibration_recovers_known_durations():
    samples = [run_samples(robot_visits(_synthetic_run(o))) for o in (0.0, 3.0, 7.0)]
    est = estimate_phases(samples, bootstrap=50, seed=1)
    assert est["ALIGN_WITH_PIECE"].value["p_success"] == pytest.approx(0.5)
    assert est["ALIGN_WITH_PIECE"].value["mean_s"] == pytest.approx(1.0)
    assert est["ALIGN_WITH_PIECE"].value["fail_mean_s"] == pytest.approx(0.3)
    assert est["APPROACH_PIECE"].value["mean_s"] == pytest.approx(5.0)
    assert est["ROTATE_PIECE"].value["mean_s"] == pytest.approx(0.5)
    assert est["ALIGN_WITH_ROBOT"].value["mean_s"] == pytest.approx(0.8)
    assert est["WAIT"].value["mean_s"] == pytest.approx(1.2)
    assert est["APPROACH_ROBOT"].value["mean_s"] == pytest.approx(2.0)
    assert est["PAIRING"].value["p_success"] == 1.0 and est["PAIRING"].n_success == 6
    assert est["SEPARATE_KEEP"].value["mean_s"] == pytest.approx(1.6)
    assert est["SEPARATE_LEAVE"].value["mean_s"] == pytest.approx(1.632)
    lo, hi = est["WAIT"].ci95["mean_s"]
    assert lo == pytest.approx(1.2) and hi == pytest.approx(1.2)
    assert est["ALIGN_WITH_PIECE"].phase().stages == MAX_STAGES  # fixed durations


def _run_folder(path, offset):
    path.mkdir()
    _synthetic_run(offset).to_csv(path / "events.csv", index=False)
    summary = {"robots": 2, "pieces": {"1": 1, "2": 2, "3": 1, "4": 1},
               "arena_radius": 0.9, "strategy": "planned"}
    (path / "summary.json").write_text(json.dumps(summary))
    return path


def test_model_file_round_trip_and_predict(tmp_path):
    runs = [_run_folder(tmp_path / f"run{i}", 2.0 * i) for i in range(3)]
    model = calibrate(runs, bootstrap=20)
    path = save_model(model, tmp_path / "model.toml")
    again = load_model(path)
    assert model_to_toml(again) == model_to_toml(model)
    assert again.calibrated_on["runs"] == 3
    pred = predict(again, 4, puzzles=1, t_end=300.0, points=4, method="ssa", trajectories=30,
                   seed=3)
    assert pred.mean.shape == (4, len(report_plan().species))
    assert pred.completion_table() is not None
    lna = predict(again, 4, puzzles=1, t_end=30.0, points=4, method="lna")
    ode = predict(again, 4, puzzles=1, t_end=30.0, points=4, method="ode")
    np.testing.assert_allclose(lna.mean, ode.mean, atol=1e-4)
    with pytest.raises(ReactionsError, match="method"):
        predict(again, 4, puzzles=1, method="euler")


def test_arena_rule_matches_the_simulation():
    from physics.arena import HexArena

    for robots, pieces in [(4, 5), (8, 10), (32, 40), (1, 1)]:
        assert arena_radius_for(robots, pieces) == pytest.approx(
            HexArena.for_population(robots, pieces).circumradius)


def test_nominal_model_has_no_failures():
    model = nominal_model()
    assert all(model.params.phase(n).p_success == 1.0 for n in model.params.phases)
    assert model.params.phase("APPROACH_PIECE").mean_s > 1.0


def test_cli_calibrate_and_predict(tmp_path, capsys):
    runs = [str(_run_folder(tmp_path / f"run{i}", 1.0 * i)) for i in range(2)]
    model = tmp_path / "m.toml"
    assert main(["model", "calibrate", *runs, "--out", str(model), "--bootstrap", "10"]) == 0
    out = tmp_path / "pred"
    args = ["model", "predict", str(model), "--robots", "4", "--puzzles", "1", "--t-end", "100",
            "--points", "3", "--method", "ssa", "--trajectories", "20", "--seed", "1"]
    assert main([*args, "--out", str(out)]) == 0
    table = pd.read_csv(out / "moments.csv", dtype={"species": str})
    assert list(table.columns) == ["time_s", "species", "mean", "sd"]
    assert set(table["species"]) == set(report_plan().species)
    assert (out / "completion.csv").is_file()
    again = tmp_path / "pred2"
    assert main([*args, "--out", str(again)]) == 0
    assert (out / "moments.csv").read_bytes() == (again / "moments.csv").read_bytes()
    capsys.readouterr()
    for bad in (["--method", "euler"], ["--pieces", "1=x"], ["--arena-radius", "-1"]):
        assert main([*args, *bad, "--out", str(tmp_path / "bad")]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error:") and err.count("\n") == 1
        assert not (tmp_path / "bad").exists()
    assert main(["model", "calibrate", str(tmp_path / "nope"), "--out", str(model)]) == 2
    assert "neither a run folder" in capsys.readouterr().err


def test_optimiser_accepts_the_phase_model():
    from reactions.optimize import optimize_stochastic

    res = optimize_stochastic(LETTERS, 2, 0.0, 300.0, phase_params=PARAMS, robots=4, area=1.0,
                              per_bond=False, max_evaluations=6, points=11)
    assert 0.0 <= res.yield_at_horizon <= 1.0
    assert "idle" in res.network.species
    with pytest.raises(ReactionsError, match="robots and area"):
        optimize_stochastic(LETTERS, 2, 0.0, 300.0, phase_params=PARAMS)


def test_cover_fraction_of_the_radio_disc():
    import math

    from reactions.rates import hexagon_area, hexagon_cover_fraction

    # a short range hardly touches the walls: pi R^2 / A
    small = hexagon_cover_fraction(0.05, 1.0)
    assert small == pytest.approx(math.pi * 0.05**2 / hexagon_area(1.0), rel=0.05)
    # the report's radio disc in the report's arena is clipped by the walls
    q = hexagon_cover_fraction(0.4, 0.9, 0.074, 0.045)
    unclipped = math.pi * 0.16 / hexagon_area(0.9)
    assert 0.85 * unclipped < q < 0.95 * unclipped
    # against Monte Carlo: robot and piece uniform in their shrunk hexagons
    rng = np.random.default_rng(5)

    def uniform(margin, n):
        pts = rng.uniform(-0.9, 0.9, size=(4 * n, 2))
        ang = np.deg2rad(30 + 60 * np.arange(6))
        keep = (pts @ np.c_[np.cos(ang), np.sin(ang)].T).max(1) <= 0.9 * math.sqrt(3) / 2 - margin
        return pts[keep][:n]

    r, p = uniform(0.074, 40000), uniform(0.045, 40000)
    mc = float((np.hypot(*(r - p).T) <= 0.4).mean())
    assert q == pytest.approx(mc, abs=0.006)
    assert hexagon_cover_fraction(2.0, 0.9) == 1.0


def _pickup_probability(geometry, t, pieces=200, area=200.0):
    from reactions.ode import solve_ode

    plan = make_plan(["a", "b"], ["a + b -> c"])
    params = PhaseParameters({"ALIGN_WITH_PIECE": Phase(1.0, 1000.0, 1.0)}, geometry)
    pn = phase_network(plan, params, 1, {"a": pieces, "b": 0}, area)
    x = solve_ode(pn.network, np.array([0.0, t]), rtol=1e-10, atol=1e-12).counts[-1]
    return sum(x[pn.network.index[s]] for s in pn.network.species if s.startswith("pk_"))


def test_a_search_that_begins_with_a_piece_in_range_ends_at_once():
    from reactions.phase_network import SCAN_S, SCAN_STAGES, Geometry, scan_constant

    geo = Geometry()
    q = geo.scan_probability(200.0)
    # one robot among 200 pieces (the pieces barely deplete): the swept search alone ...
    swept = _pickup_probability(Geometry(search_scan=False), 0.3)
    assert swept == pytest.approx(1 - math.exp(-geo.pickup_rate(200.0) * 200 * 0.3), rel=0.01)
    # ... and with the scan: none of the 200 in range with about (1 - q)^200 first
    c = scan_constant(q) * SCAN_S / SCAN_STAGES
    miss = (1 + 200 * c) ** -SCAN_STAGES
    assert 0.3 < 1 - miss < 0.5 and (1 - q) ** 200 < miss
    scanned = _pickup_probability(geo, 0.3)
    assert scanned == pytest.approx(1 - miss + miss * swept, abs=0.01)


def test_scan_stages_and_catch_constant():
    from reactions.phase_network import SCAN_S, SCAN_STAGES, scan_constant

    q = 0.2
    c = scan_constant(q) * SCAN_S / SCAN_STAGES
    assert (1 + c) ** -SCAN_STAGES == pytest.approx(1 - q)  # one target: exact
    five = (1 + 5 * c) ** -SCAN_STAGES
    assert (1 - q) ** 5 < five < 1 / (1 + 5 * -math.log1p(-q))  # between the limits
    pn = phase_network(report_plan(), PARAMS, 4, report_plan().puzzles_worth(1), 2.0)
    names = pn.network.species
    assert [s for s in names if s.startswith("scan_") and not s.startswith("scan_c")] == [
        f"scan_{i}" for i in range(1, SCAN_STAGES + 1)]
    assert f"scan_carrying_5_{SCAN_STAGES}" in names  # a keeper of 5 scans for a 6
    stoch = phase_network(report_plan(), PARAMS, 4, report_plan().puzzles_worth(1), 2.0,
                          "stochastic")
    assert not any(s.startswith("scan_carrying") for s in stoch.network.species)


def test_without_the_scan_the_network_is_the_swept_one():
    from reactions.phase_network import Geometry

    params = PhaseParameters(PARAMS.phases, Geometry(search_scan=False))
    pn = phase_network(report_plan(), params, 6, report_plan().puzzles_worth(2), 2.0)
    assert pn.network.initial[pn.network.index["idle"]] == 6
    assert not any(s.startswith("scan") for s in pn.network.species)


def _failed_pairing_run(retry_after: float) -> pd.DataFrame:
    """Two robots fail a pairing (10 s), search again, then pair after ``retry_after`` s."""
    rows = []
    for robot in (0, 1):
        t = 1.0
        for a, b, d in [("SEARCH_FOR_PIECE", "ALIGN_WITH_PIECE", 1.0),
                        ("ALIGN_WITH_PIECE", "APPROACH_PIECE", 4.0),
                        ("APPROACH_PIECE", "ROTATE_PIECE", 1.0),
                        ("ROTATE_PIECE", "SEARCH_FOR_ROBOT", 3.0),
                        ("SEARCH_FOR_ROBOT", "ALIGN_WITH_ROBOT", 10.0),
                        ("ALIGN_WITH_ROBOT", "SEARCH_FOR_ROBOT", retry_after),
                        ("SEARCH_FOR_ROBOT", "ALIGN_WITH_ROBOT", 30.0)]:
            rows.append((t, "robot_state", robot, a, b))
            t += d
    return _events(rows)


def test_calibration_measures_the_retry_of_failed_pairings():
    runs = [_failed_pairing_run(0.5), _failed_pairing_run(2.5), _failed_pairing_run(60.0)]
    est = estimate_phases([run_samples(robot_visits(r)) for r in runs], bootstrap=50)
    pairing = est["PAIRING"]
    assert pairing.n_fail == 6 and pairing.value["fail_mean_s"] == pytest.approx(10.0)
    assert pairing.value["retry"] == pytest.approx(4 / 6)  # the 60 s search is no retry
    assert pairing.value["retry_mean_s"] == pytest.approx(1.5)
    ph = pairing.phase()
    assert ph.retry == pytest.approx(4 / 6) and ph.retry_mean_s == pytest.approx(1.5)
    pn = phase_network(report_plan(), PhaseParameters({**PARAMS.phases, "PAIRING": Phase(
        0.7, 0.0, 1.0, 17.0, 1.0, 0.9, 2.0)}), 4, report_plan().puzzles_worth(1), 2.0)
    out = [r for r in pn.network.reactions if r.reactants == (("pr0_r", 1),)]
    again = sum(r.rate for r in out if any(s.startswith("pr0_") for s, _ in r.products))
    assert again / sum(r.rate for r in out) == pytest.approx(0.9)
    assert sum(r.rate for r in out) == pytest.approx(1 / 2.0)
    _conserved(pn)


def test_piece_searches_and_the_search_check():
    from reactions.phase_calibrate import piece_search_check, piece_searches

    cols = ["time_s", "kind", "robot", "piece", "from_state", "to_state"]
    ev = pd.DataFrame([
        (0.064, "robot_state", 0, None, "SEARCH_FOR_PIECE", "ALIGN_WITH_PIECE"),  # at once
        (0.096, "piece_state", None, 0, "FREE", "CLAIMED"),
        (10.0, "robot_state", 1, None, "SEARCH_FOR_PIECE", "ALIGN_WITH_PIECE"),  # swept
        (10.032, "piece_state", None, 1, "FREE", "CLAIMED"),
        (20.0, "robot_state", 0, None, "ALIGN_WITH_PIECE", "SEARCH_FOR_PIECE"),
        (20.0, "piece_state", None, 0, "CLAIMED", "FREE"),
    ], columns=cols)
    v = piece_searches(ev, pieces=3, t_end=30.0)
    assert list(v["came"]) == ["START", "ALIGN_WITH_PIECE", "START"]
    assert list(v["found"]) == [True, False, True]
    # robot 1 saw 3 free pieces for 0.096 s, then 2 until 10 s; robot 0 searched 20-30 s
    # with piece 0 free again: 2 free pieces
    assert v["exposure"].tolist() == pytest.approx([0.064 * 3, 10 * 2.0, 3 * 0.096 + 2 * 9.904])
    check = piece_search_check(v, cover=0.5, geometric_rate=0.1)
    assert check.immediate == 1 and check.immediate_expected == pytest.approx(0.875 + 0.75 + 0.875)
    assert check.swept_found == 1
    assert check.swept_rate == pytest.approx(1 / (20.0 + 0.288 + 19.808))


def test_compare_estimates_agree_by_overlap_or_round_off():
    from reactions.phase_calibrate import STATS, PhaseEstimate, compare_estimates

    def est(mean, lo, hi, cv=0.5, cv_ci=(0.4, 0.6)):
        value = {k: float("nan") for k in STATS}
        ci = {k: (float("nan"), float("nan")) for k in STATS}
        value.update(mean_s=mean, cv=cv, p_success=1.0)
        ci.update(mean_s=(lo, hi), cv=cv_ci, p_success=(1.0, 1.0))
        return PhaseEstimate(10, 0, value, ci)

    a = {"ALIGN_WITH_PIECE": est(1.0, 0.9, 1.1), "WAIT": est(2.0, 1.9, 2.1, 0.0, (0.0, 0.0))}
    b = {"ALIGN_WITH_PIECE": est(1.5, 1.4, 1.6), "WAIT": est(2.05, 2.0, 2.2, 1e-9, (0.0, 0.0))}
    table = compare_estimates(a, b).set_index(["phase", "statistic"])
    assert not table.loc[("ALIGN_WITH_PIECE", "mean_s"), "agree"]  # disjoint intervals
    assert table.loc[("ALIGN_WITH_PIECE", "cv"), "agree"]
    assert table.loc[("WAIT", "mean_s"), "agree"]  # overlapping
    assert table.loc[("WAIT", "cv"), "agree"]  # a fixed duration: 0 up to round-off
    assert table.loc[("WAIT", "p_success"), "agree"]
    assert ("WAIT", "fail_mean_s") not in table.index  # no data: left out
    # one failed visit: a cv without an interval (a model file holds its default 1.0)
    a["WAIT"].value["fail_cv"], b["WAIT"].value["fail_cv"] = 1.0, 0.2
    b["WAIT"].ci95["fail_cv"] = (0.1, 0.3)
    assert ("WAIT", "fail_cv") not in compare_estimates(a, b).set_index(
        ["phase", "statistic"]).index
    assert int(table.loc[("WAIT", "mean_s"), "n_a"]) == 10


def test_the_phase_network_does_not_depend_on_the_hash_seed():
    """Same model, same network, reaction for reaction, whatever PYTHONHASHSEED is
    (an SSA seed then gives the same trajectories in every process)."""
    import os
    import subprocess
    import sys

    code = ("import hashlib\n"
            "from reactions.phase_model import nominal_model, population_network\n"
            "from reactions.plan import report_plan\n"
            "m = nominal_model(report_plan())\n"
            "net, _ = population_network(m, 8, m.plan.puzzles_worth(2))\n"
            "rows = [(r.reactants, r.products, r.rate) for r in net.network.reactions]\n"
            "print(hashlib.sha1(repr(rows).encode()).hexdigest())\n")
    digests = {subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              check=True, env={**os.environ, "PYTHONHASHSEED": str(h)}
                              ).stdout.strip() for h in (1, 2, 3)}
    assert len(digests) == 1
