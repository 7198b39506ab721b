"""Scenarios: frozen, validated configuration of one formation-control task, with named presets.

A scenario says which vehicles fly, how they talk, what formation they hold along which path, how
actions are scaled and what is rewarded. Construction validates every field and raises
``ValueError`` naming the field, the value and what is allowed; :func:`scenario_from_dict` rejects
unknown keys and lists the allowed ones. Presets can be saved to and loaded from TOML.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..comms import (
    AcousticDelay,
    BernoulliLoss,
    ConstantDelay,
    GilbertElliottLoss,
    NoDelay,
    NoLoss,
    PerLinkDelay,
    UniformDelay,
)
from ..comms.generators import KINDS as TOPOLOGY_KINDS
from ..comms.generators import MAX_NODES
from ..dynamics.delayed_nonlinear import check_state_delay
from ..dynamics.vehicles import VEHICLES
from ..util.atomic import atomic_write_text
from .formation import SHAPES, formation_offsets
from .reference import ReferencePath

MODELS = ("double_integrator", "kinematic", "fossen6dof", "delayed_nonlinear")
ACTION_LEVELS = ("acceleration", "velocity", "actuator")
DELAY_KINDS = ("none", "constant", "uniform", "per_link", "acoustic")
LOSS_KINDS = ("none", "bernoulli", "gilbert_elliott")
#: Values of Scenario.limits: the kinematic model's saturation, or the paper's unlimited model.
LIMITS = ("saturate", "none")
#: Largest fleet: the graph generators hold dense (n, n) matrices of n_followers + 1 nodes.
MAX_FOLLOWERS = MAX_NODES - 1
#: Longest episode, in steps (duration / dt).
MAX_STEPS = 10_000_000
#: Most memory one world's channel may keep (bytes); see :attr:`Scenario.channel_bytes`.
CHANNEL_MEMORY_LIMIT = 2 * 2**30
#: Fields that take one value for every follower or one per follower.
PER_FOLLOWER = ("lambda_v", "lambda_r", "lambda_z", "hand_distance", "linear_damping",
                "state_delay")


def _choice(owner: str, name: str, value: str, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise ValueError(f"{owner}.{name}: got {value!r}; allowed: {', '.join(allowed)}")


def _is_number(value: Any) -> bool:
    """A real number; ``True`` and ``False`` are not (Python counts bools as ints)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _integer(owner: str, name: str, value: Any, low: int, high: int | None = None) -> int:
    """An integer in ``low..high`` (numpy integers accepted; bools and floats are not)."""
    ok = isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))
    if not (ok and value >= low and (high is None or value <= high)):
        allowed = f"an integer in {low}..{high}" if high is not None else f"an integer >= {low}"
        raise ValueError(f"{owner}.{name}: got {value!r}; allowed: {allowed}")
    return int(value)


def _positive(owner: str, name: str, value: float) -> None:
    if not (_is_number(value) and math.isfinite(value) and value > 0):
        raise ValueError(f"{owner}.{name}: got {value!r}; allowed: a finite number > 0")


def _nonneg(owner: str, name: str, value: float) -> None:
    if not (_is_number(value) and math.isfinite(value) and value >= 0):
        raise ValueError(f"{owner}.{name}: got {value!r}; allowed: a finite number >= 0")


def _no_bools(owner: str, spec: Any) -> None:
    """Numeric fields of a section must be numbers, not ``true``/``false``."""
    for f in fields(spec):
        value = getattr(spec, f.name)
        if isinstance(value, (bool, np.bool_)):
            raise ValueError(f"{owner}.{f.name}: got {value!r}; allowed: a number")


@dataclass(frozen=True)
class DelaySpec:
    """Delay model: kind none | constant (tau) | uniform (tau_min..tau_max per message) |
    per_link (tau_min..tau_max per link and episode) | acoustic (distance / sound_speed +
    message_bits / bit_rate + processing, lost beyond max_range). Seconds, metres, bits."""

    kind: str = "none"
    tau: float = 0.5
    tau_min: float = 0.0
    tau_max: float = 1.0
    # Acoustic defaults (and their sources) live in one place, AcousticDelay.
    sound_speed: float = AcousticDelay.sound_speed
    message_bits: float = AcousticDelay.message_bits
    bit_rate: float = AcousticDelay.bit_rate
    processing: float = AcousticDelay.processing
    max_range: float = AcousticDelay.max_range

    def __post_init__(self) -> None:
        _choice("delay", "kind", self.kind, DELAY_KINDS)
        _no_bools("delay", self)
        self.build()  # the models validate their own numbers

    def build(self):
        if self.kind == "none":
            return NoDelay()
        if self.kind == "constant":
            return ConstantDelay(self.tau)
        if self.kind == "uniform":
            return UniformDelay(self.tau_min, self.tau_max)
        if self.kind == "per_link":
            return PerLinkDelay(self.tau_min, self.tau_max)
        return AcousticDelay(self.sound_speed, self.message_bits, self.bit_rate, self.processing,
                             self.max_range)


