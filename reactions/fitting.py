"""Rate constants from data: maximum likelihood on event logs, least squares on means.

Event logs (:func:`fit_event_logs`): for a continuous-time Markov chain the
log-likelihood of the observed firings is, for each reaction ``j``,
``n_j log k_j - k_j H_j`` (+ terms free of ``k``), with ``n_j`` the number of
firings and ``H_j = int h_j(x(t)) dt`` the integrated propensity per unit
rate. The maximum is ``k_j = n_j / H_j``. The likelihood has the form of a
Poisson count with mean ``k_j H_j``, so the interval is the exact (Garwood)
Poisson interval of ``n_j`` divided by ``H_j``; the Fisher-information
standard error is ``k_j / sqrt(n_j)``.

Mean trajectories (:func:`fit_mean_trajectories`): weighted least squares of
the rate-equation solution against observed means, over ``log k`` (keeps
rates positive); the covariance is ``s^2 (J^T J)^-1`` from the Jacobian at
the optimum and the interval is normal in ``log k``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import optimize, stats

from reactions.errors import SolverError
from reactions.network import ReactionNetwork
from reactions.ode import solve_ode
from reactions.ssa import EventLog


@dataclass
class FitResult:
    """Fitted rate constants with confidence intervals.

    Attributes:
        reactions: Names of the fitted reactions.
        estimate: Point estimates (per second per reactant tuple).
        lower: Lower ends of the intervals.
        upper: Upper ends of the intervals.
        se: Standard errors (Fisher information or Jacobian covariance).
        level: Confidence level.
        method: ``"mle"`` or ``"least_squares"``.
        counts: Firings per reaction (mle only).
    """

    reactions: tuple[str, ...]
    estimate: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    se: np.ndarray
    level: float
    method: str
    counts: np.ndarray | None = None

    def covers(self, true_rates: Sequence[float]) -> np.ndarray:
        """Whether each interval holds the corresponding true rate."""
        k = np.asarray(true_rates, dtype=float)
        return (self.lower <= k) & (k <= self.upper)


def unit_propensities(net: ReactionNetwork, states: np.ndarray) -> np.ndarray:
    """``h_j(x) = prod_i C(x_i, r_ji)`` for every state row: (N, m)."""
    states = np.asarray(states, dtype=float)
    out = np.ones((states.shape[0], net.n_reactions))
    for j in range(net.n_reactions):
        for i in np.flatnonzero(net.reactant_matrix[j]):
            c = int(net.reactant_matrix[j, i])
            f = np.ones(states.shape[0])
            for t in range(c):
                f *= np.clip(states[:, i] - t, 0.0, None) / (t + 1)
            out[:, j] *= f
    return out


def integrated_propensities(
    net: ReactionNetwork, log: EventLog, t_end: float, x0: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Firing counts ``n_j`` and integrated unit propensities ``H_j`` of one trajectory."""
    x0 = net.initial if x0 is None else np.asarray(x0)
    rx = np.asarray(log.reactions, dtype=np.int64)
    tt = np.asarray(log.times, dtype=float)
    keep = tt <= t_end
    rx, tt = rx[keep], tt[keep]
    states = np.vstack([x0[None, :], x0[None, :] + np.cumsum(net.stoichiometry[rx], axis=0)])
    dt = np.diff(np.concatenate([[0.0], tt, [t_end]]))
    h = unit_propensities(net, states)
    counts = np.bincount(rx, minlength=net.n_reactions)
    return counts, dt @ h


def fit_event_logs(
    net: ReactionNetwork,
    logs: Sequence[EventLog],
    t_end: float,
    level: float = 0.95,
    x0: np.ndarray | None = None,
) -> FitResult:
    """Maximum-likelihood rate constants from SSA (or robot) event logs.

    Args:
        net: The network whose reactions fired (rates are ignored).
        logs: One :class:`~reactions.ssa.EventLog` per trajectory, all from ``x0``.
        t_end: Observation end (s); firings after it are ignored.
        level: Confidence level of the intervals.
        x0: Start counts (default: ``net.initial``).

    Raises:
        SolverError: if a reaction never had a positive propensity (not identifiable).
    """
    if not logs:
        raise SolverError("need at least one event log to fit")
    n = np.zeros(net.n_reactions)
    big_h = np.zeros(net.n_reactions)
    for log in logs:
        c, h = integrated_propensities(net, log, t_end, x0)
        n += c
        big_h += h
    bad = [net.reactions[j].name for j in np.flatnonzero(big_h <= 0)]
    if bad:
        raise SolverError(f"reactions {bad} never had a positive propensity; cannot fit them")
    alpha = 1.0 - level
    k = n / big_h
    lo = np.where(n > 0, stats.chi2.ppf(alpha / 2, 2 * np.maximum(n, 1)) / 2, 0.0) / big_h
    hi = stats.chi2.ppf(1 - alpha / 2, 2 * n + 2) / 2 / big_h
    se = np.where(n > 0, k / np.sqrt(np.maximum(n, 1)), np.inf)
    names = tuple(r.name for r in net.reactions)
    return FitResult(names, k, lo, hi, se, level, "mle", n.astype(np.int64))


def _weights(means: np.ndarray, sigma: np.ndarray | None) -> np.ndarray:
    if sigma is None:
        return np.ones_like(means)
    sigma = np.asarray(sigma, dtype=float)
    if sigma.shape != means.shape:
        raise SolverError(f"sigma must have shape {means.shape}, got {sigma.shape}")
    positive = np.isfinite(sigma) & (sigma > 0)
    return np.where(positive, 1.0 / np.where(positive, sigma, 1.0), 0.0)


