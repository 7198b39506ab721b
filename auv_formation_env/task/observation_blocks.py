"""Observation blocks as registered parts: entries appended to every agent's observation after
its neighbour slots, one class and one :func:`register_block` line each, chosen by the
scenario's ``observation_blocks`` (none by default: the observation is then exactly the
documented own block and K slots).

A block reads the true state of the step (the physics' snapshot) and the episode's clock, and
must give only what a real vehicle could know of itself (its own state, the time): the
neighbours' information reaches an agent through the channel's slots alone. Its values are
``(worlds, agents, size)``; they enter the float32 observations clipped to float32's range, as
every other entry. A block has no compiled form: on the numba backend its numpy form runs after
the compiled own block and slots (and says so once, ``auv_formation_env.backend.fallbacks()``).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

import numpy as np

from ..registry import Registry


class ObservationBlock(ABC):
    """One appended block; subclasses set :attr:`name`, :attr:`size` and :meth:`__call__`."""

    name: ClassVar[str] = ""
    #: Entries per agent.
    size: ClassVar[int] = 1

    def __init__(self, scenario):
        self.scenario = scenario

    @abstractmethod
    def __call__(self, snapshot) -> np.ndarray:
        """The block's values ``(worlds, agents, size)`` at ``snapshot``."""


#: Observation blocks by name (``Scenario.observation_blocks``), in registration order.
OBSERVATION_BLOCKS: Registry[type] = Registry("observation block", ObservationBlock)


def register_block(cls: type) -> type:
    """Register an observation block class under its ``name`` (usable as a class decorator)."""
    return OBSERVATION_BLOCKS.register(cls.name, cls)


@register_block
class EpisodeProgress(ObservationBlock):
    """The fraction of the episode's horizon elapsed, t / duration (0 at a reset, 1 at the
    truncation): what a policy needs to tell a time-out from a terminal state (Pardo et al.
    2018, *Time limits in reinforcement learning*)."""

    name = "episode_progress"

    def __call__(self, snapshot):
        progress = snapshot.time / self.scenario.duration  # (worlds,)
        agents = snapshot.agent_position.shape[1]
        return np.broadcast_to(progress[:, None, None], (len(progress), agents, 1))
