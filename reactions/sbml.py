"""Exchange networks with other reaction-network tools through SBML (python-libsbml).

**Export** (:func:`network_to_sbml`, :func:`write_sbml`) writes SBML Level 3
Version 1 core:

* one compartment ``arena`` of size 1 (counts need no volume);
* one species per network species, ``hasOnlySubstanceUnits="true"`` (its
  symbol in the math is its count), ``initialAmount`` the initial count,
  substance unit ``item``; the SBML ``name`` is the network's name, the id
  the same name where SBML allows it (ids must not start with a digit, so
  species ``1`` gets the id ``S_1``; reserved words such as ``time``, ``pi``
  or ``lambda`` get a trailing ``_``);
* one global constant parameter per reaction, ``k_<reaction id>``, holding
  the rate constant, with its unit (``item^(1-order) / s``). libsbml writes
  numbers with 15 significant digits, so each parameter also carries the
  exact value (Python's shortest round-trip form) in an annotation
  ``<exact xmlns="urn:swarm-assembly:network" value="..."/>``; the import
  uses it where it agrees with the parameter's value to 1e-13, so a round
  trip keeps every rate bit for bit (other tools ignore the annotation);
* one irreversible reaction per network reaction, integer stoichiometries,
  the reaction's label as its ``name``, and the mass-action kinetic law of
  the rate equations in molecule counts, ``k * prod_i x_i^r_i / r_i!``
  (``k_R1 * A * B``; ``k_R2 * A * A / 2`` for ``2 A -> C``), so a tool that
  integrates the SBML rate equations solves the same ODE as
  :func:`reactions.ode.solve_ode`.

**Import** (:func:`network_from_sbml`, :func:`read_sbml`) accepts mass-action
models: each kinetic law must be a product of constants (numbers,
parameters, local parameters, compartment sizes) and species symbols whose
powers equal the reactant stoichiometries, or the difference of two such
products for a reversible reaction (forward powers equal the reactants,
reverse powers the products), which becomes two reactions. The rate
constant is recovered as ``coefficient * prod_i r_i!`` (in exact rational
arithmetic, rounded once); a species with
``hasOnlySubstanceUnits="false"`` stands for its concentration, so each of
its factors also divides by its compartment's size. Amounts are read as
molecule counts whatever the substance unit, and must be whole numbers.
Rules, events, constraints, initial assignments, boundary or constant
species, sources and sinks (a reaction with no reactants or no products)
and other rate laws are refused with a one-line :class:`NetworkError`
naming the element and what is accepted. Species names come from the SBML
``name`` attributes where every species has one, distinct and made of
letters, digits and ``_``; otherwise from the ids.
"""

from __future__ import annotations

import contextlib
import keyword
import math
import os
import re
import tempfile
from fractions import Fraction
from pathlib import Path

from reactions.errors import NetworkError
from reactions.network import _NAME_RE, Reaction, ReactionNetwork, make_reaction

SBML_LEVEL = 3
SBML_VERSION = 1
COMPARTMENT_ID = "arena"
_SID_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_INTEGER_TOL = 1e-9
EXACT_NS = "urn:swarm-assembly:network"
_EXACT_TOL = 1e-13

NOTES = (
    '<body xmlns="http://www.w3.org/1999/xhtml"><p>Mass-action reaction network in molecule '
    "counts, written by swarm-assembly. Species symbols are counts (hasOnlySubstanceUnits); "
    "each kinetic law is k * prod x^r / r! over the reactants with stoichiometry r, so the "
    "stochastic propensity is k * prod C(x, r).</p></body>"
)


def _libsbml():
    try:
        import libsbml
    except ImportError as err:  # a declared dependency; reported in one line if missing
        raise NetworkError("SBML needs python-libsbml: pip install python-libsbml") from err
    return libsbml


# ---------------------------------------------------------------------- export
def _unique(base: str, used: set[str]) -> str:
    name = base
    while name in used:
        name += "_"
    used.add(name)
    return name


