"""Phase-resolved robot models: calibrate from event logs, save as TOML, predict populations.

* :func:`calibrate` measures every phase of the robot controller from the
  ``events.csv`` of runs of one training population
  (:mod:`reactions.phase_calibrate`); encounter constants come from
  geometry (radio range, cruising speed, arena area), the planned partner
  search's scaled by the meetings measured in the same events
  (:mod:`reactions.partner_search`, :func:`partner_check`); nothing is
  fitted to a yield curve.
* :func:`nominal_model` is the geometry-only variant: phase durations from
  the controllers' nominal speeds, distances and timeouts, nothing measured.
* :func:`save_model` / :func:`load_model`: the TOML model file, which
  records what it was calibrated on.
* :func:`predict`: build the network of another population
  (:func:`reactions.phase_network.phase_network`) and solve it by ODE, SSA
  or LNA; moments per plan species (the simulation's ``species.csv``
  names) and, for SSA, completion times.
"""

from __future__ import annotations

import dataclasses
import json
import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from reactions.errors import NetworkError, ReactionsError
from reactions.phase_calibrate import (
    DEFAULT_BOOTSTRAP,
    STATS,
    PhaseEstimate,
    estimate_phases,
    piece_search_check,
    piece_searches,
    read_runs,
    robot_visits,
    run_samples,
)
from reactions.phase_network import (
    ALL_PHASES,
    MAX_STAGES,
    STRATEGIES,
    Geometry,
    Phase,
    PhaseNetwork,
    PhaseParameters,
    phase_network,
)
from reactions.plan import AssemblyPlan, make_plan, per_bond, report_plan, same_plan
from reactions.rates import hexagon_area

MODEL_KIND = "phase_network"
MODEL_VERSION = 4
"""3: the geometry's ``pairing_factor`` and ``contact_factor``, ``[partner_check]``;
4: ``bond_contact_factors``, ``settle_rate``, ``settled_factor``, ``[partner_check.bonds]``
and ``[partner_check.classes]``; the stochastic search measured from the start of a pair."""
METHODS = ("ode", "ssa", "lna")
COMPLETION_QUANTILES = (0.05, 0.25, 0.5, 0.75, 0.95)
LNA_MAX_STEP_S = 2.0
"""Longest step (s) over which the LNA freezes its coefficients
(:func:`reactions.lna.solve_lna_stepped`)."""

# The arena rule of the robot simulation (physics.arena.HexArena.for_population):
# floor area grows with the bodies' footprint, at the density of 4 robots and 5 pieces
# in the 0.9 m arena; never below 0.5 m. Recorded in every model file.
ARENA_RULE = {"default_circumradius": 0.9, "min_circumradius": 0.5, "body_radius": 0.064,
              "piece_size": 0.05, "reference_robots": 4, "reference_pieces": 5}

# Controller constants of the geometry-only variant (abm.controllers.states, physics).
STEP_S = 0.032
WHEEL_RADIUS = 0.0212
WHEEL_TRACK = 0.09156
SPIN_FAST, SPIN_SLOW, SLOW_ANGLE = 4.0, 1.5, math.acos(0.8)
APPROACH_WHEEL = 2.0
SERVO_SPEED = 3.0
SERVO_REST_S = 15 * STEP_S
SEPARATE_S = 50 * STEP_S


def arena_radius_for(robots: int, pieces: int, rule: Mapping[str, float] = ARENA_RULE) -> float:
    """Circumradius (m) the robot simulation gives a population (its default arena rule)."""
    def footprint(r: float, p: float) -> float:
        return r * math.pi * rule["body_radius"] ** 2 + p * rule["piece_size"] ** 2

    scale = math.sqrt(footprint(robots, pieces)
                      / footprint(rule["reference_robots"], rule["reference_pieces"]))
    return max(rule["min_circumradius"], rule["default_circumradius"] * scale)


@dataclass
class PhaseModel:
    """A calibrated phase-resolved model.

    Attributes:
        plan: The assembly plan.
        strategy: Strategy of the training runs (the default of :func:`predict`).
        params: Phase parameters and geometry.
        estimates: Per phase, its :class:`PhaseEstimate` (empty for the nominal variant).
        calibrated_on: Provenance: sources, runs, populations, bootstrap, seed, kind.
        stochastic: ``bond_probability`` and ``detachment_rate`` for the stochastic strategy.
        search_check: Per training arena, the measured search for a piece against
            the geometric one (:func:`search_check`); a record, not a parameter.
        partner_check: The measured search for a partner against the geometric
            one (:func:`partner_check`); its ``factor`` is the geometry's
            ``pairing_factor`` where the model was calibrated with it.
    """

    plan: AssemblyPlan
    strategy: str
    params: PhaseParameters
    estimates: dict[str, PhaseEstimate] = field(default_factory=dict)
    calibrated_on: dict = field(default_factory=dict)
    stochastic: dict = field(default_factory=lambda: {"bond_probability": 0.5,
                                                       "detachment_rate": 3.125e-4})
    search_check: list[dict] = field(default_factory=list)
    partner_check: dict = field(default_factory=dict)


