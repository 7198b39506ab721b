"""The policy registry: every policy name the CLI, the evaluation and the training script accept.

A factory builds a policy from the neighbour slots ``K``, the action scale (m/s^2 per unit action)
and, when there is one, the scenario it will fly in; each factory reads from the scenario what its
law needs to be told off-line (the Eq. 29 terms, the number of agents). The scripted baselines
register here; ``auv_formation_env.app.policies`` adds the trained ones (``ppo:PATH`` and the
shipped models). A name of the form ``PREFIX:PATH`` registered as such matches every ``PREFIX:...``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol, runtime_checkable

from auv_formation_env.registry import Registry
from auv_formation_env.task.observation import ObservationLayout

from .composed import compose
from .consensus import LeaderFollower, PaperConsensus, Predictor
from .heterogeneous import PaperHeterogeneous, model_knowledge
from .policy import Policy, RandomPolicy, ZeroPolicy

#: The placeholder that makes a registered name a prefix (``ppo:PATH``).
PATH = ":PATH"


@runtime_checkable
class PolicyFactory(Protocol):
    """Builds a policy; ``scenario`` (or None) tells it the task, ``path`` is the rest of a
    ``PREFIX:PATH`` name, and other keywords go to the policy's constructor."""

    def __call__(self, slots: int, max_acceleration: float, scenario: Any = None,
                 **options: Any) -> Any: ...


class Baseline:
    """The factory of a scripted law: ``cls(slots, max_acceleration, **fixed, **told, **kw)``,
    where ``told(scenario)`` is what the law learns from the scenario; with a scenario, the
    law is composed with the scenario's action level (``auv_formation_env.baselines.composed``)."""

    def __init__(self, cls: type, told: Callable[[Any], dict] | None = None, **fixed: Any):
        self.cls, self.told, self.fixed = cls, told, fixed

    def __call__(self, slots: int, max_acceleration: float = 2.0, scenario: Any = None,
                 **options: Any) -> Policy:
        told = self.told(scenario) if (self.told and scenario is not None) else {}
        law = self.cls(slots, max_acceleration, **self.fixed, **told, **options)
        return law if scenario is None else compose(law, scenario)


def agent_count(scenario) -> dict:
    """What the random policy is told: the agents per world (one stream each)."""
    return {"n_agents": scenario.n_followers + int(scenario.leader == "agent")}


#: Policy factories by name.
POLICIES: Registry[PolicyFactory] = Registry("policy", PolicyFactory)


def register_policy(name: str, factory: PolicyFactory) -> PolicyFactory:
    """Register ``factory`` under ``name`` (``"PREFIX:PATH"`` for a family of names)."""
    return POLICIES.register(name, factory)


def policy_factory(name: str) -> tuple[PolicyFactory, dict]:
    """The factory of ``name`` and the options its name carries (``path`` of ``PREFIX:PATH``);
    ``ValueError`` listing the registered names otherwise. Builds nothing."""
    if name in POLICIES:
        return POLICIES.get(name), {}
    for key, factory in POLICIES.items():
        prefix = key[:-len(PATH)] + ":"
        if key.endswith(PATH) and isinstance(name, str) and name.startswith(prefix):
            return factory, {"path": name[len(prefix):]}
    return POLICIES.get(name), {}  # raises, listing the names


def scripted() -> tuple[str, ...]:
    """The names of the registered scripted laws (factories that are :class:`Baseline`)."""
    return tuple(name for name, factory in POLICIES.items() if isinstance(factory, Baseline))


def check_policy(name: str) -> None:
    """``ValueError`` unless ``name`` is registered (nothing is built)."""
    policy_factory(name)


def make_policy(name: str, slots: int, max_acceleration: float = 2.0, **kwargs) -> Policy:
    """A policy by registry name, without a scenario (the law as is, told nothing)."""
    factory, options = policy_factory(name)
    return factory(slots, max_acceleration, **options, **kwargs)


def build_policy(name: str, scenario: Any, slots: int | None = None,
                 max_acceleration: float | None = None) -> Any:
    """A policy by name for ``scenario``: its slots and action scale unless given, told what it
    needs of the scenario, and composed with its action level."""
    factory, options = policy_factory(name)
    policy = factory(scenario.neighbour_slots if slots is None else slots,
                     scenario.max_acceleration if max_acceleration is None else max_acceleration,
                     scenario=scenario, **options)
    blocks = tuple(getattr(scenario, "observation_blocks", ()))
    layout = getattr(policy, "layout", None)
    if blocks and layout is not None:  # it decodes observations with the appended blocks
        policy.layout = ObservationLayout(layout.slots, blocks)
    return policy


register_policy("paper-consensus", Baseline(PaperConsensus))
register_policy("paper-consensus:symmetric", Baseline(PaperConsensus, form="symmetric"))
register_policy("paper-heterogeneous", Baseline(PaperHeterogeneous, model_knowledge))
register_policy("paper-heterogeneous:symmetric",
                Baseline(PaperHeterogeneous, model_knowledge, form="symmetric"))
register_policy("leader-follower", Baseline(LeaderFollower))
register_policy("predictor", Baseline(Predictor))
register_policy("random", Baseline(RandomPolicy, agent_count))
register_policy("zero", Baseline(ZeroPolicy))
