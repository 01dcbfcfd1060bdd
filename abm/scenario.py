"""Scenarios: what a run simulates (populations, arena, strategy, duration, seed).

A scenario is plain, validated data; :func:`abm.run` runs any of them. The
defaults are the report's scenario: 4 robots, pieces 1, 2, 3, 4, 2 (one
puzzle's worth), the planned strategy, seed 0, 20 minutes.

Every key of the TOML layout is a keyword of :class:`Scenario` (and the other
way round): ``Scenario(puzzles=2)``, ``Scenario(plan="plan.toml")`` and
``Scenario(faults={"packet_loss": 0.1})`` all work. ``docs/scenario.md`` lists
every key with its type, default, bounds and meaning; it is generated from the
field metadata below by :func:`abm.scenario_docs.scenario_reference` (a test
fails when the two drift). Example files ship in ``abm/examples/``.

:meth:`Scenario.to_toml` writes the fully resolved scenario (every key, the
defaults included, the arena radius computed, the plan inlined): every run
folder holds it as ``scenario.toml``, and ``swarm-assembly run --config
scenario.toml`` repeats the run byte for byte.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import tomllib
from collections.abc import Mapping
from dataclasses import InitVar, dataclass, field
from pathlib import Path
from types import MappingProxyType

from abm.controllers.deviations import DEVIATIONS, ControllerOptions
from abm.controllers.registry import STRATEGY_NAMES
from abm.controllers.states import CONTROL_STEP_S, PUT_DOWN_TIMEOUT_S
from abm.controllers.stochastic import DEFAULT_BOND_PROB, DEFAULT_DETACH_RATE
from abm.errors import ScenarioError
from physics.puzzle import Puzzle, PuzzleError
from reactions.errors import PlanError
from reactions.plan import AssemblyPlan, load_plan, plan_from_table, report_plan

STRATEGIES = STRATEGY_NAMES
"""Names of the assembly strategies (scenario key ``strategy``)."""


MAX_ROBOTS = 10_000
"""Most robots a run may have: the largest population of ``bench abm`` (a run of
that size runs slower than real time and shows its progress bar)."""
MAX_PIECES = 12_500
"""Most pieces (all types together) a run may have: 1.25 pieces per robot at
:data:`MAX_ROBOTS`, the benchmarks' density."""
MAX_DURATION_S = 1e6
"""Longest simulated time, s (11.6 days): far beyond any experiment, and
representable in whole milliseconds."""

NUMERIC_BOUNDS: dict[str, tuple[float, float, str]] = {
    "robots": (1, MAX_ROBOTS, "int"),
    "puzzles": (0, MAX_PIECES, "int"),
    "pieces": (0, MAX_PIECES, "int"),
    "arena_radius": (0.05, 50.0, "float"),
    "duration_s": (CONTROL_STEP_S, MAX_DURATION_S, "float"),
    "seed": (0, 2**63 - 1, "int"),
    "sample_interval_s": (0.001, MAX_DURATION_S, "float"),
    "bond_prob": (0.0, 1.0, "float"),
    "detach_rate": (0.0, 1e6, "float"),
    "put_down_timeout_s": (0.0, MAX_DURATION_S, "float"),
    "faults.packet_loss": (0.0, 1.0, "float"),
    "faults.direction_noise": (0.0, 100.0, "float"),
    "faults.magnet_failure_rate": (0.0, 1e6, "float"),
    "faults.breakdown_rate": (0.0, 1e6, "float"),
}
"""Closed range ``(low, high, type)`` of every numeric scenario key (faults as
``faults.<key>``; ``pieces`` is each type's count). ``int`` keys take integers
only; ``float`` keys take any finite number. The command line's flags and
``docs/scenario.md`` use the same table."""


def check_number(key: str, value, name: str | None = None):
    """Check ``value`` against :data:`NUMERIC_BOUNDS` for ``key``; return it.

    Args:
        key: A key of :data:`NUMERIC_BOUNDS`.
        value: The value to check.
        name: How to name the value in the message (default: ``key``).

    Raises:
        ScenarioError: naming the value and its valid range.
    """
    low, high, kind = NUMERIC_BOUNDS[key]
    name = name or key
    if kind == "int":
        ok = isinstance(value, numbers.Integral) and not isinstance(value, bool)
        valid = f"an integer in [{low}, {high}]"
    else:
        ok = _is_number(value) and math.isfinite(value)
        valid = f"a finite number in [{low:g}, {high:g}]"
    if not ok or not low <= value <= high:
        raise ScenarioError(f"{name}={value!r} is invalid; valid: {valid}")
    return value


