"""Scenario sections: the graph, the formation, the reward weights and the randomisation.

The ``[delay]`` and ``[loss]`` sections have no class of their own: they are the registered comms
models (:data:`..comms.delay.DELAYS`, :data:`..comms.delay.LOSSES`), built by
:func:`build_registered` from ``kind`` and that model's fields.
"""

from __future__ import annotations

import math
from dataclasses import MISSING, dataclass, fields

import numpy as np

from ..comms.delay import DELAYS, LOSSES, drawable
from ..comms.generators import KINDS as TOPOLOGY_KINDS
from ..comms.generators import given
from ..comms.switching import SWITCHING
from ..registry import Registry
from ..validation import (
    InputError,
    check_field_types,
    choice,
    integer,
    is_number,
    nonneg,
    positive,
)
from .formation import SHAPES, formation_offsets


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
        adjacency: kind "adjacency" only: the weighted graph itself, one row per node (the
            leader first): ``adjacency[i][j] = a_ij``, the weight with which vehicle i hears j
            (the laws' a_ij; column 0 holds the pinning gains g_i). Symmetric is undirected.
            Also what "adjacency" means in ``switching_pool`` and ``topology_kinds``.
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
    adjacency: tuple[tuple[float, ...], ...] = ()

    def __post_init__(self) -> None:
        check_field_types("topology", self)
        choice("topology", "kind", self.kind, TOPOLOGY_KINDS)
        choice("topology", "member_links", self.member_links, ("none", "all", "range"))
        choice("topology", "switching", self.switching, SWITCHING)
        for kind in self.switching_pool:
            choice("topology", "switching_pool", kind, TOPOLOGY_KINDS)
        if self.switching == "random" and self.kind == "proximity":
            raise InputError("topology.switching: got 'random' with kind 'proximity'; allowed: "
                             "'none' (proximity links already change with the positions)")
        positive("topology", "comm_range", self.comm_range)
        positive("topology", "mean_dwell", self.mean_dwell)
        for name in ("k", "clusters", "cluster_size"):
            object.__setattr__(self, name, integer("topology", name, getattr(self, name), 1))
        if not (is_number(self.p) and 0.0 < self.p <= 1.0):
            raise InputError(f"topology.p: got {self.p!r}; allowed: an edge probability in "
                             "(0, 1]")
        uses = self.kind == "adjacency" or "adjacency" in self.switching_pool
        if uses or len(self.adjacency):
            try:
                graph = given(self.adjacency)
            except InputError as exc:
                raise InputError(f"topology.{exc}") from None
            object.__setattr__(self, "adjacency", tuple(map(tuple, graph.adjacency.tolist())))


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
        check_field_types("formation", self)
        choice("formation", "shape", self.shape, SHAPES)
        positive("formation", "spacing", self.spacing)
        if not (is_number(self.depth_spacing) and math.isfinite(self.depth_spacing)):
            raise InputError(f"formation.depth_spacing: got {self.depth_spacing!r}; allowed: "
                             "a finite number (m)")
        if self.offsets:
            arr = np.asarray(self.offsets, dtype=float)
            if arr.ndim != 2 or arr.shape[1] != 3 or not np.all(np.isfinite(arr)):
                raise InputError(f"formation.offsets: got {self.offsets!r}; allowed: finite "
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
        formation_progress: c of the potential Phi = -c e (e the formation error, m): the term
            is gamma Phi(s') - Phi(s) = c (e - gamma e'), potential-based shaping (Ng, Harada &
            Russell 1999), which leaves the optimal policy unchanged. c = 1 / (1 - gamma) makes
            it pay, per step, what the level term ``formation_leader`` charges over the horizon.
        action_rate: per squared change of the normalised action since the previous step (no
            charge on an episode's first step), so a progress reward does not buy chatter.
        progress_discount: gamma of ``formation_progress``; the pair (c, gamma) goes with the
            learner's discount (PPO's ``gamma``), which it must equal for the property to hold.
        extra: the weights of reward terms registered beyond these (``register_term``), a
            table ``{name: weight}``; a registered term not named here has weight 0. Kept as
            sorted ``(name, weight)`` pairs, so that the weights stay hashable.
    """

    formation_leader: float = 1.0
    formation_neighbours: float = 0.5
    velocity_consensus: float = 0.1
    control_effort: float = 0.01
    near_miss: float = 1.0
    collision: float = 100.0
    success: float = 0.0
    formation_progress: float = 0.0
    action_rate: float = 0.0
    progress_discount: float = 0.99
    extra: tuple = ()

    def __post_init__(self) -> None:
        check_field_types("rewards", self)
        for f in fields(self):
            if f.name != "extra":
                nonneg("rewards", f.name, getattr(self, f.name))
        object.__setattr__(self, "extra", self._check_extra(self.extra))
        if not 0.0 < self.progress_discount <= 1.0:
            raise InputError(f"rewards.progress_discount: got {self.progress_discount!r}; "
                             "allowed: a discount in (0, 1]")

    def weight(self, term: str) -> float:
        """The weight of the reward term ``term`` (a field, else :attr:`extra`, else 0)."""
        if term in _WEIGHT_FIELDS:
            return getattr(self, term)
        return dict(self.extra).get(term, 0.0)

    @staticmethod
    def _check_extra(extra) -> tuple:
        from .terms import REWARD_TERMS

        if isinstance(extra, dict):
            extra = tuple(extra.items())
        if not isinstance(extra, (tuple, list)) or not all(
                isinstance(p, (tuple, list)) and len(p) == 2 for p in extra):
            raise InputError(f"rewards.extra: got {extra!r}; allowed: a table of registered "
                             "reward terms and their weights")
        for name, value in extra:
            if name in _WEIGHT_FIELDS or name not in REWARD_TERMS:
                others = [t for t in REWARD_TERMS.names() if t not in _WEIGHT_FIELDS]
                raise InputError(f"rewards.extra: got term {name!r}; allowed: a registered term "
                                 f"without its own field ({', '.join(others) or 'none yet'})")
            nonneg("rewards.extra", name, value)
        names = [n for n, _ in extra]
        if len(set(names)) != len(names):
            raise InputError(f"rewards.extra: got {names}; allowed: each term once")
        # A term of weight 0 is no term: dropped, so that the scenario equals the one without.
        return tuple(sorted((str(n), float(v)) for n, v in extra if v != 0.0))


#: The terms whose weights are fields of :class:`RewardWeights` (the built-in ones), and the
#: fields that are not term weights.
_NOT_TERMS = frozenset({"extra", "progress_discount"})
_WEIGHT_FIELDS = frozenset(f.name for f in fields(RewardWeights)) - _NOT_TERMS


@dataclass(frozen=True)
class Randomisation:
    """Conditions drawn per episode from the episode's generator (for training and evaluation
    under random delays and topologies). Empty tuples leave the scenario's own setting.

    Attributes:
        delay_kinds: delay model kinds to draw from (uniformly): the registered delay models
            with a ``with_bound`` classmethod (none, constant, uniform, per_link).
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
        check_field_types("randomisation", self)
        for kind in self.delay_kinds:
            choice("randomisation", "delay_kinds", kind, drawable(DELAYS, "with_bound"))
        for kind in self.topology_kinds:
            choice("randomisation", "topology_kinds", kind, TOPOLOGY_KINDS)
        for kind in self.loss_kinds:
            choice("randomisation", "loss_kinds", kind, drawable(LOSSES, "with_mean"))
        if self.loss_kinds and self.loss_range[1] >= 1.0:
            raise InputError(f"randomisation.loss_range: got {self.loss_range}; allowed: high < 1 "
                             "with loss_kinds (a bursty channel that never recovers has no rate)")
        for name, bounds, top in (("tau_range", self.tau_range, math.inf),
                                  ("loss_range", self.loss_range, 1.0)):
            lo, hi = bounds
            if not (0 <= lo <= hi <= top and math.isfinite(hi)):
                raise InputError(f"randomisation.{name}: got {bounds}; allowed: 0 <= low <= "
                                 f"high{' <= 1' if top == 1.0 else ''}")

    @property
    def active(self) -> bool:
        return bool(self.delay_kinds or self.topology_kinds or self.loss_range[1] > 0)


def build_registered(registry: Registry, data, where: str):
    """The registered component ``data["kind"]`` (default "none") built from the rest of
    ``data``, the keys being the fields of that kind's class.

    The old serialised form of a ``[delay]`` or ``[loss]`` table listed every kind's keys; a key
    of another registered kind is still accepted when it holds that kind's default (what
    ``save_toml`` wrote for it), and refused otherwise, naming the kind it belongs to.
    """
    if not isinstance(data, dict):
        raise InputError(f"{where}: got {data!r}; allowed: a table of keys")
    cls = registry.get(data.get("kind", "none"))
    own = {f.name for f in fields(cls)}
    kwargs = {}
    for key, value in data.items():
        if key == "kind":
            continue
        if isinstance(value, (bool, np.bool_)):
            raise InputError(f"{where}.{key}: got {value!r}; allowed: a number")
        if key in own:
            kwargs[key] = tuple(value) if isinstance(value, list) else value
            continue
        owner = _owner_default(registry, key)
        if owner is None:
            allowed = ", ".join(sorted(set().union(*(
                {f.name for f in fields(c)} for _, c in registry.items())) | {"kind"}))
            raise InputError(f"{where}: unknown key {key}; allowed: {allowed}")
        kind, default = owner
        if value != default:
            raise InputError(f"{where}.{key}: got {value!r} with kind {cls.kind!r}; allowed: "
                             f"the keys of kind {cls.kind!r} ({', '.join(sorted(own)) or 'none'})"
                             f"; {key} belongs to kind {kind!r}")
    return cls(**kwargs)


def _owner_default(registry: Registry, key: str) -> tuple[str, object] | None:
    """The first registered kind with field ``key``, and that field's default (None: no kind)."""
    for kind, cls in registry.items():
        for f in fields(cls):
            if f.name == key:
                return kind, (None if f.default is MISSING else f.default)
    return None


def section_dict(component) -> dict:
    """A registered component as plain data: its kind and its fields."""
    return {"kind": component.kind, **{f.name: getattr(component, f.name)
                                       for f in fields(component)}}
