"""The assembly plan: which pieces bond into which assemblies.

The plan is data in one place. The robots of ``abm/`` and every reaction
network of ``reactions/`` are built from the same :class:`AssemblyPlan`.

The report's plan (Berman 2008, section 2) is::

    1 + 2 -> 5,   3 + 4 -> 6   (in parallel)
    5 + 6 -> 7
    7 + 2 -> 8                 (8 is the final assembly)

Other plans (other trees, several final products) load from TOML::

    [plan]
    base = ["1", "2", "3", "4"]
    bonds = ["1 + 2 -> 5", "3 + 4 -> 6", "5 + 6 -> 7", "7 + 2 -> 8"]

    [composition]          # optional; checked against the bonds
    "8" = { "1" = 1, "2" = 2, "3" = 1, "4" = 1 }

    [layout]               # optional; each final product as a grid of base types
    "8" = ["1 2 3 4",
           ". 2 . ."]

The layout is geometry: reactions only parses it (rows of whitespace-separated
base types, ``.`` for an empty cell; rows without whitespace are read one
character per cell) and checks that each final's grid holds its composition.
``physics.puzzle.Puzzle`` derives faces, keepers and turns from it.

Validation rejects unknown species, products whose stated composition does
not add up, cycles, products made by two bonds, non-binary bonds and
duplicate names, each with a one-line :class:`~reactions.errors.PlanError`.
"""

from __future__ import annotations

import re
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

from reactions.errors import PlanError

_SPECIES_RE = re.compile(r"^[A-Za-z0-9_]+$")
_BOND_RE = re.compile(r"^\s*([A-Za-z0-9_]+)\s*\+\s*([A-Za-z0-9_]+)\s*->\s*([A-Za-z0-9_]+)\s*$")

REPORT_BASE = ("1", "2", "3", "4")
REPORT_BONDS = ("1 + 2 -> 5", "3 + 4 -> 6", "5 + 6 -> 7", "7 + 2 -> 8")
REPORT_LAYOUT = {"8": ("1 2 3 4", ". 2 . .")}
"""The report's puzzle as a grid (docs/puzzle.md): the chain 1 2 3 4 with the
second 2 below the first, so that 7 + 2 bonds at piece 2 (report 3.2.7)."""

EMPTY_CELL = "."


@dataclass(frozen=True)
class Bond:
    """One binary bond of the plan: ``reactants[0] + reactants[1] -> product``.

    Attributes:
        reactants: The two reacting species, in the order the plan writes them.
        product: The species the bond forms.
    """

    reactants: tuple[str, str]
    product: str

    @property
    def name(self) -> str:
        """Compact name used in event logs and configs, e.g. ``"1+2->5"``."""
        return f"{self.reactants[0]}+{self.reactants[1]}->{self.product}"

    @property
    def equation(self) -> str:
        """Equation string for reaction networks, e.g. ``"1 + 2 -> 5"``."""
        return f"{self.reactants[0]} + {self.reactants[1]} -> {self.product}"


