"""Autopilots of the 6-DoF model: feed-forward exactness and closed-loop step responses."""

import numpy as np
import pytest

from auv_formation_env.dynamics import fossen6dof as f
from auv_formation_env.dynamics.autopilot import (
    AutopilotGains,
    autopilot_command,
    steady_rpm,
)
from auv_formation_env.dynamics.integrate import rk4_step
from auv_formation_env.dynamics.maneuver import STEP_TESTS, step_response, step_responses
from auv_formation_env.dynamics.vehicles import REMUS100, REMUS600_SCALED

# One worker runs the whole module: its module-scoped fixture `responses` is built once.
pytestmark = pytest.mark.xdist_group("test_autopilot")


@pytest.mark.slow
@pytest.mark.parametrize("spec", [REMUS100, REMUS600_SCALED], ids=lambda s: s.name)
def test_feed_forward_rpm_gives_the_requested_speed_open_loop(spec):
    speeds = np.array([0.8, 1.5, 2.0])
    params = f.Fossen6DofParams.from_specs([spec] * 3)
    command = np.stack([np.zeros(3), np.zeros(3), steady_rpm(params, speeds)], axis=-1)[None]
    state = f.initial_state((1, 3))
    for _ in range(2400):
        state = rk4_step(f.derivative, state, command, params, 0.05, 1, f.normalise)
    np.testing.assert_allclose(state[0, :, f.STATE.index("u")], speeds, rtol=2e-3)


@pytest.fixture(scope="module")
def responses():
    """All five step tests, integrated as one batch (one vehicle per loop)."""
    return {r["loop"]: r for r in step_responses(REMUS100)}


@pytest.mark.slow
@pytest.mark.parametrize("loop", list(STEP_TESTS))
def test_step_responses_settle_without_large_overshoot(responses, loop):
    result = responses[loop]
    assert result["steady_error_percent"] < 1.0
    assert result["overshoot_percent"] < 15.0
    assert result["settling_time_5pct_s"] is not None and result["settling_time_5pct_s"] < 60


def test_integrators_do_not_wind_up_while_saturated():
    params = f.Fossen6DofParams.from_specs([REMUS100])
    state = f.initial_state((1, 1), surge=2.0, rpm=1200)
    setpoint = np.array([[[5.0, 1.0, 0.0]]])  # unreachable speed and yaw rate: both saturate
    integrators = np.zeros((1, 1, 3))
    command, after = autopilot_command(setpoint, state, integrators, params, AutopilotGains(), 0.1)
    assert command[0, 0, 2] == pytest.approx(1525.0)
    assert command[0, 0, 0] == pytest.approx(np.radians(15))
    assert after[0, 0, 0] == 0.0 and after[0, 0, 1] == 0.0


def test_gains_are_validated():
    with pytest.raises(ValueError, match="speed_kp"):
        AutopilotGains(speed_kp=-1.0)


@pytest.mark.slow
def test_the_predictor_forms_paper_remus():
    """The §4.1 setting on four REMUS 100s (6-DoF through the autopilots), tau = 0.5 s: the
    predictor holds the formation within 0.2 m after 60 s (measured: 0.07-0.12 m at 120 s)."""
    from auv_formation_env.app.policies import resolve_policy
    from auv_formation_env.app.simulation import episode_metrics, run_episode
    from auv_formation_env.environment import AUVFormationEnv
    from auv_formation_env.task.scenario import get_scenario

    scenario = get_scenario("paper-remus", duration=60.0)
    assert (scenario.model, scenario.topology.kind, scenario.delay.tau) == ("fossen6dof",
                                                                           "paper", 0.5)
    policy = resolve_policy("predictor", scenario.neighbour_slots, scenario.max_acceleration,
                            scenario)
    episode = run_episode(AUVFormationEnv(scenario), policy, seed=0)
    metrics = episode_metrics(episode, scenario.dt, scenario.success_threshold)
    assert metrics["converged"]
    assert metrics["final_formation_error"] < 0.2
    assert metrics["min_separation"] > scenario.collision_distance


def test_a_batched_step_test_equals_the_test_run_alone():
    alone = step_response(REMUS100, "heading", duration=10.0)
    batched = step_responses(REMUS100, ["depth", "heading"], duration=10.0)[1]
    assert batched == alone
