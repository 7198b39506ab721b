"""The point-like models' control step, compiled: the double integrator
(:mod:`auv_formation_env.dynamics.double_integrator`), the Eq. 11 kinematic vehicle
(:mod:`auv_formation_env.dynamics.kinematic`, both action levels) and the Eq. 29 delayed vehicle
(:mod:`auv_formation_env.dynamics.delayed_nonlinear`): models 0, 1 and 2. Each with the
fleet's action map (:mod:`auv_formation_env.core.fleet`), RK4 over the sub-steps, the bound guard
and the outputs the physics reads, in one call over ``(worlds, vehicles)``. The formulas are the
reference's, in its order of operations."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: Action levels, as integers for the kernels.
VELOCITY, ACCELERATION = 1, 2
#: Kinematic parameter row per vehicle: lambda_v, lambda_r, lambda_z (s), hand distance (m),
#: max speed, min speed (m/s), max yaw rate (rad/s), max heave rate (m/s).
KINEMATIC_FIELDS = ("lambda_v", "lambda_r", "lambda_z", "hand_distance", "max_speed",
                    "min_speed", "max_yaw_rate", "max_heave_rate")


def pack_kinematic(params, n: int) -> np.ndarray:
    return np.ascontiguousarray(np.stack(
        [np.broadcast_to(np.asarray(getattr(params, f), float), (n,)) for f in KINEMATIC_FIELDS],
        axis=1))


@njit(cache=True, error_model="numpy", inline="always")
def _kinematic_derivative(x, u, p, level, out):
    """Eq. 11 (velocity level: ``u`` is the set-point) or Eq. 11 closed by Eq. 13-14
    (acceleration level: ``u`` is the hand-point acceleration)."""
    psi, v, r, vz = x[2], x[3], x[4], x[6]
    c, s = math.cos(psi), math.sin(psi)
    if level == ACCELERATION:
        d = p[3]
        bx = u[0] + v * r * s + d * r * r * c
        by = u[1] - v * r * c + d * r * r * s
        v_dot = c * bx + s * by
        r_dot = (-s * bx + c * by) / d
        v0, r0, vz0 = v + p[0] * v_dot, r + p[1] * r_dot, vz + p[2] * u[2]
    else:
        v0, r0, vz0 = u[0], u[1], u[2]
    v0 = min(max(v0, p[5]), p[4])
    r0 = min(max(r0, -p[6]), p[6])
    vz0 = min(max(vz0, -p[7]), p[7])
    out[0] = v * c
    out[1] = v * s
    out[2] = r
    out[3] = (v0 - v) / p[0]
    out[4] = (r0 - r) / p[1]
    out[5] = vz
    out[6] = (vz0 - vz) / p[2]


@njit(cache=True, error_model="numpy", inline="always")
def _rk4(model, x, u, p, level, h, substeps, out, work):
    """RK4 of ``rk4_step`` on one vehicle; model 0 is the double integrator, 1 the kinematic."""
    n = x.shape[0]
    k1, k2, k3, k4, y = work[0, :n], work[1, :n], work[2, :n], work[3, :n], work[4, :n]
    for i in range(n):
        out[i] = x[i]
    for _ in range(substeps):
        for stage in range(4):
            if stage == 0:
                for i in range(n):
                    y[i] = out[i]
            else:
                prev = k1 if stage == 1 else (k2 if stage == 2 else k3)
                scale = h if stage == 3 else 0.5 * h
                for i in range(n):
                    y[i] = out[i] + scale * prev[i]
            k = k1 if stage == 0 else (k2 if stage == 1 else (k3 if stage == 2 else k4))
            if model == 0:
                for i in range(3):
                    k[i] = y[3 + i]
                    k[3 + i] = u[i]
            else:
                _kinematic_derivative(y, u, p, level, k)
        for i in range(n):
            out[i] = out[i] + (h / 6.0) * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])


@njit(cache=True, error_model="numpy", inline="always")
def _acceleration(v, delayed, u, p, i):
    """v' of Eq. 29 on axis i: ``p`` is (damping, A, B, lag)."""
    return -p[0] * v + p[1] * math.tanh(v / 1.0) + p[2] * math.tanh(delayed / 1.0) + u[i]


