"""Episode set-up: everything one seed fixes for one world, in one place.

``setup_episode(scenario, seed)`` spawns independent streams from ``SeedSequence(seed)`` for the
episode's conditions (randomised delay, loss and topology kinds and bounds), the graph draws, the
initial states, the delays and the losses, and returns an :class:`EpisodeSetup`. The physics and
the task install it; nothing else in an episode is random.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

import numpy as np

from ..comms.delay import DELAYS, LOSSES
from ..comms.generators import KINDS, complete, from_kind, knn, proximity
from ..comms.links import LinkPlan
from ..comms.random import episode_keys
from ..comms.switching import SWITCHING, switching_schedule  # noqa: F401 (re-exported)
from ..comms.topology import Topology
from ..task.formation import offsets_in_ned
from ..task.scenario import Scenario, TopologySpec
from ..validation import InputError


@dataclass(frozen=True)
class EpisodeSetup:
    """One world's episode.

    Attributes:
        seed: the episode seed.
        scenario: the scenario with this episode's drawn conditions in place.
        topology: the graph at t = 0.
        plan: the link process (candidate links, weights, schedule, range).
        leader_start: ``(3,)`` NED start of the reference point (m).
        vehicles: ``(agents, 3)`` initial positions of the agents (m).
        delay_key, loss_key: keys of the channel's counter-based draws.
    """

    seed: int
    scenario: Scenario
    topology: Topology
    plan: LinkPlan
    leader_start: np.ndarray
    vehicles: np.ndarray
    delay_key: np.uint64
    loss_key: np.uint64

    def conditions(self) -> dict:
        """The drawn conditions as plain data (``episode_conditions()`` of the environments)."""
        s = self.scenario
        delay, loss = s.delay, s.loss
        topology = {"kind": s.topology.kind, "name": self.topology.name,
                    "adjacency": self.topology.adjacency.tolist()}
        if s.topology.switching != "none":
            topology["switching"] = {"pool": list(s.topology.switching_pool or
                                                  (s.topology.kind,)),
                                     "mean_dwell": s.topology.mean_dwell}
        return {"seed": self.seed, "topology": topology,
                "delay": {"kind": delay.kind, **asdict(delay), "max_delay": delay.max_delay},
                "loss": {"kind": loss.kind, **asdict(loss), "mean_loss": loss.mean_loss}}


def draw_conditions(scenario: Scenario, rng: np.random.Generator) -> Scenario:
    """The episode's scenario under its randomisation (delay, loss, topology drawn from rng)."""
    r = scenario.randomisation
    if not r.active:
        return scenario
    changes = {}
    if r.delay_kinds:
        kind = r.delay_kinds[int(rng.integers(len(r.delay_kinds)))]
        tau = float(rng.uniform(*r.tau_range))
        changes["delay"] = DELAYS.get(kind).with_bound(tau)
    if r.loss_range[1] > 0:
        mean = float(rng.uniform(*r.loss_range))
        kind = r.loss_kinds[int(rng.integers(len(r.loss_kinds)))] if r.loss_kinds else "bernoulli"
        changes["loss"] = LOSSES.get(kind).with_mean(mean)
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
                            cluster_size=spec.cluster_size, member_links=spec.member_links,
                            adjacency=spec.adjacency)
    return replace(topo, leader=0).require_connected()


def link_plan(scenario: Scenario, topology: Topology, positions: np.ndarray,
              rng: np.random.Generator, agent_nodes: np.ndarray) -> LinkPlan:
    """Proximity links from positions, else the scenario's registered link process."""
    spec = scenario.topology
    n = scenario.n_nodes
    if spec.kind == "proximity":
        return LinkPlan.from_topologies((replace(complete(n), name=topology.name),),
                                        agent_nodes, comm_range=spec.comm_range)
    def build(kind: str) -> Topology:
        return build_topology(replace(spec, kind=kind), n, positions, rng)

    return SWITCHING.get(spec.switching)(spec, topology, build, rng, scenario.max_steps,
                                         scenario.dt, agent_nodes)


