"""The paper's heterogeneous law (Chen et al. 2022, Eq. 35-36), computed from the observation.

Eq. 35-36 as printed, with the typo of PAPER-NOTES.md read as ``B phi_i(x_i(t - tau_im))``:

    e_i = sum_j a_ij (x_j - x_i) + g_i (x_0 - x_i)
    u_i = c K e_i - A phi(x_i(t)) - B phi(x_i(t - tau_im))

The paper leaves open what x_i is. Its Eq. 29 state is the velocity here (see
``auv_formation_env.dynamics.delayed_nonlinear``), but agreeing on velocity alone forms no
formation, so the error stacks positions (less the formation offsets) and velocities,
``e_i = (e_p, e_v)``, and ``K = [k_position I, k_velocity I]``. With ``c = 1``, ``k_position = 1``
and ``k_velocity = 2`` the coupling has Eq. 16's gains (gamma = 2), as §4.2 says the gains stay
the same. The pinning gain g_i is the weight of the leader's slot.

What arrives is delayed, so x_j is the held message x_j(t - tau_ij). ``form="eq35"`` sets it
against the agent's own current state (what Eq. 35 reads as when evaluated on what the agent
holds, the convention of Eq. 16 as printed); ``form="symmetric"`` against its own state at the
send time, which the observation also carries.

The cancelling terms need ``phi``, ``A``, ``B`` and the delay bound ``tau_im``: the paper calls
them known, so they are constructor arguments (``resolve_policy`` takes them from the scenario),
and ``phi`` is the model's own nonlinearity. ``x_i(t - tau_im)`` is the agent's own velocity
``tau_im`` ago, which the observation does not hold: the policy remembers its own velocities,
in the ``state`` that ``predict`` returns (an array ``(n, lag + 1, 3)``, newest first), filled with
the current velocity at the first call and wherever ``episode_start`` is set.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from auv_formation_env.dynamics.delayed_nonlinear import nonlinearity

from .policy import Policy, restart_rows


class PaperHeterogeneous(Policy):
    """Eq. 35-36 with pinning to the leader; see the module docstring."""

    name = "paper-heterogeneous"

    def __init__(self, slots: int, max_acceleration: float = 2.0, c: float = 1.0,
                 k_position: float = 1.0, k_velocity: float = 2.0, gain: float = 0.0,
                 delayed_gain: float = 0.0, delay_bound: float = 0.0, dt: float = 0.05,
                 form: str = "eq35"):
        super().__init__(slots, max_acceleration)
        for label, value in (("c", c), ("k_position", k_position), ("k_velocity", k_velocity),
                             ("dt", dt)):
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{label}: got {value!r}; allowed: a finite number > 0")
        for label, value in (("gain", gain), ("delayed_gain", delayed_gain)):
            if not np.isfinite(value):
                raise ValueError(f"{label}: got {value!r}; allowed: a finite number (m/s^2)")
        if not (np.isfinite(delay_bound) and delay_bound >= 0):
            raise ValueError(f"delay_bound: got {delay_bound!r}; allowed: a finite number >= 0 "
                             "(s)")
        if form not in ("eq35", "symmetric"):
            raise ValueError(f"form: got {form!r}; allowed: eq35, symmetric")
        self.c, self.k_position, self.k_velocity = c, k_position, k_velocity
        self.gain, self.delayed_gain = gain, delayed_gain
        self.lag = round(delay_bound / dt)
        self.form = form

    def local_error(self, fields: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """Eq. 35 on what arrived: position and velocity parts, each ``(n, 3)``."""
        a = (fields["weight"] * fields["valid"])[..., None]  # a_ij, and g_i on the leader slot
        position = fields["relative_position"] - fields["offset"] + fields["own_offset"][:, None]
        velocity = fields["velocity"] - fields["own_velocity"][:, None]
        if self.form == "symmetric":
            position = position - fields["own_relative_position_at_send"]
            velocity = fields["velocity"] - fields["own_velocity_at_send"]
        return np.sum(a * position, axis=1), np.sum(a * velocity, axis=1)

    def remember(self, own_velocity: np.ndarray, state: Any, episode_start: Any) -> np.ndarray:
        """Push the current velocity onto the history; fresh rows start full of it."""
        fresh = np.broadcast_to(own_velocity[:, None], (len(own_velocity), self.lag + 1, 3))
        if state is None:
            return fresh.copy()
        state = np.asarray(state, dtype=float)
        if state.shape != fresh.shape:
            raise ValueError(f"state: got shape {state.shape}; allowed: {fresh.shape} (as "
                             "returned by the previous predict on the same agents), or None")
        history = np.concatenate((own_velocity[:, None], state[:, :-1]), axis=1)
        restart = restart_rows(episode_start, len(own_velocity))
        history[restart] = fresh[restart]
        return history

    def act_with_state(self, fields, state, episode_start):
        history = self.remember(fields["own_velocity"], state, episode_start)
        e_position, e_velocity = self.local_error(fields)
        u = (self.c * (self.k_position * e_position + self.k_velocity * e_velocity)
             - self.gain * nonlinearity(history[:, 0])
             - self.delayed_gain * nonlinearity(history[:, self.lag]))
        return self.acceleration_to_action(u), history

    def act(self, fields):
        return self.act_with_state(fields, None, None)[0]
