"""Formation shapes: desired offsets of the followers from the (virtual) leader, in the leader's
frame (x ahead, y to starboard, z down; metres), rotated into NED by the reference heading so the
formation turns with the path.

The paper's §4 "parallel formation" (its Fig. 4 is missing from the text) has "the leader as the
center and four followers evenly distributed around it" and "a horizontal line with the leader":
read as line abreast, followers at -2s, -s, +s, +2s abeam of the leader (PAPER-NOTES.md).
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from ..registry import Registry
from ..validation import InputError


@runtime_checkable
class FormationShape(Protocol):
    """Offsets ``(n, 3)`` of ``n`` followers in the leader frame (ahead, starboard, down; m)."""

    def __call__(self, n: int, spacing: float, depth_spacing: float) -> np.ndarray: ...


#: Formation shapes by name (FormationSpec.shape).
SHAPES: Registry[FormationShape] = Registry("formation.shape", FormationShape)


def register_shape(name: str, shape: FormationShape) -> FormationShape:
    """Register ``shape(n, spacing, depth_spacing) -> (n, 3)`` offsets (m)."""
    return SHAPES.register(name, shape)


def _pairs(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Index, pair rank (1, 1, 2, 2, ...) and side (+1 starboard, -1 port) of each follower."""
    k = np.arange(n)
    return k, k // 2 + 1, np.where(k % 2 == 0, 1.0, -1.0)


def line_abreast(n, spacing, depth_spacing):
    """Abeam of the leader, alternating starboard/port: +s, -s, +2s, -2s, ..."""
    _, rank, side = _pairs(n)
    out = np.zeros((n, 3))
    out[:, 1] = side * rank * spacing
    return out


def stacked_line(n, spacing, depth_spacing):
    """Line abreast with alternate followers depth_spacing deeper (3-D)."""
    out = line_abreast(n, spacing, depth_spacing)
    out[:, 2] = (np.arange(n) % 2) * depth_spacing
    return out


def column(n, spacing, depth_spacing):
    """Astern in a line: -s, -2s, ... along x."""
    out = np.zeros((n, 3))
    out[:, 0] = -(np.arange(n) + 1) * spacing
    return out


def wedge(n, spacing, depth_spacing):
    """A V trailing the leader: k-th pair at (-k s, +-k s)."""
    _, rank, side = _pairs(n)
    out = np.zeros((n, 3))
    out[:, 0] = -rank * spacing
    out[:, 1] = side * rank * spacing
    return out


def circle(n, spacing, depth_spacing):
    """Evenly on a circle of radius s around the leader."""
    angle = 2 * np.pi * np.arange(n) / n
    out = np.zeros((n, 3))
    out[:, 0] = spacing * np.cos(angle)
    out[:, 1] = spacing * np.sin(angle)
    return out


def helix(n, spacing, depth_spacing):
    """The circle, with depth offsets k * depth_spacing (a 3-D shape)."""
    out = circle(n, spacing, depth_spacing)
    out[:, 2] = np.arange(n) * depth_spacing
    return out


def grid(n, spacing, depth_spacing):
    """Rows of ceil(sqrt(n)) astern of the leader, centred abeam."""
    k = np.arange(n)
    cols = int(np.ceil(np.sqrt(n)))
    row, col = k // cols, k % cols
    out = np.zeros((n, 3))
    out[:, 0] = -(row + 1) * spacing
    out[:, 1] = (col - (cols - 1) / 2) * spacing
    return out


for _shape in (line_abreast, column, wedge, circle, grid, helix, stacked_line):
    register_shape(_shape.__name__, _shape)


def formation_offsets(
    shape: str, n: int, spacing: float, depth_spacing: float = 0.0
) -> np.ndarray:
    """Offsets ``(n, 3)`` of ``n`` followers for a registered shape (leader frame, metres)."""
    build = SHAPES.get(shape)
    if not (isinstance(n, (int, np.integer)) and n >= 1):
        raise InputError(f"formation: n must be an integer >= 1, got {n!r}")
    if not (np.isfinite(spacing) and spacing > 0):
        raise InputError(f"formation.spacing: got {spacing!r}; allowed: a finite number > 0 (m)")
    if not np.isfinite(depth_spacing):
        raise InputError(f"formation.depth_spacing: got {depth_spacing!r}; allowed: finite (m)")
    return build(int(n), spacing, depth_spacing)


def offsets_in_ned(offsets: np.ndarray, heading: np.ndarray) -> np.ndarray:
    """Rotate leader-frame offsets ``(n, 3)`` by each world's reference heading ``(batch,)``
    about the vertical axis: ``(batch, n, 3)``."""
    c, s = np.cos(heading)[:, None], np.sin(heading)[:, None]
    x, y = offsets[None, :, 0], offsets[None, :, 1]
    z = np.broadcast_to(offsets[None, :, 2], (len(heading), len(offsets)))
    return np.stack((c * x - s * y, s * x + c * y, z), axis=-1)
