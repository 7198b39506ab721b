"""The scenario: frozen, validated configuration of one formation-control task.

A scenario says which vehicles fly, how they talk, what formation they hold along which path, how
actions are scaled and what is rewarded. Construction validates every field and raises
``ValueError`` naming the field, the value and what is allowed. Each field's docstring sits
under it (Sphinx autodoc shows them).
"""

from __future__ import annotations

import math
from dataclasses import MISSING, dataclass, field, fields, is_dataclass, replace
from typing import Any

import numpy as np

from ..comms.channel import MAX_TICKS, ChannelConfig, check_ticks
from ..comms.delay import DELAYS, LOSSES, DelayModel, LossModel, NoDelay, NoLoss
from ..comms.generators import MAX_NODES
from ..dynamics.models import ACTION_LEVELS, MODELS, Parameters
from ..validation import (
    InputError,
    check_field_types,
    choice,
    integer,
    is_number,
    nonneg,
    positive,
)
from .reference import ReferencePath
from .sections import FormationSpec, Randomisation, RewardWeights, TopologySpec

#: Values of Scenario.limits: the kinematic model's saturation, or the paper's unlimited model.
LIMITS = ("saturate", "none")
#: Largest fleet: the graph generators hold dense (n, n) matrices of n_followers + 1 nodes.
MAX_FOLLOWERS = MAX_NODES - 1
#: Longest episode, in steps (duration / dt).
MAX_STEPS = 10_000_000
#: Most memory one world's channel may keep (bytes); see :attr:`Scenario.channel_bytes`.
CHANNEL_MEMORY_LIMIT = 2 * 2**30
#: Model parameters that take one value for every follower or one per follower.
PER_FOLLOWER = tuple(name for _, m in MODELS.items() for name in m.parameters.PER_FOLLOWER)


