"""Why pick-ups and pairings fail, counted from event logs.

A robot's transition back to a search state made by one of the controller's
error checks names the check in the ``detail`` of its ``robot_state`` row
(``timeout``, ``silence``, ``claimed``, ``partner_left``, ...; see
``abm/outputs/recorder.py``). :func:`failure_causes` counts them per attempt
(a pick-up begins SEARCH_FOR_PIECE -> ALIGN_WITH_PIECE, a pairing
SEARCH_FOR_ROBOT -> ALIGN_WITH_ROBOT, each robot's own: a pairing of two
robots is two attempts), per state the attempt failed in and per cause, as a
share of the attempts that ended (in success or failure), with a run
bootstrap 95% interval. ``piece_lost`` and ``put_down`` end a search for a
partner, not an attempt, and are not counted here. Event logs written before
the reasons were recorded count their failures as ``unrecorded``.

``python -m reactions.failure_causes RUN_OR_SWEEP_DIR... [--bootstrap N] [--out CSV]``
prints the table of run folders or sweep folders written with ``events = true``
(one population: their runs are pooled), or writes it to a CSV file.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from reactions.errors import ReactionsError

ATTEMPTS: dict[str, tuple[str, str, tuple[str, ...], str]] = {
    "pick_up": ("SEARCH_FOR_PIECE", "ALIGN_WITH_PIECE",
                ("ALIGN_WITH_PIECE", "APPROACH_PIECE", "ROTATE_PIECE"), "SEARCH_FOR_ROBOT"),
    "pairing": ("SEARCH_FOR_ROBOT", "ALIGN_WITH_ROBOT",
                ("ALIGN_WITH_ROBOT", "WAIT", "APPROACH_ROBOT"), "SEPARATE_ROBOTS"),
}
"""Per attempt: the search state it begins in and falls back to on a failure, the
state it begins with, the states it can fail in, and the state its success leads to.
An attempt that ends otherwise (a breakdown) or not by the end of its run is
not counted."""
UNRECORDED = "unrecorded"
ANY = "any"
COLUMNS = ("attempt", "state", "cause", "failures", "attempts", "share", "share_lo",
           "share_hi", "runs")
NEEDED = ("kind", "robot", "from_state", "to_state")


def _counts(events: pd.DataFrame) -> tuple[dict[str, int], dict[tuple[str, str, str], int]]:
    """One run: attempts that ended (in success or failure) per kind, failures per
    (attempt, state, cause); each robot's transitions followed in their order."""
    missing = [c for c in NEEDED if c not in events.columns]
    if missing:
        raise ReactionsError(f"an event table lacks the columns {missing}; valid: an "
                             "events.csv of the simulation (abm.read_events)")
    rows = events[events["kind"] == "robot_state"]
    detail = rows["detail"] if "detail" in rows else pd.Series("", index=rows.index)
    detail = detail.astype(str).replace({"nan": "", "<NA>": "", "None": ""})
    frame = pd.DataFrame({"robot": rows["robot"].astype("Int64"),
                          "frm": rows["from_state"].astype(str),
                          "to": rows["to_state"].astype(str), "why": detail})
    attempts = dict.fromkeys(ATTEMPTS, 0)
    failures: dict[tuple[str, str, str], int] = {}
    for _, robot in frame.groupby("robot", sort=True):
        open_kind = None
        for frm, to, why in zip(robot["frm"], robot["to"], robot["why"], strict=True):
            if open_kind is not None:
                begin, _, states, success = ATTEMPTS[open_kind]
                if frm in states and to not in states:
                    if to == begin:
                        key = (open_kind, frm, why or UNRECORDED)
                        failures[key] = failures.get(key, 0) + 1
                    if to in (begin, success):
                        attempts[open_kind] += 1
                    open_kind = None
            for kind, (begin, first, _, _) in ATTEMPTS.items():
                if frm == begin and to == first:
                    open_kind = kind
    return attempts, failures


