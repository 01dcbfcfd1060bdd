"""How fast compatible searching robots find each other, measured from event logs.

The phase network's partner search is well mixed: two robots in
SEARCH_FOR_ROBOT whose loads a plan bond joins begin a pairing at a constant
rate, the geometric constant ``2 R (4 v / pi) / A``
(:meth:`reactions.phase_network.Geometry.geometric_pairing_rate`). Well mixed means
the chance of meeting in the next second does not depend on how long the two
have searched already. This module measures that chance from the runs.

From a run's events (``robot_state`` rows and the magnet ``lock`` /
``unlock`` rows with ``robot``, ``piece``, ``other_piece``, ``magnet``) it
builds every robot's search episodes (a visit to SEARCH_FOR_ROBOT with the
load it carries, read from the bar and side magnets), and every pair of
episodes of two robots whose loads a bond joins and that overlap in time.
Such a pair is *co-searching* from the later start to the earlier end; it
ends in a meeting when both robots leave SEARCH_FOR_ROBOT for
ALIGN_WITH_ROBOT within :data:`MEET_WINDOW_S` of each other (planned
strategy), or when a side magnet joins their two loads (stochastic
strategy: the robots never pair, their loads bond on contact; an episode
also ends, :data:`BONDED`, when its load changes that way). The meeting
hazard in a bin of co-search age is meetings over pair-seconds of exposure
in that bin; its 95% interval comes from resampling whole runs.

A pair still co-searching when the run ends is censored: it adds exposure,
not a meeting. Loads are named by their composition (the first plan species
with those base pieces).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from reactions.errors import ReactionsError
from reactions.plan import AssemblyPlan

SEARCH_ROBOT = "SEARCH_FOR_ROBOT"
ALIGN_ROBOT = "ALIGN_WITH_ROBOT"
MEET_WINDOW_S = 0.1
"""Two robots that leave SEARCH_FOR_ROBOT for ALIGN_WITH_ROBOT this close in time
met each other (the pairing handshake takes one or two 32 ms steps)."""
BONDED = "BONDED"
"""Exit of a search stay whose load a side magnet joined to another robot's."""
SPLIT = "SPLIT"
"""Exit of a search stay whose load broke while the robot searched on (stochastic)."""
AGE_BINS_S = (0.0, 5.0, 15.0, 30.0, 60.0, 120.0, math.inf)
"""Co-search age bins (s). The first holds the scans and retries that begin a pairing
at once (partners already in range); a well-mixed search has one hazard in all others."""
COLUMNS = ("age_low_s", "age_high_s", "meetings", "exposure_pair_s", "hazard_per_s",
           "ci_low", "ci_high", "runs")


@dataclass(frozen=True)
class SearchEpisode:
    """One robot's stay in SEARCH_FOR_ROBOT with one load.

    Attributes:
        robot: Robot id.
        start_s: When it began (entered the state, or its load changed).
        end_s: When it ended (the run's end if it never did).
        load: Plan species it carried (``""`` if unknown).
        exit_state: The state it left for; :data:`BONDED` (a side magnet
            joined its load to another robot's), :data:`SPLIT` (its load broke
            while it searched on), or ``""`` (still searching at the end).
        partner: For :data:`BONDED`, the robot whose load it bonded with (-1: none).
    """

    robot: int
    start_s: float
    end_s: float
    load: str
    exit_state: str
    partner: int = -1


def _species_by_composition(plan: AssemblyPlan) -> dict[tuple, str]:
    out: dict[tuple, str] = {}
    for s in plan.species:
        key = tuple(sorted((b, int(n)) for b, n in plan.composition[s].items() if n))
        out.setdefault(key, s)
    return out


