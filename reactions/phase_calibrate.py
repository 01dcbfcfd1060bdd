"""Phase parameters measured from the robot simulation's event logs.

Input: the ``robot_state`` rows of ``events.csv`` (``time_s, kind, robot,
from_state, to_state``) of runs of one training population. Every robot's
rows give its visits to the controller's states (entered at one transition,
left at the next; a visit still open when the run ends is censored and
dropped). From them:

* pick-up phases (ALIGN_WITH_PIECE, APPROACH_PIECE, ROTATE_PIECE): a visit
  succeeds when it leads to the next phase (ROTATE_PIECE: to
  SEARCH_FOR_ROBOT), otherwise it fails (a timeout with its back-up, a
  silent piece, a piece claimed by another robot);
* pairings: the robot's stay in ALIGN_WITH_ROBOT / WAIT / APPROACH_ROBOT
  from leaving SEARCH_FOR_ROBOT until SEPARATE_ROBOTS (success) or back to
  a search state (failure). In a successful pairing the lower-id robot
  ("robot 1", report 3.1.6) visits exactly ALIGN_WITH_ROBOT, WAIT,
  APPROACH_ROBOT: its three visit durations are the pair's align, wait and
  approach phases (robot 2 waits while robot 1 aligns and re-aligns while
  robot 1 waits);
* SEPARATE_ROBOTS: visits followed by SEARCH_FOR_ROBOT are the keeper's,
  by SEARCH_FOR_PIECE a detaching robot's;
* the retry of a failed pairing: the fraction of failed pairings after
  which the robot begins a new pairing within :data:`RETRY_WITHIN_S` of
  returning to SEARCH_FOR_ROBOT, and the mean time it took.

Each estimate (success probability; mean and coefficient of variation of
successful and failed durations) gets a percentile bootstrap 95% interval
from resampling whole runs (the visits of one run are not independent).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from reactions.errors import PlanError, ReactionsError
from reactions.phase_network import (
    PAIR_PHASES,
    PAIRING,
    PICKUP_PHASES,
    SEPARATE_KEEP,
    SEPARATE_LEAVE,
    Phase,
)
from reactions.plan import AssemblyPlan, load_plan, plan_from_table, report_plan

SEARCH_PIECE = "SEARCH_FOR_PIECE"
SEARCH_ROBOT = "SEARCH_FOR_ROBOT"
SEPARATE = "SEPARATE_ROBOTS"
NEXT_ON_SUCCESS = {"ALIGN_WITH_PIECE": "APPROACH_PIECE", "APPROACH_PIECE": "ROTATE_PIECE",
                   "ROTATE_PIECE": SEARCH_ROBOT}
ROBOT1_PATTERN = ("ALIGN_WITH_ROBOT", "WAIT", "APPROACH_ROBOT")
DEFAULT_BOOTSTRAP = 1000
STATS = ("p_success", "mean_s", "cv", "fail_mean_s", "fail_cv", "retry", "retry_mean_s")
RETRY_WITHIN_S = 5.0
"""A failed pairing is retried when the robot, back in SEARCH_FOR_ROBOT, begins a
new pairing within this time: the partner it failed with is still within radio
range (back-ups are 27 cm and 47 cm), so about 90% of failed pairings are
followed by a new one within a few seconds, against 15-30% of fresh searches."""


def robot_visits(events: pd.DataFrame) -> pd.DataFrame:
    """Closed state visits of every robot of one run.

    Args:
        events: The run's events (columns ``time_s, kind, robot, from_state, to_state``).

    Returns:
        Columns ``robot, state, t_in, t_out, duration_s, next_state`` in
        time order per robot.
    """
    missing = {"time_s", "kind", "robot", "from_state", "to_state"} - set(events.columns)
    if missing:
        raise ReactionsError(f"events table lacks columns {sorted(missing)}")
    rs = events[events["kind"] == "robot_state"]
    rows = []
    for robot, g in rs.groupby("robot", sort=True):
        g = g.sort_values("time_s", kind="stable")
        t_prev = 0.0
        for t, a, b in zip(g["time_s"].to_numpy(float), g["from_state"], g["to_state"],
                           strict=True):
            rows.append((int(robot), str(a), t_prev, float(t), str(b)))
            t_prev = float(t)
    out = pd.DataFrame(rows, columns=["robot", "state", "t_in", "t_out", "next_state"])
    out["duration_s"] = out["t_out"] - out["t_in"]
    return out


@dataclass
class RunSamples:
    """Phase samples of one run: ``ok[phase]``, ``fail[phase]`` lists of seconds;
    ``retry[phase]``: per failed visit, whether a new one began at once (pairings)."""

    ok: dict[str, list[float]]
    fail: dict[str, list[float]]
    retry: dict[str, list[float]] = field(default_factory=dict)
    retry_s: dict[str, list[float]] = field(default_factory=dict)


def run_samples(visits: pd.DataFrame) -> RunSamples:
    """Successful and failed durations of every phase in one run's visits."""
    ok: dict[str, list[float]] = {}
    fail: dict[str, list[float]] = {}
    retry: dict[str, list[float]] = {}
    retry_s: dict[str, list[float]] = {}
    for _robot, g in visits.groupby("robot", sort=True):
        states = g["state"].tolist()
        nexts = g["next_state"].tolist()
        durs = g["duration_s"].tolist()
        i = 0
        while i < len(states):
            st = states[i]
            if st in NEXT_ON_SUCCESS:
                good = nexts[i] == NEXT_ON_SUCCESS[st]
                (ok if good else fail).setdefault(st, []).append(durs[i])
            elif st == SEPARATE:
                key = SEPARATE_KEEP if nexts[i] == SEARCH_ROBOT else SEPARATE_LEAVE
                ok.setdefault(key, []).append(durs[i])
            elif st == SEARCH_ROBOT and nexts[i] == PAIR_PHASES[0]:
                j = i + 1
                while j < len(states) and nexts[j] in PAIR_PHASES:
                    j += 1
                if j >= len(states):
                    break  # the pairing is still going on at the end of the run
                pattern = tuple(states[i + 1 : j + 1])
                total = float(sum(durs[i + 1 : j + 1]))
                if nexts[j] == SEPARATE:
                    ok.setdefault(PAIRING, []).append(total)
                    if pattern == ROBOT1_PATTERN:
                        for name, d in zip(PAIR_PHASES, durs[i + 1 : j + 1], strict=True):
                            ok.setdefault(name, []).append(d)
                else:
                    fail.setdefault(PAIRING, []).append(total)
                    if j + 1 < len(states):  # the visit after the failure is closed
                        again = (states[j + 1] == SEARCH_ROBOT and nexts[j + 1] == PAIR_PHASES[0]
                                 and durs[j + 1] < RETRY_WITHIN_S)
                        retry.setdefault(PAIRING, []).append(float(again))
                        if again:
                            retry_s.setdefault(PAIRING, []).append(durs[j + 1])
                i = j
            i += 1
    return RunSamples(ok, fail, retry, retry_s)


