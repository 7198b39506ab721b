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


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_grid_search_refuses_non_finite_positions_as_the_k_d_tree_does(bad):
    positions = np.random.default_rng(0).normal(0, 50, (1, 80, 3))
    positions[0, 40, 1] = bad
    with pytest.raises(ValueError, match="finite"):
        nearest_grid(positions, np.arange(1, 80), np.empty((1, 79)))


def _both(scenario, batch=16):
    worlds = [BatchedWorld(scenario, batch=batch, backend=b) for b in ("numpy", "numba")]
    for w in worlds:
        w.reset(11)
    return worlds


def _same(ref, got):
    for name in ("terminated", "truncated", "collision", "block"):
        np.testing.assert_array_equal(getattr(got, name), getattr(ref, name), name)
    np.testing.assert_array_equal(got.ended_by, ref.ended_by)


def test_termination_rules_match_the_reference_at_the_edges():
    """Collisions counted but not ending the episode (terminate_on_collision=False), collisions
    that end it, and worlds that leave the region on the horizon's own step (terminated, not
    truncated): the flags and ended_by on numba are the reference's."""
    rng = np.random.default_rng(2)
    for terminate in (False, True):
        scenario = get_scenario("paper-homogeneous", duration=1.0, collision_distance=8.0,
                                region_radius=1e6, terminate_on_collision=terminate)
        worlds, seen = _both(scenario), set()
        for _ in range(20):
            actions = rng.uniform(-1, 1, (16, worlds[0].n_agents, 3))
            ref, got = (w.step(actions) for w in worlds)
            _same(ref, got)
            seen |= set(ref.ended_by)
            assert (ref.collision.any(axis=1) <= ref.terminated).all() or not terminate
        assert ("collision" in seen) == terminate and "horizon" in seen
    # one step is the whole episode, and some worlds start beyond a 12 m region
    scenario = get_scenario("paper-homogeneous", duration=0.05, region_radius=12.0)
    worlds = _both(scenario)
    ref, got = (w.step(np.zeros((16, w.n_agents, 3))) for w in worlds)
    _same(ref, got)
    lost = ref.ended_by == "left_region"
    assert lost.any() and (~lost).any()
    assert ref.terminated[lost].all() and not ref.truncated[lost].any()
    assert ref.truncated[~lost].all()


def test_links_growing_at_a_later_reset_keep_the_backends_equal():
    """A later episode with more links than the first grows the link table (and the numba
    channel's and physics' buffers made for the first one): the steps stay the reference's."""
    scenario = get_scenario("random-topology", duration=0.5)
    worlds = [BatchedWorld(scenario, batch=1, backend=b) for b in ("numpy", "numba")]
    rng = np.random.default_rng(4)
    capacities = []
    for seed in (0, 1, 2):  # seed 0 draws 8 links, seed 1 sixteen
        first = [w.reset([seed]) for w in worlds]
        np.testing.assert_array_equal(first[1], first[0])
        capacities.append(worlds[1].physics.links.capacity)
        for _ in range(6):
            actions = rng.uniform(-1, 1, (1, worlds[0].n_agents, 3))
            ref, got = (w.step(actions) for w in worlds)
            np.testing.assert_array_equal(got.observation, ref.observation)
            np.testing.assert_array_equal(got.block, ref.block)
    assert capacities[0] < capacities[1]


@pytest.mark.parametrize("terminate", [False, True])
def test_a_separation_exactly_at_the_collision_distance_is_no_collision_on_both(terminate):
    """A collision is a separation below the distance (``<``): at exactly the distance both
    backends say no collision (charge nothing, end nothing), and one ulp further out both say
    collision. Catches ``<`` turned into ``<=`` in either backend."""
    actions = np.random.default_rng(5).uniform(-1, 1, (4, 4, 3))
    probe = BatchedWorld(get_scenario("paper-homogeneous", duration=1.0), batch=4,
                         backend="numpy")
    probe.reset(11)
    gap = float(probe.step(actions).min_separation[0].min())  # world 0's closest pair
    for distance, hit in ((gap, False), (float(np.nextafter(gap, np.inf)), True)):
        scenario = get_scenario("paper-homogeneous", duration=1.0, collision_distance=distance,
                                near_miss_distance=max(distance, 1.5), region_radius=1e6,
                                terminate_on_collision=terminate)
        worlds = [BatchedWorld(scenario, batch=4, backend=b) for b in ("numpy", "numba")]
        for w in worlds:
            w.reset(11)
        ref, got = (w.step(actions) for w in worlds)
        assert ref.min_separation[0].min() == gap  # the separation is the same number
        _same(ref, got)
        np.testing.assert_array_equal(got.reward, ref.reward)
        assert bool(ref.collision[0].any()) is hit and bool(got.collision[0].any()) is hit
        assert bool(got.terminated[0]) is (hit and terminate)
        for result in (ref, got):
            assert bool((result.terms["collision"][0] != 0).any()) is hit
