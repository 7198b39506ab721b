"""A reward term, added as a user adds one: the squared distance to the slot.

A term is one class and one ``register_term`` line. Its weight is an entry of the scenario's
``rewards.extra`` table (weight 0 where it is not named), and the infos carry it as
``reward_squared_formation_error``. It has no compiled form, so on the numba backend its numpy
form runs after the compiled terms, in registration order (the totals agree to the bit); the
agreement tests run it on both backends (``tests/kernels/test_agreement_over_registries.py``
loads every file of this folder).
"""

from auv_formation_env.task.terms import RewardTerm, register_term


@register_term
class SquaredFormationError(RewardTerm):
    """``-w e^2``, e the distance to the slot (m): a quadratic level, gentle near the slot."""

    name = "squared_formation_error"

    def __call__(self, step, memory):
        error = step.metrics.formation_error
        return -self.weight * error * error
