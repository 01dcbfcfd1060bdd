"""SBML exchange: export, import, round trips through the crn command, GillesPy2, bad files."""

from __future__ import annotations

import re
import tomllib

import numpy as np
import pytest

from experiments import cli
from reactions.builders import planned_network, stochastic_network
from reactions.errors import NetworkError
from reactions.network import (
    ReactionNetwork,
    load_network,
    make_reaction,
    network_from_dict,
    network_to_toml,
)
from reactions.ode import solve_ode
from reactions.plan import report_plan
from reactions.sbml import network_from_sbml, network_to_sbml, read_sbml, write_sbml
from reactions.ssa import time_grid

libsbml = pytest.importorskip("libsbml", reason="python-libsbml is a dependency; not installed")


def _networks() -> dict[str, ReactionNetwork]:
    """A planned and a reversible plan network, and one with dimer/trimer steps and odd names."""
    odd = ReactionNetwork(
        ["A", "B", "1", "R1", "k_R1", "S_1"],
        [
            ("2 A + 1 -> B", 0.0123456789012345678),
            ("B -> 2 A + 1", 1 / 3),
            ("3 R1 -> k_R1 + S_1", 0.1),
            make_reaction("k_R1 + S_1 -> 3 R1", 0.7, 'undo "trimer"'),
        ],
        {"A": 30, "1": 20, "R1": 9},
    )
    reserved = ReactionNetwork(
        ["time", "pi", "e", "lambda"],
        [("time + pi -> e", 0.2), ("e -> lambda", 0.3)],
        {"time": 8, "pi": 5},
    )
    return {
        "planned": planned_network(report_plan(), 20, 0.01),
        "reversible": stochastic_network(report_plan(), 20, 0.4, 0.0137, 0.021),
        "odd": odd,
        "reserved": reserved,
    }


def _same(a: ReactionNetwork, b: ReactionNetwork) -> None:
    assert a.species == b.species
    assert a.initial_counts() == b.initial_counts()
    assert [r.equation for r in a.reactions] == [r.equation for r in b.reactions]
    assert [r.name for r in a.reactions] == [r.name for r in b.reactions]
    assert a.rates.tolist() == b.rates.tolist()  # bit for bit


@pytest.mark.parametrize("name", ["planned", "reversible", "odd", "reserved"])
def test_round_trip_keeps_network_and_ode_solution(name, tmp_path):
    net = _networks()[name]
    path = write_sbml(net, tmp_path / f"{name}.xml")
    back = read_sbml(path)
    _same(net, back)
    times = time_grid(300.0, 31)
    np.testing.assert_array_equal(solve_ode(back, times).counts, solve_ode(net, times).counts)
    assert load_network(path).rates.tolist() == net.rates.tolist()  # load_network reads SBML too
    _same(net, network_from_dict(tomllib.loads(network_to_toml(back))))  # labels with quotes too


def test_export_is_valid_sbml():
    for net in _networks().values():
        doc = libsbml.readSBMLFromString(network_to_sbml(net))
        assert doc.getLevel() == 3 and doc.getVersion() == 1
        doc.checkConsistency()  # units included
        issues = [doc.getError(i) for i in range(doc.getNumErrors())]
        assert not [e for e in issues if e.getSeverity() >= libsbml.LIBSBML_SEV_ERROR]
        # the only remark: a literal factorial (``/ 2``) carries no unit; GillesPy2 cannot
        # read numbers with units, so the export leaves them bare
        assert {e.getErrorId() for e in issues} <= {99505}
        model = doc.getModel()
        ids = [model.getSpecies(i).getId() for i in range(model.getNumSpecies())]
        names = [model.getSpecies(i).getName() for i in range(model.getNumSpecies())]
        assert names == list(net.species) and len(set(ids)) == len(ids)
        for i in range(model.getNumSpecies()):
            sp = model.getSpecies(i)
            assert sp.getHasOnlySubstanceUnits() and not sp.getBoundaryCondition()
            assert sp.getInitialAmount() == net.initial[i]
        for j, r in enumerate(net.reactions):
            par = model.getParameter(f"k_R{j + 1}")
            assert par.getConstant() and par.getValue() == pytest.approx(r.rate, rel=1e-14)


