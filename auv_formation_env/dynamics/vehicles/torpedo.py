"""Geometry-driven parameter sets for torpedo-shaped AUVs (Fossen 2021, §8.4.2).

A :class:`TorpedoSpec` holds what one would measure or look up for a vehicle: hull length and
diameter, fin areas and positions, the propeller, actuator limits and a few damping time constants.
:func:`derive_coefficients` turns it into the model's coefficients with the handbook's recipes:
the hull is a prolate spheroid with semi-axes (L/2, D/2); its rigid-body inertia is that of a solid
spheroid of the displaced mass; added mass follows Lamb's k-factors; linear damping is set through
time constants and damping ratios; hull lift and drag follow the wing model of Beard and McLain
(2012) as used by Fossen; cross-flow drag uses strip theory with Hoerner's 2-D drag curve.

Another torpedo-shaped vehicle is a new spec, not new code. Every default below cites its source.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ...validation import InputError

#: Cross-flow summation choices of :class:`TorpedoSpec` (see its ``crossflow`` attribute).
CROSSFLOW_KINDS = ("exact", "strips")
#: Gravitational acceleration (m/s^2), standard value.
GRAVITY = 9.81

#: Hoerner's 2-D cross-flow drag coefficient against B/(2T), digitised (Hoerner 1965,
#: *Fluid-Dynamic Drag*; table as tabulated in Fossen 2021, §6.7 and the MSS toolbox).
HOERNER_B_OVER_2T = np.array([
    0.0109, 0.1766, 0.3530, 0.4519, 0.4728, 0.4929, 0.4933, 0.5585, 0.6464, 0.8336,
    0.9880, 1.3081, 1.6392, 1.8600, 2.3129, 2.6000, 3.0088, 3.4508, 3.7379, 4.0031,
])
HOERNER_CD_2D = np.array([
    1.9661, 1.9657, 1.8976, 1.7872, 1.5837, 1.2786, 1.2108, 1.0836, 0.9986, 0.8796,
    0.8284, 0.7599, 0.6914, 0.6571, 0.6307, 0.5962, 0.5868, 0.5859, 0.5599, 0.5593,
])


@dataclass(frozen=True)
class PropellerSpec:
    """A fixed-pitch propeller with thrust and torque linear in the advance number J.

    K_T(J) = K_T0 + (K_Tmax - K_T0) J / J_max, likewise K_Q, fitted between J = 0 and J = J_max
    (Fossen 2021, §8.4.2, for the REMUS 100's Wageningen B3-71.8 screw).

    Attributes:
        diameter: propeller diameter (m).
        kt0: thrust coefficient at J = 0 (-).
        kq0: torque coefficient at J = 0 (-).
        kt_max: thrust coefficient at J = j_max (-).
        kq_max: torque coefficient at J = j_max (-).
        j_max: advance number at which kt_max and kq_max hold (-).
        wake_factor: advance speed over vehicle speed, 1 - w (-).
        thrust_deduction: t in X = (1 - t) T (-).
        max_rpm: shaft speed limit (rpm), saturates |n|.
        time_constant: first-order lag from commanded to actual shaft speed (s).
        roll_torque_scale: factor on the propeller torque reaction in roll (-).
    """

    diameter: float = 0.14  # m, 5.5 in screw (Allen, Vorus & Prestero 2000)
    kt0: float = 0.4566  # Wageningen B3-71.8 at J = 0 (Fossen 2021, §8.4.2)
    kq0: float = 0.0700  # idem
    kt_max: float = 0.1798  # Wageningen B3-71.8 at J = 0.6632 (Fossen 2021, §8.4.2)
    kq_max: float = 0.0312  # idem
    j_max: float = 0.6632  # = 0.944 * 2.5 / (0.14 * 1525 / 60), the top-speed operating point
    wake_factor: float = 0.944  # Va = 0.944 U (Allen, Vorus & Prestero 2000)
    thrust_deduction: float = 0.1  # Fossen 2021, §8.4.2
    max_rpm: float = 1525.0  # rpm at the 2.5 m/s top speed (Allen, Vorus & Prestero 2000)
    time_constant: float = 1.0  # s (Fossen's remus100 vehicle file, T_n)
    roll_torque_scale: float = 0.1  # Fossen's remus100 file scales K_prop by 1/10 "to match exp."


@dataclass(frozen=True)
class FinSpec:
    """A pair of control surfaces acting as one (rudder or stern planes).

    Attributes:
        area: total planform area (m^2).
        lift_slope: lift coefficient per radian of deflection (1/rad).
        x: longitudinal position of the fins' centre of pressure from the CO (m); None -> -L/2.
        max_angle_deg: deflection limit (deg), saturates the commanded and actual angle.
        time_constant: first-order lag from commanded to actual angle (s).
    """

    area: float = 2 * 0.00665  # m^2, two fins of 0.00665 m^2 (Fossen's remus100 file, S_fin)
    lift_slope: float = 0.5  # 1/rad (Fossen 2021, §8.4.2: rudder C_L_delta = 0.5)
    x: float | None = None  # m; the handbook puts the fins at the tail, x = -L/2
    max_angle_deg: float = 15.0  # deg (Fossen's remus100 file, deltaMax)
    time_constant: float = 0.1  # s (Fossen's remus100 file, T_delta)


@dataclass(frozen=True)
class TorpedoSpec:
    """Everything needed to build a torpedo-shaped AUV model; see the module docstring.

    Attributes:
        name: registry name.
        description: one line, with the source of the geometry.
        length: hull length L (m).
        diameter: hull diameter D (m).
        density: water density rho (kg/m^3).
        mass: vehicle mass (kg); None -> the displaced mass of the spheroid (neutral buoyancy).
        cg: centre of gravity from the CO, body axes (m); z > 0 is below the CO.
        cb: centre of buoyancy from the CO (m).
        axial_drag_coefficient: C_d on the frontal area pi D^2 / 4 (-).
        lift_area_fraction: hull "wing" area S as a fraction of L D (-).
        oswald_efficiency: Oswald number e of the hull-as-wing model (-).
        roll_added_inertia_ratio: A44 / Ix (-).
        surge_time_constant, sway_time_constant, heave_time_constant, yaw_time_constant:
            time constants (s) setting the low-speed linear damping D_ii = M_ii / T_i.
        roll_damping_ratio, pitch_damping_ratio: relative damping of roll and pitch (-).
        linear_damping_decay: the surge and sway linear damping fade as exp(-k U_r), k in s/m,
            since quadratic drag dominates at speed.
        rudder, stern: control surfaces.
        propeller: the screw.
        crossflow: how the cross-flow drag is summed along the hull: "exact" (the closed-form
            strip-theory integral) or "strips" (the 21-node sum of Fossen's remus100 file and
            ``crossFlowDrag``: nodes x_k = -L/2 + k L/20, k = 0..20, each weighted L/20, so the
            end strips count in full and the hull is effectively 21/20 L long).
    """

    name: str
    description: str
    length: float
    diameter: float
    density: float = 1026.0  # kg/m^3, sea water (Fossen 2021, §8.4.2)
    mass: float | None = None
    cg: tuple[float, float, float] = (0.0, 0.0, 0.02)  # m (Fossen 2021, §8.4.2, r_bg)
    cb: tuple[float, float, float] = (0.0, 0.0, 0.0)  # m (Fossen 2021, §8.4.2, r_bb)
    axial_drag_coefficient: float = 0.42  # REMUS 100 (Allen, Vorus & Prestero 2000)
    lift_area_fraction: float = 0.7  # S = 0.7 L D (Fossen 2021, §8.4.2)
    oswald_efficiency: float = 0.7  # Fossen 2021, §8.4.2 (after Beard & McLain 2012)
    roll_added_inertia_ratio: float = 0.3  # A44 = 0.3 Ix (Fossen 2021, §8.4.2)
    surge_time_constant: float = 20.0  # s (Fossen 2021, §8.4.2)
    sway_time_constant: float = 20.0  # s (Fossen 2021, §8.4.2)
    heave_time_constant: float = 20.0  # s, equal to sway for a body of revolution
    yaw_time_constant: float = 1.0  # s (Fossen's remus100 file, T_yaw)
    roll_damping_ratio: float = 0.3  # - (Fossen 2021, §8.4.2)
    pitch_damping_ratio: float = 0.8  # - (Fossen 2021, §8.4.2)
    linear_damping_decay: float = 3.0  # s/m (Fossen's remus100 file: exp(-3 U_r))
    rudder: FinSpec = field(default_factory=FinSpec)
    stern: FinSpec = field(default_factory=lambda: FinSpec(lift_slope=0.7))  # C_L = 0.7 (§8.4.2)
    propeller: PropellerSpec = field(default_factory=PropellerSpec)
    crossflow: str = "exact"

    def __post_init__(self) -> None:
        if self.crossflow not in CROSSFLOW_KINDS:
            raise InputError(f"{self.name}.crossflow: got {self.crossflow!r}; allowed: "
                             f"{', '.join(CROSSFLOW_KINDS)}")
        positive = (
            "length", "diameter", "density", "axial_drag_coefficient", "lift_area_fraction",
            "oswald_efficiency", "surge_time_constant", "sway_time_constant",
            "heave_time_constant", "yaw_time_constant", "roll_damping_ratio",
            "pitch_damping_ratio",
        )
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise InputError(f"{self.name}.{name}: got {value!r}; allowed: a finite number > 0")
        if self.diameter >= self.length:
            raise InputError(
                f"{self.name}.diameter: got {self.diameter} >= length {self.length}; allowed: a "
                "slender hull (diameter < length), as the prolate-spheroid formulas require"
            )
        if self.mass is not None and not self.mass > 0:
            raise InputError(f"{self.name}.mass: got {self.mass!r}; allowed: None or > 0 kg")
        for part in (self.rudder, self.stern):
            if not (0 < part.max_angle_deg < 90 and part.time_constant > 0 and part.area > 0):
                raise InputError(f"{self.name}: fin {part}: need 0 < max_angle_deg < 90, "
                                 "time_constant > 0, area > 0")
        p = self.propeller
        if not (p.diameter > 0 and p.max_rpm > 0 and p.time_constant > 0 and p.j_max > 0):
            raise InputError(f"{self.name}: propeller {p}: need positive diameter, max_rpm, "
                             "time_constant and j_max")


@dataclass(frozen=True)
class TorpedoCoefficients:
    """Model coefficients of one vehicle, derived from a :class:`TorpedoSpec` (SI units)."""

    mass: float
    weight: float
    buoyancy: float
    cg: np.ndarray
    cb: np.ndarray
    rigid_body_mass: np.ndarray  # MRB about the CO, 6x6
    added_mass: np.ndarray  # diagonal of MA, 6
    mass_matrix: np.ndarray  # M = MRB + MA, 6x6
    mass_matrix_inverse: np.ndarray
    linear_damping: np.ndarray  # diagonal of D at zero speed, 6
    linear_damping_decay: float
    lift_area: float
    zero_lift_drag: float  # CD_0 on lift_area
    lift_slope: float  # CL_alpha (1/rad)
    induced_drag_factor: float  # CD = CD_0 + k CL^2
    cross_flow_factor: float  # 1/2 rho D Cd_2D (kg/m^3 * m)
    rudder_factor: float  # 1/2 rho A C_L (kg/m)
    rudder_x: float
    stern_factor: float
    stern_x: float
    rudder_max: float  # rad
    stern_max: float  # rad
    rudder_time_constant: float
    stern_time_constant: float
    rpm_max: float
    rpm_time_constant: float
    prop_thrust_factor: float  # rho D^4
    prop_torque_factor: float  # rho D^5
    prop_diameter: float
    kt0: float
    kq0: float
    kt_slope: float  # dKT/dJ
    kq_slope: float
    wake_factor: float
    thrust_deduction: float
    roll_torque_scale: float
    roll_frequency: float  # rad/s, natural frequency in roll
    pitch_frequency: float


def lamb_k_factors(length: float, diameter: float) -> tuple[float, float, float]:
    """Lamb's added-mass k-factors (k1 surge, k2 sway/heave, k' pitch/yaw) of a prolate spheroid.

    Fossen 2021, §8.4.2 (after Lamb 1932), with eccentricity e = sqrt(1 - (b/a)^2).
    """
    a, b = length / 2, diameter / 2
    e = math.sqrt(1 - (b / a) ** 2)
    log_term = math.log((1 + e) / (1 - e))
    alpha0 = 2 * (1 - e**2) / e**3 * (0.5 * log_term - e)
    beta0 = 1 / e**2 - (1 - e**2) / (2 * e**3) * log_term
    k1 = alpha0 / (2 - alpha0)
    k2 = beta0 / (2 - beta0)
    k_prime = e**4 * (beta0 - alpha0) / ((2 - e**2) * (2 * e**2 - (2 - e**2) * (beta0 - alpha0)))
    return k1, k2, k_prime


def skew(v: np.ndarray) -> np.ndarray:
    """S(v) with S(v) w = v x w."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def derive_coefficients(spec: TorpedoSpec) -> TorpedoCoefficients:
    """Turn a geometric description into model coefficients (Fossen 2021, §8.4.2)."""
    rho, length, diameter = spec.density, spec.length, spec.diameter
    a, b = length / 2, diameter / 2
    displaced_mass = 4 / 3 * math.pi * rho * a * b**2  # prolate spheroid volume * rho
    mass = displaced_mass if spec.mass is None else spec.mass
    cg, cb = np.asarray(spec.cg, float), np.asarray(spec.cb, float)

    # Rigid-body inertia of a solid spheroid about the CG, moved to the CO (Fossen 2021, Eq. 3.44).
    ix = 2 / 5 * mass * b**2
    iy = 1 / 5 * mass * (a**2 + b**2)
    mrb_cg = np.diag([mass, mass, mass, ix, iy, iy])
    h = np.eye(6)
    h[0:3, 3:6] = skew(cg).T
    mrb = h.T @ mrb_cg @ h

    k1, k2, k_prime = lamb_k_factors(length, diameter)
    added = np.array([
        displaced_mass * k1, displaced_mass * k2, displaced_mass * k2,
        spec.roll_added_inertia_ratio * ix, k_prime * iy, k_prime * iy,
    ])
    m_total = mrb + np.diag(added)

    weight = mass * GRAVITY
    buoyancy = displaced_mass * GRAVITY
    metacentric = cg[2] - cb[2]
    roll_frequency = math.sqrt(max(weight * metacentric, 0.0) / m_total[3, 3])
    pitch_frequency = math.sqrt(max(weight * metacentric, 0.0) / m_total[4, 4])
    linear_damping = np.array([
        m_total[0, 0] / spec.surge_time_constant,
        m_total[1, 1] / spec.sway_time_constant,
        m_total[2, 2] / spec.heave_time_constant,
        m_total[3, 3] * 2 * spec.roll_damping_ratio * roll_frequency,
        m_total[4, 4] * 2 * spec.pitch_damping_ratio * pitch_frequency,
        m_total[5, 5] / spec.yaw_time_constant,
    ])

    lift_area = spec.lift_area_fraction * length * diameter
    aspect = diameter**2 / lift_area  # span = diameter (Fossen 2021, §8.4.2)
    zero_lift_drag = spec.axial_drag_coefficient * math.pi * b**2 / lift_area
    lift_slope = math.pi * aspect / (1 + math.sqrt(1 + (aspect / 2) ** 2))

    cd_2d = float(np.interp(diameter / (2 * diameter), HOERNER_B_OVER_2T, HOERNER_CD_2D))

    prop = spec.propeller
    return TorpedoCoefficients(
        mass=mass,
        weight=weight,
        buoyancy=buoyancy,
        cg=cg,
        cb=cb,
        rigid_body_mass=mrb,
        added_mass=added,
        mass_matrix=m_total,
        mass_matrix_inverse=np.linalg.inv(m_total),
        linear_damping=linear_damping,
        linear_damping_decay=spec.linear_damping_decay,
        lift_area=lift_area,
        zero_lift_drag=zero_lift_drag,
        lift_slope=lift_slope,
        induced_drag_factor=1 / (math.pi * spec.oswald_efficiency * aspect),
        cross_flow_factor=0.5 * rho * diameter * cd_2d,
        rudder_factor=0.5 * rho * spec.rudder.area * spec.rudder.lift_slope,
        rudder_x=-a if spec.rudder.x is None else spec.rudder.x,
        stern_factor=0.5 * rho * spec.stern.area * spec.stern.lift_slope,
        stern_x=-a if spec.stern.x is None else spec.stern.x,
        rudder_max=math.radians(spec.rudder.max_angle_deg),
        stern_max=math.radians(spec.stern.max_angle_deg),
        rudder_time_constant=spec.rudder.time_constant,
        stern_time_constant=spec.stern.time_constant,
        rpm_max=prop.max_rpm,
        rpm_time_constant=prop.time_constant,
        prop_thrust_factor=rho * prop.diameter**4,
        prop_torque_factor=rho * prop.diameter**5,
        prop_diameter=prop.diameter,
        kt0=prop.kt0,
        kq0=prop.kq0,
        kt_slope=(prop.kt_max - prop.kt0) / prop.j_max,
        kq_slope=(prop.kq_max - prop.kq0) / prop.j_max,
        wake_factor=prop.wake_factor,
        thrust_deduction=prop.thrust_deduction,
        roll_torque_scale=prop.roll_torque_scale,
        roll_frequency=roll_frequency,
        pitch_frequency=pitch_frequency,
    )