def _check(code: int, what: str) -> None:
    libsbml = _libsbml()
    if code != libsbml.LIBSBML_OPERATION_SUCCESS:
        raise NetworkError(
            f"SBML export: cannot set {what}: {libsbml.OperationReturnValue_toString(code)}"
        )


def _rate_unit_id(order: int) -> str:
    if order == 1:
        return "per_second"
    return "per_item_per_second" if order == 2 else f"per_item{order - 1}_per_second"


def _add_rate_unit(model, order: int) -> str:
    libsbml = _libsbml()
    uid = _rate_unit_id(order)
    if model.getUnitDefinition(uid) is not None:
        return uid
    ud = model.createUnitDefinition()
    _check(ud.setId(uid), f"unit {uid}")
    for kind, exponent in ((libsbml.UNIT_KIND_SECOND, -1), (libsbml.UNIT_KIND_ITEM, 1 - order)):
        if exponent == 0:
            continue
        unit = ud.createUnit()
        unit.setKind(kind)
        unit.setExponent(exponent)
        unit.setScale(0)
        unit.setMultiplier(1.0)
    return uid


_RESERVED_IDS = frozenset(
    # names the SBML formula syntax reads as constants or csymbols, and Python keywords
    # (tools such as GillesPy2 evaluate kinetic laws as Python expressions)
    {"time", "avogadro", "pi", "e", "exponentiale", "true", "false", "inf", "infinity", "nan",
     "notanumber", "INF", "NaN"} | set(keyword.kwlist)
)  # fmt: skip


def _species_ids(net: ReactionNetwork) -> dict[str, str]:
    used: set[str] = {COMPARTMENT_ID, *_RESERVED_IDS}
    used |= {f"R{j + 1}" for j in range(net.n_reactions)}
    used |= {f"k_R{j + 1}" for j in range(net.n_reactions)}
    return {s: _unique(s if _SID_RE.match(s) else f"S_{s}", used) for s in net.species}


def network_to_sbml(net: ReactionNetwork, model_id: str = "network") -> str:
    """The network as an SBML Level 3 Version 1 document (a string).

    Args:
        net: Any network.
        model_id: The model's id (made SBML-safe: other characters become ``_``).
    """
    libsbml = _libsbml()
    doc = libsbml.SBMLDocument(SBML_LEVEL, SBML_VERSION)
    model = doc.createModel()
    safe_id = re.sub(r"[^A-Za-z0-9_]", "_", model_id) or "network"
    _check(model.setId(safe_id if _SID_RE.match(safe_id) else f"m_{safe_id}"), "model id")
    model.setName(model_id)
    model.setNotes(NOTES)
    _check(model.setTimeUnits("second"), "time units")
    _check(model.setExtentUnits("item"), "extent units")
    _check(model.setSubstanceUnits("item"), "substance units")
    comp = model.createCompartment()
    _check(comp.setId(COMPARTMENT_ID), "compartment id")
    comp.setConstant(True)
    comp.setSize(1.0)
    comp.setSpatialDimensions(3)
    comp.setUnits("dimensionless")
    ids = _species_ids(net)
    for s, count in zip(net.species, net.initial, strict=True):
        sp = model.createSpecies()
        _check(sp.setId(ids[s]), f"species id {ids[s]!r}")
        sp.setName(s)
        sp.setCompartment(COMPARTMENT_ID)
        sp.setInitialAmount(float(count))
        sp.setSubstanceUnits("item")
        sp.setHasOnlySubstanceUnits(True)
        sp.setBoundaryCondition(False)
        sp.setConstant(False)
    for j, r in enumerate(net.reactions, start=1):
        rid, kid = f"R{j}", f"k_R{j}"
        par = model.createParameter()
        _check(par.setId(kid), f"parameter id {kid!r}")
        par.setValue(float(r.rate))
        par.setConstant(True)
        par.setUnits(_add_rate_unit(model, r.order))
        _check(par.setAnnotation(f'<exact xmlns="{EXACT_NS}" value="{float(r.rate)!r}"/>'),
               f"annotation of {kid!r}")  # fmt: skip
        rx = model.createReaction()
        _check(rx.setId(rid), f"reaction id {rid!r}")
        rx.setName(r.name)
        rx.setReversible(False)
        rx.setFast(False)
        for side, create in ((r.reactants, rx.createReactant), (r.products, rx.createProduct)):
            for s, c in side:
                ref = create()
                ref.setSpecies(ids[s])
                ref.setStoichiometry(float(c))
                ref.setConstant(True)
        factors = [kid] + [ids[s] for s, c in r.reactants for _ in range(c)]
        divisor = math.prod(math.factorial(c) for _, c in r.reactants)
        formula = " * ".join(factors) + (f" / {divisor}" if divisor > 1 else "")
        law = rx.createKineticLaw()
        math_ast = libsbml.parseL3Formula(formula)
        if math_ast is None:
            raise NetworkError(f"SBML export: cannot write the kinetic law {formula!r}")
        _check(law.setMath(math_ast), f"kinetic law of {rid}")
    return libsbml.writeSBMLToString(doc)


