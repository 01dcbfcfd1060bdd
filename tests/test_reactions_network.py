"""Networks: equation parsing, validation, arrays, TOML files."""

from __future__ import annotations

import numpy as np
import pytest

from reactions.errors import NetworkError, ReactionsError
from reactions.network import (
    ReactionNetwork,
    Species,
    load_network,
    make_reaction,
    network_from_dict,
    network_to_toml,
    parse_equation,
)


def test_parse_equations():
    assert parse_equation("1 + 2 -> 5") == ((("1", 1), ("2", 1)), (("5", 1),))
    assert parse_equation("2 A -> C") == ((("A", 2),), (("C", 1),))
    assert parse_equation("A + A -> C") == ((("A", 2),), (("C", 1),))
    assert parse_equation("  X->Y + 3 Z ") == ((("X", 1),), (("Y", 1), ("Z", 3)))


@pytest.mark.parametrize(
    "equation",
    [
        "1 + 2 5",
        "1 + 2 -> -> 5",
        "A + -> B",
        " -> B",
        "A ->",
        "A <-> B",
        "2 3 A -> B",
        "A* -> B",
        "0 A -> B",
    ],
)
def test_malformed_equations(equation):
    with pytest.raises(NetworkError) as err:
        make_reaction(equation, 1.0)
    assert repr(equation.strip())[1:-1] in str(err.value) or equation.strip() in str(err.value)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize("rate", [-1.0, float("nan"), float("inf"), "fast"])
def test_bad_rates(rate):
    with pytest.raises(NetworkError, match="A -> B"):
        make_reaction("A -> B", rate)


def test_unknown_species_named():
    with pytest.raises(NetworkError, match=r"'A \+ Q -> B'.*unknown species 'Q'"):
        ReactionNetwork(["A", "B"], [("A + Q -> B", 1.0)])


def test_bad_initial_counts():
    with pytest.raises(NetworkError, match="-3"):
        ReactionNetwork(["A", "B"], [("A -> B", 1.0)], {"A": -3})
    with pytest.raises(NetworkError, match=r"2\.5"):
        ReactionNetwork(["A", "B"], [("A -> B", 1.0)], {"A": 2.5})
    with pytest.raises(NetworkError, match="unknown species 'Z'"):
        ReactionNetwork(["A", "B"], [("A -> B", 1.0)], {"Z": 1})
    with pytest.raises(NetworkError, match="duplicate"):
        ReactionNetwork(["A", "A"], [("A -> A", 1.0)])
    with pytest.raises(NetworkError, match="no reactions"):
        ReactionNetwork(["A"], [])


def test_errors_are_value_errors():
    assert issubclass(NetworkError, ReactionsError)
    assert issubclass(NetworkError, ValueError)


def test_arrays_and_propensities():
    net = ReactionNetwork(
        [Species("A", 5), Species("B", 3), "C"],
        [("A + B -> C", 0.5), ("2 A -> C", 0.2), ("C -> A + B", 1.5)],
    )
    np.testing.assert_array_equal(net.initial, [5, 3, 0])
    np.testing.assert_array_equal(net.reactant_matrix, [[1, 1, 0], [2, 0, 0], [0, 0, 1]])
    np.testing.assert_array_equal(net.stoichiometry, [[-1, -1, 1], [-2, 0, 1], [1, 1, -1]])
    a = net.propensities(np.array([5, 3, 2]))
    np.testing.assert_allclose(a, [0.5 * 5 * 3, 0.2 * 5 * 4 / 2, 1.5 * 2])
    assert net.propensities(np.array([1, 0, 0]))[1] == 0.0  # one A cannot dimerise
    np.testing.assert_allclose(net.rate_law(np.array([5.0, 3, 2])), [7.5, 0.2 * 25 / 2, 3.0])


def test_conservation_laws_and_bounds():
    net = ReactionNetwork(["A", "B", "C"], [("A + B -> C", 1.0), ("C -> A + B", 1.0)],
                          {"A": 4, "B": 7})  # fmt: skip
    laws = net.conservation_laws()
    assert laws.shape == (2, 3)
    np.testing.assert_allclose(net.stoichiometry @ laws.T, 0, atol=1e-12)
    bounds = net.count_bounds()
    assert bounds[2] >= 4 and bounds[0] >= 4 and bounds[1] >= 7
    unbounded = ReactionNetwork(["A"], [("A -> 2 A", 1.0)], {"A": 1})
    assert unbounded.count_bounds() is None


def test_toml_round_trip(tmp_path):
    net = ReactionNetwork(["1", "2", "5"], [("1 + 2 -> 5", 0.01), ("5 -> 1 + 2", 0.5)],
                          {"1": 10, "2": 20})  # fmt: skip
    path = tmp_path / "net.toml"
    path.write_text(network_to_toml(net))
    back = load_network(path)
    assert back.species == net.species
    np.testing.assert_array_equal(back.initial, net.initial)
    np.testing.assert_array_equal(back.rates, net.rates)
    np.testing.assert_array_equal(back.stoichiometry, net.stoichiometry)


def test_readme_network_format(tmp_path):
    path = tmp_path / "n.toml"
    path.write_text('[initial]\n"1" = 10\n"2" = 20\n\n[[reactions]]\n'
                    'equation = "1 + 2 -> 5"\nrate = 0.01\n')  # fmt: skip
    net = load_network(path)
    assert net.species == ("1", "2", "5")
    assert net.initial_counts() == {"1": 10, "2": 20, "5": 0}


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("[initial\n", "not valid TOML"),
        ('[initial]\n"1" = 3\n', "at least one"),
        ('[[reactions]]\nequation = "A -> B"\n', "both 'equation' and 'rate'"),
        ('[[reactions]]\nequation = "A -> B"\nrate = "x"\n', "not a number"),
        ('[[reactions]]\nequation = "A -> B"\nrate = -2.0\n', "-2.0"),
        ('[[reactions]]\nequation = "A + -> B"\nrate = 1.0\n', "malformed"),
        ('[initial]\nA = -1\n[[reactions]]\nequation = "A -> B"\nrate = 1.0\n', "-1"),
        (
            '[initial]\nQ = 1\n[[reactions]]\nequation = "A -> B"\nrate = 1.0\n',
            "unknown species 'Q'",
        ),
        ('colour = 1\n[[reactions]]\nequation = "A -> B"\nrate = 1.0\n', "unknown keys"),
        ('[[reactions]]\nequation = "A -> B"\nrate = 1.0\nspeed = 2\n', "unknown keys"),
    ],
)
def test_bad_files(tmp_path, text, match):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(NetworkError, match=match) as err:
        load_network(path)
    assert "\n" not in str(err.value)


def test_missing_file(tmp_path):
    with pytest.raises(NetworkError, match="not found"):
        load_network(tmp_path / "nope.toml")


def test_from_dict_and_with_rates():
    net = network_from_dict({"initial": {"A": 2}, "reactions": [
        {"equation": "A -> B", "rate": 1.0, "name": "decay"}]})  # fmt: skip
    assert net.reactions[0].name == "decay"
    faster = net.with_rates([3.0])
    assert faster.rates[0] == 3.0 and net.rates[0] == 1.0
    with pytest.raises(NetworkError):
        net.with_rates([1.0, 2.0])
