"""One typed check of the scenario's fields, whatever the source: a TOML file and Python keyword
overrides meet the same rule and the same one-line message (field, value, what is allowed)."""

from __future__ import annotations

import pytest

from auv_formation_env.task.scenario import get_scenario, load_toml
from auv_formation_env.validation import InputError

# (overrides as Python keywords, the same as a TOML text, the message's start)
CASES = [
    ({"name": 3}, "name = 3", "scenario.name: got 3; allowed: a string"),
    ({"description": {"a": 1}}, "[description]\na = 1",
     "scenario.description: got {'a': 1}; allowed: a string"),
    ({"description": ["a"]}, 'description = ["a"]', "scenario.description: got ['a']"),
    ({"randomisation": {"tau_range": 0.5}}, "[randomisation]\ntau_range = 0.5",
     "randomisation.tau_range: got 0.5; allowed: a list of 2 numbers"),
    ({"randomisation": {"tau_range": "0 1"}}, '[randomisation]\ntau_range = "0 1"',
     "randomisation.tau_range: got '0 1'; allowed: a list of 2 numbers"),
    ({"randomisation": {"tau_range": [0, 1, 2]}}, "[randomisation]\ntau_range = [0, 1, 2]",
     "randomisation.tau_range: got "),
    ({"formation": {"offsets": [["a", "b", "c"]] * 4}},
     '[formation]\noffsets = [["a", "b", "c"], ["a", "b", "c"], ["a", "b", "c"], ["a", "b", "c"]]',
     "formation.offsets: got "),
    ({"formation": {"offsets": [[1, 2, 3], [1, 2], [1, 2, 3], [1, 2, 3]]}},
     "[formation]\noffsets = [[1, 2, 3], [1, 2], [1, 2, 3], [1, 2, 3]]",
     "formation.offsets: got "),
    ({"formation": {"depth_spacing": "1"}}, '[formation]\ndepth_spacing = "1"',
     "formation.depth_spacing: got '1'; allowed: a number"),
    ({"topology": {"kind": "random", "p": "0.5"}}, '[topology]\nkind = "random"\np = "0.5"',
     "topology.p: got '0.5'; allowed: a number"),
    ({"topology": {"switching": "random", "switching_pool": "ring"}},
     '[topology]\nswitching = "random"\nswitching_pool = "ring"',
     "topology.switching_pool: got 'ring'; allowed: a list of strings"),
    ({"topology": {"kind": "knn", "k": 100}}, '[topology]\nkind = "knn"\nk = 100',
     "topology.k: got 100 with n_followers 4; allowed: an integer in 1..4"),
    ({"reference": {"heading_deg": True}}, "[reference]\nheading_deg = true",
     "reference.heading_deg: got True; allowed: finite"),
    ({"period": "1"}, 'period = "1"', "scenario.period: got '1'; allowed: a number or none"),
]


@pytest.mark.parametrize(("overrides", "toml", "message"), CASES,
                         ids=[c[2].split(":")[0] + f"-{k}" for k, c in enumerate(CASES)])
def test_python_and_toml_give_one_message(overrides, toml, message, tmp_path):
    with pytest.raises(InputError) as from_python:
        get_scenario("paper-homogeneous", **overrides)
    path = tmp_path / "s.toml"
    path.write_text(toml + "\n")
    with pytest.raises(InputError) as from_file:
        load_toml(path)
    assert str(from_python.value).startswith(message), from_python.value
    assert str(from_file.value) == str(from_python.value)
    assert "\n" not in str(from_file.value)


def test_lists_become_tuples_and_good_values_pass():
    s = get_scenario("paper-homogeneous", name="mine", randomisation={"tau_range": [0, 2]},
                     formation={"offsets": [[0, 1, 0], [0, 2, 0], [0, 3, 0], [0, 4, 0]]})
    assert s.name == "mine"
    assert s.randomisation.tau_range == (0, 2)
    assert s.formation.offsets[1] == (0, 2, 0)
    assert get_scenario("paper-homogeneous", topology={"kind": "knn", "k": 4}).topology.k == 4


def test_knn_k_is_refused_in_a_switching_pool_as_well():
    with pytest.raises(InputError, match=r"^topology\.k: got 5 with n_followers 4"):
        get_scenario("paper-homogeneous", topology={"kind": "ring", "k": 5, "switching": "random",
                                                    "switching_pool": ["knn", "ring"]})


def test_a_latin1_byte_in_a_toml_file_is_named(tmp_path):
    path = tmp_path / "latin.toml"
    path.write_bytes(b'name = "caf\xe9"\n')
    with pytest.raises(InputError, match=r"byte 0xe9 at offset 11 is not UTF-8; allowed: a "
                                         r"UTF-8 TOML file"):
        load_toml(path)
