"""The package's exports and the tidy tables of every solver result (``.to_pandas()``)."""

from __future__ import annotations

import importlib

import numpy as np
import pandas as pd
import pytest

import reactions


def test_every_export_resolves_and_is_listed():
    for name in reactions.__all__:
        obj = getattr(reactions, name)
        module = importlib.import_module(reactions._EXPORTS[name])
        assert obj is getattr(module, name)
    assert "solve_ode" in dir(reactions) and "write_sbml" in reactions.__all__
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        reactions.nope  # noqa: B018


@pytest.fixture(scope="module")
def small():
    """The report's plan, reversible, 3 puzzles' worth: small enough for the exact CME."""
    net = reactions.stochastic_network(reactions.report_plan(), 3, 0.5, 0.02, 0.05)
    return net, reactions.time_grid(60.0, 7)


def _check_layout(df: pd.DataFrame, net, times, columns):
    assert list(df.columns) == columns
    assert len(df) == times.size * net.n_species
    assert df["time_s"].dtype == np.float64 and df["mean"].dtype == np.float64
    assert pd.api.types.is_string_dtype(df["species"])
    assert df["species"].tolist() == list(net.species) * times.size  # time-major
    np.testing.assert_array_equal(df["time_s"].to_numpy(), np.repeat(times, net.n_species))


def test_ode_table(small):
    net, times = small
    res = reactions.solve_ode(net, times)
    df = res.to_pandas()
    _check_layout(df, net, times, ["time_s", "species", "mean"])
    wide = df.pivot(index="time_s", columns="species", values="mean")[list(net.species)]
    np.testing.assert_array_equal(wide.to_numpy(), res.counts)


def test_lna_and_cme_tables(small):
    net, times = small
    for res in (reactions.solve_lna(net, times), reactions.solve_cme(net, times)):
        df = res.to_pandas()
        _check_layout(df, net, times, ["time_s", "species", "mean", "sd"])
        np.testing.assert_array_equal(df["mean"].to_numpy(), res.mean.ravel())
        np.testing.assert_array_equal(df["sd"].to_numpy(), res.sd.ravel())


def test_ssa_table_with_quantiles(small):
    net, times = small
    res = reactions.simulate_ssa(net, times, 50, seed=2, quantiles=(0.05, 0.5, 0.95))
    df = res.to_pandas()
    _check_layout(df, net, times, ["time_s", "species", "mean", "sd", "q0.05", "q0.5", "q0.95"])
    np.testing.assert_array_equal(df["sd"].to_numpy(), res.sd.ravel())
    np.testing.assert_array_equal(df["q0.5"].to_numpy(), res.quantiles[1].ravel())
    assert (df["q0.05"] <= df["q0.5"]).all() and (df["q0.5"] <= df["q0.95"]).all()
    plain = reactions.simulate_ssa(net, times, 5, seed=2, quantiles=None).to_pandas()
    assert list(plain.columns) == ["time_s", "species", "mean", "sd"]


def test_table_matches_the_crn_command_file(small, tmp_path):
    net, times = small
    path = tmp_path / "net.toml"
    path.write_text(reactions.network_to_toml(net))
    reactions.run_crn("lna", path, 60.0, 7, 1, 0, tmp_path)
    on_disk = pd.read_csv(tmp_path / "moments.csv", dtype={"species": str})
    table = reactions.solve_lna(net, times).to_pandas()
    pd.testing.assert_frame_equal(on_disk, table, check_dtype=False, rtol=1e-12)


def test_docs_package_example_runs():
    from pathlib import Path

    text = (Path(__file__).parents[1] / "docs" / "reactions.md").read_text()
    section = text.split("Everything below is importable from `reactions`", 1)[1]
    code = section.split("```python\n", 1)[1].split("```", 1)[0]
    scope: dict = {}
    exec(compile(code, "docs/reactions.md", "exec"), scope)
    assert list(scope["ode"].columns) == ["time_s", "species", "mean"]
    assert list(scope["ssa"].columns)[:4] == ["time_s", "species", "mean", "sd"]
    assert len(scope["ssa"]) == 61 * 8
