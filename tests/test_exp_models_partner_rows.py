"""Experiment 4's locality rows for the partner search (pooled factor and carrier classes)."""

import math

from experiments.exp_models import partner_rows


def _check(factor, lo, hi, k, phi, bond):
    return {"constant": "contact_factor", "factor": factor, "factor_ci95": [lo, hi],
            "meetings": 40,
            "classes": {"settle_rate": k, "settle_rate_ci95": [k / 2, 2 * k],
                        "settled_factor": phi, "settled_factor_ci95": [phi / 2, 2 * phi],
                        "bond_factors": {"1+2->5": bond, "3+4->6": 1.0},
                        "bond_factors_ci95": {"1+2->5": [bond * 0.9, bond * 1.1],
                                              "3+4->6": [0.8, 1.2]}}}


def test_partner_rows_compare_the_factor_and_every_class_parameter():
    a = _check(0.2, 0.15, 0.3, 0.02, 0.2, 0.5)
    b = _check(0.25, 0.2, 0.35, 0.015, 0.9, 0.5)
    rows = {r[1]: r for r in partner_rows(a, b)}
    assert list(rows) == ["contact_factor", "settle_rate", "settled_factor",
                          "fresh_factor:1+2->5", "fresh_factor:3+4->6"]
    assert rows["contact_factor"][-1] and rows["settle_rate"][-1]
    assert not rows["settled_factor"][-1]  # [0.1, 0.4] against [0.45, 1.8]
    assert rows["fresh_factor:1+2->5"][2:5] == [0.5, 0.45, 0.55]


def test_partner_rows_skip_what_either_lacks():
    a = _check(0.2, 0.15, 0.3, 0.02, 0.2, 0.5)
    planned = {"factor": 0.7, "factor_ci95": [0.6, 0.8], "meetings": 100}
    assert [r[1] for r in partner_rows(planned, planned)] == ["pairing_factor"]
    assert [r[1] for r in partner_rows(a, {**a, "classes": {}})] == ["contact_factor"]
    assert partner_rows({"factor": math.nan}, a) == []
    assert partner_rows({}, {}) == []