def write_sbml(net: ReactionNetwork, path: str | Path, model_id: str | None = None) -> Path:
    """Write the network as an SBML file, atomically (nothing half-written on error).

    Args:
        net: Any network.
        path: Output file (its folder must exist).
        model_id: The model's id (default: the file name without its suffix).

    Raises:
        NetworkError: if the folder does not exist or the file cannot be written.
    """
    path = Path(path)
    text = network_to_sbml(net, model_id or path.stem)
    write_text_atomic(path, text)
    return path


def write_text_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same folder.

    Raises:
        NetworkError: if the folder is missing or not writable (a ``ReactionsError``;
            nothing is left half-written, on a signal either).
    """
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise NetworkError(f"output folder {str(folder)!r} does not exist; valid: a file in "
                           "an existing folder")
    tmp = None
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=folder)
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(tmp, 0o666 & ~mask)  # a file's usual permissions, not mkstemp's 0600
        os.replace(tmp, path)
        tmp = None
    except OSError as err:
        raise NetworkError(f"cannot write {str(path)!r}: {err.strerror or err}; valid: a "
                           "regular file in a folder you can write in") from err
    finally:
        if tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp)


# ---------------------------------------------------------------------- import
class _NotMassAction(Exception):
    """A kinetic law that is not a mass-action monomial (caught and reported)."""


def _first_error(doc, source: str) -> None:
    libsbml = _libsbml()
    for i in range(doc.getNumErrors()):
        err = doc.getError(i)
        if err.getSeverity() >= libsbml.LIBSBML_SEV_ERROR:
            # libsbml's message is the rule's general text, then "Reference: ...", then
            # the finding in this document; keep the rule's short name and the finding
            parts = err.getMessage().split("\nReference:", 1)
            finding = parts[1].split("\n", 1)[1] if len(parts) == 2 and "\n" in parts[1] else ""
            text = " ".join(f"{err.getShortMessage()}. {finding}".split()).rstrip(". ")
            raise NetworkError(f"{source}: not valid SBML (line {err.getLine()}): {text}")


def _whole(value: float, what: str, source: str) -> int:
    if (
        not math.isfinite(value)
        or value < 0
        or abs(value - round(value)) > _INTEGER_TOL * max(1.0, abs(value))
    ):
        raise NetworkError(f"{source}: {what} is {value!r}; crn networks need whole counts >= 0")
    return round(value)


def _refuse_unsupported(model, source: str) -> None:
    for count, what in (
        (model.getNumRules(), "rules"),
        (model.getNumEvents(), "events"),
        (model.getNumConstraints(), "constraints"),
        (model.getNumInitialAssignments(), "initial assignments"),
    ):
        if count:
            raise NetworkError(
                f"{source}: the model has {count} {what}; crn reads mass-action networks "
                "(species, constant parameters, reactions) only"
            )


def _species_names(model) -> dict[str, str]:
    """SBML species id -> network species name."""
    ids = [model.getSpecies(i).getId() for i in range(model.getNumSpecies())]
    names = [model.getSpecies(i).getName() for i in range(model.getNumSpecies())]
    if all(n and _NAME_RE.match(n) for n in names) and len(set(names)) == len(names):
        return dict(zip(ids, names, strict=True))
    return {i: i for i in ids}


def _parameter_value(par) -> Fraction:
    """A parameter's value, exact where our annotation holds it (and agrees)."""
    value = par.getValue()
    ann = par.getAnnotation() if par.isSetAnnotation() else None
    for i in range(ann.getNumChildren() if ann is not None else 0):
        child = ann.getChild(i)
        if child.getURI() == EXACT_NS and child.getName() == "exact":
            try:
                exact = float(child.getAttrValue("value"))
            except ValueError:
                break
            if math.isfinite(exact) and abs(exact - value) <= _EXACT_TOL * abs(value):
                value = exact
            break
    if not math.isfinite(value):
        raise _NotMassAction(f"parameter {par.getId()!r} is {value!r}")
    return Fraction(value)


