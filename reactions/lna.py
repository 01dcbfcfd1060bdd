"""Linear noise approximation: means and covariances of counts without sampling.

The mean ``phi`` follows the macroscopic rate equations (:mod:`reactions.ode`);
the covariance ``C`` (molecule counts squared) follows the Lyapunov equation

    dC/dt = J C + C J^T + S^T diag(r(phi)) S,      C(0) = 0,

with ``J = S^T dr/dx`` at ``phi``. With ``LSODA`` and the explicit methods
the mean and ``C`` are one ODE system (fastest: LSODA stays in its
non-stiff mode for the plan's networks and forms a finite-difference
Jacobian only if it switches). With ``BDF`` and ``Radau`` the mean is
solved first (dense output, analytic Jacobian), then ``C`` as a linear ODE
whose Jacobian (the Kronecker sum ``I x J + J x I``) is given exactly.
Conservation laws ``L`` satisfy ``L C = 0`` to round-off either way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from reactions.errors import SolverError
from reactions.network import ReactionNetwork
from reactions.ode import RateEquations, check_method, solve_guarded

TWO_STAGE = ("BDF", "Radau")
VAN_LOAN_NORM = 0.5
"""Largest ``||J||_1 tau`` of one Van Loan block exponential in :func:`solve_lna_stepped`
(longer steps are taken in doublings)."""


@dataclass
class LnaResult:
    """LNA solution on a time grid.

    Attributes:
        times: Grid times (s), (K,).
        species: Species names.
        mean: Mean counts, (K, n).
        cov: Covariance of counts, (K, n, n).
        method: The ``solve_ivp`` method used.
    """

    times: np.ndarray
    species: tuple[str, ...]
    mean: np.ndarray
    cov: np.ndarray
    method: str

    @property
    def sd(self) -> np.ndarray:
        """Standard deviations of the counts, (K, n)."""
        return np.sqrt(np.clip(np.einsum("kii->ki", self.cov), 0.0, None))

    def to_pandas(self):
        """Tidy table ``time_s, species, mean, sd`` (the LNA's mean and sd of each count).

        Covariances between species stay in :attr:`cov`. See
        :mod:`reactions.tables` for the layout and dtypes.
        """
        from reactions.tables import moments_frame

        return moments_frame(self.times, self.species, self.mean, self.sd)


def solve_lna(
    net: ReactionNetwork,
    times: np.ndarray,
    method: str = "LSODA",
    rtol: float = 1e-7,
    atol: float = 1e-6,
) -> LnaResult:
    """Means and covariances of the counts by the linear noise approximation.

    Args:
        net: The network (deterministic start at ``net.initial``).
        times: Output grid (s), ascending, >= 0.
        method: ``solve_ivp`` method for both stages.
        rtol: Relative tolerance (the default keeps sds to about 1e-5 relative).
        atol: Absolute tolerance (molecules for the mean, molecules^2 for C).

    Raises:
        SolverError: on a bad method or a failed integration.
    """
    check_method(method)
    times = np.asarray(times, dtype=float)
    n = net.n_species
    eq = RateEquations(net)
    st = eq.st
    y0 = net.initial.astype(float)
    t_end = float(times[-1])
    if t_end <= 0:
        return LnaResult(times, net.species, np.tile(y0, (times.size, 1)),
                         np.zeros((times.size, n, n)), method)  # fmt: skip
    if method not in TWO_STAGE:
        return _joint(net, eq, times, method, rtol, atol)
    kw = {"jac": eq.jacobian}
    mean_sol = solve_guarded(f"LNA mean solve ({method})", eq.rhs, n,
                             (0.0, t_end), y0, method=method, t_eval=times,
                             dense_output=True, rtol=rtol, atol=atol, **kw)  # fmt: skip
    if not mean_sol.success:
        raise SolverError(f"LNA mean solve ({method}) failed: {mean_sol.message}")
    phi = mean_sol.sol
    eye = np.eye(n)

    def coefficients(t: float) -> tuple[np.ndarray, np.ndarray]:
        x = phi(t)
        jac = st @ eq.rate_jacobian(x)
        diff = (st * eq.rates(x)) @ st.T
        return jac, diff

    def rhs(t: float, c: np.ndarray) -> np.ndarray:
        jac, diff = coefficients(t)
        cm = c.reshape(n, n)
        out = jac @ cm
        return (out + out.T + diff).ravel()

    def jacobian(t: float, _c: np.ndarray) -> np.ndarray:
        jac, _ = coefficients(t)
        return np.kron(jac, eye) + np.kron(eye, jac)

    cov_sol = solve_ivp(rhs, (0.0, t_end), np.zeros(n * n), method=method, t_eval=times,
                        rtol=rtol, atol=atol, jac=jacobian)  # fmt: skip
    if not cov_sol.success:
        raise SolverError(f"LNA covariance solve ({method}) failed: {cov_sol.message}")
    cov = cov_sol.y.T.reshape(times.size, n, n)
    cov = 0.5 * (cov + cov.transpose(0, 2, 1))
    return LnaResult(times, net.species, mean_sol.y.T.copy(), cov, method)


def _joint(net, eq, times, method, rtol, atol) -> LnaResult:
    """Mean and covariance as one ODE system (LSODA, RK45, DOP853)."""
    n = net.n_species
    st = eq.st

    def rhs(_t: float, y: np.ndarray) -> np.ndarray:
        x = y[:n]
        rates = eq.rates(x)
        jc = (st @ eq.rate_jacobian(x)) @ y[n:].reshape(n, n)
        return np.concatenate([st @ rates, (jc + jc.T + (st * rates) @ st.T).ravel()])

    y0 = np.concatenate([net.initial.astype(float), np.zeros(n * n)])
    sol = solve_guarded(f"LNA solve ({method})", rhs, n, (0.0, float(times[-1])), y0,
                        method=method, t_eval=times, rtol=rtol, atol=atol)  # fmt: skip
    if not sol.success:
        raise SolverError(f"LNA solve ({method}) failed: {sol.message}")
    cov = sol.y[n:].T.reshape(times.size, n, n)
    cov = 0.5 * (cov + cov.transpose(0, 2, 1))
    return LnaResult(times, net.species, sol.y[:n].T.copy(), cov, method)


def solve_lna_stepped(net: ReactionNetwork, times: np.ndarray, max_step: float = 1.0,
                      rtol: float = 1e-7, atol: float = 1e-6) -> LnaResult:
    """The LNA for large networks: covariance stepped exactly with frozen coefficients.

    The mean is solved by the rate equations (LSODA, analytic Jacobian) on a
    grid of steps of at most ``max_step`` seconds; over each step ``J`` and
    ``D = S^T diag(r) S`` are frozen at the step's midpoint and the
    covariance is advanced exactly for them (Van Loan's block exponential:
    ``C <- F C F^T + Q``, ``F = exp(J h)``, ``Q = int_0^h exp(J s) D exp(J^T s) ds``).
    No ``n^2``-dimensional ODE is solved, so a network of a few hundred
    species takes seconds; the error is that of freezing the coefficients
    over a step (second order in ``max_step``).
    """
    from scipy.linalg import expm

    from reactions.ode import solve_ode

    times = np.asarray(times, dtype=float)
    n = net.n_species
    if max_step <= 0:
        raise SolverError(f"max_step must be > 0 (s), got {max_step!r}")
    grid = [0.0]
    for a, b in zip(np.concatenate([[0.0], times[:-1]]), times, strict=True):
        m = max(1, int(np.ceil((b - a) / max_step))) if b > a else 0
        grid += list(np.linspace(a, b, m + 1)[1:])
    grid = np.unique(np.concatenate([grid, times]))
    mids = 0.5 * (grid[:-1] + grid[1:])
    both = np.unique(np.concatenate([grid, mids]))
    if both[-1] <= 0:
        return LnaResult(times, net.species, np.tile(net.initial.astype(float), (times.size, 1)),
                         np.zeros((times.size, n, n)), "stepped")
    sol = solve_ode(net, both, rtol=rtol, atol=atol)
    at = {float(t): sol.counts[i] for i, t in enumerate(both)}
    eq = RateEquations(net)
    st = eq.st
    cov = np.zeros((n, n))
    out_cov = np.zeros((times.size, n, n))
    pos = {float(t): i for i, t in enumerate(times)}
    for t in times[times <= 0]:
        out_cov[pos[float(t)]] = 0.0
    block = np.zeros((2 * n, 2 * n))
    for a, b, mid in zip(grid[:-1], grid[1:], mids, strict=True):
        h = b - a
        x = at[float(mid)]
        jac = st @ eq.rate_jacobian(x)
        diff = (st * eq.rates(x)) @ st.T
        # Van Loan's block holds exp(-J tau), which grows as exp(|J| tau): over a long
        # step of a stiff network F @ E12 cancels to noise. So take it over a short
        # tau = h / 2^k (|J| tau <= VAN_LOAN_NORM) and double: F(2t) = F(t)^2,
        # Q(2t) = Q(t) + F(t) Q(t) F(t)^T, exact for the frozen coefficients.
        norm = float(np.abs(jac).sum(axis=0).max()) if n else 0.0
        k = max(0, math.ceil(math.log2(norm * h / VAN_LOAN_NORM))) if norm * h > 0 else 0
        tau = h / 2**k
        block[:n, :n] = -jac * tau
        block[:n, n:] = diff * tau
        block[n:, :n] = 0.0
        block[n:, n:] = jac.T * tau
        e = expm(block)
        f = e[n:, n:].T
        q = f @ e[:n, n:]
        for _ in range(k):
            q = q + f @ q @ f.T
            f = f @ f
        cov = f @ cov @ f.T + q
        cov = 0.5 * (cov + cov.T)
        if float(b) in pos:
            out_cov[pos[float(b)]] = cov
    mean = np.array([at[float(t)] for t in times])
    return LnaResult(times, net.species, mean, out_cov, "stepped")
