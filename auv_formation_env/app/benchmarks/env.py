"""Throughput of the environment: ParallelEnv env-steps/s at N = 4, 16, 64 followers and the SB3
VecEnv's agent-steps/s at n_envs x N = 4,096, for each vehicle model; plus the ParallelEnv under
the hybrid topology up to 1,000 followers (cost against agents + links).

Run: ``auv-formation bench [--json]``. Random actions are drawn once, not per step; each figure
is the best of three timed runs after a warm-up; one thread. The backend is the process default
(``AUV_FORMATION_BACKEND``, numba unless set; the result names it); ``bench --peers``
(:mod:`.peers`) times both backends beside MPE2.
"""

from __future__ import annotations

import time

import numpy as np

from ...dynamics.models import MODELS
from ...environment import AUVFormationEnv


def _scenario(model: str, n: int) -> dict:
    return dict(model=model, n_followers=n, topology={"kind": "ring"}, neighbour_slots=2,
                delay={"kind": "constant", "tau": 0.5}, duration=1e5,
                initial_speed=1.5 if model == "fossen6dof" else 5.0, initial_depth=20.0,
                region_radius=1e6, follower_spread=50.0, terminate_on_collision=False)


def _best(fn, steps: int, repeats: int = 3) -> float:
    fn(max(steps // 10, 1))
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        fn(steps)
        best = min(best, time.perf_counter() - start)
    return best


def parallel_env_rate(model: str, n: int, steps: int = 200, **extra) -> float:
    env = AUVFormationEnv("paper-homogeneous", **{**_scenario(model, n), **extra})
    return _env_rate(env, steps)


def _env_rate(env: AUVFormationEnv, steps: int) -> float:
    """Env-steps/s of a ParallelEnv under random actions, drawn once."""
    env.reset(seed=0)
    actions = {a: v for a, v in zip(env.agents, np.random.default_rng(0).uniform(
        -0.2, 0.2, (len(env.agents), 3)), strict=True)}

    def run(k):
        for _ in range(k):
            env.step(actions)

    return steps / _best(run, steps)


def vec_env_rate(model: str, slots: int = 4096, n: int = 4, steps: int = 30) -> float:
    from ...vector import make_vec_env

    venv = make_vec_env("paper-homogeneous", n_envs=slots // n, seed=0, **_scenario(model, n))
    venv.reset()
    actions = np.random.default_rng(0).uniform(-0.2, 0.2, (venv.num_envs, 3))

    def run(k):
        for _ in range(k):
            venv.step(actions)

    return steps * venv.num_envs / _best(run, steps)


def hybrid_scenario(n: int) -> dict:
    """The hybrid-graph case at about ``n`` followers: clusters of 50 (4 clusters below 100
    followers), every cluster's size as the neighbour slots, a grid formation, kinematic
    vehicles."""
    clusters = max(n // 50, 1) if n >= 100 else 4
    size = n // clusters
    return {**_scenario("kinematic", clusters * size), "n_followers": clusters * size,
            "topology": {"kind": "hybrid", "clusters": clusters, "cluster_size": size},
            "neighbour_slots": size, "formation": {"shape": "grid", "spacing": 15.0},
            "initial_layout": "around_slots", "follower_spread": 3.0}


def hybrid_rates(sizes=(48, 200, 1000), steps: int = 20) -> list[dict]:
    """ParallelEnv rates under the hybrid graph: env-steps/s, agent-steps/s and the cost per
    agent plus link (flat when the step is linear in agents and links)."""
    rows = []
    for n in sizes:
        scenario = hybrid_scenario(n)
        followers = scenario["n_followers"]
        env = AUVFormationEnv("paper-homogeneous", **scenario)
        rate = _env_rate(env, steps)
        links = env.world.episodes[0].plan.size  # seed 0's episode, the one timed
        rows.append({"followers": followers, "links": links, "env_steps_per_s": rate,
                     "agent_steps_per_s": rate * followers,
                     "us_per_agent_plus_link": 1e6 / rate / (followers + links)})
    return rows


def run_all(quick: bool = False) -> dict:
    sizes = (4, 16) if quick else (4, 16, 64)
    parallel = [{"model": m, "followers": n, "env_steps_per_s": parallel_env_rate(
        m, n, steps=20 if quick else 200)} for m in MODELS for n in sizes]
    parallel += [{"model": "fossen6dof", "followers": 10,
                  "env_steps_per_s": parallel_env_rate("fossen6dof", 10,
                                                       steps=20 if quick else 200)}]
    from ...backend import resolve_backend

    result = {"backend": resolve_backend(), "parallel_env": parallel}
    try:
        result["vec_env"] = [{"model": m, "slots": 4096 if not quick else 64,
                              "agent_steps_per_s": vec_env_rate(m, 64 if quick else 4096,
                                                                steps=3 if quick else 30)}
                             for m in MODELS]
    except ImportError:  # stable-baselines3 is the train extra
        result["vec_env"] = "stable-baselines3 not installed"
    result["hybrid"] = hybrid_rates((48,) if quick else (48, 200, 1000), steps=5 if quick
                                    else 20)
    return result