def search_episodes(events: pd.DataFrame, piece_types: Sequence[str], plan: AssemblyPlan,
                    t_end: float) -> list[SearchEpisode]:
    """Every robot's SEARCH_FOR_ROBOT stays, one per load it carried.

    Args:
        events: One run's events.
        piece_types: The base type of every piece id (placement order).
        plan: The plan (names loads).
        t_end: The run's end (s): an open stay ends here.
    """
    need = {"time_s", "kind", "robot", "piece", "other_piece", "magnet", "from_state",
            "to_state"}
    missing = need - set(events.columns)
    if missing:
        raise ReactionsError(f"events table lacks columns {sorted(missing)}")
    names = _species_by_composition(plan)
    links: dict[int, set[int]] = {}
    bar: dict[int, int] = {}
    released: dict[int, tuple[int, float]] = {}
    open_since: dict[int, tuple[float, str]] = {}
    out: list[SearchEpisode] = []

    def group_of(piece: int) -> set[int]:
        seen, todo = {piece}, [piece]
        while todo:
            for q in links.get(todo.pop(), ()):
                if q not in seen:
                    seen.add(q)
                    todo.append(q)
        return seen

    def load_of(robot: int) -> str:
        piece = bar.get(robot)
        if piece is None:
            return ""
        counts: dict[str, int] = {}
        for q in group_of(piece):
            if not 0 <= q < len(piece_types):
                return ""
            counts[piece_types[q]] = counts.get(piece_types[q], 0) + 1
        return names.get(tuple(sorted(counts.items())), "")

    def holders(t: float, group: set[int]) -> list[int]:
        """Robots holding a piece of ``group`` (or that let go of one at this very step)."""
        held = dict(bar)
        held.update({r: piece for r, (piece, when) in released.items()
                     if r not in held and abs(t - when) <= MEET_WINDOW_S})
        return sorted(r for r, piece in held.items() if piece in group)

    def close(r: int, t: float, exit_state: str, partner: int = -1) -> bool:
        """End robot ``r``'s open stay (or relabel one it ended at this step); True if open."""
        if r in open_since:
            start, load = open_since.pop(r)
            out.append(SearchEpisode(r, start, t, load, exit_state, partner))
            return True
        for i in range(len(out) - 1, -1, -1):  # left SEARCH_FOR_ROBOT at this very step
            e = out[i]
            if e.robot == r:
                if exit_state == BONDED and abs(e.end_s - t) <= MEET_WINDOW_S:
                    out[i] = SearchEpisode(r, e.start_s, e.end_s, e.load, BONDED, partner)
                break
        return False

    ev = events.sort_values("time_s", kind="stable")
    for t, kind, robot, piece, other, magnet, a, b in zip(
            ev["time_s"].to_numpy(float), ev["kind"], ev["robot"], ev["piece"],
            ev["other_piece"], ev["magnet"], ev["from_state"], ev["to_state"], strict=True):
        t = float(t)
        if kind in ("lock", "unlock") and magnet == "bar" and not pd.isna(robot):
            if kind == "lock" and not pd.isna(piece):
                bar[int(robot)] = int(piece)
            else:
                gone = bar.pop(int(robot), None)
                if gone is not None:
                    released[int(robot)] = (gone, t)
        elif kind in ("lock", "unlock") and magnet == "side" and not (
                pd.isna(piece) or pd.isna(other)):
            p, q = int(piece), int(other)
            if kind == "lock":
                side_a, side_b = holders(t, group_of(p)), holders(t, group_of(q))
                still = []
                for mine, theirs in ((side_a, side_b), (side_b, side_a)):
                    for r in mine:
                        if close(r, t, BONDED, theirs[0] if theirs else -1):
                            still.append(r)
                links.setdefault(p, set()).add(q)
                links.setdefault(q, set()).add(p)
            else:
                still = [r for r in holders(t, group_of(p)) if r in open_since
                         and close(r, t, SPLIT)]
                links.get(p, set()).discard(q)
                links.get(q, set()).discard(p)
            for r in still:  # still searching, with the new load
                open_since[r] = (t, load_of(r))
        elif kind == "robot_state" and not pd.isna(robot):
            r = int(robot)
            if a == SEARCH_ROBOT and r in open_since:
                start, load = open_since.pop(r)
                out.append(SearchEpisode(r, start, t, load, str(b)))
            if b == SEARCH_ROBOT:
                open_since[r] = (t, load_of(r))
    for r, (start, load) in open_since.items():
        out.append(SearchEpisode(r, start, float(t_end), load, ""))
    return out


