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

from ..dynamics import double_integrator, kinematic
from ..dynamics.delayed_nonlinear import HISTORY_START, SPEED_SCALE, STATE_HEAD
from ..task.observation import ATTITUDE, POSITION_VELOCITY
from .layouts import digest, guard

#: Action levels, as integers for the kernels.
VELOCITY, ACCELERATION = 1, 2
#: The models this kernel steps, by their registered names (``scenario.model``); a model's id
#: is its index here (:func:`model_id`).
MODELS = ("double_integrator", "kinematic", "delayed_nonlinear")
DOUBLE_INTEGRATOR, KINEMATIC, DELAYED_NONLINEAR = range(len(MODELS))
#: Kinematic parameter row per vehicle: lambda_v, lambda_r, lambda_z (s), hand distance (m),
#: max speed, min speed (m/s), max yaw rate (rad/s), max heave rate (m/s).
KINEMATIC_FIELDS = ("lambda_v", "lambda_r", "lambda_z", "hand_distance", "max_speed",
                    "min_speed", "max_yaw_rate", "max_heave_rate")
(LAMBDA_V, LAMBDA_R, LAMBDA_Z, HAND, MAX_SPEED, MIN_SPEED, MAX_YAW_RATE,
 MAX_HEAVE_RATE) = range(len(KINEMATIC_FIELDS))
#: Eq. 29 parameter row per vehicle.
DELAYED_FIELDS = ("damping", "gain", "delayed_gain", "lag")
DAMPING, GAIN, DELAYED_GAIN, LAG = range(len(DELAYED_FIELDS))
#: Entries of :func:`step`'s ``settings``, in order.
SETTINGS = ("max_acceleration", "max_speed", "max_yaw_rate", "max_heave_rate",
            "velocity_time_constant", "dt", "delayed_step")
(S_MAX_ACCELERATION, S_MAX_SPEED, S_MAX_YAW_RATE, S_MAX_HEAVE_RATE, S_TIME_CONSTANT, S_DT,
 S_DELAYED_STEP) = range(len(SETTINGS))
# State, output and attitude entries, from the reference's layouts.
K_X, K_Y, K_PSI, K_V, K_R, K_Z, K_VZ = (kinematic.STATE.index(f) for f in (
    "x", "y", "psi", "v", "r", "z", "vz"))
DI_VELOCITY = double_integrator.STATE.slice("velocity").start
DN_POSITION, DN_VELOCITY = (STATE_HEAD.slice(g).start for g in ("position", "velocity"))
PV_X, PV_Y, PV_Z, PV_VN, PV_VE, PV_VD = range(POSITION_VELOCITY.size)
A_COS, A_SIN, A_SURGE, A_YAW_RATE = (ATTITUDE.index(f) for f in (
    "cos_heading", "sin_heading", "surge", "yaw_rate"))


def model_id(name: str) -> int:
    """The kernel's id of the registered model ``name``."""
    return MODELS.index(name)


def pack_kinematic(params, n: int) -> np.ndarray:
    return np.ascontiguousarray(np.stack(
        [np.broadcast_to(np.asarray(getattr(params, f), float), (n,)) for f in KINEMATIC_FIELDS],
        axis=1))


@njit(cache=True, error_model="numpy", inline="always")
def _kinematic_derivative(x, u, p, level, out):
    """Eq. 11 (velocity level: ``u`` is the set-point) or Eq. 11 closed by Eq. 13-14
    (acceleration level: ``u`` is the hand-point acceleration)."""
    psi, v, r, vz = x[K_PSI], x[K_V], x[K_R], x[K_VZ]
    c, s = math.cos(psi), math.sin(psi)
    if level == ACCELERATION:
        d = p[HAND]
        bx = u[0] + v * r * s + d * r * r * c
        by = u[1] - v * r * c + d * r * r * s
        v_dot = c * bx + s * by
        r_dot = (-s * bx + c * by) / d
        v0, r0, vz0 = v + p[LAMBDA_V] * v_dot, r + p[LAMBDA_R] * r_dot, vz + p[LAMBDA_Z] * u[2]
    else:
        v0, r0, vz0 = u[0], u[1], u[2]
    v0 = min(max(v0, p[MIN_SPEED]), p[MAX_SPEED])
    r0 = min(max(r0, -p[MAX_YAW_RATE]), p[MAX_YAW_RATE])
    vz0 = min(max(vz0, -p[MAX_HEAVE_RATE]), p[MAX_HEAVE_RATE])
    out[K_X] = v * c
    out[K_Y] = v * s
    out[K_PSI] = r
    out[K_V] = (v0 - v) / p[LAMBDA_V]
    out[K_R] = (r0 - r) / p[LAMBDA_R]
    out[K_Z] = vz
    out[K_VZ] = (vz0 - vz) / p[LAMBDA_Z]


@njit(cache=True, error_model="numpy", inline="always")
def _rk4(model, x, u, p, level, h, substeps, out, work):
    """RK4 of ``rk4_step`` on one vehicle: the double integrator or the kinematic model."""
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
            if model == DOUBLE_INTEGRATOR:
                for i in range(3):
                    k[i] = y[DI_VELOCITY + i]
                    k[DI_VELOCITY + i] = u[i]
            else:
                _kinematic_derivative(y, u, p, level, k)
        for i in range(n):
            out[i] = out[i] + (h / 6.0) * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])


