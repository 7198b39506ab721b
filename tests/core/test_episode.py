"""What a seed fixes for an episode: here, the switching schedule of the graph."""

import numpy as np

import auv_formation_env as afe


def test_random_switching_changes_the_weights_the_agents_see():
    env = afe.parallel_env("switching-topology", duration=60.0)
    env.reset(seed=3)
    seen = set()
    while env.agents:
        obs = env.step({a: np.zeros(3) for a in env.agents})[0]
        seen.add(tuple(env.layout.decode(obs["follower_0"])["weight"]))
    assert len(seen) >= 2