class _Symbols:
    """Values of the constant symbols a kinetic law may name, and its species."""

    def __init__(self, model, law, source: str) -> None:
        self.source = source
        self.values: dict[str, Fraction] = {}
        for i in range(model.getNumCompartments()):
            c = model.getCompartment(i)
            if c.isSetSize() and math.isfinite(c.getSize()):
                self.values[c.getId()] = Fraction(c.getSize())
        for i in range(model.getNumParameters()):
            p = model.getParameter(i)
            if p.isSetValue():
                self.values[p.getId()] = _parameter_value(p)
        for i in range(law.getNumLocalParameters()):
            p = law.getLocalParameter(i)
            self.values[p.getId()] = _parameter_value(p)
        for i in range(law.getNumParameters()):  # Level 2 local parameters
            p = law.getParameter(i)
            self.values[p.getId()] = _parameter_value(p)
        self.species: dict[str, Fraction] = {}  # id -> factor per unit power (1 / volume)
        for i in range(model.getNumSpecies()):
            sp = model.getSpecies(i)
            factor = Fraction(1)
            if not sp.getHasOnlySubstanceUnits():
                volume = self.values.get(sp.getCompartment())
                if volume is None or not volume > 0:
                    raise NetworkError(
                        f"{source}: species {sp.getId()!r} is a concentration in compartment "
                        f"{sp.getCompartment()!r}, which has no size > 0"
                    )
                factor = 1 / volume
            self.species[sp.getId()] = factor


def _number(node) -> Fraction:
    libsbml = _libsbml()
    if node.getType() == libsbml.AST_INTEGER:
        return Fraction(node.getInteger())
    if node.getType() == libsbml.AST_RATIONAL:
        return Fraction(node.getNumerator(), node.getDenominator())
    value = node.getValue()
    if not math.isfinite(value):
        raise _NotMassAction(f"number {value!r}")
    return Fraction(value)


def _monomial(node, sym: _Symbols) -> tuple[Fraction, dict[str, Fraction]]:
    """``coefficient, {species id: power}`` of a product of constants and species (exact)."""
    libsbml = _libsbml()
    t = node.getType()
    if node.isNumber():
        return _number(node), {}
    if t == libsbml.AST_NAME:
        name = node.getName()
        if name in sym.species:
            return sym.species[name], {name: Fraction(1)}
        if name in sym.values:
            return sym.values[name], {}
        raise _NotMassAction(f"symbol {name!r} has no constant value")
    if t == libsbml.AST_TIMES:
        coef, powers = Fraction(1), {}
        for i in range(node.getNumChildren()):
            c, p = _monomial(node.getChild(i), sym)
            coef *= c
            for s, e in p.items():
                powers[s] = powers.get(s, 0) + e
        return coef, powers
    if t == libsbml.AST_DIVIDE and node.getNumChildren() == 2:
        c1, p1 = _monomial(node.getChild(0), sym)
        c2, p2 = _monomial(node.getChild(1), sym)
        if c2 == 0:
            raise _NotMassAction("division by zero")
        powers = dict(p1)
        for s, e in p2.items():
            powers[s] = powers.get(s, 0) - e
        return c1 / c2, powers
    if t in (libsbml.AST_POWER, libsbml.AST_FUNCTION_POWER) and node.getNumChildren() == 2:
        base, bp = _monomial(node.getChild(0), sym)
        exp_c, exp_p = _monomial(node.getChild(1), sym)
        if exp_p or exp_c.denominator != 1 or (base == 0 and exp_c < 0):
            raise _NotMassAction("a power other than a whole constant exponent")
        return base**exp_c, {s: e * exp_c for s, e in bp.items()}
    raise _NotMassAction(f"operator {libsbml.formulaToL3String(node)!r}")


