"""register_fleet passes a model's every property to the model registry (``steered`` did not reach
it, so composed baselines treated a user's heading-steered vehicle as a point)."""

from auv_formation_env.core.fleet import FLEETS, KinematicFleet, register_fleet
from auv_formation_env.dynamics.models import MODELS, KinematicParameters


def test_register_fleet_passes_steered_to_the_model():
    name = "test_steered_kinematic"
    try:
        register_fleet(name, KinematicFleet, parameters=KinematicParameters, steered=True)
        assert MODELS.get(name).steered is True
        assert FLEETS.get(name) is KinematicFleet
    finally:
        for registry in (MODELS, FLEETS):
            registry._entries.pop(name, None)
