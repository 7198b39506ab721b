"""A second, deliberately plain implementation of the 6-DoF model for one vehicle, written from the
handbook's matrix form (Fossen 2021, Eq. 8.1 and §8.4.2): 6x6 matrices, m2c() for Coriolis, the
restoring vector g(eta) from Euler angles, and cross-flow drag as a fine strip sum. The batched
model must agree with it."""

import numpy as np

from auv_formation_env.dynamics.frames import quaternion_to_euler, quaternion_to_rotation
from auv_formation_env.dynamics.vehicles import derive_coefficients


def skew(a):
    return np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])


def m2c(m, nu):
    m = 0.5 * (m + m.T)
    p1 = m[0:3, 0:3] @ nu[0:3] + m[0:3, 3:6] @ nu[3:6]
    p2 = m[3:6, 0:3] @ nu[0:3] + m[3:6, 3:6] @ nu[3:6]
    c = np.zeros((6, 6))
    c[0:3, 3:6] = -skew(p1)
    c[3:6, 0:3] = -skew(p1)
    c[3:6, 3:6] = -skew(p2)
    return c


def gvect(w, b, theta, phi, rg, rb):
    sth, cth, sphi, cphi = np.sin(theta), np.cos(theta), np.sin(phi), np.cos(phi)
    return np.array([
        (w - b) * sth,
        -(w - b) * cth * sphi,
        -(w - b) * cth * cphi,
        -(rg[1] * w - rb[1] * b) * cth * cphi + (rg[2] * w - rb[2] * b) * cth * sphi,
        (rg[2] * w - rb[2] * b) * sth + (rg[0] * w - rb[0] * b) * cth * cphi,
        -(rg[0] * w - rb[0] * b) * cth * sphi - (rg[1] * w - rb[1] * b) * sth,
    ])


def reference_derivative(spec, state, command, current=(0.0, 0.0, 0.0), strips=4000):
    current = np.asarray(current, dtype=float)
    c = derive_coefficients(spec)
    _pos, quat, nu, act = state[0:3], state[3:7], state[7:13], state[13:16]
    rot = quaternion_to_rotation(quat)
    phi, theta, _ = quaternion_to_euler(quat)
    nu_c = np.concatenate((rot.T @ current, np.zeros(3)))
    nu_r = nu - nu_c
    omega = nu[3:6]
    nu_c_dot = np.concatenate((-np.cross(omega, nu_c[0:3]), np.zeros(3)))
    u_r, v_r, w_r = nu_r[0:3]
    speed = np.linalg.norm(nu[0:3])
    rel = np.linalg.norm(nu_r[0:3])
    alpha = np.arctan2(w_r, u_r)
    rudder = np.clip(act[0], -c.rudder_max, c.rudder_max)
    stern = np.clip(act[1], -c.stern_max, c.stern_max)
    rpm = np.clip(act[2], -c.rpm_max, c.rpm_max)

    n = rpm / 60
    if n > 0:
        va = c.wake_factor * speed
        thrust = c.prop_thrust_factor * (c.kt0 * n * n + c.kt_slope * va / c.prop_diameter * n)
        torque = c.prop_torque_factor * (c.kq0 * n * n + c.kq_slope * va / c.prop_diameter * n)
    else:
        thrust = c.prop_thrust_factor * c.kt0 * abs(n) * n
        torque = c.prop_torque_factor * c.kq0 * abs(n) * n

    ma = np.diag(c.added_mass)
    ca = m2c(ma, nu_r)
    for i, j in ((4, 0), (0, 4), (4, 2), (2, 4), (5, 0), (0, 5), (5, 1), (1, 5)):
        ca[i, j] = 0.0
    cmat = m2c(c.rigid_body_mass, nu_r) + ca
    d = np.diag(c.linear_damping).copy()
    d[0, 0] *= np.exp(-c.linear_damping_decay * rel)
    d[1, 1] *= np.exp(-c.linear_damping_decay * rel)

    cl = c.lift_slope * alpha
    cd = c.zero_lift_drag + c.induced_drag_factor * cl**2
    q_dyn = 0.5 * spec.density * rel**2 * c.lift_area
    f_drag, f_lift = q_dyn * cd, q_dyn * cl
    tau_lift = np.array([np.cos(alpha) * -f_drag - np.sin(alpha) * -f_lift, 0,
                         np.sin(alpha) * -f_drag + np.cos(alpha) * -f_lift, 0, 0, 0])

    dx = spec.length / strips
    xs = -spec.length / 2 + dx * (np.arange(strips) + 0.5)
    sway = v_r + xs * nu_r[5]
    heave = w_r - xs * nu_r[4]
    k = c.cross_flow_factor * dx
    tau_cf = np.array([0, -k * np.sum(np.abs(sway) * sway), -k * np.sum(np.abs(heave) * heave),
                       0, k * np.sum(xs * np.abs(heave) * heave),
                       -k * np.sum(xs * np.abs(sway) * sway)])

    u_h2, u_v2 = u_r**2 + v_r**2, u_r**2 + w_r**2
    y_r = -c.rudder_factor * u_h2 * rudder
    z_s = -c.stern_factor * u_v2 * stern
    x_fins = -c.rudder_factor * u_h2 * rudder**2 - c.stern_factor * u_v2 * stern**2
    tau = np.array([(1 - c.thrust_deduction) * thrust + x_fins, y_r, z_s,
                    c.roll_torque_scale * torque, -c.stern_x * z_s, c.rudder_x * y_r])

    g = gvect(c.weight, c.buoyancy, theta, phi, c.cg, c.cb)
    nu_dot = nu_c_dot + np.linalg.solve(c.mass_matrix, tau + tau_lift + tau_cf
                                        - cmat @ nu_r - d @ nu_r - g)
    e, e1, e2, e3 = quat
    t_q = 0.5 * np.array([[-e1, -e2, -e3], [e, -e3, e2], [e3, e, -e1], [-e2, e1, e]])
    act_cmd = np.clip(command, [-c.rudder_max, -c.stern_max, -c.rpm_max],
                      [c.rudder_max, c.stern_max, c.rpm_max])
    act_dot = (act_cmd - np.array([rudder, stern, rpm])) / np.array(
        [c.rudder_time_constant, c.stern_time_constant, c.rpm_time_constant])
    return np.concatenate((rot @ nu[0:3], t_q @ omega, nu_dot, act_dot))