def initial_positions(scenario: Scenario, rng: np.random.Generator,
                      lead_agent: bool) -> tuple[np.ndarray, np.ndarray]:
    """The leader's start ``(3,)`` and the agents' starts ``(agents, 3)`` (m, NED)."""
    s = scenario
    n = s.n_followers
    leader = rng.uniform(-s.leader_spread, s.leader_spread, size=3)
    leader[2] += s.initial_depth
    if s.initial_layout == "uniform":
        followers = rng.uniform(-s.follower_spread, s.follower_spread, size=(n, 3))
        followers[:, 2] += s.initial_depth
    else:
        heading = np.radians(s.reference.heading_deg)
        offsets = s.formation.leader_frame_offsets(n)
        slots = leader[None, :] + offsets_in_ned(offsets, np.full(1, heading))[0]
        followers = slots + rng.uniform(-s.follower_spread, s.follower_spread, size=(n, 3))
    vehicles = np.concatenate((leader[None], followers), axis=0) if lead_agent else followers
    return leader, vehicles


def setup_episode(base: Scenario, seed: int, agent_nodes: np.ndarray,
                  lead_agent: bool) -> EpisodeSetup:
    """Everything ``seed`` fixes for one world; see the module docstring."""
    root = np.random.SeedSequence(seed)
    conditions, topology_seed, init_seed, delay_seed, loss_seed = root.spawn(5)
    scenario = draw_conditions(base, np.random.default_rng(conditions))
    leader, vehicles = initial_positions(scenario, np.random.default_rng(init_seed), lead_agent)
    nodes = np.concatenate((leader[None], vehicles[1:] if lead_agent else vehicles), axis=0)
    topology_rng = np.random.default_rng(topology_seed)
    topology = build_topology(scenario.topology, scenario.n_nodes, nodes, topology_rng)
    plan = link_plan(scenario, topology, nodes, topology_rng, agent_nodes)
    check_in_degree(plan, scenario, agent_nodes, seed)
    return EpisodeSetup(seed, scenario, topology, plan, leader, vehicles,
                        episode_keys(delay_seed, 1)[0], episode_keys(loss_seed, 1)[0])


def check_in_degree(plan: LinkPlan, scenario: Scenario, agent_nodes: np.ndarray,
                    seed: int | None = None) -> None:
    """``ValueError`` unless every agent's in-links fit its ``neighbour_slots``."""
    k = scenario.neighbour_slots
    degree = plan.in_degree(scenario.n_nodes)[agent_nodes]
    if degree.max(initial=0) > k:
        worst = int(agent_nodes[np.argmax(degree)])
        drawn = "" if seed is None else f", drawn by episode seed {seed}"
        raise InputError(
            f"neighbour_slots: got {k}; allowed: at least the largest in-degree, "
            f"{int(degree.max())} (node {worst} in graph {plan.name!r}{drawn})")


def check_slots_for_every_draw(scenario: Scenario, agent_nodes: np.ndarray) -> None:
    """At construction: the in-degree of every graph the scenario can draw without randomness
    must fit ``neighbour_slots`` (random kinds are checked per episode, naming the seed)."""
    spec = scenario.topology
    kinds = {spec.kind, *scenario.randomisation.topology_kinds, *spec.switching_pool}
    n = scenario.n_nodes
    for kind in sorted(kinds):
        if kind == "proximity":
            needed = n - 1
            if scenario.neighbour_slots < needed and agent_nodes.size:
                raise InputError(f"neighbour_slots: got {scenario.neighbour_slots}; allowed: at "
                                 f"least {needed} (every other node) for proximity links")
            continue
        if KINDS.get(kind).draws:  # only a graph fixed by the scenario is checked once
            continue
        rng = np.random.default_rng(0)
        topology, _ = from_kind(kind, n=n, rng=rng, k=spec.k, p=spec.p,
                                comm_range=spec.comm_range, clusters=spec.clusters,
                                cluster_size=spec.cluster_size, member_links="none"
                                if spec.member_links == "range" else spec.member_links,
                                adjacency=spec.adjacency)
        check_in_degree(LinkPlan.from_topologies((topology,), agent_nodes), scenario,
                        agent_nodes)
