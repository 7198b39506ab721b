"""Formation shapes pinned to their definitions.

Every registered shape's leader-frame offsets (x ahead, y to starboard, z down; metres) are
compared with values written out by hand from the shape's docstring, for a spacing and a depth
spacing that differ (so a swapped argument shows), and for an odd and an even number of followers
(so the alternation of sides and the last, unpaired follower show). Then the rotation into NED by
the reference heading (from north, clockwise seen from above: 90 degrees faces east), directly and
through the initial positions of a scenario laid out on its slots.

A mirrored shape (starboard and port swapped), a shape astern instead of ahead or a depth offset
on the wrong followers turns these red; the digests of the comms and episode tests do not see it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from auv_formation_env.core.episode import initial_positions
from auv_formation_env.task import formation
from auv_formation_env.task.formation import formation_offsets, offsets_in_ned
from auv_formation_env.task.reference import ReferencePath
from auv_formation_env.task.scenario_spec import Scenario
from auv_formation_env.task.sections import FormationSpec

S = 10.0  # spacing (m)
D = 3.0  # depth spacing (m)
R3 = math.sqrt(3.0) / 2  # sin 60 degrees
R2 = math.sqrt(0.5)  # sin 45 degrees

#: (shape, n) -> offsets, one (ahead, starboard, down) row per follower, from the docstrings.
EXPECTED = {
    # "Abeam of the leader, alternating starboard/port: +s, -s, +2s, -2s, ..."
    ("line_abreast", 5): [(0, S, 0), (0, -S, 0), (0, 2 * S, 0), (0, -2 * S, 0), (0, 3 * S, 0)],
    ("line_abreast", 4): [(0, S, 0), (0, -S, 0), (0, 2 * S, 0), (0, -2 * S, 0)],
    ("line_abreast", 1): [(0, S, 0)],
    # "Line abreast with alternate followers depth_spacing deeper": the second, fourth, ... (the
    # port-side ones) are the deeper.
    ("stacked_line", 5): [(0, S, 0), (0, -S, D), (0, 2 * S, 0), (0, -2 * S, D), (0, 3 * S, 0)],
    ("stacked_line", 4): [(0, S, 0), (0, -S, D), (0, 2 * S, 0), (0, -2 * S, D)],
    # "Astern in a line: -s, -2s, ... along x."
    ("column", 5): [(-S, 0, 0), (-2 * S, 0, 0), (-3 * S, 0, 0), (-4 * S, 0, 0), (-5 * S, 0, 0)],
    ("column", 4): [(-S, 0, 0), (-2 * S, 0, 0), (-3 * S, 0, 0), (-4 * S, 0, 0)],
    # "A V trailing the leader: k-th pair at (-k s, +-k s)", starboard first as in line abreast.
    ("wedge", 5): [(-S, S, 0), (-S, -S, 0), (-2 * S, 2 * S, 0), (-2 * S, -2 * S, 0),
                   (-3 * S, 3 * S, 0)],
    ("wedge", 4): [(-S, S, 0), (-S, -S, 0), (-2 * S, 2 * S, 0), (-2 * S, -2 * S, 0)],
    # "Evenly on a circle of radius s around the leader": the first dead ahead, then on round
    # towards starboard (ahead, starboard, astern, port for four; 60 degrees apart for six).
    ("circle", 4): [(S, 0, 0), (0, S, 0), (-S, 0, 0), (0, -S, 0)],
    ("circle", 6): [(S, 0, 0), (S / 2, R3 * S, 0), (-S / 2, R3 * S, 0), (-S, 0, 0),
                    (-S / 2, -R3 * S, 0), (S / 2, -R3 * S, 0)],
    ("circle", 2): [(S, 0, 0), (-S, 0, 0)],
    # "The circle, with depth offsets k * depth_spacing".
    ("helix", 4): [(S, 0, 0), (0, S, D), (-S, 0, 2 * D), (0, -S, 3 * D)],
    ("helix", 6): [(S, 0, 0), (S / 2, R3 * S, D), (-S / 2, R3 * S, 2 * D), (-S, 0, 3 * D),
                   (-S / 2, -R3 * S, 4 * D), (S / 2, -R3 * S, 5 * D)],
    # "Rows of ceil(sqrt(n)) astern of the leader, centred abeam": four make two rows of two at
    # -s/2 and +s/2; five make rows of three at -s, 0, +s, the short last row on the same columns.
    ("grid", 4): [(-S, -S / 2, 0), (-S, S / 2, 0), (-2 * S, -S / 2, 0), (-2 * S, S / 2, 0)],
    ("grid", 5): [(-S, -S, 0), (-S, 0, 0), (-S, S, 0), (-2 * S, -S, 0), (-2 * S, 0, 0)],
    ("grid", 9): [(-S, -S, 0), (-S, 0, 0), (-S, S, 0), (-2 * S, -S, 0), (-2 * S, 0, 0),
                  (-2 * S, S, 0), (-3 * S, -S, 0), (-3 * S, 0, 0), (-3 * S, S, 0)],
}


def test_every_registered_shape_is_pinned_here():
    assert set(formation.SHAPES.names()) == {shape for shape, _ in EXPECTED}


@pytest.mark.parametrize(("shape", "n"), sorted(EXPECTED))
def test_leader_frame_offsets_are_the_definition(shape, n):
    got = formation_offsets(shape, n, S, D)
    assert got.shape == (n, 3)
    np.testing.assert_allclose(got, np.array(EXPECTED[shape, n], dtype=float), atol=1e-12)


@pytest.mark.parametrize(("shape", "n"), sorted(EXPECTED))
def test_the_formation_spec_resolves_to_the_shape(shape, n):
    spec = FormationSpec(shape=shape, spacing=S, depth_spacing=D)
    np.testing.assert_allclose(spec.leader_frame_offsets(n), np.array(EXPECTED[shape, n]),
                               atol=1e-12)


#: heading (deg from north) -> where the leader-frame unit axes ahead, starboard, down point in
#: NED (north, east, down).
AXES_IN_NED = {
    0.0: ((1, 0, 0), (0, 1, 0), (0, 0, 1)),
    90.0: ((0, 1, 0), (-1, 0, 0), (0, 0, 1)),  # facing east: starboard is south
    180.0: ((-1, 0, 0), (0, -1, 0), (0, 0, 1)),  # facing south: starboard is west
    -90.0: ((0, -1, 0), (1, 0, 0), (0, 0, 1)),  # facing west: starboard is north
    45.0: ((R2, R2, 0), (-R2, R2, 0), (0, 0, 1)),  # north-east; south-east
}


def test_offsets_turn_with_the_heading():
    headings = sorted(AXES_IN_NED)
    got = offsets_in_ned(np.eye(3), np.radians(headings))
    assert got.shape == (len(headings), 3, 3)
    for world, heading in enumerate(headings):
        np.testing.assert_allclose(got[world], np.array(AXES_IN_NED[heading]), atol=1e-12,
                                   err_msg=f"heading {heading}")


@pytest.mark.parametrize("heading", sorted(AXES_IN_NED))
def test_a_whole_shape_turns_with_the_heading(heading):
    """Line abreast at every heading: follower k sits at (its starboard offset) times the
    starboard axis in NED, at the leader's depth."""
    (got,) = offsets_in_ned(formation_offsets("line_abreast", 4, S, D), np.radians([heading]))
    starboard = np.array(AXES_IN_NED[heading][1], dtype=float)
    expected = np.array([S, -S, 2 * S, -2 * S])[:, None] * starboard
    np.testing.assert_allclose(got, expected, atol=1e-12)


@pytest.mark.parametrize(("shape", "heading"), [("line_abreast", 90.0), ("wedge", 180.0),
                                                ("stacked_line", -90.0), ("column", 45.0),
                                                ("helix", 90.0), ("grid", 0.0)])
def test_followers_start_on_their_slots_at_the_initial_heading(shape, heading):
    """The scenario's initial layout "around_slots" with no spread puts each follower on its slot:
    the leader's start plus the hand-written offset, turned by the path's initial heading."""
    scenario = Scenario(n_followers=4, initial_layout="around_slots", follower_spread=0.0,
                        leader_spread=0.0, initial_depth=50.0,
                        formation=FormationSpec(shape=shape, spacing=S, depth_spacing=D),
                        reference=ReferencePath(heading_deg=heading))
    leader, followers = initial_positions(scenario, np.random.default_rng(0), lead_agent=False)
    np.testing.assert_allclose(leader, (0.0, 0.0, 50.0))
    ahead, starboard, down = (np.array(axis, dtype=float) for axis in AXES_IN_NED[heading])
    expected = np.array([leader + x * ahead + y * starboard + z * down
                         for x, y, z in EXPECTED[shape, 4]])
    np.testing.assert_allclose(followers, expected, atol=1e-9)
