"""The layout's rules: imports go one way, controllers never import physics, no cycles."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("abm", "physics", "reactions", "experiments")


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(path: Path) -> set[str]:
    """Project modules imported anywhere in ``path`` except under ``if TYPE_CHECKING:``."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    skip: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            skip |= {id(n) for n in ast.walk(node)}
    out: set[str] = set()
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module)
    return {m for m in out if m.split(".")[0] in PACKAGES}


def _graph() -> dict[str, set[str]]:
    modules = {
        _module_name(p): p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py")
    }
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        deps = set()
        for m in _imports(path):
            while m and m not in modules:
                m = m.rpartition(".")[0]
            if m and m != name and not name.startswith(m + "."):
                deps.add(m)
        graph[name] = deps
    return graph


def test_controllers_never_import_physics():
    bad = {
        _module_name(p): sorted(m for m in _imports(p) if m.split(".")[0] == "physics")
        for p in (ROOT / "abm" / "controllers").glob("*.py")
    }
    assert {k: v for k, v in bad.items() if v} == {}


@pytest.mark.parametrize(
    ("package", "forbidden"),
    [("physics", {"abm", "experiments"}), ("reactions", {"abm", "physics", "experiments"}),
     ("abm", {"experiments"})],
)  # fmt: skip
def test_imports_go_one_way(package, forbidden):
    bad = {
        _module_name(p): sorted(m for m in _imports(p) if m.split(".")[0] in forbidden)
        for p in (ROOT / package).rglob("*.py")
    }
    assert {k: v for k, v in bad.items() if v} == {}


def test_no_import_cycle_in_abm_or_physics():
    graph = _graph()
    nodes = [n for n in graph if n.split(".")[0] in ("abm", "physics")]
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    cycles: list[list[str]] = []

    def visit(v: str) -> None:  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w.split(".")[0] not in ("abm", "physics"):
                continue
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))

    for n in nodes:
        if n not in index:
            visit(n)
    assert cycles == []


def test_one_control_step():
    """The controllers' time step is the physics world's (each layer names it once)."""
    from abm.controllers.states import CONTROL_STEP_MS, CONTROL_STEP_S
    from physics.stepping import CONTROL_STEP

    assert CONTROL_STEP_S == CONTROL_STEP == CONTROL_STEP_MS / 1000