def _stats(ok: np.ndarray, fail: np.ndarray, retry: np.ndarray,
           retry_s: np.ndarray) -> dict[str, float]:
    n = ok.size + fail.size
    out = {"p_success": ok.size / n if n else math.nan,
           "retry": float(retry.mean()) if retry.size else math.nan,
           "retry_mean_s": float(retry_s.mean()) if retry_s.size else math.nan}
    for key, arr in (("", ok), ("fail_", fail)):
        mean = float(arr.mean()) if arr.size else math.nan
        sd = float(arr.std(ddof=1)) if arr.size > 1 else math.nan
        out[f"{key}mean_s"] = mean
        out[f"{key}cv"] = sd / mean if arr.size > 1 and mean > 0 else math.nan
    return out


@dataclass
class PhaseEstimate:
    """One phase's estimates with bootstrap 95% intervals.

    Attributes:
        n_success: Successful visits (pairings: robot episodes) over all runs.
        n_fail: Failed ones.
        value: Point estimate per statistic of :data:`STATS` (NaN where no data).
        ci95: ``(low, high)`` per statistic.
    """

    n_success: int
    n_fail: int
    value: dict[str, float]
    ci95: dict[str, tuple[float, float]]

    def phase(self) -> Phase:
        """The :class:`Phase` these estimates give (no data: instantaneous, always succeeds)."""
        v = self.value

        def num(key: str, default: float) -> float:
            x = v.get(key, math.nan)
            return default if not math.isfinite(x) else float(x)

        return Phase(num("p_success", 1.0), num("mean_s", 0.0), num("cv", 1.0),
                     num("fail_mean_s", 0.0), num("fail_cv", 1.0), num("retry", 0.0),
                     num("retry_mean_s", 0.0))


