"""The registry of vehicle models a scenario's ``model`` names, with each model's parameters.

Each model owns its parameter section (the scenario's ``[vehicle]`` table): a frozen dataclass
whose fields are that model's numbers. The fleet that integrates a model registers under the same
name in ``core.fleet.FLEETS``; this table sits below the task layer so a scenario can check its
model and parameters without importing the fleets.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

from ..registry import Registry
from ..validation import InputError, is_number
from .delayed_nonlinear import check_state_delay
from .vehicles import VEHICLES

#: Every action level a fleet may offer.
ACTION_LEVELS = ("acceleration", "velocity", "actuator")


def _per_follower_tuple(name: str, values: Any) -> Any:
    """One number means one value for every follower; lists become tuples."""
    if is_number(values):
        return (values,)
    return tuple(values) if isinstance(values, list) else values


def check_per_follower(name: str, values: Any, n: int) -> None:
    """One value > 0, or one per follower (``n``)."""
    if not isinstance(values, tuple):
        raise InputError(f"{name}: got {values!r}; allowed: a number > 0 or a list of one per "
                         f"follower ({n})")
    if len(values) not in (1, n) or not all(
        is_number(v) and math.isfinite(v) and v > 0 for v in values
    ):
        raise InputError(f"{name}: got {values!r}; allowed: one value > 0 or one per follower "
                         f"({n})")


@dataclass(frozen=True)
class Parameters:
    """A model's parameters: ``PER_FOLLOWER`` fields take one value or one per follower."""

    PER_FOLLOWER = ()

    def __post_init__(self) -> None:
        for name in self.PER_FOLLOWER:
            object.__setattr__(self, name, _per_follower_tuple(name, getattr(self, name)))

    def check(self, n_followers: int, step: float) -> None:
        """Checks that need the scenario: the follower count and the integration step (s)."""
        for name in self.PER_FOLLOWER:
            check_per_follower(name, getattr(self, name), n_followers)


@dataclass(frozen=True)
class DoubleIntegratorParameters(Parameters):
    """The paper's Eq. 15 point has no parameters."""


@dataclass(frozen=True)
class KinematicParameters(Parameters):
    """Eq. 11-14: time constants (s) and hand-point distance (m), one value for all followers
    or one per follower. The paper gives none."""

    lambda_v: tuple[float, ...] = (1.0,)
    """Surge-speed time constant (s)."""
    lambda_r: tuple[float, ...] = (0.5,)
    """Yaw-rate time constant (s)."""
    lambda_z: tuple[float, ...] = (1.0,)
    """Heave time constant (s)."""
    hand_distance: tuple[float, ...] = (0.5,)
    """Hand-point distance ahead of the centre of gravity (m)."""

    PER_FOLLOWER = ("lambda_v", "lambda_r", "lambda_z", "hand_distance")


@dataclass(frozen=True)
class DelayedNonlinearParameters(Parameters):
    """The paper's Eq. 29 vehicle. The paper gives no values."""

    linear_damping: tuple[float, ...] = (0.1,)
    """c_i (1/s), one for all or one per follower."""
    nonlinear_gain: float = -0.3
    """A (m/s^2)."""
    delayed_nonlinear_gain: float = 0.2
    """B (m/s^2)."""
    state_delay: tuple[float, ...] = (0.1,)
    """tau_i (s), one for all or one per follower; whole multiples of dt / substeps."""

    PER_FOLLOWER = ("linear_damping", "state_delay")

    def check(self, n_followers: int, step: float) -> None:
        super().check(n_followers, step)
        for name in ("nonlinear_gain", "delayed_nonlinear_gain"):
            value = getattr(self, name)
            if not (is_number(value) and math.isfinite(value)):
                raise InputError(f"{name}: got {value!r}; allowed: a finite number (m/s^2)")
        check_state_delay(self.state_delay, step)


@dataclass(frozen=True)
class Fossen6DofParameters(Parameters):
    """The 6-DoF torpedo model: which parameter sets fly."""

    vehicles: tuple[str, ...] = ("remus100",)
    """Names in ``dynamics.vehicles.VEHICLES``, cycled over the followers."""

    def __post_init__(self) -> None:
        if isinstance(self.vehicles, list):
            object.__setattr__(self, "vehicles", tuple(self.vehicles))

    def check(self, n_followers: int, step: float) -> None:
        unknown = [v for v in self.vehicles if v not in VEHICLES]
        if not self.vehicles or unknown or isinstance(self.vehicles, str):
            raise InputError(f"vehicles: got {self.vehicles!r}; allowed: names from "
                             f"{', '.join(sorted(VEHICLES))}")


@dataclass(frozen=True)
class VehicleModel:
    """A vehicle model's entry: its name, the action levels its fleet takes, its parameter
    section's class, and whether it steers by a heading (else it is a point whose acceleration
    is commanded directly, as the composed baselines need to know)."""

    name: str
    action_levels: tuple[str, ...] = ("acceleration", "velocity")
    parameters: type = DoubleIntegratorParameters
    steered: bool = False


#: Vehicle models by name (``Scenario.model``).
MODELS: Registry[VehicleModel] = Registry("scenario.model", VehicleModel)


def register_model(name: str, action_levels: tuple[str, ...] = ("acceleration", "velocity"),
                   parameters: type = DoubleIntegratorParameters,
                   steered: bool = False) -> VehicleModel:
    """Register a vehicle model name (its fleet registers in ``core.fleet.FLEETS``)."""
    return MODELS.register(name, VehicleModel(name, tuple(action_levels), parameters, steered))


def parameter_names(name: str) -> tuple[str, ...]:
    """The fields of model ``name``'s parameter section."""
    return tuple(f.name for f in fields(MODELS.get(name).parameters))


register_model("double_integrator")
register_model("kinematic", parameters=KinematicParameters, steered=True)
register_model("fossen6dof", ACTION_LEVELS, Fossen6DofParameters, steered=True)
register_model("delayed_nonlinear", parameters=DelayedNonlinearParameters)