def calibrate(paths: Sequence[str | Path], plan: AssemblyPlan | None = None,
              bootstrap: int = DEFAULT_BOOTSTRAP, seed: int = 0,
              geometry: Geometry | None = None, measure_pairing: bool = True) -> PhaseModel:
    """Measure every phase from the event logs of run or sweep folders.

    Args:
        paths: Run folders (``events.csv``, ``summary.json``) or sweep folders
            written with ``events = true``; together one training population.
        plan: The plan the runs used: their folders record it, so this is a
            check (a different plan is refused) and the plan of runs whose folder
            records none (default there: the report's).
        bootstrap: Bootstrap resamples of the runs for the 95% intervals.
        seed: Seed of the bootstrap.
        geometry: Encounter geometry (default: the report's radio range and speed).
        measure_pairing: Planned runs: set the geometry's ``pairing_factor`` to
            the measured search for a partner over the geometric one
            (:func:`partner_check`; event tables without the magnet columns
            ``piece, other_piece, magnet`` have none); off: the well-mixed
            geometric constant. Stochastic runs: the contacts are measured
            per bond and with fresh and settled carriers
            (:func:`reactions.partner_search.carrier_classes`); the classes
            set the geometry's ``settle_rate``, ``settled_factor`` and
            ``bond_contact_factors`` where the meetings support them
            (:func:`classes_to_use`), else the bond factors alone
            (:func:`bond_factors_to_use`), else the pooled ``contact_factor``.

    Raises:
        ReactionsError: for missing folders or events, runs of several strategies or
            plans, or a ``plan`` that is not the runs'.
    """
    if not paths:
        raise ReactionsError("give at least one run or sweep folder to calibrate on")
    runs = read_runs([str(p) for p in paths], arena_radius_for, plan)
    strategies = sorted({r.strategy for r in runs})
    if len(strategies) != 1:
        raise ReactionsError(f"runs of several strategies {strategies}; calibrate on one")
    plan = runs_plan(runs, plan)
    samples = [run_samples(robot_visits(r.events)) for r in runs]
    estimates = estimate_phases(samples, bootstrap, seed)
    geo = geometry or Geometry()
    magnets = all({"piece", "other_piece", "magnet"} <= set(r.events.columns) for r in runs)
    partner = partner_check(runs, plan, geo, strategies[0], bootstrap, seed) if magnets else {}
    factor = partner.get("factor", math.nan)
    use = (measure_pairing and strategies[0] in MEASURED_FACTOR and math.isfinite(factor)
           and factor > 0 and partner.get("meetings", 0) >= MIN_PARTNER_MEETINGS)
    if partner:
        partner["used"] = bool(use)
    if use:
        geo = dataclasses.replace(geo, **{FACTOR_OF[strategies[0]]: float(factor)})
    if use and strategies[0] in BOND_FACTORS:
        per_bond_used = bond_factors_to_use(partner.get("bonds", {}))
        classes = partner.get("classes", {})
        classes_used = bool(per_bond_used) and classes_to_use(classes)
        partner["bonds_used"] = bool(per_bond_used) and not classes_used
        if classes:
            classes["used"] = classes_used
        if classes_used:
            geo = dataclasses.replace(
                geo, bond_contact_factors=tuple(classes["bond_factors"].items()),
                settle_rate=float(classes["settle_rate"]),
                settled_factor=float(classes["settled_factor"]))
        elif per_bond_used:
            geo = dataclasses.replace(geo, bond_contact_factors=per_bond_used)
        # the pooled factor sets a rate only where no bond has its own
        partner["used"] = not (per_bond_used or classes_used)
    params = PhaseParameters({n: e.phase() for n, e in estimates.items()}, geo)
    pops = sorted({(r.robots, sum(r.pieces.values()), round(r.arena_radius, 6)) for r in runs})
    info = {"kind": "events", "sources": [str(p) for p in paths], "runs": len(runs),
            "populations": [{"robots": a, "pieces": b, "arena_radius": c} for a, b, c in pops],
            "bootstrap": bootstrap, "seed": seed}
    return PhaseModel(plan, strategies[0], params, estimates, info,
                      search_check=search_check(runs, params.geometry), partner_check=partner)


PARTNER_CHECK_KEYS = ("constant", "factor", "factor_ci95", "meetings", "exposure_pair_s",
                      "expected", "after_s", "runs", "used", "bonds_used")
BOND_CHECK_KEYS = ("factor", "factor_ci95", "meetings", "exposure_pair_s", "expected")
CLASS_CHECK_KEYS = ("settle_rate", "settle_rate_ci95", "settled_factor", "settled_factor_ci95",
                    "bond_factors", "bond_factors_ci95", "log_likelihood",
                    "log_likelihood_one_class", "bootstrap", "used")


def runs_plan(runs, plan: AssemblyPlan | None = None) -> AssemblyPlan:
    """The one plan of a training population's runs (:func:`calibrate`'s ``plan``).

    Runs record their plan; one that records none (a run folder of an earlier
    version, or a sweep whose plan file has moved) is read with ``plan``, else
    the report's, and its piece types must be that plan's base species.

    Raises:
        ReactionsError: runs of several plans, a ``plan`` that is not theirs, or
            runs that record no plan and whose pieces are not the assumed plan's.
    """
    recorded = [r.plan for r in runs if r.plan is not None]
    plans: list[AssemblyPlan] = []
    for p in recorded:
        if not any(same_plan(p, q) for q in plans):
            plans.append(p)
    if len(plans) > 1:
        raise ReactionsError(
            f"runs of several plans ({'; '.join(map(_bonds_text, plans))}); valid: runs of "
            "one plan")
    if plans and plan is not None and not same_plan(plans[0], plan):
        raise ReactionsError(
            f"the given plan ({_bonds_text(plan)}) is not the one "
            f"the runs used ({_bonds_text(plans[0])}); valid: the "
            "runs' plan, or no plan (it is read from the runs)")
    chosen = plans[0] if plans else (plan or report_plan())
    for r in runs:
        if r.plan is None and not set(r.pieces) <= set(chosen.base_species):
            raise ReactionsError(
                f"{r.source!r} records no plan and its pieces {sorted(r.pieces)} are not "
                f"the base species of plan {_bonds_text(chosen)}; "
                "valid: --plan FILE, the plan the runs used")
    return chosen


