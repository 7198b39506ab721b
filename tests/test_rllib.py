"""The environment through RLlib's PettingZoo wrapper: a short PPO run (optional: skipped unless
``ray[rllib]`` is installed, which pins gymnasium 1.2.2; the core's requirement admits it)."""

import pytest

pytest.importorskip("ray.rllib")

import auv_formation_env as afe


def test_rllib_ppo_runs_on_the_parallel_env():
    import ray
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv
    from ray.tune.registry import register_env

    register_env("auv_formation",
                 lambda _: ParallelPettingZooEnv(afe.parallel_env("paper-homogeneous",
                                                                  duration=3.0)))
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        config = (
            PPOConfig()
            .environment("auv_formation")
            .multi_agent(policies={"shared"},
                         policy_mapping_fn=lambda agent_id, *args, **kwargs: "shared")
            .env_runners(num_env_runners=0)
            .training(train_batch_size=240, minibatch_size=60, num_epochs=1)
            .debugging(seed=0)
        )
        algo = config.build_algo()
        result = algo.train()
        algo.stop()
    finally:
        ray.shutdown()
    assert result["num_env_steps_sampled_lifetime"] >= 240
