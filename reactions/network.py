"""Reaction networks as plain, validated data: species, mass-action reactions.

A network is built from equation strings such as ``"1 + 2 -> 5"`` or
``"2 A -> C"`` and validated when it is built; ODE, SSA, LNA and CME solvers
are functions that take it. A reversible reaction is two reactions.

Propensities (stochastic, molecule counts, units 1/s):

* ``A + B -> C``: ``rate * x_A * x_B`` (``rate`` per pair per second);
* ``2 A -> C``: ``rate * x_A * (x_A - 1) / 2`` (``rate`` per unordered pair);
* in general ``rate * prod_i C(x_i, r_i)`` with ``r_i`` the reactant
  coefficients and ``C`` the binomial coefficient.

The deterministic rate law used by the ODE and the LNA is the large-count
limit ``rate * prod_i x_i**r_i / r_i!``, also in molecule counts.

Network file (TOML)::

    [initial]
    "1" = 10
    "2" = 20

    [[reactions]]
    equation = "1 + 2 -> 5"
    rate = 0.01
"""

from __future__ import annotations

import json
import math
import re
import tomllib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from reactions.errors import NetworkError

_NAME_RE = re.compile(r"^[A-Za-z0-9_]+$")
_COEF_RE = re.compile(r"^[0-9]+$")


@dataclass(frozen=True)
class Species:
    """A chemical (or assembly) species.

    Attributes:
        name: Unique name (letters, digits, ``_``).
        initial: Initial molecule count (>= 0).
    """

    name: str
    initial: int = 0


@dataclass(frozen=True)
class Reaction:
    """One irreversible mass-action reaction.

    Attributes:
        reactants: ``(species, coefficient)`` pairs, coefficients >= 1.
        products: ``(species, coefficient)`` pairs, coefficients >= 1.
        rate: Rate constant (>= 0, finite); per second per reactant tuple.
        name: Label used in messages and event logs (the equation by default).
    """

    reactants: tuple[tuple[str, int], ...]
    products: tuple[tuple[str, int], ...]
    rate: float
    name: str

    @property
    def order(self) -> int:
        """Total reactant coefficient (molecularity)."""
        return sum(c for _, c in self.reactants)

    @property
    def equation(self) -> str:
        """The reaction as an equation string."""
        return f"{_side_text(self.reactants)} -> {_side_text(self.products)}"


def _side_text(side: Sequence[tuple[str, int]]) -> str:
    return " + ".join(s if c == 1 else f"{c} {s}" for s, c in side)


def _parse_side(text: str, equation: str) -> tuple[tuple[str, int], ...]:
    text = text.strip()
    if not text:
        raise NetworkError(
            f"reaction {equation!r}: empty side; both sides need a species (no sources or sinks)"
        )
    counts: dict[str, int] = {}
    for term in text.split("+"):
        tokens = term.split()
        if len(tokens) == 1 and _NAME_RE.match(tokens[0]):
            coef, name = 1, tokens[0]
        elif len(tokens) == 2 and _COEF_RE.match(tokens[0]) and _NAME_RE.match(tokens[1]):
            coef, name = int(tokens[0]), tokens[1]
        else:
            raise NetworkError(
                f"reaction {equation!r}: malformed term {term.strip()!r}; "
                "expected 'NAME' or 'COEF NAME', e.g. '2 A'"
            )
        if coef < 1:
            raise NetworkError(f"reaction {equation!r}: coefficient must be >= 1 in {term!r}")
        counts[name] = counts.get(name, 0) + coef
    return tuple(counts.items())


Side = tuple[tuple[str, int], ...]


def parse_equation(equation: str) -> tuple[Side, Side]:
    """Split ``"1 + 2 -> 5"`` into reactant and product ``(species, coef)`` pairs.

    Raises:
        NetworkError: if the equation is malformed or a side is empty.
    """
    if not isinstance(equation, str):
        raise NetworkError(
            f"reaction equation must be a string like 'A + B -> C', got {equation!r}"
        )
    if equation.count("->") != 1 or "<" in equation:
        raise NetworkError(
            f"malformed reaction {equation!r}: expected exactly one '->', e.g. '1 + 2 -> 5' "
            "(write a reversible reaction as two reactions)"
        )
    left, right = equation.split("->")
    return _parse_side(left, equation), _parse_side(right, equation)


