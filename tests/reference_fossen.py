"""A second, deliberately plain implementation of the 6-DoF model for one vehicle, independent of
the project's code: its coefficients come from the handbook's formulas (Fossen 2021, §8.4.2, and
the figures of Fossen's remus100 vehicle file), computed here from the raw inputs below, not from
``derive_coefficients``; its equations are the handbook's matrix form (Eq. 8.1): 6x6 matrices,
m2c() for Coriolis, the restoring vector g(eta) from Euler angles, the hull's lift and drag in
flow axes, and cross-flow drag as a strip sum (fine, for the exact integral, or the file's 21
nodes). The batched model must agree with it, and its manoeuvres are the golden values.

Only the frame helpers (quaternion <-> rotation, Euler) are shared with the project; they are
tested on their own in test_frames.py.
"""

import math

import numpy as np

from auv_formation_env.dynamics.frames import quaternion_to_euler, quaternion_to_rotation

G = 9.81  # m/s^2

#: The REMUS 100 as Fossen (2021, §8.4.2) and his remus100 file give it, raw inputs only.
REMUS100_HANDBOOK = {
    "length": 1.6, "diameter": 0.19, "rho": 1026.0,  # m, m, kg/m^3
    "r_bg": (0.0, 0.0, 0.02), "r_bb": (0.0, 0.0, 0.0),  # m
    "cd_axial": 0.42,  # on the frontal area (Allen et al. 2000)
    "s_fraction": 0.7,  # S = 0.7 L D
    "oswald": 0.7, "r44": 0.3,
    "t_surge": 20.0, "t_sway": 20.0, "t_heave": 20.0, "t_yaw": 1.0,  # s
    "zeta_roll": 0.3, "zeta_pitch": 0.8, "decay": 3.0,  # -, -, s/m
    "rudder_area": 2 * 0.00665, "stern_area": 2 * 0.00665,  # m^2 (S_fin = 0.00665)
    "cl_rudder": 0.5, "cl_stern": 0.7,  # 1/rad
    "x_rudder": -0.8, "x_stern": -0.8,  # m, at the tail -L/2
    "delta_max_deg": 15.0, "t_delta": 0.1, "n_max": 1525.0, "t_n": 1.0,
    "d_prop": 0.14, "t_prop": 0.1, "wake": 0.944, "ja_max": 0.6632,
    "kt0": 0.4566, "kq0": 0.0700, "kt_max": 0.1798, "kq_max": 0.0312,
    "k_prop_scale": 0.1,  # K_prop / 10 in the file, "to match exp. results"
}


def handbook_inputs(spec):
    """The raw inputs of a TorpedoSpec, in the reference's own names (data only, no formulas)."""
    a = spec.length / 2
    p = spec.propeller
    return {
        "length": spec.length, "diameter": spec.diameter, "rho": spec.density,
        "r_bg": tuple(spec.cg), "r_bb": tuple(spec.cb), "cd_axial": spec.axial_drag_coefficient,
        "s_fraction": spec.lift_area_fraction, "oswald": spec.oswald_efficiency,
        "r44": spec.roll_added_inertia_ratio, "t_surge": spec.surge_time_constant,
        "t_sway": spec.sway_time_constant, "t_heave": spec.heave_time_constant,
        "t_yaw": spec.yaw_time_constant, "zeta_roll": spec.roll_damping_ratio,
        "zeta_pitch": spec.pitch_damping_ratio, "decay": spec.linear_damping_decay,
        "rudder_area": spec.rudder.area, "stern_area": spec.stern.area,
        "cl_rudder": spec.rudder.lift_slope, "cl_stern": spec.stern.lift_slope,
        "x_rudder": -a if spec.rudder.x is None else spec.rudder.x,
        "x_stern": -a if spec.stern.x is None else spec.stern.x,
        "delta_max_deg": spec.rudder.max_angle_deg, "t_delta": spec.rudder.time_constant,
        "n_max": p.max_rpm, "t_n": p.time_constant, "d_prop": p.diameter,
        "t_prop": p.thrust_deduction, "wake": p.wake_factor, "ja_max": p.j_max,
        "kt0": p.kt0, "kq0": p.kq0, "kt_max": p.kt_max, "kq_max": p.kq_max,
        "k_prop_scale": p.roll_torque_scale,
    }


def hoerner_half():
    """Hoerner's 2-D cross-flow drag coefficient at B / 2T = 0.5 (a circular section, B = T = D),
    linear between the two tabulated points around it (Fossen 2021, §6.7): (0.4933, 1.2108) and
    (0.5585, 1.0836)."""
    return 1.2108 + (0.5 - 0.4933) / (0.5585 - 0.4933) * (1.0836 - 1.2108)


