"""Scenarios: bad configuration names the field and what is allowed, TOML round trips, overrides."""

import pytest

import auv_formation_env as afe
from auv_formation_env.task.scenario import PRESETS, get_scenario, load_toml, save_toml


@pytest.mark.parametrize(
    "kwargs, fragment",
    [
        ({"scenario": "paper-nope"}, "allowed: paper-homogeneous"),
        ({"speling": 3}, "unknown key speling; allowed: name"),
        ({"delay": {"kind": "constant", "tua": 1}}, "unknown key tua"),
        ({"neighbour_slots": 2}, "neighbour_slots: got 2; allowed: at least the largest"),
        ({"formation": {"offsets": [[1, 0, 0]] * 3}}, "formation.offsets: got 3 slots"),
        ({"delay": {"kind": "constant", "tau": -1}}, "tau"),
        ({"model": "submarine"}, "model"),
        ({"action_level": "actuator"}, "actuator only with fossen6dof"),
    ],
)
def test_bad_configuration_raises_with_allowed_values(kwargs, fragment):
    with pytest.raises(ValueError, match=fragment):
        env = afe.parallel_env(**kwargs)
        env.reset(seed=0)

def test_scenario_round_trips_through_toml(tmp_path):
    for name, scenario in PRESETS.items():
        path = tmp_path / f"{name}.toml"
        save_toml(scenario, path)
        assert load_toml(path) == scenario
    path.write_text("n_followers = 4\nwarp_drive = true\n")
    with pytest.raises(ValueError, match="unknown key warp_drive"):
        load_toml(path)

def test_overrides_replace_fields_and_sections():
    s = get_scenario("paper-homogeneous", dt=0.1, delay={"tau": 0.3})
    assert s.dt == 0.1 and s.delay.kind == "constant" and s.delay.tau == 0.3


def test_a_model_change_with_vehicle_keys_starts_the_vehicle_section_afresh():
    """The old model's [vehicle] keys are not carried over to the new model (they were, so the
    kinematic model's lambda_r reached the 6-DoF fleet's section and was refused)."""
    from auv_formation_env.task.scenario import get_scenario

    s = get_scenario("paper-homogeneous", model="fossen6dof", vehicle={"vehicles": ["remus100"]})
    assert s.model == "fossen6dof"
    assert get_scenario("paper-remus").vehicle == s.vehicle
