"""Every PyBullet call names its client: worlds are independent of each other."""

import ast
from pathlib import Path

import numpy as np
import pybullet as p

from physics import HexArena, World

ROOT = Path(__file__).resolve().parents[1]
CLIENT_FREE = {"connect"}
"""PyBullet functions that take no client (they make one)."""
CLIENT_POSITION = {"getBasePositionAndOrientation": 1, "resetBaseVelocity": 3}
"""Functions the step loop passes the client by position (cheaper to parse): its index."""


def _pybullet_calls_without_client(path: Path):
    tree = ast.parse(path.read_text())
    imported = {
        alias.asname or alias.name
        for node in ast.walk(tree)
        if isinstance(node, ast.Import)
        for alias in node.names
        if alias.name == "pybullet"
    }
    if not imported:
        return
    aliases = {}  # local name -> the pybullet function it stands for
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and isinstance(node.value, ast.Attribute):
            value = node.value
            if isinstance(value.value, ast.Name) and value.value.id in imported:
                aliases |= {t.id: value.attr for t in node.targets if isinstance(t, ast.Name)}
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call):
            continue
        fn = node.func
        if isinstance(fn, ast.Attribute) and isinstance(fn.value, ast.Name):
            if fn.value.id not in imported or fn.attr in CLIENT_FREE:
                continue
            name = fn.attr
        elif isinstance(fn, ast.Name) and fn.id in aliases and fn.id not in imported:
            name = aliases[fn.id]
        else:
            continue
        keywords = {k.arg for k in node.keywords}
        if "physicsClientId" in keywords or None in keywords:
            continue
        if name in CLIENT_POSITION and len(node.args) > CLIENT_POSITION[name]:
            continue
        yield f"{path.relative_to(ROOT)}:{node.lineno} {name}"


def test_every_pybullet_call_passes_its_client():
    missing = [
        hit
        for package in ("physics", "abm", "experiments")
        for path in sorted((ROOT / package).glob("*.py"))
        for hit in _pybullet_calls_without_client(path)
    ]
    assert missing == []


def _drive(world: World, steps: int = 300) -> np.ndarray:
    for k in range(steps):
        world.set_wheel_speeds(np.full(4, 8.0), np.full(4, 8.0 + (k % 7)))
        world.step()
    return np.concatenate([world.robot_poses(), world.piece_poses()])


def _build() -> World:
    world = World(HexArena(0.9), rng=np.random.default_rng(1))
    world.place_random(4, ["1", "2", "3", "4", "2"], np.random.default_rng(2))
    return world


def test_a_world_does_not_depend_on_other_clients_being_open():
    alone = _build()
    reference = _drive(alone)
    alone.close()
    other = p.connect(p.DIRECT)
    try:
        second = _build()
        assert second.client_id != other
        assert np.array_equal(_drive(second), reference)
        second.close()
    finally:
        p.disconnect(other)
