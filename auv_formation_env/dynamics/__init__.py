"""Vehicle models and the integrator: pure, batched numpy over ``(batch, agents, state)``.

Models: :mod:`.double_integrator` (the paper's Eq. 15), :mod:`.kinematic` (Eq. 11-14) and
:mod:`.fossen6dof` (Eq. 4 and 8-10 with the REMUS 100 of Fossen 2021, §8.4.2). One integrator,
:func:`.integrate.rk4_step`. Autopilots for the 6-DoF model in :mod:`.autopilot`.
"""

from .integrate import rk4_step

__all__ = ["rk4_step"]