def test_kinetic_law_is_the_rate_equation_in_counts():
    net = _networks()["odd"]
    doc = libsbml.readSBMLFromString(network_to_sbml(net))
    laws = [
        libsbml.formulaToL3String(doc.getModel().getReaction(j).getKineticLaw().getMath())
        for j in range(net.n_reactions)
    ]
    assert laws[0] == "k_R1 * A * A * S_1 / 2"
    assert laws[1] == "k_R2 * B"
    assert laws[2] == "k_R3 * R1_ * R1_ * R1_ / 6"


def test_cli_export_then_solve_gives_identical_bytes(tmp_path):
    net = _networks()["reversible"]
    toml = tmp_path / "net.toml"
    toml.write_text(network_to_toml(net))
    xml, back = tmp_path / "net.xml", tmp_path / "back.toml"
    assert cli.main(["crn", "export", "--network", str(toml), "--sbml", str(xml)]) == 0
    assert cli.main(["crn", "export", "--network", str(xml), "--toml", str(back)]) == 0
    assert back.read_text() == toml.read_text()
    outs = {}
    for method in ("ode", "lna", "ssa"):
        for src in (toml, xml):
            out = tmp_path / f"{method}-{src.suffix[1:]}"
            argv = ["crn", method, "--network", str(src), "--t-end", "200", "--points", "11",
                    "--trajectories", "20", "--seed", "4", "--out", str(out)]  # fmt: skip
            assert cli.main(argv) == 0
            outs[method, src.suffix] = (out / "moments.csv").read_bytes()
        assert outs[method, ".toml"] == outs[method, ".xml"]


IMPORTED = """<?xml version="1.0" encoding="UTF-8"?>
<sbml xmlns="http://www.sbml.org/sbml/level2/version4" level="2" version="4">
  <model id="dimer">
    <listOfCompartments><compartment id="cell" size="2"/></listOfCompartments>
    <listOfSpecies>
      <species id="M" name="monomer" compartment="cell" initialConcentration="10"/>
      <species id="D" name="dimer" compartment="cell" initialAmount="0"
               hasOnlySubstanceUnits="true"/>
    </listOfSpecies>
    <listOfReactions>
      <reaction id="bind" reversible="true">
        <listOfReactants><speciesReference species="M" stoichiometry="2"/></listOfReactants>
        <listOfProducts><speciesReference species="D"/></listOfProducts>
        <kineticLaw>
          <math xmlns="http://www.w3.org/1998/Math/MathML">
            <apply><minus/>
              <apply><times/><ci>kf</ci>
                <apply><power/><ci>M</ci><cn type="integer">2</cn></apply><ci>cell</ci>
              </apply>
              <apply><times/><ci>kr</ci><ci>D</ci></apply>
            </apply>
          </math>
          <listOfParameters>
            <parameter id="kf" value="0.3"/><parameter id="kr" value="0.1"/>
          </listOfParameters>
        </kineticLaw>
      </reaction>
    </listOfReactions>
  </model>
</sbml>
"""


def test_import_concentrations_local_parameters_and_reversible_law():
    net = network_from_sbml(IMPORTED, "dimer.xml")
    assert net.species == ("monomer", "dimer")
    assert net.initial_counts() == {"monomer": 20, "dimer": 0}  # 10 per volume x 2
    assert [r.equation for r in net.reactions] == ["2 monomer -> dimer", "dimer -> 2 monomer"]
    assert [r.name for r in net.reactions] == ["bind_forward", "bind_reverse"]
    # kf (n/V)^2 V = (kf / 2) n^2 = k n^2 / 2!  ->  k = kf
    np.testing.assert_allclose(net.rates, [0.3, 0.1], rtol=1e-15)


def _bad(base: str, old: str, new: str) -> str:
    assert old in base
    return base.replace(old, new)