@dataclass(frozen=True)
class LossSpec:
    """Loss model: kind none | bernoulli (p) | gilbert_elliott (p_good_to_bad, p_bad_to_good,
    loss_good, loss_bad)."""

    kind: str = "none"
    p: float = 0.0
    p_good_to_bad: float = 0.05
    p_bad_to_good: float = 0.3
    loss_good: float = 0.0
    loss_bad: float = 1.0

    def __post_init__(self) -> None:
        _choice("loss", "kind", self.kind, LOSS_KINDS)
        _no_bools("loss", self)
        self.build()

    def build(self):
        if self.kind == "none":
            return NoLoss()
        if self.kind == "bernoulli":
            return BernoulliLoss(self.p)
        return GilbertElliottLoss(self.p_good_to_bad, self.p_bad_to_good, self.loss_good,
                                  self.loss_bad)


@dataclass(frozen=True)
class TopologySpec:
    """Communication graph over the leader (node 0) and the followers (nodes 1..N).

    Attributes:
        kind: paper, line, ring, star, complete, knn, random, proximity or hybrid.
        k: neighbours for knn. p: edge probability for random.
        comm_range: range (m) for proximity, knn placement and hybrid member links.
        clusters, cluster_size: hybrid layout (cluster_size counts the pilot);
            clusters * cluster_size must equal the number of followers.
        member_links: hybrid member links none | all | range.
        switching: "none", or "random": during the episode the graph switches among
            ``switching_pool`` (graph kinds; empty means the kinds of this spec only) after
            exponential dwell times of mean ``mean_dwell`` seconds, each world on its own schedule.
        proximity graphs are always recomputed from positions every step (links exist while two
        vehicles are within comm_range); every other node is then a candidate neighbour, so
        neighbour_slots must be at least n_followers.
    """

    kind: str = "paper"
    k: int = 2
    p: float = 0.5
    comm_range: float = 400.0
    clusters: int = 4
    cluster_size: int = 12
    member_links: str = "none"
    switching: str = "none"
    switching_pool: tuple[str, ...] = ()
    mean_dwell: float = 10.0

    def __post_init__(self) -> None:
        _choice("topology", "kind", self.kind, TOPOLOGY_KINDS)
        _choice("topology", "member_links", self.member_links, ("none", "all", "range"))
        _choice("topology", "switching", self.switching, ("none", "random"))
        for kind in self.switching_pool:
            _choice("topology", "switching_pool", kind, TOPOLOGY_KINDS)
        if self.switching == "random" and self.kind == "proximity":
            raise ValueError("topology.switching: got 'random' with kind 'proximity'; allowed: "
                             "'none' (proximity links already change with the positions)")
        _positive("topology", "comm_range", self.comm_range)
        _positive("topology", "mean_dwell", self.mean_dwell)
        for name in ("k", "clusters", "cluster_size"):
            object.__setattr__(self, name, _integer("topology", name, getattr(self, name), 1))
        if isinstance(self.p, (bool, np.bool_)):
            raise ValueError(f"topology.p: got {self.p!r}; allowed: an edge probability in "
                             "(0, 1]")


