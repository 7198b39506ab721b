"""Types of :mod:`auv_formation_env.envs`, whose modules are built at import time (one per
preset and version): each is a :class:`VersionedEnvModule`. ``tests/test_typing.py`` checks that
this stub names every module ``ENVIRONMENTS`` holds."""

from typing import Any, Protocol

from ..environment import AUVFormationEnv
from ..vector import AUVFormationVecEnv

class VersionedEnvModule(Protocol):
    """One preset at one version: PettingZoo's constructors, and the SB3 VecEnv."""

    PRESET: str
    VERSION: int
    def parallel_env(self, **kwargs: Any) -> AUVFormationEnv: ...
    def raw_env(self, **kwargs: Any) -> AUVFormationEnv: ...
    def env(self, **kwargs: Any) -> Any: ...
    def vec_env(self, n_envs: int = 8, seed: int | None = None,
                **kwargs: Any) -> AUVFormationVecEnv: ...

VERSION: int
ENVIRONMENTS: dict[str, tuple[str, int]]

paper_homogeneous_v1: VersionedEnvModule
paper_heterogeneous_v1: VersionedEnvModule
heterogeneous_kinematic_v1: VersionedEnvModule
paper_double_integrator_v1: VersionedEnvModule
paper_random_delay_v1: VersionedEnvModule
random_topology_v1: VersionedEnvModule
switching_topology_v1: VersionedEnvModule
paper_remus_v1: VersionedEnvModule
remus_hybrid_v1: VersionedEnvModule
paper_homogeneous_v2: VersionedEnvModule
paper_heterogeneous_v2: VersionedEnvModule
heterogeneous_kinematic_v2: VersionedEnvModule
paper_double_integrator_v2: VersionedEnvModule
paper_random_delay_v2: VersionedEnvModule
random_topology_v2: VersionedEnvModule
switching_topology_v2: VersionedEnvModule
paper_remus_v2: VersionedEnvModule
remus_hybrid_v2: VersionedEnvModule

__all__ = [
    "ENVIRONMENTS",
    "VERSION",
    "heterogeneous_kinematic_v1",
    "heterogeneous_kinematic_v2",
    "paper_double_integrator_v1",
    "paper_double_integrator_v2",
    "paper_heterogeneous_v1",
    "paper_heterogeneous_v2",
    "paper_homogeneous_v1",
    "paper_homogeneous_v2",
    "paper_random_delay_v1",
    "paper_random_delay_v2",
    "paper_remus_v1",
    "paper_remus_v2",
    "random_topology_v1",
    "random_topology_v2",
    "remus_hybrid_v1",
    "remus_hybrid_v2",
    "switching_topology_v1",
    "switching_topology_v2",
]
