"""Scenario defaults, TOML loading and validation."""

import pytest

from abm.errors import ScenarioError
from abm.scenario import Faults, Scenario


def test_defaults_are_the_report_scenario():
    s = Scenario()
    assert s.robots == 4 and dict(s.pieces) == {"1": 1, "2": 2, "3": 1, "4": 1}
    assert s.strategy == "planned" and s.seed == 0 and s.duration_s == 1200.0
    assert s.possible == 1 and s.n_pieces == 5 and s.piece_types == ["1", "2", "2", "3", "4"]
    assert s.duration_ms == 1_200_000 - 1_200_000 % 32 and s.sample_interval_ms == 1000
    assert Scenario.from_toml(None) == s


def test_toml_and_overrides(tmp_path):
    plan = tmp_path / "plan.toml"
    plan.write_text('[plan]\nbase = ["a", "b"]\nbonds = ["a + b -> c"]\n')
    cfg = tmp_path / "s.toml"
    cfg.write_text(
        'robots = 6\npuzzles = 2\nplan = "plan.toml"\nduration_s = 60\n'
        "[faults]\npacket_loss = 0.1\n"
    )
    s = Scenario.from_toml(cfg, seed=3, robots=None)
    assert s.robots == 6 and s.seed == 3 and dict(s.pieces) == {"a": 2, "b": 2}
    assert s.faults == Faults(packet_loss=0.1) and s.possible == 2
    assert Scenario.from_toml(cfg, puzzles=0).n_pieces == 0


def test_pieces_table(tmp_path):
    cfg = tmp_path / "s.toml"
    cfg.write_text('[pieces]\n"1" = 2\n"2" = 4\n"3" = 1\n')
    with pytest.raises(ScenarioError, match=r"make no final product: no pieces of \['4'\]"):
        Scenario.from_toml(cfg)
    cfg.write_text('[pieces]\n"1" = 2\n"2" = 4\n"3" = 1\n"4" = 2\n')
    s = Scenario.from_toml(cfg)
    assert dict(s.pieces) == {"1": 2, "2": 4, "3": 1, "4": 2} and s.possible == 1


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("robotz = 3", "unknown scenario keys ['robotz']"),
        ("robots = 0", "robots=0 is invalid; valid: an integer in [1, 10000]"),
        ("robots = 100000", "robots=100000 is invalid; valid: an integer in [1, 10000]"),
        ("duration_s = 1e308", "duration_s=1e+308 is invalid"),
        ("duration_s = inf", "duration_s=inf is invalid"),
        ("[faults]\ndirection_noise = nan", "faults.direction_noise=nan"),
        ("[faults]\nbreakdown_rate = inf", "faults.breakdown_rate=inf"),
        ("detach_rate = -1.0", "detach_rate=-1.0"),
        ('robots = "four"', "robots='four'"),
        ("robots = 2.5", "robots=2.5"),
        ("puzzles = -1", "puzzles=-1"),
        ("duration_s = 0", "duration_s=0 is invalid"),
        ("duration_s = -5.0", "duration_s=-5.0"),
        ('strategy = "greedy"', "strategy='greedy' is unknown; valid: planned, stochastic"),
        ("arena_radius = -1.0", "arena_radius=-1.0"),
        ("seed = -2", "seed=-2"),
        ('[pieces]\n"9" = 1', "piece type '9' is unknown"),
        ("puzzles = 1\n[pieces]\n'1' = 1", "not both"),
        ("[faults]\npacket_loss = 2.0", "faults.packet_loss=2.0"),
        ("[faults]\nlaser = 1", "unknown [faults] keys ['laser']"),
        ("bond_prob = 1.5", "bond_prob=1.5"),
        ('plan = "missing.toml"', "cannot read plan file"),
        ("robots = = 3", "is not valid TOML"),
    ],
)
def test_bad_values_one_line(tmp_path, text, needle):
    cfg = tmp_path / "s.toml"
    cfg.write_text(text)
    with pytest.raises(ScenarioError) as err:
        Scenario.from_toml(cfg)
    msg = str(err.value)
    assert needle in msg and "\n" not in msg


def test_missing_file(tmp_path):
    with pytest.raises(ScenarioError, match="cannot read config file"):
        Scenario.from_toml(tmp_path / "nope.toml")


def test_bad_override():
    with pytest.raises(ScenarioError, match="robots=-3"):
        Scenario.from_toml(None, robots=-3)
    with pytest.raises(ScenarioError, match="unknown scenario keys"):
        Scenario.from_toml(None, colour="red")