def _signed_terms(node) -> list[tuple[int, object]]:
    """Split a sum or difference into ``(sign, term)``; anything else is one term."""
    libsbml = _libsbml()
    t = node.getType()
    if t == libsbml.AST_MINUS and node.getNumChildren() == 2:
        right = [(-s, n) for s, n in _signed_terms(node.getChild(1))]
        return _signed_terms(node.getChild(0)) + right
    if t == libsbml.AST_PLUS:
        out = []
        for i in range(node.getNumChildren()):
            out += _signed_terms(node.getChild(i))
        return out
    return [(1, node)]


def _side(refs, names: dict[str, str], rid: str, source: str) -> dict[str, int]:
    side: dict[str, int] = {}
    for i in range(refs.size()):
        ref = refs.get(i)
        if ref.isSetStoichiometryMath():  # Level 2 only
            raise NetworkError(f"{source}: reaction {rid!r} has stoichiometry math; give numbers")
        if ref.getLevel() >= 3 and not ref.isSetStoichiometry():
            raise NetworkError(
                f"{source}: reaction {rid!r}: species {ref.getSpecies()!r} has no stoichiometry"
            )
        coef = ref.getStoichiometry()
        if not coef >= 1 or coef != int(coef):
            raise NetworkError(
                f"{source}: reaction {rid!r}: stoichiometry {coef!r} of species "
                f"{ref.getSpecies()!r}; crn needs whole numbers >= 1"
            )
        sid = ref.getSpecies()
        if sid not in names:
            raise NetworkError(f"{source}: reaction {rid!r} names unknown species {sid!r}")
        side[sid] = side.get(sid, 0) + int(coef)
    return side


def _rate_constant(term, side: dict[str, int], sym: _Symbols) -> float:
    """The rate constant of a mass-action term over ``side`` (reactants or products).

    Raises:
        _NotMassAction: if the term is no monomial or its species powers differ from ``side``.
    """
    coef, powers = _monomial(term, sym)
    powers = {s: e for s, e in powers.items() if e != 0}
    if powers != side:

        def text(p: dict) -> str:
            return ", ".join(f"{s}^{e}" for s, e in p.items()) or "none"

        raise _NotMassAction(f"species powers {text(powers)}, stoichiometry {text(side)}")
    return float(coef * math.prod(math.factorial(c) for c in side.values()))


def _equation(reactants: dict[str, int], products: dict[str, int], names: dict[str, str]) -> str:
    def text(side: dict[str, int]) -> str:
        return " + ".join(names[s] if c == 1 else f"{c} {names[s]}" for s, c in side.items())

    return f"{text(reactants)} -> {text(products)}"


