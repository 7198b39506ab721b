"""TorchRL over the batched core: :func:`make_env` gives a native ``torchrl.envs.EnvBase`` whose
batch is the worlds and whose one agent group is the vehicles (see :mod:`.env`).

Optional: needs the ``torchrl`` extra (``torchrl`` and ``tensordict``); without it, importing
this package raises an ``ImportError`` that says what to install.
"""

from __future__ import annotations

from ..extras import missing_extra

try:
    import tensordict  # noqa: F401
    import torchrl  # noqa: F401
except ImportError as error:  # pragma: no cover - exercised where torchrl is absent
    raise ImportError(missing_extra("auv_formation_env.torchrl", "torchrl")) from error

from .env import GROUP, AUVFormationTorchEnv, info_names, make_env

__all__ = ["GROUP", "AUVFormationTorchEnv", "info_names", "make_env"]
