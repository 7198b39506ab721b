"""BenchMARL over the native TorchRL env: :class:`AUVFormationTask` (the tasks, one per preset)
and :class:`AUVFormationTaskClass` (what BenchMARL's ``Experiment`` runs).

Optional: needs BenchMARL (``pip install benchmarl``; it pins its own torchrl, so it may want an
environment of its own). Use it as any BenchMARL task::

    from benchmarl.algorithms import MappoConfig
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models import MlpConfig
    from auv_formation_env.torchrl.benchmarl import AUVFormationTask

    task = AUVFormationTask.PAPER_HOMOGENEOUS.get_task()  # or get_task(config={...})
    Experiment(task=task, algorithm_config=MappoConfig.get_from_yaml(),
               model_config=MlpConfig.get_from_yaml(), seed=0,
               config=ExperimentConfig.get_from_yaml()).run()

A task's config (:data:`DEFAULT_CONFIG`): ``scenario`` (a preset name; by default the member's
name, ``PAPER_HOMOGENEOUS`` -> ``paper-homogeneous``), ``overrides`` (scenario fields) and
``state`` (give the centralised critic the global state). BenchMARL's ``seed`` reaches the env
as its ``seed``: world w of a collector's batch plays the ParallelEnv's episode seed + w. The
observations are float32 already, so no ``DoubleToFloat`` transform is needed.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from typing import Any

from ..extras import missing_extra
from ..validation import InputError

try:
    from benchmarl.environments.common import Task, TaskClass
except ImportError as error:  # pragma: no cover - exercised where BenchMARL is absent
    raise ImportError(missing_extra("auv_formation_env.torchrl.benchmarl", "torchrl") +
                      " and pip install benchmarl") from error

from tensordict import TensorDictBase
from torchrl.data import Composite
from torchrl.envs import EnvBase

from .env import GROUP, make_env

#: A task's config keys and their defaults (``scenario`` None: from the member's name).
DEFAULT_CONFIG: dict[str, Any] = {"scenario": None, "overrides": {}, "state": False}


class AUVFormationTaskClass(TaskClass):
    """One AUV formation task for BenchMARL (see the module docstring)."""

    def __init__(self, name: str, config: dict[str, Any]):
        unknown = sorted(set(config) - set(DEFAULT_CONFIG))
        if unknown:
            raise InputError(f"config: unknown key{'s' if len(unknown) > 1 else ''} "
                             f"{', '.join(map(repr, unknown))}; allowed: "
                             f"{', '.join(DEFAULT_CONFIG)}")
        super().__init__(name=name, config={**DEFAULT_CONFIG, **config})

    @property
    def scenario(self) -> str:
        return self.config["scenario"] or self.name.lower().replace("_", "-")

    def get_env_fun(self, num_envs: int, continuous_actions: bool, seed: int | None,
                    device) -> Callable[[], EnvBase]:
        if not continuous_actions:
            raise InputError("continuous_actions: got False; allowed: True (the vehicles take "
                             "continuous commands)")
        scenario, state = self.scenario, self.config["state"]
        overrides = copy.deepcopy(self.config["overrides"])
        return lambda: make_env(scenario, num_envs, seed=seed, state=state, device=device,
                                **overrides)

    def supports_continuous_actions(self) -> bool:
        return True

    def supports_discrete_actions(self) -> bool:
        return False

    def has_render(self, env: EnvBase) -> bool:
        return False

    def max_steps(self, env: EnvBase) -> int:
        return int(env.scenario.max_steps)

    def group_map(self, env: EnvBase) -> dict[str, list[str]]:
        return env.group_map

    def _unbatched(self, env: EnvBase, *keys) -> Composite:
        spec = env.full_observation_spec_unbatched
        group = Composite({k: spec[GROUP, k].clone() for k in keys},
                          shape=spec[GROUP].shape, device=spec.device)
        return Composite({GROUP: group}, device=spec.device)

    def observation_spec(self, env: EnvBase) -> Composite:
        return self._unbatched(env, "observation")

    def info_spec(self, env: EnvBase) -> Composite | None:
        return self._unbatched(env, "info")

    def state_spec(self, env: EnvBase) -> Composite | None:
        if not self.config["state"]:
            return None
        spec = env.full_observation_spec_unbatched
        return Composite({"state": spec["state"].clone()}, device=spec.device)

    def action_spec(self, env: EnvBase) -> Composite:
        return env.full_action_spec_unbatched

    def action_mask_spec(self, env: EnvBase) -> Composite | None:
        return None

    @staticmethod
    def env_name() -> str:
        return "auv_formation"

    @staticmethod
    def log_info(batch: TensorDictBase) -> dict[str, float]:
        """The mean formation error (m) over the batch's steps, and at its episode ends."""
        error = batch.get(("next", GROUP, "info", "formation_error"))
        done = batch.get(("next", "done")).squeeze(-1)
        out = {"formation_error": float(error.mean())}
        if done.any():
            out["formation_error_at_end"] = float(error[done].mean())
        return out


class AUVFormationTask(Task):
    """The presets as BenchMARL tasks; ``get_task()`` uses :data:`DEFAULT_CONFIG`."""

    PAPER_HOMOGENEOUS = None
    PAPER_RANDOM_DELAY = None
    PAPER_REMUS = None

    @staticmethod
    def associated_class():
        return AUVFormationTaskClass

    def get_task(self, config: dict[str, Any] | None = None) -> TaskClass:
        return self.associated_class()(name=self.name, config=dict(config or {}))

    def get_from_yaml(self, path: str | None = None) -> TaskClass:
        """The task with the config of a YAML file (BenchMARL's form), or the defaults."""
        if path is None:
            return self.get_task()
        import yaml

        with open(path, encoding="utf-8") as handle:
            return self.get_task(yaml.safe_load(handle) or {})
