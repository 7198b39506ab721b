"""Reference paths of the (virtual) leader: position, velocity f(t) and its derivative f'(t),
vectorised over worlds.

The paper assumes every vehicle knows the reference velocity f(t) and its derivative (Eq. 16-17)
but never states it; the presets say which path they use.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from ..dynamics.layout import Layout
from ..registry import Registry
from ..validation import InputError, check_field_types, is_number


@runtime_checkable
class PathShape(Protocol):
    """Displacement from the start, velocity f(t) and acceleration f'(t), each ``(3,)`` NED
    (m, m/s, m/s^2), of ``path`` at time ``t`` (s)."""

    def __call__(self, path: ReferencePath, t: float) -> tuple[np.ndarray, np.ndarray,
                                                                 np.ndarray]: ...


#: One row of the physics' reference table (``core.physics.ReferenceTable``, and the compiled
#: assembly's): the path's displacement, velocity and acceleration (NED) and its heading
#: atan2(v_east, v_north).
REFERENCE_ROW = Layout(
    fields=("x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az", "heading"),
    groups={"displacement": ("x", "y", "z"), "velocity": ("vx", "vy", "vz"),
            "acceleration": ("ax", "ay", "az")},
    units={"x": "m", "vx": "m/s", "ax": "m/s^2", "heading": "rad"},
)


#: Reference path kinds (ReferencePath.kind); each reads the fields of the path it needs.
KINDS: Registry[PathShape] = Registry("reference.kind", PathShape)


def register_path(name: str, shape: PathShape, example: dict | None = None) -> PathShape:
    """Register a path kind ``shape(path, t) -> (displacement, velocity, acceleration)``;
    ``example``: the ``[reference]`` settings it runs with where its defaults do not suffice."""
    return KINDS.register(name, shape, example=example)


@dataclass(frozen=True)
class ReferencePath:
    """A leader path, starting at the world's initial leader position.

    Attributes:
        kind: straight, circle, lawnmower or waypoints.
        speed: along-path speed (m/s), > 0.
        heading_deg: initial heading (deg from north).
        depth_rate: vertical speed (m/s, down) for straight paths.
        radius: turning radius for circle (m).
        leg: lawnmower leg length (m); the path turns in semicircles of radius ``spacing / 2``.
        spacing: lawnmower track spacing (m).
        waypoints: ``((north, east, down), ...)`` relative to the start, for waypoints; straight
            legs at constant speed (corners are not rounded, so f'(t) is zero along legs).
    """

    kind: str = "straight"
    speed: float = 5.0
    heading_deg: float = 0.0
    depth_rate: float = 0.0
    radius: float = 50.0
    leg: float = 200.0
    spacing: float = 50.0
    waypoints: tuple[tuple[float, float, float], ...] = ()

    def __post_init__(self) -> None:
        check_field_types("reference", self)
        KINDS.get(self.kind)  # a registered kind, or the error listing them
        for name in ("speed", "radius", "leg", "spacing"):
            value = getattr(self, name)
            if not (is_number(value) and np.isfinite(value) and value > 0):
                raise InputError(f"reference.{name}: got {value!r}; allowed: a finite number > 0")
        for name in ("heading_deg", "depth_rate"):
            if not (is_number(getattr(self, name)) and np.isfinite(getattr(self, name))):
                raise InputError(f"reference.{name}: got {getattr(self, name)!r}; allowed: finite")
        if self.kind == "waypoints":
            wp = np.asarray(self.waypoints, dtype=float)
            if wp.ndim != 2 or wp.shape[1] != 3 or len(wp) < 1 or not np.all(np.isfinite(wp)):
                raise InputError(f"reference.waypoints: got {self.waypoints!r}; allowed: a "
                                 "non-empty list of finite (north, east, down) triples")

    def evaluate(self, t: float, batch: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Displacement from the start, velocity f(t) and acceleration f'(t), each ``(batch, 3)``.

        Every world follows the same path shape; worlds differ by their start position.
        """
        p, v, a = self._single(float(t))
        return (np.broadcast_to(p, (batch, 3)), np.broadcast_to(v, (batch, 3)),
                np.broadcast_to(a, (batch, 3)))

    def heading(self, t: float) -> float:
        _, v, _ = self._single(float(t))
        return float(np.arctan2(v[1], v[0]))

    def _single(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return KINDS.get(self.kind)(self, t)

    def _straight(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        h, u = np.radians(self.heading_deg), self.speed
        v = np.array([u * np.cos(h), u * np.sin(h), self.depth_rate])
        return v * t, v, np.zeros(3)

    def _circle(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        h, u = np.radians(self.heading_deg), self.speed
        w = u / self.radius  # turning to starboard
        ang = h + w * t
        p = self.radius * np.array([np.sin(ang) - np.sin(h), np.cos(h) - np.cos(ang), 0.0])
        v = u * np.array([np.cos(ang), np.sin(ang), 0.0])
        a = u * w * np.array([-np.sin(ang), np.cos(ang), 0.0])
        return p, v, a

    def _lawnmower(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        h = np.radians(self.heading_deg)
        r = self.spacing / 2
        turn = np.pi * r
        period = 2 * (self.leg + turn)
        s = (t * self.speed) % period
        cycles = np.floor(t * self.speed / period)
        # Local frame: legs along +x then -x, shifted +2r (starboard) every cycle.
        if s < self.leg:
            p, v, a = np.array([s, 0.0]), np.array([1.0, 0.0]), np.zeros(2)
        elif s < self.leg + turn:
            ang = (s - self.leg) / r
            p = np.array([self.leg + r * np.sin(ang), r - r * np.cos(ang)])
            v = np.array([np.cos(ang), np.sin(ang)])
            a = np.array([-np.sin(ang), np.cos(ang)]) * self.speed / r
        elif s < 2 * self.leg + turn:
            p = np.array([self.leg - (s - self.leg - turn), 2 * r])
            v, a = np.array([-1.0, 0.0]), np.zeros(2)
        else:
            ang = (s - 2 * self.leg - turn) / r
            p = np.array([-r * np.sin(ang), 3 * r - r * np.cos(ang)])
            v = np.array([-np.cos(ang), np.sin(ang)])
            a = np.array([np.sin(ang), np.cos(ang)]) * self.speed / r
        p = p + np.array([0.0, 4 * r * cycles])
        rot = np.array([[np.cos(h), -np.sin(h)], [np.sin(h), np.cos(h)]])
        return (np.append(rot @ p, 0.0), np.append(rot @ v * self.speed, 0.0),
                np.append(rot @ a * self.speed, 0.0))

    def _waypoints(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        points = np.vstack((np.zeros(3), np.asarray(self.waypoints, dtype=float)))
        legs = np.diff(points, axis=0)
        lengths = np.linalg.norm(legs, axis=1)
        cumulative = np.concatenate(([0.0], np.cumsum(lengths)))
        s = t * self.speed
        if s >= cumulative[-1]:  # hold the last waypoint
            return points[-1], np.zeros(3), np.zeros(3)
        k = int(np.searchsorted(cumulative, s, side="right") - 1)
        direction = legs[k] / lengths[k] if lengths[k] > 0 else np.zeros(3)
        return points[k] + direction * (s - cumulative[k]), direction * self.speed, np.zeros(3)


register_path("straight", ReferencePath._straight)
register_path("circle", ReferencePath._circle)
register_path("lawnmower", ReferencePath._lawnmower)
register_path("waypoints", ReferencePath._waypoints,
              example={"waypoints": ((40.0, 0.0, 0.0), (40.0, 40.0, 5.0))})
