"""``swarm-assembly bench crn``: our SSA, ODE and LNA against GillesPy2.

Model: the report's plan, planned (irreversible) network, 100 puzzles' worth
of pieces (100 x 1, 200 x 2, 100 x 3, 100 x 4), every bond at the
geometric robot-robot rate constant of the report's arena, run to
completion (every trajectory ends with 100 finals; 400 events each).

Measured in one run on one core (wall clock, best of repeats; CPU time
too, which includes GillesPy2's C++ child process and is steadier on a
shared machine): events/s and trajectories/s of this
project's SSA and of GillesPy2's C++ SSA (solver instance built once and
reused, so its compilation is excluded and reported apart) and NumPy SSA,
same model, end time, output grid and trajectory count; ratios ours/theirs.
ODE and LNA: milliseconds per solve. GillesPy2 is optional (``pip install
swarm-assembly[bench]``); without it those rows say so. Where GillesPy2 is
installed but cannot build its C++ solver (no compiler, or SCons not found:
GillesPy2 runs SCons with the base interpreter, so from a virtual
environment that is not activated it fails), the C++ row is left out and one
line says why; the NumPy row still runs.
"""

from __future__ import annotations

import json
import resource
import time

import numpy as np

from reactions.builders import geometric_rates, planned_network
from reactions.network import ReactionNetwork
from reactions.plan import report_plan

PUZZLES = 100
POINTS = 101
TRAJECTORIES = 2000
NUMPY_TRAJECTORIES = 2000
REPEATS = 10


def bench_network() -> ReactionNetwork:
    """The benchmark model: planned report plan, 100 puzzles' worth."""
    return planned_network(report_plan(), PUZZLES, geometric_rates()["bond"])


def end_time(net: ReactionNetwork) -> float:
    """An end time by which practically every trajectory has completed (s)."""
    return float(round(300.0 / float(net.rates.min())))


def _cpu() -> float:
    """CPU seconds of this process and its finished children (GillesPy2's C++ runs as one)."""
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + kids.ru_utime + kids.ru_stime


def _best(fn, repeats: int) -> tuple[float, float]:
    """Best wall-clock and best CPU seconds of ``repeats`` calls."""
    wall = cpu = np.inf
    for _ in range(repeats):
        c0, t0 = _cpu(), time.perf_counter()
        fn()
        wall = min(wall, time.perf_counter() - t0)
        cpu = min(cpu, _cpu() - c0)
    return wall, cpu


def bench_ours(net: ReactionNetwork, t_end: float, n: int) -> dict:
    """Our SSA: best of :data:`REPEATS` ensembles (after one warm-up that compiles)."""
    from reactions.ssa import simulate_ssa

    times = np.linspace(0.0, t_end, POINTS)
    t0 = time.perf_counter()
    simulate_ssa(net, times, 2, seed=0)
    warm = time.perf_counter() - t0
    out = {}

    def run():
        out["res"] = simulate_ssa(net, times, n, seed=1)

    secs, cpu = _best(run, REPEATS)
    res = out["res"]
    done = bool(np.all(res.mean[-1, net.index["8"]] == PUZZLES) and res.var[-1].max() == 0)
    return {"name": "swarm-assembly SSA (numba direct)", "seconds": secs, "cpu_s": cpu,
            "trajectories": n, "events": res.events, "completed": done,
            "first_call_s": warm}  # fmt: skip


def _gillespy_model(net: ReactionNetwork, t_end: float):
    import gillespy2

    model = gillespy2.Model(name="report_plan")
    sp = {s: gillespy2.Species(name=f"S{s}", initial_value=int(c), mode="discrete")
          for s, c in zip(net.species, net.initial, strict=True)}  # fmt: skip
    model.add_species(list(sp.values()))
    for j, r in enumerate(net.reactions):
        k = gillespy2.Parameter(name=f"k{j}", expression=repr(float(r.rate)))
        model.add_parameter(k)
        model.add_reaction(gillespy2.Reaction(
            name=f"R{j}", rate=k, reactants={sp[s]: c for s, c in r.reactants},
            products={sp[s]: c for s, c in r.products}))  # fmt: skip
    model.timespan(np.linspace(0.0, t_end, POINTS))
    return model


def _events_from(net: ReactionNetwork, final: np.ndarray) -> int:
    """Reaction events implied by final states (unique extents of the planned network)."""
    change = (final - net.initial[None, :]).T.astype(float)
    ext, *_ = np.linalg.lstsq(net.stoichiometry.T.astype(float), change, rcond=None)
    return round(float(ext.sum()))


def bench_gillespy(net: ReactionNetwork, t_end: float, n: int, solver: str) -> dict:
    """GillesPy2 ``"cpp"`` (SSACSolver, instance reused) or ``"numpy"`` (NumPySSASolver)."""
    import gillespy2

    model = _gillespy_model(net, t_end)
    t0 = time.perf_counter()
    if solver == "cpp":
        inst = gillespy2.SSACSolver(model=model)
    else:
        inst = gillespy2.NumPySSASolver(model=model)
    build = time.perf_counter() - t0
    inst.run(number_of_trajectories=1, seed=7)  # warm-up
    out = {}

    def run():
        out["res"] = inst.run(number_of_trajectories=n, seed=1)

    secs, cpu = _best(run, 1 if solver == "numpy" else 3)
    res = out["res"]
    final = np.array([[traj[f"S{s}"][-1] for s in net.species] for traj in res], dtype=np.int64)
    done = bool(np.all(final[:, net.index["8"]] == PUZZLES))
    name = ("GillesPy2 SSACSolver (C++, reused)" if solver == "cpp"
            else "GillesPy2 NumPySSASolver")  # fmt: skip
    return {"name": name, "seconds": secs, "cpu_s": cpu, "trajectories": n,
            "events": _events_from(net, final), "completed": done, "build_s": build}  # fmt: skip


