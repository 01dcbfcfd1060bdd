"""Deterministic rate equations of a network, solved with ``scipy.integrate.solve_ivp``.

In molecule counts: ``dx/dt = S^T r(x)`` with the mass-action rate law
``r_j(x) = k_j prod_i x_i**R_ji / R_ji!`` (the large-count limit of the SSA
propensities). The Jacobian is analytic, so the stiff methods (``LSODA``,
``BDF``, ``Radau``) take it directly; explicit ``RK45``/``DOP853`` work too.
Linear conservation laws hold to round-off, because every step is a linear
combination of right-hand sides, which all lie in the stoichiometric space.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from reactions.errors import SolverError
from reactions.network import ReactionNetwork, _fact

METHODS = ("LSODA", "BDF", "Radau", "RK45", "DOP853")
STIFF_METHODS = ("LSODA", "BDF", "Radau")


@dataclass
class OdeResult:
    """Solution of the rate equations on a time grid.

    Attributes:
        times: Grid times (s), (K,).
        species: Species names (columns).
        counts: Mean counts, (K, n_species).
        method: The ``solve_ivp`` method used.
        nfev: Right-hand side evaluations.
    """

    times: np.ndarray
    species: tuple[str, ...]
    counts: np.ndarray
    method: str
    nfev: int


class RateEquations:
    """Right-hand side, rates and Jacobian of a network's rate equations (counts)."""

    def __init__(self, net: ReactionNetwork) -> None:
        """Precompute the arrays of ``net``."""
        self.net = net
        self.r = net.reactant_matrix.astype(float)
        self.st = net.stoichiometry.T.astype(float)  # (n, m)
        self.c = net.rates / _fact(net)
        self.pairs = [np.flatnonzero(net.reactant_matrix[j]) for j in range(net.n_reactions)]

    def rates(self, x: np.ndarray) -> np.ndarray:
        """Reaction rates ``r_j(x)`` (molecules/s)."""
        return self.c * np.prod(x[None, :] ** self.r, axis=1)

    def rhs(self, _t: float, x: np.ndarray) -> np.ndarray:
        """``dx/dt``."""
        return self.st @ self.rates(x)

    def rate_jacobian(self, x: np.ndarray) -> np.ndarray:
        """``d r_j / d x_i``, shape (m, n)."""
        m, n = self.r.shape
        out = np.zeros((m, n))
        for j, idx in enumerate(self.pairs):
            for i in idx:
                f = self.c[j] * self.r[j, i] * x[i] ** (self.r[j, i] - 1.0)
                for q in idx:
                    if q != i:
                        f *= x[q] ** self.r[j, q]
                out[j, i] = f
        return out

    def jacobian(self, _t: float, x: np.ndarray) -> np.ndarray:
        """``d(dx/dt)/dx``, shape (n, n)."""
        return self.st @ self.rate_jacobian(x)


def check_method(method: str) -> str:
    """Validate a ``solve_ivp`` method name.

    Raises:
        SolverError: if unknown.
    """
    if method not in METHODS:
        raise SolverError(f"unknown ODE method {method!r}; valid: {', '.join(METHODS)}")
    return method


def solve_ode(
    net: ReactionNetwork,
    times: np.ndarray,
    method: str = "LSODA",
    rtol: float = 1e-8,
    atol: float = 1e-8,
    x0: np.ndarray | None = None,
) -> OdeResult:
    """Integrate the rate equations from the network's initial counts.

    Args:
        net: The network.
        times: Output grid (s), ascending, >= 0.
        method: One of :data:`METHODS` (stiff: LSODA, BDF, Radau).
        rtol: Relative tolerance.
        atol: Absolute tolerance (molecules).
        x0: Start counts (default: ``net.initial``).

    Raises:
        SolverError: on a bad method or a failed integration.
    """
    check_method(method)
    times = np.asarray(times, dtype=float)
    eq = RateEquations(net)
    y0 = net.initial.astype(float) if x0 is None else np.asarray(x0, dtype=float)
    t_end = float(times[-1])
    if t_end <= 0:
        return OdeResult(times, net.species, np.tile(y0, (times.size, 1)), method, 0)
    kw = {"jac": eq.jacobian} if method in STIFF_METHODS else {}
    sol = solve_ivp(
        eq.rhs, (0.0, t_end), y0, method=method, t_eval=times, rtol=rtol, atol=atol, **kw
    )
    if not sol.success:
        raise SolverError(f"ODE solver {method} failed: {sol.message}")
    return OdeResult(times, net.species, sol.y.T.copy(), method, int(sol.nfev))
