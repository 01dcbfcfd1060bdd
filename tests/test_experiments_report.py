"""The HTML report: one self-contained offline page from a results folder."""

from __future__ import annotations

import json

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pandas as pd
import pytest

from experiments.errors import ConfigError
from experiments.report import build_report


def test_report_embeds_figures_and_tables(tmp_path):
    sub = tmp_path / "exp2"
    sub.mkdir()
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    fig.savefig(sub / "curve.png")
    plt.close(fig)
    pd.DataFrame({"robots": [4, 8], "yield": [0.5, 0.75]}).to_csv(sub / "final.csv", index=False)
    pd.DataFrame({"run": range(100), "x": range(100)}).to_parquet(sub / "long.parquet")
    (sub / "findings.json").write_text(json.dumps(
        {"title": "T <b>", "findings": ["yield rises"], "metrics": {"a": 0.5}}))
    (sub / "parts").mkdir()
    (sub / "parts" / "hidden.csv").write_text("secret\n1\n")
    page = build_report(tmp_path)
    assert page == tmp_path / "report.html"
    html = page.read_text()
    assert "data:image/png;base64," in html
    assert "yield rises" in html and "T &lt;b&gt;" in html
    assert "0.75" in html and "100 rows" in html and "first 40 shown" in html
    assert "secret" not in html
    assert "<script" not in html and "http://" not in html and "https://" not in html


def test_report_errors(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        build_report(tmp_path / "missing")
    with pytest.raises(ConfigError, match="holds no"):
        build_report(tmp_path)
