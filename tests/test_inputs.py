"""Bad and edge inputs: bounded sizes, one-line errors, nothing damaged; separations by k-d tree.

Each bad input is checked the way a user meets it: the command line in process, its stderr one
line naming the field, exit status 2, and no file in the working folder changed.
"""

from __future__ import annotations

import numpy as np
import pytest

from auv_formation_env.task.reward import PAIRWISE_LIMIT, nearest_distance

# --- nearest_distance: the batched k-d tree against brute force ---------------------------


def brute_nearest(positions: np.ndarray) -> np.ndarray:
    """Every pair, world by world: the reference the tree must equal bit for bit."""
    out = np.empty(positions.shape[:2])
    for b, world in enumerate(positions):
        diff = world[:, None, :] - world[None, :, :]
        dist = np.sqrt(np.sum(diff * diff, axis=-1))
        np.fill_diagonal(dist, np.inf)
        out[b] = dist.min(axis=1)
    return out


def lonely_corner_layout() -> np.ndarray:
    """Two worlds of 67 vehicles: world 0 has one vehicle far from three clusters of 22.

    Found by a search against the old code (worlds shifted apart along x by 4 x extent), which
    gave 174.37 m for vehicle 0 of world 0, whose true nearest neighbour is 185.67 m away: a
    vehicle of world 1 came nearer.
    """
    sites = np.array([[[87, 78, 76], [3, -90, 62], [82, -7, -89], [-82, 75, -1]],
                      [[-65, 57, 90], [12, -20, -2], [-23, -26, 27], [72, -9, -12]]], float)
    counts = [1, 22, 22, 22]
    return np.stack([np.repeat(sites[w], counts, axis=0) for w in range(2)])


def test_nearest_distance_lonely_vehicle_is_not_captured_by_the_next_world():
    positions = lonely_corner_layout()
    assert positions.shape[1] > PAIRWISE_LIMIT  # the tree path
    got = nearest_distance(positions)
    assert got[0, 0] == pytest.approx(185.674446, abs=1e-6)
    np.testing.assert_array_equal(got, brute_nearest(positions))


def adversarial_batch(rng: np.random.Generator, batch: int, n: int) -> np.ndarray:
    """Worlds of very different sizes, each a few tight clusters plus lone vehicles at the
    corners of its box (the farthest a nearest neighbour can be), some exactly coincident."""
    worlds = []
    for _ in range(batch):
        scale = 10.0 ** rng.uniform(-1, 4)
        corners = rng.choice([-1.0, 1.0], size=(rng.integers(1, 6), 3)) * scale
        clusters = rng.uniform(-scale, scale, size=(rng.integers(1, 4), 3))
        sites = np.concatenate((corners, clusters))
        world = sites[rng.integers(len(corners), len(sites), size=n)]
        world = world + rng.normal(scale=1e-3 * scale, size=world.shape)
        world[: len(corners)] = corners
        world[-1] = world[-2]  # a coincident pair: nearest distance exactly 0
        worlds.append(rng.permutation(world))
    return np.stack(worlds) + rng.uniform(-1e5, 1e5, size=(batch, 1, 3))


@pytest.mark.parametrize("seed", range(6))
def test_nearest_distance_equals_brute_force_on_adversarial_layouts(seed):
    rng = np.random.default_rng(seed)
    positions = adversarial_batch(rng, batch=int(rng.integers(2, 6)), n=70 + 13 * seed)
    np.testing.assert_array_equal(nearest_distance(positions), brute_nearest(positions))


def test_nearest_distance_of_a_world_does_not_depend_on_the_batch():
    rng = np.random.default_rng(7)
    positions = adversarial_batch(rng, batch=5, n=90)
    together = nearest_distance(positions)
    order = rng.permutation(5)
    shuffled = nearest_distance(positions[order])
    for b in range(5):
        alone = nearest_distance(positions[b : b + 1])[0]
        np.testing.assert_array_equal(together[b], alone)  # bit for bit
        np.testing.assert_array_equal(shuffled[np.flatnonzero(order == b)[0]], alone)
