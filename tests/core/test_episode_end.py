"""An episode that ends early says so, in every output (issue 17): how (ended_by), when
(end_time, steps) and who (the colliding pair, or the vehicles that left the region)."""

import numpy as np
import pytest

import auv_formation_env as afe
from auv_formation_env.app.simulation import episode_metrics, run_episode, run_episodes
from auv_formation_env.environment import ENDINGS
from auv_formation_env.task.scenario import get_scenario

#: The paper's §4.1 setting on REMUS 100 vehicles, as a new user wrote it: the vehicles collide.
REMUS_TRIAL = dict(model="fossen6dof", action_level="acceleration", initial_speed=1.5,
                   initial_depth=20.0, follower_spread=8.0, duration=60.0,
                   delay={"kind": "constant", "tau": 0.5}, reference={"speed": 1.5},
                   terminate_on_collision=True, collision_distance=0.5)


def last_infos(env, seed=0, action=0.0):
    env.reset(seed=seed)
    infos = {}
    while env.agents:
        _, _, _, _, infos = env.step({a: np.full(3, action) for a in env.agents})
    return infos


def test_the_horizon_is_said_in_the_last_infos():
    infos = last_infos(afe.parallel_env("paper-homogeneous", duration=1.0))
    for info in infos.values():
        assert ENDINGS[info["ended_by"]] == "horizon" and info["steps"] == 20
        assert info["end_time"] == pytest.approx(1.0)


def test_leaving_the_region_is_said_in_the_last_infos():
    infos = last_infos(afe.parallel_env("paper-homogeneous", region_radius=13.0), seed=3)
    info = infos["follower_0"]
    assert ENDINGS[info["ended_by"]] == "left_region" and info["steps"] == 1


@pytest.mark.slow
def test_a_collision_is_said_with_its_time_and_pair():
    from auv_formation_env.app.policies import resolve_policy

    env = afe.parallel_env("paper-homogeneous", **REMUS_TRIAL)
    infos = last_infos(env, action=0.0)
    info = infos["follower_0"]
    if ENDINGS[info["ended_by"]] == "collision":  # zero actions may or may not collide
        assert set(info["collision_pair"]) <= set(range(4)) | {-1}

    scenario = get_scenario("paper-homogeneous", **REMUS_TRIAL)
    policy = resolve_policy("predictor", 4, scenario.max_acceleration, scenario)
    episode = run_episode(afe.parallel_env(scenario), policy, 0)
    assert episode.ended_by == "collision"
    assert episode.end_time == pytest.approx(8.2) and episode.steps == 164
    assert episode.end_detail == ("follower_0", "follower_1")
    metrics = episode_metrics(episode, scenario.dt, scenario.success_threshold)
    assert metrics["converged"] is None and metrics["ended_by"] == "collision"
    # the batched runner says the same
    (batched,) = run_episodes(scenario, resolve_policy("predictor", 4,
                                                       scenario.max_acceleration, scenario), [0])
    assert (batched.ended_by, batched.steps, batched.end_detail) == (
        "collision", 164, ("follower_0", "follower_1"))


def test_vec_env_terminal_infos_say_how_each_world_ended():
    pytest.importorskip("stable_baselines3")
    venv = afe.vector.make_vec_env("paper-homogeneous", n_envs=8, seed=3, region_radius=13.0,
                                   duration=0.5)
    venv.reset()
    seen = set()
    for _ in range(10):
        _, _, dones, infos = venv.step(np.zeros((32, 3)))
        for k in np.nonzero(dones)[0]:
            assert type(infos[k]["ended_by"]) is int  # one type everywhere: the ParallelEnv's
            seen.add(ENDINGS[infos[k]["ended_by"]])
            assert infos[k]["steps"] >= 1 and infos[k]["end_time"] > 0
    assert seen == {"left_region", "horizon"}


def test_simulate_says_how_the_episode_ended_in_json_csv_and_stderr(tmp_path, capsys):
    import json

    from auv_formation_env.app.cli import main
    from auv_formation_env.task.scenario import save_toml

    path = tmp_path / "trial.toml"
    save_toml(get_scenario("paper-homogeneous", **REMUS_TRIAL), path)
    assert main(["simulate", "--scenario", str(path), "--policy", "predictor", "--json",
                 "--out", str(tmp_path / "out")]) == 0
    captured = capsys.readouterr()
    result = json.loads(captured.out)
    assert result["ended_by"] == "collision" and result["steps"] == 164
    assert result["end_time"] == pytest.approx(8.2) and result["converged"] is None
    assert result["end_detail"] == ["follower_0", "follower_1"]
    # (on a first run with the numba backend, a line saying the kernels compile comes first)
    warning = [line for line in captured.err.strip().splitlines() if "compiling" not in line]
    assert len(warning) == 1 and "ended before the horizon (60 s)" in warning[0]
    assert "collision between follower_0 and follower_1" in warning[0]
    # the trajectories are a plain CSV; how the episode ended is in metrics.json beside it
    lines = (tmp_path / "out" / "trajectories.csv").read_text().splitlines()
    assert lines[0] == "t,vehicle,x,y,z,vx,vy,vz,slot_x,slot_y,slot_z"
    assert len(lines) == 1 + 165 * 5  # the start and 164 steps, leader and four followers
    saved = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert (saved["ended_by"], saved["steps"]) == ("collision", 164)
    # an episode that reaches the horizon says so too, and warns of nothing
    assert main(["simulate", "--policy", "predictor", "--duration", "2", "--json"]) == 0
    captured = capsys.readouterr()
    result = json.loads(captured.out)
    assert result["ended_by"] == "horizon" and result["steps"] == 40
    assert isinstance(result["converged"], bool)
    assert not [line for line in captured.err.splitlines() if "compiling" not in line]