@dataclass(frozen=True)
class AssemblyPlan:
    """A validated assembly plan.

    Attributes:
        base_species: The base piece types, in order.
        bonds: The plan's bonds, in plan order.
        composition: For every species, its content in base pieces.
        species: Every species, base first then products in plan order.
        finals: Species that no bond consumes (the final products).
        layout: For some finals, the grid of base types (rows, top first;
            :data:`EMPTY_CELL` empty); finals without one are chains.
    """

    base_species: tuple[str, ...]
    bonds: tuple[Bond, ...]
    composition: Mapping[str, Mapping[str, int]] = field(repr=False)
    species: tuple[str, ...] = field(repr=False)
    finals: tuple[str, ...] = field(repr=False)
    layout: Mapping[str, tuple[tuple[str, ...], ...]] = field(
        repr=False, default_factory=lambda: MappingProxyType({})
    )

    def bond_for(self, a: str, b: str) -> Bond | None:
        """The bond joining species ``a`` and ``b`` (in either order), or None."""
        for bond in self.bonds:
            if (a, b) == bond.reactants or (b, a) == bond.reactants:
                return bond
        return None

    def bond_producing(self, species: str) -> Bond | None:
        """The bond whose product is ``species``, or None for base pieces."""
        for bond in self.bonds:
            if bond.product == species:
                return bond
        return None

    def bond_named(self, name: str) -> Bond:
        """The bond called ``name`` (``"1+2->5"`` or ``"1 + 2 -> 5"``).

        Raises:
            PlanError: if the plan has no such bond.
        """
        key = name.replace(" ", "")
        for bond in self.bonds:
            if bond.name == key:
                return bond
        valid = ", ".join(b.name for b in self.bonds)
        raise PlanError(f"unknown bond {name!r}; the plan's bonds are {valid}")

    def size(self, species: str) -> int:
        """Number of base pieces in ``species``."""
        return sum(self.composition[species].values())

    def puzzles_worth(self, k: int) -> dict[str, int]:
        """Base piece counts for ``k`` of each final product.

        For the report's plan this is ``{"1": k, "2": 2k, "3": k, "4": k}``.
        """
        if k < 0:
            raise PlanError(f"puzzles must be >= 0, got {k}")
        counts = dict.fromkeys(self.base_species, 0)
        for final in self.finals:
            for base, n in self.composition[final].items():
                counts[base] += k * n
        return counts

    def max_products(self, counts: Mapping[str, int]) -> int:
        """How many final products the base piece ``counts`` allow at most.

        With one final product this is the limiting base type; with several
        finals it is the largest total number of finals (a small integer
        programme solved greedily over the finals, exact for one final).
        """
        unknown = set(counts) - set(self.base_species)
        if unknown:
            raise PlanError(
                f"unknown base species {sorted(unknown)}; valid: {list(self.base_species)}"
            )
        remaining = {b: int(counts.get(b, 0)) for b in self.base_species}
        if len(self.finals) == 1:
            comp = self.composition[self.finals[0]]
            return min(remaining[b] // n for b, n in comp.items())
        return _max_finals(self, remaining)

    def to_dict(self) -> dict:
        """A TOML-ready description of the plan."""
        bonds = [b.equation for b in self.bonds]
        out: dict = {"plan": {"base": list(self.base_species), "bonds": bonds}}
        if self.layout:
            out["layout"] = {f: [" ".join(row) for row in g] for f, g in self.layout.items()}
        return out

    def consumers(self, species: str) -> tuple[Bond, ...]:
        """The bonds that consume ``species``, in plan order."""
        return tuple(b for b in self.bonds if species in b.reactants)


def per_bond(plan: AssemblyPlan, value: float | Mapping[str, float], what: str) -> dict[str, float]:
    """One number for every bond, or a table of bond name -> number, as bond name -> float.

    Args:
        plan: The plan whose bonds are named.
        value: A number (the same for every bond) or a table with every bond.
        what: The setting's name, for error messages.

    Raises:
        PlanError: an unknown bond name, a missing bond, or a value that is no number.
    """
    if isinstance(value, Mapping):
        out = {}
        for name, v in value.items():
            try:
                out[plan.bond_named(str(name)).name] = float(v)
            except PlanError as err:
                raise PlanError(f"{what}: {err}") from err
            except (TypeError, ValueError) as err:
                raise PlanError(f"{what}[{name!r}]={v!r} is invalid; valid: a number") from err
        missing = [b.name for b in plan.bonds if b.name not in out]
        if missing:
            raise PlanError(f"{what}: no value for bonds {missing}; give every bond or one number")
        return out
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise PlanError(f"{what}={value!r} is invalid; valid: a number or a table per bond")
    return {b.name: float(value) for b in plan.bonds}


def _max_finals(plan: AssemblyPlan, remaining: dict[str, int]) -> int:
    """Exact maximum number of finals for several final products (small search)."""
    finals = plan.finals

    def best(i: int, rem: dict[str, int]) -> int:
        if i == len(finals):
            return 0
        comp = plan.composition[finals[i]]
        cap = min(rem[b] // n for b, n in comp.items())
        top = 0
        for m in range(cap, -1, -1):
            nxt = {b: rem[b] - m * comp.get(b, 0) for b in rem}
            top = max(top, m + best(i + 1, nxt))
        return top

    return best(0, remaining)


def parse_bond(text: str) -> Bond:
    """Parse ``"A + B -> C"`` into a :class:`Bond`.

    Raises:
        PlanError: if the text is not a binary bond.
    """
    if not isinstance(text, str):
        raise PlanError(f"bond must be a string like '1 + 2 -> 5', got {text!r}")
    match = _BOND_RE.match(text)
    if match is None:
        raise PlanError(f"malformed bond {text!r}; expected 'A + B -> C' (two reactants)")
    a, b, c = match.groups()
    return Bond((a, b), c)


def make_plan(
    base: list[str] | tuple[str, ...],
    bonds: list[str | Bond] | tuple[str | Bond, ...],
    composition: Mapping[str, Mapping[str, int]] | None = None,
    layout: Mapping[str, object] | None = None,
) -> AssemblyPlan:
    """Build and validate a plan.

    Args:
        base: Base piece types.
        bonds: Bonds as ``"A + B -> C"`` strings or :class:`Bond` objects.
        composition: Optional stated composition of products, checked
            against the one the bonds imply.
        layout: Optional grid per final product (see the module docstring).

    Raises:
        PlanError: on any inconsistency, naming the bad value.
    """
    base = tuple(str(s) for s in base)
    if not base:
        raise PlanError("plan has no base species; give at least one, e.g. base = ['1', '2']")
    for s in base:
        if not _SPECIES_RE.match(s):
            raise PlanError(f"bad species name {s!r}; use letters, digits and '_'")
    if len(set(base)) != len(base):
        raise PlanError(f"duplicate base species in {list(base)}")
    parsed = tuple(b if isinstance(b, Bond) else parse_bond(b) for b in bonds)
    if not parsed:
        raise PlanError("plan has no bonds; give at least one, e.g. '1 + 2 -> 5'")

    producer: dict[str, Bond] = {}
    for bond in parsed:
        if bond.product in base:
            raise PlanError(f"bond {bond.name}: product {bond.product!r} is a base species")
        if bond.product in producer:
            raise PlanError(
                f"species {bond.product!r} is produced by two bonds "
                f"({producer[bond.product].name} and {bond.name}); one bond per product"
            )
        producer[bond.product] = bond
    known = set(base) | set(producer)
    for bond in parsed:
        for r in bond.reactants:
            if r not in known:
                valid = sorted(known - {bond.product}, key=_species_key)
                raise PlanError(
                    f"bond {bond.name}: unknown species {r!r}; valid: a base species or "
                    f"another bond's product, {valid}"
                )

    comp: dict[str, dict[str, int]] = {s: {s: 1} for s in base}
    visiting: set[str] = set()

    def resolve(s: str) -> dict[str, int]:
        if s in comp:
            return comp[s]
        if s in visiting:
            raise PlanError(f"cycle in plan: species {s!r} contains itself")
        visiting.add(s)
        bond = producer[s]
        total: dict[str, int] = {}
        for r in bond.reactants:
            for b, n in resolve(r).items():
                total[b] = total.get(b, 0) + n
        visiting.discard(s)
        comp[s] = {b: total[b] for b in base if b in total}
        return comp[s]

    for bond in parsed:
        resolve(bond.product)

    if composition:
        for s, stated in composition.items():
            if s not in comp:
                raise PlanError(f"composition given for unknown species {s!r}")
            if not isinstance(stated, Mapping) or not all(
                    isinstance(n, int) and not isinstance(n, bool) and n >= 0
                    for n in stated.values()):
                raise PlanError(f"composition of {s!r} is {stated!r}; valid: a table of base "
                                "species -> count (an integer >= 0)")
            stated_clean = {str(b): int(n) for b, n in stated.items() if int(n) != 0}
            if stated_clean != comp[s]:
                raise PlanError(
                    f"composition of {s!r} does not add up: stated {stated_clean}, "
                    f"bonds give {comp[s]}"
                )

    consumed = {r for bond in parsed for r in bond.reactants}
    products = tuple(b.product for b in parsed)
    finals = tuple(p for p in products if p not in consumed)
    if not finals:
        raise PlanError("plan has no final product (every product is consumed again)")
    species = base + products
    frozen = MappingProxyType({s: MappingProxyType(dict(comp[s])) for s in species})
    grids = _parse_layout(layout or {}, base, finals, comp)
    return AssemblyPlan(base, parsed, frozen, species, finals, MappingProxyType(grids))


def _parse_layout(layout, base, finals, comp) -> dict[str, tuple[tuple[str, ...], ...]]:
    """Grids of the ``[layout]`` table, checked against the finals' compositions."""
    if not isinstance(layout, Mapping):
        raise PlanError("[layout] must be a table of final product -> list of rows")
    grids: dict[str, tuple[tuple[str, ...], ...]] = {}
    for final, rows in layout.items():
        if final not in finals:
            raise PlanError(f"[layout] {final!r} is not a final product; valid: {list(finals)}")
        if (
            not isinstance(rows, list | tuple)
            or not rows
            or not all(isinstance(r, str) and r.strip() for r in rows)
        ):
            raise PlanError(f"[layout] {final!r} must be a list of non-empty row strings")
        grid = tuple(tuple(r.split()) if len(r.split()) > 1 else tuple(r.strip()) for r in rows)
        width = max(len(r) for r in grid)
        grid = tuple(r + (EMPTY_CELL,) * (width - len(r)) for r in grid)
        counts: dict[str, int] = {}
        for row in grid:
            for cell in row:
                if cell == EMPTY_CELL:
                    continue
                if cell not in base:
                    raise PlanError(
                        f"[layout] {final!r}: cell {cell!r} is not a base species; "
                        f"valid: {list(base)} or {EMPTY_CELL!r}"
                    )
                counts[cell] = counts.get(cell, 0) + 1
        if counts != dict(comp[final]):
            raise PlanError(
                f"[layout] {final!r} holds {counts} but the bonds give {dict(comp[final])}"
            )
        grids[final] = grid
    return grids


def _species_key(s: str) -> tuple[int, str]:
    return (0, f"{int(s):09d}") if s.isdigit() else (1, s)


def report_plan() -> AssemblyPlan:
    """The report's plan: 1+2->5, 3+4->6, 5+6->7, 7+2->8, laid out as :data:`REPORT_LAYOUT`."""
    return make_plan(REPORT_BASE, REPORT_BONDS, layout=REPORT_LAYOUT)


_PLAN_KEYS = {"plan", "composition", "layout"}
_PLAN_TABLE_KEYS = {"base", "bonds"}


def plan_from_dict(data: Mapping) -> AssemblyPlan:
    """Build a plan from a parsed TOML document (see the module docstring)."""
    if not isinstance(data, Mapping):
        raise PlanError("plan must be a table with 'plan.base' and 'plan.bonds'")
    unknown = set(data) - _PLAN_KEYS
    if unknown:
        raise PlanError(f"unknown plan keys {sorted(unknown)}; valid: {sorted(_PLAN_KEYS)}")
    table = data.get("plan")
    if not isinstance(table, Mapping):
        raise PlanError("missing [plan] table with 'base' and 'bonds'")
    unknown = set(table) - _PLAN_TABLE_KEYS
    if unknown:
        raise PlanError(
            f"unknown keys {sorted(unknown)} in [plan]; valid: {sorted(_PLAN_TABLE_KEYS)}"
        )
    for key in _PLAN_TABLE_KEYS:
        if key not in table:
            raise PlanError(f"[plan] needs {key!r}")
        if not isinstance(table[key], list):
            raise PlanError(f"[plan] {key!r} must be a list, got {table[key]!r}")
    composition = data.get("composition")
    if composition is not None and not isinstance(composition, Mapping):
        raise PlanError("[composition] must be a table of species -> {base: count}")
    return make_plan(table["base"], table["bonds"], composition, data.get("layout"))


PLAN_FILE_TABLES = frozenset({"composition", "layout"})
"""A plan file's tables beside ``[plan]``; an inline ``[plan]`` table nests them."""


def plan_from_table(table: Mapping) -> AssemblyPlan:
    """Build a plan from an inline ``[plan]`` table: ``base``, ``bonds`` and the plan
    file's other tables (``composition``, ``layout``) nested in it, as a scenario file
    and a run's ``summary.json`` hold it.

    Raises:
        PlanError: if the table is not one or the plan is invalid.
    """
    if not isinstance(table, Mapping):
        raise PlanError(f"plan table {table!r} is invalid; valid: a table with base and bonds")
    outer = PLAN_FILE_TABLES & set(table)
    doc: dict = {"plan": {k: v for k, v in table.items() if k not in outer}}
    doc.update({k: table[k] for k in outer})
    return plan_from_dict(doc)


def same_plan(a: AssemblyPlan, b: AssemblyPlan) -> bool:
    """Two plans with the same base species and bonds.

    Their layouts may differ: the reaction models read the bonds only (the
    layout decides the pieces' faces, which the event logs already reflect).
    """
    return (tuple(a.base_species) == tuple(b.base_species)
            and [x.equation for x in a.bonds] == [x.equation for x in b.bonds])


def load_plan(path: str | Path) -> AssemblyPlan:
    """Load and validate a plan from a TOML file.

    Raises:
        PlanError: if the file is missing, unparsable or the plan invalid.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise PlanError(f"cannot read plan file {str(path)!r}: {err.strerror}; "
                        "valid: a TOML plan file") from err
    except UnicodeDecodeError as err:
        raise PlanError(f"plan file {str(path)!r} is not UTF-8 text (byte {err.start}); "
                        "valid: a UTF-8 TOML file") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise PlanError(f"plan file {str(path)!r} is not valid TOML: {err}") from err
    return plan_from_dict(data)
