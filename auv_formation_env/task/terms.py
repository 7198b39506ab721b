"""Reward terms as registered parts: one class and one :func:`register_term` line per term.

A term turns one step's true metrics and actions (:class:`TermStep`) into a weighted value per
agent, ``(worlds, agents)``; the reward is the sum of every registered term, in registration
order, and each term reaches the infos as ``reward_<name>``. Its weight is the field of the same
name of :class:`~.sections.RewardWeights`, or, for a term registered beyond the built-in ones,
an entry of ``RewardWeights.extra`` (weight 0 where it is not named).

A *stateful* term reads the previous step: :meth:`RewardTerm.initial` gives its memory at an
episode's start and :meth:`RewardTerm.keep` after every step; the task keeps one memory array
per world (with a leading world axis) and only for a term of nonzero weight, and resets a
world's row with the world.

Each term declares its forms on its :func:`register_term` line: the built-in stateless terms'
compiled form is a row of the compiled outcome (:func:`~auv_formation_env.kernels.metrics.
outcome`, :data:`OUTCOME_KERNEL`); a term without one runs this numpy form on both backends,
after the compiled sum and in registration order, so the totals agree to the bit.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ..registry import Registry
from ..validation import InputError

#: The compiled form of the terms the compiled outcome computes in its own rows.
OUTCOME_KERNEL = "auv_formation_env.kernels.metrics:outcome"


@dataclass(frozen=True)
class TermStep:
    """What a term reads at one step: the true metrics (:class:`~.reward.StepMetrics`), the
    clipped actions ``(worlds, agents, 3)``, the scenario (distances and thresholds) and, per
    world, whether this is its episode's first step (a stateful term has no previous step)."""

    metrics: Any
    actions: np.ndarray
    scenario: Any
    first: np.ndarray | None = None


class RewardTerm(ABC):
    """One weighted term of the reward; see the module docstring. Subclasses set :attr:`name`
    and :meth:`__call__`; stateful ones also :meth:`initial` and :meth:`keep`."""

    name: ClassVar[str] = ""
    #: Whether the term reads the previous step (then :meth:`initial` and :meth:`keep`).
    stateful: ClassVar[bool] = False

    def __init__(self, weight: float):
        self.weight = float(weight)

    @abstractmethod
    def __call__(self, step: TermStep, memory: np.ndarray | None) -> np.ndarray:
        """The weighted term ``(worlds, agents)``; ``memory`` is what :meth:`keep` returned at
        the previous step (or :meth:`initial` at the episode's start), None if stateless."""

    def initial(self, snapshot) -> np.ndarray | None:
        """A stateful term's memory at an episode's start, from the reset state."""
        return None

    def keep(self, step: TermStep) -> np.ndarray | None:
        """A stateful term's memory for the next step (an array of its own: the step's arrays
        are handed out)."""
        return None


#: Reward terms by name, in the order they are summed (and reported).
REWARD_TERMS: Registry[type] = Registry("reward term", RewardTerm)


def register_term(cls: type, compiled: str | None = None) -> type:
    """Register a reward term class under its ``name`` (usable as a class decorator).
    ``compiled``: :data:`OUTCOME_KERNEL` for the built-in stateless terms, which are rows of the
    compiled outcome, else None (the numpy form runs on both backends, and says so once on the
    numba backend); the compiled outcome has no other rows, so nothing else is accepted."""
    if compiled not in (None, OUTCOME_KERNEL):
        raise InputError(f"register_term: got compiled={compiled!r}; allowed: None (a term's "
                         "numpy form runs on both backends)")
    return REWARD_TERMS.register(cls.name, cls, compiled=compiled)


class FormationLeader(RewardTerm):
    """Per metre of distance to the agent's slot (leader + offset)."""

    name = "formation_leader"

    def __call__(self, step, memory):
        return -self.weight * step.metrics.formation_error


