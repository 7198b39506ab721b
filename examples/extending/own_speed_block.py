"""An observation block, added as a user adds one: the agent's own speed and climb rate.

A block is one class and one ``register_block`` line; a scenario appends it after the
neighbour slots with ``observation_blocks = ["own_speed"]``, and ``env.layout.decode(obs)``
names it. A block gives only what the vehicle knows of itself (here its own velocity): the
neighbours reach an agent through the channel's slots alone. It has no compiled form, so on the
numba backend its numpy form runs after the compiled own block and slots; the agreement tests
run it on both backends (``tests/kernels/test_agreement_over_registries.py`` loads every file
of this folder).
"""

import numpy as np

from auv_formation_env.task.observation_blocks import ObservationBlock, register_block


@register_block
class OwnSpeed(ObservationBlock):
    """Horizontal speed |v_xy| (m/s) and climb rate -v_down (m/s), per agent."""

    name = "own_speed"
    size = 2

    def __call__(self, snapshot):
        velocity = snapshot.agent_velocity  # (worlds, agents, 3), NED
        return np.stack((np.hypot(velocity[..., 0], velocity[..., 1]), -velocity[..., 2]),
                        axis=-1)
