"""The action scaling: every forward map and its inverse round-trip, and hit the documented ends."""

import numpy as np
import pytest

from auv_formation_env.task import actions

LIMITS = {"max_speed": 2.5, "max_yaw_rate": np.radians(12.0), "max_heave_rate": 0.4}
FINS = {"rudder_max": np.radians(15.0), "stern_max": np.radians(15.0), "rpm_max": 1525.0}


@pytest.fixture
def unit_actions(rng):
    return rng.uniform(-1, 1, size=(4, 5, 3))


def test_velocity_level_round_trips(unit_actions):
    setpoint = actions.velocity_setpoint(unit_actions, **LIMITS)
    np.testing.assert_allclose(actions.velocity_action(setpoint, **LIMITS), unit_actions,
                               rtol=0, atol=1e-14)


def test_velocity_level_ends_are_the_documented_limits():
    ends = actions.velocity_setpoint(np.array([[-1.0, -1, -1], [1, 1, 1]]), **LIMITS)
    np.testing.assert_allclose(ends, [[0.0, -LIMITS["max_yaw_rate"], -0.4],
                                      [2.5, LIMITS["max_yaw_rate"], 0.4]])


def test_actuator_level_round_trips_and_ends(unit_actions):
    command = actions.actuator_command(unit_actions, **FINS)
    np.testing.assert_allclose(actions.actuator_action(command, **FINS), unit_actions,
                               rtol=0, atol=1e-14)
    ends = actions.actuator_command(np.array([-1.0, 1.0, -1.0]), **FINS)
    np.testing.assert_allclose(ends, [-FINS["rudder_max"], FINS["stern_max"], 0.0])


def test_point_velocity_action_makes_the_tracking_yield_the_acceleration(rng):
    velocity = rng.normal(size=(6, 3))
    acceleration = rng.normal(size=(6, 3))
    action = actions.point_velocity_action(velocity, acceleration, max_speed=3.0)
    realised = actions.point_command(action, velocity, "velocity", max_acceleration=2.0,
                                     max_speed=3.0)
    np.testing.assert_allclose(realised, acceleration, rtol=0, atol=1e-12)


def test_point_acceleration_level_is_a_scaling(unit_actions):
    out = actions.point_command(unit_actions, np.zeros_like(unit_actions), "acceleration",
                                max_acceleration=2.0, max_speed=3.0)
    np.testing.assert_array_equal(out, unit_actions * 2.0)