def _bonds_text(plan: AssemblyPlan) -> str:
    return ", ".join(b.equation for b in plan.bonds)


FACTOR_OF = {"planned": "pairing_factor", "stochastic": "contact_factor"}
MEASURED_FACTOR = ("planned", "stochastic")
"""Strategies whose calibrated model uses the measured factor."""
BOND_FACTORS = ("stochastic",)
"""Strategies whose calibrated model uses one measured factor per bond
(:func:`reactions.partner_search.bond_factors`). The stochastic strategy's
pooled contact hazard falls about tenfold with the age of a co-searching
pair; its bonds differ by more than that (the loads of one bond touch with the
right faces far more rarely than another's), and the pairs of the quick bonds
leave the pool first. The planned strategy's pairing is a radio handshake, the
same for every bond: its one factor stays."""
MIN_BOND_MEETINGS = 10
"""A bond's own factor is used when every bond has at least this many meetings
in the training runs; otherwise the pooled factor stands for all."""
PARTNER_AFTER_S = {"planned": 5.0, "stochastic": 0.0}
"""Co-search age (s) from which the partner search is measured. Planned: after
the network's scan and retry of the first seconds (a partner already in radio
range pairs at once). Stochastic: from the start, as its network has no scan."""


CLASS_BOOTSTRAP = 200
"""At most this many resamples for the carrier classes' intervals (each refits them)."""
MIN_CLASS_LOG_LIKELIHOOD_GAIN = 3.0
"""The carrier classes are used when they raise the log-likelihood of the meetings by at
least this much over the bond factors alone. A heuristic threshold: half the chi-square
95% point for two more parameters, but the classes' settling rate has no effect at
``settled_factor = 1`` (the nested model sits on a boundary), so the usual reference
distribution does not strictly apply; the training runs give 29.7."""


def classes_to_use(classes: Mapping) -> bool:
    """Whether the fitted carrier classes (``[partner_check.classes]``) are used."""
    gain = classes.get("log_likelihood", math.nan) - classes.get("log_likelihood_one_class",
                                                                 math.nan)
    return bool(classes) and math.isfinite(gain) and gain >= MIN_CLASS_LOG_LIKELIHOOD_GAIN


def partner_summary(model: PhaseModel) -> str:
    """One line: which encounter constants the model uses for the partner search."""
    geo, found = model.params.geometry, model.partner_check

    def ci(table: Mapping, key: str) -> str:
        lo, hi = table.get(f"{key}_ci95", [math.nan, math.nan])
        return f" [{lo:.3g}, {hi:.3g}]"

    if model.strategy == "planned":
        if found.get("used"):
            return (f"partner search: pairing_factor {geo.pairing_factor:.3g}"
                    f"{ci(found, 'factor')} (measured, {found.get('meetings', 0)} meetings)")
        return "partner search: the geometric pairing constant (pairing_factor 1)"
    per_bond = ", ".join(f"{b} {f:.3g}" for b, f in geo.bond_contact_factors)
    if geo.settle_rate > 0:
        classes = found.get("classes", {})
        return (f"contacts: fresh and settled carriers, settle_rate {geo.settle_rate:.3g}/s"
                f"{ci(classes, 'settle_rate')}, settled_factor {geo.settled_factor:.3g}"
                f"{ci(classes, 'settled_factor')}; fresh factor per bond: {per_bond}")
    if geo.bond_contact_factors:
        return f"contacts: one factor per bond: {per_bond}"
    if found.get("used"):
        return (f"contacts: contact_factor {geo.contact_factor:.3g}{ci(found, 'factor')} "
                f"(measured, {found.get('meetings', 0)} meetings)")
    return "contacts: the geometric contact constant (contact_factor 1)"


def bond_factors_to_use(bonds: Mapping[str, Mapping]) -> tuple[tuple[str, float], ...]:
    """``(bond, factor)`` pairs for the geometry, or ``()`` if any bond has too few
    meetings (:data:`MIN_BOND_MEETINGS`) or no finite factor."""
    if not bonds:
        return ()
    out = []
    for name, b in bonds.items():
        f = b.get("factor", math.nan)
        if not (math.isfinite(f) and f > 0 and b.get("meetings", 0) >= MIN_BOND_MEETINGS):
            return ()
        out.append((name, float(f)))
    return tuple(out)


MIN_PARTNER_MEETINGS = 20
"""Fewer meetings than this in the training runs: the measured factor is recorded
but not used (its interval spans more than about -40%/+50%)."""


