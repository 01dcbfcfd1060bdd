"""The HTML report: contents, questions, answers with intervals, linked figures and data."""

from __future__ import annotations

import json

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pandas as pd
import pytest

from experiments import stats as st
from experiments.errors import ConfigError
from experiments.exp_common import write_findings
from experiments.report import build_report, report_size


def _figure(path):
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    fig.savefig(path)
    plt.close(fig)


def _experiment(folder, title, smoke=False):
    folder.mkdir(parents=True)
    _figure(folder / "curve.png")
    pd.DataFrame({"robots": [4, 8], "yield": [0.5, 0.75]}).to_csv(folder / "final.csv",
                                                                  index=False)
    (folder / "sweep.toml").write_text("name = 'x'\n")
    (folder / "sweep").mkdir()
    (folder / "sweep" / "sweep.json").write_text('{"secret": "raw sweep dump"}')
    pd.DataFrame({"run": range(100), "x": range(100)}).to_parquet(
        folder / "sweep" / "replicates.parquet")
    result = st.mean_finding("mean <final> yield", [0.5, 1.0] * 15, bounded=(0, 1))
    nothing = st.mean_finding("mean yield, 4 robots", [0.0, 0.0], smoke=True)
    write_findings(folder, title, "a grid", [result, nothing], {"a": 0.5},
                   question="Does it <assemble>?", small=smoke, figures=["curve.png"],
                   data=["final.csv"], configs=["sweep.toml"])


def test_report_has_contents_questions_answers_and_links(tmp_path):
    _experiment(tmp_path / "exp2", "Experiment 2: populations")
    _experiment(tmp_path / "exp1", "Experiment 1: report", smoke=True)
    page = build_report(tmp_path)
    assert page == tmp_path / "report.html"
    text = page.read_text()
    assert text.index("<nav>") < text.index("<section")
    assert text.index("Experiment 1: report") < text.index("Experiment 2: populations")
    assert "Does it &lt;assemble&gt;?" in text and "mean &lt;final&gt; yield" in text
    assert "95% CI" in text and "n=30" in text and "BCa" in text
    assert "smoke test" in text and "Nothing below is a result" in text
    assert "no completions: smoke run" in text and "nan" not in text.lower().replace(
        "nanosecond", "")
    assert "src='exp1/curve.png'" in text and "href='exp1/final.csv'" in text
    assert "href='exp2/sweep.toml'" in text
    assert "raw sweep dump" not in text and "<table" not in text
    assert "<script" not in text and "http://" not in text and "https://" not in text
    assert report_size(page) < 3 * 1024 * 1024


def test_write_findings_refuses_a_file_it_does_not_hold(tmp_path):
    with pytest.raises(ValueError, match=r"missing\.png"):
        write_findings(tmp_path, "Experiment 9: x", "s", [], {}, question="q", small=True,
                       figures=["missing.png"])
    with pytest.raises(ValueError, match="lacks"):
        write_findings(tmp_path, "Experiment 9: x", "s", [{"text": "bare"}], {}, question="q",
                       small=True)


def test_plain_sweep_folders_are_listed_as_links(tmp_path):
    sub = tmp_path / "mysweep"
    sub.mkdir()
    pd.DataFrame({"a": [1]}).to_parquet(sub / "replicates.parquet")
    (sub / "parts").mkdir()
    (sub / "parts" / "hidden.csv").write_text("secret\n1\n")
    text = build_report(tmp_path).read_text()
    assert "href='mysweep/replicates.parquet'" in text and "hidden.csv" not in text
    assert "Other results" in text


def test_report_errors(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        build_report(tmp_path / "missing")
    with pytest.raises(ConfigError, match="holds no"):
        build_report(tmp_path)
    (tmp_path / "findings.json").write_text("{not json")
    with pytest.raises(ConfigError, match=r"findings\.json"):
        build_report(tmp_path)


def test_findings_json_objects_have_every_key(tmp_path):
    _experiment(tmp_path / "e", "Experiment 3: x")
    data = json.loads((tmp_path / "e" / "findings.json").read_text())
    for item in data["findings"]:
        assert {"text", "estimate", "ci_low", "ci_high", "n", "method", "status"} <= set(item)
    assert data["smoke"] is False and data["figures"] == ["curve.png"]


def _page(tmp_path):
    _experiment(tmp_path / "exp1", "Experiment 1: report")
    _experiment(tmp_path / "exp6", "Experiment 6: scale-up", smoke=True)
    return build_report(tmp_path)


def test_report_html_checks_without_a_browser(tmp_path):
    from report_checks import check_report

    parsed = check_report(_page(tmp_path))
    assert len(parsed.images) == 2 and len(parsed.nav_links) == 2


def test_report_html_check_catches_a_broken_image(tmp_path):
    from report_checks import check_report

    page = _page(tmp_path)
    (tmp_path / "exp1" / "curve.png").write_bytes(b"not a png")
    with pytest.raises(AssertionError, match="not a PNG"):
        check_report(page)


def test_report_images_load_in_headless_chromium(tmp_path):
    from report_checks import browser, images_in_browser

    exe = browser()
    if exe is None:
        pytest.skip("no chromium, chromium-browser or google-chrome on PATH "
                    "(Debian: apt-get install chromium)")
    page = _page(tmp_path)
    loaded = images_in_browser(page, exe)
    assert len(loaded) == 2
    assert all(width > 0 for width, _src in loaded), loaded