def coefficients(inp):
    """Everything the equations need, from the raw inputs by the handbook's formulas."""
    length, diam, rho = inp["length"], inp["diameter"], inp["rho"]
    a, b = length / 2, diam / 2
    m = 4 / 3 * math.pi * rho * a * b * b  # displaced mass of the spheroid, neutrally buoyant
    ix, iy = 2 / 5 * m * b * b, 1 / 5 * m * (a * a + b * b)
    r_g = np.array(inp["r_bg"], float)
    # MRB about the CO: H^T MRB_CG H with H = [[I, S(r_g)^T], [0, I]] (Fossen 2021, Eq. 3.44).
    h = np.eye(6)
    h[0:3, 3:6] = skew(r_g).T
    mrb = h.T @ np.diag([m, m, m, ix, iy, iy]) @ h
    e = math.sqrt(1 - (b / a) ** 2)
    log = math.log((1 + e) / (1 - e))
    alpha0 = 2 * (1 - e * e) / e**3 * (0.5 * log - e)
    beta0 = 1 / e**2 - (1 - e * e) / (2 * e**3) * log
    k1, k2 = alpha0 / (2 - alpha0), beta0 / (2 - beta0)
    kp = e**4 * (beta0 - alpha0) / ((2 - e * e) * (2 * e * e - (2 - e * e) * (beta0 - alpha0)))
    ma = np.diag([m * k1, m * k2, m * k2, inp["r44"] * ix, kp * iy, kp * iy])
    mass = mrb + ma
    w = m * G
    gm = r_g[2] - inp["r_bb"][2]
    w_roll = math.sqrt(w * gm / mass[3, 3])
    w_pitch = math.sqrt(w * gm / mass[4, 4])
    s_area = inp["s_fraction"] * length * diam
    ar = diam**2 / s_area
    return {
        "m": m, "W": w, "B": w, "MRB": mrb, "MA": ma, "M": mass,
        "D0": np.array([mass[0, 0] / inp["t_surge"], mass[1, 1] / inp["t_sway"],
                        mass[2, 2] / inp["t_heave"], mass[3, 3] * 2 * inp["zeta_roll"] * w_roll,
                        mass[4, 4] * 2 * inp["zeta_pitch"] * w_pitch,
                        mass[5, 5] / inp["t_yaw"]]),
        "S": s_area, "CD0": inp["cd_axial"] * math.pi * b * b / s_area,
        "CLa": math.pi * ar / (1 + math.sqrt(1 + (ar / 2) ** 2)),
        "k_induced": 1 / (math.pi * inp["oswald"] * ar),
        "k_cf": 0.5 * rho * diam * hoerner_half(),  # 1/2 rho T Cd_2D with T = D
        "delta_max": math.radians(inp["delta_max_deg"]),
    }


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


def strip_sum(cross, rate, length, crossflow):
    """sum |s| s dx and sum x |s| s dx over the hull, s = cross + x rate: a 4,000-strip midpoint
    rule for "exact", the file's 21 full-weight nodes from -L/2 to L/2 for "strips"."""
    if crossflow == "strips":
        dx = length / 20
        xs = -length / 2 + dx * np.arange(21)
    else:
        dx = length / 4000
        xs = -length / 2 + dx * (np.arange(4000) + 0.5)
    s = cross + xs * rate
    return dx * np.sum(np.abs(s) * s), dx * np.sum(xs * np.abs(s) * s)


