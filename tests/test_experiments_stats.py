"""experiments.stats: every finding an estimate with a seeded 95% interval, or marked."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from experiments import stats as st

KEYS = {"text", "estimate", "ci_low", "ci_high", "n", "method", "status"}


def _yields(p, n, seed):
    return np.random.default_rng(seed).binomial(2, p, n) / 2


def test_mean_finding_has_an_interval_around_the_mean_and_is_deterministic():
    x = _yields(0.7, 30, 1)
    a, b = st.mean_finding("mean yield", x, bounded=(0, 1)), st.mean_finding("mean yield", x,
                                                                            bounded=(0, 1))
    assert KEYS <= set(a) and a["status"] == "ok" and a["n"] == 30
    assert a["estimate"] == pytest.approx(x.mean())
    assert a["ci_low"] < a["estimate"] < a["ci_high"]
    assert json.dumps(a) == json.dumps(b)
    assert "95% CI" in a["text"] and "n=30" in a["text"] and "BCa" in a["method"]


def test_interval_covers_the_true_mean_in_most_samples():
    hits = sum(st.mean_finding(f"m{i}", _yields(0.6, 30, i))["ci_low"] <= 0.6
               <= st.mean_finding(f"m{i}", _yields(0.6, 30, i))["ci_high"] for i in range(40))
    assert hits >= 32  # 95% nominal; 32 of 40 has probability < 1e-3 of failing


def test_all_zero_yields_are_no_completions_never_a_number_with_nan():
    smoke = st.mean_finding("yield", [0.0, 0.0], smoke=True)
    assert smoke["status"] == "no completions: smoke run" and smoke["estimate"] is None
    assert "nan" not in smoke["text"] and "not a result" in smoke["text"]
    full = st.mean_finding("yield", np.zeros(30), bounded=(0, 1))
    assert full["status"] == "no completions" and full["ci_high"] == pytest.approx(
        st.wilson(0, 30)[1])


def test_too_few_replicates_is_not_a_result():
    f = st.mean_finding("yield", [0.5, 1.0, 0.0])
    assert f["status"].startswith("too few replicates") and f["ci_low"] is None
    assert "not a result" in f["text"]


def test_every_replicate_at_one_gets_the_wilson_bound():
    f = st.mean_finding("yield", np.ones(30), bounded=(0, 1))
    assert f["status"] == "ok" and f["ci_high"] == 1.0
    assert f["ci_low"] == pytest.approx(st.wilson(30, 30)[0]) and "Wilson" in f["method"]


def test_wilson_matches_the_formula():
    lo, hi = st.wilson(28, 30)
    assert lo == pytest.approx(0.7868, abs=1e-3) and hi == pytest.approx(0.9815, abs=1e-3)
    with pytest.raises(ValueError):
        st.wilson(0, 0)


def test_difference_interval_excludes_zero_for_a_clear_difference():
    f = st.difference_finding("a minus b", _yields(0.95, 30, 2), _yields(0.3, 30, 3))
    assert f["status"] == "ok" and 0 < f["ci_low"] < f["estimate"] < f["ci_high"]
    g = st.difference_finding("a minus b", _yields(0.5, 30, 4), _yields(0.5, 30, 5))
    assert g["ci_low"] < 0 < g["ci_high"]


def test_zero_crossing_interpolates():
    assert st.zero_crossing(np.array([0, 1, 2]), np.array([0.4, 0.2, -0.2])) == 1.5
    assert st.zero_crossing(np.array([0, 1]), np.array([-0.1, 0.3])) == 0
    assert math.isinf(st.zero_crossing(np.array([0, 1]), np.array([0.1, 0.3])))


def test_crossover_located_with_an_interval():
    levels = [0.0, 0.1, 0.3, 0.5]
    planned = [_yields(p, 30, 10 + i) for i, p in enumerate((1.0, 0.95, 0.7, 0.4))]
    stoch = [_yields(p, 30, 20 + i) for i, p in enumerate((0.5, 0.55, 0.6, 0.7))]
    f = st.crossover_finding("crossover", levels, planned, stoch)
    assert f["status"] == "ok" and 0.1 < f["estimate"] < 0.5
    assert f["ci_low"] <= f["estimate"] and (f["ci_high"] is None or f["ci_high"] >= f["estimate"])
    assert "reaches 0" in f["text"]


def test_crossover_excluded_over_the_range():
    levels = [0.0, 0.25, 0.5]
    planned = [_yields(0.95, 30, 30 + i) for i in range(3)]
    stoch = [_yields(0.2, 30, 40 + i) for i in range(3)]
    f = st.crossover_finding("crossover", levels, planned, stoch)
    assert f["crossover"] == "excluded" and f["ci_low"] > 0
    assert "excluded over 0 to 0.5" in f["text"]


def test_crossover_of_a_smoke_run_is_not_a_result():
    f = st.crossover_finding("crossover", [0, 1], [[0.0], [0.0]], [[0.0], [0.0]], smoke=True)
    assert f["status"] == "no completions: smoke run" and f["estimate"] is None


def test_median_and_proportion():
    t = np.random.default_rng(7).exponential(100, 40)
    m = st.median_finding("median completion", t)
    assert m["estimate"] == pytest.approx(np.median(t))
    assert m["ci_low"] < m["estimate"] < m["ci_high"]
    p = st.proportion_finding("completed", 28, 30)
    assert p["estimate"] == pytest.approx(28 / 30) and "28 of 30" in p["text"]


def test_interval_finding_states_its_interval_or_why_it_is_not_a_result():
    ok = st.interval_finding("a ratio", 0.9, 0.8, 1.0, 30, "bootstrap", quantity="q")
    assert ok["status"] == st.OK and "95% CI 0.8 to 1; n=30" in ok["text"]
    assert ok["quantity"] == "q" and (ok["ci_low"], ok["ci_high"]) == (0.8, 1.0)
    few = st.interval_finding("a ratio", 0.9, 0.8, 1.0, 3, "bootstrap")
    assert few["status"] != st.OK and "not a result" in few["text"]
    smoke = st.interval_finding("a ratio", 0.9, 0.8, 1.0, 30, "bootstrap", smoke=True)
    assert smoke["status"] == st.SMOKE
    none = st.interval_finding("a share", math.nan, math.nan, math.nan, 30, "bootstrap",
                               why_undefined="no attempts")
    assert none["estimate"] is None and "no attempts" in none["text"]
    assert not st.is_result(none) and st.is_result(ok)
