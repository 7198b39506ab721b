"""The one batched simulator core: ``batch`` worlds of one scenario, stepped together.

``step`` composes, in order: the action adapter and vehicle dynamics (:mod:`.fleet`), the
(virtual) leader on its reference path, the channel (:mod:`.comms`), then the task: observation,
reward terms, termination and truncation (:mod:`.task`). The ParallelEnv is its batch-of-one view;
nothing here makes per-agent dicts.

Randomness: ``reset(seed)`` spawns independent streams from ``numpy.random.SeedSequence(seed)``
for the episode's conditions (randomised delay, loss and topology), the topology draw, the initial
states, the delays and the losses. One seed fixes the whole episode, bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .comms import Channel, ChannelConfig, Topology
from .comms.generators import from_kind, knn, proximity
from .fleet import check_actions, make_fleet
from .task.formation import offsets_in_ned
from .task.observation import PAYLOAD_DIM, ObservationLayout, build_observation
from .task.reward import reward_terms, step_metrics
from .task.scenario import DelaySpec, LossSpec, Scenario, TopologySpec


@dataclass(frozen=True)
class StepResult:
    """Arrays of one batched step; per-agent arrays are ``(batch, agents)``."""

    observation: np.ndarray  # (batch, agents, obs_size)
    reward: np.ndarray
    terminated: np.ndarray  # (batch,) the whole team ends together
    truncated: np.ndarray  # (batch,)
    terms: dict[str, np.ndarray]
    formation_error: np.ndarray
    min_separation: np.ndarray
    collision: np.ndarray


def draw_conditions(scenario: Scenario, rng: np.random.Generator) -> Scenario:
    """The episode's scenario under its randomisation (delay, loss, topology drawn from rng)."""
    r = scenario.randomisation
    if not r.active:
        return scenario
    changes = {}
    if r.delay_kinds:
        kind = r.delay_kinds[int(rng.integers(len(r.delay_kinds)))]
        tau = float(rng.uniform(*r.tau_range))
        changes["delay"] = DelaySpec(kind=kind, tau=tau, tau_min=0.0, tau_max=tau)
    if r.loss_range[1] > 0:
        changes["loss"] = LossSpec(kind="bernoulli", p=float(rng.uniform(*r.loss_range)))
    if r.topology_kinds:
        kind = r.topology_kinds[int(rng.integers(len(r.topology_kinds)))]
        changes["topology"] = replace(scenario.topology, kind=kind)
    return replace(scenario, **changes)


def build_topology(spec: TopologySpec, n_nodes: int, positions: np.ndarray,
                   rng: np.random.Generator) -> Topology:
    """The episode's graph over the leader (node 0) and the followers."""
    if spec.kind == "knn":
        topo = knn(positions[:, 0:2], min(spec.k, n_nodes - 1))
    elif spec.kind == "proximity":
        topo = proximity(positions, spec.comm_range)
    else:
        topo, _ = from_kind(spec.kind, n=n_nodes, rng=rng, k=spec.k, p=spec.p,
                            comm_range=spec.comm_range, clusters=spec.clusters,
                            cluster_size=spec.cluster_size, member_links=spec.member_links)
    return replace(topo, leader=0).require_connected()


