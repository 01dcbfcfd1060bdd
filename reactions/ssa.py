"""Exact stochastic simulation (Gillespie's direct method), compiled with numba.

:func:`simulate_ssa` runs an ensemble of trajectories of a
:class:`~reactions.network.ReactionNetwork` and records every trajectory on
a time grid. Statistics are accumulated while the ensemble runs, so memory
does not grow with the number of trajectories:

* mean and sample variance by Welford's algorithm (per grid point, species);
* quantiles from per-point histograms with one bin per integer count. The
  counts are integers and the bins cover every reachable count (bounded by a
  linear programme over the conservation laws), so the quantiles are the
  exact empirical quantiles (inverse of the empirical CDF: the smallest
  count ``c`` with ``P(X <= c) >= q``). Where no bound exists, or the
  histogram would need more than :data:`MAX_HIST_BINS` bins, the histogram
  is capped and quantiles above the cap are NaN.

Seeding: ``seed`` is an int or a :class:`numpy.random.Generator`. An int goes
through :class:`numpy.random.SeedSequence` to one 64-bit word per
trajectory; a generator draws those words. Each trajectory runs its own
xoshiro256+ stream seeded from its word, so results are reproducible and do
not touch any global random state.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from reactions._ssa_kernel import BUDGET, NOT_FINITE, advance_ensemble, new_work
from reactions.errors import SolverError
from reactions.limits import MAX_INITIAL_COUNT, MAX_SSA_EVENTS
from reactions.network import ReactionNetwork

MAX_HIST_BINS = 20_000_000
CHUNK_EVENTS = 1 << 21
"""Events per kernel call: between calls Python sees Ctrl-C and SIGTERM
(a fraction of a second apart)."""
DEFAULT_QUANTILES = (0.05, 0.25, 0.5, 0.75, 0.95)


@dataclass
class EventLog:
    """Reaction firings of one trajectory.

    Attributes:
        times: Firing times (s), ascending.
        reactions: Index of the reaction that fired at each time.
    """

    times: np.ndarray
    reactions: np.ndarray


@dataclass
class EnsembleResult:
    """Streaming statistics of an SSA ensemble on a time grid.

    Attributes:
        times: Grid times (s), shape (K,).
        species: Species names (columns).
        n_trajectories: Number of trajectories.
        mean: Mean counts, (K, n_species).
        var: Sample variance (ddof=1; 0 for one trajectory), (K, n_species).
        quantile_levels: The quantile levels q.
        quantiles: Exact empirical quantiles, (len(q), K, n_species), or None.
        events: Total number of reaction events fired (all trajectories).
        event_logs: One :class:`EventLog` per trajectory if asked, else None.
    """

    times: np.ndarray
    species: tuple[str, ...]
    n_trajectories: int
    mean: np.ndarray
    var: np.ndarray
    quantile_levels: tuple[float, ...] = ()
    quantiles: np.ndarray | None = None
    events: int = 0
    event_logs: list[EventLog] | None = field(default=None, repr=False)

    @property
    def sd(self) -> np.ndarray:
        """Sample standard deviation, (K, n_species)."""
        return np.sqrt(self.var)

    def to_pandas(self):
        """Tidy table ``time_s, species, mean, sd`` and one column per quantile level.

        Quantile columns are named ``q`` and the level in ``%g`` form
        (``q0.05``, ``q0.5`` ...); NaN where a quantile lies above a capped
        histogram. ``sd`` is the sample sd over the trajectories. See
        :mod:`reactions.tables` for the layout and dtypes.
        """
        from reactions.tables import moments_frame

        extra = {}
        if self.quantiles is not None:
            extra = {f"q{q:g}": self.quantiles[i] for i, q in enumerate(self.quantile_levels)}
        return moments_frame(self.times, self.species, self.mean, self.sd, extra)


@dataclass(frozen=True)
class CompiledNetwork:
    """Array form of a network for the numba kernel."""

    x0: np.ndarray
    rates: np.ndarray
    rct_idx: np.ndarray
    rct_coef: np.ndarray
    rct_len: np.ndarray
    chg_ptr: np.ndarray
    chg_idx: np.ndarray
    chg_val: np.ndarray
    dep_ptr: np.ndarray
    dep_idx: np.ndarray


def compile_network(net: ReactionNetwork) -> CompiledNetwork:
    """Flatten a network into the int arrays the kernel reads."""
    r = net.reactant_matrix
    m = net.n_reactions
    width = max(1, int((r > 0).sum(axis=1).max()))
    rct_idx = np.zeros((m, width), dtype=np.int64)
    rct_coef = np.zeros((m, width), dtype=np.int64)
    rct_len = np.zeros(m, dtype=np.int64)
    for j in range(m):
        idx = np.flatnonzero(r[j])
        rct_len[j] = idx.size
        rct_idx[j, : idx.size] = idx
        rct_coef[j, : idx.size] = r[j, idx]
    s = net.stoichiometry
    chg_ptr = np.zeros(m + 1, dtype=np.int64)
    chg_idx_l: list[int] = []
    chg_val_l: list[int] = []
    dep_ptr = np.zeros(m + 1, dtype=np.int64)
    dep_l: list[int] = []
    for j in range(m):
        changed = np.flatnonzero(s[j])
        chg_idx_l += changed.tolist()
        chg_val_l += s[j, changed].tolist()
        chg_ptr[j + 1] = len(chg_idx_l)
        deps = np.flatnonzero((r[:, changed] > 0).any(axis=1))
        dep_l += deps.tolist()
        dep_ptr[j + 1] = len(dep_l)
    return CompiledNetwork(
        x0=net.initial.astype(np.int64),
        rates=net.rates.astype(float),
        rct_idx=rct_idx,
        rct_coef=rct_coef,
        rct_len=rct_len,
        chg_ptr=chg_ptr,
        chg_idx=np.array(chg_idx_l, dtype=np.int64),
        chg_val=np.array(chg_val_l, dtype=np.int64),
        dep_ptr=dep_ptr,
        dep_idx=np.array(dep_l, dtype=np.int64),
    )


def trajectory_seeds(seed: int | np.random.Generator, n: int) -> np.ndarray:
    """One uint64 seed word per trajectory, derived deterministically from ``seed``.

    Raises:
        SolverError: if ``seed`` is neither a non-negative int nor a Generator.
    """
    if isinstance(seed, np.random.Generator):
        return seed.integers(0, 2**64, size=n, dtype=np.uint64, endpoint=False)
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise SolverError(f"seed must be an int >= 0 or a numpy Generator, got {seed!r}")
    return np.random.SeedSequence(int(seed)).generate_state(n, dtype=np.uint64)


def time_grid(t_end: float, points: int) -> np.ndarray:
    """``points`` equally spaced times from 0 to ``t_end`` inclusive.

    Raises:
        SolverError: if ``t_end`` is not a positive finite number or ``points < 2``.
    """
    if isinstance(t_end, bool) or not isinstance(t_end, int | float | np.floating | np.integer):
        raise SolverError(f"t_end must be a number > 0 (seconds), got {t_end!r}")
    if not np.isfinite(t_end) or t_end <= 0:
        raise SolverError(f"t_end must be finite and > 0 (seconds), got {t_end!r}")
    if isinstance(points, bool) or not isinstance(points, int | np.integer) or points < 2:
        raise SolverError(f"points must be an integer >= 2 (0 and t_end at least), got {points!r}")
    return np.linspace(0.0, float(t_end), int(points))


def _check_times(times: np.ndarray) -> np.ndarray:
    times = np.asarray(times, dtype=float)
    if times.ndim != 1 or times.size < 1:
        raise SolverError("times must be a non-empty 1-D array")
    if not np.all(np.isfinite(times)) or times[0] < 0 or np.any(np.diff(times) < 0):
        raise SolverError("times must be finite, >= 0 and ascending")
    return times


def _hist_caps(net: ReactionNetwork, k_pts: int) -> np.ndarray:
    bounds = net.count_bounds()
    n = net.n_species
    budget = MAX_HIST_BINS // max(1, k_pts * n)
    if bounds is None:
        return np.full(n, max(1, budget - 2), dtype=np.int64)
    return np.minimum(bounds, max(1, budget - 2)).astype(np.int64)


def _quantiles(hist: np.ndarray, caps: np.ndarray, levels: tuple[float, ...]) -> np.ndarray:
    k_pts = hist.shape[0]
    n = caps.size
    out = np.empty((len(levels), k_pts, n))
    offsets = np.concatenate([[0], np.cumsum(caps + 2)])
    for i in range(n):
        cum = np.cumsum(hist[:, offsets[i] : offsets[i + 1]], axis=1)
        total = cum[:, -1:]
        for qi, q in enumerate(levels):
            target = np.maximum(np.ceil(q * total - 1e-9), 1)
            idx = np.argmax(cum >= target, axis=1).astype(float)
            idx[idx > caps[i]] = np.nan
            out[qi, :, i] = idx
    return out


def _run_chunked(c: CompiledNetwork, times: np.ndarray, seeds: np.ndarray, caps: np.ndarray,
                 event_log: bool, log_cap: int, max_events: int) -> tuple:
    """Run the kernel to the end in chunks of events; raise on overflow or too many events."""
    n, m, k_pts = c.x0.size, c.rates.size, times.size
    use_hist = caps.size == n
    hist_cols = int(caps.sum() + 2 * n) if use_hist else 0
    work = new_work(n, m, k_pts, seeds.size, hist_cols, use_hist, log_cap)
    ints = work[0]
    fired_before = 0
    while True:
        status = advance_ensemble(
            c.x0, c.rates, c.rct_idx, c.rct_coef, c.rct_len, c.chg_ptr, c.chg_idx, c.chg_val,
            c.dep_ptr, c.dep_idx, times, seeds, caps, event_log, *work, CHUNK_EVENTS,
        )  # fmt: skip
        if status == NOT_FINITE:
            raise SolverError("a propensity overflowed to a non-finite value (rates or counts "
                              "too large for floating point); valid: smaller rates or counts")
        if status != BUDGET:
            break
        fired_before += CHUNK_EVENTS
        if fired_before > max_events:
            raise SolverError(f"the SSA fired more than {max_events} reaction events before "
                              f"t = {float(times[-1]):g} s; valid: at most {max_events} (use "
                              "ode or lna, a smaller --t-end or fewer --trajectories)")
    ints, _floats, _x, _a, _grid, _state, mean, m2, hist, ev_t, ev_j, ev_off = work
    return mean, m2, hist, int(ints[5]), ev_t, ev_j, ev_off


def simulate_ssa(
    net: ReactionNetwork,
    times: np.ndarray,
    trajectories: int = 1,
    seed: int | np.random.Generator = 0,
    quantiles: tuple[float, ...] | None = DEFAULT_QUANTILES,
    event_log: bool = False,
    max_events: int = MAX_SSA_EVENTS,
) -> EnsembleResult:
    """Run an exact SSA ensemble and return its statistics on the grid ``times``.

    Args:
        net: The network (its ``initial`` counts are the start state).
        times: Output grid (s), ascending, starting at or after 0.
        trajectories: Number of independent trajectories (>= 1).
        seed: Int seed or numpy Generator.
        quantiles: Quantile levels to report (None: no histogram).
        event_log: Also return every trajectory's reaction firings up to ``times[-1]``.
        max_events: Most reaction events of the whole ensemble; more stop the
            run with a :class:`SolverError` (the network fires too fast for an
            exact simulation; ODE or LNA can still solve it).

    Returns:
        The :class:`EnsembleResult`.

    Raises:
        SolverError: on bad arguments, initial counts above
            :data:`~reactions.limits.MAX_INITIAL_COUNT`, a propensity that
            overflows, or more than ``max_events`` events.

    The kernel runs in chunks of :data:`CHUNK_EVENTS` events, so Ctrl-C and
    SIGTERM interrupt it within a fraction of a second.
    """
    times = _check_times(times)
    if isinstance(trajectories, bool) or not isinstance(trajectories, int | np.integer):
        raise SolverError(f"trajectories must be an integer >= 1, got {trajectories!r}")
    if trajectories < 1:
        raise SolverError(f"trajectories must be an integer >= 1, got {trajectories!r}")
    levels = tuple(float(q) for q in quantiles) if quantiles else ()
    if any(not 0.0 <= q <= 1.0 for q in levels):
        raise SolverError(f"quantile levels must lie in [0, 1], got {levels}")
    big = int(net.initial.max()) if net.initial.size else 0
    if big > MAX_INITIAL_COUNT:
        name = net.species[int(np.argmax(net.initial))]
        raise SolverError(f"initial count {big} of species {name!r} is too large for an exact "
                          f"SSA; valid: at most {MAX_INITIAL_COUNT} (use ode or lna)")
    c = compile_network(net)
    seeds = trajectory_seeds(seed, int(trajectories))
    caps = _hist_caps(net, times.size) if levels else np.zeros(0, dtype=np.int64)
    log_cap = 4096 if event_log else 0
    while True:
        mean, m2, hist, events, ev_t, ev_j, ev_off = _run_chunked(
            c, times, seeds, caps, bool(event_log), log_cap, int(max_events))
        if ev_off[-1] <= log_cap:
            break
        log_cap = int(ev_off[-1])  # rerun (same seeds, same paths) with room for every event
    var = m2 / (trajectories - 1) if trajectories > 1 else np.zeros_like(m2)
    logs = None
    if event_log:
        logs = [
            EventLog(ev_t[ev_off[i] : ev_off[i + 1]].copy(), ev_j[ev_off[i] : ev_off[i + 1]].copy())
            for i in range(trajectories)
        ]
    return EnsembleResult(
        times=times,
        species=net.species,
        n_trajectories=int(trajectories),
        mean=mean,
        var=var,
        quantile_levels=levels,
        quantiles=_quantiles(hist, caps, levels) if levels else None,
        events=int(events),
        event_logs=logs,
    )


def simulate_path(
    net: ReactionNetwork, times: np.ndarray, seed: int | np.random.Generator = 0
) -> np.ndarray:
    """One SSA trajectory on the grid ``times``: int64 counts of shape (K, n_species)."""
    res = simulate_ssa(net, times, 1, seed, quantiles=None)
    return np.rint(res.mean).astype(np.int64)
