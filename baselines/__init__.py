"""Scripted baseline policies: the paper's consensus laws and others.

Each reads only the observation, through the environment's documented layout, and whatever memory
it keeps itself; none holds a reference to the environment. All offer SB3's
``predict(observation, state=None, episode_start=None, deterministic=True)``.
Build them by name with :func:`make_policy`.
"""

from __future__ import annotations

from .consensus import LeaderFollower, PaperConsensus, Predictor
from .heterogeneous import PaperHeterogeneous
from .policy import Policy, RandomPolicy, ZeroPolicy

POLICIES = ("paper-consensus", "paper-consensus:symmetric", "paper-heterogeneous",
            "paper-heterogeneous:symmetric", "leader-follower", "predictor", "random", "zero")


def make_policy(name: str, slots: int, max_acceleration: float = 2.0, **kwargs) -> Policy:
    """A baseline by registry name; ``ValueError`` listing the known names otherwise."""
    if name == "paper-consensus":
        return PaperConsensus(slots, max_acceleration, **kwargs)
    if name == "paper-consensus:symmetric":
        return PaperConsensus(slots, max_acceleration, form="symmetric", **kwargs)
    if name == "paper-heterogeneous":
        return PaperHeterogeneous(slots, max_acceleration, **kwargs)
    if name == "paper-heterogeneous:symmetric":
        return PaperHeterogeneous(slots, max_acceleration, form="symmetric", **kwargs)
    if name == "predictor":
        return Predictor(slots, max_acceleration, **kwargs)
    if name == "leader-follower":
        return LeaderFollower(slots, max_acceleration, **kwargs)
    if name == "random":
        return RandomPolicy(slots, max_acceleration, **kwargs)
    if name == "zero":
        return ZeroPolicy(slots, max_acceleration)
    raise ValueError(f"policy: got {name!r}; allowed: {', '.join(POLICIES)}")


__all__ = ["POLICIES", "LeaderFollower", "PaperConsensus", "PaperHeterogeneous", "Policy",
           "Predictor", "RandomPolicy", "ZeroPolicy", "make_policy"]