def partner_check(runs, plan: AssemblyPlan, geometry: Geometry, strategy: str = "planned",
                  bootstrap: int = 1000, seed: int = 0) -> dict:
    """The search for a partner measured against the geometric constant.

    Meetings of compatible co-searching robots per pair-second, after the
    first :data:`reactions.partner_search.AGE_BINS_S` bin, over what the
    well-mixed geometric constant of each run's arena gives
    (:func:`reactions.partner_search.pairing_factor`). Planned runs: a
    meeting begins a pairing, the constant is the radio-range one.
    Stochastic runs: a meeting is a bond of the two loads, the constant the
    contact-range one times the run's bond probability.
    """
    from reactions.partner_search import bond_factors, carrier_classes, pairing_factor

    stochastic = strategy == "stochastic"
    pairs = run_co_searches(runs, plan, stochastic)
    rate = geometry.geometric_contact_rate if stochastic else geometry.geometric_pairing_rate
    rates = [rate(hexagon_area(r.arena_radius)) for r in runs]
    after = PARTNER_AFTER_S[strategy]
    f = pairing_factor(pairs, rates, after, bootstrap, seed)
    out = {"constant": FACTOR_OF[strategy], **_factor_entry(f), "after_s": after,
           "runs": f.runs}
    out["bonds"] = {name: _factor_entry(b)
                    for name, b in bond_factors(pairs, rates, plan, after, bootstrap,
                                                seed).items()}
    if stochastic and f.meetings:
        resamples = min(bootstrap, CLASS_BOOTSTRAP)
        c = carrier_classes(pairs, rates, plan, resamples, seed)
        out["classes"] = {
            "settle_rate": c.settle_rate, "settle_rate_ci95": list(c.ci95["settle_rate"]),
            "settled_factor": c.settled_factor,
            "settled_factor_ci95": list(c.ci95["settled_factor"]),
            "bond_factors": dict(c.bond_factors),
            "bond_factors_ci95": {b: list(c.ci95[f"bond:{b}"]) for b in c.bond_factors},
            "log_likelihood": c.log_likelihood,
            "log_likelihood_one_class": c.log_likelihood_one_class,
            "bootstrap": resamples}
    return out


def _factor_entry(f) -> dict:
    return {"factor": f.factor, "factor_ci95": list(f.ci95), "meetings": f.meetings,
            "exposure_pair_s": f.exposure_pair_s, "expected": f.expected}


def run_co_searches(runs, plan: AssemblyPlan, bond_weighted: bool = False) -> list[np.ndarray]:
    """Per run, its co-searching pairs (:func:`reactions.partner_search.co_searches`);
    ``bond_weighted``: each pair weighted by its bond's probability in that run."""
    from reactions.partner_search import co_searches, search_episodes

    out = []
    for r in runs:
        types = [t for t in plan.base_species for _ in range(int(r.pieces.get(t, 0)))]
        probs = per_bond(plan, r.bond_probability, "bond_probability") if bond_weighted else None
        out.append(co_searches(search_episodes(r.events, types, plan, r.end_s()), plan,
                               probs.__getitem__ if probs else None))
    return out


SEARCH_CHECK_KEYS = ("arena_radius", "searches", "immediate", "immediate_expected",
                     "immediate_ci95", "swept_found", "swept_exposure", "swept_rate",
                     "swept_rate_ci95", "geometric_rate")


def search_check(runs, geometry: Geometry) -> list[dict]:
    """Per arena of ``runs``: searches that ended at once against ``1 - (1 - q)^F``,
    and the swept-search constant against ``2 R v / A`` (:mod:`reactions.phase_calibrate`)."""
    out = []
    for radius in sorted({round(r.arena_radius, 6) for r in runs}):
        group = [r for r in runs if round(r.arena_radius, 6) == radius]
        visits = pd.concat([piece_searches(r.events, sum(r.pieces.values()),
                                           float(r.events["time_s"].max())) for r in group])
        area = hexagon_area(radius)
        check = piece_search_check(visits, geometry.scan_probability(area),
                                   geometry.pickup_rate(area))
        out.append({"arena_radius": radius, **{k: getattr(check, k)
                                                for k in SEARCH_CHECK_KEYS[1:]}})
    return out


def _spin_time() -> tuple[float, float]:
    """Mean and cv of the time to turn towards an emitter at a uniformly random bearing."""
    fast = WHEEL_RADIUS * SPIN_FAST * 2 / WHEEL_TRACK  # robot rad/s
    slow = WHEEL_RADIUS * SPIN_SLOW * 2 / WHEEL_TRACK
    theta = np.linspace(0.0, math.pi, 2001)
    t = np.where(theta > SLOW_ANGLE, (theta - SLOW_ANGLE) / fast + SLOW_ANGLE / slow,
                 theta / slow)
    return float(t.mean()), float(t.std() / t.mean())


def nominal_model(plan: AssemblyPlan | None = None, strategy: str = "planned",
                  geometry: Geometry | None = None) -> PhaseModel:
    """The geometry-only variant: phases from nominal speeds, distances and timeouts.

    Spins turn at the controllers' spin speeds through a uniformly random
    bearing; approaches drive at the approach speed from radio range to
    contact (robot body, bar and piece); the servo turns a piece through a
    uniformly random angle and rests; separations last their 50 steps. No
    phase fails (timeouts are never reached at nominal speeds).
    """
    geo = geometry or Geometry()
    spin_mean, spin_cv = _spin_time()
    drive = WHEEL_RADIUS * APPROACH_WHEEL  # m/s
    reach = ARENA_RULE["body_radius"] + ARENA_RULE["piece_size"]
    approach_piece = max(geo.radio_range - reach, 0.0) / drive
    approach_robot = max(geo.radio_range - 2 * reach, 0.0) / (2 * drive)
    rotate = math.pi / 2 / SERVO_SPEED + SERVO_REST_S
    fixed = 0.0
    phases = {
        "ALIGN_WITH_PIECE": Phase(1.0, spin_mean, spin_cv),
        "APPROACH_PIECE": Phase(1.0, approach_piece, fixed),
        "ROTATE_PIECE": Phase(1.0, rotate, 1 / math.sqrt(3)),
        "PAIRING": Phase(1.0, 0.0, 1.0),
        "ALIGN_WITH_ROBOT": Phase(1.0, spin_mean, spin_cv),
        "WAIT": Phase(1.0, spin_mean, spin_cv),
        "APPROACH_ROBOT": Phase(1.0, approach_robot, fixed),
        "SEPARATE_KEEP": Phase(1.0, SEPARATE_S, fixed),
        "SEPARATE_LEAVE": Phase(1.0, SEPARATE_S, fixed),
    }
    info = {"kind": "nominal", "sources": [], "runs": 0, "populations": []}
    return PhaseModel(plan or report_plan(), strategy, PhaseParameters(phases, geo), {}, info)


