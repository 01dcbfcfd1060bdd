"""Scenarios: what a run simulates (populations, arena, strategy, duration, seed).

A scenario is plain, validated data; :func:`abm.engine.simulation.run_scenario` runs
any of them. The defaults are the report's scenario: 4 robots, pieces
1, 2, 3, 4, 2 (one puzzle's worth), the planned strategy, seed 0, 20 minutes.

TOML layout (every key optional; unknown keys are an error)::

    robots = 4
    puzzles = 1                 # K puzzles' worth; or a [pieces] table, not both
    arena_radius = 0.9          # metres; omit for the physics default / scaling
    strategy = "planned"        # or "stochastic"
    duration_s = 1200.0
    seed = 0
    sample_interval_s = 1.0
    plan = "plan.toml"          # path relative to this file; default: the report's
    bond_prob = 0.5             # stochastic strategy only: one number or a table per bond
    detach_rate = 3.125e-4      # stochastic: detachment rate (1/s), one or per bond
    release_final = true        # stochastic: completed assemblies leave circulation
    stall_escape = true         # not in the report: wander robots escape stalls
    put_down_timeout_s = 120.0  # not in the report: put a base piece down (0 = off)
    literal = false             # the report's text only: every departure off
    deviations_off = []         # departures to turn off by name (docs/controllers.md)

    [pieces]
    "1" = 1
    "2" = 2

    [faults]
    packet_loss = 0.0
    direction_noise = 0.0
    ir_noise = false
    magnet_failure_rate = 0.0   # 1/s per magnet lock (abm/mechanisms/faults.py)
    breakdown_rate = 0.0        # 1/s per robot
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

from abm.controllers.deviations import DEVIATIONS, ControllerOptions
from abm.controllers.registry import STRATEGY_NAMES
from abm.controllers.states import PUT_DOWN_TIMEOUT_S
from abm.errors import ScenarioError
from physics.puzzle import Puzzle, PuzzleError
from reactions.errors import PlanError
from reactions.plan import AssemblyPlan, load_plan, report_plan

STRATEGIES = STRATEGY_NAMES
_REPORT_PIECES = {"1": 1, "2": 2, "3": 1, "4": 1}

MAX_ROBOTS = 256
"""Most robots a run may have: beyond, set-up alone takes minutes of silence."""
MAX_PIECES = 1024
"""Most pieces (all types together) a run may have."""
MAX_DURATION_S = 1e6
"""Longest simulated time, s (11.6 days): far beyond any experiment, and
representable in whole milliseconds."""

NUMERIC_BOUNDS: dict[str, tuple[float, float, str]] = {
    "robots": (1, MAX_ROBOTS, "int"),
    "puzzles": (0, MAX_PIECES, "int"),
    "pieces": (0, MAX_PIECES, "int"),
    "arena_radius": (0.05, 50.0, "float"),
    "duration_s": (0.032, MAX_DURATION_S, "float"),
    "seed": (0, 2**63 - 1, "int"),
    "sample_interval_s": (0.001, MAX_DURATION_S, "float"),
    "bond_prob": (0.0, 1.0, "float"),
    "detach_rate": (0.0, 1e6, "float"),
    "faults.packet_loss": (0.0, 1.0, "float"),
    "faults.direction_noise": (0.0, 100.0, "float"),
    "faults.magnet_failure_rate": (0.0, 1e6, "float"),
    "faults.breakdown_rate": (0.0, 1e6, "float"),
}
"""Closed range ``(low, high, type)`` of every numeric scenario key (faults as
``faults.<key>``; ``pieces`` is each type's count). ``int`` keys take integers
only; ``float`` keys take any finite number. The command line's flags use the
same table."""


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


@dataclass(frozen=True)
class Faults:
    """Fault injection (issue 5), all off by default.

    Attributes:
        packet_loss: Probability that a radio packet is lost (per receiver).
        direction_noise: Std of Gaussian noise on emitter-direction components.
        ir_noise: Draw IR noise from the response table's third column.
        magnet_failure_rate: Rate (1/s) at which each magnet lock releases
            spontaneously (see ``abm/mechanisms/faults.py``).
        breakdown_rate: Rate (1/s) at which each robot breaks down for good.
    """

    packet_loss: float = 0.0
    direction_noise: float = 0.0
    ir_noise: bool = False
    magnet_failure_rate: float = 0.0
    breakdown_rate: float = 0.0

    def __post_init__(self) -> None:
        for name in ("packet_loss", "direction_noise", "magnet_failure_rate", "breakdown_rate"):
            check_number(f"faults.{name}", getattr(self, name))
        if not isinstance(self.ir_noise, bool):
            raise ScenarioError(f"faults.ir_noise={self.ir_noise!r} is invalid; valid: true/false")


@dataclass(frozen=True)
class Scenario:
    """One run's settings, validated on construction.

    Attributes:
        robots: Number of robots (>= 1).
        pieces: Base piece type -> count.
        arena_radius: Hexagon circumradius in metres; ``None`` picks the
            physics default (or its population scaling).
        strategy: ``"planned"`` (the report's) or ``"stochastic"``.
        duration_s: Simulated seconds at most; the run ends earlier once
            every possible final assembly is complete.
        seed: Seed of the run's generator.
        sample_interval_s: Sampling interval of ``species.csv``.
        plan: The assembly plan.
        faults: Fault injection settings.
        bond_prob: Stochastic strategy: bond probability, one for every
            reaction or a table per bond name (``abm/mechanisms/collision_bonding.py``).
        detach_rate: Stochastic strategy: detachment rate (1/s), one or per bond.
        release_final: Stochastic strategy: completed assemblies are released
            and leave circulation.
        stall_escape: Not in the report: a robot stalled, or making no
            progress, in a wander state backs up and spins
            (``docs/controllers.md``); on by default.
        put_down_timeout_s: Not in the report: a robot in SEARCH_FOR_ROBOT
            with no compatible partner for this many simulated seconds puts
            its base piece down and searches again; 0 is off.
        literal: The report's text only: every departure of
            ``docs/controllers.md`` off, whatever the other keys say.
        deviations_off: Names of departures to turn off
            (``abm.controllers.deviations.DEVIATIONS``).
    """

    robots: int = 4
    pieces: Mapping[str, int] = field(default_factory=lambda: dict(_REPORT_PIECES))
    arena_radius: float | None = None
    strategy: str = "planned"
    duration_s: float = 1200.0
    seed: int = 0
    sample_interval_s: float = 1.0
    plan: AssemblyPlan = field(default_factory=report_plan, repr=False)
    faults: Faults = field(default_factory=Faults)
    bond_prob: float | Mapping[str, float] | None = None
    detach_rate: float | Mapping[str, float] | None = None
    release_final: bool = True
    stall_escape: bool = True
    put_down_timeout_s: float = PUT_DOWN_TIMEOUT_S
    literal: bool = False
    deviations_off: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not isinstance(self.plan, AssemblyPlan):
            raise ScenarioError(f"plan={self.plan!r} is invalid; valid: an AssemblyPlan")
        check_number("robots", self.robots)
        if not isinstance(self.pieces, Mapping):
            raise ScenarioError(
                f"pieces={self.pieces!r} is invalid; valid: a table of piece type -> count"
            )
        clean = {}
        for t, n in self.pieces.items():
            if str(t) not in self.plan.base_species:
                raise ScenarioError(
                    f"piece type {t!r} is unknown; valid: {list(self.plan.base_species)}"
                )
            check_number("pieces", n, f"pieces[{t!r}]")
            clean[str(t)] = int(n)
        full = {b: clean.get(b, 0) for b in self.plan.base_species}
        if sum(full.values()) > MAX_PIECES:
            raise ScenarioError(
                f"{sum(full.values())} pieces in all is invalid; valid: at most {MAX_PIECES}"
            )
        object.__setattr__(self, "pieces", MappingProxyType(full))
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
        if not isinstance(self.faults, Faults):
            raise ScenarioError(f"faults={self.faults!r} is invalid; valid: a Faults table")
        for name in ("bond_prob", "detach_rate"):
            value = getattr(self, name)
            if isinstance(value, Mapping):
                for bond, v in value.items():
                    check_number(name, v, f"{name}[{bond!r}]")
            elif value is not None:
                check_number(name, value)
        if not isinstance(self.release_final, bool):
            raise ScenarioError(
                f"release_final={self.release_final!r} is invalid; valid: true/false"
            )
        for name in ("stall_escape", "literal"):
            if not isinstance(getattr(self, name), bool):
                raise ScenarioError(f"{name}={getattr(self, name)!r} is invalid; valid: true/false")
        t = self.put_down_timeout_s
        if not _is_number(t) or not 0 <= t < math.inf:
            raise ScenarioError(
                f"put_down_timeout_s={t!r} is invalid; valid: a number of seconds >= 0 (0 = off)"
            )
        off = self.deviations_off
        if isinstance(off, str) or not all(isinstance(n, str) for n in off):
            raise ScenarioError(
                f"deviations_off={off!r} is invalid; valid: a list of names from {list(DEVIATIONS)}"
            )
        bad = [n for n in off if n not in DEVIATIONS]
        if bad:
            raise ScenarioError(
                f"deviations_off has unknown names {bad}; valid: {list(DEVIATIONS)}"
            )
        object.__setattr__(self, "deviations_off", tuple(off))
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
    def puzzle(self) -> Puzzle:
        """The puzzle (plan and geometry) the robots assemble."""
        return self._puzzle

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

    def replace(self, **changes) -> Scenario:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        """Plain description for summaries (plan as its bonds)."""
        return {
            "robots": self.robots,
            "pieces": dict(self.pieces),
            "arena_radius": self.arena_radius,
            "strategy": self.strategy,
            "duration_s": self.duration_s,
            "seed": self.seed,
            "sample_interval_s": self.sample_interval_s,
            "plan": [b.name for b in self.plan.bonds],
            "faults": dataclasses.asdict(self.faults),
            "bond_prob": _plain(self.bond_prob),
            "detach_rate": _plain(self.detach_rate),
            "release_final": self.release_final,
            "stall_escape": self.stall_escape,
            "put_down_timeout_s": self.put_down_timeout_s,
            "literal": self.literal,
            "deviations_off": list(self.deviations_off),
        }

    @classmethod
    def from_toml(cls, path: str | Path | None = None, **overrides) -> Scenario:
        """Load a scenario from TOML (or the defaults when ``path`` is None).

        Overrides (the command line's options) replace file values; ``None``
        values are ignored. ``puzzles=K`` sets K puzzles' worth of pieces.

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
        data.update({k: v for k, v in overrides.items() if v is not None})
        return cls.from_dict(data, base_dir=base)

    @classmethod
    def from_dict(cls, data: Mapping, *, base_dir: Path | None = None) -> Scenario:
        """Build a scenario from a parsed TOML document (see the module docstring).

        Args:
            data: Keys of the TOML layout.
            base_dir: Folder that relative plan paths are resolved against.

        Raises:
            ScenarioError: on unknown keys or bad values.
        """
        unknown = set(data) - _KEYS
        if unknown:
            raise ScenarioError(f"unknown scenario keys {sorted(unknown)}; valid: {sorted(_KEYS)}")
        kw = {k: data[k] for k in _SIMPLE if k in data}
        if "deviations_off" in data:
            off = data["deviations_off"]
            if isinstance(off, str) or not isinstance(off, list | tuple):
                raise ScenarioError(
                    f"deviations_off={off!r} is invalid; valid: a list of names from "
                    f"{list(DEVIATIONS)}"
                )
            kw["deviations_off"] = tuple(off)
        plan = report_plan()
        if "plan" in data:
            plan = _load_plan(data["plan"], base_dir or Path.cwd())
        kw["plan"] = plan
        if "puzzles" in data and "pieces" in data:
            raise ScenarioError("give either 'puzzles' or a [pieces] table, not both")
        if "puzzles" in data:
            check_number("puzzles", data["puzzles"])
            kw["pieces"] = plan.puzzles_worth(int(data["puzzles"]))
        elif "pieces" in data:
            kw["pieces"] = data["pieces"]
        if "faults" in data:
            f = data["faults"]
            if not isinstance(f, Mapping):
                raise ScenarioError(f"faults={f!r} is invalid; valid: a [faults] table")
            bad = set(f) - _FAULT_KEYS
            if bad:
                raise ScenarioError(
                    f"unknown [faults] keys {sorted(bad)}; valid: {sorted(_FAULT_KEYS)}"
                )
            kw["faults"] = Faults(**f)
        return cls(**kw)


_SIMPLE = (
    "robots",
    "arena_radius",
    "strategy",
    "duration_s",
    "seed",
    "sample_interval_s",
    "bond_prob",
    "detach_rate",
    "release_final",
    "stall_escape",
    "put_down_timeout_s",
    "literal",
)
_KEYS = {*_SIMPLE, "puzzles", "pieces", "plan", "faults", "deviations_off"}
SCENARIO_KEYS = frozenset(_KEYS)
"""Every top-level key of the TOML layout."""
_FAULT_KEYS = {f.name for f in dataclasses.fields(Faults)}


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


def _load_plan(value, base_dir: Path) -> AssemblyPlan:
    if isinstance(value, AssemblyPlan):
        return value
    if not isinstance(value, str | Path):
        raise ScenarioError(f"plan={value!r} is invalid; valid: a path to a plan TOML file")
    p = Path(value)
    if not p.is_absolute():
        p = base_dir / p
    try:
        return load_plan(p)
    except PlanError as err:
        raise ScenarioError(f"plan {str(p)!r}: {err}") from err


def _plain(v):
    return dict(v) if isinstance(v, Mapping) else v


def _is_number(v) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, bool)