PHASE_NAMES = (*PICKUP_PHASES, PAIRING, *PAIR_PHASES, SEPARATE_KEEP, SEPARATE_LEAVE)


def estimate_phases(samples: list[RunSamples], bootstrap: int = DEFAULT_BOOTSTRAP,
                    seed: int = 0) -> dict[str, PhaseEstimate]:
    """Point estimates and run-bootstrap 95% intervals of every phase.

    Args:
        samples: One :class:`RunSamples` per run of the training population.
        bootstrap: Bootstrap resamples of the runs.
        seed: Seed of the resampling (same seed, same intervals).

    Raises:
        ReactionsError: without runs, or for a bootstrap count below 1.
    """
    if not samples:
        raise ReactionsError("no runs to calibrate on; give run or sweep folders with events")
    if isinstance(bootstrap, bool) or not isinstance(bootstrap, int) or bootstrap < 1:
        raise ReactionsError(f"bootstrap must be an integer >= 1, got {bootstrap!r}")
    rng = np.random.default_rng(seed)
    draws = rng.integers(0, len(samples), size=(bootstrap, len(samples)))
    out: dict[str, PhaseEstimate] = {}
    for name in PHASE_NAMES:
        oks = [np.asarray(s.ok.get(name, []), float) for s in samples]
        fails = [np.asarray(s.fail.get(name, []), float) for s in samples]
        retries = [np.asarray(s.retry.get(name, []), float) for s in samples]
        delays = [np.asarray(s.retry_s.get(name, []), float) for s in samples]
        ok_all, fail_all = np.concatenate(oks), np.concatenate(fails)
        value = _stats(ok_all, fail_all, np.concatenate(retries), np.concatenate(delays))
        boot = {k: [] for k in STATS}
        for row in draws:
            st = _stats(np.concatenate([oks[i] for i in row]),
                        np.concatenate([fails[i] for i in row]),
                        np.concatenate([retries[i] for i in row]),
                        np.concatenate([delays[i] for i in row]))
            for k in STATS:
                boot[k].append(st[k])
        ci = {}
        for k in STATS:
            arr = np.asarray(boot[k], float)
            arr = arr[np.isfinite(arr)]
            ci[k] = ((float(np.quantile(arr, 0.025)), float(np.quantile(arr, 0.975)))
                     if arr.size and math.isfinite(value[k]) else (math.nan, math.nan))
        out[name] = PhaseEstimate(int(ok_all.size), int(fail_all.size), value, ci)
    return out


# --------------------------------------------------------------------- reading runs
@dataclass
class RunRecord:
    """One simulation run: its events and its population.

    Attributes:
        source: Where it was read from.
        events: Its events table.
        robots: Robots.
        pieces: Base piece counts.
        arena_radius: Arena circumradius (m).
        strategy: ``"planned"`` or ``"stochastic"``.
        t_end: Simulated seconds the run lasted (NaN where not recorded:
            :meth:`end_s` then takes the last event).
        bond_probability: Stochastic strategy: the run's bond probability
            (one, or per bond name; the simulation's default 0.5 where not recorded).
        plan: The assembly plan the run used, as its folder records it (None: not
            recorded, as in run folders of earlier versions).
    """

    source: str
    events: pd.DataFrame
    robots: int
    pieces: dict[str, int]
    arena_radius: float
    strategy: str
    t_end: float = math.nan
    bond_probability: float | dict = 0.5
    plan: AssemblyPlan | None = None

    def end_s(self) -> float:
        """When the run ended: :attr:`t_end`, else its last event's time (0 without events)."""
        if math.isfinite(self.t_end):
            return float(self.t_end)
        return float(self.events["time_s"].max()) if len(self.events) else 0.0


