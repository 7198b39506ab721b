"""Policy names, resolved for the application layer: the scripted baselines, trained PPO models
given as ``ppo:PATH`` (a ``model.zip`` with its ``model.pkl`` normalisation beside it), and the
shipped ``ppo-generalist`` (any K) and ``ppo-paper`` (K = 4), registered in the baselines' policy
registry (``auv_formation_env.baselines.POLICIES``) beside the scripted laws. One evaluation
path runs them all.
"""

from __future__ import annotations

import pickle
from pathlib import Path
from typing import Any

import numpy as np

from auv_formation_env.baselines import (
    POLICIES,
    build_policy,
    check_policy,
    model_knowledge,
    policy_factory,
    register_policy,
)

from ..extras import missing_extra
from ..validation import InputError

#: The trained policies shipped with the package: every folder of ``shipped/`` with a model.zip
#: (meta.json in each: the command that made it, the commit, the training seeds and time).
SHIPPED_DIR = Path(__file__).parents[1] / "shipped"
SHIPPED = {folder.name: folder / "model.zip" for folder in sorted(SHIPPED_DIR.iterdir())
           if (folder / "model.zip").is_file()}


class PPOPolicy:
    """A trained SB3 PPO model with its observation normalisation, behind SB3's ``predict``."""

    #: Rows per network evaluation (see ``predict``).
    chunk_rows = 64

    def __init__(self, path: str | Path):
        path = Path(path)
        if path.is_dir():
            path = path / "model.zip"
        if not path.exists():
            raise InputError(f"policy: no model at {path}; allowed: ppo:PATH to a model.zip "
                             "written by train/ppo.py")
        try:
            from stable_baselines3 import PPO
        except ImportError:
            raise InputError("policy: PPO models need stable-baselines3; "
                             f"{missing_extra('loading them', 'train')}") from None
        try:
            self.model = PPO.load(str(path), device="cpu")
        except Exception as exc:  # a truncated or foreign file
            raise InputError(f"policy: cannot load {path}: {type(exc).__name__}: {exc}") from None
        self.model.policy.set_training_mode(False)
        _check_action_space(self.model.action_space, path)
        #: A set-extractor model reads any K; a flat MLP only the length it was trained on.
        from ..learning.extractor import SlotSetExtractor

        self.any_slots = isinstance(self.model.policy.features_extractor, SlotSetExtractor)
        stats = path.with_suffix(".pkl")
        self.normaliser = None
        if stats.exists():
            try:
                with stats.open("rb") as handle:
                    self.normaliser = pickle.load(handle)
            except Exception as exc:
                raise InputError(f"policy: cannot load {stats}: {exc}") from None

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True):
        if isinstance(observation, dict):
            names = list(observation)
            actions, _ = self.predict(np.stack([observation[a] for a in names]),
                                      deterministic=deterministic)
            return {a: actions[k] for k, a in enumerate(names)}, state
        import torch

        from ..learning.extractor import slots_of

        obs = np.asarray(observation, dtype=np.float32)
        length = obs.shape[-1]
        if self.any_slots:
            slots_of(length)  # any K, but a whole number of slots
        elif length != self.model.observation_space.shape[-1]:
            raise InputError(f"observation: got length {length}; allowed: "
                             f"{self.model.observation_space.shape[-1]}, the length this model "
                             "was trained on (a different K, or a model from before the "
                             "observation layout changed: retrain it)")
        if self.normaliser is not None and self.normaliser.norm_obs:
            obs = self.normaliser.normalize_obs(obs).astype(np.float32)
        rows = obs.reshape(-1, length)
        out = np.empty((len(rows), 3), dtype=np.float32)
        # Fixed-size, zero-padded chunks: a matrix product's rounding can depend on how many
        # rows it multiplies, so a row's action would depend on the batch it came in. With one
        # chunk size, an agent acts alike alone and among the worlds of a batch, bit for bit.
        chunk = np.zeros((self.chunk_rows, length), dtype=np.float32)
        low, high = self.model.action_space.low, self.model.action_space.high
        for start in range(0, len(rows), self.chunk_rows):
            part = rows[start:start + self.chunk_rows]
            chunk[:len(part)] = part
            chunk[len(part):] = 0.0
            # SB3's predict, less its check of the length against the training space (which
            # the set extractor does not need): the same network call and the same clipping.
            with torch.no_grad():
                actions = self.model.policy._predict(torch.as_tensor(chunk), deterministic)
            out[start:start + len(part)] = np.clip(actions.numpy(), low, high)[:len(part)]
        return out.reshape(*obs.shape[:-1], 3), state


def _check_action_space(space, path: Path) -> None:
    """A model acts in the environment's space, a Box of shape (3,) per agent (a 2-D or
    discrete model would fail in the middle of a sweep, after files are written)."""
    from gymnasium import spaces

    if not (isinstance(space, spaces.Box) and space.shape == (3,)):
        raise InputError(f"policy: {path} acts in {space}; allowed: a model whose action space "
                         "is a Box of shape (3,), the environment's (one 3-vector per agent)")


class TrainedPolicy:
    """The factory of a trained model at a fixed ``path`` (a shipped one), or, with none, at the
    ``path`` of a ``ppo:PATH`` name. Trained models act at the level they were trained at, so
    the scenario changes nothing."""

    def __init__(self, path: Path | None = None):
        self.path = path

    def __call__(self, slots: int, max_acceleration: float, scenario=None, path=None,
                 **options) -> PPOPolicy:
        return PPOPolicy(self.path if path is None else path)


for _name, _path in SHIPPED.items():
    register_policy(_name, TrainedPolicy(_path))
register_policy("ppo:PATH", TrainedPolicy())


def resolve_policy(name: str, slots: int, max_acceleration: float, scenario=None):
    """A policy by registered name (a baseline, a shipped model or ``ppo:PATH``); with a
    ``scenario``, built for it (``auv_formation_env.baselines.build_policy``)."""
    factory, options = policy_factory(name)
    return factory(slots, max_acceleration, scenario=scenario, **options)


__all__ = ["POLICIES", "SHIPPED", "PPOPolicy", "TrainedPolicy", "build_policy", "check_policy",
           "model_knowledge", "resolve_policy"]
