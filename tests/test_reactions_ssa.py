"""Exact SSA: DSMTS criteria against the exact CME, conservation, seeds, statistics.

DSMTS (Evans, Gillespie and Wilkinson 2008; docs/domain_notes.md section 6): at
every output time t and species, Z = sqrt(n) (Xbar - mu) / sigma must lie in
(-3, 3) and Y = sqrt(n / 2) (S^2 / sigma^2 - 1) in (-5, 5), with mu and sigma
from the exact CME. Points with sigma = 0 (t = 0, species that cannot yet
exist) are checked for exact equality instead. The Y bound assumes a
near-normal kurtosis; at the first output times the late species are rare
events (kurtosis in the thousands) where Y is not approximately normal, so Y
is tested where the exact kurtosis m4 / sigma^4 <= 10 (about 97% of points).

Allowed misses: the 51 x 8 points are strongly correlated (consecutive
times; species tied by conservation), so one chance excursion of the sample
mean shows up at several points together. Over 20 seeds at n = 2,000 and
10,000 a correct SSA missed at most 27 of 400 Z points (median 0) and at
most 1 Y point. We allow 8% of the points for Z (32 of 400) and 2% for Y,
and require |Z| < 6 everywhere; a 10% error in one rate constant fails by
far (checked below).
"""

from __future__ import annotations

import numpy as np
import pytest

from reactions.builders import planned_network, stochastic_network
from reactions.cme import solve_cme
from reactions.errors import SolverError
from reactions.network import ReactionNetwork
from reactions.plan import report_plan
from reactions.ssa import simulate_path, simulate_ssa, trajectory_seeds

TIMES = np.linspace(0.0, 50.0, 51)
Z_MISS_FRACTION = 0.08
Y_MISS_FRACTION = 0.02
KURTOSIS_MAX = 10.0


def _planned_10():
    return planned_network(report_plan(), 10, 0.01)


def _reversible_10():
    return stochastic_network(report_plan(), 10, 0.5, 0.02, 0.05)


def dsmts(net: ReactionNetwork, n: int, seed: int, times=TIMES, exact=None) -> dict:
    """Run n trajectories and count DSMTS misses against the exact CME."""
    exact = solve_cme(net, times) if exact is None else exact
    res = simulate_ssa(net, times, n, seed=seed)
    ok = exact.var > 1e-9
    var = np.where(ok, exact.var, 1.0)
    z = np.sqrt(n) * (res.mean - exact.mean) / np.sqrt(var)
    y = np.sqrt(n / 2) * (res.var / var - 1)
    kurt = exact.m4 / var**2
    y_ok = ok & (kurt <= KURTOSIS_MAX)
    degenerate = np.all(res.mean[~ok] == np.rint(exact.mean[~ok])) and np.all(res.var[~ok] == 0)
    return {
        "z_points": int(ok.sum()),
        "z_miss": int(np.sum(np.abs(z[ok]) >= 3)),
        "z_max": float(np.abs(z[ok]).max()),
        "y_points": int(y_ok.sum()),
        "y_miss": int(np.sum(np.abs(y[y_ok]) >= 5)),
        "degenerate_equal": bool(degenerate),
    }


def _passes(r: dict) -> bool:
    z_ok = r["z_miss"] <= Z_MISS_FRACTION * r["z_points"] and r["z_max"] < 6
    y_ok = r["y_miss"] <= Y_MISS_FRACTION * r["y_points"]
    return z_ok and y_ok and r["degenerate_equal"]


@pytest.mark.parametrize("build", [_planned_10, _reversible_10], ids=["planned", "reversible"])
def test_dsmts_ci(build):
    r = dsmts(build(), n=2000, seed=2024)
    assert r["z_points"] >= 350 and r["y_points"] >= 330
    assert _passes(r), r


@pytest.mark.slow
@pytest.mark.parametrize("build", [_planned_10, _reversible_10], ids=["planned", "reversible"])
def test_dsmts_n10000(build):
    net = build()
    exact = solve_cme(net, TIMES)
    for seed in range(5):
        r = dsmts(net, n=10_000, seed=seed, exact=exact)
        assert _passes(r), (seed, r)


def test_dsmts_detects_a_wrong_rate():
    net = _reversible_10()
    exact = solve_cme(net, TIMES)
    wrong = net.with_rates(net.rates * np.array([1.1, 1, 1, 1, 1, 1, 1, 1]))
    r = dsmts(wrong, n=2000, seed=2024, exact=exact)
    assert not _passes(r)
    assert r["z_miss"] > 0.2 * r["z_points"]


