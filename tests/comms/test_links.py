"""Links that follow the vehicles: proximity graphs deliver exactly while in range."""

import numpy as np
from test_env import neighbour_truth

import auv_formation_env as afe


def test_proximity_links_follow_the_vehicles():
    env = afe.parallel_env("paper-homogeneous", delay={"kind": "none"},
                           topology={"kind": "proximity", "comm_range": 12.0}, record=True)
    env.reset(seed=0)
    for _ in range(5):
        obs = env.step({a: np.zeros(3) for a in env.agents})[0]
    truth = neighbour_truth(env, -1)
    for i, agent in enumerate(env.possible_agents):
        f = env.layout.decode(obs[agent])
        for k, sender in enumerate(env.slot_senders()[i]):
            distance = np.linalg.norm(truth[sender, 0:3] - truth[i + 1, 0:3])
            # zero delay: a fresh message arrives exactly while the link is in range
            fresh = f["valid"][k] == 1 and f["age"][k] == 0
            assert fresh == (distance <= 12.0)
