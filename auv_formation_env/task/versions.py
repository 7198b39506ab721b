"""Environment versions: what each version of the versioned modules
(:mod:`auv_formation_env.envs`) changes on top of a preset as written.

A change of what rewards, observations, actions or dynamics mean is a new version; the old one
keeps its meaning bit for bit (PettingZoo's ``simple_spread_v2`` -> ``_v3`` rule).

- v1: the presets as written: the reward is per-step levels only (-|e| and friends).
- v2: the learnable reward. The formation-progress term with c = 1 / (1 - gamma) = 100 and
  gamma = 0.99 (potential-based, so the optimal policy is v1's; it pays each step for the
  error's change, which 20 Hz steps and PPO's short credit window could not see in the level),
  and an action-rate penalty against the chatter a progress reward otherwise buys. The
  evaluation's metrics (formation error, success, ...) are the same in every version.
"""

from __future__ import annotations

from typing import Any

#: Discount of v2's progress term; a learner should use the same (PPO's ``gamma``).
V2_DISCOUNT = 0.99

#: The reward weights v2 sets over a preset's (the rest stay the preset's).
LEARNABLE_REWARDS: dict[str, float] = {
    "formation_progress": 100.0,  # 1 / (1 - V2_DISCOUNT), written exactly
    "progress_discount": V2_DISCOUNT,
    "action_rate": 0.05,
}

#: Scenario overrides of each version over the presets as written.
VERSIONS: dict[int, dict[str, Any]] = {1: {}, 2: {"rewards": LEARNABLE_REWARDS}}
LATEST = max(VERSIONS)


def versioned(version: int, overrides: dict[str, Any]) -> dict[str, Any]:
    """A version's overrides with the caller's on top (a caller's ``rewards`` updates the
    version's weights key by key, so ``rewards={"success": 1.0}`` keeps v2's progress term)."""
    if version not in VERSIONS:
        from ..validation import InputError

        raise InputError(f"version: got {version!r}; allowed: {', '.join(map(str, VERSIONS))}")
    out = {**VERSIONS[version]}
    for key, value in overrides.items():
        if key == "rewards" and isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = {**out[key], **value}
        else:
            out[key] = value
    return out
