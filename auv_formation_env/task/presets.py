"""The named scenario presets: the paper's settings and the 6-DoF fleets.

The REMUS 100 presets (``paper-remus``, ``remus-hybrid``) fly the ``remus100`` vehicle with its
default cross-flow, ``crossflow = "exact"`` (the strip-theory integral in closed form). It turns
7 % tighter than Fossen's remus100 file (8.34 deg/s and 17.2 m against 7.77 deg/s and 18.5 m at
1,525 rpm and 15 deg rudder), whose 21-node sum counts both end strips in full; ``"strips"``
matches the file's turn to 0.04 % in yaw rate and 0.2 % in radius. The default stays
``exact``: the sum's excess is a quadrature artefact, and changing it would change every REMUS
result (and the shipped ``ppo-remus``), which would need a versioned scenario. A vehicle
registered with ``replace(REMUS100, name=..., crossflow="strips")`` flies the file's turn
(``docs/reference/vehicles.md``).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from ..comms.delay import AcousticDelay, BernoulliLoss, ConstantDelay
from ..dynamics.models import (
    DelayedNonlinearParameters,
    DoubleIntegratorParameters,
    Fossen6DofParameters,
    KinematicParameters,
)
from ..validation import InputError
from .reference import ReferencePath
from .scenario_spec import Scenario
from .sections import FormationSpec, Randomisation, TopologySpec

PAPER_HOMOGENEOUS = Scenario(
    name="paper-homogeneous",
    description="Chen et al. (2022) §4.1: 1 virtual leader + 4 followers, printed graph, "
                "tau = 0.5 s, line abreast, Eq. 11 kinematics at the acceleration level",
    n_followers=4,
    model="kinematic",
    action_level="acceleration",
    dt=0.05,
    substeps=1,
    duration=60.0,
    topology=TopologySpec(kind="paper"),
    delay=ConstantDelay(tau=0.5),
    formation=FormationSpec(shape="line_abreast", spacing=5.0),
    reference=ReferencePath(kind="straight", speed=5.0, heading_deg=0.0),
    terminate_on_collision=False,
    collision_distance=0.2,
    near_miss_distance=1.0,
)

PRESETS: dict[str, Scenario] = {
    "paper-homogeneous": PAPER_HOMOGENEOUS,
    "paper-heterogeneous": replace(
        PAPER_HOMOGENEOUS,
        name="paper-heterogeneous",
        description="Chen et al. (2022) §4.2: the Eq. 29 vehicles with per-follower damping "
                    "c_i = 0.04-0.10 1/s and own-state delays 0.05-0.2 s, A = -0.3, B = 0.2 "
                    "m/s^2 (values chosen; the paper gives none), tau = 0.5 s",
        model="delayed_nonlinear",
        vehicle=DelayedNonlinearParameters(
            linear_damping=(0.04, 0.06, 0.08, 0.10),  # 1/s
            nonlinear_gain=-0.3,  # m/s^2
            delayed_nonlinear_gain=0.2,  # m/s^2
            state_delay=(0.05, 0.10, 0.15, 0.20),  # s
        ),
    ),
    "heterogeneous-kinematic": replace(
        PAPER_HOMOGENEOUS,
        name="heterogeneous-kinematic",
        description="The §4.1 setting with a heterogeneous Eq. 11 group (per-follower time "
                    "constants and hand-point distances), tau = 0.5 s",
        vehicle=KinematicParameters(
            lambda_v=(0.5, 1.0, 1.5, 2.0),  # s
            lambda_r=(0.3, 0.5, 0.7, 0.9),  # s
            lambda_z=(0.6, 0.8, 1.0, 1.2),  # s
            hand_distance=(0.4, 0.5, 0.6, 0.7),  # m
        ),
    ),
    "paper-double-integrator": replace(
        PAPER_HOMOGENEOUS,
        name="paper-double-integrator",
        description="The paper's graph and delay on the double integrator of Eq. 15, where "
                    "its theory is exact",
        model="double_integrator",
        vehicle=DoubleIntegratorParameters(),
    ),
    "paper-random-delay": replace(
        PAPER_HOMOGENEOUS,
        name="paper-random-delay",
        description="The paper's scenario with the delay model and its bound drawn per episode "
                    "(constant, uniform or per-link; tau or tau_max ~ U(0, 1.5) s) and "
                    "Bernoulli loss p ~ U(0, 0.2)",
        randomisation=Randomisation(delay_kinds=("constant", "uniform", "per_link"),
                                    tau_range=(0.0, 1.5), loss_range=(0.0, 0.2)),
    ),
    "random-topology": replace(
        PAPER_HOMOGENEOUS,
        name="random-topology",
        description="Four followers, graph drawn per episode (ring, line, star, complete, "
                    "random), delay model and bound drawn per episode",
        topology=TopologySpec(kind="ring"),
        randomisation=Randomisation(delay_kinds=("constant", "uniform"), tau_range=(0.0, 1.5),
                                    topology_kinds=("ring", "line", "star", "complete",
                                                    "random")),
    ),
    "switching-topology": replace(
        PAPER_HOMOGENEOUS,
        name="switching-topology",
        description="Four followers whose graph switches every 10 s on average among ring, "
                    "line, star and complete, constant tau = 0.5 s",
        topology=TopologySpec(kind="ring", switching="random",
                              switching_pool=("ring", "line", "star", "complete"),
                              mean_dwell=10.0),
    ),
    "paper-remus": replace(
        PAPER_HOMOGENEOUS,
        name="paper-remus",
        description="The §4.1 graph, line abreast and tau = 0.5 s on four REMUS 100 vehicles "
                    "(6-DoF, acceleration level through the autopilots) at 1.5 m/s and 20 m "
                    "depth, spacing 10 m",
        model="fossen6dof",
        vehicle=Fossen6DofParameters(vehicles=("remus100",)),  # exact cross-flow (module doc)
        duration=120.0,
        initial_depth=20.0,  # m, clear of the surface for a 1.6 m hull
        initial_speed=1.5,  # m/s, REMUS 100 cruise (top speed 2.5 m/s at 1525 rpm)
        leader_spread=2.0,  # m; followers start within follower_spread of their slots
        follower_spread=4.0,  # m per axis around the slot: 10 - 2 * 4 = 2 m > collision_distance
        initial_layout="around_slots",
        max_acceleration=0.3,  # m/s^2 per unit action, as remus-hybrid
        max_speed=2.5,  # m/s, the REMUS 100's top speed (Allen, Vorus & Prestero 2000)
        max_yaw_rate_deg=8.0,  # deg/s, the REMUS 100 model at full rudder (8.3 deg/s)
        max_heave_rate=0.5,  # m/s, the depth autopilot's limit
        collision_distance=1.6,  # m, one hull length: closer, two hulls can touch
        near_miss_distance=5.0,  # m, about three hull lengths
        success_threshold=2.0,  # m, 20 % of the spacing, 1.25 hull lengths
        formation=FormationSpec(shape="line_abreast", spacing=10.0),
        reference=ReferencePath(kind="straight", speed=1.5, heading_deg=0.0),
    ),
    "remus-hybrid": Scenario(
        name="remus-hybrid",
        description="48 REMUS 100 vehicles in 4 clusters of 12 under the hybrid topology of §2.3, "
                    "acoustic delays, 10 % loss, TDMA sends every 2 s, grid formation",
        n_followers=48,
        model="fossen6dof",
        action_level="acceleration",
        dt=0.1,
        substeps=1,
        duration=300.0,
        vehicle=Fossen6DofParameters(vehicles=("remus100",)),
        initial_depth=20.0,
        initial_speed=1.5,
        follower_spread=3.0,
        initial_layout="around_slots",
        max_acceleration=0.3,
        max_speed=2.5,
        max_yaw_rate_deg=8.0,
        max_heave_rate=0.5,
        neighbour_slots=12,
        collision_distance=1.0,
        near_miss_distance=3.0,
        region_radius=2000.0,
        success_threshold=3.0,
        period=2.0,
        phase="tdma",
        topology=TopologySpec(kind="hybrid", clusters=4, cluster_size=12),
        delay=AcousticDelay(),
        loss=BernoulliLoss(p=0.1),
        formation=FormationSpec(shape="grid", spacing=15.0),
        reference=ReferencePath(kind="straight", speed=1.5),
    ),
}


def get_scenario(name: str | Scenario, /, **overrides: Any) -> Scenario:
    """A preset by name (or a Scenario as is), with overrides applied (``name=`` among them
    renames the scenario: the preset's name is positional only)."""
    if isinstance(name, Scenario):
        base = name
    else:
        try:
            base = PRESETS[name]
        except KeyError:
            raise InputError(f"scenario: got {name!r}; allowed: {', '.join(PRESETS)}") from None
    return base.with_overrides(**overrides) if overrides else base