def _build_failure(err: BaseException) -> str:
    """One line from a GillesPy2 build error: the compiler's first complaint, or its first line."""
    text = str(err)
    marker = "- stderr:"
    if marker in text:
        for line in text.split(marker, 1)[1].splitlines():
            if line.strip():
                return " ".join(line.split())[:200]
    first = next((ln for ln in text.splitlines() if ln.strip()), type(err).__name__)
    return " ".join(first.split())[:200]


def bench_gillespy_cpp(
    net: ReactionNetwork, t_end: float, n: int
) -> tuple[dict | None, str | None]:
    """The C++ row, or ``(None, one-line reason)`` when GillesPy2 cannot build its C++ solver."""
    from gillespy2.core.gillespyError import SolverError as GillespySolverError

    try:
        return bench_gillespy(net, t_end, n, "cpp"), None
    except (GillespySolverError, OSError) as err:
        return None, (
            f"GillesPy2's C++ solver could not be built ({type(err).__name__}: "
            f"{_build_failure(err)}); its row is left out (it needs g++ and SCons on PATH)"
        )


def bench_deterministic(net: ReactionNetwork, t_end: float) -> dict:
    """Milliseconds per ODE and per LNA solve of the benchmark model on the output grid."""
    from reactions.lna import solve_lna
    from reactions.ode import solve_ode

    times = np.linspace(0.0, t_end, POINTS)
    solve_ode(net, times)
    ode = _best(lambda: solve_ode(net, times), 10)
    lna = _best(lambda: solve_lna(net, times), 10)
    return {"ode_ms": ode[0] * 1e3, "lna_ms": lna[0] * 1e3,
            "ode_cpu_ms": ode[1] * 1e3, "lna_cpu_ms": lna[1] * 1e3}  # fmt: skip


def run_bench(trajectories: int = TRAJECTORIES) -> dict:
    """All measurements, as a dict (rows and ratios)."""
    net = bench_network()
    t_end = end_time(net)
    rows = [bench_ours(net, t_end, trajectories)]
    missing = None
    try:
        import gillespy2  # noqa: F401
    except ImportError:
        missing = "gillespy2 not installed: pip install 'swarm-assembly[bench]' to compare"
    if missing is None:
        cpp, missing = bench_gillespy_cpp(net, t_end, trajectories)
        rows += [cpp] if cpp is not None else []
        rows.append(bench_gillespy(net, t_end, min(trajectories, NUMPY_TRAJECTORIES), "numpy"))
    for r in rows:
        r["events_per_s"] = r["events"] / r["seconds"]
        r["trajectories_per_s"] = r["trajectories"] / r["seconds"]
        r["events_per_cpu_s"] = r["events"] / r["cpu_s"]
    ours = rows[0]
    ratios = {
        r["name"]: {
            "trajectories_per_s": ours["trajectories_per_s"] / r["trajectories_per_s"],
            "events_per_s": ours["events_per_s"] / r["events_per_s"],
            "cpu_time": r["cpu_s"] / r["trajectories"] / (ours["cpu_s"] / ours["trajectories"]),
        }
        for r in rows[1:]
    }
    return {"model": f"report plan, planned, {PUZZLES} puzzles' worth, k={net.rates[0]:.6g}/s/pair",
            "t_end_s": t_end, "points": POINTS, "rows": rows, "ratios_ours_over": ratios,
            "deterministic": bench_deterministic(net, t_end), "note": missing}  # fmt: skip


def main(as_json: bool = False) -> None:
    """Print the benchmark (a table, or JSON with ``as_json``)."""
    out = run_bench(TRAJECTORIES)
    if as_json:
        print(json.dumps(out, indent=2))
        return
    print(f"bench crn: {out['model']}, to t = {out['t_end_s']:g} s, {out['points']} points")
    print(f"{'solver':36s} {'traj':>5s} {'wall s':>7s} {'cpu s':>7s} {'events/s':>10s} "
          f"{'ev/cpu-s':>10s} {'traj/s':>9s} done")  # fmt: skip
    for r in out["rows"]:
        print(
            f"{r['name']:36s} {r['trajectories']:5d} {r['seconds']:7.3f} {r['cpu_s']:7.3f} "
            f"{r['events_per_s']:10.4g} {r['events_per_cpu_s']:10.4g} "
            f"{r['trajectories_per_s']:9.4g} {r['completed']}"
        )
    for name, q in out["ratios_ours_over"].items():
        print(
            f"ours / {name}: {q['trajectories_per_s']:.1f}x trajectories/s "
            f"(wall), {q['cpu_time']:.1f}x by CPU time per trajectory"
        )
    if out["note"]:
        print(out["note"])
    d = out["deterministic"]
    print(
        f"ODE {d['ode_ms']:.1f} ms per solve ({d['ode_cpu_ms']:.1f} ms CPU), "
        f"LNA {d['lna_ms']:.1f} ms per solve ({d['lna_cpu_ms']:.1f} ms CPU), LSODA"
    )
