"""Formation shapes: desired offsets of the followers from the (virtual) leader, in the leader's
frame (x ahead, y to starboard, z down; metres), rotated into NED by the reference heading so the
formation turns with the path.

The paper's §4 "parallel formation" (its Fig. 4 is missing from the text) has "the leader as the
center and four followers evenly distributed around it" and "a horizontal line with the leader":
read as line abreast, followers at -2s, -s, +s, +2s abeam of the leader (PAPER-NOTES.md).
"""

from __future__ import annotations

import numpy as np

SHAPES = ("line_abreast", "column", "wedge", "circle", "grid", "helix", "stacked_line")


def formation_offsets(
    shape: str, n: int, spacing: float, depth_spacing: float = 0.0
) -> np.ndarray:
    """Offsets ``(n, 3)`` of ``n`` followers for a named shape (leader frame, metres).

    Shapes:
        line_abreast: abeam of the leader, alternating starboard/port: +s, -s, +2s, -2s, ...
        column: astern in a line: -s, -2s, ... along x.
        wedge: a V trailing the leader: k-th pair at (-k s, +-k s).
        circle: evenly on a circle of radius s around the leader.
        grid: rows of ceil(sqrt(n)) astern of the leader, centred abeam.
        helix: the circle, with depth offsets k * depth_spacing (a 3-D shape).
        stacked_line: line abreast with alternate followers depth_spacing deeper (3-D).
    """
    if shape not in SHAPES:
        raise ValueError(f"formation.shape: got {shape!r}; allowed: {', '.join(SHAPES)}")
    if not (isinstance(n, (int, np.integer)) and n >= 1):
        raise ValueError(f"formation: n must be an integer >= 1, got {n!r}")
    if not (np.isfinite(spacing) and spacing > 0):
        raise ValueError(f"formation.spacing: got {spacing!r}; allowed: a finite number > 0 (m)")
    if not np.isfinite(depth_spacing):
        raise ValueError(f"formation.depth_spacing: got {depth_spacing!r}; allowed: finite (m)")
    k = np.arange(n)
    out = np.zeros((n, 3))
    rank = k // 2 + 1
    side = np.where(k % 2 == 0, 1.0, -1.0)
    if shape in ("line_abreast", "stacked_line"):
        out[:, 1] = side * rank * spacing
        if shape == "stacked_line":
            out[:, 2] = (k % 2) * depth_spacing
    elif shape == "column":
        out[:, 0] = -(k + 1) * spacing
    elif shape == "wedge":
        out[:, 0] = -rank * spacing
        out[:, 1] = side * rank * spacing
    elif shape in ("circle", "helix"):
        angle = 2 * np.pi * k / n
        out[:, 0] = spacing * np.cos(angle)
        out[:, 1] = spacing * np.sin(angle)
        if shape == "helix":
            out[:, 2] = k * depth_spacing
    elif shape == "grid":
        cols = int(np.ceil(np.sqrt(n)))
        row, col = k // cols, k % cols
        out[:, 0] = -(row + 1) * spacing
        out[:, 1] = (col - (cols - 1) / 2) * spacing
    return out


def offsets_in_ned(offsets: np.ndarray, heading: np.ndarray) -> np.ndarray:
    """Rotate leader-frame offsets ``(n, 3)`` by each world's reference heading ``(batch,)``
    about the vertical axis: ``(batch, n, 3)``."""
    c, s = np.cos(heading)[:, None], np.sin(heading)[:, None]
    x, y = offsets[None, :, 0], offsets[None, :, 1]
    z = np.broadcast_to(offsets[None, :, 2], (len(heading), len(offsets)))
    return np.stack((c * x - s * y, s * x + c * y, z), axis=-1)