@dataclass(frozen=True)
class FormationSpec:
    """Formation shape (see :func:`formation_offsets`), spacing and depth spacing (m), or explicit
    ``offsets``: one (ahead, starboard, down) triple per follower in the leader's frame (m), which
    then replace the shape."""

    shape: str = "line_abreast"
    spacing: float = 5.0
    depth_spacing: float = 0.0
    offsets: tuple[tuple[float, float, float], ...] = ()

    def leader_frame_offsets(self, n: int) -> np.ndarray:
        if self.offsets:
            return np.asarray(self.offsets, dtype=float)
        return formation_offsets(self.shape, n, self.spacing, self.depth_spacing)

    def __post_init__(self) -> None:
        _choice("formation", "shape", self.shape, SHAPES)
        _positive("formation", "spacing", self.spacing)
        if not math.isfinite(self.depth_spacing):
            raise ValueError(f"formation.depth_spacing: got {self.depth_spacing!r}; allowed: "
                             "a finite number (m)")
        if self.offsets:
            arr = np.asarray(self.offsets, dtype=float)
            if arr.ndim != 2 or arr.shape[1] != 3 or not np.all(np.isfinite(arr)):
                raise ValueError(f"formation.offsets: got {self.offsets!r}; allowed: finite "
                                 "(ahead, starboard, down) triples, one per follower")


@dataclass(frozen=True)
class RewardWeights:
    """Weights of the named reward terms; each weighted term is reported in ``infos``.

    Attributes:
        formation_leader: per metre of distance to the agent's slot (leader + offset).
        formation_neighbours: per metre of mean relative-offset error to true graph neighbours.
        velocity_consensus: per m/s of velocity error against the reference f(t).
        control_effort: per squared normalised action.
        near_miss: per step while another vehicle is closer than near_miss_distance.
        collision: once, on a collision (closer than collision_distance).
        success: per step while the formation error is below success_threshold.
    """

    formation_leader: float = 1.0
    formation_neighbours: float = 0.5
    velocity_consensus: float = 0.1
    control_effort: float = 0.01
    near_miss: float = 1.0
    collision: float = 100.0
    success: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            _nonneg("rewards", f.name, getattr(self, f.name))


@dataclass(frozen=True)
class Randomisation:
    """Conditions drawn per episode from the episode's generator (for training and evaluation
    under random delays and topologies). Empty tuples leave the scenario's own setting.

    Attributes:
        delay_kinds: delay model kinds to draw from (uniformly).
        tau_range: (low, high) of tau (constant) or tau_max (uniform, per_link), uniform (s).
        loss_range: (low, high) of the mean drop probability.
        loss_kinds: loss model kinds to draw from (uniformly): bernoulli (p = the drawn mean) or
            gilbert_elliott (bursty: a lost bad state left with probability 0.3 per tick, a mean
            burst of 3.3 ticks, chosen; the good-to-bad rate set so the stationary loss is the
            drawn mean). Empty means bernoulli without a draw, so the older presets draw alike.
        topology_kinds: graph kinds to draw from (uniformly).
    """

    delay_kinds: tuple[str, ...] = ()
    tau_range: tuple[float, float] = (0.0, 1.0)
    loss_range: tuple[float, float] = (0.0, 0.0)
    topology_kinds: tuple[str, ...] = ()
    loss_kinds: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        for kind in self.delay_kinds:
            _choice("randomisation", "delay_kinds", kind, ("none", "constant", "uniform",
                                                           "per_link"))
        for kind in self.topology_kinds:
            _choice("randomisation", "topology_kinds", kind, TOPOLOGY_KINDS)
        for kind in self.loss_kinds:
            _choice("randomisation", "loss_kinds", kind, ("bernoulli", "gilbert_elliott"))
        if self.loss_kinds and self.loss_range[1] >= 1.0:
            raise ValueError(f"randomisation.loss_range: got {self.loss_range}; allowed: high < 1 "
                             "with loss_kinds (a bursty channel that never recovers has no rate)")
        for name, bounds, top in (("tau_range", self.tau_range, math.inf),
                                  ("loss_range", self.loss_range, 1.0)):
            lo, hi = bounds
            if not (0 <= lo <= hi <= top and math.isfinite(hi)):
                raise ValueError(f"randomisation.{name}: got {bounds}; allowed: 0 <= low <= "
                                 f"high{' <= 1' if top == 1.0 else ''}")

    @property
    def active(self) -> bool:
        return bool(self.delay_kinds or self.topology_kinds or self.loss_range[1] > 0)


