"""The registry of vehicle models a scenario's ``model`` names, and what each one accepts.

The fleet that integrates a model registers under the same name in ``fleet.FLEETS``; this table
sits below the task layer so a scenario can check its ``model`` without importing the fleets.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..registry import Registry

#: Every action level a fleet may offer.
ACTION_LEVELS = ("acceleration", "velocity", "actuator")


@dataclass(frozen=True)
class VehicleModel:
    """A vehicle model's entry: its name and the action levels its fleet takes."""

    name: str
    action_levels: tuple[str, ...] = ("acceleration", "velocity")


#: Vehicle models by name (``Scenario.model``).
MODELS: Registry[VehicleModel] = Registry("scenario.model", VehicleModel)


def register_model(name: str, action_levels: tuple[str, ...] = ("acceleration", "velocity")):
    """Register a vehicle model name (its fleet registers in ``fleet.FLEETS``)."""
    return MODELS.register(name, VehicleModel(name, tuple(action_levels)))


register_model("double_integrator")
register_model("kinematic")
register_model("fossen6dof", ACTION_LEVELS)
register_model("delayed_nonlinear")