def co_searches(episodes: Iterable[SearchEpisode], plan: AssemblyPlan,
                weight: Callable[[str], float] | None = None) -> np.ndarray:
    """``(duration_s, met, weight, bond, age_a, age_b)`` of every co-searching pair of one
    run (shape (n, 6)).

    ``met`` is 1 for the pair that met and 0 otherwise; ``bond`` is the index
    in ``plan.bonds`` of the bond that joins the two loads; ``age_a`` and
    ``age_b`` are how long each robot's stay had lasted when the pair began. A :data:`BONDED`
    stay names its partner. Two stays that ended in ALIGN_WITH_ROBOT within
    :data:`MEET_WINDOW_S` met each other unless either has several such
    candidates (the log does not say who paired with whom): then each of
    their pairs counts ``1 / max(candidates)``, so the meetings still add up
    to the pairings. ``weight(bond_name)`` scales the pair's expected
    meetings in :func:`pairing_factor` (the stochastic strategy: the bond's
    probability, as the network's contact reaction has it); default 1.
    """
    eps = [e for e in episodes if e.load]
    bond_index = {b.name: j for j, b in enumerate(plan.bonds)}
    pairs = []
    for i, x in enumerate(eps):
        for y in eps[i + 1:]:
            if x.robot == y.robot:
                continue
            bond = plan.bond_for(x.load, y.load)
            if bond is None:
                continue
            start, end = max(x.start_s, y.start_s), min(x.end_s, y.end_s)
            if end <= start:
                continue
            pairs.append((x, y, end - start, weight(bond.name) if weight else 1.0,
                          bond_index[bond.name], start - x.start_s, start - y.start_s))
    aligned: dict[SearchEpisode, int] = {}
    for x, y, *_ in pairs:
        if _aligned_together(x, y):
            aligned[x] = aligned.get(x, 0) + 1
            aligned[y] = aligned.get(y, 0) + 1
    rows = []
    for x, y, d, w, j, age_x, age_y in pairs:
        if x.exit_state == BONDED and y.exit_state == BONDED:
            met = float(x.partner == y.robot and y.partner == x.robot)
        elif _aligned_together(x, y):
            met = 1.0 / max(aligned[x], aligned[y])
        else:
            met = 0.0
        rows.append((d, met, w, j, age_x, age_y))
    return np.asarray(rows, float).reshape(-1, 6)


def _aligned_together(x: SearchEpisode, y: SearchEpisode) -> bool:
    return (x.exit_state == ALIGN_ROBOT and y.exit_state == ALIGN_ROBOT
            and abs(x.end_s - y.end_s) <= MEET_WINDOW_S)


def _weighted(pairs: np.ndarray) -> np.ndarray:
    """``(n, 3)`` or more columns; a ``(n, 2)`` array gets weight 1."""
    pairs = np.asarray(pairs, float)
    if pairs.size == 0:
        return np.zeros((0, 6))
    if pairs.shape[1] == 2:
        return np.column_stack([pairs, np.ones(len(pairs))])
    return pairs