class FormationNeighbours(RewardTerm):
    """Per metre of mean relative-offset error to the true graph neighbours."""

    name = "formation_neighbours"

    def __call__(self, step, memory):
        return -self.weight * step.metrics.neighbour_error


class VelocityConsensus(RewardTerm):
    """Per m/s of velocity error against the reference f(t)."""

    name = "velocity_consensus"

    def __call__(self, step, memory):
        return -self.weight * step.metrics.velocity_error


class ControlEffort(RewardTerm):
    """Per squared normalised action."""

    name = "control_effort"

    def __call__(self, step, memory):
        return -self.weight * np.sum(step.actions * step.actions, axis=-1)


class NearMiss(RewardTerm):
    """Per step while another vehicle is closer than ``near_miss_distance``."""

    name = "near_miss"

    def __call__(self, step, memory):
        return -self.weight * (step.metrics.min_separation < step.scenario.near_miss_distance)


class Collision(RewardTerm):
    """On a collision (closer than ``collision_distance``)."""

    name = "collision"

    def __call__(self, step, memory):
        return -self.weight * (step.metrics.min_separation < step.scenario.collision_distance)


class Success(RewardTerm):
    """Per step while the formation error is below ``success_threshold``."""

    name = "success"

    def __call__(self, step, memory):
        return self.weight * (step.metrics.formation_error < step.scenario.success_threshold)


class FormationProgress(RewardTerm):
    """``gamma Phi(s') - Phi(s)`` with ``Phi = -c e``: ``c (e - gamma e')``, the weight being
    c (potential-based shaping, Ng, Harada & Russell 1999). Summed with discount over an
    episode it telescopes to ``gamma^T Phi(s_T) - Phi(s_0)``; a termination is not zeroed (its
    potential stays that of the state reached, so ending an episode never escapes the error's
    cost). Its memory is the previous formation error."""

    name = "formation_progress"
    stateful = True

    def __call__(self, step, memory):
        gamma = step.scenario.rewards.progress_discount
        return self.weight * (memory - gamma * step.metrics.formation_error)

    def initial(self, snapshot):
        from .reward import formation_errors

        return formation_errors(snapshot)

    def keep(self, step):
        return step.metrics.formation_error.copy()


class ActionRate(RewardTerm):
    """``-w |a - a_prev|^2``; no charge on an episode's first step (no previous action). Its
    memory is the previous action."""

    name = "action_rate"
    stateful = True

    def __call__(self, step, memory):
        change = step.actions - memory
        rate = -self.weight * np.sum(change * change, axis=-1)
        return rate if step.first is None else np.where(step.first[:, None], 0.0, rate)

    def initial(self, snapshot):
        return np.zeros((*snapshot.agent_position.shape[:2], 3))

    def keep(self, step):
        return step.actions  # the world's own clipped array, new each step


for _cls in (FormationLeader, FormationNeighbours, VelocityConsensus, ControlEffort, NearMiss,
             Collision, Success):
    register_term(_cls, compiled=OUTCOME_KERNEL)
register_term(FormationProgress)
register_term(ActionRate)


def reward_terms(metrics, actions: np.ndarray, scenario, memory: dict | None = None,
                 first: np.ndarray | None = None) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Total reward ``(batch, agents)`` and each weighted term by name, every registered term
    in order (they sum to the total). ``memory`` holds the stateful terms' memories by name; a
    stateful term without one (a reset, or weight 0) is 0, as is any term of weight 0."""
    step = TermStep(metrics, actions, scenario, first)
    memory = memory or {}
    terms = {}
    for name, cls in REWARD_TERMS.items():
        weight = scenario.rewards.weight(name)
        if cls.stateful and (weight == 0.0 or memory.get(name) is None):
            terms[name] = np.zeros(metrics.formation_error.shape)
        else:
            terms[name] = cls(weight)(step, memory.get(name))
    return sum(terms.values()), terms