@dataclass(frozen=True)
class Scenario:
    """One formation-control task. Every field is validated at construction.

    Attributes:
        name, description: labels.
        n_followers: number of follower vehicles (the agents); the leader is node 0.
        model: vehicle model of the followers: double_integrator, kinematic, fossen6dof or
            delayed_nonlinear (the paper's Eq. 29, see ``dynamics.delayed_nonlinear``).
        action_level: acceleration (the paper's Eq. 15 input), velocity (set-points) or actuator
            (fossen6dof only: rudder, stern plane, rpm).
        dt: control step (s); also the channel's tick.
        substeps: RK4 sub-steps per control step.
        duration: episode length (s); truncation at duration / dt steps.
        vehicles: fossen6dof parameter sets, cycled over the followers.
        lambda_v, lambda_r, lambda_z, hand_distance: kinematic time constants (s) and hand-point
            distance (m); one value for all or one per follower. The paper gives none.
        linear_damping, nonlinear_gain, delayed_nonlinear_gain, state_delay: the Eq. 29 model's
            c_i (1/s, one for all or one per follower), A and B (m/s^2) and tau_i (s, one for all
            or one per follower; whole multiples of dt / substeps). The paper gives none.
        leader_spread, follower_spread: initial positions uniform in (-spread, spread) per axis
            (m), the paper's (-4, 4) and (-8, 8); 6-DoF fleets spread around their slots instead.
        initial_layout: "uniform" (positions uniform in the spreads, the paper's §4) or
            "around_slots" (each follower within follower_spread of its formation slot).
        initial_depth: added to every initial z (m).
        initial_speed: initial speed along the initial heading (m/s); the paper's 5 m/s.
        max_acceleration: acceleration-level action scale (m/s^2 per unit action).
        max_speed, max_yaw_rate_deg, max_heave_rate: velocity-level scales, and with
            ``limits = "saturate"`` the kinematic model's speed, yaw-rate and heave-rate limits.
            Defaults 8 m/s (1.6 times the paper's 5 m/s, room to close the initial spread),
            30 deg/s (a 9.5 m radius at 5 m/s; the REMUS 100 model turns at 8.3 deg/s at full
            rudder, the paper's own run reaches 45 deg/s) and 1 m/s (the REMUS 100 model dives
            at 0.88 m/s at 21 deg pitch).
        limits: "saturate" (the kinematic model's commands are saturated at max_speed, 0 m/s
            below, max_yaw_rate_deg and max_heave_rate inside Eq. 13-14) or "none" (the
            paper-exact unlimited Eq. 11). The double integrator and the Eq. 29 model are the
            paper's idealisations and are not saturated either way; every model's state is
            guarded against values beyond physical bounds (``dynamics.integrate``).
        neighbour_slots: K, the neighbour slots in each observation; >= the largest in-degree.
        collision_distance, near_miss_distance: separations (m).
        terminate_on_collision: end the episode on a collision (else it is only penalised and
            counted); the paper's vehicles are points, so its presets only count.
        region_radius: episode terminates when a follower is farther than this from the leader (m).
        success_threshold: formation error (m) counted as success.
        leader: "virtual" (node 0 is a scripted leader that follows the reference path exactly)
            or "agent" (node 0 is a vehicle of the followers' model, controlled as agent
            ``leader`` and rewarded for tracking the reference point).
        period: communication period (s); None sends every step. phase: none or tdma.
        topology, delay, loss, formation, reference, rewards, randomisation: sections.
    """

    name: str = "custom"
    description: str = ""
    n_followers: int = 4
    model: str = "kinematic"
    action_level: str = "acceleration"
    dt: float = 0.1
    substeps: int = 2
    duration: float = 60.0
    vehicles: tuple[str, ...] = ("remus100",)
    lambda_v: tuple[float, ...] = (1.0,)
    lambda_r: tuple[float, ...] = (0.5,)
    lambda_z: tuple[float, ...] = (1.0,)
    hand_distance: tuple[float, ...] = (0.5,)
    linear_damping: tuple[float, ...] = (0.1,)
    nonlinear_gain: float = -0.3
    delayed_nonlinear_gain: float = 0.2
    state_delay: tuple[float, ...] = (0.1,)
    leader_spread: float = 4.0
    follower_spread: float = 8.0
    initial_layout: str = "uniform"
    initial_depth: float = 0.0
    initial_speed: float = 5.0
    max_acceleration: float = 2.0
    max_speed: float = 8.0
    max_yaw_rate_deg: float = 30.0
    max_heave_rate: float = 1.0
    limits: str = "saturate"
    neighbour_slots: int = 4
    collision_distance: float = 0.5
    near_miss_distance: float = 1.5
    terminate_on_collision: bool = True
    region_radius: float = 500.0
    success_threshold: float = 1.0
    period: float | None = None
    phase: str = "none"
    leader: str = "virtual"
    topology: TopologySpec = field(default_factory=TopologySpec)
    delay: DelaySpec = field(default_factory=DelaySpec)
    loss: LossSpec = field(default_factory=LossSpec)
    formation: FormationSpec = field(default_factory=FormationSpec)
    reference: ReferencePath = field(default_factory=ReferencePath)
    rewards: RewardWeights = field(default_factory=RewardWeights)
    randomisation: Randomisation = field(default_factory=Randomisation)

    def __post_init__(self) -> None:
        object.__setattr__(self, "n_followers",
                           _integer("scenario", "n_followers", self.n_followers, 1, MAX_FOLLOWERS))
        _choice("scenario", "model", self.model, MODELS)
        _choice("scenario", "action_level", self.action_level, ACTION_LEVELS)
        _choice("scenario", "limits", self.limits, LIMITS)
        if self.action_level == "actuator" and self.model != "fossen6dof":
            raise ValueError(f"action_level: got 'actuator' with model {self.model!r}; allowed: "
                             "actuator only with fossen6dof")
        for name in ("dt", "duration", "max_acceleration", "max_speed", "max_yaw_rate_deg",
                     "max_heave_rate", "collision_distance", "near_miss_distance",
                     "region_radius", "success_threshold"):
            _positive("scenario", name, getattr(self, name))
        for name in ("leader_spread", "follower_spread", "initial_speed"):
            _nonneg("scenario", name, getattr(self, name))
        if not (_is_number(self.initial_depth) and math.isfinite(self.initial_depth)):
            raise ValueError(f"initial_depth: got {self.initial_depth!r}; allowed: finite (m)")
        object.__setattr__(self, "substeps",
                           _integer("scenario", "substeps", self.substeps, 1, 100))
        if self.dt > self.duration:
            raise ValueError(f"scenario.dt: got {self.dt:g} s with duration {self.duration:g} s; "
                             "allowed: dt <= duration (an episode of at least one step)")
        if self.duration / self.dt > MAX_STEPS:
            raise ValueError(f"scenario.duration: got {self.duration:g} s at dt {self.dt:g} s, "
                             f"{self.duration / self.dt:.3g} steps; allowed: at most "
                             f"{MAX_STEPS:.0e} steps (duration / dt)")
        # A slot holds one in-link, and a follower hears at most the n_followers other nodes.
        k = self.neighbour_slots
        if not (isinstance(k, (int, np.integer)) and not isinstance(k, (bool, np.bool_))
                and 1 <= k <= self.n_followers):
            raise ValueError(f"scenario.neighbour_slots: got {k!r}; allowed: an integer in "
                             f"1..{self.n_followers} (a follower hears at most the "
                             f"n_followers = {self.n_followers} other nodes)")
        object.__setattr__(self, "neighbour_slots", int(k))
        for name in PER_FOLLOWER:
            values = getattr(self, name)
            if isinstance(values, (int, float)) and not isinstance(values, bool):
                values = (values,)  # one number means one value for every follower
            elif isinstance(values, list):
                values = tuple(values)
            if not isinstance(values, tuple):
                raise ValueError(f"{name}: got {values!r}; allowed: a number > 0 or a list of "
                                 f"one per follower ({self.n_followers})")
            object.__setattr__(self, name, values)
            if len(values) not in (1, self.n_followers) or not all(
                _is_number(v) and math.isfinite(v) and v > 0 for v in values
            ):
                raise ValueError(f"{name}: got {values!r}; allowed: one value > 0 or one per "
                                 f"follower ({self.n_followers})")
        for name in ("nonlinear_gain", "delayed_nonlinear_gain"):
            value = getattr(self, name)
            if not (_is_number(value) and math.isfinite(value)):
                raise ValueError(f"{name}: got {value!r}; allowed: a finite number (m/s^2)")
        if self.model == "delayed_nonlinear":
            check_state_delay(self.state_delay, self.dt / self.substeps)
        unknown = [v for v in self.vehicles if v not in VEHICLES]
        if not self.vehicles or unknown:
            raise ValueError(f"vehicles: got {self.vehicles!r}; allowed: names from "
                             f"{', '.join(sorted(VEHICLES))}")
        _choice("scenario", "phase", self.phase, ("none", "tdma"))
        _choice("scenario", "initial_layout", self.initial_layout, ("uniform", "around_slots"))
        _choice("scenario", "leader", self.leader, ("virtual", "agent"))
        if not isinstance(self.terminate_on_collision, bool):
            raise ValueError(f"terminate_on_collision: got {self.terminate_on_collision!r}; "
                             "allowed: true or false")
        if self.period is not None:
            _positive("scenario", "period", self.period)
        if self.topology.kind == "hybrid" and (
            self.topology.clusters * self.topology.cluster_size != self.n_followers
        ):
            raise ValueError(
                f"topology.clusters * topology.cluster_size: got {self.topology.clusters} * "
                f"{self.topology.cluster_size}; allowed: equal to n_followers "
                f"({self.n_followers})")
        if self.formation.offsets and len(self.formation.offsets) != self.n_followers:
            raise ValueError(f"formation.offsets: got {len(self.formation.offsets)} slots; "
                             f"allowed: one per follower ({self.n_followers})")
        if self.topology.kind == "paper" and self.n_followers != 4:
            raise ValueError(f"topology.kind: 'paper' is a 5-node graph; got n_followers "
                             f"{self.n_followers}; allowed: 4")
        _check_channel_memory(self)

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
        bound = float(self.delay.build().max_delay)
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
        values = np.asarray(getattr(self, name), dtype=float)
        return np.broadcast_to(values, (self.n_followers,)).copy()

    def with_overrides(self, **overrides: Any) -> Scenario:
        """A copy with fields replaced; sections accept dicts (``delay={"kind": "constant"}``)."""
        return scenario_from_dict(_merge(scenario_to_dict(self), overrides))