@njit(cache=True, error_model="numpy", inline="always")
def _delayed_rk4(x, u, p, h, substeps, out, work):
    """``delayed_nonlinear.step`` on one vehicle: RK4 by the method of steps, the delayed
    velocity read from the history (midpoint by quadratic interpolation), history shifted."""
    n = x.shape[0]
    lag = int(p[3])
    hist = work[0, : n - 3]  # v(t), then the stored history: entry L is v(t - L h)
    for i in range(n):
        out[i] = x[i]
    for _ in range(substeps):
        for i in range(n - 3):
            hist[i] = out[3 + i]
        for i in range(3):
            v = hist[i]
            at, newer, older = hist[3 * lag + i], hist[3 * (lag - 1) + i], hist[3 * (lag + 1) + i]
            mid = -0.125 * older + 0.75 * at + 0.375 * newer
            k1 = _acceleration(v, at, u, p, i)
            v2 = v + 0.5 * h * k1
            k2 = _acceleration(v2, mid, u, p, i)
            v3 = v + 0.5 * h * k2
            k3 = _acceleration(v3, mid, u, p, i)
            v4 = v + h * k3
            k4 = _acceleration(v4, newer, u, p, i)
            out[i] = out[i] + (h / 6.0) * (v + 2.0 * (v2 + v3) + v4)
            out[3 + i] = v + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
        for i in range(n - 6):
            out[6 + i] = hist[i]


@njit(cache=True, error_model="numpy")
def step(model, state, actions, level, params, settings, substeps, bounds, new_state, pv,
         attitude):
    """One control step of every vehicle into ``new_state``; fills ``pv`` and ``attitude``.
    ``settings``: max_acceleration (m/s^2), max_speed (m/s), max yaw rate (rad/s), max heave
    rate (m/s), velocity time constant (s), dt (s), the Eq. 29 integration step (s). Returns
    the number of vehicles beyond their bounds or not finite."""
    worlds, agents, n = state.shape
    h = settings[5] / substeps
    u = np.empty(3)
    work = np.empty((5, max(n, 7)))
    bad = 0
    for b in range(worlds):
        for a in range(agents):
            x, act = state[b, a], actions[b, a]
            if level == ACCELERATION:
                for i in range(3):
                    u[i] = act[i] * settings[0]
            elif model != 1:
                for i in range(3):
                    u[i] = (act[i] * settings[1] - x[3 + i]) / settings[4]
            else:
                u[0] = (act[0] + 1) / 2 * settings[1]
                u[1] = act[1] * settings[2]
                u[2] = act[2] * settings[3]
            out = new_state[b, a]
            if model == 2:
                _delayed_rk4(x, u, params[a], settings[6], substeps, out, work)
            else:
                _rk4(model, x, u, params[a], level, h, substeps, out, work)
            ok = True
            for i in range(n):
                if not abs(out[i]) <= bounds[i]:
                    ok = False
            if not ok:
                bad += 1
            outputs(model, out, params[a], pv[b, a], attitude[b, a])
    return bad


@njit(cache=True, error_model="numpy", inline="always")
def outputs(model, x, p, pv, attitude):
    """``position_velocity`` and ``attitude`` of one state (the fleets' own)."""
    for i in range(6):
        attitude[i] = 0.0
    if model != 1:
        for i in range(6):
            pv[i] = x[i]
        speed = math.hypot(x[3], x[4])
        moving = speed > 1e-9
        attitude[0] = x[3] / speed if moving else 1.0
        attitude[1] = x[4] / speed if moving else 0.0
        attitude[3] = speed
        return
    psi, v, r, d = x[2], x[3], x[4], p[3]
    c, s = math.cos(psi), math.sin(psi)
    pv[0] = x[0] + d * c
    pv[1] = x[1] + d * s
    pv[2] = x[5]
    pv[3] = v * c - d * r * s
    pv[4] = v * s + d * r * c
    pv[5] = x[6]
    attitude[0], attitude[1], attitude[3], attitude[4] = c, s, v, r


@njit(cache=True, error_model="numpy")
def outputs_all(model, state, params, pv, attitude):
    for b in range(state.shape[0]):
        for a in range(state.shape[1]):
            outputs(model, state[b, a], params[a], pv[b, a], attitude[b, a])
