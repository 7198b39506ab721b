"""Reward metrics: the nearest-neighbour distance of the collision check."""

import numpy as np


def test_nearest_distance_tree_matches_pairwise(rng):
    from auv_formation_env.task import reward

    positions = rng.uniform(-50, 50, size=(3, 150, 3))
    positions[1, 7] = positions[1, 8] + 1e-3  # a near pair
    tree = reward.nearest_distance(positions)
    diff = positions[:, :, None] - positions[:, None]
    dist = np.sqrt((diff**2).sum(-1))
    dist[:, np.arange(150), np.arange(150)] = np.inf
    np.testing.assert_allclose(tree, dist.min(axis=2), rtol=1e-9, atol=1e-9)
