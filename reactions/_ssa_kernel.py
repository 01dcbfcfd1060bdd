"""Numba kernels of the exact SSA (Gillespie's direct method) over int arrays.

Private to :mod:`reactions.ssa`. Random numbers come from xoshiro256+ (one
independent generator per trajectory, seeded through splitmix64 from a
64-bit word that :mod:`reactions.ssa` derives from the run's seed), so no
global random state is read or written and a trajectory's path depends only
on its own seed word.
"""

from __future__ import annotations

import numpy as np
from numba import njit

_U11 = np.uint64(11)
_U17 = np.uint64(17)
_U45 = np.uint64(45)
_INV53 = 1.0 / 9007199254740992.0  # 2**-53


@njit(cache=True, inline="always")
def _rotl(x, k):
    return (x << k) | (x >> (np.uint64(64) - k))


@njit(cache=True)
def seed_state(word, state):
    """Fill a 4-word xoshiro256+ state from one 64-bit seed word (splitmix64)."""
    z = word
    for i in range(4):
        z = z + np.uint64(0x9E3779B97F4A7C15)
        r = z
        r = (r ^ (r >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        r = (r ^ (r >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        state[i] = r ^ (r >> np.uint64(31))


@njit(cache=True, inline="always")
def next_double(s):
    """Uniform double in [0, 1) from xoshiro256+ (updates ``s`` in place)."""
    result = s[0] + s[3]
    t = s[1] << _U17
    s[2] ^= s[0]
    s[3] ^= s[1]
    s[1] ^= s[2]
    s[0] ^= s[3]
    s[2] ^= t
    s[3] = _rotl(s[3], _U45)
    return float(result >> _U11) * _INV53


@njit(cache=True, inline="always")
def _propensity(j, x, rates, rct_idx, rct_coef, rct_len):
    a = rates[j]
    for q in range(rct_len[j]):
        xi = float(x[rct_idx[j, q]])
        c = rct_coef[j, q]
        if c == 1:
            a *= xi
        elif c == 2:
            a *= xi * (xi - 1.0) * 0.5
        else:
            f = 1.0
            for t in range(c):
                f *= (xi - t) / (t + 1.0)
            a *= f if xi >= c else 0.0
    return a


# Slots of the integer and float work arrays that carry a run between calls.
_TR, _STARTED, _GI, _EVENTS, _NLOG, _TOTAL = 0, 1, 2, 3, 4, 5
_T, _TNEXT = 0, 1

DONE = 0
"""Status: every trajectory has reached the last grid time."""
BUDGET = 1
"""Status: the call's event budget is spent; call again to continue."""
NOT_FINITE = 2
"""Status: a propensity sum is not finite (rates or counts too large)."""


@njit(cache=True)
def advance_ensemble(
    x0,
    rates,
    rct_idx,
    rct_coef,
    rct_len,
    chg_ptr,
    chg_idx,
    chg_val,
    dep_ptr,
    dep_idx,
    times,
    seeds,
    hist_cap,
    log_events,
    ints,
    floats,
    x,
    a,
    grid,
    state,
    mean,
    m2,
    hist,
    ev_t,
    ev_j,
    ev_off,
    budget,
):
    """Continue an ensemble for at most ``budget`` reaction events.

    The run's whole state lives in the arrays passed in (see
    :func:`new_work`), so a caller can stop between calls (to honour Ctrl-C)
    and call again to go on; the result does not depend on the budget.

    Args:
        x0, rates, rct_*, chg_*, dep_*: The compiled network (see ``reactions.ssa``).
        times: Output grid, ascending, first >= 0.
        seeds: One uint64 seed word per trajectory.
        hist_cap: Per-species largest count kept in the histogram; empty array: no histogram.
            Species i owns bins ``hist_off[i] .. hist_off[i] + cap_i + 1`` (the last: overflow).
        log_events: Whether to record (time, reaction) of every event up to the last grid time.
        ints, floats: Scalar state (trajectory, started, grid index, events,
            log length, total events; time, next grid time).
        x, a, grid, state: Counts, propensities, grid record and generator state
            of the current trajectory.
        mean, m2, hist: Welford sums and histogram, accumulated over trajectories.
        ev_t, ev_j, ev_off: Event-log buffers (capacity ``ev_t.size``) and
            per-trajectory offsets; if more events fire, the offsets exceed the
            capacity and the caller reruns with a larger one.
        budget: Most events this call fires.

    Returns:
        :data:`DONE`, :data:`BUDGET` or :data:`NOT_FINITE`.
    """
    n = x0.shape[0]
    m = rates.shape[0]
    k_pts = times.shape[0]
    n_traj = seeds.shape[0]
    log_cap = ev_t.shape[0]
    use_hist = hist_cap.shape[0] == n
    hist_off = np.zeros(n + 1, dtype=np.int64)
    if use_hist:
        for i in range(n):
            hist_off[i + 1] = hist_off[i] + hist_cap[i] + 2
    fired = 0
    while ints[_TR] < n_traj:
        tr = ints[_TR]
        if ints[_STARTED] == 0:
            seed_state(seeds[tr], state)
            for i in range(n):
                x[i] = x0[i]
            for j in range(m):
                a[j] = _propensity(j, x, rates, rct_idx, rct_coef, rct_len)
            gi = 0
            while gi < k_pts and times[gi] <= 0.0:
                for i in range(n):
                    grid[gi, i] = x[i]
                gi += 1
            ints[_GI] = gi
            ints[_EVENTS] = 0
            floats[_T] = 0.0
            floats[_TNEXT] = times[gi] if gi < k_pts else np.inf
            ints[_STARTED] = 1
        t = floats[_T]
        t_next = floats[_TNEXT]
        gi = ints[_GI]
        events = ints[_EVENTS]
        n_log = ints[_NLOG]
        while gi < k_pts:
            if fired >= budget:
                floats[_T] = t
                floats[_TNEXT] = t_next
                ints[_GI] = gi
                ints[_EVENTS] = events
                ints[_NLOG] = n_log
                return BUDGET
            a0 = 0.0
            for j in range(m):
                a0 += a[j]
            if not np.isfinite(a0):
                return NOT_FINITE
            if a0 <= 0.0:
                break
            u = next_double(state)
            t += -np.log(1.0 - u) / a0
            if t > t_next:  # record the state before this event at the grid times < t
                while gi < k_pts and times[gi] < t:
                    for i in range(n):
                        grid[gi, i] = x[i]
                    gi += 1
                if gi == k_pts:
                    break
                t_next = times[gi]
            r = next_double(state) * a0
            jj = m - 1
            acc = 0.0
            for j in range(m):
                acc += a[j]
                if r < acc:
                    jj = j
                    break
            while a[jj] <= 0.0:  # rounding guard: never fire a zero propensity
                jj -= 1
            for q in range(chg_ptr[jj], chg_ptr[jj + 1]):
                x[chg_idx[q]] += chg_val[q]
            for q in range(dep_ptr[jj], dep_ptr[jj + 1]):
                d = dep_idx[q]
                a[d] = _propensity(d, x, rates, rct_idx, rct_coef, rct_len)
            events += 1
            fired += 1
            if log_events:
                if n_log < log_cap:
                    ev_t[n_log] = t
                    ev_j[n_log] = jj
                n_log += 1
        while gi < k_pts:
            for i in range(n):
                grid[gi, i] = x[i]
            gi += 1
        ints[_TOTAL] += events
        ints[_NLOG] = n_log
        ev_off[tr + 1] = n_log
        inv = 1.0 / (tr + 1.0)
        for g in range(k_pts):
            for i in range(n):
                v = float(grid[g, i])
                delta = v - mean[g, i]
                mean[g, i] += delta * inv
                m2[g, i] += delta * (v - mean[g, i])
        if use_hist:
            for g in range(k_pts):
                for i in range(n):
                    b = min(grid[g, i], hist_cap[i] + 1)
                    hist[g, hist_off[i] + b] += 1
        ints[_TR] = tr + 1
        ints[_STARTED] = 0
    return DONE


def new_work(n, m, k_pts, n_traj, hist_cols, use_hist, log_cap):
    """Fresh work arrays for :func:`advance_ensemble`, in its argument order.

    Returns:
        ``(ints, floats, x, a, grid, state, mean, m2, hist, ev_t, ev_j, ev_off)``.
    """
    return (
        np.zeros(6, dtype=np.int64),
        np.zeros(2),
        np.empty(n, dtype=np.int64),
        np.empty(m),
        np.empty((k_pts, n), dtype=np.int64),
        np.empty(4, dtype=np.uint64),
        np.zeros((k_pts, n)),
        np.zeros((k_pts, n)),
        np.zeros((k_pts if use_hist else 0, hist_cols), dtype=np.int64),
        np.empty(log_cap),
        np.empty(log_cap, dtype=np.int32),
        np.zeros(n_traj + 1, dtype=np.int64),
    )