# ------------------------------------------------------------------------ model file
def _fmt(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else "nan"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_fmt(v) for v in value) + "]"
    raise ReactionsError(f"cannot write {value!r} to a model file")


def _plain(value):
    if isinstance(value, bool | str):
        return value
    if isinstance(value, tuple | list):
        return [float(v) for v in value]
    return value if isinstance(value, int) and not isinstance(value, bool) else float(value)


def model_to_toml(model: PhaseModel) -> str:
    """The model file's text (see ``docs/phase_network.md``)."""
    info = model.calibrated_on
    lines = ["# Phase-resolved robot-level reaction model (reactions.phase_model)",
             "[model]", f"kind = {_fmt(MODEL_KIND)}", f"version = {MODEL_VERSION}",
             f"strategy = {_fmt(model.strategy)}", f"max_stages = {MAX_STAGES}", "",
             "[plan]", f"base = {_fmt(list(model.plan.base_species))}",
             f"bonds = {_fmt([b.equation for b in model.plan.bonds])}", "",
             "[calibrated_on]", f"kind = {_fmt(info.get('kind', 'events'))}",
             f"sources = {_fmt(info.get('sources', []))}", f"runs = {int(info.get('runs', 0))}"]
    for key in ("bootstrap", "seed"):
        if key in info:
            lines.append(f"{key} = {int(info[key])}")
    for pop in info.get("populations", []):
        lines += ["", "[[calibrated_on.populations]]",
                  *(f"{k} = {_fmt(v)}" for k, v in pop.items())]
    geo = model.params.geometry
    lines += ["", "[geometry]", f"radio_range = {_fmt(geo.radio_range)}",
              f"speed = {_fmt(geo.speed)}", f"contact_range = {_fmt(geo.contact_range)}",
              f"search_scan = {_fmt(geo.search_scan)}",
              f"robot_margin = {_fmt(geo.robot_margin)}",
              f"piece_margin = {_fmt(geo.piece_margin)}",
              f"pairing_factor = {_fmt(float(geo.pairing_factor))}",
              f"contact_factor = {_fmt(float(geo.contact_factor))}",
              *([_inline("bond_contact_factors", dict(geo.bond_contact_factors))]
                if geo.bond_contact_factors else []),
              f"settle_rate = {_fmt(float(geo.settle_rate))}",
              f"settled_factor = {_fmt(float(geo.settled_factor))}",
              "", "[arena_rule]", *(f"{k} = {_fmt(v)}" for k, v in ARENA_RULE.items()),
              "", "[stochastic]"]
    for key, value in model.stochastic.items():
        lines.append(_inline(key, value) if isinstance(value, Mapping)
                     else f"{key} = {_fmt(float(value))}")
    for check in model.search_check:
        lines += ["", "[[search_check]]"]
        lines += [f"{k} = {_fmt(_plain(check[k]))}" for k in SEARCH_CHECK_KEYS]
    if model.partner_check:
        lines += ["", "[partner_check]"]
        lines += [f"{k} = {_fmt(_plain(model.partner_check[k]))}"
                  for k in PARTNER_CHECK_KEYS if k in model.partner_check]
        for name, entry in model.partner_check.get("bonds", {}).items():
            lines += ["", f"[partner_check.bonds.{json.dumps(name)}]"]
            lines += [f"{k} = {_fmt(_plain(entry[k]))}" for k in BOND_CHECK_KEYS if k in entry]
        classes = model.partner_check.get("classes")
        if classes:
            lines += ["", "[partner_check.classes]"]
            lines += [_inline(k, classes[k]) if isinstance(classes[k], Mapping)
                      else f"{k} = {_fmt(_plain(classes[k]))}"
                      for k in CLASS_CHECK_KEYS if k in classes]
    for name in ALL_PHASES:
        ph = model.params.phase(name)
        lines += ["", f"[phases.{name}]"]
        lines += [f"{k} = {_fmt(float(getattr(ph, k)))}" for k in STATS]
        lines += [f"stages = {ph.stages}", f"fail_stages = {ph.fail_stages}"]
        est = model.estimates.get(name)
        if est is not None:
            lines += [f"n_success = {est.n_success}", f"n_fail = {est.n_fail}"]
            lines += [f"{k}_ci95 = {_fmt([float(x) for x in est.ci95[k]])}" for k in STATS]
    return "\n".join(lines) + "\n"


def _inline(key: str, table: Mapping) -> str:
    """``key = { "name" = value, ... }``: a TOML inline table of numbers (or intervals)."""
    return f"{key} = {{ " + ", ".join(f"{json.dumps(k)} = {_fmt(_plain(v))}"
                                       for k, v in table.items()) + " }"


def save_model(model: PhaseModel, path: str | Path) -> Path:
    """Write the model file atomically (:func:`reactions.sbml.write_text_atomic`).

    Raises:
        ReactionsError: the file cannot be written (nothing is left half-written).
    """
    from reactions.sbml import write_text_atomic

    path = Path(path)
    write_text_atomic(path, model_to_toml(model))
    return path


def _num(table: Mapping, key: str, where: str) -> float:
    value = table.get(key)
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ReactionsError(f"model file: {where}.{key} = {value!r}; valid: a number")
    return float(value)