def channel_ticks(scenario: Scenario) -> int:
    """``H``, the ticks the channel keeps: the delay bound in ticks, capped by the episode."""
    delay_ticks = math.ceil(scenario.max_delay / scenario.dt - 1e-9)
    return min(max(delay_ticks, 0), scenario.max_steps) + 1


def channel_bytes_per_tick(scenario: Scenario) -> int:
    """Bytes per kept tick of one world's channel (see :attr:`Scenario.channel_bytes`)."""
    n = scenario.n_nodes
    max_links = n * min(scenario.neighbour_slots, n - 1)
    return n * 9 * 8 + max_links * 8 * 2


def _delay_field(scenario: Scenario) -> tuple[str, float]:
    """The field that sets the delay bound, and its value."""
    d = scenario.delay
    model_bound = float(d.build().max_delay)
    if scenario.randomisation.delay_kinds and scenario.randomisation.tau_range[1] > model_bound:
        return "randomisation.tau_range", float(scenario.randomisation.tau_range[1])
    if d.kind == "constant":
        return "delay.tau", float(d.tau)
    if d.kind in ("uniform", "per_link"):
        return "delay.tau_max", float(d.tau_max)
    return "delay.max_range", float(d.max_range)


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
        raise ValueError(
            f"scenario.neighbour_slots: got {scenario.neighbour_slots} with n_followers "
            f"{scenario.n_followers}: the channel would need {gib:.1f} GiB per world; allowed: "
            f"at most {limit} (fewer slots or followers)")
    delay_ticks = math.ceil(scenario.max_delay / scenario.dt - 1e-9)
    if delay_ticks < scenario.max_steps:
        name, value = _delay_field(scenario)
        unit = "m" if name == "delay.max_range" else "s"
        raise ValueError(
            f"{name}: got {value:g} {unit}: a delay bound of {scenario.max_delay:g} s keeps "
            f"{ticks} ticks of {scenario.dt:g} s in the channel, {gib:.1f} GiB per world; "
            f"allowed: at most {limit} (a delay bound under {most_ticks * scenario.dt:g} s here)")
    raise ValueError(
        f"scenario.duration: got {scenario.duration:g} s: with a delay bound of "
        f"{scenario.max_delay:g} s the channel keeps {ticks} ticks of {scenario.dt:g} s, "
        f"{gib:.1f} GiB per world; allowed: at most {limit} (a duration or a delay "
        f"bound under {most_ticks * scenario.dt:g} s here)")