@dataclass(frozen=True)
class Scenario:
    """One formation-control task. Every field is validated at construction."""

    name: str = "custom"
    """Label of the scenario (presets use their registry name)."""
    description: str = ""
    """One-line description."""
    n_followers: int = 4
    """Number of follower vehicles (the agents); the leader is node 0."""
    model: str = "kinematic"
    """Vehicle model of the followers, a name registered in ``dynamics.models.MODELS``:
    double_integrator, kinematic, fossen6dof or delayed_nonlinear (the paper's Eq. 29)."""
    action_level: str = "acceleration"
    """acceleration (the paper's Eq. 15 input), velocity (set-points) or actuator
    (fossen6dof only: rudder, stern plane, rpm)."""
    dt: float = 0.1
    """Control step (s); also the channel's tick."""
    substeps: int = 2
    """RK4 sub-steps per control step."""
    duration: float = 60.0
    """Episode length (s); truncation at duration / dt steps."""
    leader_spread: float = 4.0
    """Initial leader position uniform in (-spread, spread) per axis (m); the paper's 4."""
    follower_spread: float = 8.0
    """Initial follower positions uniform in (-spread, spread) per axis (m), the
    paper's 8; with around_slots, the spread around each slot."""
    initial_layout: str = "uniform"
    """"uniform" (positions uniform in the spreads, the paper's §4) or
    "around_slots" (each follower within follower_spread of its formation slot)."""
    initial_depth: float = 0.0
    """Added to every initial z (m)."""
    initial_speed: float = 5.0
    """Initial speed along the initial heading (m/s); the paper's 5 m/s."""
    max_acceleration: float = 2.0
    """Acceleration-level action scale (m/s^2 per unit action)."""
    max_speed: float = 8.0
    """Velocity-level surge scale (m/s) and, with limits "saturate", the kinematic
    model's speed limit; 8 m/s is 1.6 times the paper's 5 m/s, room to close the spread."""
    max_yaw_rate_deg: float = 30.0
    """Velocity-level yaw-rate scale (deg/s) and kinematic limit; 30 deg/s is a
    9.5 m radius at 5 m/s (the REMUS 100 model turns at 8.3 deg/s at full rudder)."""
    max_heave_rate: float = 1.0
    """Velocity-level heave-rate scale (m/s) and kinematic limit; the REMUS 100
    model dives at 0.88 m/s at 21 deg pitch."""
    limits: str = "saturate"
    """"saturate" (the kinematic model's commands are saturated at max_speed, 0 m/s below,
    max_yaw_rate_deg and max_heave_rate inside Eq. 13-14) or "none" (the paper-exact
    unlimited Eq. 11). The double integrator and the Eq. 29 model are never saturated; every
    model's state is guarded against values beyond physical bounds (``dynamics.integrate``)."""
    neighbour_slots: int = 4
    """K, the neighbour slots in each observation; >= the largest in-degree."""
    observation_blocks: tuple[str, ...] = ()
    """Registered observation blocks appended after the slots (``task.observation_blocks``),
    in this order; none by default."""
    collision_distance: float = 0.5
    """Separation (m) below which two vehicles collide."""
    near_miss_distance: float = 1.5
    """Separation (m) below which a near miss is penalised."""
    terminate_on_collision: bool = True
    """End the episode on a collision (else it is only penalised and
    counted); the paper's vehicles are points, so its presets only count."""
    region_radius: float = 500.0
    """The episode terminates when a follower is farther than this from the leader
    (m)."""
    success_threshold: float = 1.0
    """Formation error (m) counted as success."""
    period: float | None = None
    """Communication period (s); None sends every step."""
    phase: str = "none"
    """none, or tdma (the followers send in turn within each period)."""
    leader: str = "virtual"
    """"virtual" (node 0 is a scripted leader that follows the reference path exactly)
    or "agent" (node 0 is a vehicle of the followers' model, controlled as agent ``leader``
    and rewarded for tracking the reference point)."""
    vehicle: Parameters | None = None
    """The model's parameter section (``[vehicle]``), an instance of
    ``MODELS[model].parameters``; None means that model's defaults."""
    topology: TopologySpec = field(default_factory=TopologySpec)
    """The communication graph (:class:`TopologySpec`)."""
    delay: DelayModel = field(default_factory=NoDelay)
    """The delay model, a registered ``comms.delay.DELAYS`` class (``[delay]`` table:
    kind and that model's fields)."""
    loss: LossModel = field(default_factory=NoLoss)
    """The loss model, a registered ``comms.delay.LOSSES`` class."""
    formation: FormationSpec = field(default_factory=FormationSpec)
    """The formation (:class:`FormationSpec`)."""
    reference: ReferencePath = field(default_factory=ReferencePath)
    """The leader's reference path (:class:`ReferencePath`)."""
    rewards: RewardWeights = field(default_factory=RewardWeights)
    """The reward weights (:class:`RewardWeights`)."""
    randomisation: Randomisation = field(default_factory=Randomisation)
    """Conditions drawn per episode (:class:`Randomisation`)."""

    def __post_init__(self) -> None:
        check_field_types("scenario", self)
        object.__setattr__(self, "n_followers",
                           integer("scenario", "n_followers", self.n_followers, 1, MAX_FOLLOWERS))
        choice("scenario", "model", self.model, MODELS)
        choice("scenario", "action_level", self.action_level, ACTION_LEVELS)
        self._check_components()
        parameters = MODELS.get(self.model).parameters
        if self.vehicle is None:
            object.__setattr__(self, "vehicle", parameters())
        if type(self.vehicle) is not parameters:
            raise InputError(f"scenario.vehicle: got {self.vehicle!r} with model {self.model!r}; "
                             f"allowed: a {parameters.__name__} (the model's parameters)")
        choice("scenario", "limits", self.limits, LIMITS)
        if self.action_level not in MODELS.get(self.model).action_levels:
            takers = [n for n, m in MODELS.items() if self.action_level in m.action_levels]
            raise InputError(f"action_level: got {self.action_level!r} with model "
                             f"{self.model!r}; allowed: {self.action_level} only with "
                             f"{', '.join(takers)}")
        for name in ("dt", "duration", "max_acceleration", "max_speed", "max_yaw_rate_deg",
                     "max_heave_rate", "collision_distance", "near_miss_distance",
                     "region_radius", "success_threshold"):
            positive("scenario", name, getattr(self, name))
        for name in ("leader_spread", "follower_spread", "initial_speed"):
            nonneg("scenario", name, getattr(self, name))
        if not (is_number(self.initial_depth) and math.isfinite(self.initial_depth)):
            raise InputError(f"initial_depth: got {self.initial_depth!r}; allowed: finite (m)")
        object.__setattr__(self, "substeps",
                           integer("scenario", "substeps", self.substeps, 1, 100))
        if self.dt > self.duration:
            raise InputError(f"scenario.dt: got {self.dt:g} s with duration {self.duration:g} s; "
                             "allowed: dt <= duration (an episode of at least one step)")
        if self.duration / self.dt > MAX_STEPS:
            raise InputError(f"scenario.duration: got {self.duration:g} s at dt {self.dt:g} s, "
                             f"{self.duration / self.dt:.3g} steps; allowed: at most "
                             f"{MAX_STEPS:.0e} steps (duration / dt)")
        # A slot holds one in-link, and a follower hears at most the n_followers other nodes.
        k = self.neighbour_slots
        if not (isinstance(k, (int, np.integer)) and not isinstance(k, (bool, np.bool_))
                and 1 <= k <= self.n_followers):
            raise InputError(f"scenario.neighbour_slots: got {k!r}; allowed: an integer in "
                             f"1..{self.n_followers} (a follower hears at most the "
                             f"n_followers = {self.n_followers} other nodes)")
        object.__setattr__(self, "neighbour_slots", int(k))
        object.__setattr__(self, "observation_blocks", _check_blocks(self.observation_blocks))
        self.vehicle.check(self.n_followers, self.dt / self.substeps)
        choice("scenario", "phase", self.phase, ("none", "tdma"))
        choice("scenario", "initial_layout", self.initial_layout, ("uniform", "around_slots"))
        choice("scenario", "leader", self.leader, ("virtual", "agent"))
        if not isinstance(self.terminate_on_collision, bool):
            raise InputError(f"terminate_on_collision: got {self.terminate_on_collision!r}; "
                             "allowed: true or false")
        if self.period is not None:
            positive("scenario", "period", self.period)
            check_ticks("scenario.period", self.period, self.dt, "a period")
            ChannelConfig(dt=self.dt, period=self.period, phase=self.phase)
        if self.topology.switching != "none" and self.topology.mean_dwell < self.dt:
            raise InputError(f"topology.mean_dwell: got {self.topology.mean_dwell:g} s with dt "
                             f"{self.dt:g} s; allowed: at least dt (a graph switch per tick on "
                             "average; the schedule holds 4 duration / mean_dwell switches)")
        if self.topology.kind == "hybrid" and (
            self.topology.clusters * self.topology.cluster_size != self.n_followers
        ):
            raise InputError(
                f"topology.clusters * topology.cluster_size: got {self.topology.clusters} * "
                f"{self.topology.cluster_size}; allowed: equal to n_followers "
                f"({self.n_followers})")
        if self.formation.offsets and len(self.formation.offsets) != self.n_followers:
            raise InputError(f"formation.offsets: got {len(self.formation.offsets)} slots; "
                             f"allowed: one per follower ({self.n_followers})")
        self._check_adjacency()
        self._check_knn()
        if self.topology.kind == "paper" and self.n_followers != 4:
            raise InputError(f"topology.kind: 'paper' is a 5-node graph; got n_followers "
                             f"{self.n_followers}; allowed: 4")
        _check_delay_ticks(self)
        _check_channel_memory(self)

    def _check_components(self) -> None:
        """The delay and loss sections hold registered models (a dict or a foreign object here
        is a mistake the channel would only find later)."""
        for name, registry in (("delay", DELAYS), ("loss", LOSSES)):
            value = getattr(self, name)
            kind = getattr(value, "kind", None)
            if kind not in registry or not isinstance(value, registry.get(kind)):
                raise InputError(f"scenario.{name}: got {value!r}; allowed: a registered "
                                 f"{name} model ({', '.join(registry)})")

    def _check_adjacency(self) -> None:
        """A given adjacency has a row per node and is used by some kind the scenario runs."""
        spec = self.topology
        kinds = {spec.kind, *spec.switching_pool, *self.randomisation.topology_kinds}
        if "adjacency" in kinds and not spec.adjacency:
            raise InputError("topology.adjacency: got none with the kind 'adjacency'; allowed: "
                             "an (n, n) table of weights, one row per node")
        if spec.adjacency and "adjacency" not in kinds:
            raise InputError(f"topology.adjacency: got a matrix with kind {spec.kind!r}, which "
                             "does not use it; allowed: kind 'adjacency' (or it in "
                             "switching_pool or randomisation.topology_kinds)")
        if spec.adjacency and len(spec.adjacency) != self.n_nodes:
            raise InputError(f"topology.adjacency: got {len(spec.adjacency)} rows; allowed: "
                             f"{self.n_nodes}, one per node (the leader and {self.n_followers} "
                             "followers)")

    def _check_knn(self) -> None:
        """knn's ``k`` is at most the other nodes, as :func:`..comms.generators.knn` requires
        (one rule for the Python API and the command line: refused, never clamped)."""
        spec = self.topology
        kinds = {spec.kind, *spec.switching_pool, *self.randomisation.topology_kinds}
        if "knn" in kinds and spec.k > self.n_followers:
            raise InputError(f"topology.k: got {spec.k} with n_followers {self.n_followers}; "
                             f"allowed: an integer in 1..{self.n_followers} (knn: a node has "
                             f"{self.n_followers} other nodes)")

    @property
    def n_nodes(self) -> int:
        return self.n_followers + 1

    @property
    def max_steps(self) -> int:
        return round(self.duration / self.dt)

    @property
    def max_delay(self) -> float:
        """The largest delay (s) any message can take: the delay model's bound, or the
        randomisation's ``tau_range`` high end when delay kinds are drawn and it is larger."""
        bound = float(self.delay.max_delay)
        if self.randomisation.delay_kinds:
            bound = max(bound, float(self.randomisation.tau_range[1]))
        return bound

    @property
    def channel_bytes(self) -> int:
        """Memory (bytes) of one world's channel ring buffers: ``H`` ticks of
        ``n_nodes * 9 * 8`` (the payload history, 9 float64 per node) plus ``max_links * 8 * 2``
        (pending and held ticks, int64 per link), where ``H = min(ceil(max_delay / dt),
        max_steps) + 1`` (a message due after the episode's end never arrives) and
        ``max_links = n_nodes * min(neighbour_slots, n_nodes - 1)``."""
        return channel_ticks(self) * channel_bytes_per_tick(self)

    def per_follower(self, name: str) -> np.ndarray:
        """A per-follower field of the model's parameters, one value per follower."""
        values = np.asarray(getattr(self.vehicle, name), dtype=float)
        return np.broadcast_to(values, (self.n_followers,)).copy()

    def with_overrides(self, **overrides: Any) -> Scenario:
        """A copy with fields replaced; sections accept dicts (``delay={"kind": "constant"}``)."""
        from .scenario_io import merge, scenario_from_dict, scenario_to_dict

        return scenario_from_dict(merge(scenario_to_dict(self), overrides))


