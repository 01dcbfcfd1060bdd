"""experiments.findings_text: the docs' findings are generated from the finding objects."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pytest

from experiments import findings_text as ft
from experiments import stats as st
from experiments.exp_common import write_findings


def _results(root):
    for number, values in ((2, [0.5, 1.0] * 15), (1, [1.0] * 30)):
        folder = root / f"exp{number}"
        folder.mkdir(parents=True)
        fig, ax = plt.subplots()
        ax.plot([0, 1])
        fig.savefig(folder / "fig.png")
        plt.close(fig)
        findings = [st.mean_finding(f"mean yield {number}", values, bounded=(0, 1)),
                    st.mean_finding("nothing", [0.0] * 30),
                    st.mean_finding("smoke", [0.0, 0.0], smoke=True)]
        write_findings(folder, f"Experiment {number}: t{number}", "s", findings, {},
                       question=f"q{number}?", small=False, figures=["fig.png"])
    return root


def test_markdown_states_results_with_intervals_in_experiment_order(tmp_path):
    text = ft.findings_markdown(_results(tmp_path / "r"))
    assert text.index("Experiment 1") < text.index("Experiment 2")
    assert "mean yield 2: 0.75 (95% CI" in text and "n=30" in text and "BCa" in text
    assert "no replicate completed a product" in text  # no completions, full run: stated so
    assert "smoke:" not in text and "1 further finding(s) are not results" in text


def test_update_replaces_only_the_marked_block_and_links_figures(tmp_path):
    results = _results(tmp_path / "r")
    doc = tmp_path / "docs" / "x.md"
    doc.parent.mkdir()
    doc.write_text(f"head\n{ft.BEGIN}\nold\n{ft.END}\ntail\n")
    assert ft.main([str(results), "--update", str(doc), "--figures",
                    str(tmp_path / "docs" / "img")]) == 0
    out = doc.read_text()
    assert out.startswith("head\n") and out.endswith(f"{ft.END}\ntail\n") and "old" not in out
    assert "![Experiment 1: t1](img/exp1_fig.png)" in out
    assert (tmp_path / "docs" / "img" / "exp1_fig.png").is_file()


def test_missing_markers_and_folders_are_one_line_errors(tmp_path, capsys):
    results = _results(tmp_path / "r")
    bare = tmp_path / "bare.md"
    bare.write_text("no markers\n")
    assert ft.main([str(results), "--update", str(bare)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "markers" in err
    assert ft.main([str(tmp_path / "nowhere")]) == 2
    (tmp_path / "empty").mkdir()
    with pytest.raises(ft.FindingsTextError, match="holds no"):
        ft.findings_markdown(tmp_path / "empty")


def test_a_figure_named_after_its_folder_is_not_prefixed_twice(tmp_path):
    results = _results(tmp_path / "r")
    folder = results / "exp1"
    (folder / "fig.png").rename(folder / "exp1_curves.png")
    import json

    data = json.loads((folder / "findings.json").read_text())
    data["figures"] = ["exp1_curves.png"]
    (folder / "findings.json").write_text(json.dumps(data))
    copies = ft.copy_figures(results, tmp_path / "img")
    assert copies[folder].name == "exp1_curves.png"
    assert copies[results / "exp2"].name == "exp2_fig.png"
