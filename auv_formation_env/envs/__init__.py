"""Versioned environment modules, one per preset and version, the way PettingZoo's MPE names
``simple_spread_v3``: ``from auv_formation_env.envs import paper_homogeneous_v2`` gives a module
with ``parallel_env(**kwargs)``, ``env(**kwargs)`` (the AEC form), ``raw_env`` and
``vec_env(n_envs, seed=None, **kwargs)`` (the SB3 VecEnv).

The version is the environment's: it changes when observations, actions, rewards or dynamics of the
presets change meaning (:mod:`auv_formation_env.task.versions` says what each changes). v1: the
presets as written (independent worlds, message-carried link weights, slots empty until a message
arrives, per-step level rewards); v2: v1 with the learnable reward (a potential-based
formation-progress term and an action-rate penalty), the one to train with. The unversioned
``auv_formation_env.parallel_env(preset)`` is the preset as written, v1. ``ENVIRONMENTS`` maps
each module name to ``(preset, version)``.
"""

from __future__ import annotations

import sys
import types

from ..task.scenario import PRESETS
from ..task.versions import LATEST, VERSIONS, versioned

#: The newest version.
VERSION = LATEST


def _module_name(preset: str, version: int) -> str:
    return f"{preset.replace('-', '_')}_v{version}"


def _make(preset: str, version: int) -> types.ModuleType:
    from .. import environment

    name = _module_name(preset, version)
    module = types.ModuleType(f"{__name__}.{name}",
                              f"The {preset!r} preset as a PettingZoo environment (v{version}).")

    def parallel_env(**kwargs):
        made = environment.AUVFormationEnv(preset, **versioned(version, kwargs))
        made.metadata = {**made.metadata,
                         "name": environment.env_name(made.scenario, version)}
        return made

    def env(**kwargs):
        return environment.parallel_to_aec(parallel_env(**kwargs))

    def vec_env(n_envs: int = 8, seed: int | None = None, **kwargs):
        from ..vector import make_vec_env

        return make_vec_env(preset, n_envs=n_envs, seed=seed, **versioned(version, kwargs))

    module.parallel_env, module.env, module.raw_env = parallel_env, env, parallel_env
    module.vec_env = vec_env
    module.PRESET, module.VERSION = preset, version
    return module


ENVIRONMENTS = {_module_name(p, v): (p, v) for v in VERSIONS for p in PRESETS}
for _name, (_preset, _version) in ENVIRONMENTS.items():
    _mod = _make(_preset, _version)
    globals()[_name] = _mod
    sys.modules[_mod.__name__] = _mod

__all__ = ["ENVIRONMENTS", "VERSION", *ENVIRONMENTS]
