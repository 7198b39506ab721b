"""Scripted baseline policies: the paper's consensus laws and others.

Each reads only the observation, through the environment's documented layout, and whatever memory
it keeps itself; none holds a reference to the environment. All offer SB3's
``predict(observation, state=None, episode_start=None, deterministic=True)``.
Build them by name with :func:`build_policy` (for a scenario) or :func:`make_policy`; add one
with :func:`register_policy` (see :mod:`.registry`).
"""

from __future__ import annotations

from .consensus import LeaderFollower, PaperConsensus, Predictor
from .heterogeneous import PaperHeterogeneous, model_knowledge
from .policy import Policy, RandomPolicy, ZeroPolicy
from .registry import (
    POLICIES,
    Baseline,
    PolicyFactory,
    build_policy,
    check_policy,
    make_policy,
    policy_factory,
    register_policy,
    scripted,
)

__all__ = ["POLICIES", "Baseline", "LeaderFollower", "PaperConsensus", "PaperHeterogeneous",
           "Policy", "PolicyFactory", "Predictor", "RandomPolicy", "ZeroPolicy", "build_policy",
           "check_policy", "make_policy", "model_knowledge", "policy_factory", "register_policy",
           "scripted"]
