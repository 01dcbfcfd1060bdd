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

    def to_pandas(self):
        """Tidy table ``time_s, species, mean`` (the deterministic counts; no ``sd``).

        See :mod:`reactions.tables` for the layout and dtypes.
        """
        from reactions.tables import moments_frame

        return moments_frame(self.times, self.species, self.counts)


class RateEquations:
    """Right-hand side, rates and Jacobian of a network's rate equations (counts)."""

    def __init__(self, net: ReactionNetwork) -> None:
        """Precompute padded index arrays of ``net`` for vectorised rates and Jacobians."""
        self.net = net
        r = net.reactant_matrix
        n = net.n_species
        self.st = net.stoichiometry.T.astype(float)  # (n, m)
        self.c = net.rates / _fact(net)
        width = max(1, int((r > 0).sum(axis=1).max()))
        # reactant slots per reaction; padding points at x[n] = 1 with power 0
        self.idx = np.full((net.n_reactions, width), n, dtype=np.int64)
        self.pow = np.zeros((net.n_reactions, width))
        ent_j, ent_i, ent_r, others, opow = [], [], [], [], []
        for j in range(net.n_reactions):
            nz = np.flatnonzero(r[j])
            self.idx[j, : nz.size] = nz
            self.pow[j, : nz.size] = r[j, nz]
            for i in nz:
                rest = [q for q in nz if q != i]
                ent_j.append(j)
                ent_i.append(i)
                ent_r.append(float(r[j, i]))
                others.append(rest + [n] * (width - 1 - len(rest)))
                opow.append([float(r[j, q]) for q in rest] + [0.0] * (width - 1 - len(rest)))
        self.ent_j = np.array(ent_j, dtype=np.int64)
        self.ent_i = np.array(ent_i, dtype=np.int64)
        self.ent_r = np.array(ent_r)
        self.ent_c = self.c[self.ent_j] * self.ent_r
        self.others = np.array(others, dtype=np.int64).reshape(len(ent_j), max(0, width - 1))
        self.opow = np.array(opow).reshape(len(ent_j), max(0, width - 1))
        self._shape = (net.n_reactions, n)

    def rates(self, x: np.ndarray) -> np.ndarray:
        """Reaction rates ``r_j(x)`` (molecules/s)."""
        xe = np.append(x, 1.0)
        return self.c * np.prod(xe[self.idx] ** self.pow, axis=1)

    def rhs(self, _t: float, x: np.ndarray) -> np.ndarray:
        """``dx/dt``."""
        return self.st @ self.rates(x)

    def rate_jacobian(self, x: np.ndarray) -> np.ndarray:
        """``d r_j / d x_i``, shape (m, n)."""
        xe = np.append(x, 1.0)
        val = self.ent_c * xe[self.ent_i] ** (self.ent_r - 1.0)
        if self.others.shape[1]:
            val = val * np.prod(xe[self.others] ** self.opow, axis=1)
        out = np.zeros(self._shape)
        out[self.ent_j, self.ent_i] = val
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


BLOWUP_COUNT = 1e30
"""A count beyond this stops an ODE or LNA solve as an explosive network."""


class _BlowUp(Exception):
    def __init__(self, t: float) -> None:
        super().__init__(t)
        self.t = t


def guard_blowup(rhs, n: int):
    """``rhs`` that raises (caught by :func:`solve_guarded`) once a count of the first
    ``n`` passes :data:`BLOWUP_COUNT` or is not finite."""

    def guarded(t: float, y: np.ndarray) -> np.ndarray:
        top = np.max(np.abs(y[:n])) if n else 0.0
        if not top <= BLOWUP_COUNT:
            raise _BlowUp(float(t))
        return rhs(t, y)

    return guarded


def solve_guarded(what: str, rhs, n: int, *args, **kwargs):
    """``solve_ivp(guard_blowup(rhs, n), *args, **kwargs)``; an explosive network is an error.

    Raises:
        SolverError: if a count passes :data:`BLOWUP_COUNT` (or overflows).
    """
    try:
        return solve_ivp(guard_blowup(rhs, n), *args, **kwargs)
    except _BlowUp as blow:
        raise SolverError(
            f"{what}: counts pass {BLOWUP_COUNT:g} at t = {blow.t:g} s (the network grows "
            "without bound); valid: a network whose counts stay finite, or a smaller t_end"
        ) from None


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
    sol = solve_guarded(
        f"ODE solver {method}", eq.rhs, net.n_species,
        (0.0, t_end), y0, method=method, t_eval=times, rtol=rtol, atol=atol, **kw,
    )  # fmt: skip
    if not sol.success:
        raise SolverError(f"ODE solver {method} failed: {sol.message}")
    return OdeResult(times, net.species, sol.y.T.copy(), method, int(sol.nfev))
