"""Vehicle validation the way naval architects check a hull model: open-loop manoeuvres under
constant actuator commands, and closed-loop step responses of the autopilots.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..validation import InputError
from . import fossen6dof
from .autopilot import (
    SETPOINT,
    AutopilotGains,
    autopilot_command,
    depth_to_heave_rate,
    heading_to_yaw_rate,
    heave_rate,
    steady_rpm,
)
from .frames import wrap_angle
from .integrate import rk4_step
from .vehicles import TorpedoSpec

#: CSV columns of a manoeuvre; angles in degrees, angular rates in deg/s, the rest SI.
MANEUVER_COLUMNS = (
    "t", "x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r",
    "rudder", "stern", "rpm",
)


@dataclass(frozen=True)
class ManeuverResult:
    """Time series (one row per sample, :data:`MANEUVER_COLUMNS`) and the steady-state figures."""

    table: np.ndarray
    metrics: dict


def validate_maneuver(
    spec: TorpedoSpec, rpm: float, rudder_deg: float, stern_deg: float, duration: float, dt: float
) -> None:
    """Raise ``ValueError`` naming the first bad argument, its value and what is allowed."""
    checks = (("rpm", rpm), ("rudder", rudder_deg), ("stern", stern_deg),
              ("duration", duration), ("dt", dt))
    for name, value in checks:
        if not math.isfinite(value):
            raise InputError(f"{name}: got {value!r}; allowed: a finite number")
    if not 0 <= rpm <= spec.propeller.max_rpm:
        raise InputError(f"rpm: got {rpm:g}; allowed: 0 to {spec.propeller.max_rpm:g} for "
                         f"{spec.name}")
    for name, value, limit in (("rudder", rudder_deg, spec.rudder.max_angle_deg),
                               ("stern", stern_deg, spec.stern.max_angle_deg)):
        if abs(value) > limit:
            raise InputError(f"{name}: got {value:g} deg; allowed: -{limit:g} to {limit:g} deg "
                             f"for {spec.name}")
    if not duration > 0:
        raise InputError(f"duration: got {duration:g} s; allowed: > 0 s")
    if not 0 < dt <= 1.0:
        raise InputError(f"dt: got {dt:g} s; allowed: 0 < dt <= 1 s")
    if dt > duration:  # no step at all: a table of zeros
        raise InputError(f"duration: got {duration:g} s with dt {dt:g} s; allowed: at least one "
                         "step (duration >= dt)")
    if duration / dt > 5_000_000:
        raise InputError(f"duration/dt: {duration / dt:.0f} steps; allowed: at most 5,000,000")


#: Most memory (bytes) the time series of a batch of manoeuvres may take: the states and the
#: table, float64, for every sample of every manoeuvre.
MAX_SERIES_BYTES = 2**30

#: Largest current speed a manoeuvre accepts (m/s). The Gulf Stream's core runs at about
#: 2.5 m/s, and only a few tidal narrows run faster; 5 m/s is also twice a REMUS 100's top speed
#: (about 2.5 m/s), beyond which the vehicle only drifts and the hull model is outside its data.
MAX_CURRENT = 5.0


def validate_current(current_ned: tuple[float, float, float]) -> None:
    """Raise ``ValueError`` unless the current (north, east, down; m/s) is finite and its speed is
    at most :data:`MAX_CURRENT`."""
    values = tuple(float(v) for v in current_ned)
    if len(values) != 3 or not all(math.isfinite(v) for v in values) or (
        math.hypot(*values) > MAX_CURRENT
    ):
        raise InputError(f"current: got {current_ned!r} m/s (north, east, down); allowed: a "
                         f"finite current of speed at most {MAX_CURRENT:g} m/s")


@dataclass(frozen=True)
class ManeuverCase:
    """One open-loop manoeuvre: a vehicle and its constant commands (angles in degrees)."""

    spec: TorpedoSpec
    rpm: float
    rudder_deg: float = 0.0
    stern_deg: float = 0.0


def run_maneuver(
    spec: TorpedoSpec,
    rpm: float,
    rudder_deg: float,
    stern_deg: float,
    duration: float,
    dt: float,
    current_ned: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> ManeuverResult:
    """One vehicle from rest (origin, heading north, actuators at zero) under constant commands."""
    return run_maneuvers(
        [ManeuverCase(spec, rpm, rudder_deg, stern_deg)], duration, dt, current_ned
    )[0]


def validate_maneuvers(
    cases: list[ManeuverCase],
    duration: float,
    dt: float,
    current_ned: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> None:
    """Raise ``ValueError`` for the first bad argument of :func:`run_maneuvers`, before any work:
    each case, the current, and the memory of the time series."""
    for case in cases:
        validate_maneuver(case.spec, case.rpm, case.rudder_deg, case.stern_deg, duration, dt)
    validate_current(current_ned)
    samples = round(duration / dt) + 1
    per_sample = len(cases) * (fossen6dof.STATE.size + len(MANEUVER_COLUMNS)) * 8
    if samples * per_sample > MAX_SERIES_BYTES:
        most = (MAX_SERIES_BYTES // per_sample - 1) * dt
        raise InputError(f"duration: got {duration:g} s at dt {dt:g} s: {samples} samples of "
                         f"{len(cases)} manoeuvre{'s' if len(cases) > 1 else ''} need "
                         f"{samples * per_sample / 2**30:.1f} GiB; allowed: at most "
                         f"{MAX_SERIES_BYTES / 2**30:g} GiB (a duration under {most:.0f} s at "
                         "this dt)")


def run_maneuvers(
    cases: list[ManeuverCase],
    duration: float,
    dt: float,
    current_ned: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> list[ManeuverResult]:
    """Several manoeuvres at once, one vehicle each, batched along the agent axis."""
    validate_maneuvers(cases, duration, dt, current_ned)
    params = fossen6dof.Fossen6DofParams.from_specs([c.spec for c in cases], current=current_ned)
    command = np.array(
        [[[math.radians(c.rudder_deg), math.radians(c.stern_deg), c.rpm] for c in cases]]
    )
    steps = round(duration / dt)
    states = np.empty((steps + 1, len(cases), fossen6dof.STATE.size))
    x = fossen6dof.initial_state((1, len(cases)))
    states[0] = x[0]
    for k in range(steps):
        x = rk4_step(fossen6dof.derivative, x, command, params, dt, 1, fossen6dof.normalise)
        states[k + 1] = x[0]
    results = []
    for i in range(len(cases)):
        table = _table(states[:, i], dt)
        results.append(ManeuverResult(table=table, metrics=steady_metrics(table, states[:, i])))
    return results


def _table(states: np.ndarray, dt: float) -> np.ndarray:
    s = fossen6dof.STATE
    euler = np.degrees(fossen6dof.euler_angles(states))
    t = dt * np.arange(len(states))
    rates = np.degrees(states[:, s.slice("angular_velocity")])
    fins = np.degrees(states[:, [s.index("rudder"), s.index("stern")]])
    return np.column_stack((
        t, states[:, s.slice("position")], euler, states[:, s.slice("linear_velocity")], rates,
        fins, states[:, s.index("rpm")],
    ))


def steady_metrics(table: np.ndarray, states: np.ndarray) -> dict:
    """Steady-state figures over the last 10 % of the run; the turning radius from a least-squares
    circle fit over the last full turn (None if the heading turned less than 360 deg)."""
    col = {name: k for k, name in enumerate(MANEUVER_COLUMNS)}
    tail = slice(int(0.9 * len(table)), None)
    zdot = heave_rate(states)
    psi = np.unwrap(np.radians(table[:, col["psi"]]))
    radius = None
    turned = np.abs(psi - psi[-1]) <= 2 * np.pi
    if not turned[0]:
        start = int(np.argmax(turned))
        xy = table[start:, [col["x"], col["y"]]]
        radius = fit_circle_radius(xy)
    return {
        "steady_surge_speed": float(np.mean(table[tail, col["u"]])),
        "steady_yaw_rate": float(np.mean(table[tail, col["r"]])),
        "turning_radius": radius,
        "steady_pitch": float(np.mean(table[tail, col["theta"]])),
        "steady_roll": float(np.mean(table[tail, col["phi"]])),
        "steady_dive_rate": float(np.mean(zdot[tail])),
        "final_depth": float(table[-1, col["z"]]),
    }


def fit_circle_radius(xy: np.ndarray) -> float:
    """Radius of the least-squares (Kasa) circle through points ``(n, 2)``."""
    x, y = xy[:, 0], xy[:, 1]
    a = np.column_stack((x, y, np.ones_like(x)))
    (cx2, cy2, c), *_ = np.linalg.lstsq(a, x * x + y * y, rcond=None)
    return float(np.sqrt(c + (cx2 / 2) ** 2 + (cy2 / 2) ** 2))


# --- closed-loop step responses of the autopilots -------------------------------------------

#: Longest step test (s): the loops settle within a minute or two, and the test integrates
#: step by step in Python (about 72,000 steps at dt = 0.05 s).
MAX_STEP_DURATION = 3600.0

STEP_TESTS = {
    # name: (initial speed m/s, set-point description, step size, unit)
    "surge_speed": (1.5, 0.5, "m/s"),
    "yaw_rate": (2.0, math.radians(5.0), "rad/s"),
    "heading": (2.0, math.radians(45.0), "rad"),
    "heave_rate": (2.0, 0.3, "m/s"),
    "depth": (2.0, 10.0, "m"),
}


def step_response(
    spec: TorpedoSpec,
    loop: str,
    gains: AutopilotGains | None = None,
    duration: float = 120.0,
    dt: float = 0.05,
) -> dict:
    """Run one autopilot step test and measure rise time (10-90 %), overshoot and steady error.

    The vehicle starts in steady straight running at the test's initial speed, integrators zero;
    at t = 0 the set-point of one loop steps while the others hold their initial values.
    """
    return step_responses(spec, [loop], gains, duration, dt)[0]


def step_responses(
    spec: TorpedoSpec,
    loops: list[str] | tuple[str, ...] = tuple(STEP_TESTS),
    gains: AutopilotGains | None = None,
    duration: float = 120.0,
    dt: float = 0.05,
) -> list[dict]:
    """:func:`step_response` of several loops at once: one vehicle per loop, all integrated as
    one batch (the loops do not interact), so five tests cost about one."""
    for loop in loops:
        if loop not in STEP_TESTS:
            raise InputError(f"loop: got {loop!r}; allowed: {', '.join(STEP_TESTS)}")
    if not (math.isfinite(duration) and dt <= duration <= MAX_STEP_DURATION):
        raise InputError(f"duration: got {duration:g} s; allowed: {dt:g} to "
                         f"{MAX_STEP_DURATION:g} s (at least one step of {dt:g} s)")
    gains = gains or AutopilotGains()
    n = len(loops)
    speed0, step = (np.array([STEP_TESTS[loop][k] for loop in loops]) for k in (0, 1))
    is_loop = {name: np.array([loop == name for loop in loops]) for name in STEP_TESTS}
    params = fossen6dof.Fossen6DofParams.from_specs([spec] * n)
    x = fossen6dof.initial_state((1, n), surge=speed0, rpm=steady_rpm(params, speed0))
    integrators = np.zeros((1, n, 3))
    s = fossen6dof.STATE
    steps = round(duration / dt)
    measured = np.empty((steps + 1, n))

    def measure(state: np.ndarray) -> np.ndarray:
        values = state[0, :, s.index("z")].copy()  # depth
        for name, value in (("surge_speed", state[0, :, s.index("u")]),
                            ("yaw_rate", state[0, :, s.index("r")]),
                            ("heading", fossen6dof.euler_angles(state)[0, :, 2]),
                            ("heave_rate", heave_rate(state)[0])):
            values = np.where(is_loop[name], value, values)
        return values

    depth_target = np.where(is_loop["depth"], step, 0.0)
    measured[0] = measure(x)
    for k in range(steps):
        setpoint = SETPOINT.zeros((1, n))
        setpoint[..., 0] = speed0 + np.where(is_loop["surge_speed"], step, 0.0)
        heading = fossen6dof.euler_angles(x)[..., 2]
        setpoint[..., 1] = np.where(is_loop["yaw_rate"], step, np.where(
            is_loop["heading"], heading_to_yaw_rate(heading, step, gains), 0.0))
        # the depth test tracks its step; all others but heave_rate hold depth 0
        setpoint[..., 2] = np.where(is_loop["heave_rate"], step, depth_to_heave_rate(
            x[..., s.index("z")], depth_target, gains))
        command, integrators = autopilot_command(setpoint, x, integrators, params, gains, dt)
        x = rk4_step(fossen6dof.derivative, x, command, params, dt, 2, fossen6dof.normalise)
        measured[k + 1] = measure(x)
    results = []
    for j, loop in enumerate(loops):
        y, start = measured[:, j], measured[0, j]
        if loop == "heading":
            y = start + wrap_angle(y - start)
        results.append({"loop": loop, "unit": STEP_TESTS[loop][2], "step": float(step[j]),
                        **_response_figures(y, start, start + step[j], dt)})
    return results


def _response_figures(y: np.ndarray, start: float, target: float, dt: float) -> dict:
    span = target - start
    frac = (y - start) / span
    t = dt * np.arange(len(y))
    rise = None
    above10, above90 = np.nonzero(frac >= 0.1)[0], np.nonzero(frac >= 0.9)[0]
    if len(above10) and len(above90):
        rise = float(t[above90[0]] - t[above10[0]])
    tail = slice(int(0.9 * len(y)), None)
    outside = np.nonzero(np.abs(frac - 1.0) > 0.05)[0]
    settle = None if len(outside) and outside[-1] == len(y) - 1 else float(
        t[outside[-1] + 1] if len(outside) else 0.0)
    return {
        "rise_time_s": rise,
        "overshoot_percent": float(max(0.0, (frac.max() - 1.0) * 100.0)),
        "steady_error": float(abs(np.mean(y[tail]) - target)),
        "steady_error_percent": float(abs(np.mean(frac[tail]) - 1.0) * 100.0),
        "settling_time_5pct_s": settle,
    }