def load_model(path: str | Path) -> PhaseModel:
    """Read a model file written by :func:`save_model`.

    Raises:
        ReactionsError: if the file is missing, not TOML, or not a phase model.
    """
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as err:
        raise ReactionsError(f"cannot read model file {str(path)!r}: {err.strerror}") from err
    except tomllib.TOMLDecodeError as err:
        raise ReactionsError(f"model file {str(path)!r} is not valid TOML: {err}") from err
    head = data.get("model", {})
    if head.get("kind") != MODEL_KIND:
        raise ReactionsError(f"{str(path)!r} is not a phase model file "
                             f"([model] kind = {MODEL_KIND!r} missing)")
    strategy = head.get("strategy")
    if strategy not in STRATEGIES:
        raise ReactionsError(f"model file: strategy {strategy!r}; valid: {', '.join(STRATEGIES)}")
    plan_t = data.get("plan", {})
    plan = make_plan(plan_t.get("base", []), plan_t.get("bonds", []))
    g = data.get("geometry", {})
    scan = g.get("search_scan", False)  # files without the key predate the scan
    if not isinstance(scan, bool):
        raise ReactionsError(f"model file: geometry.search_scan = {scan!r}; valid: true, false")
    optional = {k: _num(g, k, "geometry")
                for k in ("robot_margin", "piece_margin", "pairing_factor", "contact_factor",
                          "settle_rate", "settled_factor")
                if k in g}
    per_bond = g.get("bond_contact_factors", {})
    if not isinstance(per_bond, Mapping):
        raise ReactionsError(f"model file: geometry.bond_contact_factors = {per_bond!r}; "
                             "valid: a table of bond name = number")
    unknown = sorted(set(per_bond) - {b.name for b in plan.bonds})
    if unknown:
        raise ReactionsError(f"model file: geometry.bond_contact_factors names {unknown}; "
                             f"valid: {', '.join(b.name for b in plan.bonds)}")
    optional["bond_contact_factors"] = tuple(
        (b, _num(per_bond, b, "geometry.bond_contact_factors")) for b in per_bond)
    try:
        geo = Geometry(_num(g, "radio_range", "geometry"), _num(g, "speed", "geometry"),
                       _num(g, "contact_range", "geometry"), scan, **optional)
    except NetworkError as err:
        raise ReactionsError(f"model file: geometry: {err}") from err
    phases, estimates = {}, {}
    for name, t in data.get("phases", {}).items():
        if name not in ALL_PHASES:
            raise ReactionsError(f"model file: unknown phase {name!r}; valid: "
                                 f"{', '.join(ALL_PHASES)}")
        vals = {k: (math.nan if not isinstance(t.get(k), int | float) else float(t[k]))
                for k in STATS}
        t = {"retry": 0.0, "retry_mean_s": 0.0, **t}  # older files: no retry
        phases[name] = Phase(*(_num(t, k, f"phases.{name}") for k in STATS))
        if "n_success" in t:
            ci = {k: tuple(float(x) for x in t.get(f"{k}_ci95", [math.nan, math.nan]))
                  for k in STATS}
            estimates[name] = PhaseEstimate(int(t["n_success"]), int(t["n_fail"]), vals, ci)
    stoch = dict(data.get("stochastic", {}))
    checks = [dict(c) for c in data.get("search_check", [])]
    return PhaseModel(plan, strategy, PhaseParameters(phases, geo), estimates,
                      dict(data.get("calibrated_on", {})), stoch, checks,
                      _partner_table(data.get("partner_check", {})))


def _partner_table(table) -> dict:
    """``[partner_check]`` of a model file, checked (see :data:`PARTNER_CHECK_KEYS`)."""
    if not isinstance(table, Mapping):
        raise ReactionsError("model file: [partner_check] must be a table")
    out = dict(table)
    bonds = out.get("bonds", {})
    if not isinstance(bonds, Mapping) or not all(isinstance(b, Mapping) for b in bonds.values()):
        raise ReactionsError(f"model file: partner_check.bonds = {bonds!r}; valid: one table "
                             "per bond name")
    if "bonds" in out:
        out["bonds"] = {name: _check_factor_entry(dict(b), f"partner_check.bonds.{name}")
                        for name, b in bonds.items()}
    if "classes" in out:
        out["classes"] = _class_table(out["classes"])
    for key in ("used", "bonds_used"):
        if key in out and not isinstance(out[key], bool):
            raise ReactionsError(f"model file: partner_check.{key} = {out[key]!r}; "
                                 "valid: true, false")
    out = _check_factor_entry(out, "partner_check")
    if "after_s" in out:
        out["after_s"] = _num(out, "after_s", "partner_check")
    if "runs" in out and (isinstance(out["runs"], bool) or not isinstance(out["runs"], int)):
        raise ReactionsError(f"model file: partner_check.runs = {out['runs']!r}; "
                             "valid: an integer")
    if "constant" in out and out["constant"] not in FACTOR_OF.values():
        raise ReactionsError(f"model file: partner_check.constant = {out['constant']!r}; "
                             f"valid: {', '.join(FACTOR_OF.values())}")
    return out


