"""Parameter groups of phase models, and the geometry-only model's gap table."""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd
import pytest

from reactions.errors import ReactionsError
from reactions.phase_groups import GEOMETRY_GROUPS, GROUPS, PHASE_GROUPS, with_groups
from reactions.phase_model import nominal_model, predict
from reactions.phase_network import ALL_PHASES, Phase, PhaseParameters

MEASURED = dataclasses.replace(
    nominal_model(),
    params=PhaseParameters(
        {name: Phase(0.8, 0.5 + 0.1 * i, 0.5, 1.0, 1.0) for i, name in enumerate(ALL_PHASES)},
        dataclasses.replace(nominal_model().params.geometry, pairing_factor=0.5,
                            settle_rate=0.02, settled_factor=0.3)))


def test_every_phase_is_in_exactly_one_group():
    names = [n for group in PHASE_GROUPS.values() for n in group]
    assert sorted(names) == sorted(ALL_PHASES)
    assert set(GROUPS) == set(PHASE_GROUPS) | set(GEOMETRY_GROUPS)


def test_a_phase_group_takes_those_phases_and_nothing_else():
    nominal = nominal_model()
    mixed = with_groups(nominal, MEASURED, ["pairing_outcome"])
    assert mixed.params.phase("PAIRING") == MEASURED.params.phase("PAIRING")
    for name in ALL_PHASES:
        if name != "PAIRING":
            assert mixed.params.phase(name) == nominal.params.phase(name)
    assert mixed.params.geometry == nominal.params.geometry
    assert mixed.plan is nominal.plan and mixed.strategy == nominal.strategy
    assert nominal.params.phase("PAIRING").p_success == 1.0  # the base is not changed


def test_the_partner_search_group_takes_the_encounter_factors_only():
    mixed = with_groups(nominal_model(), MEASURED, ["partner_search"])
    geo = mixed.params.geometry
    assert (geo.pairing_factor, geo.settle_rate, geo.settled_factor) == (0.5, 0.02, 0.3)
    assert geo.radio_range == MEASURED.params.geometry.radio_range
    assert mixed.params.phases == nominal_model().params.phases


def test_every_group_taken_gives_the_donor_s_predictions():
    mixed = with_groups(nominal_model(), MEASURED, GROUPS)
    a = predict(mixed, 3, puzzles=1, t_end=200.0, points=5, method="ode")
    b = predict(MEASURED, 3, puzzles=1, t_end=200.0, points=5, method="ode")
    np.testing.assert_array_equal(a.completed_mean, b.completed_mean)
    c = predict(nominal_model(), 3, puzzles=1, t_end=200.0, points=5, method="ode")
    assert not np.allclose(a.completed_mean, c.completed_mean)


def test_an_unknown_group_is_named():
    with pytest.raises(ReactionsError, match=r"'pickup'.*valid: pick_up"):
        with_groups(nominal_model(), MEASURED, ["pickup"])


def test_gap_table_rows_and_their_direction(tmp_path):
    """On synthetic replicates: one row per variant, the two pure models at the ends."""
    from experiments import exp_models, nominal_gap
    from experiments import model_compare as mc
    from reactions.phase_model import save_model

    model_file = save_model(MEASURED, tmp_path / "model.toml")
    times = np.linspace(0.0, 400.0, 21)
    rng = np.random.default_rng(1)
    curves = np.minimum(1.0, np.floor(np.clip(times[None, :] / 80.0 + rng.normal(0, 0.3, (12, 1)),
                                              0, None)))
    pop = mc.Population(robots=3, puzzles=1, area=2.1, circumradius=0.9, times=times,
                        species_mean=pd.DataFrame(), finals_mean=curves.mean(axis=0),
                        finals_sd=curves.std(axis=0), possible=1, replicates=12)
    sim = exp_models.SimPopulation(pop, None, curves, np.full((12, 1), np.nan))
    table = nominal_gap.gap_table(model_file, [(sim, "test")], bootstrap=50, workers=1)
    assert list(table["variant"]) == [v[0] for v in nominal_gap.variants()]
    rows = table.set_index("variant")
    # the measured model is slower than the geometry-only one (failures, slower search)
    assert rows.loc["calibrated", "t_half_ratio"] > rows.loc["geometry only", "t_half_ratio"]
    assert (rows["t_half_ratio_lo"] <= rows["t_half_ratio_hi"]).all()
    findings = nominal_gap.gap_findings(table, small=False)
    assert len(findings) == len(nominal_gap.KEY_TAKEN["planned"])
    assert all("n=12" in f["text"] and "95% CI" in f["text"] for f in findings)
    path = nominal_gap.write_gap(table, tmp_path)
    assert pd.read_csv(path).shape[0] == len(table)