BAD_FILES = {
    "not_xml": ("hello, not a model", "not valid SBML"),
    "not_sbml": ("<?xml version='1.0'?><root/>", "not valid SBML"),
    "truncated": (IMPORTED[: len(IMPORTED) // 2], "not valid SBML"),
    "michaelis_menten": (
        _bad(IMPORTED, "<minus/>", "<divide/>"),
        "reaction 'bind' has kinetic law 'kf * M^2 * cell / (kr * D)' (species powers M^2, D^-1,",
    ),
    "wrong_powers": (
        _bad(IMPORTED, '<cn type="integer">2</cn>', "<cn>3</cn>"),
        "(species powers M^3, stoichiometry M^2); crn reads mass action",
    ),
    "infinite_rate": (_bad(IMPORTED, 'value="0.1"', 'value="INF"'), "(parameter 'kr' is inf)"),
    "fractional_count": (_bad(IMPORTED, 'initialAmount="0"', 'initialAmount="2.5"'), "2.5"),
    "rules": (
        _bad(
            IMPORTED,
            "<listOfReactions>",
            '<listOfParameters><parameter id="g" '
            'constant="false"/></listOfParameters><listOfRules><assignmentRule variable="g">'
            '<math xmlns="http://www.w3.org/1998/Math/MathML"><cn>1</cn></math>'
            "</assignmentRule></listOfRules><listOfReactions>",
        ),
        "1 rules",
    ),
    "source": (
        re.sub(
            r"<math.*</math>",
            '<math xmlns="http://www.w3.org/1998/Math/MathML"><ci>kf</ci></math>',
            _bad(
                IMPORTED,
                '<listOfReactants><speciesReference species="M" '
                'stoichiometry="2"/></listOfReactants>',
                "",
            ),
            flags=re.S,
        ),
        "no reactants",
    ),
    "boundary": (
        _bad(IMPORTED, 'name="dimer"', 'name="dimer" boundaryCondition="true"'),
        "boundary",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_bad_sbml_is_one_line_exit_2_nothing_written(case, tmp_path, capsys):
    text, expected = BAD_FILES[case]
    path = tmp_path / f"{case}.xml"
    path.write_text(text)
    with pytest.raises(NetworkError, match=r"mass action|SBML|2\.5|rules|reactants|boundary"):
        read_sbml(path)
    capsys.readouterr()
    out = tmp_path / "out"
    argv = ["crn", "ode", "--network", str(path), "--t-end", "5", "--points", "3",
            "--out", str(out)]  # fmt: skip
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: ") and "Traceback" not in err
    assert expected in err and str(path) in err
    assert not out.exists()
    target = tmp_path / "copy.toml"
    assert cli.main(["crn", "export", "--network", str(path), "--toml", str(target)]) == 2
    assert not target.exists()


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["crn", "export", "--network", "{net}"], "--sbml OUT.xml and/or --toml"),
        (["crn", "export", "--network", "{net}", "--sbml", "{tmp}"], "is a folder"),
        (
            ["crn", "export", "--network", "{net}", "--sbml", "{tmp}/no/such/x.xml"],
            "does not exist",
        ),
        (["crn", "export", "--network", "{net}", "--out", "{tmp}/o"], "--out not used"),
        (["crn", "ode", "--network", "{net}", "--sbml", "{tmp}/x.xml"], "--sbml only with export"),
        (["crn", "ode", "--network", "{net}", "--points", "3"], "required: --t-end, --out"),
        (
            ["crn", "export", "--network", "{tmp}/missing.xml", "--sbml", "{tmp}/x.xml"],
            "does not exist; valid: a UTF-8 TOML or SBML file",
        ),
    ],
)
def test_export_usage_errors(argv, match, tmp_path, capsys):
    net = tmp_path / "net.toml"
    net.write_text(network_to_toml(_networks()["planned"]))
    argv = [a.format(net=net, tmp=tmp_path) for a in argv]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and match in err
    assert not (tmp_path / "x.xml").exists()


def test_gillespy2_imports_our_sbml_and_solves_the_same_ode(tmp_path):
    gillespy2 = pytest.importorskip(
        "gillespy2", reason="GillesPy2 not installed (pip install 'swarm-assembly[bench]')"
    )
    times = time_grid(300.0, 31)
    for name, net in _networks().items():
        path = write_sbml(net, tmp_path / f"{name}.xml")
        model, errors = gillespy2.import_SBML(str(path))
        assert model is not None and not errors, errors
        model.timespan(times)
        result = model.run(solver=gillespy2.ODESolver)[0]
        doc = libsbml.readSBMLFromFile(str(path))  # keep the document alive while reading ids
        ids = [doc.getModel().getSpecies(i).getId() for i in range(net.n_species)]
        theirs = np.column_stack([result[i] for i in ids])
        ours = solve_ode(net, times).counts
        np.testing.assert_allclose(theirs, ours, rtol=0, atol=1e-5 * ours.max())
