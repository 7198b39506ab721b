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

from .comms import (
    Channel,
    ChannelConfig,
    ProximityLinks,
    RandomSwitching,
    StaticLinks,
    SwitchingLinks,
    Topology,
)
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
        self.lead_agent = scenario.leader == "agent"
        self.n_agents = scenario.n_followers + int(self.lead_agent)
        # Agent a is graph node a + 1 (followers) or a (when the leader is agent 0).
        self.agent_nodes = np.arange(self.n_agents) + (0 if self.lead_agent else 1)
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
        vehicles = (np.concatenate((self.leader_start[:, None], followers), axis=1)
                    if self.lead_agent else followers)
        self.state = self.fleet.initial_state(vehicles, heading, scenario.initial_speed)
        self.agent_pv = self.fleet.position_velocity(self.state)

        first = np.concatenate((self.leader_start[:1], followers[0]), axis=0)
        topology_rng = np.random.default_rng(topology_seed)
        self.topology = build_topology(scenario.topology, scenario.n_nodes, first, topology_rng)
        self.link_process = self._link_process(scenario.topology, first, topology_rng)
        self.link_process.reset(topology_rng, b, scenario.max_steps, scenario.dt)
        self.links = self.link_process.links
        self._slots()
        self.channel = Channel(
            ChannelConfig(dt=scenario.dt, delay=scenario.delay.build(),
                          loss=scenario.loss.build(), period=scenario.period,
                          phase=scenario.phase),
            self.links, b, PAYLOAD_DIM)
        self.step_count = 0
        self._leader()
        active, self.weights = self.link_process.active(0, self._node_positions())
        view = self.channel.reset(np.random.default_rng(delay_seed),
                                  np.random.default_rng(loss_seed), self._payload(),
                                  self._node_positions(), active)
        return self._observe(view)

    def _link_process(self, spec: TopologySpec, positions: np.ndarray,
                      rng: np.random.Generator):
        """Static graph, random switching among a pool, or proximity links from positions."""
        if spec.kind == "proximity":
            return ProximityLinks(self.scenario.n_nodes, spec.comm_range)
        if spec.switching == "random":
            kinds = spec.switching_pool or (spec.kind,)
            pool = tuple(build_topology(replace(spec, kind=kind), self.scenario.n_nodes,
                                        positions, rng) for kind in kinds)
            return SwitchingLinks(RandomSwitching(pool=pool, mean_dwell=spec.mean_dwell))
        return StaticLinks(self.topology)

    def _slots(self) -> None:
        """Slot -> link map: follower i's slots hold its in-links in increasing sender order."""
        n, k = self.scenario.n_nodes, self.scenario.neighbour_slots
        receivers, senders = self.links.receivers, self.links.senders
        in_degree = np.bincount(receivers, minlength=n)[self.agent_nodes]
        if in_degree.max(initial=0) > k:
            worst = int(self.agent_nodes[np.argmax(in_degree)])
            raise ValueError(
                f"neighbour_slots: got {k}; allowed: at least the largest in-degree, "
                f"{int(in_degree.max())} (node {worst} in graph {self.topology.name!r})")
        agent_of_node = -np.ones(n, dtype=np.int64)
        agent_of_node[self.agent_nodes] = np.arange(self.n_agents)
        order = np.lexsort((senders, receivers))
        slot_links = -np.ones((self.n_agents, k), dtype=np.int64)
        rank = np.zeros(n, dtype=np.int64)
        for link in order:  # built once per episode, not per step
            agent = agent_of_node[receivers[link]]
            if agent < 0:
                continue
            slot_links[agent, rank[agent]] = link
            rank[agent] += 1
        self.slot_links = slot_links
        self.slot_is_leader = np.where(slot_links >= 0, senders[np.maximum(slot_links, 0)] == 0,
                                       False).astype(float)

    # -- one step ----------------------------------------------------------------------------

    def step(self, actions: np.ndarray, agent_names: list[str] | None = None) -> StepResult:
        if self.state is None:
            raise RuntimeError("step() called before reset()")
        expected = (self.batch, self.n_agents, 3)
        actions = np.asarray(actions, dtype=float)
        if actions.shape != expected:
            raise ValueError(f"actions: got shape {actions.shape}; allowed: {expected}")
        actions = check_actions(actions, agent_names)
        # 1-2: action adapter and dynamics (agent_pv is still that of the state being stepped)
        self.state = self.fleet.step(self.state, actions, self.agent_pv)
        self.agent_pv = self.fleet.position_velocity(self.state)  # once per step
        self.step_count += 1
        self._leader()
        positions = self._node_positions()
        active, self.weights = self.link_process.active(self.step_count, positions)
        view = self.channel.step(self._payload(), positions, active)  # 3: channel
        observation = self._observe(view)  # 4: task
        metrics = step_metrics(self.agent_pv, self.reference_pv, self.offsets, self.node_pv,
                               self.node_offsets, self.agent_nodes, self.links.receivers,
                               self.links.senders, self.weights)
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
        """The reference point at the current time, the formation offsets, and every graph node's
        position and velocity (node 0 is the reference point itself unless the leader is an
        agent, when it is that agent's vehicle)."""
        displacement, velocity, acceleration = self.scenario.reference.evaluate(self.time,
                                                                                self.batch)
        self.reference_pv = np.concatenate((self.leader_start + displacement, velocity), axis=1)
        self.reference_acceleration = np.array(acceleration)
        heading = np.full(self.batch, self.scenario.reference.heading(self.time))
        followers = offsets_in_ned(self.offsets_leader_frame, heading)
        self.node_offsets = np.concatenate((np.zeros((self.batch, 1, 3)), followers), axis=1)
        self.offsets = self.node_offsets[:, self.agent_nodes]
        self.node_pv = (self.agent_pv if self.lead_agent else
                        np.concatenate((self.reference_pv[:, None, :], self.agent_pv), axis=1))

    def _payload(self) -> np.ndarray:
        reference = np.broadcast_to(self.reference_pv[:, None, 3:6], (*self.node_pv.shape[:2], 3))
        return np.concatenate((self.node_pv, reference), axis=-1)

    def _node_positions(self) -> np.ndarray:
        return self.node_pv[..., 0:3]

    def _observe(self, view) -> np.ndarray:
        return build_observation(
            self.layout, self.agent_pv, self.fleet.attitude(self.state, self.agent_pv),
            self.offsets,
            self.reference_pv[:, 3:6], self.reference_acceleration, self.slot_links,
            self.slot_is_leader, self.node_offsets, self.links.senders, view, self.weights)

    def global_state(self) -> np.ndarray:
        """True state for centralised critics ``(batch, 10 + 9 agents)``: time, the reference
        point's position and velocity, f'(t), then per agent its position, velocity and offset."""
        agents = np.concatenate((self.agent_pv, self.offsets), axis=-1)
        return np.concatenate((np.full((self.batch, 1), self.time), self.reference_pv,
                               self.reference_acceleration,
                               agents.reshape(self.batch, -1)), axis=1)

    @property
    def state_size(self) -> int:
        return 10 + 9 * self.n_agents