def read_runs(paths: Iterable[str], arena_rule,
              plan: AssemblyPlan | None = None) -> list[RunRecord]:
    """Runs of run folders (``events.csv`` + ``summary.json``) and sweep folders.

    A sweep folder (``sweep.json``) gives every finished replicate with
    events (``parts/*/events.parquet`` and ``row.json``). Each run carries the
    plan its folder records: a run's ``summary.json``; a sweep's ``plan`` (a
    grid key or ``base.plan``), inlined in ``sweep.json``'s ``plans`` as the
    sweep resolved it (sweeps of earlier versions: an inline table, or a plan
    file read again relative to the sweep config; none: the report's).

    Args:
        paths: Folders.
        arena_rule: ``(robots, pieces) -> circumradius`` for sweeps without an arena radius.
        plan: Used where a sweep names a plan file that can no longer be read (moved
            or deleted since); those runs then record no plan of their own.

    Raises:
        ReactionsError: for a folder that is neither, that has no events, or whose
            recorded plan cannot be read (and no ``plan`` is given for it).
    """
    import json
    from pathlib import Path

    runs: list[RunRecord] = []
    for raw in paths:
        path = Path(raw)
        if (path / "sweep.json").is_file():
            runs += _sweep_runs(path, arena_rule, plan)
        elif (path / "events.csv").is_file() and (path / "summary.json").is_file():
            summary = json.loads((path / "summary.json").read_text(encoding="utf-8"))
            table = summary.get("scenario", {}).get("plan")
            run_plan = _recorded_plan(table, path, path) if table is not None else None
            events = pd.read_csv(path / "events.csv", dtype={"from_state": str, "to_state": str})
            runs.append(RunRecord(str(path), events, int(summary["robots"]),
                                  {str(k): int(v) for k, v in summary["pieces"].items()},
                                  float(summary["arena_radius"]),
                                  str(summary.get("strategy", "planned")),
                                  float(summary.get("sim_time_s", math.nan)),
                                  summary.get("scenario", {}).get("bond_prob", 0.5),
                                  run_plan))
        else:
            raise ReactionsError(
                f"{str(path)!r} is neither a run folder (events.csv, summary.json) nor a "
                "sweep folder (sweep.json) written with events = true")
    return runs


def _recorded_plan(value, folder, base_dir) -> AssemblyPlan:
    """The plan a run or sweep folder records: an inline table or a plan file path."""
    from pathlib import Path

    try:
        if isinstance(value, Mapping):
            return plan_from_table(value)
        if isinstance(value, str):
            p = Path(value)
            return load_plan(p if p.is_absolute() else Path(base_dir) / p)
    except PlanError as err:
        raise ReactionsError(f"{str(folder)!r}: the plan it records cannot be read: "
                             f"{err}; valid: --plan FILE, the plan the runs used") from None
    raise ReactionsError(f"{str(folder)!r}: its recorded plan {value!r} is invalid; valid: "
                         "an inline [plan] table or a plan file path")


def _sweep_runs(path, arena_rule, fallback: AssemblyPlan | None) -> list[RunRecord]:
    import json
    from pathlib import Path

    doc = json.loads((path / "sweep.json").read_text(encoding="utf-8"))
    config = doc.get("config", {})
    base = config.get("base", {})
    source = doc.get("source")
    base_dir = Path(source).parent if source else Path(path)
    inlined = doc.get("plans") if isinstance(doc.get("plans"), Mapping) else {}
    plans: dict[str, tuple[AssemblyPlan, AssemblyPlan | None]] = {}

    def plan_of(value) -> tuple[AssemblyPlan, AssemblyPlan | None]:
        """(the plan to read the run with, the plan the run records)."""
        key = json.dumps(value, sort_keys=True, default=str)
        if key not in plans:
            if value is None:
                plans[key] = (report_plan(), report_plan())
                return plans[key]
            try:  # as the sweep resolved it when it ran, else the value read again
                recorded = _recorded_plan(inlined.get(key, value), path, base_dir)
                plans[key] = (recorded, recorded)
            except ReactionsError:
                if fallback is None or key in inlined or not isinstance(value, str):
                    raise
                plans[key] = (fallback, None)
        return plans[key]

    out = []
    parts = sorted((path / "parts").glob("*/row.json")) if (path / "parts").is_dir() else []
    for row_path in parts:
        row = json.loads(row_path.read_text(encoding="utf-8"))
        ev_path = row_path.parent / "events.parquet"
        if row.get("status") != "ok" or not ev_path.is_file():
            continue
        setting = {**base, **{k: v for k, v in row.items() if v is not None}}
        plan, recorded = plan_of(setting.get("plan"))
        robots = int(setting["robots"])
        pieces = _sweep_pieces(setting, plan)
        radius = setting.get("arena_radius")
        if radius is None:
            radius = arena_rule(robots, sum(pieces.values()))
        out.append(RunRecord(f"{path}/{row_path.parent.name}", pd.read_parquet(ev_path),
                             robots, pieces, float(radius),
                             str(setting.get("strategy", "planned")),
                             float(row.get("sim_time_s") or math.nan),
                             setting.get("bond_prob", 0.5), recorded))
    if not out:
        raise ReactionsError(f"sweep folder {str(path)!r} has no finished runs with events "
                             "(write it with events = true)")
    return out