class BatchedWorld:
    """``batch`` worlds of one scenario; see the module docstring."""

    def __init__(self, scenario: Scenario, batch: int = 1):
        if not (isinstance(batch, int) and batch >= 1):
            raise ValueError(f"batch: got {batch!r}; allowed: an integer >= 1")
        self.base_scenario = scenario
        self.scenario = scenario
        self.batch = batch
        self.fleet = make_fleet(scenario, batch)
        self.layout = ObservationLayout(scenario.neighbour_slots)
        self.offsets_leader_frame = scenario.formation.leader_frame_offsets(scenario.n_followers)
        self.step_count = 0
        self.state: np.ndarray | None = None

    # -- episode -----------------------------------------------------------------------------

    def reset(self, seed: int | None = None) -> np.ndarray:
        root = np.random.SeedSequence(seed)
        conditions, topology_seed, init_seed, delay_seed, loss_seed = root.spawn(5)
        self.seed_entropy = root.entropy
        scenario = draw_conditions(self.base_scenario, np.random.default_rng(conditions))
        self.scenario = scenario
        init_rng = np.random.default_rng(init_seed)

        heading = np.radians(scenario.reference.heading_deg)
        b, n = self.batch, scenario.n_followers
        self.leader_start = init_rng.uniform(-scenario.leader_spread, scenario.leader_spread,
                                             size=(b, 3))
        self.leader_start[:, 2] += scenario.initial_depth
        if scenario.initial_layout == "uniform":
            followers = init_rng.uniform(-scenario.follower_spread, scenario.follower_spread,
                                         size=(b, n, 3))
            followers[..., 2] += scenario.initial_depth
        else:
            slots = self.leader_start[:, None, :] + offsets_in_ned(
                self.offsets_leader_frame, np.full(b, heading))
            followers = slots + init_rng.uniform(-scenario.follower_spread,
                                                 scenario.follower_spread, size=(b, n, 3))
        self.state = self.fleet.initial_state(followers, heading, scenario.initial_speed)
        self.follower_pv = self.fleet.position_velocity(self.state)

        first = np.concatenate((self.leader_start[:1], followers[0]), axis=0)
        self.topology = build_topology(scenario.topology, scenario.n_nodes, first,
                                       np.random.default_rng(topology_seed))
        self.links = self.topology.links()
        self._slots()
        self.channel = Channel(
            ChannelConfig(dt=scenario.dt, delay=scenario.delay.build(),
                          loss=scenario.loss.build(), period=scenario.period,
                          phase=scenario.phase),
            self.links, b, PAYLOAD_DIM)
        self.weights = np.broadcast_to(self.links.weights, (b, self.links.size))
        self.step_count = 0
        self._leader()
        view = self.channel.reset(np.random.default_rng(delay_seed),
                                  np.random.default_rng(loss_seed), self._payload(),
                                  self._node_positions())
        return self._observe(view)

    def _slots(self) -> None:
        """Slot -> link map: follower i's slots hold its in-links in increasing sender order."""
        n, k = self.scenario.n_followers, self.scenario.neighbour_slots
        receivers, senders = self.links.receivers, self.links.senders
        in_degree = np.bincount(receivers, minlength=n + 1)[1:]
        if in_degree.max(initial=0) > k:
            worst = int(np.argmax(in_degree))
            raise ValueError(
                f"neighbour_slots: got {k}; allowed: at least the largest in-degree, "
                f"{int(in_degree.max())} (follower {worst} in graph {self.topology.name!r})")
        order = np.lexsort((senders, receivers))
        slot_links = -np.ones((n, k), dtype=np.int64)
        rank = np.zeros(n + 1, dtype=np.int64)
        for link in order:  # built once per episode, not per step
            node = receivers[link]
            if node == 0:
                continue
            slot_links[node - 1, rank[node]] = link
            rank[node] += 1
        self.slot_links = slot_links
        self.slot_is_leader = np.where(slot_links >= 0, senders[np.maximum(slot_links, 0)] == 0,
                                       False).astype(float)

    # -- one step ----------------------------------------------------------------------------

    def step(self, actions: np.ndarray, agent_names: list[str] | None = None) -> StepResult:
        if self.state is None:
            raise RuntimeError("step() called before reset()")
        expected = (self.batch, self.scenario.n_followers, 3)
        actions = np.asarray(actions, dtype=float)
        if actions.shape != expected:
            raise ValueError(f"actions: got shape {actions.shape}; allowed: {expected}")
        actions = check_actions(actions, agent_names)
        self.state = self.fleet.step(self.state, actions)  # 1-2: action adapter and dynamics
        self.follower_pv = self.fleet.position_velocity(self.state)  # once per step
        self.step_count += 1
        self._leader()
        view = self.channel.step(self._payload(), self._node_positions())  # 3: channel
        observation = self._observe(view)  # 4: task
        metrics = step_metrics(self.follower_pv, self.leader_pv,
                               self.offsets, self.links.receivers, self.links.senders,
                               self.weights)
        s = self.scenario
        reward, terms = reward_terms(metrics, actions, s.rewards, s.collision_distance,
                                     s.near_miss_distance, s.success_threshold)
        collision = metrics.min_separation < s.collision_distance
        lost = metrics.distance_to_leader > s.region_radius
        terminated = lost.any(axis=1)
        if s.terminate_on_collision:
            terminated |= collision.any(axis=1)
        truncated = np.full(self.batch, self.step_count >= s.max_steps) & ~terminated
        return StepResult(observation, reward, terminated, truncated, terms,
                          metrics.formation_error, metrics.min_separation, collision)

    @property
    def time(self) -> float:
        return self.step_count * self.scenario.dt

    def _leader(self) -> None:
        displacement, velocity, acceleration = self.scenario.reference.evaluate(self.time,
                                                                                self.batch)
        self.leader_pv = np.concatenate((self.leader_start + displacement, velocity), axis=1)
        self.reference_acceleration = np.array(acceleration)
        heading = np.full(self.batch, self.scenario.reference.heading(self.time))
        self.offsets = offsets_in_ned(self.offsets_leader_frame, heading)
        self.node_offsets = np.concatenate((np.zeros((self.batch, 1, 3)), self.offsets), axis=1)

    def _payload(self) -> np.ndarray:
        pv = np.concatenate((self.leader_pv[:, None, :], self.follower_pv), axis=1)
        reference = np.broadcast_to(self.leader_pv[:, None, 3:6], (*pv.shape[:2], 3))
        return np.concatenate((pv, reference), axis=-1)

    def _node_positions(self) -> np.ndarray:
        return np.concatenate((self.leader_pv[:, None, 0:3], self.follower_pv[..., 0:3]), axis=1)

    def _observe(self, view) -> np.ndarray:
        return build_observation(
            self.layout, self.follower_pv, self.offsets,
            self.leader_pv[:, 3:6], self.reference_acceleration, self.slot_links,
            self.slot_is_leader, self.node_offsets, self.links.senders, view, self.weights)

    def global_state(self) -> np.ndarray:
        """True state for centralised critics ``(batch, 10 + 9 N)``: time, leader position and
        velocity, f'(t), then per follower its position, velocity and NED offset."""
        follower = np.concatenate((self.follower_pv, self.offsets), axis=-1)
        return np.concatenate((np.full((self.batch, 1), self.time), self.leader_pv,
                               self.reference_acceleration,
                               follower.reshape(self.batch, -1)), axis=1)

    @property
    def state_size(self) -> int:
        return 10 + 9 * self.scenario.n_followers