def _binned(pairs: np.ndarray, edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Meetings and exposure (pair-s) per age bin of a set of co-searching pairs."""
    pairs = _weighted(pairs)
    low, high = edges[:-1], edges[1:]
    d = pairs[:, :1]
    exposure = np.clip(np.minimum(d, high) - low, 0.0, None).sum(axis=0)
    # bins are (low, high]: a pair that met at exactly ``high`` had its exposure below it
    idx = np.clip(np.searchsorted(edges, pairs[:, 0], side="left") - 1, 0, low.size - 1)
    meetings = np.bincount(idx, weights=pairs[:, 1], minlength=low.size)
    return meetings, exposure


def meeting_hazard(runs: Sequence[np.ndarray], bins: Sequence[float] = AGE_BINS_S,
                   bootstrap: int = 1000, seed: int = 0) -> pd.DataFrame:
    """Meeting hazard per co-search age bin with run-bootstrap 95% intervals.

    Args:
        runs: One :func:`co_searches` array per run.
        bins: Age bin edges (s), increasing from 0.
        bootstrap: Resamples of the runs.
        seed: Seed of the resampling.

    Returns:
        One row per bin (:data:`COLUMNS`), then a row ``age_low_s = 5`` to
        ``inf`` over every bin after the first (the searches that did not end at once).
    """
    if not runs:
        raise ReactionsError("no runs to measure the partner search on")
    edges = np.asarray(bins, float)
    if edges.size < 2 or edges[0] != 0 or np.any(np.diff(edges) <= 0):
        raise ReactionsError(f"bins must increase from 0, got {list(bins)!r}")
    if isinstance(bootstrap, bool) or not isinstance(bootstrap, int) or bootstrap < 1:
        raise ReactionsError(f"bootstrap must be an integer >= 1, got {bootstrap!r}")
    per_run = [_binned(p, edges) for p in runs]
    m = np.array([x[0] for x in per_run])
    e = np.array([x[1] for x in per_run])
    # the searches that did not end at once: every bin after the first, pooled
    m = np.column_stack([m, m[:, 1:].sum(axis=1)])
    e = np.column_stack([e, e[:, 1:].sum(axis=1)])
    rng = np.random.default_rng(seed)
    draws = rng.integers(0, len(runs), size=(bootstrap, len(runs)))
    with np.errstate(invalid="ignore", divide="ignore"):
        point = m.sum(axis=0) / e.sum(axis=0)
        boot = m[draws].sum(axis=1) / e[draws].sum(axis=1)
    lows = [*edges[:-1], edges[1]]
    highs = [*edges[1:], math.inf]
    rows = []
    for j in range(point.size):
        col = boot[:, j][np.isfinite(boot[:, j])]
        ci = (np.quantile(col, [0.025, 0.975]) if col.size and math.isfinite(point[j])
              else (math.nan, math.nan))
        rows.append((float(lows[j]), float(highs[j]), float(m[:, j].sum()),
                     float(e[:, j].sum()), float(point[j]), float(ci[0]), float(ci[1]),
                     len(runs)))
    return pd.DataFrame(rows, columns=list(COLUMNS))


@dataclass(frozen=True)
class PairingFactor:
    """The measured partner-search constant over the geometric one.

    Attributes:
        factor: Meetings of co-searching pairs older than the first age bin,
            over the meetings a well-mixed search at the geometric constant
            (times each pair's weight) would give in the same pair-seconds
            (NaN without exposure).
        ci95: Run-bootstrap 95% interval.
        meetings: Those meetings.
        exposure_pair_s: Those pair-seconds.
        expected: Meetings at the geometric constant.
        runs: Runs measured.
    """

    factor: float
    ci95: tuple[float, float]
    meetings: int
    exposure_pair_s: float
    expected: float
    runs: int


def pairing_factor(runs: Sequence[np.ndarray], geometric_rates: Sequence[float],
                   after_s: float = AGE_BINS_S[1], bootstrap: int = 1000,
                   seed: int = 0) -> PairingFactor:
    """Measured over geometric partner-search constant, pooled over runs (and arenas).

    Only co-search time after ``after_s`` counts: a pairing that begins at once
    (a partner already within radio range, or the retry of a failed pairing)
    is the network's scan and retry, not its swept search.

    Args:
        runs: One :func:`co_searches` array per run.
        geometric_rates: The geometric constant (per s per pair) of each run's arena.
        after_s: Co-search age (s) from which exposure and meetings count.
        bootstrap: Resamples of the runs.
        seed: Seed of the resampling.
    """
    if len(runs) != len(geometric_rates):
        raise ReactionsError("give one geometric rate per run")
    if isinstance(bootstrap, bool) or not isinstance(bootstrap, int) or bootstrap < 1:
        raise ReactionsError(f"bootstrap must be an integer >= 1, got {bootstrap!r}")
    if not runs:
        raise ReactionsError("no runs to measure the partner search on")
    m = np.zeros(len(runs))
    e = np.zeros(len(runs))
    x = np.zeros(len(runs))
    for i, pairs in enumerate(runs):
        pairs = _weighted(pairs)
        late = pairs[pairs[:, 0] > after_s]
        m[i] = late[:, 1].sum()
        span = np.clip(pairs[:, 0] - after_s, 0.0, None)
        e[i] = span.sum()
        x[i] = (span * pairs[:, 2]).sum() * float(geometric_rates[i])
    if x.sum() <= 0:
        return PairingFactor(math.nan, (math.nan, math.nan), 0, 0.0, 0.0, len(runs))
    rng = np.random.default_rng(seed)
    draws = rng.integers(0, len(runs), size=(bootstrap, len(runs)))
    with np.errstate(invalid="ignore", divide="ignore"):
        boot = m[draws].sum(axis=1) / x[draws].sum(axis=1)
    boot = boot[np.isfinite(boot)]
    lo, hi = np.quantile(boot, [0.025, 0.975]) if boot.size else (math.nan, math.nan)
    return PairingFactor(float(m.sum() / x.sum()), (float(lo), float(hi)), round(m.sum()),
                         float(e.sum()), float(x.sum()), len(runs))


def bond_factors(runs: Sequence[np.ndarray], geometric_rates: Sequence[float],
                 plan: AssemblyPlan, after_s: float = AGE_BINS_S[1], bootstrap: int = 1000,
                 seed: int = 0) -> dict[str, PairingFactor]:
    """:func:`pairing_factor` of each plan bond: only the pairs that bond joins.

    The loads of different bonds meet at different rates where the bond needs
    faces that the carried pieces rarely present to each other; pooled over
    bonds, that alone makes the hazard fall with a pair's age (the pairs of
    the quick bonds leave first). Each bond's factor is resampled over the
    same runs.

    Args:
        runs: One :func:`co_searches` array per run (with its bond column).
        geometric_rates: The geometric constant (per s per pair) of each run's arena.
        plan: The plan whose bonds index the bond column.
        after_s: Co-search age (s) from which exposure and meetings count.
        bootstrap: Resamples of the runs.
        seed: Seed of the resampling.
    """
    out = {}
    for j, bond in enumerate(plan.bonds):
        mine = []
        for pairs in runs:
            pairs = _weighted(pairs)
            if pairs.shape[1] < 4:
                raise ReactionsError("co-searching pairs lack their bond column")
            mine.append(pairs[pairs[:, 3] == j])
        out[bond.name] = pairing_factor(mine, geometric_rates, after_s, bootstrap, seed)
    return out


SLICE_S = 1.0
"""Co-search time is cut into slices this long (s) for :func:`carrier_classes`: each
slice's class probabilities are taken at its middle."""
SETTLE_RATE_BOUNDS = (1e-4, 1.0)
"""Search range of the settling rate (1/s): a mean fresh time of 1 s to about 3 h."""
SETTLED_FACTOR_BOUNDS = (1e-3, 1.0)
"""Search range of the settled pairs' factor."""


@dataclass(frozen=True)
class CarrierClasses:
    """Fresh and settled carriers, fitted to the co-searching pairs (marginal-hazard likelihood).

    A robot's stay in SEARCH_FOR_ROBOT begins fresh and becomes settled at
    ``settle_rate`` (each robot on its own). A pair with a fresh robot meets
    at ``bond_factors[bond]`` times the geometric constant (times each
    pair's weight); two settled robots at ``settled_factor`` times that. So
    a robot's chance of being fresh at stay age ``a`` is ``exp(-settle_rate
    a)``, and a pair's hazard at the robots' ages ``a, b`` is ``bond_factor
    g w (1 - (1 - settled_factor)(1 - e^{-k a})(1 - e^{-k b}))``.

    That hazard averages the classes with their prior chances; it does not
    condition on the pair's survival (a pair with a fresh robot tends to
    meet sooner, so the pairs still apart are more often settled than
    ``e^{-k a}`` says). It is a pseudo-likelihood: on synthetic pairs whose
    robots keep their class (the test suite's), the settling rate comes out
    up to about 1.5x too high, the settled factor up to about 20% too low
    and the fresh factors about 10% too high; on the training runs a fit of
    the full per-pair likelihood gave the same parameters within 5%
    (``docs/phase_network.md``).

    Attributes:
        settle_rate: The settling rate (1/s).
        settled_factor: Settled pairs' constant over fresh ones'.
        bond_factors: Per bond, the fresh pairs' constant over the geometric one.
        ci95: 95% run-bootstrap interval of each of ``settle_rate``,
            ``settled_factor`` and ``bond:<name>``.
        meetings: Meetings per bond.
        log_likelihood: At the fit.
        log_likelihood_one_class: With ``settled_factor = 1`` (the bond
            factors alone): the likelihood-ratio test of the classes.
        runs: Runs fitted.
    """

    settle_rate: float
    settled_factor: float
    bond_factors: dict[str, float]
    ci95: dict[str, tuple[float, float]]
    meetings: dict[str, float]
    log_likelihood: float
    log_likelihood_one_class: float
    runs: int


def _slices(pairs: np.ndarray, rate: float) -> tuple[np.ndarray, np.ndarray]:
    """Exposure slices ``(bond, weighted exposure, age a, age b)`` and meetings
    ``(bond, met, age a, age b)`` of one run's co-searching pairs."""
    pairs = _weighted(pairs)
    if pairs.shape[1] < 6:
        raise ReactionsError("co-searching pairs lack their bond and age columns")
    d = pairs[:, 0]
    n = np.maximum(np.ceil(d / SLICE_S).astype(np.int64), 1)
    owner = np.repeat(np.arange(len(pairs)), n)
    k = np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)
    lo = k * SLICE_S
    hi = np.minimum(lo + SLICE_S, d[owner])
    mid = 0.5 * (lo + hi)
    p = pairs[owner]
    exposure = np.column_stack([p[:, 3], (hi - lo) * p[:, 2] * rate, p[:, 4] + mid,
                                p[:, 5] + mid])
    met = pairs[pairs[:, 1] > 0]
    meetings = np.column_stack([met[:, 3], met[:, 1], met[:, 4] + met[:, 0],
                                met[:, 5] + met[:, 0]])
    return exposure, meetings