# --- dict and TOML round trips --------------------------------------------------------------

_SECTIONS = {
    "topology": TopologySpec,
    "delay": DelaySpec,
    "loss": LossSpec,
    "formation": FormationSpec,
    "reference": ReferencePath,
    "rewards": RewardWeights,
    "randomisation": Randomisation,
}


def _merge(base: dict, overrides: dict) -> dict:
    out = dict(base)
    for key, value in overrides.items():
        if key in _SECTIONS and isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = {**out[key], **value}
        else:
            out[key] = value
    return out


def _build(cls, data: dict, where: str):
    if not isinstance(data, dict):
        raise ValueError(f"{where}: got {data!r}; allowed: a table of keys")
    allowed = {f.name: f for f in fields(cls)}
    unknown = sorted(set(data) - set(allowed))
    if unknown:
        raise ValueError(f"{where}: unknown key{'s' if len(unknown) > 1 else ''} "
                         f"{', '.join(unknown)}; allowed: {', '.join(allowed)}")
    kwargs = {}
    for key, value in data.items():
        if key in _SECTIONS and cls is Scenario:
            value = _build(_SECTIONS[key], value, key)
        elif isinstance(value, list):
            value = tuple(tuple(v) if isinstance(v, list) else v for v in value)
        kwargs[key] = value
    return cls(**kwargs)


