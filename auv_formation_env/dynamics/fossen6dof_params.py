"""The 6-DoF model's parameters: per-vehicle coefficients (from each vehicle's
:class:`TorpedoSpec`) stacked over the agent axis, and the ocean current.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..validation import InputError
from .vehicles import TorpedoSpec, derive_coefficients


@dataclass(frozen=True)
class Fossen6DofParams:
    """Per-agent coefficients stacked into arrays over the agent axis, plus the ocean current.

    Build with :meth:`from_specs`; a heterogeneous fleet is a list of different specs. Scalar
    fields have shape ``(agents,)``, vectors ``(agents, 3)``, matrices ``(agents, 6, 6)``.
    """

    names: tuple[str, ...]
    mass: np.ndarray
    weight: np.ndarray
    buoyancy: np.ndarray
    cg: np.ndarray
    cb: np.ndarray
    rigid_body_mass: np.ndarray  # (6, 6, agents): MRB about the CO, agent axis last
    rigid_body_mass_nonzero: tuple[tuple[int, int], ...]  # entries nonzero for some agent
    added_mass: np.ndarray  # (agents, 6), diagonal of MA
    mass_matrix_inverse: np.ndarray  # (6, 6, agents), agent axis last
    mass_matrix_inverse_nonzero: tuple[tuple[int, int], ...]
    linear_damping: np.ndarray  # (agents, 6)
    linear_damping_decay: np.ndarray
    half_rho_lift_area: np.ndarray
    zero_lift_drag: np.ndarray
    lift_slope: np.ndarray
    induced_drag_factor: np.ndarray
    cross_flow_factor: np.ndarray
    hull_length: np.ndarray
    crossflow_strips: np.ndarray  # (agents,) bool: Fossen's 21-node sum instead of the integral
    rudder_factor: np.ndarray
    rudder_x: np.ndarray
    stern_factor: np.ndarray
    stern_x: np.ndarray
    rudder_max: np.ndarray
    stern_max: np.ndarray
    rudder_time_constant: np.ndarray
    stern_time_constant: np.ndarray
    rpm_max: np.ndarray
    rpm_time_constant: np.ndarray
    prop_thrust_factor: np.ndarray
    prop_torque_factor: np.ndarray
    prop_diameter: np.ndarray
    kt0: np.ndarray
    kq0: np.ndarray
    kt_slope: np.ndarray
    kq_slope: np.ndarray
    wake_factor: np.ndarray
    thrust_deduction: np.ndarray
    roll_torque_scale: np.ndarray
    restoring_arm: tuple[np.ndarray, np.ndarray, np.ndarray]  # components of W r_g - B r_b (N m)
    current: np.ndarray  # NED current velocity (m/s), broadcast against (..., agents, 3)

    @classmethod
    def from_specs(
        cls, specs: Sequence[TorpedoSpec], current: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0)
    ) -> Fossen6DofParams:
        """Stack the coefficients of one spec per agent; ``current`` is NED (m/s)."""
        if len(specs) == 0:
            raise InputError("specs: got an empty list; allowed: one TorpedoSpec per agent")
        co = [derive_coefficients(s) for s in specs]
        stack = lambda name: np.array([getattr(c, name) for c in co], dtype=float)  # noqa: E731
        mrb = np.ascontiguousarray(np.moveaxis(stack("rigid_body_mass"), 0, -1))
        minv = np.ascontiguousarray(np.moveaxis(stack("mass_matrix_inverse"), 0, -1))
        current = np.asarray(current, dtype=float)
        if current.shape[-1:] != (3,) or not np.all(np.isfinite(current)):
            raise InputError(f"current: got {current.tolist()}; allowed: finite (..., 3) NED m/s")
        return cls(
            names=tuple(s.name for s in specs),
            mass=stack("mass"),
            weight=stack("weight"),
            buoyancy=stack("buoyancy"),
            cg=stack("cg"),
            cb=stack("cb"),
            rigid_body_mass=mrb,
            rigid_body_mass_nonzero=_nonzero_entries(mrb),
            added_mass=stack("added_mass"),
            mass_matrix_inverse=minv,
            mass_matrix_inverse_nonzero=_nonzero_entries(minv),
            linear_damping=stack("linear_damping"),
            linear_damping_decay=stack("linear_damping_decay"),
            half_rho_lift_area=0.5 * np.array([s.density for s in specs]) * stack("lift_area"),
            zero_lift_drag=stack("zero_lift_drag"),
            lift_slope=stack("lift_slope"),
            induced_drag_factor=stack("induced_drag_factor"),
            cross_flow_factor=stack("cross_flow_factor"),
            hull_length=np.array([spec.length for spec in specs], dtype=float),
            crossflow_strips=np.array([spec.crossflow == "strips" for spec in specs]),
            rudder_factor=stack("rudder_factor"),
            rudder_x=stack("rudder_x"),
            stern_factor=stack("stern_factor"),
            stern_x=stack("stern_x"),
            rudder_max=stack("rudder_max"),
            stern_max=stack("stern_max"),
            rudder_time_constant=stack("rudder_time_constant"),
            stern_time_constant=stack("stern_time_constant"),
            rpm_max=stack("rpm_max"),
            rpm_time_constant=stack("rpm_time_constant"),
            prop_thrust_factor=stack("prop_thrust_factor"),
            prop_torque_factor=stack("prop_torque_factor"),
            prop_diameter=stack("prop_diameter"),
            kt0=stack("kt0"),
            kq0=stack("kq0"),
            kt_slope=stack("kt_slope"),
            kq_slope=stack("kq_slope"),
            wake_factor=stack("wake_factor"),
            thrust_deduction=stack("thrust_deduction"),
            roll_torque_scale=stack("roll_torque_scale"),
            restoring_arm=tuple(
                stack("weight") * stack("cg")[:, k] - stack("buoyancy") * stack("cb")[:, k]
                for k in range(3)
            ),
            current=current,
        )

    @cached_property
    def has_current(self) -> bool:
        """Whether any current is set; computed once, since the derivative asks every call."""
        return bool(np.any(self.current != 0))

    @cached_property
    def crossflow_mode(self) -> str:
        """"exact", "strips" or "mixed" over the agents; computed once."""
        if self.crossflow_strips.all():
            return "strips"
        return "mixed" if self.crossflow_strips.any() else "exact"

    @property
    def n_agents(self) -> int:
        return len(self.names)


def _nonzero_entries(matrices: np.ndarray) -> tuple[tuple[int, int], ...]:
    """(i, j) of the entries of a stack ``(n, m, agents)`` that are nonzero for some agent."""
    return tuple((int(i), int(j)) for i, j in np.argwhere(np.any(matrices != 0, axis=-1)))