def make_reaction(equation: str, rate: float, name: str | None = None) -> Reaction:
    """Build a :class:`Reaction` from an equation string and a rate constant.

    Raises:
        NetworkError: if the equation is malformed or the rate is negative or not finite.
    """
    reactants, products = parse_equation(equation)
    label = name if name is not None else equation.strip()
    try:
        value = float(rate)
    except (TypeError, ValueError) as err:
        raise NetworkError(f"reaction {label!r}: rate {rate!r} is not a number") from err
    if not math.isfinite(value) or value < 0:
        raise NetworkError(f"reaction {label!r}: rate {rate!r} must be finite and >= 0")
    return Reaction(reactants, products, value, label)


class ReactionNetwork:
    """A validated mass-action reaction network with initial counts.

    Attributes:
        species: Species names, in column order of every array.
        reactions: The reactions, in row order.
        initial: Initial counts, int64 array of shape ``(n_species,)``.
        reactant_matrix: ``R[j, i]`` coefficient of species i among reaction j's reactants.
        product_matrix: ``P[j, i]`` coefficient among the products.
        stoichiometry: ``S = P - R``, shape ``(n_reactions, n_species)``: the
            change of the counts when reaction j fires.
        rates: Rate constants, float array ``(n_reactions,)``.
    """

    def __init__(
        self,
        species: Iterable[str | Species],
        reactions: Iterable[Reaction | tuple[str, float]],
        initial: Mapping[str, int] | None = None,
    ) -> None:
        """Build and validate a network.

        Args:
            species: Species names (or :class:`Species` carrying initial counts).
            reactions: :class:`Reaction` objects or ``(equation, rate)`` pairs.
            initial: Initial counts by species name; missing species start at 0.

        Raises:
            NetworkError: naming the bad species, reaction or count.
        """
        names: list[str] = []
        init: dict[str, int] = {}
        for sp in species:
            name = sp.name if isinstance(sp, Species) else str(sp)
            if not _NAME_RE.match(name):
                raise NetworkError(f"bad species name {name!r}; use letters, digits and '_'")
            if name in init:
                raise NetworkError(f"duplicate species {name!r}")
            names.append(name)
            init[name] = sp.initial if isinstance(sp, Species) else 0
        for name, count in (initial or {}).items():
            if name not in init:
                raise NetworkError(f"initial count for unknown species {name!r}; valid: {names}")
            init[name] = count
        for name, count in init.items():
            if isinstance(count, bool) or not isinstance(count, int | np.integer) or count < 0:
                raise NetworkError(
                    f"initial count of species {name!r} is {count!r}; must be an integer >= 0"
                )
        built = [r if isinstance(r, Reaction) else make_reaction(*r) for r in reactions]
        if not built:
            raise NetworkError("network has no reactions; give at least one")
        index = {n: i for i, n in enumerate(names)}
        for r in built:
            for s, _ in (*r.reactants, *r.products):
                if s not in index:
                    raise NetworkError(
                        f"reaction {r.name!r}: unknown species {s!r}; valid: {names}"
                    )
            if not math.isfinite(r.rate) or r.rate < 0:
                raise NetworkError(f"reaction {r.name!r}: rate {r.rate!r} must be finite and >= 0")
        self.species: tuple[str, ...] = tuple(names)
        self.reactions: tuple[Reaction, ...] = tuple(built)
        self.index: dict[str, int] = index
        self.initial = np.array([int(init[n]) for n in names], dtype=np.int64)
        m, n = len(built), len(names)
        self.reactant_matrix = np.zeros((m, n), dtype=np.int64)
        self.product_matrix = np.zeros((m, n), dtype=np.int64)
        for j, r in enumerate(built):
            for s, c in r.reactants:
                self.reactant_matrix[j, index[s]] += c
            for s, c in r.products:
                self.product_matrix[j, index[s]] += c
        self.stoichiometry = self.product_matrix - self.reactant_matrix
        self.rates = np.array([r.rate for r in built], dtype=float)

    # ------------------------------------------------------------------ basics
    @property
    def n_species(self) -> int:
        """Number of species."""
        return len(self.species)

    @property
    def n_reactions(self) -> int:
        """Number of reactions."""
        return len(self.reactions)

    def __repr__(self) -> str:
        eqs = "; ".join(f"{r.equation} @ {r.rate:g}" for r in self.reactions)
        return f"ReactionNetwork({eqs})"

    def initial_counts(self) -> dict[str, int]:
        """Initial counts by species name."""
        return {s: int(c) for s, c in zip(self.species, self.initial, strict=True)}

    def with_rates(self, rates: Sequence[float] | np.ndarray) -> ReactionNetwork:
        """A copy with new rate constants (same order as :attr:`reactions`)."""
        rates = np.asarray(rates, dtype=float)
        if rates.shape != (self.n_reactions,):
            raise NetworkError(f"need {self.n_reactions} rates, got shape {rates.shape}")
        new = [
            make_reaction(r.equation, float(k), r.name)
            for r, k in zip(self.reactions, rates, strict=True)
        ]
        return ReactionNetwork(self.species, new, self.initial_counts())

    def with_initial(self, counts: Mapping[str, int]) -> ReactionNetwork:
        """A copy with some initial counts replaced."""
        init = self.initial_counts()
        init.update(counts)
        return ReactionNetwork(self.species, self.reactions, init)

    # ------------------------------------------------------------ propensities
    def propensities(self, x: np.ndarray) -> np.ndarray:
        """Stochastic propensities ``a_j(x)`` (1/s) for integer counts ``x``."""
        x = np.asarray(x, dtype=float)
        out = self.rates.copy()
        for j, r in enumerate(self.reactions):
            for s, c in r.reactants:
                xi = x[self.index[s]]
                out[j] *= _falling(xi, c) / math.factorial(c)
        return out

    def rate_law(self, x: np.ndarray) -> np.ndarray:
        """Deterministic rates ``k_j prod x_i**r_ij / r_ij!`` (molecules/s)."""
        x = np.asarray(x, dtype=float)
        return self.rates * np.prod(x[None, :] ** self.reactant_matrix, axis=1) / _fact(self)

    def conservation_laws(self) -> np.ndarray:
        """Basis of the left null space of the stoichiometry: rows ``L`` with ``S @ L.T = 0``."""
        s = self.stoichiometry.astype(float)
        _, sing, vt = np.linalg.svd(s)
        rank = int(np.sum(sing > 1e-10 * max(1.0, sing.max(initial=0.0))))
        return vt[rank:]

    def count_bounds(self) -> np.ndarray | None:
        """Upper bound of each species' count over all reachable states, or None.

        First from one strictly positive conservation law ``c`` (``S c = 0``,
        ``c >= 1``, found by a linear programme): ``x_i <= c . x0 / c_i``.
        Without one, per species by a linear programme over the
        stoichiometric compatibility class (counts >= 0); None where some
        species is unbounded. Computed once per network.
        """
        if not hasattr(self, "_bounds"):
            self._bounds = self._compute_bounds()
        return None if self._bounds is None else self._bounds.copy()

    def _compute_bounds(self) -> np.ndarray | None:
        from scipy.optimize import linprog

        m, n = self.n_reactions, self.n_species
        s = self.stoichiometry.astype(float)
        x0 = self.initial.astype(float)
        res = linprog(np.ones(n), A_eq=s, b_eq=np.zeros(m), bounds=[(1.0, None)] * n,
                      method="highs")  # fmt: skip
        if res.status == 0:
            total = float(res.x @ x0)
            return np.floor(total / res.x + 1e-6).astype(np.int64)
        bounds = np.empty(n, dtype=np.int64)
        # variables: reaction extents z (free); x = x0 + S^T z >= 0
        for i in range(n):
            res = linprog(-s[:, i], A_ub=-s.T, b_ub=x0, bounds=[(None, None)] * m,
                          method="highs")  # fmt: skip
            if res.status != 0:
                return None
            bounds[i] = math.floor(self.initial[i] - res.fun + 1e-6)
        return bounds


