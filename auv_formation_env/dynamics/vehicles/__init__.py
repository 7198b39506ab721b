"""Vehicle parameter sets, by name. Each is a :class:`TorpedoSpec`: data with its sources."""

from __future__ import annotations

from ...registry import Registry
from .torpedo import FinSpec, PropellerSpec, TorpedoCoefficients, TorpedoSpec, derive_coefficients

#: REMUS 100 as formulated in Fossen (2021), §8.4.2 and the handbook's remus100 vehicle file:
#: L = 1.6 m, D = 0.19 m; top speed 2.5 m/s at 1525 rpm (Allen, Vorus & Prestero, OCEANS 2000).
REMUS100 = TorpedoSpec(
    name="remus100",
    description="REMUS 100 (Fossen 2021 §8.4.2; Allen, Vorus & Prestero 2000)",
    length=1.6,  # m (Fossen 2021, §8.4.2)
    diameter=0.19,  # m (Fossen 2021, §8.4.2)
)

#: A REMUS 600-sized vehicle for heterogeneous fleets. Hull length 3.25 m and diameter 0.324 m are
#: the REMUS 600's published dimensions (Kongsberg product data); fins and propeller are NOT
#: published: they are the REMUS 100's scaled by the diameter ratio (areas by its square), and the
#: rpm limit puts the screw at the REMUS 100's top-speed advance number for 2.6 m/s (5 kn, the
#: REMUS 600's published top speed): n = 0.944 * 2.6 / (0.6632 * 0.239) * 60 = 929 rpm.
_SCALE = 0.324 / 0.19
REMUS600_SCALED = TorpedoSpec(
    name="remus600-scaled",
    description="REMUS 600-sized hull (Kongsberg data), fins and screw scaled from the REMUS 100",
    length=3.25,  # m (Kongsberg REMUS 600 data)
    diameter=0.324,  # m (Kongsberg REMUS 600 data)
    cg=(0.0, 0.0, 0.02 * _SCALE),  # m, REMUS 100 metacentric height scaled
    rudder=FinSpec(area=2 * 0.00665 * _SCALE**2),
    stern=FinSpec(area=2 * 0.00665 * _SCALE**2, lift_slope=0.7),
    propeller=PropellerSpec(diameter=0.14 * _SCALE, max_rpm=929.0),
)

#: Vehicle parameter sets by name (``Scenario.vehicles``).
VEHICLES: Registry[TorpedoSpec] = Registry("vehicle", TorpedoSpec)


def register_vehicle(spec: TorpedoSpec) -> TorpedoSpec:
    """Register a parameter set under its ``name``; a scenario may then fly it
    (``vehicles=(spec.name,)`` with the fossen6dof model)."""
    return VEHICLES.register(spec.name, spec)


register_vehicle(REMUS100)
register_vehicle(REMUS600_SCALED)


def get_vehicle(name: str) -> TorpedoSpec:
    """The parameter set called ``name``; ``ValueError`` listing the known ones otherwise."""
    return VEHICLES.get(name)


__all__ = [
    "REMUS100",
    "REMUS600_SCALED",
    "VEHICLES",
    "FinSpec",
    "PropellerSpec",
    "TorpedoCoefficients",
    "TorpedoSpec",
    "derive_coefficients",
    "get_vehicle",
    "register_vehicle",
]