def channel_ticks(scenario: Scenario) -> int:
    """``H``, the ticks the channel keeps: the delay bound in ticks, capped by the episode."""
    delay_ticks = math.ceil(scenario.max_delay / scenario.dt - 1e-9)
    return min(max(delay_ticks, 0), scenario.max_steps) + 1


def channel_bytes_per_tick(scenario: Scenario) -> int:
    """Bytes per kept tick of one world's channel (see :attr:`Scenario.channel_bytes`)."""
    n = scenario.n_nodes
    max_links = n * min(scenario.neighbour_slots, n - 1)
    return n * 9 * 8 + max_links * 8 * 2


def _delay_field(scenario: Scenario) -> tuple[str, float, str]:
    """The field that sets the delay bound, its value and its unit ("s" when the field is the
    bound itself, else ""): ``randomisation.tau_range`` when the drawn bounds pass the model's;
    else the delay model's field whose default would lower the bound the most (each field is
    tried at its default, so a registered model needs no list of its own); else ``delay``."""
    d = scenario.delay
    bound = float(d.max_delay)
    if scenario.randomisation.delay_kinds and scenario.randomisation.tau_range[1] > bound:
        return "randomisation.tau_range", float(scenario.randomisation.tau_range[1]), " s"
    best, most = None, 0.0
    for f in fields(d) if is_dataclass(d) else ():
        value = getattr(d, f.name)
        if f.default is MISSING or not is_number(value) or value == f.default:
            continue
        try:
            lowered = float(replace(d, **{f.name: f.default}).max_delay)
        except (ValueError, ArithmeticError):  # that default is not allowed beside the others
            continue
        drop = bound - lowered  # nan when both are infinite: no information
        if drop > most:
            best, most = f.name, drop
    if best is None:  # no default lowers it alone (tau_min = tau_max): a field equal to it
        best = next((f.name for f in (fields(d) if is_dataclass(d) else ())
                     if is_number(getattr(d, f.name)) and getattr(d, f.name) == bound), None)
    if best is None:
        return "delay", bound, " s"
    value = float(getattr(d, best))
    return f"delay.{best}", value, " s" if value == bound else ""