def scenario_from_dict(data: dict) -> Scenario:
    """Build a :class:`Scenario` from plain data; unknown keys are an error listing allowed ones."""
    return _build(Scenario, data, "scenario")


def scenario_to_dict(scenario: Scenario) -> dict:
    return dataclasses.asdict(scenario)


def _plain(value: Any) -> Any:
    """Plain TOML data: numpy scalars as Python numbers, tuples as lists, ``None`` left out."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items() if v is not None}
    if isinstance(value, (tuple, list)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def save_toml(scenario: Scenario, path: str | Path) -> None:
    """Write the scenario as TOML (atomically, with tomli-w, so any string round-trips);
    ``None`` values are left out."""
    import tomli_w

    atomic_write_text(path, tomli_w.dumps(_plain(scenario_to_dict(scenario))))


def load_toml(path: str | Path) -> Scenario:
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover
        import tomli as tomllib
    with open(path, "rb") as handle:
        try:
            data = tomllib.load(handle)
        except tomllib.TOMLDecodeError as exc:
            raise ValueError(f"{path}: not valid TOML: {exc}") from None
    return scenario_from_dict(data)


# --- presets --------------------------------------------------------------------------------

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
    delay=DelaySpec(kind="constant", tau=0.5),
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
        linear_damping=(0.04, 0.06, 0.08, 0.10),
        nonlinear_gain=-0.3,
        delayed_nonlinear_gain=0.2,
        state_delay=(0.05, 0.10, 0.15, 0.20),
    ),
    "heterogeneous-kinematic": replace(
        PAPER_HOMOGENEOUS,
        name="heterogeneous-kinematic",
        description="The §4.1 setting with a heterogeneous Eq. 11 group (per-follower time "
                    "constants and hand-point distances), tau = 0.5 s",
        lambda_v=(0.5, 1.0, 1.5, 2.0),
        lambda_r=(0.3, 0.5, 0.7, 0.9),
        lambda_z=(0.6, 0.8, 1.0, 1.2),
        hand_distance=(0.4, 0.5, 0.6, 0.7),
    ),
    "paper-double-integrator": replace(
        PAPER_HOMOGENEOUS,
        name="paper-double-integrator",
        description="The paper's graph and delay on the double integrator of Eq. 15, where "
                    "its theory is exact",
        model="double_integrator",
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
        vehicles=("remus100",),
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
        vehicles=("remus100",),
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
        delay=DelaySpec(kind="acoustic"),
        loss=LossSpec(kind="bernoulli", p=0.1),
        formation=FormationSpec(shape="grid", spacing=15.0),
        reference=ReferencePath(kind="straight", speed=1.5),
    ),
}


def get_scenario(name: str | Scenario, **overrides: Any) -> Scenario:
    """A preset by name (or a Scenario as is), with overrides applied."""
    if isinstance(name, Scenario):
        base = name
    else:
        try:
            base = PRESETS[name]
        except KeyError:
            raise ValueError(f"scenario: got {name!r}; allowed: {', '.join(PRESETS)}") from None
    return base.with_overrides(**overrides) if overrides else base