CLASS_STARTS = ((0.003, 0.1), (0.03, 0.1), (0.3, 0.1))
"""Starting points ``(settle_rate, settled_factor)`` of every fit (the likelihood
surface can have shallow ridges); a resample also starts from the full fit's optimum."""


def _class_fit(exposure: np.ndarray, meetings: np.ndarray, n_bonds: int,
               one_class: bool = False, starts=CLASS_STARTS
               ) -> tuple[float, float, np.ndarray, float]:
    """``(settle_rate, settled_factor, bond factors, log-likelihood)`` at the maximum."""
    from scipy.optimize import minimize

    bond_e = exposure[:, 0].astype(np.int64)
    bond_m = meetings[:, 0].astype(np.int64)
    m_j = np.bincount(bond_m, weights=meetings[:, 1], minlength=n_bonds)

    def share(k: float, phi: float, ages: np.ndarray) -> np.ndarray:
        return 1.0 - (1.0 - phi) * (-np.expm1(-k * ages[:, 0])) * (-np.expm1(-k * ages[:, 1]))

    def profile(k: float, phi: float) -> tuple[float, np.ndarray]:
        e_j = np.bincount(bond_e, weights=exposure[:, 1] * share(k, phi, exposure[:, 2:]),
                          minlength=n_bonds)
        beta = np.divide(m_j, e_j, out=np.zeros(n_bonds), where=e_j > 0)
        with np.errstate(divide="ignore"):
            ll = float((meetings[:, 1] * np.log(share(k, phi, meetings[:, 2:]))).sum()
                       + (m_j * np.log(np.where(beta > 0, beta, 1.0))).sum() - m_j.sum())
        return ll, beta

    if one_class:
        ll, beta = profile(1.0, 1.0)
        return math.nan, 1.0, beta, ll
    lo = np.log([SETTLE_RATE_BOUNDS[0], SETTLED_FACTOR_BOUNDS[0]])
    hi = np.log([SETTLE_RATE_BOUNDS[1], SETTLED_FACTOR_BOUNDS[1]])

    def cost(x: np.ndarray) -> float:
        return -profile(math.exp(x[0]), math.exp(x[1]))[0]

    best = None
    for x0 in starts:
        res = minimize(cost, np.log(x0), method="L-BFGS-B",
                       bounds=list(zip(lo, hi, strict=True)))
        if best is None or res.fun < best.fun:
            best = res
    k, phi = (float(v) for v in np.exp(best.x))
    ll, beta = profile(k, phi)
    return k, phi, beta, ll


