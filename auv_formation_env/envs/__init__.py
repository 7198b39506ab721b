"""Versioned environment modules, one per preset, the way PettingZoo's MPE names
``simple_spread_v3``: ``from auv_formation_env.envs import paper_homogeneous_v1`` gives a module
with ``parallel_env(**kwargs)``, ``env(**kwargs)`` (the AEC form) and ``raw_env``.

The version is the environment's: it changes when observations, actions, rewards or dynamics of the
presets change meaning (v1: independent worlds, message-carried link weights, slots empty until a
message arrives). ``ENVIRONMENTS`` maps each module name to its preset.
"""

from __future__ import annotations

import sys
import types

from ..task.scenario import PRESETS

VERSION = 1


def _module_name(preset: str) -> str:
    return f"{preset.replace('-', '_')}_v{VERSION}"


def _make(preset: str) -> types.ModuleType:
    from .. import environment

    name = _module_name(preset)
    module = types.ModuleType(f"{__name__}.{name}",
                              f"The {preset!r} preset as a PettingZoo environment (v{VERSION}).")

    def parallel_env(**kwargs):
        return environment.AUVFormationEnv(preset, **kwargs)

    def env(**kwargs):
        return environment.parallel_to_aec(environment.AUVFormationEnv(preset, **kwargs))

    module.parallel_env, module.env, module.raw_env = parallel_env, env, parallel_env
    module.PRESET = preset
    return module


ENVIRONMENTS = {_module_name(p): p for p in PRESETS}
for _name, _preset in ENVIRONMENTS.items():
    _mod = _make(_preset)
    globals()[_name] = _mod
    sys.modules[_mod.__name__] = _mod

__all__ = ["ENVIRONMENTS", "VERSION", *ENVIRONMENTS]