def reference_derivative(inp, state, command, current=(0.0, 0.0, 0.0), crossflow="exact",
                         vertical_crossflow=True):
    """d/dt of the project's 16-entry state for one vehicle with raw inputs ``inp``.

    ``vertical_crossflow=False`` drops the vertical plane's cross-flow, as Fossen's file does.
    """
    current = np.asarray(current, dtype=float)
    c = coefficients(inp)
    length = inp["length"]
    quat, nu, act = state[3:7], state[7:13], state[13:16]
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
    dmax = c["delta_max"]
    rudder, stern = np.clip(act[0], -dmax, dmax), np.clip(act[1], -dmax, dmax)
    rpm = np.clip(act[2], -inp["n_max"], inp["n_max"])

    # Propeller, K_T and K_Q linear in J = Va / (n D), Va = 0.944 U (ground speed, as the file).
    n, dp = rpm / 60, inp["d_prop"]
    va = inp["wake"] * speed
    if n > 0:
        kt_slope = (inp["kt_max"] - inp["kt0"]) / inp["ja_max"]
        kq_slope = (inp["kq_max"] - inp["kq0"]) / inp["ja_max"]
        thrust = inp["rho"] * dp**4 * (inp["kt0"] * n * n + kt_slope * va / dp * n)
        torque = inp["rho"] * dp**5 * (inp["kq0"] * n * n + kq_slope * va / dp * n)
    else:
        thrust = inp["rho"] * dp**4 * inp["kt0"] * abs(n) * n
        torque = inp["rho"] * dp**5 * inp["kq0"] * abs(n) * n

    ca = m2c(c["MA"], nu_r)
    for i, j in ((4, 0), (0, 4), (4, 2), (2, 4), (5, 0), (0, 5), (5, 1), (1, 5)):
        ca[i, j] = 0.0  # Munk moments removed, as in the file
    cmat = m2c(c["MRB"], nu_r) + ca
    d = np.diag(c["D0"])
    d[0, 0] *= np.exp(-inp["decay"] * rel)
    d[1, 1] *= np.exp(-inp["decay"] * rel)

    cl = c["CLa"] * alpha
    cd = c["CD0"] + c["k_induced"] * cl**2
    q_dyn = 0.5 * inp["rho"] * rel**2 * c["S"]
    f_drag, f_lift = q_dyn * cd, q_dyn * cl
    tau_lift = np.array([np.cos(alpha) * -f_drag - np.sin(alpha) * -f_lift, 0,
                         np.sin(alpha) * -f_drag + np.cos(alpha) * -f_lift, 0, 0, 0])

    k = c["k_cf"]
    fy, ny = strip_sum(v_r, nu_r[5], length, crossflow)
    fz, mz = strip_sum(w_r, -nu_r[4], length, crossflow) if vertical_crossflow else (0.0, 0.0)
    tau_cf = np.array([0, -k * fy, -k * fz, 0, k * mz, -k * ny])

    u_h2, u_v2 = u_r**2 + v_r**2, u_r**2 + w_r**2
    half_rho = 0.5 * inp["rho"]
    y_r = -half_rho * u_h2 * inp["rudder_area"] * inp["cl_rudder"] * rudder
    z_s = -half_rho * u_v2 * inp["stern_area"] * inp["cl_stern"] * stern
    x_r = -half_rho * u_h2 * inp["rudder_area"] * inp["cl_rudder"] * rudder**2
    x_s = -half_rho * u_v2 * inp["stern_area"] * inp["cl_stern"] * stern**2
    tau = np.array([(1 - inp["t_prop"]) * thrust + x_r + x_s, y_r, z_s,
                    inp["k_prop_scale"] * torque, -inp["x_stern"] * z_s, inp["x_rudder"] * y_r])

    g = gvect(c["W"], c["B"], theta, phi, inp["r_bg"], inp["r_bb"])
    nu_dot = nu_c_dot + np.linalg.solve(c["M"], tau + tau_lift + tau_cf
                                        - cmat @ nu_r - d @ nu_r - g)
    e, e1, e2, e3 = quat
    t_q = 0.5 * np.array([[-e1, -e2, -e3], [e, -e3, e2], [e3, e, -e1], [-e2, e1, e]])
    limits = np.array([dmax, dmax, inp["n_max"]])
    act_cmd = np.clip(command, -limits, limits)
    act_dot = (act_cmd - np.array([rudder, stern, rpm])) / np.array(
        [inp["t_delta"], inp["t_delta"], inp["t_n"]])
    return np.concatenate((rot @ nu[0:3], t_q @ omega, nu_dot, act_dot))


def reference_turn(inp, rpm, rudder_deg, stern_deg, duration, dt, **options):
    """A manoeuvre of the reference from rest (heading north, actuators zero): RK4 with the
    quaternion renormalised after each step. Returns the time series ``(steps + 1, 16)``."""
    x = np.zeros(16)
    x[3] = 1.0
    command = np.array([math.radians(rudder_deg), math.radians(stern_deg), rpm])
    out = [x]
    f = lambda s: reference_derivative(inp, s, command, **options)  # noqa: E731
    for _ in range(round(duration / dt)):
        k1 = f(x)
        k2 = f(x + 0.5 * dt * k1)
        k3 = f(x + 0.5 * dt * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * (k2 + k3) + k4)
        x[3:7] /= np.linalg.norm(x[3:7])
        out.append(x)
    return np.array(out)
