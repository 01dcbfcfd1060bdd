"""Phase-resolved robot networks: construction, calibration from events, model file, CLI."""

from __future__ import annotations

import json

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


@pytest.mark.parametrize("strategy", ["planned", "stochastic"])
@pytest.mark.parametrize("plan", [report_plan(), LETTERS], ids=["report", "letters"])
def test_network_conserves_robots_and_pieces(plan, strategy):
    pn = phase_network(plan, PARAMS, 6, plan.puzzles_worth(2), 2.0, strategy,
                       detachment_rate=0.01)
    _conserved(pn)
    assert pn.network.initial[pn.network.index["idle"]] == 6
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
    np.testing.assert_allclose(free + busy + x[:, net.index["carrying_a"]], 1.0, atol=1e-8)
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