def _sweep_pieces(setting: Mapping, plan) -> dict[str, int]:
    if isinstance(setting.get("pieces"), Mapping):
        return {str(k): int(v) for k, v in setting["pieces"].items()}
    return plan.puzzles_worth(int(setting.get("puzzles", 1)))


# ------------------------------------------------------------- the search for a piece
IMMEDIATE_S = 0.1
"""A search for a piece that ends within this time found a piece already in range."""


def _free_timeline(events: pd.DataFrame, pieces: int) -> tuple[np.ndarray, np.ndarray]:
    """Times at which the number of FREE pieces changes, and the number from then on."""
    ps = events[events["kind"] == "piece_state"].sort_values("time_s", kind="stable")
    times, counts, free = [0.0], [pieces], pieces
    for t, a, b in zip(ps["time_s"].to_numpy(float), ps["from_state"], ps["to_state"],
                       strict=True):
        change = int(b == "FREE") - int(a == "FREE")
        if change:
            free += change
            times.append(float(t))
            counts.append(free)
    return np.asarray(times), np.asarray(counts, float)


def piece_searches(events: pd.DataFrame, pieces: int, t_end: float) -> pd.DataFrame:
    """Every SEARCH_FOR_PIECE visit of one run with the free pieces it saw.

    Returns:
        Columns ``came`` (the state before; ``START`` at t = 0), ``duration_s``,
        ``free_at_start``, ``exposure`` (free piece-seconds during the visit),
        ``found`` (it ended in ALIGN_WITH_PIECE).
    """
    times, counts = _free_timeline(events, pieces)

    def free_at(t: float) -> float:
        return float(counts[np.searchsorted(times, t, side="right") - 1])

    def exposure(a: float, b: float) -> float:
        cut = np.concatenate([[a], times[(times > a) & (times < b)], [b]])
        level = counts[np.searchsorted(times, cut[:-1], side="right") - 1]
        return float((np.diff(cut) * level).sum())

    rows = []
    rs = events[events["kind"] == "robot_state"]
    for _robot, g in rs.groupby("robot", sort=True):
        g = g.sort_values("time_s", kind="stable")
        t0, came = 0.0, "START"
        searching = True
        for t, a, b in zip(g["time_s"].to_numpy(float), g["from_state"], g["to_state"],
                           strict=True):
            if a == SEARCH_PIECE and searching:
                rows.append((came, t - t0, free_at(t0 + 1e-9), exposure(t0, t),
                             b == "ALIGN_WITH_PIECE"))
                searching = False
            if b == SEARCH_PIECE:
                t0, came, searching = float(t), str(a), True
        if searching and t_end > t0:
            rows.append((came, t_end - t0, free_at(t0 + 1e-9), exposure(t0, t_end), False))
    return pd.DataFrame(rows, columns=["came", "duration_s", "free_at_start", "exposure",
                                       "found"])