EXAMPLES_DIR = Path(__file__).resolve().parent / "examples"
"""Example scenario files shipped with the package (``abm/examples/*.toml``)."""


def _key(default=dataclasses.MISSING, *, toml: str, doc: str, bounds: str = "", **kw):
    """A dataclass field with the metadata ``docs/scenario.md`` is generated from."""
    meta = {"toml": toml, "doc": doc, "bounds": bounds}
    if default is dataclasses.MISSING:
        return field(metadata=meta, **kw)
    return field(default=default, metadata=meta, **kw)


@dataclass(frozen=True)
class Faults:
    """Fault injection, all off by default (``abm/mechanisms/faults.py``).

    Attributes:
        packet_loss: Probability that a radio packet is lost (per receiver).
        direction_noise: Std of Gaussian noise on emitter-direction components.
        ir_noise: Draw IR noise from the response table's third column.
        magnet_failure_rate: Rate (1/s) at which each magnet lock releases spontaneously.
        breakdown_rate: Rate (1/s) at which each robot breaks down for good.
    """

    packet_loss: float = _key(
        0.0,
        toml="float",
        bounds="probability",
        doc="Probability that a radio packet is lost, drawn per packet and receiver.",
    )
    direction_noise: float = _key(
        0.0,
        toml="float",
        bounds="",
        doc="Standard deviation of the Gaussian noise added to each component of the "
        "emitter direction a receiver reports.",
    )
    ir_noise: bool = _key(
        False,
        toml="boolean",
        doc="Draw IR sensor noise from the third column of the Khepera III response table.",
    )
    magnet_failure_rate: float = _key(
        0.0,
        toml="float",
        bounds="1/s",
        doc="Rate (1/s) at which each magnet lock (bar or the side link of an unfinished "
        "assembly) releases spontaneously.",
    )
    breakdown_rate: float = _key(
        0.0,
        toml="float",
        bounds="1/s",
        doc="Rate (1/s) at which each robot breaks down for good, dropping its load.",
    )

    def __post_init__(self) -> None:
        for name in ("packet_loss", "direction_noise", "magnet_failure_rate", "breakdown_rate"):
            check_number(f"faults.{name}", getattr(self, name))
        if not isinstance(self.ir_noise, bool):
            raise ScenarioError(f"faults.ir_noise={self.ir_noise!r} is invalid; valid: true/false")

    @classmethod
    def from_dict(cls, data) -> Faults:
        """Faults from a ``[faults]`` table (a :class:`Faults` passes through).

        Raises:
            ScenarioError: not a table, or unknown keys.
        """
        if isinstance(data, Faults):
            return data
        if not isinstance(data, Mapping):
            raise ScenarioError(f"faults={data!r} is invalid; valid: a [faults] table")
        bad = set(data) - FAULT_KEYS
        if bad:
            raise ScenarioError(f"unknown [faults] keys {sorted(bad)}; valid: {sorted(FAULT_KEYS)}")
        return cls(**data)

    def to_dict(self) -> dict:
        """Every key, as the ``[faults]`` table."""
        return dataclasses.asdict(self)


FAULT_KEYS = frozenset(f.name for f in dataclasses.fields(Faults))
"""Every key of the ``[faults]`` table."""

PUZZLES_KEY = {
    "toml": "integer",
    "bounds": "",
    "doc": "Shorthand for `pieces`: K puzzles' worth of base pieces (K of each final "
    "product). Give `puzzles` or a `[pieces]` table, not both.",
}
"""Metadata of the ``puzzles`` key (an init-only keyword, not a stored field)."""


