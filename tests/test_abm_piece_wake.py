"""Waking pieces named by robot packets: the array path equals the plain loop."""

import numpy as np

import abm.engine.piece_agents as piece_agents
from abm.engine.piece_agents import PieceAgents


def _agents(rng, n_robots: int, n_pieces: int) -> PieceAgents:
    agents = PieceAgents([object()] * n_pieces, n_robots)
    agents.awake[:] = rng.random(n_pieces) < 0.3
    agents.forever[:] = ~agents.awake & (rng.random(n_pieces) < 0.2)
    for p in np.flatnonzero(~agents.awake & ~agents.forever).tolist():
        if rng.random() < 0.2:
            agents._doze_until[p] = 100
    return agents


def test_the_array_path_wakes_the_pieces_the_plain_loop_wakes_in_its_order(monkeypatch):
    rng = np.random.default_rng(6)
    woken = 0
    for _ in range(200):
        n_robots, n_pieces = int(rng.integers(1, 60)), int(rng.integers(1, 80))
        positions = rng.uniform(-1.0, 1.0, (n_robots + n_pieces, 2))
        named = [
            (int(rng.integers(n_robots)), int(rng.integers(-2, n_robots + n_pieces + 3)))
            for _ in range(int(rng.integers(17, 120)))
        ]  # fmt: skip
        state = rng.bit_generator.state
        loop = _agents(rng, n_robots, n_pieces)
        rng.bit_generator.state = state
        array = _agents(rng, n_robots, n_pieces)
        monkeypatch.setattr(piece_agents, "SMALL_WAKE", 10**9)
        loop.wake_named(named, positions, 0.4)
        monkeypatch.setattr(piece_agents, "SMALL_WAKE", 16)
        array.wake_named(named, positions, 0.4)
        assert array._woken == loop._woken
        assert np.array_equal(array.awake, loop.awake)
        assert array._doze_until == loop._doze_until
        woken += len(loop._woken)
    assert woken > 200