@dataclass
class SearchCheck:
    """The search for a piece in event logs against the geometric search.

    Attributes:
        searches: SEARCH_FOR_PIECE visits.
        immediate: Those that ended within :data:`IMMEDIATE_S` (a piece was in range).
        immediate_expected: The geometric expectation ``sum 1 - (1 - q)^F``
            over visits (``q`` the cover fraction, ``F`` free pieces at the start).
        immediate_ci95: Poisson-binomial 95% interval of the expectation (normal).
        swept_found: Pick-ups after longer searches.
        swept_exposure: Free piece-seconds of those searches.
        swept_rate: ``swept_found / swept_exposure`` (per s per pair).
        swept_rate_ci95: Its 95% interval (normal approximation to the Poisson count).
        geometric_rate: ``2 R v / A``.
    """

    searches: int
    immediate: int
    immediate_expected: float
    immediate_ci95: tuple[float, float]
    swept_found: int
    swept_exposure: float
    swept_rate: float
    swept_rate_ci95: tuple[float, float]
    geometric_rate: float


def piece_search_check(visits: pd.DataFrame, cover: float, geometric_rate: float) -> SearchCheck:
    """Compare measured searches (:func:`piece_searches`, one arena) with the geometric search.

    Args:
        visits: Search visits of runs in one arena.
        cover: Probability that a given free piece is in radio range of a robot.
        geometric_rate: The swept-strip constant ``2 R v / A`` of that arena.
    """
    if visits.empty:
        raise ReactionsError("no SEARCH_FOR_PIECE visits in the event logs")
    quick = visits["duration_s"] < IMMEDIATE_S
    p = 1.0 - (1.0 - cover) ** visits["free_at_start"].to_numpy(float)
    expected, sd = float(p.sum()), float(np.sqrt((p * (1 - p)).sum()))
    slow = visits[~quick]
    found, exposure = int(slow["found"].sum()), float(slow["exposure"].sum())
    rate = found / exposure if exposure > 0 else math.nan
    half = 1.96 * math.sqrt(found) / exposure if exposure > 0 else math.nan
    return SearchCheck(len(visits), int(quick.sum()), expected,
                       (expected - 1.96 * sd, expected + 1.96 * sd), found, exposure, rate,
                       (rate - half, rate + half), geometric_rate)


# ------------------------------------------------------------ locality of the phases
ROUND_OFF = 1e-6
"""Two estimates closer than this (relative) are the same value (a fixed duration's
cv is 0 up to round-off, and its interval has no width)."""

COMPARE_COLUMNS = ("phase", "statistic", "estimate_a", "ci_low_a", "ci_high_a", "n_a",
                   "estimate_b", "ci_low_b", "ci_high_b", "n_b", "agree")


def compare_estimates(a: Mapping[str, PhaseEstimate],
                      b: Mapping[str, PhaseEstimate]) -> pd.DataFrame:
    """Every statistic of every phase calibrated on two populations, side by side.

    A statistic *agrees* when its two 95% intervals overlap, or when both
    estimates are equal up to :data:`ROUND_OFF` (fixed durations). Statistics
    without data in either population (a NaN estimate), or without an
    interval (a cv of a single visit: a model file writes its default in
    place of the estimate), are left out.

    Returns:
        Columns :data:`COMPARE_COLUMNS`; ``n_a``/``n_b`` are the visits
        (successes plus failures) behind each estimate.
    """
    rows = []
    for name in PHASE_NAMES:
        if name not in a or name not in b:
            continue
        ea, eb = a[name], b[name]
        for k in STATS:
            va, vb = ea.value.get(k, math.nan), eb.value.get(k, math.nan)
            if not (math.isfinite(va) and math.isfinite(vb)):
                continue
            (la, ha), (lb, hb) = ea.ci95[k], eb.ci95[k]
            if not all(map(math.isfinite, (la, ha, lb, hb))):
                continue
            same = abs(va - vb) <= ROUND_OFF * max(1.0, abs(va), abs(vb))
            overlap = la <= hb + ROUND_OFF and lb <= ha + ROUND_OFF
            rows.append((name, k, va, la, ha, ea.n_success + ea.n_fail,
                         vb, lb, hb, eb.n_success + eb.n_fail, bool(same or overlap)))
    return pd.DataFrame(rows, columns=list(COMPARE_COLUMNS))
