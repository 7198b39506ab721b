"""Several VecEnvs of different team sizes as one SB3 VecEnv, for one permutation-invariant policy.

SB3 wants one observation length, so every observation is padded with empty neighbour slots (all
zeros, valid = 0) up to the largest K among the parts. Empty slots are what the environment itself
writes for a slot without a message, and :class:`~.extractor.SlotSetExtractor` ignores them, so the
padding changes nothing a policy computes. Sub-environments are the parts' in order.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from ..validation import InputError
from ..vector import OneObjectVecEnv
from .extractor import slots_of


def pad_slots(observation: np.ndarray, slots: int) -> np.ndarray:
    """Observations ``(..., 19 + 22 k)`` with empty slots appended up to ``slots``."""
    layout = slots_of(observation.shape[-1])
    extra = slots - layout.slots
    if extra < 0:
        raise InputError(f"slots: got {slots}; allowed: at least the observation's K, "
                         f"{layout.slots}")
    if extra == 0:
        return observation
    pad = np.zeros((*observation.shape[:-1], extra * layout.slot_size), dtype=observation.dtype)
    return np.concatenate((observation, pad), axis=-1)


class MixedVecEnv(OneObjectVecEnv):
    """The parts' sub-environments end to end, observations padded to the largest K."""

    def __init__(self, parts: list[VecEnv]):
        if not parts:
            raise InputError("parts: got none; allowed: one or more VecEnvs")
        self.parts = parts
        self.slots = max(slots_of(p.observation_space.shape[-1]).slots for p in parts)
        size = slots_of(parts[0].observation_space.shape[-1]).own_size + \
            self.slots * slots_of(parts[0].observation_space.shape[-1]).slot_size
        self.bounds = np.cumsum([0] + [p.num_envs for p in parts])
        observation_space = spaces.Box(-np.inf, np.inf, (size,), np.float32)
        super().__init__(int(self.bounds[-1]), observation_space, parts[0].action_space)
        self._actions: np.ndarray | None = None
        self.last_formation_error = np.zeros(self.num_envs)

    def _pad(self, observation: np.ndarray) -> np.ndarray:
        return pad_slots(observation, self.slots)

    def reset(self) -> np.ndarray:
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return np.concatenate([self._pad(p.reset()) for p in self.parts])

    def seed(self, seed: int | None = None):
        """Part j gets ``seed + 10_000 j`` (disjoint world seeds for parts under 10,000 worlds)."""
        out = []
        for j, p in enumerate(self.parts):
            out += p.seed(None if seed is None else seed + 10_000 * j)
        return out

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self):
        if self._actions is None:
            raise RuntimeError("step_wait() called without step_async()")
        observations, rewards, dones, infos, errors = [], [], [], [], []
        for j, p in enumerate(self.parts):
            obs, reward, done, info = p.step(self._actions[self.bounds[j]:self.bounds[j + 1]])
            for item in info:
                if "terminal_observation" in item:
                    item["terminal_observation"] = self._pad(item["terminal_observation"])
            observations.append(self._pad(obs))
            rewards.append(reward)
            dones.append(done)
            infos += info
            errors.append(p.last_formation_error)
        self._actions = None
        self.last_formation_error = np.concatenate(errors)
        return (np.concatenate(observations), np.concatenate(rewards), np.concatenate(dones),
                infos)

    def close(self) -> None:
        for p in self.parts:
            p.close()

    def get_images(self):
        return [None for _ in range(self.num_envs)]
