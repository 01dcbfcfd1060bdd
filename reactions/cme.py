"""Exact solution of the chemical master equation on the reachable state space.

For small networks: the states reachable from the initial counts are
enumerated breadth first, the generator matrix ``Q`` is assembled sparse, and
``p(t) = expm(Q^T t) p(0)`` is evaluated on a time grid with
``scipy.sparse.linalg.expm_multiply``. Used to check the SSA (DSMTS criteria).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.sparse.linalg import expm_multiply

from reactions.errors import SolverError
from reactions.network import ReactionNetwork

MAX_STATES = 200_000


@dataclass
class CmeResult:
    """Exact moments of the counts on a time grid.

    Attributes:
        times: Grid times (s), (K,).
        species: Species names.
        states: Reachable states, (N, n) int64.
        probabilities: ``p(t)`` over the states, (K, N).
        mean: Exact means, (K, n).
        var: Exact variances, (K, n).
        m4: Exact fourth central moments, (K, n).
    """

    times: np.ndarray
    species: tuple[str, ...]
    states: np.ndarray
    probabilities: np.ndarray
    mean: np.ndarray
    var: np.ndarray
    m4: np.ndarray

    @property
    def sd(self) -> np.ndarray:
        """Exact standard deviations, (K, n)."""
        return np.sqrt(np.clip(self.var, 0.0, None))

    def to_pandas(self):
        """Tidy table ``time_s, species, mean, sd`` of the exact moments.

        The distribution itself stays in :attr:`states` and
        :attr:`probabilities`. See :mod:`reactions.tables` for the layout.
        """
        from reactions.tables import moments_frame

        return moments_frame(self.times, self.species, self.mean, self.sd)


def reachable_states(net: ReactionNetwork, max_states: int = MAX_STATES) -> np.ndarray:
    """All states reachable from ``net.initial`` (breadth first), (N, n) int64.

    Raises:
        SolverError: if more than ``max_states`` states are reachable.
    """
    start = tuple(int(v) for v in net.initial)
    seen = {start: 0}
    order = [start]
    queue = deque([start])
    r = net.reactant_matrix
    s = net.stoichiometry
    while queue:
        x = np.array(queue.popleft())
        ok = np.all(x[None, :] >= r, axis=1)
        for j in np.flatnonzero(ok):
            if net.rates[j] <= 0:
                continue
            y = tuple((x + s[j]).tolist())
            if y not in seen:
                if len(order) >= max_states:
                    raise SolverError(
                        f"more than {max_states} reachable states; use smaller counts for the CME"
                    )
                seen[y] = len(order)
                order.append(y)
                queue.append(y)
    return np.array(order, dtype=np.int64)


def generator_matrix(net: ReactionNetwork, states: np.ndarray) -> sparse.csr_matrix:
    """Generator ``Q`` (rows: from-state, columns: to-state, rows sum to 0)."""
    index = {tuple(st.tolist()): i for i, st in enumerate(states)}
    rows, cols, vals = [], [], []
    out_rate = np.zeros(len(states))
    for i, st in enumerate(states):
        a = net.propensities(st)
        for j in np.flatnonzero(a > 0):
            k = index[tuple((st + net.stoichiometry[j]).tolist())]
            rows.append(i)
            cols.append(k)
            vals.append(a[j])
            out_rate[i] += a[j]
    n = len(states)
    q = sparse.csr_matrix((vals, (rows, cols)), shape=(n, n))
    return (q - sparse.diags(out_rate)).tocsr()


def solve_cme(net: ReactionNetwork, times: np.ndarray, max_states: int = MAX_STATES) -> CmeResult:
    """Exact distribution and moments of the counts at ``times`` (equally spaced from 0).

    Args:
        net: A network with a finite reachable state space.
        times: Equally spaced grid starting at 0 (as :func:`numpy.linspace` gives).
        max_states: Refuse larger state spaces.

    Raises:
        SolverError: if the grid is not equally spaced from 0 or the state space is too big.
    """
    times = np.asarray(times, dtype=float)
    if times[0] != 0 or (times.size > 1 and not np.allclose(np.diff(times), times[1] - times[0])):
        raise SolverError("CME times must be equally spaced from 0 (np.linspace(0, T, K))")
    states = reachable_states(net, max_states)
    q = generator_matrix(net, states)
    p0 = np.zeros(len(states))
    p0[0] = 1.0
    if times.size == 1:
        probs = p0[None, :]
    else:
        probs = expm_multiply(
            q.T.tocsc(), p0, start=0.0, stop=float(times[-1]), num=times.size, endpoint=True
        )
    probs = np.clip(probs, 0.0, None)
    probs /= probs.sum(axis=1, keepdims=True)
    x = states.astype(float)
    mean = probs @ x
    dev = x[None, :, :] - mean[:, None, :]
    var = np.einsum("kn,kni->ki", probs, dev**2)
    m4 = np.einsum("kn,kni->ki", probs, dev**4)
    return CmeResult(times, net.species, states, probs, mean, var, m4)