def _class_table(table) -> dict:
    """``[partner_check.classes]`` of a model file, checked (:data:`CLASS_CHECK_KEYS`)."""
    where = "partner_check.classes"
    if not isinstance(table, Mapping):
        raise ReactionsError(f"model file: [{where}] must be a table")
    out = dict(table)
    for key in ("settle_rate", "settled_factor", "log_likelihood", "log_likelihood_one_class"):
        if key in out:
            out[key] = _num(out, key, where)
    for key in ("bond_factors", "bond_factors_ci95"):
        if not isinstance(out.get(key, {}), Mapping):
            raise ReactionsError(f"model file: {where}.{key} = {out[key]!r}; valid: a table "
                                 "of bond name = value")
    if "bond_factors" in out:
        out["bond_factors"] = {b: _num(out["bond_factors"], b, f"{where}.bond_factors")
                               for b in out["bond_factors"]}
    for key in ("settle_rate_ci95", "settled_factor_ci95"):
        if key in out:
            _interval(out[key], f"{where}.{key}")
    for b, ci in out.get("bond_factors_ci95", {}).items():
        _interval(ci, f"{where}.bond_factors_ci95.{b}")
    if "bootstrap" in out and (isinstance(out["bootstrap"], bool)
                               or not isinstance(out["bootstrap"], int)):
        raise ReactionsError(f"model file: {where}.bootstrap = {out['bootstrap']!r}; "
                             "valid: an integer")
    if "used" in out and not isinstance(out["used"], bool):
        raise ReactionsError(f"model file: {where}.used = {out['used']!r}; valid: true, false")
    return out


def _interval(ci, where: str) -> None:
    """A model file's ``[low, high]`` pair of numbers, or a one-line error naming it."""
    if not (isinstance(ci, list) and len(ci) == 2 and all(
            isinstance(v, int | float) and not isinstance(v, bool) for v in ci)):
        raise ReactionsError(f"model file: {where} = {ci!r}; valid: [low, high]")


def _check_factor_entry(out: dict, where: str) -> dict:
    """A measured factor's numbers (factor, interval, meetings, exposure), checked."""
    for key in ("factor", "exposure_pair_s", "expected"):
        if key in out:
            out[key] = _num(out, key, where)
    if "meetings" in out and (isinstance(out["meetings"], bool)
                              or not isinstance(out["meetings"], int)):
        raise ReactionsError(f"model file: {where}.meetings = {out['meetings']!r}; "
                             "valid: an integer")
    if "factor_ci95" in out:
        _interval(out["factor_ci95"], f"{where}.factor_ci95")
    return out


# ------------------------------------------------------------------------ predicting
@dataclass
class Prediction:
    """A model's prediction for one population.

    Attributes:
        times: Output times (s).
        species: Plan species (the simulation's ``species.csv`` names).
        mean: Mean count per time and species, (K, n).
        sd: Standard deviation (0 for ODE), (K, n).
        completed_mean: Mean completed final products over time (K,).
        completed_sd: Its sd (K,).
        completion_times: SSA only: per trajectory, the times at which the
            1st, 2nd ... final product completed (NaN if not by the end),
            (trajectories, possible).
        network: The network that was solved.
        area: Arena area (m^2).
    """

    times: np.ndarray
    species: tuple[str, ...]
    mean: np.ndarray
    sd: np.ndarray
    completed_mean: np.ndarray
    completed_sd: np.ndarray
    completion_times: np.ndarray | None
    network: PhaseNetwork
    area: float

    def moments_table(self) -> pd.DataFrame:
        """``time_s, species, mean, sd`` (time-major)."""
        k, n = self.mean.shape
        return pd.DataFrame({"time_s": np.repeat(self.times, n),
                             "species": np.tile(np.array(self.species, dtype=object), k),
                             "mean": self.mean.ravel(), "sd": self.sd.ravel()})

    def completion_table(self) -> pd.DataFrame | None:
        """SSA: quantiles of the time of the k-th completed product (``k, fraction_done, q..``)."""
        if self.completion_times is None:
            return None
        rows = []
        for i in range(self.completion_times.shape[1]):
            col = self.completion_times[:, i]
            done = np.isfinite(col)
            row = {"k": i + 1, "fraction_done": float(done.mean())}
            for q in COMPLETION_QUANTILES:
                # quantiles over all trajectories; not done counts as +inf
                v = np.quantile(np.where(done, col, np.inf), q, method="inverted_cdf")
                row[f"q{round(q * 100):02d}_s"] = float(v) if np.isfinite(v) else math.nan
            rows.append(row)
        return pd.DataFrame(rows)


