"""The physics benchmark runs and prints the agreed JSON shape (not a timed test)."""

import json

from physics import bench


def test_bench_json_shape(capsys, monkeypatch):
    monkeypatch.setattr(bench, "_steps_for", lambda n: 20)
    bench.main(as_json=True, sizes=[4, 10])
    out = json.loads(capsys.readouterr().out)
    assert list(out) == ["rows"]
    assert [r["n"] for r in out["rows"]] == [4, 10]
    for row in out["rows"]:
        assert list(row) == ["n", "pieces", "ms_per_step", "bare_ms_per_step", "ratio", "rtf"]
        assert row["pieces"] == round(1.25 * row["n"])
        assert row["ms_per_step"] > 0 and row["bare_ms_per_step"] > 0 and row["rtf"] > 0


def test_bench_table(capsys, monkeypatch):
    monkeypatch.setattr(bench, "_steps_for", lambda n: 20)
    bench.main(sizes=[4, 10])
    assert "ratio" in capsys.readouterr().out