def test_dimer_and_trimer_propensities_against_cme():
    net = ReactionNetwork(["A", "B", "C"], [("2 A -> B", 0.05), ("B -> 2 A", 0.3),
                                            ("3 A -> C", 0.002), ("C -> 3 A", 0.1)],
                          {"A": 12})  # fmt: skip
    times = np.linspace(0.0, 10.0, 21)
    r = dsmts(net, n=4000, seed=7, times=times)
    assert _passes(r), r


def test_conservation_exact_on_every_path():
    plan = report_plan()
    net = stochastic_network(plan, 100, 0.7, 0.01, 0.02)
    comp = np.array([[plan.composition[s].get(b, 0) for s in net.species]
                     for b in plan.base_species])  # fmt: skip
    times = np.linspace(0, 200, 201)
    rng = np.random.default_rng(4)
    for _ in range(10):
        path = simulate_path(net, times, rng)
        assert path.dtype == np.int64 and path.min() >= 0
        np.testing.assert_array_equal(path @ comp.T, np.tile(net.initial @ comp.T, (201, 1)))


def test_seeds_deterministic_and_distinct():
    net = _reversible_10()
    a = simulate_ssa(net, TIMES, 50, seed=11)
    b = simulate_ssa(net, TIMES, 50, seed=11)
    c = simulate_ssa(net, TIMES, 50, seed=12)
    np.testing.assert_array_equal(a.mean, b.mean)
    np.testing.assert_array_equal(a.var, b.var)
    assert not np.array_equal(a.mean, c.mean)
    g1 = simulate_ssa(net, TIMES, 50, seed=np.random.default_rng(3))
    g2 = simulate_ssa(net, TIMES, 50, seed=np.random.default_rng(3))
    np.testing.assert_array_equal(g1.mean, g2.mean)
    # trajectory i depends only on its own seed word: a prefix of the ensemble is reproduced
    np.testing.assert_array_equal(trajectory_seeds(11, 50)[:20], trajectory_seeds(11, 20))


def _paths_from_logs(net, res):
    out = []
    for log in res.event_logs:
        changes = np.vstack([np.zeros(net.n_species, dtype=np.int64),
                             np.cumsum(net.stoichiometry[log.reactions], axis=0)])  # fmt: skip
        idx = np.searchsorted(log.times, res.times, side="right")
        out.append(net.initial[None, :] + changes[idx])
    return np.stack(out)


def test_event_logs_streaming_moments_and_exact_quantiles():
    net = _reversible_10()
    res = simulate_ssa(net, TIMES, 300, seed=5, event_log=True)
    paths = _paths_from_logs(net, res)
    assert res.events == sum(len(log.times) for log in res.event_logs)
    for log in res.event_logs:
        assert np.all(np.diff(log.times) >= 0) and log.times[-1] <= TIMES[-1]
    np.testing.assert_allclose(res.mean, paths.mean(axis=0), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(res.var, paths.var(axis=0, ddof=1), rtol=1e-9, atol=1e-9)
    for qi, q in enumerate(res.quantile_levels):
        expected = np.quantile(paths, q, axis=0, method="inverted_cdf")
        np.testing.assert_array_equal(res.quantiles[qi], expected)


def test_event_log_grows_past_its_first_capacity():
    net = stochastic_network(report_plan(), 50, 0.5, 0.02, 0.05)
    res = simulate_ssa(net, np.linspace(0, 100, 11), 20, seed=1, event_log=True)
    assert res.events > 4096
    assert sum(len(log.times) for log in res.event_logs) == res.events


def test_absorbing_state_fills_the_grid():
    net = _planned_10()
    res = simulate_ssa(net, np.linspace(0, 1e6, 5), 20, seed=0)
    np.testing.assert_array_equal(res.mean[-1], [0, 0, 0, 0, 0, 0, 0, 10])
    assert res.events == 20 * 40


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"trajectories": 0}, "trajectories"),
        ({"trajectories": 2.5}, "trajectories"),
        ({"seed": -1}, "seed"),
        ({"seed": "x"}, "seed"),
        ({"quantiles": (1.5,)}, "quantile"),
        ({"times": np.array([1.0, 0.5])}, "ascending"),
        ({"times": np.array([])}, "non-empty"),
    ],
)
def test_bad_arguments(kwargs, match):
    args = {"times": TIMES, "trajectories": 2, "seed": 0, **kwargs}
    with pytest.raises(SolverError, match=match):
        simulate_ssa(_planned_10(), **args)