def _check_delay_ticks(scenario: Scenario) -> None:
    """Refuse a delay bound whose tick count is past ``comms.channel.MAX_TICKS`` (or is not a
    number), naming the field that sets it."""
    bound, dt = scenario.max_delay, scenario.dt
    if bound / dt <= MAX_TICKS:
        return
    name, value, unit = _delay_field(scenario)
    raise InputError(f"{name}: got {value:g}{unit}: a delay bound of {bound:g} s is "
                     f"{bound / dt:.3g} ticks of {dt:g} s; allowed: at most 2**53 = "
                     f"{MAX_TICKS:.3g} ticks ({MAX_TICKS * dt:.3g} s at this dt; a delay past "
                     "the episode's end is allowed and never arrives)")


def _check_channel_memory(scenario: Scenario) -> None:
    """Refuse a scenario whose channel would need more than CHANNEL_MEMORY_LIMIT per world,
    naming the field that makes it so and the memory it would need."""
    per_tick = channel_bytes_per_tick(scenario)
    ticks = channel_ticks(scenario)
    need = ticks * per_tick
    if need <= CHANNEL_MEMORY_LIMIT:
        return
    gib = need / 2**30
    limit = f"{CHANNEL_MEMORY_LIMIT / 2**30:g} GiB"
    most_ticks = CHANNEL_MEMORY_LIMIT // per_tick - 1  # the longest kept history that fits
    if most_ticks < 1:
        raise InputError(
            f"scenario.neighbour_slots: got {scenario.neighbour_slots} with n_followers "
            f"{scenario.n_followers}: the channel would need {gib:.1f} GiB per world; allowed: "
            f"at most {limit} (fewer slots or followers)")
    delay_ticks = math.ceil(scenario.max_delay / scenario.dt - 1e-9)
    if delay_ticks < scenario.max_steps:
        name, value, unit = _delay_field(scenario)
        raise InputError(
            f"{name}: got {value:g}{unit}: a delay bound of {scenario.max_delay:g} s keeps "
            f"{ticks} ticks of {scenario.dt:g} s in the channel, {gib:.1f} GiB per world; "
            f"allowed: at most {limit} (a delay bound under {most_ticks * scenario.dt:g} s here)")
    raise InputError(
        f"scenario.duration: got {scenario.duration:g} s: with a delay bound of "
        f"{scenario.max_delay:g} s the channel keeps {ticks} ticks of {scenario.dt:g} s, "
        f"{gib:.1f} GiB per world; allowed: at most {limit} (a duration or a delay "
        f"bound under {most_ticks * scenario.dt:g} s here)")


def _check_blocks(blocks) -> tuple[str, ...]:
    """``observation_blocks`` as a tuple of registered, distinct block names."""
    from .observation_blocks import OBSERVATION_BLOCKS

    names = blocks
    allowed = ", ".join(OBSERVATION_BLOCKS.names())
    if not isinstance(names, (tuple, list)) or not all(isinstance(b, str) for b in names):
        raise InputError(f"scenario.observation_blocks: got {blocks!r}; allowed: a list of "
                         f"registered block names ({allowed})")
    for name in names:
        if name not in OBSERVATION_BLOCKS:
            raise InputError(f"scenario.observation_blocks: got {name!r}; allowed: {allowed}")
    if len(set(names)) != len(names):
        raise InputError(f"scenario.observation_blocks: got {list(names)!r}; allowed: each "
                         "block once")
    return tuple(names)
