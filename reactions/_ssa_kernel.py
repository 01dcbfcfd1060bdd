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


@njit(cache=True)
def run_ensemble(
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
    log_cap,
):
    """Simulate ``len(seeds)`` trajectories and accumulate streaming statistics.

    Args:
        x0: Initial counts (int64, n).
        rates: Rate constants (m).
        rct_idx, rct_coef, rct_len: Reactant species, coefficients, counts per reaction.
        chg_ptr, chg_idx, chg_val: CSR of the nonzero stoichiometric changes per reaction.
        dep_ptr, dep_idx: CSR of the reactions whose propensity reaction j changes.
        times: Output grid, ascending, first >= 0.
        seeds: One uint64 seed word per trajectory.
        hist_cap: Per-species largest count kept in the histogram; empty array: no histogram.
            Species i owns bins ``hist_off[i] .. hist_off[i] + cap_i + 1`` (the last: overflow).
        log_events: Whether to record (time, reaction) of every event up to the last grid time.
        log_cap: Capacity of the event log; if more events fire, the returned
            offsets exceed it and the caller reruns with a larger capacity.

    Returns:
        mean (K, n), m2 (K, n) Welford sums of squared deviations, hist
        (K, sum(cap_i + 2)) int64 counts, total events, the event-log
        buffers (times, reactions) and per-trajectory offsets into them.
    """
    n = x0.shape[0]
    m = rates.shape[0]
    k_pts = times.shape[0]
    n_traj = seeds.shape[0]
    use_hist = hist_cap.shape[0] == n
    hist_off = np.zeros(n + 1, dtype=np.int64)
    if use_hist:
        for i in range(n):
            hist_off[i + 1] = hist_off[i] + hist_cap[i] + 2
    mean = np.zeros((k_pts, n))
    m2 = np.zeros((k_pts, n))
    hist = np.zeros((k_pts if use_hist else 0, hist_off[n]), dtype=np.int64)
    ev_t = np.empty(log_cap if log_events else 0)
    ev_j = np.empty(log_cap if log_events else 0, dtype=np.int32)
    ev_off = np.zeros(n_traj + 1, dtype=np.int64)
    n_log = 0
    total_events = 0
    x = np.empty(n, dtype=np.int64)
    a = np.empty(m)
    grid = np.empty((k_pts, n), dtype=np.int64)
    state = np.empty(4, dtype=np.uint64)
    for tr in range(n_traj):
        seed_state(seeds[tr], state)
        for i in range(n):
            x[i] = x0[i]
        for j in range(m):
            a[j] = _propensity(j, x, rates, rct_idx, rct_coef, rct_len)
        t = 0.0
        gi = 0
        while gi < k_pts and times[gi] <= 0.0:
            for i in range(n):
                grid[gi, i] = x[i]
            gi += 1
        events = 0
        t_next = times[gi] if gi < k_pts else np.inf
        while gi < k_pts:
            a0 = 0.0
            for j in range(m):
                a0 += a[j]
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
            if log_events:
                if n_log < log_cap:
                    ev_t[n_log] = t
                    ev_j[n_log] = jj
                n_log += 1
        while gi < k_pts:
            for i in range(n):
                grid[gi, i] = x[i]
            gi += 1
        total_events += events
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
    return mean, m2, hist, total_events, ev_t, ev_j, ev_off