def _reactions(model, names: dict[str, str], source: str) -> list[Reaction]:
    libsbml = _libsbml()
    out: list[Reaction] = []
    for i in range(model.getNumReactions()):
        rx = model.getReaction(i)
        rid = rx.getId()
        label = rx.getName() or rid
        reactants = _side(rx.getListOfReactants(), names, rid, source)
        products = _side(rx.getListOfProducts(), names, rid, source)
        if not reactants or not products:
            empty = "reactants" if not reactants else "products"
            raise NetworkError(
                f"{source}: reaction {rid!r} has no {empty}; crn networks have no sources or sinks"
            )
        law = rx.getKineticLaw()
        if law is None or not law.isSetMath():
            raise NetworkError(f"{source}: reaction {rid!r} has no kinetic law")
        formula = libsbml.formulaToL3String(law.getMath())
        try:
            sym = _Symbols(model, law, source)
            terms = _signed_terms(law.getMath())
            forward = [t for s, t in terms if s > 0]
            reverse = [t for s, t in terms if s < 0]
            if len(forward) != 1 or len(reverse) > 1:
                raise _NotMassAction("not one forward term and at most one reverse term")
            k_f = _rate_constant(forward[0], reactants, sym)
            k_r = _rate_constant(reverse[0], products, sym) if reverse else None
        except _NotMassAction as why:
            raise NetworkError(
                f"{source}: reaction {rid!r} has kinetic law {formula!r} ({why}); crn reads "
                "mass action, e.g. 'k * A * B', or 'kf * A * B - kr * C' for a reversible reaction"
            ) from None
        equation = _equation(reactants, products, names)
        if k_r is None:
            out.append(make_reaction(equation, k_f, label))
            continue
        out.append(make_reaction(equation, k_f, f"{label}_forward"))
        out.append(make_reaction(_equation(products, reactants, names), k_r, f"{label}_reverse"))
    return out


def network_from_sbml(text: str, source: str = "SBML") -> ReactionNetwork:
    """Build a network from an SBML document (a string) with mass-action kinetics.

    Args:
        text: The SBML document (any level and version libsbml reads).
        source: Name used in error messages (the file name).

    Raises:
        NetworkError: one line naming the invalid or unsupported element.
    """
    libsbml = _libsbml()
    doc = libsbml.readSBMLFromString(text)
    _first_error(doc, source)
    doc.setConsistencyChecks(libsbml.LIBSBML_CAT_UNITS_CONSISTENCY, False)
    doc.setConsistencyChecks(libsbml.LIBSBML_CAT_MODELING_PRACTICE, False)
    doc.checkConsistency()
    _first_error(doc, source)
    model = doc.getModel()
    if model is None:
        raise NetworkError(f"{source}: the SBML document has no <model>")
    _refuse_unsupported(model, source)
    names = _species_names(model)
    initial: dict[str, int] = {}
    for i in range(model.getNumSpecies()):
        sp = model.getSpecies(i)
        sid = sp.getId()
        if sp.getBoundaryCondition() or sp.getConstant():
            raise NetworkError(
                f"{source}: species {sid!r} is a boundary or constant species; crn networks "
                "hold only species that reactions change"
            )
        if sp.isSetInitialAmount():
            amount = sp.getInitialAmount()
        elif sp.isSetInitialConcentration():
            volume = model.getCompartment(sp.getCompartment())
            if volume is None or not volume.isSetSize():
                raise NetworkError(
                    f"{source}: species {sid!r} has an initial concentration in a compartment "
                    "without a size"
                )
            amount = sp.getInitialConcentration() * volume.getSize()
        else:
            raise NetworkError(f"{source}: species {sid!r} has no initial amount")
        initial[names[sid]] = _whole(amount, f"the initial amount of species {sid!r}", source)
    reactions = _reactions(model, names, source)
    if not reactions:
        raise NetworkError(f"{source}: the model has no reactions; give at least one")
    return ReactionNetwork(list(initial), reactions, initial)


def read_sbml(path: str | Path) -> ReactionNetwork:
    """Load a network from an SBML file (see :func:`network_from_sbml`).

    Raises:
        NetworkError: if the file is missing or unreadable, or as :func:`network_from_sbml`.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError as err:
        raise NetworkError(f"network file {str(path)!r} not found") from err
    except (OSError, UnicodeDecodeError) as err:
        raise NetworkError(f"network file {str(path)!r} cannot be read: {err}") from err
    return network_from_sbml(text, source=str(path))


def is_sbml(path: Path, head: str) -> bool:
    """Whether a network file is SBML: suffix ``.xml`` / ``.sbml`` or XML content."""
    return path.suffix.lower() in (".xml", ".sbml") or head.lstrip().startswith("<")
