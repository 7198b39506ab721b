"""How users write code against the package, checked by mypy and pyright with zero errors
(``tests/test_typing.py``). Type checkers only: nothing here runs in the suite."""

from __future__ import annotations

import numpy as np

import auv_formation_env as afe
from auv_formation_env.baselines import Policy, make_policy
from auv_formation_env.environment import AUVFormationEnv
from auv_formation_env.envs import paper_homogeneous_v1, paper_remus_v2
from auv_formation_env.vector import AUVFormationVecEnv, make_vec_env


def first_episode() -> float:
    env: AUVFormationEnv = afe.parallel_env("paper-homogeneous", delay={"kind": "constant",
                                                                        "tau": 0.5})
    policy: Policy = make_policy("predictor", slots=env.scenario.neighbour_slots)
    observations, infos = env.reset(seed=0)
    while env.agents:
        actions, _ = policy.predict(observations)
        observations, _, _, _, infos = env.step(actions)
    errors: list[float] = [float(info["formation_error"]) for info in infos.values()]
    return max(errors)


def versioned_modules() -> tuple[str, int]:
    env = paper_homogeneous_v1.parallel_env(duration=2.0)
    remus: AUVFormationEnv = paper_remus_v2.parallel_env()
    space = env.observation_space(env.possible_agents[0])
    assert space.shape is not None
    return remus.scenario.name or "", paper_remus_v2.VERSION + int(space.shape[0])


def vector_env() -> int:
    venv: AUVFormationVecEnv = make_vec_env("paper-homogeneous", n_envs=2, seed=0)
    same: AUVFormationVecEnv = afe.vector.make_vec_env("paper-homogeneous", n_envs=2)
    observation = venv.reset()
    actions = np.zeros((venv.num_envs, 3), dtype=np.float32)
    venv.step(actions)
    v1_venv: AUVFormationVecEnv = paper_homogeneous_v1.vec_env(n_envs=2, seed=0)
    return int(np.asarray(observation).shape[0]) + same.num_envs + v1_venv.num_envs


def scenarios() -> list[str]:
    scenario: afe.Scenario = afe.get_scenario("paper-remus", duration=10.0)
    return [scenario.model, *afe.PRESETS]