def carrier_classes(runs: Sequence[np.ndarray], geometric_rates: Sequence[float],
                    plan: AssemblyPlan, bootstrap: int = 200, seed: int = 0) -> CarrierClasses:
    """Fit fresh and settled carriers (:class:`CarrierClasses`) to co-searching pairs.

    For given ``settle_rate`` and ``settled_factor`` each bond's factor has a
    closed form (its meetings over its class-weighted expected meetings); the
    two are found by maximising the profile of the marginal-hazard likelihood
    (Poisson meetings in :data:`SLICE_S` slices of co-search time, both in
    log space within :data:`SETTLE_RATE_BOUNDS` and
    :data:`SETTLED_FACTOR_BOUNDS`, from each of :data:`CLASS_STARTS`).
    Intervals: percentile bootstrap, refitting on resampled runs from the
    full fit's optimum and from every start.

    Args:
        runs: One :func:`co_searches` array per run (with bond and age columns).
        geometric_rates: The geometric constant (per s per pair) of each run's arena.
        plan: The plan whose bonds index the bond column.
        bootstrap: Resamples of the runs.
        seed: Seed of the resampling.
    """
    if len(runs) != len(geometric_rates):
        raise ReactionsError("give one geometric rate per run")
    if not runs:
        raise ReactionsError("no runs to fit the carrier classes on")
    if isinstance(bootstrap, bool) or not isinstance(bootstrap, int) or bootstrap < 1:
        raise ReactionsError(f"bootstrap must be an integer >= 1, got {bootstrap!r}")
    n_bonds = len(plan.bonds)
    per_run = [_slices(p, float(g)) for p, g in zip(runs, geometric_rates, strict=True)]

    def fit(idx, one_class: bool = False, starts=CLASS_STARTS):
        exposure = np.concatenate([per_run[i][0] for i in idx])
        meetings = np.concatenate([per_run[i][1] for i in idx])
        return _class_fit(exposure, meetings, n_bonds, one_class, starts)

    everything = range(len(runs))
    k, phi, beta, ll = fit(everything)
    ll_one = fit(everything, one_class=True)[3]
    rng = np.random.default_rng(seed)
    starts = ((k, phi), *CLASS_STARTS)
    draws = [fit(rng.integers(0, len(runs), len(runs)), starts=starts)[:3]
             for _ in range(bootstrap)]
    ks = np.array([d[0] for d in draws], float)
    phis = np.array([d[1] for d in draws], float)
    betas = np.array([d[2] for d in draws], float)
    names = [b.name for b in plan.bonds]
    ci = {"settle_rate": tuple(np.quantile(ks, [0.025, 0.975]).tolist()),
          "settled_factor": tuple(np.quantile(phis, [0.025, 0.975]).tolist())}
    for j, name in enumerate(names):
        ci[f"bond:{name}"] = tuple(np.quantile(betas[:, j], [0.025, 0.975]).tolist())
    met = np.zeros(n_bonds)
    for _, m in per_run:
        met += np.bincount(m[:, 0].astype(np.int64), weights=m[:, 1], minlength=n_bonds)
    return CarrierClasses(k, phi, dict(zip(names, beta.tolist(), strict=True)), ci,
                          dict(zip(names, met.tolist(), strict=True)), ll, ll_one, len(runs))
