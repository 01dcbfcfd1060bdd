"""The searching robots' round along the walls, measured from pose samples.

Robots that search for a partner (SEARCH_FOR_ROBOT) cruise along the walls
and turn the same way at them, so two of them on the same round rarely
meet. This module measures that round, and what breaks it, from runs
written with ``swarm-assembly run --poses-every S`` (``poses.csv``,
``events.parquet`` or ``events.csv``, ``summary.json``), both strategies:

- *on the ring*: a robot whose centre is within :data:`RING_ENTER_M` of the
  nearest wall; it leaves the ring when it is more than :data:`RING_LEAVE_M`
  from every wall (hysteresis, so the band's edge does not count);
- *sense*: the sign of the robot's arc about the arena's centre between two
  samples (counter-clockwise positive), none below :data:`MIN_ARC_M`;
- *traffic*: another robot, in any state, within :data:`TRAFFIC_RADIUS_M`
  (centre to centre) at the sample; *oncoming*: one of them moving round in
  the other sense;
- rates over the searching robots' seconds: leaving the ring (with and
  without traffic), entering it (beside :func:`geometric_entry_rate`), and
  turning round on it (with an oncoming robot, with other traffic, alone;
  from the last sense the robot had on this stay on the ring, so a stop
  does not hide it);
- *meetings by class*: two robots whose loads a plan bond joins and that
  are both in SEARCH_FOR_ROBOT are co-searching. Planned strategy: they meet
  when both leave for ALIGN_WITH_ROBOT within :data:`MEET_WINDOW_S`, after
  the first :data:`PAIR_SCAN_S` of co-search, against the radio-range
  constant ``2 R (4 v / pi) / A``; stochastic: when their loads bond, from
  the co-search's start, against the contact constant times the bond's
  probability (as :mod:`reactions.partner_search` counts them, except that
  three robots aligning at once are left out, not shared). Pair-seconds
  and meetings are split by the pair's class at the last sample: both on the
  ring (and of those, moving the same way round), one, neither; their ratio
  is the pairing factor of each class (:func:`opposite_ring_factor` is the
  one-dimensional geometry of two robots going round in opposite senses).

Each figure of a population pools its runs (sums of counts over sums of
exposure), with a 95% interval from resampling whole runs.
:func:`predicted_factor` weights one population's class factors by another's
class shares: how much of the pooled factor's change the classes carry.

Run: ``python -m experiments.wall_round OUT_DIR [--workers N]`` runs
:data:`POPULATIONS` (experiment 4's, poses every 0.5 s) into OUT_DIR and
writes ``wall_round.csv``, ``predicted.csv``, ``ring_order.csv`` and
``wall_round.png`` (:func:`plot_wall_round`) there;
``python -m experiments.wall_round --measure OUT.csv NAME=RUN_DIR[,RUN_DIR...] ...``
measures runs already written (a RUN_DIR may be a folder of run folders).
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
import pandas as pd

from experiments.errors import ExperimentError
from experiments.outputs import check_output_file, check_output_target
from physics.arena import HexArena
from reactions.phase_network import Geometry
from reactions.plan import AssemblyPlan, per_bond, plan_from_table
from reactions.sbml import write_text_atomic

SEARCH = "SEARCH_FOR_ROBOT"
ALIGN = "ALIGN_WITH_ROBOT"
RING_ENTER_M = 0.20
"""A robot closer than this to a wall is on the ring. Searching robots' distance
to the nearest wall peaks at 0.125-0.175 m (the Braitenberg wall-following
distance; one 8-robot run's pose samples)."""
RING_LEAVE_M = 0.30
"""A robot on the ring leaves it when it is farther than this from every wall."""
RING_LINE_M = 0.15
"""Where the ring runs: this far from the walls (the searching robots' most common
distance to the nearest wall, 0.125-0.175 m)."""
TRAFFIC_RADIUS_M = 0.30
"""Another robot this close (centre to centre) is traffic: within the IR sensors'
reach of the robot's body (body radius 0.064 m; docs/domain.md)."""
MIN_ARC_M = 0.02
"""A robot moves round the centre (one sense or the other) between two samples when its
arc about the centre is at least this long (a fifth of a cruising robot's 0.5 s path):
a robot moving across the ring (leaving, avoiding) has no sense."""
MEET_WINDOW_S = 0.1
"""Two robots that leave SEARCH_FOR_ROBOT for ALIGN_WITH_ROBOT this close in time met."""
PAIR_SCAN_S = 5.0
"""The first seconds of a co-search are the scan and retries that pair at once
(the first age bin of :data:`reactions.partner_search.AGE_BINS_S`)."""
CLASSES = ("ring_ring", "ring_interior", "interior_interior")
BOOTSTRAP = 1000


@dataclass
class RunCounts:
    """One run's counts (seconds are search seconds, pair-seconds for pairs)."""

    search_s: float = 0.0
    ring_s: float = 0.0
    ccw: int = 0
    cw: int = 0
    ring_quiet_s: float = 0.0
    leaves_quiet: int = 0
    ring_traffic_s: float = 0.0
    leaves_traffic: int = 0
    interior_s: float = 0.0
    entries: int = 0
    exposure_ring_ring: float = 0.0
    exposure_ring_interior: float = 0.0
    exposure_interior_interior: float = 0.0
    meetings_ring_ring: float = 0.0
    meetings_ring_interior: float = 0.0
    meetings_interior_interior: float = 0.0
    ring_opposed_s: float = 0.0
    """Ring time with a robot moving the other way round within the traffic radius."""
    reversals_opposed: int = 0
    ring_unopposed_s: float = 0.0
    reversals_unopposed: int = 0
    ring_alone_s: float = 0.0
    """The part of ``ring_unopposed_s`` with no other robot within the traffic radius."""
    reversals_alone: int = 0
    swarm_ring_pairs: float = 0.0
    """Pair-samples of two robots (any state) both on the ring with a sense."""
    swarm_same_way: float = 0.0
    """Those moving the same way round."""
    entries_after_ccw: int = 0
    """Robots (any state) entering the ring whose first sense there is known, while the
    other ring robots' senses were mostly counter-clockwise; ``ccw_after_ccw`` of them
    took that sense. Likewise after a clockwise majority, and with none (a tie, or
    nobody on the ring with a sense)."""
    ccw_after_ccw: int = 0
    entries_after_cw: int = 0
    ccw_after_cw: int = 0
    entries_after_none: int = 0
    ccw_after_none: int = 0
    exposure_ring_ring_same: float = 0.0
    """The part of ``exposure_ring_ring`` in which both moved the same way round."""
    meetings_ring_ring_same: float = 0.0
    geometric_rate: float = 0.0
    """Geometric pairing constant of the run's arena (1/s per pair)."""
    geometric_entry_rate: float = 0.0
    """:func:`geometric_entry_rate` of the run's arena (1/s)."""
    opposite_ring_factor: float = 0.0
    """:func:`opposite_ring_factor` of the run's arena."""
    robots: int = 0
    wall_m: float = 0.0


def wall_distance(xy: np.ndarray, arena: HexArena) -> np.ndarray:
    """Distance (m) from each point to the nearest inner wall face (shape (K,))."""
    return -arena.depth_outside(np.asarray(xy, float).reshape(-1, 2))


def inner_hexagon(arena: HexArena, gap: float) -> HexArena | None:
    """The hexagon ``gap`` metres inside the walls (None: nothing is left)."""
    inner = arena.circumradius - gap / math.cos(math.pi / 6)
    return HexArena(inner) if inner > 0 else None


def ring_length(arena: HexArena) -> float:
    """Length (m) of the ring, the hexagon :data:`RING_LINE_M` inside the walls (NaN: none)."""
    line = inner_hexagon(arena, RING_LINE_M)
    return 6.0 * line.circumradius if line is not None else math.nan


def geometric_entry_rate(arena: HexArena, speed: float) -> float:
    """Rate (1/s) at which a robot moving straight at ``speed`` through the interior (the
    hexagon :data:`RING_ENTER_M` inside the walls) reaches the ring: ``v L / (pi A)``,
    speed over the interior's mean chord (Cauchy: ``pi A / L`` for a convex region of
    area ``A`` and perimeter ``L``, over uniform positions and directions)."""
    inner = inner_hexagon(arena, RING_ENTER_M)
    if inner is None:
        return math.nan
    r = inner.circumradius
    return speed * 6.0 * r / (math.pi * 1.5 * math.sqrt(3.0) * r**2)  # v L / (pi A)


def opposite_ring_factor(arena: HexArena, meeting_range: float) -> float:
    """Meeting constant of two robots going round the ring in opposite senses, over the
    well-mixed one: they close in at ``2 v`` along a ring of length ``L`` (the hexagon
    :data:`RING_LINE_M` inside the walls), so meet every ``L / (2 v)``; the well-mixed
    constant is ``2 R (4 v / pi) / A`` for the meeting range ``R`` (the radio range for
    a pairing, the contact range for a bond). The ratio, ``pi A / (4 R L)``, does not
    depend on the speed."""
    return math.pi * arena.area / (4.0 * meeting_range * ring_length(arena))


def ring_status(distance: np.ndarray) -> np.ndarray:
    """On-the-ring flags of one robot's samples in time order, with hysteresis:
    on below :data:`RING_ENTER_M`, off above :data:`RING_LEAVE_M`, else as before
    (the first sample: on if below the leaving distance)."""
    out = np.zeros(len(distance), bool)
    on = False
    for i, d in enumerate(distance):
        if i == 0:
            on = d < RING_LEAVE_M
        elif d < RING_ENTER_M:
            on = True
        elif d > RING_LEAVE_M:
            on = False
        out[i] = on
    return out


def meetings(events: pd.DataFrame) -> list[tuple[float, int, int]]:
    """``(time_s, robot_a, robot_b)`` of every two robots that left SEARCH_FOR_ROBOT
    for ALIGN_WITH_ROBOT within :data:`MEET_WINDOW_S` of each other (a group of
    more than two is left out: the log does not say who paired with whom)."""
    rows = events[(events["kind"] == "robot_state") & (events["from_state"] == SEARCH)
                  & (events["to_state"] == ALIGN)].sort_values("time_s")
    times = rows["time_s"].to_numpy(float)
    robots = rows["robot"].to_numpy(int)
    out, i = [], 0
    while i < len(times):
        j = i
        while j + 1 < len(times) and times[j + 1] - times[i] <= MEET_WINDOW_S:
            j += 1
        if j == i + 1 and robots[i] != robots[j]:
            out.append((float(times[j]), int(min(robots[i], robots[j])),
                        int(max(robots[i], robots[j]))))
        i = j + 1
    return out


def bonds(events: pd.DataFrame, piece_types: Sequence[str], plan: AssemblyPlan,
          t_end: float) -> list[tuple[float, int, int]]:
    """``(time_s, robot_a, robot_b)`` of every bond of two searching robots' loads (the
    stochastic strategy's meetings: :data:`reactions.partner_search.BONDED` stays that
    name each other)."""
    from reactions.partner_search import BONDED, search_episodes

    eps = [e for e in search_episodes(events, piece_types, plan, t_end)
           if e.exit_state == BONDED and e.partner >= 0]
    ends = {(e.robot, e.partner, round(e.end_s, 6)) for e in eps}
    return sorted({(e.end_s, min(e.robot, e.partner), max(e.robot, e.partner)) for e in eps
                   if (e.partner, e.robot, round(e.end_s, 6)) in ends})


def _class(a_ring: bool, b_ring: bool) -> str:
    return CLASSES[2 - int(a_ring) - int(b_ring)]


def run_counts(poses: pd.DataFrame, events: pd.DataFrame, plan: AssemblyPlan,
               arena_radius: float, geometry: Geometry | None = None,
               strategy: str = "planned", pieces: Mapping[str, int] | None = None,
               bond_prob: float | Mapping[str, float] = 0.5) -> RunCounts:
    """Count one run's ring, traffic and meetings (see the module's text).

    Args:
        poses: ``poses.csv`` (``time_s, robot, x, y, yaw, state, carrying``),
            sampled at one fixed interval.
        events: The run's events (``robot_state`` rows; the stochastic strategy's
            meetings also read the magnet rows).
        plan: The run's plan (which loads a bond joins).
        arena_radius: The arena's circumradius (m).
        geometry: Encounter geometry (default: the controllers').
        strategy: ``planned`` (a meeting begins a pairing, after a co-search of
            :data:`PAIR_SCAN_S`; the radio-range constant) or ``stochastic`` (a
            meeting is a bond of the two loads, from the co-search's start; the
            contact constant times the bond's probability, as the network has it).
        pieces: Stochastic: the run's pieces per base type (placement order).
        bond_prob: Stochastic: every bond's probability, or one per bond.
    """
    if strategy not in ("planned", "stochastic"):
        raise ValueError(f"strategy {strategy!r} is invalid; valid: planned, stochastic")
    arena = HexArena(arena_radius)
    geo = geometry if geometry is not None else Geometry()
    poses = poses.sort_values(["time_s", "robot"], kind="stable")
    times = np.unique(poses["time_s"].to_numpy(float))
    stochastic = strategy == "stochastic"
    c = RunCounts(geometric_rate=(geo.geometric_contact_rate(arena.area) if stochastic
                                  else geo.geometric_pairing_rate(arena.area)),
                  geometric_entry_rate=geometric_entry_rate(arena, geo.speed),
                  opposite_ring_factor=opposite_ring_factor(
                      arena, geo.contact_range if stochastic else geo.radio_range),
                  robots=int(poses["robot"].nunique()), wall_m=6.0 * arena_radius)
    if len(times) < 2:
        return c
    a = _pose_arrays(poses, times, arena)
    _robot_counts(c, a)
    _swarm_order(c, a)
    _entry_senses(c, a)
    if stochastic:
        types = [t for t in plan.base_species for _ in range(int((pieces or {}).get(t, 0)))]
        met = bonds(events, types, plan, float(times[-1]))
        weights = per_bond(plan, bond_prob, "bond_prob")
        scan = 0.0
    else:
        met, weights, scan = meetings(events), None, PAIR_SCAN_S
    _pair_counts(c, a, met, plan, scan, weights)
    return c


@dataclass(frozen=True)
class _PoseArrays:
    """One run's pose samples as (sample, robot) arrays."""

    times: np.ndarray
    robots: np.ndarray
    dt: float
    searching: np.ndarray
    load: np.ndarray
    ring: np.ndarray
    turning: np.ndarray
    """Sense round the centre from each sample to the next (+1, -1, 0: none)."""
    near: np.ndarray
    """(sample, robot, robot): within :data:`TRAFFIC_RADIUS_M`."""
    traffic: np.ndarray


def _pose_arrays(poses: pd.DataFrame, times: np.ndarray, arena: HexArena) -> _PoseArrays:
    robots = np.sort(poses["robot"].unique())
    n_t, n_r = len(times), len(robots)
    t_index = np.searchsorted(times, poses["time_s"].to_numpy(float))
    r_index = np.searchsorted(robots, poses["robot"].to_numpy())
    xy = np.full((n_t, n_r, 2), np.nan)
    xy[t_index, r_index] = poses[["x", "y"]].to_numpy(float)
    state = np.full((n_t, n_r), "", dtype=object)
    state[t_index, r_index] = poses["state"].to_numpy(str)
    load = np.full((n_t, n_r), "0", dtype=object)
    load[t_index, r_index] = poses["carrying"].astype(str).to_numpy()
    dist = wall_distance(xy.reshape(-1, 2), arena).reshape(n_t, n_r)
    ring = np.stack([ring_status(dist[:, r]) for r in range(n_r)], axis=1)
    theta = np.arctan2(xy[..., 1], xy[..., 0])
    gap = np.linalg.norm(xy[:, :, None, :] - xy[:, None, :, :], axis=-1)
    gap[:, np.arange(n_r), np.arange(n_r)] = np.inf
    near = gap < TRAFFIC_RADIUS_M
    turning = np.zeros((n_t, n_r))
    dtheta = (np.diff(theta, axis=0) + math.pi) % (2 * math.pi) - math.pi
    radius = np.linalg.norm(xy, axis=-1)
    arc = dtheta * 0.5 * (radius[:-1] + radius[1:])  # moved round the centre (m)
    turning[:-1] = np.where(np.abs(arc) >= MIN_ARC_M, np.sign(dtheta), 0.0)
    return _PoseArrays(times, robots, float(np.median(np.diff(times))), state == SEARCH, load,
                       ring, turning, near, near.any(axis=2))


def _robot_counts(c: RunCounts, a: _PoseArrays) -> None:
    """Add every searching robot's ring, sense, traffic, leaving, entering and turning
    round to ``c``."""
    dt, ring, turning, traffic = a.dt, a.ring, a.turning, a.traffic
    n_t, n_r = a.searching.shape
    for r in range(n_r):
        sense = 0.0  # the robot's last sense round the centre on this stay on the ring
        for k in range(n_t - 1):
            if not (a.searching[k, r] and a.searching[k + 1, r]
                    and a.load[k, r] == a.load[k + 1, r]):
                sense = 0.0
                continue
            c.search_s += dt
            if not ring[k, r]:
                sense = 0.0
                c.interior_s += dt
                c.entries += int(ring[k + 1, r])
                continue
            c.ring_s += dt
            c.ccw += int(turning[k, r] > 0)
            c.cw += int(turning[k, r] < 0)
            if sense and ring[k + 1, r]:
                _count_reversal(c, turning[k, r] == -sense, dt,
                                opposed=bool((a.near[k, r] & (turning[k] == -sense)).any()),
                                alone=not traffic[k, r])
            if turning[k, r]:
                sense = turning[k, r]
            left = int(not ring[k + 1, r])
            if left:
                sense = 0.0
            if traffic[k, r]:
                c.ring_traffic_s += dt
                c.leaves_traffic += left
            else:
                c.ring_quiet_s += dt
                c.leaves_quiet += left


def _swarm_order(c: RunCounts, a: _PoseArrays) -> None:
    """Add the pairs of robots (any state) on the ring with a sense, and those moving the
    same way round, to ``c``."""
    moving = a.ring & (a.turning != 0)
    ccw = (moving & (a.turning > 0)).sum(axis=1)
    cw = (moving & (a.turning < 0)).sum(axis=1)
    both = ccw + cw
    c.swarm_ring_pairs = float((both * (both - 1) / 2).sum())
    c.swarm_same_way = float((ccw * (ccw - 1) / 2 + cw * (cw - 1) / 2).sum())


def _entry_senses(c: RunCounts, a: _PoseArrays) -> None:
    """Add every ring entry (any robot) with its first sense on the ring, by the sense
    most of the other ring robots had at the sample before, to ``c``."""
    n_t, n_r = a.ring.shape
    moving = a.ring & (a.turning != 0)
    for r in range(n_r):
        for k in range(1, n_t - 1):
            if not a.ring[k, r] or a.ring[k - 1, r]:
                continue
            j = k
            while j < n_t - 1 and a.ring[j, r] and a.turning[j, r] == 0:
                j += 1
            if j == n_t - 1 or not a.ring[j, r]:
                continue  # left again, or the run ended, before moving round
            others = moving[k - 1] & (np.arange(n_r) != r)
            majority = np.sign(a.turning[k - 1, others].sum())
            side = "ccw" if majority > 0 else "cw" if majority < 0 else "none"
            setattr(c, f"entries_after_{side}", getattr(c, f"entries_after_{side}") + 1)
            setattr(c, f"ccw_after_{side}", getattr(c, f"ccw_after_{side}")
                    + int(a.turning[j, r] > 0))


def _count_reversal(c: RunCounts, reversed_: bool, dt: float, opposed: bool,
                    alone: bool) -> None:
    """Add one sample interval on the ring (with a known sense) and whether the robot
    turned round in it, by what was close by at its start."""
    if opposed:
        c.ring_opposed_s += dt
        c.reversals_opposed += int(reversed_)
        return
    c.ring_unopposed_s += dt
    c.reversals_unopposed += int(reversed_)
    if alone:
        c.ring_alone_s += dt
        c.reversals_alone += int(reversed_)


def _pair_counts(c: RunCounts, a: _PoseArrays, met, plan: AssemblyPlan, scan: float,
                 weights: Mapping[str, float] | None) -> None:
    """Add the co-searching pairs' exposure and meetings, by class, to ``c``
    (``met``: ``(time_s, robot, robot)`` of each meeting; ``scan``: the co-search's
    first seconds, left out; ``weights``: bond name -> the weight of its pairs'
    exposure, default 1)."""
    times, robots, searching, load, ring, turning, dt = (a.times, a.robots, a.searching,
                                                         a.load, a.ring, a.turning, a.dt)
    n_t, n_r = searching.shape
    since: dict[tuple[int, int], float] = {}
    for k in range(n_t):
        now = set()
        for i in range(n_r):
            if not searching[k, i]:
                continue
            for j in range(i + 1, n_r):
                bond = plan.bond_for(load[k, i], load[k, j]) if searching[k, j] else None
                if bond is not None:
                    now.add((i, j))
                    start = since.setdefault((i, j), float(times[k]))
                    if times[k] - start >= scan and k + 1 < n_t:
                        w = dt * (weights[bond.name] if weights is not None else 1.0)
                        key = "exposure_" + _class(ring[k, i], ring[k, j])
                        setattr(c, key, getattr(c, key) + w)
                        if ring[k, i] and ring[k, j] and turning[k, i] == turning[k, j] != 0:
                            c.exposure_ring_ring_same += w
        since = {p: s for p, s in since.items() if p in now}
        if k + 1 < n_t:
            for t, ra, rb in met:
                if not times[k] < t <= times[k + 1]:
                    continue
                i, j = np.searchsorted(robots, ra), np.searchsorted(robots, rb)
                start = since.get((i, j))
                if start is not None and t - start >= scan:
                    key = "meetings_" + _class(ring[k, i], ring[k, j])
                    setattr(c, key, getattr(c, key) + 1.0)
                    if ring[k, i] and ring[k, j] and turning[k, i] == turning[k, j] != 0:
                        c.meetings_ring_ring_same += 1.0


def read_run(folder: Path) -> RunCounts:
    """:func:`run_counts` of one run folder (``poses.csv``, events, ``summary.json``)."""
    folder = Path(folder)
    poses_file = folder / "poses.csv"
    if not poses_file.is_file():
        raise ValueError(f"{folder} has no poses.csv; valid: a run written with --poses-every")
    summary = json.loads((folder / "summary.json").read_text())
    events_file = folder / "events.parquet"
    events = (pd.read_parquet(events_file) if events_file.is_file()
              else pd.read_csv(folder / "events.csv"))
    scenario = summary["scenario"]
    plan = plan_from_table(scenario["plan"])
    return run_counts(pd.read_csv(poses_file, dtype={"carrying": str}), events, plan,
                      float(summary["arena_radius"]), strategy=scenario["strategy"],
                      pieces=scenario["pieces"], bond_prob=scenario["bond_prob"])


def _ratio(num: np.ndarray, den: np.ndarray) -> float:
    total = den.sum()
    return float(num.sum() / total) if total > 0 else math.nan


MOTION_CLASSES: Mapping[str, tuple[Sequence[str], Sequence[str]]] = {
    "ring_ring_same": (("meetings_ring_ring_same",), ("exposure_ring_ring_same",)),
    "ring_ring_other": (("meetings_ring_ring", "-meetings_ring_ring_same"),
                        ("exposure_ring_ring", "-exposure_ring_ring_same")),
    "ring_interior": (("meetings_ring_interior",), ("exposure_ring_interior",)),
    "interior_interior": (("meetings_interior_interior",), ("exposure_interior_interior",)),
}
"""The four classes of :func:`predicted_factor`: (meeting columns, exposure columns)."""

STATISTICS: Mapping[str, tuple[Sequence[str], Sequence[str], str]] = {
    "ring_share": (("ring_s",), ("search_s",), "search time on the ring"),
    "ccw_share": (("ccw",), ("ccw", "cw"), "ring samples moving counter-clockwise"),
    "traffic_share": (("ring_traffic_s",), ("ring_s",), "ring time with traffic"),
    "leave_rate_quiet": (("leaves_quiet",), ("ring_quiet_s",),
                         "leaving the ring (1/s), no traffic"),
    "leave_rate_traffic": (("leaves_traffic",), ("ring_traffic_s",),
                           "leaving the ring (1/s), with traffic"),
    "enter_rate": (("entries",), ("interior_s",), "entering the ring (1/s)"),
    "reverse_rate_opposed": (("reversals_opposed",), ("ring_opposed_s",),
                             "turning round on the ring (1/s), a robot moving the other "
                             "way close by"),
    "reverse_rate_unopposed": (("reversals_unopposed",), ("ring_unopposed_s",),
                               "turning round on the ring (1/s), otherwise"),
    "reverse_rate_alone": (("reversals_alone",), ("ring_alone_s",),
                           "turning round on the ring (1/s), no robot close by"),
    "reverse_rate_same_way_traffic": (("reversals_unopposed", "-reversals_alone"),
                                      ("ring_unopposed_s", "-ring_alone_s"),
                                      "turning round on the ring (1/s), robots close by, "
                                      "none moving the other way"),
    **{f"entry_ccw_after_{side}": ((f"ccw_after_{side}",), (f"entries_after_{side}",),
                                    f"robots entering the ring that go counter-clockwise, "
                                    f"{what}")
       for side, what in (("ccw", "most ring robots going counter-clockwise"),
                          ("cw", "most ring robots going clockwise"),
                          ("none", "no majority on the ring"))},
    "opposed_share": (("ring_opposed_s",), ("ring_opposed_s", "ring_unopposed_s"),
                      "ring time with a robot moving the other way close by"),
    "swarm_co_rotating_share": (("swarm_same_way",), ("swarm_ring_pairs",),
                                "pairs of robots on the ring (any state) moving the same "
                                "way round"),
    "co_rotating_share": (("exposure_ring_ring_same",), ("exposure_ring_ring",),
                          "co-searching pairs on the ring moving the same way round"),
    **{f"factor_{k}": ((f"meetings_{k}",), (f"exposure_{k}",), f"pairing factor, {k}")
       for k in CLASSES},
    "factor_ring_ring_same": (*MOTION_CLASSES["ring_ring_same"],
                              "pairing factor, ring_ring moving the same way round"),
    "factor_ring_ring_other": (*MOTION_CLASSES["ring_ring_other"],
                               "pairing factor, ring_ring otherwise (opposite, or one still)"),
    "factor_all": (tuple(f"meetings_{k}" for k in CLASSES),
                   tuple(f"exposure_{k}" for k in CLASSES), "pairing factor, every class"),
    **{f"exposure_share_{k}": ((f"exposure_{k}",), tuple(f"exposure_{j}" for j in CLASSES),
                               f"co-search pair-seconds, {k}") for k in CLASSES},
    "exposure_share_ring_ring_same": (("exposure_ring_ring_same",),
                                      tuple(f"exposure_{j}" for j in CLASSES),
                                      "co-search pair-seconds, ring_ring moving the same way"),
}
"""Statistic name -> (numerator columns, denominator columns, meaning). A factor's
denominator is the exposure times the geometric constant."""


def _columns(table: pd.DataFrame, names: Sequence[str]) -> np.ndarray:
    """Per run, the sum of the named columns (a leading ``-``: subtracted)."""
    return sum((-1.0 if n.startswith("-") else 1.0) * table[n.lstrip("-")].to_numpy(float)
               for n in names)


def population_table(name: str, runs: Sequence[RunCounts], seed: int = 0,
                     bootstrap: int = BOOTSTRAP) -> pd.DataFrame:
    """One row per statistic of :data:`STATISTICS`: estimate and 95% run-bootstrap interval."""
    if not runs:
        raise ValueError(f"population {name!r} has no runs")
    table = _table(runs)
    rng = np.random.default_rng(seed)
    picks = rng.integers(0, len(runs), size=(bootstrap, len(runs)))
    rows = []
    for stat, (nums, dens, meaning) in STATISTICS.items():
        num, den = _columns(table, nums), _columns(table, dens)
        if stat.startswith("factor_"):
            den = den * table["geometric_rate"].to_numpy(float)
        boots = np.array([_ratio(num[i], den[i]) for i in picks])
        boots = boots[np.isfinite(boots)]
        lo, hi = (np.quantile(boots, [0.025, 0.975]) if boots.size else (math.nan, math.nan))
        rows.append({"population": name, "statistic": stat, "meaning": meaning,
                     "estimate": _ratio(num, den), "ci_low": float(lo), "ci_high": float(hi),
                     "count": float(num.sum()), "runs": len(runs),
                     "robots_per_m_wall": float(np.mean(table["robots"] / table["wall_m"]))})
    for stat, column, meaning in (
            ("enter_rate_geometric", "geometric_entry_rate",
             "entering the ring (1/s), geometric (speed over mean chord)"),
            ("factor_ring_ring_opposite_geometric", "opposite_ring_factor",
             "pairing factor of two robots going round in opposite senses, geometric")):
        geo = float(table[column].mean())
        rows.append({**rows[-1], "statistic": stat, "estimate": geo, "ci_low": geo,
                     "ci_high": geo, "count": math.nan, "meaning": meaning})
    return pd.DataFrame(rows)


def _table(runs: Sequence[RunCounts]) -> pd.DataFrame:
    return pd.DataFrame([{f.name: getattr(r, f.name) for f in fields(RunCounts)} for r in runs])


def _class_factors(table: pd.DataFrame, idx: np.ndarray) -> np.ndarray:
    """Pooled factor of each :data:`MOTION_CLASSES` class over the runs ``idx``."""
    g = table["geometric_rate"].to_numpy(float)[idx]
    return np.array([_ratio(_columns(table, m)[idx], _columns(table, e)[idx] * g)
                     for m, e in MOTION_CLASSES.values()])


def _class_shares(table: pd.DataFrame, idx: np.ndarray) -> np.ndarray:
    """Share of the co-search pair-seconds in each class over the runs ``idx``
    (weighted by the geometric constant, as a factor's denominator is)."""
    g = table["geometric_rate"].to_numpy(float)[idx]
    parts = np.array([(_columns(table, e)[idx] * g).sum() for _, e in MOTION_CLASSES.values()])
    return parts / parts.sum() if parts.sum() > 0 else parts * math.nan


def predicted_factor(reference: Sequence[RunCounts], target: Sequence[RunCounts], seed: int = 0,
                     bootstrap: int = BOOTSTRAP) -> tuple[float, float, float]:
    """The target population's pooled pairing factor predicted from the reference
    population's factor of each motion class (:data:`MOTION_CLASSES`) and the target's
    own shares of co-search time in them: ``(estimate, ci_low, ci_high)``, the interval
    from resampling the runs of both. A class the reference never saw counts as 0."""
    ref, tgt = _table(reference), _table(target)
    rng = np.random.default_rng(seed)

    def one(ri: np.ndarray, ti: np.ndarray) -> float:
        return float(np.nansum(_class_factors(ref, ri) * _class_shares(tgt, ti)))

    est = one(np.arange(len(ref)), np.arange(len(tgt)))
    boots = [one(rng.integers(0, len(ref), len(ref)), rng.integers(0, len(tgt), len(tgt)))
             for _ in range(bootstrap)]
    lo, hi = np.quantile(boots, [0.025, 0.975])
    return est, float(lo), float(hi)


@dataclass(frozen=True)
class PosePopulation:
    """A population whose runs :func:`make_runs` writes with pose samples."""

    tag: str
    robots: int
    puzzles: int
    arena_radius: float | None
    runs: int
    strategy: str = "planned"

    @property
    def duration_s(self) -> float:
        """Experiment 4's run length for the strategy."""
        return DURATION_S[self.strategy]


POPULATIONS = (
    PosePopulation("8r_2p", 8, 2, None, 24),
    PosePopulation("4r_1p", 4, 1, None, 30),
    PosePopulation("16r_4p", 16, 4, None, 16),
    PosePopulation("8r_2p_a1.6", 8, 2, 1.6, 24),
    PosePopulation("32r_8p", 32, 8, None, 8),
    PosePopulation("stochastic_8r_2p", 8, 2, None, 16, "stochastic"),
    PosePopulation("stochastic_4r_1p", 4, 1, None, 16, "stochastic"),
    PosePopulation("stochastic_16r_4p", 16, 4, None, 12, "stochastic"),
    PosePopulation("stochastic_8r_2p_a1.6", 8, 2, 1.6, 16, "stochastic"),
)
"""Experiment 4's populations (the first of each strategy is its training one):
default arena (constant density) unless a radius is given."""
DURATION_S = {"planned": 250.0, "stochastic": 900.0}
"""Run length per strategy (experiment 4's)."""
POSES_EVERY_S = 0.5
SEED_BASE = 1000
"""Run ``i`` (from 1) of every population has seed ``SEED_BASE + i``."""


def _one_run(folder: str, robots: int, puzzles: int, arena_radius: float | None,
             seed: int, duration_s: float, strategy: str = "planned") -> str:
    """Write one run with pose samples into ``folder`` (atomically)."""
    from abm import Scenario, run
    from experiments.outputs import atomic_output_dir

    extra = {} if arena_radius is None else {"arena_radius": arena_radius}
    scenario = Scenario.from_toml(None, robots=robots, puzzles=puzzles, duration_s=duration_s,
                                  seed=seed, strategy=strategy, **extra)
    result = run(scenario, progress=False, poses_every_s=POSES_EVERY_S)
    with atomic_output_dir(folder) as tmp:
        result.write(tmp, plot=False)
    return folder


def make_runs(out: Path, populations: Sequence[PosePopulation] = POPULATIONS,
              workers: int | None = None,
              duration_s: float | None = None) -> dict[str, list[Path]]:
    """Run every population's runs into ``out/<tag>/run<i>`` (a finished run, one with
    ``summary.json``, is kept), in up to ``workers`` processes: tag -> run folders.
    ``duration_s``: instead of each strategy's :data:`DURATION_S`."""
    from experiments.parallel import map_in_processes

    folders = {p.tag: [Path(out) / p.tag / f"run{i}" for i in range(1, p.runs + 1)]
               for p in populations}
    calls = [(str(f), p.robots, p.puzzles, p.arena_radius, SEED_BASE + i,
              duration_s if duration_s is not None else p.duration_s, p.strategy)
             for p in populations for i, f in enumerate(folders[p.tag], start=1)
             if not (f / "summary.json").is_file()]
    map_in_processes(_one_run, calls, workers)
    return folders


def _by_strategy(populations: Sequence[PosePopulation]) -> list[list[PosePopulation]]:
    groups: dict[str, list[PosePopulation]] = {}
    for p in populations:
        groups.setdefault(p.strategy, []).append(p)
    return list(groups.values())


MAX_CHAIN_ROBOTS = 64
"""Largest population :func:`ring_order_chain` solves (its states grow as N^2 / 2)."""


def ring_order_chain(n: int, enter_rate: float, leave_rate: float, ccw_share: float,
                     oncoming_pair_rate: float, turn_rate: float,
                     follow: tuple[float, float] | None = None) -> tuple[float, float]:
    """The swarm's order that the measured ring rates alone make: the stationary
    distribution of the counts ``(C, W)`` of ``n`` robots on the ring moving
    counter-clockwise and clockwise (the rest in the interior), a continuous-time
    Markov chain with: entering at ``enter_rate`` each, counter-clockwise with
    probability ``ccw_share``; leaving at ``leave_rate`` each; each robot of an
    oncoming pair turning round at ``oncoming_pair_rate`` per pair (``C W`` pairs);
    every ring robot turning round at ``turn_rate`` otherwise. ``follow``: entering robots
    join the ring's flow instead, counter-clockwise with probability ``follow[0]`` while
    more ring robots go counter-clockwise, ``follow[1]`` while more go clockwise, and
    ``ccw_share`` on a tie (as ``entry_ccw_after_*`` measures them).

    Returns:
        ``(co_rotating, ring_share)``: the stationary share of pairs of ring robots
        moving the same way round (pair-weighted, as ``swarm_co_rotating_share``
        counts it) and the mean share of robots on the ring.
    """
    if not 1 <= n <= MAX_CHAIN_ROBOTS:
        raise ValueError(f"n={n!r} is invalid; valid: 1..{MAX_CHAIN_ROBOTS} robots")
    states = [(c, w) for c in range(n + 1) for w in range(n + 1 - c)]
    index = {st: i for i, st in enumerate(states)}
    q = np.zeros((len(states), len(states)))
    for (c, w), i in index.items():
        inside = n - c - w
        p = ccw_share if follow is None or c == w else follow[0] if c > w else follow[1]
        for target, rate in (((c + 1, w), inside * enter_rate * p),
                             ((c, w + 1), inside * enter_rate * (1 - p)),
                             ((c - 1, w), c * leave_rate), ((c, w - 1), w * leave_rate),
                             ((c + 1, w - 1), c * w * oncoming_pair_rate + w * turn_rate),
                             ((c - 1, w + 1), c * w * oncoming_pair_rate + c * turn_rate)):
            if rate > 0 and target in index:
                q[i, index[target]] += rate
                q[i, i] -= rate
    a = np.vstack([q.T, np.ones(len(states))])
    b = np.zeros(len(states) + 1)
    b[-1] = 1.0
    pi = np.linalg.lstsq(a, b, rcond=None)[0]
    c, w = np.array(states, float).T
    ring = c + w
    pairs = float(pi @ (ring * (ring - 1)))
    same = float(pi @ (c * (c - 1) + w * (w - 1)))
    return (same / pairs if pairs > 0 else math.nan), float(pi @ ring) / n


def _pooled(table: pd.DataFrame, num: Sequence[str], den: Sequence[str]) -> float:
    """A rate pooled over the runs of ``table`` (:func:`_table`)."""
    return _ratio(_columns(table, num), _columns(table, den))


def _statistics(runs: Mapping[str, Sequence[RunCounts]], stats: pd.DataFrame | None,
                seed: int) -> pd.DataFrame:
    """``stats`` (every population's :func:`population_table`, indexed by population and
    statistic), computed from ``runs`` when not given."""
    if stats is None:
        stats = pd.concat([population_table(n, c, seed) for n, c in runs.items()])
    return stats.set_index(["population", "statistic"])


def order_table(runs: Mapping[str, Sequence[RunCounts]], reference: str, seed: int = 0,
                stats: pd.DataFrame | None = None) -> pd.DataFrame:
    """Per population: the swarm's measured co-rotating share beside
    :func:`ring_order_chain` with the reference population's rates (leaving, turning
    round, counter-clockwise share) and the population's own geometry (entering at
    :func:`geometric_entry_rate`; an oncoming pair within :data:`TRAFFIC_RADIUS_M` for
    ``2 r / L`` of the time, ``L`` the ring's length at :data:`RING_LINE_M`), and beside
    ``q^2 + (1 - q)^2``, what the reference's counter-clockwise share ``q`` gives alone;
    the chain with the reference's entering robots joining the flow
    (``chain_joining_co_rotating``: the ``follow`` of :func:`ring_order_chain`);
    and the spread of the population's runs' own counter-clockwise shares. ``stats``:
    every population's :func:`population_table`, if already computed."""
    stats = _statistics(runs, stats, seed)
    ref = _table(runs[reference])
    leave = _pooled(ref, ("leaves_quiet", "leaves_traffic"), ("ring_quiet_s", "ring_traffic_s"))
    oncoming = _pooled(ref, ("reversals_opposed",), ("ring_opposed_s",))
    other = _pooled(ref, ("reversals_unopposed",), ("ring_unopposed_s",))
    q = _pooled(ref, ("ccw",), ("ccw", "cw"))
    joined = tuple(_pooled(ref, (f"ccw_after_{side}",), (f"entries_after_{side}",))
                   for side in ("ccw", "cw", "none"))
    known = all(math.isfinite(x) for x in (leave, oncoming, other, q))
    rows = []
    for name, counts in runs.items():
        table = _table(counts)
        n = int(table["robots"].iloc[0])
        ring_m = ring_length(HexArena(float(table["wall_m"].iloc[0]) / 6.0))
        solvable = n <= MAX_CHAIN_ROBOTS and ring_m > 0 and known
        rates = (n, float(table["geometric_entry_rate"].iloc[0]), leave, q,
                 oncoming * 2 * TRAFFIC_RADIUS_M / ring_m, other)
        chain = ring_order_chain(*rates) if solvable else (math.nan, math.nan)
        follow = (ring_order_chain(*rates[:3], joined[2], *rates[4:], follow=joined[:2])[0]
                  if solvable and all(math.isfinite(x) for x in joined) else math.nan)
        row = stats.loc[(name, "swarm_co_rotating_share")]
        total = (table["ccw"] + table["cw"]).to_numpy(float)
        run_ccw = np.divide(table["ccw"].to_numpy(float), total, out=np.full(len(total), np.nan),
                            where=total > 0)
        rows.append({"population": name, "robots": n, "reference": reference,
                     "co_rotating": row["estimate"], "co_rotating_ci_low": row["ci_low"],
                     "co_rotating_ci_high": row["ci_high"], "chain_co_rotating": chain[0],
                     "chain_ring_share": chain[1], "chain_joining_co_rotating": follow,
                     "bias_alone": q * q + (1 - q) ** 2,
                     "run_ccw_min": float(np.nanmin(run_ccw)) if total.any() else math.nan,
                     "run_ccw_max": float(np.nanmax(run_ccw)) if total.any() else math.nan,
                     "runs_mostly_clockwise": int((run_ccw < 0.5).sum())})
    return pd.DataFrame(rows)


def prediction_table(runs: Mapping[str, Sequence[RunCounts]], reference: str,
                     seed: int = 0, stats: pd.DataFrame | None = None) -> pd.DataFrame:
    """Per population: its pooled pairing factor beside the one :func:`predicted_factor`
    gives from ``reference``'s class factors, and beside ``reference``'s own. ``stats``:
    every population's :func:`population_table`, if already computed."""
    stats = _statistics(runs, stats, seed)
    rows = []
    for name, counts in runs.items():
        own = stats.loc[(name, "factor_all")]
        est, lo, hi = predicted_factor(runs[reference], counts, seed)
        rows.append({"population": name, "runs": len(counts),
                     "robots_per_m_wall": own["robots_per_m_wall"],
                     "factor": own["estimate"], "factor_ci_low": own["ci_low"],
                     "factor_ci_high": own["ci_high"], "reference": reference,
                     "reference_factor": stats.loc[(reference, "factor_all"), "estimate"],
                     "predicted": est, "predicted_ci_low": lo, "predicted_ci_high": hi})
    return pd.DataFrame(rows)


FACTOR_CLASSES = (("factor_ring_ring_same", "both on the ring, same way round"),
                  ("factor_ring_ring_other", "both on the ring, otherwise"),
                  ("factor_ring_interior", "one on the ring"),
                  ("factor_interior_interior", "neither"))


def plot_wall_round(table: pd.DataFrame, order: pd.DataFrame,
                    strategies: Mapping[str, str], path: Path) -> Path:
    """``wall_round.png``: (left) the swarm's co-rotating share against the robots per
    metre of wall, measured with its 95% interval and from :func:`ring_order_chain`,
    per strategy; (right) the pairing factor of each class of co-searching pair,
    planned strategy. ``strategies``: population -> strategy."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from abm.outputs.palette import SPECIES_CYCLE, strategy_colour
    from experiments.plots import save

    per_m = table.drop_duplicates("population").set_index("population")["robots_per_m_wall"]
    fig, (left, right) = plt.subplots(1, 2, figsize=(10.0, 4.2))
    for strategy in dict.fromkeys(strategies.values()):
        rows = order[order["population"].map(strategies) == strategy]
        x = rows["population"].map(per_m).to_numpy(float)
        err = np.vstack([rows["co_rotating"] - rows["co_rotating_ci_low"],
                         rows["co_rotating_ci_high"] - rows["co_rotating"]])
        colour = strategy_colour(strategy)
        left.errorbar(x, rows["co_rotating"], yerr=err, fmt="o", color=colour, capsize=3,
                      label=f"{strategy}: measured (95% CI)")
        left.plot(x, rows["chain_co_rotating"], "x", color=colour, markersize=8,
                  label=f"{strategy}: Markov chain of the measured rates")
    left.set_xlabel("robots per metre of wall (1/m)")
    left.set_ylabel("pairs of ring robots moving the same way round")
    left.set_ylim(0.4, 1.02)
    left.legend(fontsize=7)
    planned = table[table["population"].map(strategies) == "planned"]
    for i, (stat, label) in enumerate(FACTOR_CLASSES):
        rows = planned[planned["statistic"] == stat]
        x = rows["population"].map(per_m).to_numpy(float) + 0.015 * (i - 1.5)
        err = np.vstack([rows["estimate"] - rows["ci_low"], rows["ci_high"] - rows["estimate"]])
        right.errorbar(x, rows["estimate"], yerr=np.clip(err, 0, None), fmt="o", capsize=3,
                       color=SPECIES_CYCLE[i % len(SPECIES_CYCLE)], label=label)
    right.axhline(1.0, color=SPECIES_CYCLE[-1], linewidth=0.8, linestyle=":")
    right.set_xlabel("robots per metre of wall (1/m)")
    right.set_ylabel("pairing factor (meetings over well-mixed)")
    right.set_title("planned: co-searching pairs by class", fontsize=9)
    right.legend(fontsize=7)
    fig.tight_layout()
    return save(fig, path)


def _run_folders(spec: str) -> list[Path]:
    out: list[Path] = []
    for part in spec.split(","):
        folder = Path(part)
        if (folder / "poses.csv").is_file():
            out.append(folder)
        elif folder.is_dir():
            out += sorted(p for p in folder.iterdir() if (p / "poses.csv").is_file())
        else:
            raise ValueError(f"{part!r} is not a folder; valid: a run folder with poses.csv, "
                             "or a folder of them")
    if not out:
        raise ValueError(f"{spec!r} holds no run with poses.csv; valid: runs written with "
                         "--poses-every")
    return out


def analyse(populations: Mapping[str, Iterable[Path]], seed: int = 0) -> pd.DataFrame:
    """:func:`population_table` of every population (name -> run folders)."""
    return pd.concat([population_table(name, [read_run(f) for f in folders], seed)
                      for name, folders in populations.items()], ignore_index=True)


USAGE = ("usage: python -m experiments.wall_round OUT_DIR [--workers N]\n"
         "       python -m experiments.wall_round --measure OUT.csv NAME=RUN_DIR[,RUN_DIR...] ...")


def _show(table: pd.DataFrame, columns: Sequence[str]) -> None:
    with pd.option_context("display.width", 200, "display.max_rows", 500):
        print(table[list(columns)].to_string(index=False))


def main(argv: Sequence[str] | None = None) -> int:
    """``OUT_DIR [--workers N]``: run :data:`POPULATIONS` with pose samples into OUT_DIR
    (finished runs are kept), then write ``wall_round.csv`` (every statistic),
    ``predicted.csv`` (:func:`prediction_table` of each strategy's populations from its
    first, the training one), ``ring_order.csv`` (:func:`order_table`, likewise) and
    ``wall_round.png`` there.
    ``--measure OUT.csv NAME=RUNS...``: the statistics of runs already written."""
    args = list(sys.argv[1:] if argv is None else argv)
    try:
        if args[:1] == ["--measure"]:
            if len(args) < 3 or any("=" not in a for a in args[2:]):
                raise IndexError
            out = check_output_file(args[1], "OUT.csv")
            pops = {}
            for spec in args[2:]:
                name, _, dirs = spec.partition("=")
                pops[name] = _run_folders(dirs)
            table = analyse(pops)
            write_text_atomic(out, table.to_csv(index=False))
            _show(table, ["population", "statistic", "estimate", "ci_low", "ci_high", "count",
                          "runs"])
            return 0
        workers = None
        if len(args) == 3 and args[1] == "--workers":
            if not args[2].isdigit() or int(args[2]) < 1:
                raise ValueError(f"--workers {args[2]!r} is invalid; valid: an integer >= 1")
            workers = int(args[2])
        elif len(args) != 1 or args[0].startswith("-"):
            raise IndexError
        out_dir = check_output_target(args[0], "OUT_DIR")
        if out_dir.is_dir():
            for name in ("wall_round.csv", "predicted.csv", "ring_order.csv",
                         "wall_round.png"):
                check_output_file(out_dir / name, "OUT_DIR")
        folders = make_runs(out_dir, workers=workers)
        counts = {tag: [read_run(f) for f in fs] for tag, fs in folders.items()}
        table = pd.concat([population_table(tag, c) for tag, c in counts.items()],
                          ignore_index=True)
        groups = [({p.tag: counts[p.tag] for p in g}, g[0].tag) for g in _by_strategy(POPULATIONS)]
        predicted = pd.concat([prediction_table(c, ref, stats=table) for c, ref in groups],
                              ignore_index=True)
        order = pd.concat([order_table(c, ref, stats=table) for c, ref in groups],
                          ignore_index=True)
    except IndexError:
        print(USAGE, file=sys.stderr)
        return 2
    except (ExperimentError, ValueError, OSError, KeyError) as exc:
        print(f"error: {str(exc).splitlines()[0]}", file=sys.stderr)
        return 2
    write_text_atomic(out_dir / "wall_round.csv", table.to_csv(index=False))
    write_text_atomic(out_dir / "predicted.csv", predicted.to_csv(index=False))
    write_text_atomic(out_dir / "ring_order.csv", order.to_csv(index=False))
    plot_wall_round(table, order, {p.tag: p.strategy for p in POPULATIONS},
                    out_dir / "wall_round.png")
    _show(table, ["population", "statistic", "estimate", "ci_low", "ci_high", "count", "runs"])
    _show(predicted, ["population", "runs", "robots_per_m_wall", "factor", "factor_ci_low",
                      "factor_ci_high", "predicted", "predicted_ci_low", "predicted_ci_high"])
    _show(order, ["population", "robots", "co_rotating", "co_rotating_ci_low",
                  "co_rotating_ci_high", "chain_co_rotating", "chain_ring_share", "bias_alone"])
    return 0


if __name__ == "__main__":
    sys.exit(main())
