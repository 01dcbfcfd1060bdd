"""Failed pick-ups and pairings counted from event logs, by state and cause."""

from __future__ import annotations

import pandas as pd
import pytest

from reactions.errors import ReactionsError
from reactions.failure_causes import ANY, UNRECORDED, failure_causes


def _events(rows):
    return pd.DataFrame([(t, "robot_state", r, a, b, why) for t, r, a, b, why in rows],
                        columns=["time_s", "kind", "robot", "from_state", "to_state", "detail"])


def _run(silent: bool):
    """Two pairing attempts of one robot (one fails by silence or timeout), one pick-up."""
    rows = [(1.0, 0, "SEARCH_FOR_PIECE", "ALIGN_WITH_PIECE", ""),
            (2.0, 0, "ALIGN_WITH_PIECE", "APPROACH_PIECE", ""),
            (3.0, 0, "APPROACH_PIECE", "ROTATE_PIECE", ""),
            (4.0, 0, "ROTATE_PIECE", "SEARCH_FOR_ROBOT", ""),  # a success, not a failure
            (5.0, 0, "SEARCH_FOR_ROBOT", "ALIGN_WITH_ROBOT", ""),
            (6.0, 0, "ALIGN_WITH_ROBOT", "WAIT", ""),
            (7.0, 0, "WAIT", "SEARCH_FOR_ROBOT", "silence" if silent else "timeout"),
            (8.0, 0, "SEARCH_FOR_ROBOT", "ALIGN_WITH_ROBOT", ""),
            (9.0, 0, "ALIGN_WITH_ROBOT", "APPROACH_ROBOT", ""),
            (10.0, 0, "APPROACH_ROBOT", "SEPARATE_ROBOTS", "")]
    return _events(rows)


def test_shares_by_state_and_cause_with_run_intervals():
    table = failure_causes([_run(True), _run(True), _run(False)], bootstrap=200, seed=1)
    rows = table.set_index(["attempt", "state", "cause"])
    assert rows.loc[("pairing", "WAIT", "silence"), "failures"] == 2
    assert rows.loc[("pairing", "WAIT", "silence"), "attempts"] == 6
    assert rows.loc[("pairing", "WAIT", "silence"), "share"] == pytest.approx(1 / 3)
    assert rows.loc[("pairing", ANY, "timeout"), "share"] == pytest.approx(1 / 6)
    assert rows.loc[("pairing", ANY, ANY), "share"] == pytest.approx(0.5)
    lo, hi = rows.loc[("pairing", ANY, "silence"), ["share_lo", "share_hi"]]
    assert 0.0 <= lo <= 1 / 3 <= hi <= 0.5  # a run holds 0 or 1 of its 2 attempts
    assert rows.loc[("pick_up", ANY, ANY), ["failures", "attempts"]].tolist() == [0, 3]
    assert len(rows.loc["pick_up"]) == 1  # the pick-ups went on: no other row
    assert set(table["runs"]) == {3}


def test_attempts_that_did_not_end_are_not_counted():
    """A pairing still under way at the end, and one cut off by a breakdown."""
    rows = [(1.0, 0, "SEARCH_FOR_ROBOT", "ALIGN_WITH_ROBOT", ""),
            (2.0, 0, "ALIGN_WITH_ROBOT", "SEARCH_FOR_ROBOT", "silence"),
            (3.0, 0, "SEARCH_FOR_ROBOT", "ALIGN_WITH_ROBOT", ""),
            (4.0, 0, "ALIGN_WITH_ROBOT", "BROKEN", ""),
            (1.0, 1, "SEARCH_FOR_ROBOT", "ALIGN_WITH_ROBOT", ""),
            (2.0, 1, "ALIGN_WITH_ROBOT", "WAIT", "")]
    table = failure_causes([_events(rows)], bootstrap=10).set_index(["attempt", "state", "cause"])
    assert table.loc[("pairing", ANY, ANY), ["failures", "attempts"]].tolist() == [1, 1]


def test_an_event_table_without_its_columns_is_named():
    with pytest.raises(ReactionsError, match="lacks the columns"):
        failure_causes([pd.DataFrame({"time_s": [1.0]})])


def test_logs_without_reasons_count_as_unrecorded():
    old = _run(True).drop(columns="detail")
    table = failure_causes([old], bootstrap=10)
    assert set(table["cause"]) == {UNRECORDED, ANY}
    table = failure_causes([_run(True).assign(detail=lambda d: d["detail"].replace("silence", ""))],
                           bootstrap=10)
    assert UNRECORDED in set(table["cause"])


def test_no_runs_gives_an_empty_table():
    assert failure_causes([], bootstrap=10).empty


def test_command_reads_run_folders_and_writes_the_table(tmp_path, capsys):
    import json

    from reactions.failure_causes import main

    for i in range(2):
        run = tmp_path / f"run{i}"
        run.mkdir()
        _run(i == 0).to_csv(run / "events.csv", index=False)
        (run / "summary.json").write_text(json.dumps(
            {"robots": 1, "pieces": {"1": 1, "2": 1, "3": 1, "4": 1}, "arena_radius": 0.9}))
    assert main([str(tmp_path / "run0"), str(tmp_path / "run1"), "--bootstrap", "20"]) == 0
    assert "silence" in capsys.readouterr().out
    out = tmp_path / "why.csv"
    assert main([str(tmp_path / "run0"), str(tmp_path / "run1"), "--out", str(out)]) == 0
    table = pd.read_csv(out)
    assert table.set_index(["attempt", "state", "cause"]).loc[("pairing", "any", "any"),
                                                             "failures"] == 2
    assert main([str(tmp_path / "missing")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1
    assert main([str(tmp_path / "run0"), "--out", str(tmp_path / "no" / "x.csv")]) == 2
    (tmp_path / "run1" / "summary.json").write_text("{not json")
    assert main([str(tmp_path / "run1")]) == 2
    (tmp_path / "run1" / "summary.json").write_text("{}")
    assert main([str(tmp_path / "run1")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 3 and "Traceback" not in err
