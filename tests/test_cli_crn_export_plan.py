"""``crn export --plan``: a plan's network exported, and read back as a network file."""

import os
import stat

from experiments import plans_dir
from experiments.cli import main
from reactions.network import load_network


def test_export_from_a_plan_writes_files_that_read_back(tmp_path, capsys):
    plan = plans_dir() / "chain3.toml"
    sbml, toml = tmp_path / "chain.xml", tmp_path / "chain.toml"
    assert main(["crn", "export", "--plan", str(plan), "--puzzles", "2", "--model", "robot",
                 "--robots", "3", "--sbml", str(sbml), "--toml", str(toml)]) == 0
    assert "export: wrote" in capsys.readouterr().out
    a, b = load_network(sbml), load_network(toml)
    assert a.species == b.species and "abc" in a.species
    mask = os.umask(0)
    os.umask(mask)
    for path in (sbml, toml):  # a file's usual permissions, not a temporary file's 0600
        assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~mask
