"""auv-formation-env: formation control of AUV groups over slow, lossy, delayed acoustic links.

``auv_formation_env.parallel_env(scenario="paper-homogeneous", **overrides)`` is the PettingZoo
ParallelEnv; ``auv_formation_env.env(...)`` its AEC form. Layers (each imports only those
beneath it): ``dynamics`` (vehicle models, integrator), ``comms`` (graphs, delays, channel),
``task`` (scenarios, formations, observations, rewards, action scaling), ``core`` (the batched
core: fleet, physics, task, episode set-up), ``environment`` / ``vector``, ``visual`` (frames
and plots), ``learning`` (networks for SB3) and ``app`` (command line, evaluation,
reproduction); beneath them all, ``registry`` (the name -> factory tables through which every
component kind is registered), ``validation`` (the shared field checks) and ``util``.
``tests/test_layers.py`` holds that order.
Importing the package imports neither matplotlib nor pettingzoo until they are used.
"""

from typing import TYPE_CHECKING

__version__ = "0.1.0"

__all__ = ["PRESETS", "Scenario", "env", "get_scenario", "parallel_env"]

if TYPE_CHECKING:  # what the lazy __getattr__ below gives, for type checkers
    from . import analysis as analysis
    from . import app as app
    from . import core as core
    from . import environment as environment
    from . import learning as learning
    from . import vector as vector
    from . import visual as visual
    from .environment import env as env
    from .environment import parallel_env as parallel_env
    from .task.scenario import PRESETS as PRESETS
    from .task.scenario import Scenario as Scenario
    from .task.scenario import get_scenario as get_scenario


def __getattr__(name: str):
    import importlib

    if name in ("parallel_env", "env"):
        return getattr(importlib.import_module(f"{__name__}.environment"), name)
    if name in ("vector", "environment", "core", "app", "visual", "learning", "analysis"):
        return importlib.import_module(f"{__name__}.{name}")
    if name in ("Scenario", "get_scenario", "PRESETS"):
        from .task import scenario as _scenario

        return getattr(_scenario, name)
    raise AttributeError(f"module 'auv_formation_env' has no attribute {name!r}")
