"""BenchMARL's Experiment runs MAPPO and IPPO on the task for a few iterations (optional: skips
where BenchMARL is not installed; it pins an older torchrl than the torchrl extra, so it lives in
an environment of its own, e.g. ``pip install benchmarl`` into a second venv)."""

import pytest

pytest.importorskip("benchmarl", reason="BenchMARL is not installed (it pins its own torchrl)")

from benchmarl.algorithms import IppoConfig, MappoConfig
from benchmarl.experiment import Experiment, ExperimentConfig
from benchmarl.models import MlpConfig

from auv_formation_env.torchrl import GROUP
from auv_formation_env.torchrl.benchmarl import AUVFormationTask
from auv_formation_env.validation import InputError


def tiny_config(folder) -> ExperimentConfig:
    config = ExperimentConfig.get_from_yaml()
    config.sampling_device = config.train_device = config.buffer_device = "cpu"
    config.max_n_iters = 2
    config.max_n_frames = None
    config.on_policy_collected_frames_per_batch = 160  # 4 worlds x 40 steps
    config.on_policy_n_envs_per_worker = 4
    config.on_policy_n_minibatch_iters = 2
    config.on_policy_minibatch_size = 80
    config.evaluation = False
    config.render = False
    config.loggers = ["csv"]
    config.create_json = False
    config.save_folder = str(folder)
    config.checkpoint_at_end = False
    return config


@pytest.mark.parametrize("algorithm", [MappoConfig, IppoConfig])
def test_an_experiment_runs_a_few_iterations(algorithm, tmp_path):
    task = AUVFormationTask.PAPER_HOMOGENEOUS.get_task(
        {"overrides": {"duration": 2.0}, "state": algorithm is MappoConfig})
    experiment = Experiment(task=task, algorithm_config=algorithm.get_from_yaml(),
                            model_config=MlpConfig.get_from_yaml(), seed=3,
                            config=tiny_config(tmp_path))
    experiment.run()
    assert experiment.n_iters_performed == 2
    assert experiment.total_frames == 2 * 160
    env = experiment.test_env if hasattr(experiment, "test_env") else None
    if env is not None:
        assert env.group_map == {GROUP: [f"follower_{i}" for i in range(4)]}
    # the task's log_info and the env's infos reach BenchMARL's logs, one row an iteration
    scalars = {p.name: p for p in tmp_path.rglob("scalars/*.csv")}
    for name in ("formation_error_at_end.csv", "collection_info_ended_by.csv",
                 "collection_agents_info_formation_error.csv"):
        assert name in scalars, name
    rows = [line.split(",") for line in
            scalars["formation_error_at_end.csv"].read_text().split()]
    assert [int(step) for step, _ in rows] == [0, 1] and all(float(v) > 0 for _, v in rows)


def test_the_task_refuses_unknown_config_keys_and_discrete_actions():
    with pytest.raises(InputError, match=r"^config: unknown key 'duration'; allowed: scenario"):
        AUVFormationTask.PAPER_REMUS.get_task({"duration": 2.0})
    task = AUVFormationTask.PAPER_REMUS.get_task()
    assert task.scenario == "paper-remus" and not task.supports_discrete_actions()
    with pytest.raises(InputError, match=r"^continuous_actions: got False"):
        task.get_env_fun(2, False, 0, "cpu")
    env = task.get_env_fun(2, True, 5, "cpu")()
    assert task.max_steps(env) == env.scenario.max_steps
    assert set(task.observation_spec(env)[GROUP].keys()) == {"observation"}
    assert "formation_error" in task.info_spec(env)[GROUP, "info"].keys()
    assert task.state_spec(env) is None