@njit(cache=True, error_model="numpy", inline="always")
def _acceleration(v, delayed, u, p, i):
    """v' of Eq. 29 on axis i: ``p`` is (damping, A, B, lag)."""
    return (-p[DAMPING] * v + p[GAIN] * math.tanh(v / SPEED_SCALE)
            + p[DELAYED_GAIN] * math.tanh(delayed / SPEED_SCALE) + u[i])


@njit(cache=True, error_model="numpy", inline="always")
def _delayed_rk4(x, u, p, h, substeps, out, work):
    """``delayed_nonlinear.step`` on one vehicle: RK4 by the method of steps, the delayed
    velocity read from the history (midpoint by quadratic interpolation), history shifted."""
    n = x.shape[0]
    lag = int(p[LAG])
    hist = work[0, : n - DN_VELOCITY]  # v(t), then the stored history: entry L is v(t - L h)
    for i in range(n):
        out[i] = x[i]
    for _ in range(substeps):
        for i in range(n - DN_VELOCITY):  # the velocity and the history are contiguous
            hist[i] = out[DN_VELOCITY + i]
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
            out[DN_POSITION + i] = out[DN_POSITION + i] + (h / 6.0) * (v + 2.0 * (v2 + v3) + v4)
            out[DN_VELOCITY + i] = v + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
        for i in range(n - HISTORY_START):  # the history shifts one step back
            out[HISTORY_START + i] = hist[i]


@njit(cache=True, error_model="numpy")
def step(model, state, actions, level, params, settings, substeps, bounds, new_state, pv,
         attitude):
    """One control step of every vehicle into ``new_state``; fills ``pv`` and ``attitude``.
    ``settings``: max_acceleration (m/s^2), max_speed (m/s), max yaw rate (rad/s), max heave
    rate (m/s), velocity time constant (s), dt (s), the Eq. 29 integration step (s). Returns
    the number of vehicles beyond their bounds or not finite."""
    worlds, agents, n = state.shape
    h = settings[S_DT] / substeps
    u = np.empty(3)
    work = np.empty((5, max(n, 7)))
    bad = 0
    for b in range(worlds):
        for a in range(agents):
            x, act = state[b, a], actions[b, a]
            if level == ACCELERATION:
                for i in range(3):
                    u[i] = act[i] * settings[S_MAX_ACCELERATION]
            elif model != KINEMATIC:  # a point: the velocity set-point, tracked
                for i in range(3):
                    u[i] = (act[i] * settings[S_MAX_SPEED] - x[DI_VELOCITY + i]) / settings[
                        S_TIME_CONSTANT]
            else:
                u[0] = (act[0] + 1) / 2 * settings[S_MAX_SPEED]
                u[1] = act[1] * settings[S_MAX_YAW_RATE]
                u[2] = act[2] * settings[S_MAX_HEAVE_RATE]
            out = new_state[b, a]
            if model == DELAYED_NONLINEAR:
                _delayed_rk4(x, u, params[a], settings[S_DELAYED_STEP], substeps, out, work)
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
    for i in range(attitude.shape[0]):
        attitude[i] = 0.0
    if model != KINEMATIC:  # a point: its state starts with the position-velocity
        for i in range(pv.shape[0]):
            pv[i] = x[i]
        speed = math.hypot(x[PV_VN], x[PV_VE])
        moving = speed > 1e-9
        attitude[A_COS] = x[PV_VN] / speed if moving else 1.0
        attitude[A_SIN] = x[PV_VE] / speed if moving else 0.0
        attitude[A_SURGE] = speed
        return
    psi, v, r, d = x[K_PSI], x[K_V], x[K_R], p[HAND]
    c, s = math.cos(psi), math.sin(psi)
    pv[PV_X] = x[K_X] + d * c
    pv[PV_Y] = x[K_Y] + d * s
    pv[PV_Z] = x[K_Z]
    pv[PV_VN] = v * c - d * r * s
    pv[PV_VE] = v * s + d * r * c
    pv[PV_VD] = x[K_VZ]
    attitude[A_COS], attitude[A_SIN], attitude[A_SURGE], attitude[A_YAW_RATE] = c, s, v, r


@njit(cache=True, error_model="numpy")
def outputs_all(model, state, params, pv, attitude):
    for b in range(state.shape[0]):
        for a in range(state.shape[1]):
            outputs(model, state[b, a], params[a], pv[b, a], attitude[b, a])


#: The constants the kernels above were compiled with (:func:`.layouts.guard`).
LAYOUT_DIGEST = digest(MODELS, KINEMATIC_FIELDS, DELAYED_FIELDS, SETTINGS, SPEED_SCALE,
                       STATE_HEAD.fields, HISTORY_START,
                       kinematic.STATE.fields, double_integrator.STATE.fields,
                       POSITION_VELOCITY.fields, ATTITUDE.fields)



guard(LAYOUT_DIGEST, step, outputs_all)