def _falling(x: float, c: int) -> float:
    out = 1.0
    for t in range(c):
        out *= max(x - t, 0.0)
    return out


def _fact(net: ReactionNetwork) -> np.ndarray:
    return np.array(
        [np.prod([math.factorial(int(c)) for c in row]) for row in net.reactant_matrix],
        dtype=float,
    )


def network_from_dict(data: Mapping, source: str = "network") -> ReactionNetwork:
    """Build a network from the parsed TOML structure (``[initial]``, ``[[reactions]]``).

    Species are those of the equations, ordered as in ``[initial]`` first,
    then by first appearance; a species in ``[initial]`` that no reaction
    names is an error (most likely a typo).

    Raises:
        NetworkError: on unknown keys, missing fields or bad values.
    """
    unknown = set(data) - {"initial", "reactions"}
    if unknown:
        raise NetworkError(f"{source}: unknown keys {sorted(unknown)}; valid: initial, reactions")
    initial = data.get("initial", {})
    if not isinstance(initial, Mapping):
        raise NetworkError(f"{source}: [initial] must be a table of species = count")
    entries = data.get("reactions")
    if not isinstance(entries, list) or not entries:
        raise NetworkError(f"{source}: needs at least one [[reactions]] entry with equation, rate")
    reactions = []
    for pos, entry in enumerate(entries, start=1):
        if not isinstance(entry, Mapping):
            raise NetworkError(f"{source}: reaction #{pos} must be a table with equation, rate")
        bad = set(entry) - {"equation", "rate", "name"}
        if bad:
            raise NetworkError(
                f"{source}: reaction #{pos} has unknown keys {sorted(bad)}; "
                "valid: equation, rate, name"
            )
        if "equation" not in entry or "rate" not in entry:
            raise NetworkError(f"{source}: reaction #{pos} needs both 'equation' and 'rate'")
        rate = entry["rate"]
        if isinstance(rate, bool) or not isinstance(rate, int | float):
            raise NetworkError(
                f"{source}: reaction {entry['equation']!r}: rate {rate!r} is not a number; "
                "valid: a finite number >= 0"
            )
        reactions.append(make_reaction(entry["equation"], rate, entry.get("name")))
    names: list[str] = []
    for r in reactions:
        for s, _ in (*r.reactants, *r.products):
            if s not in names:
                names.append(s)
    unknown = [s for s in initial if s not in names]
    if unknown:
        raise NetworkError(
            f"{source}: [initial] names unknown species {unknown[0]!r} (in no reaction); "
            f"valid: {', '.join(names)}"
        )
    order = [s for s in initial if s in names] + [s for s in names if s not in initial]
    return ReactionNetwork(order, reactions, dict(initial))


