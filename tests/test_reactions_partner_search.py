"""The search for a partner measured from event logs (reactions.partner_search)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from reactions.errors import NetworkError, ReactionsError
from reactions.partner_search import (
    co_searches,
    meeting_hazard,
    pairing_factor,
    search_episodes,
)
from reactions.phase_model import load_model, model_to_toml, save_model
from reactions.phase_network import Geometry, PhaseParameters, phase_network
from reactions.plan import report_plan
from reactions.rates import hexagon_area

PLAN = report_plan()
TYPES = ["1", "1", "2", "2", "3"]  # piece ids 0..4


def _events(rows) -> pd.DataFrame:
    cols = ["time_s", "kind", "robot", "piece", "other_piece", "magnet", "from_state",
            "to_state"]
    full = []
    for r in rows:
        d = dict.fromkeys(cols, pd.NA)
        d.update(r)
        full.append(d)
    return pd.DataFrame(full, columns=cols).astype({"robot": "Int64", "piece": "Int64",
                                                    "other_piece": "Int64"})


def _state(t, robot, a, b):
    return {"time_s": t, "kind": "robot_state", "robot": robot, "from_state": a, "to_state": b}


def _bar(t, robot, piece, kind="lock"):
    return {"time_s": t, "kind": kind, "robot": robot, "piece": piece, "magnet": "bar"}


def _scene():
    """Robots 0 (a 1) and 1 (a 2) meet after 28 s together; robot 2 (a 1) searches on."""
    return _events([
        _bar(5.0, 0, 0), _bar(5.0, 1, 2), _bar(5.0, 2, 1),
        _state(10.0, 0, "ROTATE_PIECE", "SEARCH_FOR_ROBOT"),
        _state(11.0, 2, "ROTATE_PIECE", "SEARCH_FOR_ROBOT"),
        _state(12.0, 1, "ROTATE_PIECE", "SEARCH_FOR_ROBOT"),
        _state(40.0, 0, "SEARCH_FOR_ROBOT", "ALIGN_WITH_ROBOT"),
        _state(40.032, 1, "SEARCH_FOR_ROBOT", "ALIGN_WITH_ROBOT"),
    ])


def test_episodes_carry_their_load_and_open_ones_end_with_the_run():
    eps = search_episodes(_scene(), TYPES, PLAN, t_end=100.0)
    by_robot = {e.robot: e for e in eps}
    assert by_robot[0].load == "1" and by_robot[1].load == "2"
    assert by_robot[0].exit_state == "ALIGN_WITH_ROBOT"
    assert by_robot[2].end_s == 100.0 and by_robot[2].exit_state == ""


def test_a_side_magnet_names_the_assembly():
    ev = _events([_bar(1.0, 0, 0),
                  {"time_s": 2.0, "kind": "lock", "piece": 0, "other_piece": 2,
                   "magnet": "side"},
                  _state(3.0, 0, "SEPARATE_ROBOTS", "SEARCH_FOR_ROBOT")])
    (ep,) = search_episodes(ev, TYPES, PLAN, t_end=10.0)
    assert ep.load == "5"  # 1 + 2


def test_co_searching_pairs_and_their_meetings():
    pairs = co_searches(search_episodes(_scene(), TYPES, PLAN, 100.0), PLAN)
    # (0, 1): 12..40, met; (1, 2): 12..40.032, robot 1 left with robot 0; (0, 2): no bond.
    # Columns: duration, met, weight, bond 0 (1+2->5), each stay's age when the pair began
    got = sorted(map(tuple, np.round(pairs, 3)))
    assert got == [(28.0, 1.0, 1.0, 0.0, 2.0, 0.0), (28.032, 0.0, 1.0, 0.0, 0.0, 1.0)]


def test_meeting_hazard_bins_and_pools_the_late_searches():
    pairs = co_searches(search_episodes(_scene(), TYPES, PLAN, 100.0), PLAN)
    table = meeting_hazard([pairs, pairs], bootstrap=50)
    row = table[(table.age_low_s == 15.0) & (table.age_high_s == 30.0)].iloc[0]
    assert row.meetings == 2 and row.exposure_pair_s == pytest.approx(2 * (13.0 + 13.032))
    pooled = table.iloc[-1]
    assert pooled.age_low_s == 5.0 and math.isinf(pooled.age_high_s)
    assert pooled.exposure_pair_s == pytest.approx(2 * (23.0 + 23.032))
    assert pooled.hazard_per_s == pytest.approx(2 / 92.064)
    with pytest.raises(ReactionsError, match="bins"):
        meeting_hazard([pairs], bins=(1.0, 2.0))


def test_stochastic_loads_that_bond_while_searching_met():
    ev = _events([
        _bar(1.0, 0, 0), _bar(1.0, 1, 2),
        _state(2.0, 0, "ROTATE_PIECE", "SEARCH_FOR_ROBOT"),
        _state(4.0, 1, "ROTATE_PIECE", "SEARCH_FOR_ROBOT"),
        # the detaching robot leaves first, then the side magnet locks, then its bar opens
        _state(30.0, 1, "SEARCH_FOR_ROBOT", "SEPARATE_ROBOTS"),
        {"time_s": 30.0, "kind": "lock", "piece": 0, "other_piece": 2, "magnet": "side"},
        _bar(30.0, 1, 2, kind="unlock"),
    ])
    eps = search_episodes(ev, TYPES, PLAN, t_end=60.0)
    keeper = [e for e in eps if e.robot == 0]
    assert [(e.load, e.exit_state) for e in keeper] == [("1", "BONDED"), ("5", "")]
    assert keeper[1].start_s == 30.0 and keeper[1].end_s == 60.0
    (other,) = [e for e in eps if e.robot == 1]
    assert other.exit_state == "BONDED"
    pairs = co_searches(eps, PLAN, weight=lambda bond: 0.5)
    np.testing.assert_allclose(pairs, [[26.0, 1.0, 0.5, 0.0, 0.0, 2.0]])
    f = pairing_factor([pairs], [0.1], after_s=5.0, bootstrap=20)
    assert f.factor == pytest.approx(1 / (21.0 * 0.5 * 0.1))


def test_a_bond_logged_after_both_robots_left_and_one_let_go_is_a_meeting():
    # the simulation's order: both robots to SEPARATE_ROBOTS, the bar opens, the side locks
    ev = _events([
        _bar(1.0, 3, 0), _bar(1.0, 4, 2),
        _state(2.0, 3, "ROTATE_PIECE", "SEARCH_FOR_ROBOT"),
        _state(2.0, 4, "ROTATE_PIECE", "SEARCH_FOR_ROBOT"),
        _state(50.0, 3, "SEARCH_FOR_ROBOT", "SEPARATE_ROBOTS"),
        _state(50.0, 4, "SEARCH_FOR_ROBOT", "SEPARATE_ROBOTS"),
        _bar(50.0, 4, 2, kind="unlock"),
        {"time_s": 50.0, "kind": "lock", "piece": 0, "other_piece": 2, "magnet": "side"},
    ])
    pairs = co_searches(search_episodes(ev, TYPES, PLAN, t_end=60.0), PLAN)
    np.testing.assert_allclose(pairs, [[48.0, 1.0, 1.0, 0.0, 0.0, 0.0]])


def test_pairing_factor_is_measured_over_expected_meetings():
    # a well-mixed search at rate k: exponential co-search times, every pair meets
    rng = np.random.default_rng(1)
    k = 0.05
    runs = [np.column_stack([rng.exponential(1 / k, 400), np.ones(400)]) for _ in range(10)]
    f = pairing_factor(runs, [k] * 10, after_s=5.0, bootstrap=200)
    assert f.ci95[0] < 1.0 < f.ci95[1] and abs(f.factor - 1.0) < 0.1
    slow = pairing_factor(runs, [2 * k] * 10, after_s=5.0, bootstrap=200)
    assert slow.factor == pytest.approx(f.factor / 2)
    with pytest.raises(ReactionsError, match="one geometric rate"):
        pairing_factor(runs, [k])


def test_the_factor_scales_the_pairing_reactions_only():
    area = hexagon_area(0.9)
    counts = PLAN.puzzles_worth(1)

    def rates(geo):
        net = phase_network(PLAN, PhaseParameters({}, geo), 4, counts, area).network
        return {r.name: r.rate for r in net.reactions}

    base, half = rates(Geometry()), rates(Geometry(pairing_factor=0.5))
    assert base.keys() == half.keys()
    for name, rate in base.items():
        expect = 0.5 * rate if name in {b.name for b in PLAN.bonds} else rate
        assert half[name] == pytest.approx(expect), name
    with pytest.raises(NetworkError, match="pairing_factor"):
        Geometry(pairing_factor=0.0)


def test_model_file_keeps_the_factor_and_its_record(tmp_path):
    from reactions.phase_model import nominal_model

    model = nominal_model()
    model = type(model)(model.plan, model.strategy,
                        PhaseParameters(model.params.phases, Geometry(pairing_factor=0.7)),
                        partner_check={"factor": 0.7, "factor_ci95": [0.6, 0.8],
                                       "meetings": 50, "used": True})
    again = load_model(save_model(model, tmp_path / "m.toml"))
    assert again.params.geometry.pairing_factor == 0.7
    assert again.partner_check["used"] is True
    assert model_to_toml(again) == model_to_toml(model)


def test_two_pairings_in_one_step_count_two_meetings():
    # robots 0, 2 carry 1s; 1, 3 carry 2s: every 1-2 pair is compatible, two pairings begin
    ev = _events([
        _bar(1.0, 0, 0), _bar(1.0, 1, 2), _bar(1.0, 2, 1), _bar(1.0, 3, 3),
        *[_state(2.0, r, "ROTATE_PIECE", "SEARCH_FOR_ROBOT") for r in range(4)],
        *[_state(20.0, r, "SEARCH_FOR_ROBOT", "ALIGN_WITH_ROBOT") for r in range(4)],
    ])
    pairs = co_searches(search_episodes(ev, TYPES, PLAN, 30.0), PLAN)
    assert len(pairs) == 4 and pairs[:, 1].sum() == pytest.approx(2.0)


def test_a_load_that_breaks_while_searching_starts_a_new_stay():
    ev = _events([
        _bar(1.0, 0, 0), {"time_s": 1.0, "kind": "lock", "piece": 0, "other_piece": 2,
                          "magnet": "side"},
        _bar(1.0, 1, 3),  # a 2
        _state(2.0, 0, "SEPARATE_ROBOTS", "SEARCH_FOR_ROBOT"),
        _state(2.0, 1, "ROTATE_PIECE", "SEARCH_FOR_ROBOT"),
        {"time_s": 10.0, "kind": "unlock", "piece": 0, "other_piece": 2, "magnet": "side"},
    ])
    eps = [e for e in search_episodes(ev, TYPES, PLAN, 40.0) if e.robot == 0]
    assert [(e.load, e.exit_state, e.start_s, e.end_s) for e in eps] == [
        ("5", "SPLIT", 2.0, 10.0), ("1", "", 10.0, 40.0)]
    pairs = co_searches(search_episodes(ev, TYPES, PLAN, 40.0), PLAN)
    # the 2 (its stay 8 s old) and the 1 (a new stay, from the break)
    np.testing.assert_allclose(pairs, [[30.0, 0.0, 1.0, 0.0, 8.0, 0.0]])


def test_a_meeting_on_a_bin_edge_is_counted_where_its_exposure_is():
    pairs = np.array([[5.0, 1.0, 1.0], [30.0, 1.0, 1.0]])
    table = meeting_hazard([pairs], bootstrap=10)
    first = table.iloc[0]
    assert first.meetings == 1 and first.exposure_pair_s == pytest.approx(10.0)
    assert table.iloc[-1].meetings == 1  # the pooled row from 5 s: only the 30 s pair
    assert pairing_factor([pairs], [1.0], after_s=5.0, bootstrap=10).meetings == 1
    with pytest.raises(ReactionsError, match="bootstrap"):
        pairing_factor([pairs], [1.0], bootstrap=0)


def _stochastic_rates(geo: Geometry, key: str = "equation") -> dict:
    """Rate of every reaction of the report's stochastic network (one puzzle, 4 robots,
    the 0.9 m arena), by its equation or its name."""
    net = phase_network(PLAN, PhaseParameters({}, geo), 4, PLAN.puzzles_worth(1),
                        hexagon_area(0.9), strategy="stochastic").network
    return {getattr(r, key): r.rate for r in net.reactions}


def test_the_contact_factor_scales_the_stochastic_bonds_only():
    rates = _stochastic_rates
    base, third = rates(Geometry()), rates(Geometry(contact_factor=1 / 3))
    bonds = [eq for eq in base if base[eq] != third[eq]]
    assert bonds and len(bonds) == len(PLAN.bonds)
    for eq in bonds:
        assert third[eq] == pytest.approx(base[eq] / 3)


def _planned_run(tmp_path, meetings: int):
    """A run folder whose robots pair ``meetings`` times after 10 s of searching together."""
    import json

    rows, t = [], 0.0
    for k in range(meetings):
        a, b = 2 * k, 2 * k + 1
        rows += [_bar(t, a, 0), _bar(t, b, 1),  # a 1 and a 2 of pieces 1, 2, 3, 4
                 _state(t + 1, a, "ROTATE_PIECE", "SEARCH_FOR_ROBOT"),
                 _state(t + 1, b, "ROTATE_PIECE", "SEARCH_FOR_ROBOT"),
                 _state(t + 11, a, "SEARCH_FOR_ROBOT", "ALIGN_WITH_ROBOT"),
                 _state(t + 11, b, "SEARCH_FOR_ROBOT", "ALIGN_WITH_ROBOT"),
                 _state(t + 12, a, "ALIGN_WITH_ROBOT", "SEARCH_FOR_PIECE"),
                 _state(t + 12, b, "ALIGN_WITH_ROBOT", "SEARCH_FOR_PIECE"),
                 _bar(t + 12, a, 0, "unlock"), _bar(t + 12, b, 1, "unlock")]
        t += 20.0
    tmp_path.mkdir()
    ev = _events(rows)
    ev["kind"] = ev["kind"].astype(str)
    ev.to_csv(tmp_path / "events.csv", index=False)
    summary = {"robots": 2 * meetings, "pieces": {"1": 1, "2": 1, "3": 1, "4": 1},
               "arena_radius": 0.9, "strategy": "planned", "sim_time_s": t}
    (tmp_path / "summary.json").write_text(json.dumps(summary))
    return tmp_path


def test_calibrate_uses_the_measured_factor_above_its_meeting_threshold(tmp_path):
    from reactions.phase_model import MIN_PARTNER_MEETINGS, calibrate

    many = _planned_run(tmp_path / "many", MIN_PARTNER_MEETINGS)
    model = calibrate([many], bootstrap=20)
    pc = model.partner_check
    assert pc["meetings"] == MIN_PARTNER_MEETINGS and pc["used"] is True
    geo = Geometry()
    expected = 1 / (5.0 * geo.geometric_pairing_rate(hexagon_area(0.9)))  # 1 per 5 pair-s
    assert model.params.geometry.pairing_factor == pytest.approx(expected)
    off = calibrate([many], bootstrap=20, measure_pairing=False)
    assert off.params.geometry.pairing_factor == 1.0 and off.partner_check["used"] is False
    few = calibrate([_planned_run(tmp_path / "few", 3)], bootstrap=20)
    assert few.partner_check["used"] is False and few.params.geometry.pairing_factor == 1.0


def test_bad_partner_check_in_a_model_file_is_named(tmp_path):
    from reactions.phase_model import nominal_model

    text = model_to_toml(nominal_model())
    for bad, what in (("factor = true", "partner_check.factor"),
                      ("factor_ci95 = [0.6, \"x\"]", "factor_ci95"),
                      ("used = \"false\"", "partner_check.used"),
                      ("meetings = \"many\"", "partner_check.meetings")):
        path = tmp_path / "m.toml"
        path.write_text(text + f"\n[partner_check]\n{bad}\n")
        with pytest.raises(ReactionsError, match=what):
            load_model(path)
    path.write_text(text.replace("pairing_factor = 1.0", "pairing_factor = 0.0"))
    with pytest.raises(ReactionsError, match="model file: geometry"):
        load_model(path)
    old = "\n".join(line for line in text.splitlines() if "_factor" not in line)
    path.write_text(old + "\n")  # a version-2 file without the factors
    assert load_model(path).params.geometry.pairing_factor == 1.0


def test_bond_factors_split_the_pairs_by_their_bond():
    from reactions.partner_search import bond_factors

    # bond 0 (1+2->5): every pair meets after 10 s; bond 1 (3+4->6): 2 of 4 pairs, 40 s each
    quick = [[10.0, 1.0, 1.0, 0.0]] * 4
    slow = [[40.0, 1.0, 1.0, 1.0]] * 2 + [[40.0, 0.0, 1.0, 1.0]] * 2
    runs = [np.array(quick + slow)] * 3
    got = bond_factors(runs, [0.1] * 3, PLAN, after_s=0.0, bootstrap=20)
    assert list(got) == [b.name for b in PLAN.bonds]
    assert got["1+2->5"].factor == pytest.approx(4 / (40.0 * 0.1))
    assert got["3+4->6"].factor == pytest.approx(2 / (160.0 * 0.1))
    assert got["1+2->5"].meetings == 12 and got["3+4->6"].meetings == 6
    assert math.isnan(got["5+6->7"].factor)  # never co-searching
    pooled = pairing_factor(runs, [0.1] * 3, after_s=0.0, bootstrap=20)
    assert pooled.factor == pytest.approx(6 / (200.0 * 0.1))
    with pytest.raises(ReactionsError, match="bond column"):
        bond_factors([np.array([[10.0, 1.0, 1.0]])], [0.1], PLAN)


def test_each_bond_gets_its_own_contact_factor():
    area = hexagon_area(0.9)
    base = _stochastic_rates(Geometry(), "name")
    mixed = _stochastic_rates(Geometry(contact_factor=0.5, bond_contact_factors=(
        ("1+2->5", 0.1), ("7+2->8", 2.0))), "name")
    names = [b.name for b in PLAN.bonds]
    want = {"1+2->5": 0.1, "3+4->6": 0.5, "5+6->7": 0.5, "7+2->8": 2.0}
    for name in names:
        assert mixed[name] == pytest.approx(want[name] * base[name]), name
    for name in set(base) - set(names):
        assert mixed[name] == base[name], name
    geo = Geometry(bond_contact_factors=(("3+4->6", 0.25),))
    touch = geo.geometric_contact_rate(area)
    assert geo.contact_rate(area, "3+4->6") == pytest.approx(0.25 * touch)
    assert geo.contact_rate(area) == geo.geometric_contact_rate(area)
    with pytest.raises(NetworkError, match="bond_contact_factors"):
        Geometry(bond_contact_factors=(("1+2->5", 0.0),))
    with pytest.raises(NetworkError, match="distinct"):
        Geometry(bond_contact_factors=(("1+2->5", 1.0), ("1+2->5", 2.0)))


def test_model_file_keeps_the_bond_factors_and_their_record(tmp_path):
    from reactions.phase_model import nominal_model

    model = nominal_model(strategy="stochastic")
    geo = Geometry(contact_factor=0.3, bond_contact_factors=(("1+2->5", 0.05), ("3+4->6", 0.2),
                                                             ("5+6->7", 0.6), ("7+2->8", 1.1)))
    bonds = {b.name: {"factor": f, "factor_ci95": [f / 2, 2 * f], "meetings": 12,
                      "exposure_pair_s": 1000.0, "expected": 12 / f}
             for b, (_, f) in zip(PLAN.bonds, geo.bond_contact_factors, strict=True)}
    model = type(model)(model.plan, model.strategy, PhaseParameters(model.params.phases, geo),
                        partner_check={"constant": "contact_factor", "factor": 0.3,
                                       "meetings": 48, "used": True, "bonds_used": True,
                                       "bonds": bonds})
    path = save_model(model, tmp_path / "m.toml")
    again = load_model(path)
    assert again.params.geometry.bond_contact_factors == geo.bond_contact_factors
    assert again.partner_check["bonds"]["1+2->5"]["factor_ci95"] == [0.025, 0.1]
    assert model_to_toml(again) == model_to_toml(model)
    text = path.read_text()
    for bad, what in (('"9+9->18" = 1.0', "bond_contact_factors names"),
                      ('"1+2->5" = "x"', r"bond_contact_factors\.1\+2->5")):
        path.write_text(text.replace('"1+2->5" = 0.05', bad))
        with pytest.raises(ReactionsError, match=what):
            load_model(path)
    path.write_text(text.replace("[partner_check.bonds.\"3+4->6\"]\nfactor = 0.2",
                                 "[partner_check.bonds.\"3+4->6\"]\nfactor = false"))
    with pytest.raises(ReactionsError, match=r"partner_check\.bonds\.3\+4->6\.factor"):
        load_model(path)


def test_bond_factors_are_used_only_when_every_bond_has_enough_meetings():
    from reactions.phase_model import MIN_BOND_MEETINGS, bond_factors_to_use

    ok = {"a": {"factor": 0.5, "meetings": MIN_BOND_MEETINGS},
          "b": {"factor": 2.0, "meetings": 40}}
    assert bond_factors_to_use(ok) == (("a", 0.5), ("b", 2.0))
    few = {"factor": 1.0, "meetings": MIN_BOND_MEETINGS - 1}
    assert bond_factors_to_use({**ok, "c": few}) == ()
    assert bond_factors_to_use({**ok, "c": {"factor": math.nan, "meetings": 50}}) == ()
    assert bond_factors_to_use({}) == ()


def _stochastic_run(tmp_path, meetings: int):
    """A stochastic run folder: ``meetings`` times a 1 and a 2 bond after 10 s together."""
    import json

    rows, t = [], 0.0
    for k in range(meetings):
        a, b, qa, qb = 2 * k, 2 * k + 1, k, meetings + k  # pieces: the 1s, then the 2s
        rows += [_bar(t, a, qa), _bar(t, b, qb),
                 _state(t + 1, a, "ROTATE_PIECE", "SEARCH_FOR_ROBOT"),
                 _state(t + 1, b, "ROTATE_PIECE", "SEARCH_FOR_ROBOT"),
                 _state(t + 11, b, "SEARCH_FOR_ROBOT", "SEPARATE_ROBOTS"),
                 {"time_s": t + 11, "kind": "lock", "piece": qa, "other_piece": qb,
                  "magnet": "side"},
                 _bar(t + 11, b, qb, "unlock"),
                 _state(t + 13, b, "SEPARATE_ROBOTS", "SEARCH_FOR_PIECE")]
        t += 20.0
    tmp_path.mkdir()
    ev = _events(rows)
    ev["kind"] = ev["kind"].astype(str)
    ev.to_csv(tmp_path / "events.csv", index=False)
    summary = {"robots": 2 * meetings, "pieces": {"1": meetings, "2": meetings},
               "arena_radius": 0.9, "strategy": "stochastic", "sim_time_s": t,
               "scenario": {"bond_prob": 0.5}}
    (tmp_path / "summary.json").write_text(json.dumps(summary))
    return tmp_path


def test_calibrate_stochastic_uses_the_pooled_factor_when_a_bond_has_too_few_meetings(tmp_path):
    from reactions.phase_model import MIN_PARTNER_MEETINGS, calibrate

    model = calibrate([_stochastic_run(tmp_path / "run", MIN_PARTNER_MEETINGS)], bootstrap=20)
    pc = model.partner_check
    assert model.strategy == "stochastic" and pc["after_s"] == 0.0
    assert pc["meetings"] == MIN_PARTNER_MEETINGS and pc["used"] is True
    assert pc["bonds"]["1+2->5"]["meetings"] == MIN_PARTNER_MEETINGS
    assert pc["bonds"]["3+4->6"]["meetings"] == 0 and pc["bonds_used"] is False
    geo = Geometry()
    # one bond per 10 pair-s, at the contact constant times p = 0.5
    expected = 1 / (10.0 * 0.5 * geo.geometric_contact_rate(hexagon_area(0.9)))
    assert model.params.geometry.contact_factor == pytest.approx(expected)
    assert model.params.geometry.bond_contact_factors == ()


def _class_pairs(rng, n_pairs, k, phi, betas, g):
    """Co-searching pairs whose meetings follow the fresh/settled hazard exactly (thinned)."""
    rows = []
    for i in range(n_pairs):
        j = i % len(betas)
        a0, b0, cap = rng.uniform(0, 100), rng.uniform(0, 100), rng.uniform(10, 300)
        t, met = 0.0, 0.0
        # hazard is at most betas[j] * g: thin a Poisson stream at that rate
        while True:
            t += rng.exponential(1 / (betas[j] * g))
            if t >= cap:
                t = cap
                break
            fa, fb = math.exp(-k * (a0 + t)), math.exp(-k * (b0 + t))
            if rng.random() < 1 - (1 - phi) * (1 - fa) * (1 - fb):
                met = 1.0
                break
        rows.append((t, met, 1.0, float(j), a0, b0))
    return np.array(rows)


def test_carrier_classes_recover_the_rates_that_made_the_meetings():
    from reactions.partner_search import carrier_classes

    rng = np.random.default_rng(3)
    k, phi, betas, g = 0.02, 0.2, (0.5, 2.0), 0.01
    runs = [_class_pairs(rng, 400, k, phi, betas, g) for _ in range(10)]
    fit = carrier_classes(runs, [g] * 10, PLAN, bootstrap=10)
    assert fit.settle_rate == pytest.approx(k, rel=0.35)
    assert fit.settled_factor == pytest.approx(phi, rel=0.35)
    assert fit.bond_factors["1+2->5"] == pytest.approx(0.5, rel=0.2)
    assert fit.bond_factors["3+4->6"] == pytest.approx(2.0, rel=0.2)
    lo, hi = fit.ci95["settled_factor"]
    assert lo < fit.settled_factor < hi
    assert fit.log_likelihood - fit.log_likelihood_one_class > 10  # the classes are real
    assert fit.meetings["5+6->7"] == 0 and fit.bond_factors["5+6->7"] == 0.0
    # meetings at one constant hazard: no gain from the classes
    flat = [_class_pairs(rng, 400, k, 1.0, betas, g) for _ in range(10)]
    same = carrier_classes(flat, [g] * 10, PLAN, bootstrap=2)
    assert same.log_likelihood - same.log_likelihood_one_class < 3.0
    with pytest.raises(ReactionsError, match="bond and age"):
        carrier_classes([np.array([[10.0, 1.0, 1.0, 0.0]])], [g], PLAN, bootstrap=2)


def test_settled_carriers_in_the_stochastic_network():
    from reactions.phase_network import carrying, settled

    area = hexagon_area(0.9)
    counts = PLAN.puzzles_worth(1)
    geo = Geometry(settle_rate=0.02, settled_factor=0.25)
    net = phase_network(PLAN, PhaseParameters({}, geo), 4, counts, area,
                        strategy="stochastic", detachment_rate=1e-3).network
    rx = {(tuple(sorted(s for s, _ in r.reactants)), r.name): r.rate for r in net.reactions}
    assert rx[((carrying("1"),), "settle_1")] == 0.02
    touch = geo.contact_rate(area, "1+2->5") * 0.5
    assert rx[(tuple(sorted([carrying("1"), carrying("2")])), "1+2->5")] == pytest.approx(touch)
    assert rx[(tuple(sorted([settled("1"), carrying("2")])), "1+2->5")] == pytest.approx(touch)
    assert rx[(tuple(sorted([carrying("1"), settled("2")])), "1+2->5")] == pytest.approx(touch)
    assert rx[(tuple(sorted([settled("1"), settled("2")])), "1+2->5")] == pytest.approx(
        0.25 * touch)
    # a carried product that breaks: its keeper begins a fresh search, from either class
    breaks = [r for r in net.reactions if r.name == "1+2->5_break_carried"]
    assert sorted(r.reactants[0][0] for r in breaks) == [carrying("5"), settled("5")]
    assert all(dict(r.products).get(carrying("1")) == 1 for r in breaks)
    plain = phase_network(PLAN, PhaseParameters({}, Geometry()), 4, counts, area,
                          strategy="stochastic").network
    assert not any(s.startswith("settled_") for s in plain.species)
    with pytest.raises(NetworkError, match="settle_rate"):
        Geometry(settle_rate=-1.0)
    with pytest.raises(NetworkError, match="settled_factor"):
        Geometry(settled_factor=0.0)


def test_model_file_keeps_the_carrier_classes(tmp_path):
    from reactions.phase_model import classes_to_use, nominal_model

    model = nominal_model(strategy="stochastic")
    geo = Geometry(settle_rate=0.02, settled_factor=0.2,
                   bond_contact_factors=(("1+2->5", 0.4), ("3+4->6", 0.5)))
    classes = {"settle_rate": 0.02, "settle_rate_ci95": [0.01, 0.03], "settled_factor": 0.2,
               "settled_factor_ci95": [0.1, 0.3], "bond_factors": {"1+2->5": 0.4, "3+4->6": 0.5},
               "bond_factors_ci95": {"1+2->5": [0.3, 0.6], "3+4->6": [0.4, 0.7]},
               "log_likelihood": -300.0, "log_likelihood_one_class": -330.0, "bootstrap": 20,
               "used": True}
    model = type(model)(model.plan, model.strategy, PhaseParameters(model.params.phases, geo),
                        partner_check={"constant": "contact_factor", "factor": 0.3,
                                       "classes": classes})
    path = save_model(model, tmp_path / "m.toml")
    again = load_model(path)
    assert again.params.geometry.settle_rate == 0.02
    assert again.params.geometry.settled_factor == 0.2
    assert again.partner_check["classes"] == classes
    assert model_to_toml(again) == model_to_toml(model)
    assert classes_to_use(classes) and not classes_to_use({**classes, "log_likelihood": -329.0})
    text = path.read_text()
    path.write_text(text.replace("settled_factor_ci95 = [0.1, 0.3]", "settled_factor_ci95 = 3"))
    with pytest.raises(ReactionsError, match="settled_factor_ci95"):
        load_model(path)
    path.write_text(text.replace("settle_rate = 0.02\n", "settle_rate = -0.02\n", 1))
    with pytest.raises(ReactionsError, match="settle_rate"):
        load_model(path)


def test_partner_summary_names_the_constants_the_model_uses():
    from reactions.phase_model import nominal_model, partner_summary

    def model(strategy, geo, check):
        m = nominal_model(strategy=strategy)
        return type(m)(m.plan, strategy, PhaseParameters(m.params.phases, geo),
                       partner_check=check)

    measured = {"used": True, "factor_ci95": [0.5, 0.9], "meetings": 136}
    text = partner_summary(model("planned", Geometry(pairing_factor=0.685), measured))
    assert "pairing_factor 0.685 [0.5, 0.9]" in text and "136 meetings" in text
    assert "geometric pairing" in partner_summary(nominal_model())
    classes = {"settle_rate_ci95": [0.01, 0.03], "settled_factor_ci95": [0.1, 0.3]}
    geo = Geometry(settle_rate=0.02, settled_factor=0.2,
                   bond_contact_factors=(("1+2->5", 0.4), ("3+4->6", 0.5)))
    text = partner_summary(model("stochastic", geo, {"classes": classes}))
    assert "settle_rate 0.02/s [0.01, 0.03]" in text and "1+2->5 0.4, 3+4->6 0.5" in text
    text = partner_summary(model("stochastic", Geometry(bond_contact_factors=(("1+2->5", 0.4),)),
                                 {}))
    assert text == "contacts: one factor per bond: 1+2->5 0.4"
    assert "contact_factor 0.2 [0.5, 0.9]" in partner_summary(
        model("stochastic", Geometry(contact_factor=0.2), measured))


def test_carrier_classes_of_robots_that_keep_their_class_are_close_but_biased():
    """The fit's hazard averages the classes (a pseudo-likelihood): pairs whose robots
    keep their class through the pair give a settling rate somewhat too high."""
    from reactions.partner_search import carrier_classes

    rng = np.random.default_rng(5)
    k, phi, beta, g = 0.02, 0.2, 1.0, 0.01
    runs = []
    for _ in range(10):
        rows = []
        for _ in range(400):
            a0, b0, cap = rng.uniform(0, 100), rng.uniform(0, 100), rng.uniform(10, 300)
            # each robot settles at its own time; both settled from tau on (pair time)
            tau = max(rng.exponential(1 / k) - a0, rng.exponential(1 / k) - b0, 0.0)
            h = beta * g
            t = rng.exponential(1 / h)
            if t > tau:  # the fresh stretch passed without a meeting: the settled rate
                t = tau + rng.exponential(1 / (h * phi))
            met = float(t < cap)
            rows.append((min(t, cap), met, 1.0, 0.0, a0, b0))
        runs.append(np.array(rows))
    fit = carrier_classes(runs, [g] * 10, PLAN, bootstrap=2)
    assert k <= fit.settle_rate <= 1.6 * k
    assert 0.75 * phi <= fit.settled_factor <= 1.05 * phi
    assert fit.bond_factors["1+2->5"] == pytest.approx(beta, rel=0.2)
