"""The compiled outcome (metrics, rewards, termination in one call) against the numpy reference,
in worlds too large for all pairs: the nearest-distance grid search gives the k-d tree's
distances bit for bit, and a hybrid-graph world's steps are the reference's."""

import numpy as np
import pytest

from auv_formation_env.core.world import BatchedWorld
from auv_formation_env.task.reward import nearest_distance
from auv_formation_env.task.scenario import get_scenario

pytest.importorskip("numba")
from auv_formation_env.kernels.metrics import nearest_grid


@pytest.mark.parametrize("layout", ["cloud", "line", "plane", "vertical", "twins", "clusters"])
def test_grid_search_is_the_reference_bit_for_bit(layout):
    rng = np.random.default_rng(3)
    positions = rng.normal(0, 50, (3, 150, 3))
    if layout == "line":  # every node on one north line: the sweep's axis is the only spread
        positions[..., 1:] = 0.0
    elif layout == "plane":
        positions[..., 2] = 7.0
    elif layout == "vertical":  # a column: the grid's axes are one horizontal and depth
        positions[..., 0] = 3.0
    elif layout == "twins":  # coincident vehicles: distance 0
        positions[:, 75:] = positions[:, :75]
    elif layout == "clusters":  # dense groups far apart: many empty cells between them
        positions[:, ::2] *= 0.01
        positions[:, 1::2] = positions[:, 1::2] * 0.01 + 5000.0
    agent_nodes = np.arange(1, 150)
    out = np.empty((3, len(agent_nodes)))
    nearest_grid(positions, agent_nodes, out)
    np.testing.assert_array_equal(out, nearest_distance(positions)[:, agent_nodes])


def test_hybrid_world_matches_the_reference():
    scenario = get_scenario(
        "paper-homogeneous", model="kinematic", n_followers=100,
        topology={"kind": "hybrid", "clusters": 2, "cluster_size": 50}, neighbour_slots=50,
        formation={"shape": "grid", "spacing": 15.0}, initial_layout="around_slots",
        follower_spread=3.0, delay={"kind": "constant", "tau": 0.5}, region_radius=1e6,
        terminate_on_collision=False)
    worlds = [BatchedWorld(scenario, batch=2, backend=b) for b in ("numpy", "numba")]
    first = [w.reset(7) for w in worlds]
    np.testing.assert_array_equal(first[0], first[1])
    rng = np.random.default_rng(1)
    for _ in range(15):
        actions = rng.uniform(-1, 1, (2, 100, 3))
        ref, got = (w.step(actions) for w in worlds)
        for name in ("observation", "reward", "min_separation", "formation_error", "collision",
                     "terminated", "truncated", "block"):
            np.testing.assert_array_equal(getattr(got, name), getattr(ref, name), err_msg=name)