def load_network(path: str | Path) -> ReactionNetwork:
    """Load a network file: TOML, or SBML (suffix ``.xml`` / ``.sbml``, or XML content).

    SBML goes through :func:`reactions.sbml.network_from_sbml` (mass-action
    models only).

    Raises:
        NetworkError: if the file is missing, unparsable or describes a bad network.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError as err:
        raise NetworkError(f"network file {str(path)!r} not found") from err
    except (OSError, UnicodeDecodeError) as err:
        raise NetworkError(f"network file {str(path)!r} cannot be read: {err}") from err
    from reactions.sbml import is_sbml, network_from_sbml

    if is_sbml(path, text[:200]):
        return network_from_sbml(text, source=str(path))
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise NetworkError(f"network file {str(path)!r} is not valid TOML: {err}") from err
    return network_from_dict(data, source=str(path))


def network_to_toml(net: ReactionNetwork) -> str:
    """Serialise a network in the TOML format :func:`load_network` reads."""
    lines = ["[initial]"]
    lines += [f'"{s}" = {int(c)}' for s, c in zip(net.species, net.initial, strict=True)]
    for r in net.reactions:
        lines += ["", "[[reactions]]", f'equation = "{r.equation}"', f"rate = {r.rate!r}"]
        if r.name != r.equation:
            lines.append(f"name = {json.dumps(r.name, ensure_ascii=False)}")  # valid TOML string
    return "\n".join(lines) + "\n"