def _least_squares(net, times, means, weight, idx):
    base = net.rates.copy()

    def residuals(logk: np.ndarray) -> np.ndarray:
        rates = base.copy()
        rates[idx] = np.exp(logk)
        sol = solve_ode(net.with_rates(rates), times, rtol=1e-9, atol=1e-9)
        return ((sol.counts - means) * weight).ravel()

    start = np.log(np.maximum(base[idx], 1e-12))
    res = optimize.least_squares(residuals, start, method="trf", xtol=1e-10)
    if not res.success:
        raise SolverError(f"least-squares fit failed: {res.message}")
    try:
        bread = np.linalg.inv(res.jac.T @ res.jac)
    except np.linalg.LinAlgError as err:
        raise SolverError("least-squares fit: singular Jacobian (rates not identifiable)") from err
    return res, bread


def _result(net, idx, res, cov, level) -> FitResult:
    se_log = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    z = stats.norm.ppf(0.5 + level / 2)
    k = np.exp(res.x)
    names = tuple(net.reactions[j].name for j in idx)
    lo, hi = k * np.exp(-z * se_log), k * np.exp(z * se_log)
    return FitResult(names, k, lo, hi, k * se_log, level, "least_squares")


def _check(net, times, means, reactions):
    times = np.asarray(times, dtype=float)
    means = np.asarray(means, dtype=float)
    if means.shape != (times.size, net.n_species):
        raise SolverError(f"means must have shape {(times.size, net.n_species)}, got {means.shape}")
    idx = np.arange(net.n_reactions) if reactions is None else np.asarray(reactions, dtype=int)
    return times, means, idx


def fit_mean_trajectories(
    net: ReactionNetwork,
    times: np.ndarray,
    means: np.ndarray,
    sigma: np.ndarray | None = None,
    reactions: Sequence[int] | None = None,
    level: float = 0.95,
) -> FitResult:
    """Least-squares rate constants from mean trajectories (rate equations vs. data).

    The interval treats the residuals as independent; errors of a mean
    trajectory are correlated in time, so for calibrated intervals from
    sampled trajectories use :func:`fit_trajectory_samples`.

    Args:
        net: The network; its rates are the starting guess and the values of
            the reactions not fitted.
        times: Observation times (s), (K,), starting at 0.
        means: Observed mean counts, (K, n_species).
        sigma: Standard error of each mean (same shape) for weights (points
            with sigma 0, such as t = 0, get weight 0); None: equal weights with
            the residual variance as ``s^2``.
        reactions: Indices of the reactions to fit (default: all).
        level: Confidence level.

    Raises:
        SolverError: on shape mismatches or a failed fit.
    """
    times, means, idx = _check(net, times, means, reactions)
    weight = _weights(means, sigma)
    res, bread = _least_squares(net, times, means, weight, idx)
    dof = max(1, res.fun.size - idx.size)
    s2 = float(res.fun @ res.fun) / dof if sigma is None else 1.0
    return _result(net, idx, res, s2 * bread, level)


def fit_trajectory_samples(
    net: ReactionNetwork,
    times: np.ndarray,
    samples: np.ndarray,
    reactions: Sequence[int] | None = None,
    level: float = 0.95,
) -> FitResult:
    """Least squares on the mean of sampled trajectories, with a sandwich interval.

    The rates minimise the weighted squared distance between the rate
    equations and the sample mean (weights: 1 / standard error of the mean).
    The covariance is ``B M B`` with ``B = (J^T J)^-1`` and ``M`` the
    covariance of the score ``J^T r`` estimated from the samples, which
    accounts for the correlation of a trajectory's errors over time.

    Args:
        net: The network (rates: starting guess and the unfitted values).
        times: Observation times (s), (K,).
        samples: Independent trajectories (or replicate means), (R, K, n_species), R >= 2.
        reactions: Indices of the reactions to fit (default: all).
        level: Confidence level.
    """
    samples = np.asarray(samples, dtype=float)
    if samples.ndim != 3 or samples.shape[0] < 2:
        raise SolverError(f"samples must have shape (R >= 2, K, n), got {samples.shape}")
    n_rep = samples.shape[0]
    means = samples.mean(axis=0)
    times, means, idx = _check(net, times, means, reactions)
    weight = _weights(means, samples.std(axis=0, ddof=1) / np.sqrt(n_rep))
    res, bread = _least_squares(net, times, means, weight, idx)
    dev = ((samples - means[None]) * weight[None]).reshape(n_rep, -1) / n_rep
    score = dev @ res.jac  # (R, p): each sample's share of J^T r
    meat = n_rep / (n_rep - 1) * (score.T @ score)
    return _result(net, idx, res, bread @ meat @ bread, level)


def poisson_interval(count: int, level: float = 0.95) -> tuple[float, float]:
    """Exact (Garwood) interval for the mean of a Poisson count."""
    alpha = 1.0 - level
    lo = 0.0 if count == 0 else stats.chi2.ppf(alpha / 2, 2 * count) / 2
    return float(lo), float(stats.chi2.ppf(1 - alpha / 2, 2 * count + 2) / 2)


__all__ = [
    "FitResult",
    "fit_event_logs",
    "fit_mean_trajectories",
    "fit_trajectory_samples",
    "poisson_interval",
]