def failure_causes(event_tables: Sequence[pd.DataFrame], bootstrap: int = 1000,
                   seed: int = 0) -> pd.DataFrame:
    """Failed pick-ups and pairings by state and cause, as shares of the attempts.

    Args:
        event_tables: One ``events`` table per run (``abm.read_events``).
        bootstrap: Run-bootstrap resamples of the intervals.
        seed: Seed of the bootstrap.

    Returns:
        One row per (attempt, state, cause) seen, plus ``state = any`` rows
        (every state of the attempt) per cause and ``cause = any`` rows (every
        cause) per state and for the attempt as a whole (always there, with no
        failures too); :data:`COLUMNS`.
    """
    runs = [_counts(e) for e in event_tables]
    n = len(runs)
    if not n:
        return pd.DataFrame(columns=list(COLUMNS))
    keys = sorted({k for _, f in runs for k in f})
    groups: dict[tuple[str, str, str], list[tuple[str, str, str]]] = {
        (attempt, ANY, ANY): [] for attempt in ATTEMPTS}
    for attempt, state, cause in keys:
        for key in ((attempt, state, cause), (attempt, ANY, cause), (attempt, state, ANY),
                    (attempt, ANY, ANY)):
            groups.setdefault(key, []).append((attempt, state, cause))
    att = np.array([[r[0].get(a, 0) for a in ATTEMPTS] for r in runs], float)
    fail = np.array([[r[1].get(k, 0) for k in keys] for r in runs], float).reshape(n, len(keys))
    index = {k: i for i, k in enumerate(keys)}
    column = {a: i for i, a in enumerate(ATTEMPTS)}
    rng = np.random.default_rng(seed)
    draws = rng.integers(0, n, (bootstrap, n))
    out = []
    for key in sorted(groups, key=lambda k: (list(ATTEMPTS).index(k[0]), k[1] == ANY, k[1],
                                             k[2] == ANY, k[2])):
        cols = [index[k] for k in groups[key]]
        f_run = fail[:, cols].sum(axis=1)
        a_run = att[:, column[key[0]]]
        total_a = float(a_run.sum())
        share = float(f_run.sum()) / total_a if total_a else float("nan")
        num, den = f_run[draws].sum(axis=1), a_run[draws].sum(axis=1)
        boot = np.divide(num, den, out=np.full(num.shape, np.nan), where=den > 0)
        boot = boot[np.isfinite(boot)]
        lo, hi = (np.quantile(boot, [0.025, 0.975]) if boot.size else (np.nan, np.nan))
        out.append({"attempt": key[0], "state": key[1], "cause": key[2],
                    "failures": int(f_run.sum()), "attempts": int(total_a), "share": share,
                    "share_lo": float(lo), "share_hi": float(hi), "runs": n})
    return pd.DataFrame(out, columns=list(COLUMNS))


def main(argv: list[str] | None = None) -> int:
    """Command-line entry (exit 2 with one line for bad input)."""
    import argparse

    from reactions.phase_calibrate import read_runs
    from reactions.phase_model import arena_radius_for

    parser = argparse.ArgumentParser(prog="python -m reactions.failure_causes",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("folders", nargs="+", help="run folders or sweep folders (events kept)")
    parser.add_argument("--bootstrap", type=int, default=1000, help="resamples (1000)")
    parser.add_argument("--seed", type=int, default=0, help="bootstrap seed (0)")
    parser.add_argument("--out", default=None, help="CSV file to write (default: print)")
    args = parser.parse_args(argv)
    try:
        if args.bootstrap < 1:
            raise ReactionsError(f"--bootstrap {args.bootstrap}; valid: an integer >= 1")
        runs = read_runs(args.folders, arena_radius_for)
        table = failure_causes([r.events for r in runs], args.bootstrap, args.seed)
        if args.out is None:
            with pd.option_context("display.width", 200, "display.max_rows", 500):
                print(table.round(4).to_string(index=False))
        else:
            from reactions.sbml import write_text_atomic

            write_text_atomic(Path(args.out), table.to_csv(index=False))
    except (ReactionsError, OSError) as err:
        print(f"error: {str(err).splitlines()[0]}", file=sys.stderr)
        return 2
    except (ValueError, KeyError) as err:  # files that are not the simulation's
        what = f"lacks {err}" if isinstance(err, KeyError) else str(err).splitlines()[0]
        print(f"error: a run's files cannot be read ({what}); valid: run or sweep folders "
              "written by the simulation", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