@dataclass(frozen=True)
class Scenario:
    """One run's settings, validated on construction.

    Every key of the TOML layout is a keyword; ``docs/scenario.md`` documents
    them all (generated from the field metadata). ``puzzles=K`` is an
    init-only keyword: K puzzles' worth of pieces.

    Attributes:
        robots: Number of robots (>= 1).
        pieces: Base piece type -> count (every base type of the plan, zeros included).
        arena_radius: Hexagon circumradius in metres; ``None`` scales the
            physics default with the population (:meth:`resolved_arena_radius`).
        strategy: One of :data:`STRATEGIES`.
        duration_s: Simulated seconds at most; the run ends earlier once
            every possible final assembly is complete.
        seed: Seed of the run's generator.
        sample_interval_s: Sampling interval of ``species.csv``.
        plan: The assembly plan (given as a plan, a TOML path or an inline table).
        faults: Fault injection settings (a :class:`Faults` or a table).
        bond_prob: Stochastic strategy: bond probability, one or per bond.
        detach_rate: Stochastic strategy: detachment rate (1/s), one or per bond.
        release_final: Stochastic strategy: completed assemblies leave circulation.
        stall_escape: Not in the report: a robot stalled, or making no
            progress, in a wander state backs up and spins; on by default.
        put_down_timeout_s: Not in the report: a robot in SEARCH_FOR_ROBOT
            with no compatible partner for this long puts its base piece
            down; 0 is off.
        literal: The report's text only: every departure off.
        deviations_off: Names of departures to turn off
            (``abm.controllers.deviations.DEVIATIONS``).
    """

    robots: int = _key(4, toml="integer", bounds="", doc="Number of robots.")
    pieces: Mapping[str, int] | None = _key(
        None,
        toml="table of piece type -> integer",
        bounds=f"each count; at most {MAX_PIECES} pieces in all; types of the plan's base species",
        doc="How many pieces of each base type. Types left out get 0. Default: one "
        "puzzle's worth of the plan (the report's: 1 of `1`, 2 of `2`, 1 of `3`, 1 of `4`).",
    )
    arena_radius: float | None = _key(
        None,
        toml="float",
        bounds="metres",
        doc="Circumradius of the hexagonal arena in metres. Default: 0.9 m for the report's "
        "4 robots and 5 pieces, scaled so that the floor area grows with the bodies' "
        "footprint, never below 0.5 m. `scenario.toml` records the value used.",
    )
    strategy: str = _key(
        "planned",
        toml="string",
        bounds="`planned` or `stochastic`",
        doc="`planned`: the report's robots follow the assembly plan. `stochastic`: "
        "carried assemblies bond by chance when they touch (`docs/stochastic.md`).",
    )
    duration_s: float = _key(
        1200.0,
        toml="float",
        bounds="seconds",
        doc="Simulated time at most (rounded down to whole 32 ms control steps). The run "
        "ends earlier once every possible final assembly is complete and released.",
    )
    seed: int = _key(0, toml="integer", bounds="", doc="Seed of the run; same seed, same files.")
    sample_interval_s: float = _key(
        1.0,
        toml="float",
        bounds="seconds",
        doc="Interval between the species counts of `species.csv`.",
    )
    plan: AssemblyPlan | str | Path | Mapping | None = _key(
        None,
        toml="string (path) or table",
        bounds="a valid assembly plan",
        doc="The assembly plan: a path to a plan TOML file (relative to the scenario "
        "file), or an inline `[plan]` table with `base`, `bonds` (and optionally "
        "`composition`, `layout`). Default: the report's plan 1+2->5, 3+4->6, 5+6->7, 7+2->8 "
        "(`docs/puzzle.md`).",
        repr=False,
    )
    faults: Faults | Mapping | None = _key(
        None,
        toml="table",
        bounds="see [faults] below",
        doc="Fault injection, all off by default (`[faults]` below).",
    )
    bond_prob: float | Mapping[str, float] = _key(
        DEFAULT_BOND_PROB,
        toml="float or table of bond -> float",
        bounds="each value",
        doc="Stochastic strategy: probability that a bond holds when two matching carried "
        "assemblies touch; one number for every bond or a table keyed by bond name "
        '(`"1+2->5"`). Unused by the planned strategy.',
    )
    detach_rate: float | Mapping[str, float] = _key(
        DEFAULT_DETACH_RATE,
        toml="float or table of bond -> float",
        bounds="1/s, each value",
        doc="Stochastic strategy: rate at which an assembly breaks back into its two parts; "
        "one number or a table keyed by bond name. Unused by the planned strategy.",
    )
    release_final: bool = _key(
        True,
        toml="boolean",
        doc="Stochastic strategy: completed assemblies are released and leave "
        "circulation (they never break and are never picked up again).",
    )
    stall_escape: bool = _key(
        True,
        toml="boolean",
        doc="Not in the report: a robot stalled, or getting nowhere, in a wander state "
        "backs up and spins (contact and progress sensing, `docs/controllers.md`).",
    )
    put_down_timeout_s: float = _key(
        PUT_DOWN_TIMEOUT_S,
        toml="float",
        bounds="seconds; 0 is off",
        doc="Not in the report: a planned robot in SEARCH_FOR_ROBOT that has found no "
        "compatible partner for this long puts its base piece down and searches again "
        "(assemblies are kept; `docs/controllers.md`).",
    )
    literal: bool = _key(
        False,
        toml="boolean",
        doc="The report's text only: every departure of `docs/controllers.md` off "
        "(approach steering, pairing handshake and clearance, spin reversal, stall "
        "escape, put-down), whatever the other keys say.",
    )
    deviations_off: tuple[str, ...] = _key(
        (),
        toml="array of strings",
        bounds="names: " + ", ".join(DEVIATIONS),
        doc="Departures from the report to turn off one by one (`docs/controllers.md`).",
    )
    puzzles: InitVar[int | None] = None

    def __post_init__(self, puzzles: int | None) -> None:
        set_ = object.__setattr__
        set_(self, "plan", resolve_plan(self.plan, Path.cwd()))
        plan = self.plan
        check_number("robots", self.robots)
        if puzzles is not None:
            if self.pieces is not None:
                raise ScenarioError("give either 'puzzles' or a [pieces] table, not both")
            check_number("puzzles", puzzles)
            pieces = plan.puzzles_worth(int(puzzles))
        else:
            pieces = plan.puzzles_worth(1) if self.pieces is None else self.pieces
        if not isinstance(pieces, Mapping):
            raise ScenarioError(
                f"pieces={pieces!r} is invalid; valid: a table of piece type -> count"
            )
        clean = {}
        for t, n in pieces.items():
            if str(t) not in plan.base_species:
                raise ScenarioError(
                    f"piece type {t!r} is unknown; valid: {list(plan.base_species)}"
                )
            check_number("pieces", n, f"pieces[{t!r}]")
            clean[str(t)] = int(n)
        full = {b: clean.get(b, 0) for b in plan.base_species}
        if sum(full.values()) > MAX_PIECES:
            raise ScenarioError(
                f"{sum(full.values())} pieces in all is invalid; valid: at most {MAX_PIECES}"
            )
        set_(self, "pieces", MappingProxyType(full))
        if self.arena_radius is not None:
            check_number("arena_radius", self.arena_radius)
        if self.strategy not in STRATEGIES:
            raise ScenarioError(
                f"strategy={self.strategy!r} is unknown; valid: {', '.join(STRATEGIES)}"
            )
        for name in ("duration_s", "sample_interval_s"):
            check_number(name, getattr(self, name))
        if round(self.sample_interval_s * 1000) < 1:
            raise ScenarioError(
                f"sample_interval_s={self.sample_interval_s!r} is invalid; valid: >= 0.001 s"
            )
        check_number("seed", self.seed)
        set_(self, "faults", Faults() if self.faults is None else Faults.from_dict(self.faults))
        for name in ("bond_prob", "detach_rate"):
            v = getattr(self, name)
            if isinstance(v, Mapping):
                for bond, x in v.items():
                    check_number(name, x, f"{name}[{bond!r}]")
                set_(self, name, MappingProxyType({str(k): x for k, x in v.items()}))
            else:
                check_number(name, v)
        for name in ("release_final", "stall_escape", "literal"):
            if not isinstance(getattr(self, name), bool):
                raise ScenarioError(f"{name}={getattr(self, name)!r} is invalid; valid: true/false")
        check_number("put_down_timeout_s", self.put_down_timeout_s)
        off = self.deviations_off
        if isinstance(off, str) or not isinstance(off, list | tuple):
            raise ScenarioError(
                f"deviations_off={off!r} is invalid; valid: a list of names from {list(DEVIATIONS)}"
            )
        bad = [n for n in off if n not in DEVIATIONS]
        if bad:
            raise ScenarioError(
                f"deviations_off has unknown names {bad}; valid: {list(DEVIATIONS)}"
            )
        set_(self, "deviations_off", tuple(off))
        try:
            puzzle = _puzzle_of(self.plan)
        except PuzzleError as err:
            raise ScenarioError(f"plan cannot be assembled by robots: {err}") from err
        object.__setattr__(self, "_puzzle", puzzle)
        from abm.mechanisms.collision_bonding import strategy_params

        strategy_params(self)  # validates the stochastic parameters (ScenarioError)
        missing = [t for t in self.plan.base_species if self.pieces[t] == 0]
        if self.n_pieces and self.possible == 0:
            raise ScenarioError(
                f"pieces {dict(self.pieces)} make no final product: no pieces of {missing}; "
                f"valid: at least {dict(self.plan.puzzles_worth(1))} (one puzzle's worth)"
            )
        if self.strategy == "planned" and self.robots < 2 and self.possible > 0:
            raise ScenarioError(
                f"robots={self.robots} can only deadlock with the planned strategy: every bond "
                f"needs two robots to pair; valid: robots >= 2"
            )

    @property
    def controller_options(self) -> ControllerOptions:
        """The robot controllers' departures from the report, from the keys above."""
        return ControllerOptions.build(
            literal=self.literal,
            stall_escape=self.stall_escape,
            put_down_timeout_s=self.put_down_timeout_s,
            off=self.deviations_off,
        )

    @property
    def puzzle(self) -> Puzzle:
        """The puzzle (plan and geometry) the robots assemble."""
        return self._puzzle

    @property
    def n_pieces(self) -> int:
        """Total number of pieces."""
        return sum(self.pieces.values())

    @property
    def piece_types(self) -> list[str]:
        """One type per piece, in placement order (base order, then count)."""
        return [t for t in self.plan.base_species for _ in range(self.pieces[t])]

    @property
    def possible(self) -> int:
        """Number of final assemblies the pieces allow."""
        return self.plan.max_products(self.pieces)

    @property
    def duration_ms(self) -> int:
        """Duration in whole control steps' milliseconds (rounded down to 32 ms)."""
        return max(32, round(self.duration_s * 1000) // 32 * 32)

    @property
    def sample_interval_ms(self) -> int:
        """Sampling interval in integer milliseconds."""
        return round(self.sample_interval_s * 1000)

    def resolved_arena_radius(self) -> float:
        """The arena circumradius the run uses (metres): the given one or the scaled default."""
        if self.arena_radius is not None:
            return float(self.arena_radius)
        from physics.arena import HexArena

        return HexArena.for_population(self.robots, self.n_pieces).circumradius

    def replace(self, **changes) -> Scenario:
        """A copy with some fields changed (validated again); ``puzzles=K`` replaces the pieces."""
        if changes.get("puzzles") is not None and "pieces" not in changes:
            changes["pieces"] = None
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        """The fully resolved scenario as plain data: every key, in field order.

        The arena radius is the one the run uses and the plan is inlined as
        a table, so ``Scenario.from_dict(s.to_dict()) == s`` up to the arena
        radius, which the copy fixes. This is ``scenario.toml``'s content and
        ``summary.json``'s ``scenario`` entry.
        """
        return {
            "robots": self.robots,
            "pieces": dict(self.pieces),
            "arena_radius": self.resolved_arena_radius(),
            "strategy": self.strategy,
            "duration_s": float(self.duration_s),
            "seed": self.seed,
            "sample_interval_s": float(self.sample_interval_s),
            "plan": plan_table(self.plan),
            "faults": self.faults.to_dict(),
            "bond_prob": _plain(self.bond_prob),
            "detach_rate": _plain(self.detach_rate),
            "release_final": self.release_final,
            "stall_escape": self.stall_escape,
            "put_down_timeout_s": float(self.put_down_timeout_s),
            "literal": self.literal,
            "deviations_off": list(self.deviations_off),
        }

    def to_toml(self) -> str:
        """The fully resolved scenario as TOML text (``scenario.toml``), via tomli-w."""
        import tomli_w

        head = (
            "# The fully resolved scenario of a swarm-assembly run (every key, defaults\n"
            "# included). `swarm-assembly run --config scenario.toml --out DIR` repeats the run.\n"
        )
        return head + tomli_w.dumps(self.to_dict())

    @classmethod
    def from_toml(cls, path: str | Path | None = None, **overrides) -> Scenario:
        """Load a scenario from TOML (or the defaults when ``path`` is None).

        Overrides (the command line's options) replace file values; ``None``
        values are ignored. ``puzzles=K`` replaces the file's pieces (and its
        ``puzzles``), a ``pieces`` override its ``puzzles``.

        Args:
            path: TOML file, or ``None``.
            **overrides: Any top-level key of the TOML layout.

        Raises:
            ScenarioError: unreadable file, bad TOML, unknown keys, bad values.
        """
        data: dict = {}
        base = Path.cwd()
        if path is not None:
            path = Path(path)
            try:
                text = path.read_text(encoding="utf-8")
            except OSError as err:
                raise ScenarioError(
                    f"cannot read config file {str(path)!r}: {err.strerror}; "
                    "valid: an existing TOML file"
                ) from err
            except UnicodeDecodeError as err:
                raise ScenarioError(
                    f"config file {str(path)!r} is not UTF-8 text (byte {err.start}); "
                    "valid: a UTF-8 TOML file"
                ) from None
            try:
                data = tomllib.loads(text)
            except tomllib.TOMLDecodeError as err:
                raise ScenarioError(f"config file {str(path)!r} is not valid TOML: {err}") from err
            base = path.parent
        given = {k: v for k, v in overrides.items() if v is not None}
        if "puzzles" in given:
            data.pop("pieces", None)
        if "pieces" in given:
            data.pop("puzzles", None)
        data.update(given)
        return cls.from_dict(data, base_dir=base)

    @classmethod
    def from_dict(cls, data: Mapping, *, base_dir: Path | None = None) -> Scenario:
        """Build a scenario from a parsed TOML document (see ``docs/scenario.md``).

        Args:
            data: Keys of the TOML layout.
            base_dir: Folder that a relative plan path is resolved against
                (default: the working directory).

        Raises:
            ScenarioError: on unknown keys or bad values.
        """
        unknown = set(data) - SCENARIO_KEYS
        if unknown:
            raise ScenarioError(
                f"unknown scenario keys {sorted(unknown)}; valid: {sorted(SCENARIO_KEYS)}"
            )
        kw = dict(data)
        if "plan" in kw:
            kw["plan"] = resolve_plan(kw["plan"], base_dir or Path.cwd())
        return cls(**kw)


SCENARIO_FIELDS = tuple(f.name for f in dataclasses.fields(Scenario))
"""The stored fields of :class:`Scenario`, in order (the keys of ``scenario.toml``)."""
SCENARIO_KEYS = frozenset({*SCENARIO_FIELDS, "puzzles"})
"""Every top-level key of the TOML layout."""


def plan_table(plan: AssemblyPlan) -> dict:
    """The plan as the scenario's inline ``[plan]`` table (``base``, ``bonds``, and the
    plan file's other tables, e.g. ``layout``, nested)."""
    doc = plan.to_dict()
    table = dict(doc["plan"])
    table.update({k: v for k, v in doc.items() if k != "plan"})
    return table


_PUZZLES: dict[int, tuple[AssemblyPlan, Puzzle]] = {}


def _puzzle_of(plan: AssemblyPlan) -> Puzzle:
    """The plan's puzzle, derived once per plan object (scenarios are built often)."""
    hit = _PUZZLES.get(id(plan))
    if hit is not None and hit[0] is plan:
        return hit[1]
    puzzle = Puzzle(plan)
    if len(_PUZZLES) > 64:
        _PUZZLES.clear()
    _PUZZLES[id(plan)] = (plan, puzzle)
    return puzzle


def resolve_plan(value, base_dir: Path) -> AssemblyPlan:
    """A plan from a plan, ``None`` (the report's), a TOML path or an inline table."""
    if value is None:
        return report_plan()
    if isinstance(value, AssemblyPlan):
        return value
    if isinstance(value, Mapping):
        try:
            return plan_from_table(value)
        except PlanError as err:
            raise ScenarioError(f"inline [plan] table: {err}") from err
    if not isinstance(value, str | Path):
        raise ScenarioError(
            f"plan={value!r} is invalid; valid: a path to a plan TOML file or a [plan] table"
        )
    p = Path(value)
    if not p.is_absolute():
        p = base_dir / p
    try:
        return load_plan(p)
    except PlanError as err:
        raise ScenarioError(f"plan {str(p)!r}: {err}") from err


def example_scenarios() -> dict[str, Path]:
    """The example scenario files shipped in ``abm/examples/``, by name."""
    return {p.stem: p for p in sorted(EXAMPLES_DIR.glob("*.toml"))}


def _plain(v):
    return dict(v) if isinstance(v, Mapping) else float(v)


def _is_number(v) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, bool)