def _validate_int(name: str, value, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
        raise ReactionsError(f"{name} must be an integer >= {low}, got {value!r}")
    return int(value)


def population_network(model: PhaseModel, robots: int, pieces: Mapping[str, int],
                       arena_radius: float | None = None,
                       strategy: str | None = None) -> tuple[PhaseNetwork, float]:
    """The phase network of a population and its arena area (m^2)."""
    robots = _validate_int("robots", robots, 1)
    total = sum(int(v) for v in pieces.values())
    radius = arena_radius if arena_radius is not None else arena_radius_for(robots, total)
    if not (isinstance(radius, int | float) and math.isfinite(radius) and radius > 0):
        raise ReactionsError(f"arena radius must be a number > 0 (m), got {radius!r}")
    area = hexagon_area(float(radius))
    strategy = strategy or model.strategy
    st = model.stochastic
    net = phase_network(model.plan, model.params, robots, dict(pieces), area, strategy,
                        st.get("bond_probability", 0.5), st.get("detachment_rate", 0.0))
    return net, area


def predict(model: PhaseModel, robots: int, puzzles: int | None = None,
            pieces: Mapping[str, int] | None = None, arena_radius: float | None = None,
            strategy: str | None = None, t_end: float = 900.0, points: int = 91,
            method: str = "ssa", trajectories: int = 1000, seed: int = 0) -> Prediction:
    """Predict a population: mean and sd of every plan species, completion times (SSA).

    Args:
        model: The model.
        robots: Robots.
        puzzles: Puzzles' worth of pieces (or give ``pieces``).
        pieces: Base piece counts.
        arena_radius: Arena circumradius (m); default the simulation's rule.
        strategy: ``"planned"`` or ``"stochastic"`` (default: the model's).
        t_end: End time (s).
        points: Output times from 0 to ``t_end`` inclusive.
        method: ``ode``, ``ssa`` or ``lna``.
        trajectories: SSA trajectories.
        seed: SSA seed.

    Raises:
        ReactionsError: naming any bad value.
    """
    from reactions.ssa import time_grid

    if method not in METHODS:
        raise ReactionsError(f"unknown method {method!r}; valid: {', '.join(METHODS)}")
    if (puzzles is None) == (pieces is None):
        raise ReactionsError("give either puzzles or pieces")
    if pieces is None:
        pieces = model.plan.puzzles_worth(_validate_int("puzzles", puzzles, 0))
    else:
        unknown = set(pieces) - set(model.plan.base_species)
        if unknown:
            raise ReactionsError(f"unknown base species {sorted(unknown)}; "
                                 f"valid: {', '.join(model.plan.base_species)}")
        pieces = {b: _validate_int(f"pieces[{b}]", pieces.get(b, 0), 0)
                  for b in model.plan.base_species}
    if strategy is not None and strategy not in STRATEGIES:
        raise ReactionsError(f"strategy {strategy!r} is invalid; valid: {', '.join(STRATEGIES)}")
    times = time_grid(t_end, points)
    pn, area = population_network(model, robots, pieces, arena_radius, strategy)
    w = pn.observable_matrix()
    fin = [model.plan.species.index(f) for f in model.plan.finals]
    wf = w[fin].sum(axis=0)
    completion = None
    if method == "ode":
        from reactions.ode import solve_ode

        x = solve_ode(pn.network, times).counts
        mean, sd = x @ w.T, np.zeros((times.size, w.shape[0]))
        cm, cs = x @ wf, np.zeros(times.size)
    elif method == "lna":
        from reactions.lna import solve_lna_stepped

        res = solve_lna_stepped(pn.network, times, max_step=LNA_MAX_STEP_S)
        mean = res.mean @ w.T
        sd = np.sqrt(np.clip(np.einsum("ij,kjl,il->ki", w, res.cov, w), 0, None))
        cm = res.mean @ wf
        cs = np.sqrt(np.clip(np.einsum("j,kjl,l->k", wf, res.cov, wf), 0, None))
    else:
        mean, sd, cm, cs, completion = _ssa_moments(
            pn, times, w, wf, _validate_int("trajectories", trajectories, 1), seed,
            model.plan.max_products(pieces))
    return Prediction(times, model.plan.species, mean, sd, cm, cs, completion, pn, area)


def _ssa_moments(pn: PhaseNetwork, times: np.ndarray, w: np.ndarray, wf: np.ndarray,
                 trajectories: int, seed: int, possible: int):
    """SSA paths of the plan species (from event logs) and completion times."""
    from reactions.ssa import simulate_ssa

    net = pn.network
    res = simulate_ssa(net, times, trajectories, seed, quantiles=None, event_log=True)
    s_obs = net.stoichiometry @ w.T  # change of each plan species per reaction
    x0 = w @ net.initial
    fin_change = net.stoichiometry @ wf  # change of the completed count per reaction
    paths = np.empty((trajectories, times.size, w.shape[0]))
    done = np.full((trajectories, max(possible, 0)), np.nan)
    for i, log in enumerate(res.event_logs):
        cum = np.vstack([np.zeros(w.shape[0]), np.cumsum(s_obs[log.reactions], axis=0)])
        pos = np.searchsorted(log.times, times, side="right")
        paths[i] = x0 + cum[pos]
        steps = fin_change[log.reactions]
        finished = np.cumsum(steps)
        for k in range(min(possible, int(finished[-1]) if finished.size else 0)):
            done[i, k] = log.times[int(np.argmax(finished >= k + 1))]
    mean = paths.mean(axis=0)
    sd = paths.std(axis=0, ddof=1) if trajectories > 1 else np.zeros_like(mean)
    fin_paths = _completed_paths(res, net, wf, times, trajectories)
    cm = fin_paths.mean(axis=0)
    cs = fin_paths.std(axis=0, ddof=1) if trajectories > 1 else np.zeros(times.size)
    return mean, sd, cm, cs, done


def _completed_paths(res, net, wf, times, trajectories) -> np.ndarray:
    change = net.stoichiometry @ wf
    x0 = float(wf @ net.initial)
    out = np.empty((trajectories, times.size))
    for i, log in enumerate(res.event_logs):
        cum = np.concatenate([[0.0], np.cumsum(change[log.reactions])])
        out[i] = x0 + cum[np.searchsorted(log.times, times, side="right")]
    return out


def write_prediction(pred: Prediction, out_dir: str | Path, inputs: Mapping) -> None:
    """``moments.csv`` (``time_s,species,mean,sd``), ``completion.csv`` (SSA), ``summary.json``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    table = pred.moments_table()
    lines = ["time_s,species,mean,sd"]
    lines += [f"{t!r},{s},{m!r},{d!r}" for t, s, m, d in
              zip(table["time_s"].astype(float), table["species"], table["mean"].astype(float),
                  table["sd"].astype(float), strict=True)]
    (out / "moments.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")
    comp = pred.completion_table()
    if comp is not None:
        comp.to_csv(out / "completion.csv", index=False, float_format="%.6g")
    summary = {**{k: v for k, v in inputs.items()},
               "species": list(pred.species), "network_species": pred.network.network.n_species,
               "network_reactions": pred.network.network.n_reactions,
               "arena_area_m2": pred.area,
               "final_completed_mean": float(pred.completed_mean[-1]),
               "final_completed_sd": float(pred.completed_sd[-1])}
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=str) + "\n",
                                      encoding="utf-8")
