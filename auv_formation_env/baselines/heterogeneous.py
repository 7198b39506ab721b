"""The paper's heterogeneous law (Chen et al. 2022, Eq. 35-36), computed from the observation.

Eq. 35-36 as printed, with the typo of PAPER-NOTES.md read as ``B phi_i(x_i(t - tau_im))``:

    e_i = sum_j a_ij (x_j - x_i) + g_i (x_0 - x_i)
    u_i = c K e_i - A phi(x_i(t)) - B phi(x_i(t - tau_i))

The paper leaves open what x_i is. Its Eq. 29 state is the velocity here (see
``auv_formation_env.dynamics.delayed_nonlinear``), but agreeing on velocity alone forms no
formation, so the error stacks positions (less the formation offsets) and velocities,
``e_i = (e_p, e_v)``, and ``K = [k_position I, k_velocity I]``. With ``c = 1``, ``k_position = 1``
and ``k_velocity = 2`` the coupling has Eq. 16's gains (gamma = 2), as §4.2 says the gains stay
the same. The pinning gain g_i is the weight of the leader's slot.

What arrives is delayed, so x_j is the held message x_j(t - tau_ij). ``form="eq35"`` sets it
against the agent's own current state (what Eq. 35 reads as when evaluated on what the agent
holds, the convention of Eq. 16 as printed); ``form="symmetric"`` against its own state at the
send time, which the observation also carries (the symmetric loop of the proof, Eq. 21-27).

The cancelling terms need ``phi``, ``A``, ``B`` and the state delays: the paper calls them known,
so they are constructor arguments (``resolve_policy`` takes them from the scenario,
``policies.model_knowledge``), and ``phi`` is the model's own nonlinearity. The paper writes one
bound tau_im, but the term it must cancel is vehicle i's own ``B phi(x_i(t - tau_i))``, so each
vehicle uses its own delay ``tau_i`` (``state_delay``: one number for every row, or one per agent;
rows of a batch are the agents in order, repeated per world, as the environment and the VecEnv
lay them out). With one common bound for all, the cancellation would leave
``B (phi(x_i(t - tau_i)) - phi(x_i(t - tau_im)))``. ``x_i(t - tau_i)`` is the agent's own
velocity ``tau_i`` ago, which the observation does not hold: the policy remembers its own
velocities, in the ``state`` that ``predict`` returns (an array ``(rows, lag + 1, 3)``, newest
first, ``lag`` the longest delay in control steps), filled with the current velocity at the first
call and wherever ``episode_start`` is set. A delay that is not a whole number of control steps
is read by linear interpolation between the two stored velocities around it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from auv_formation_env.dynamics.delayed_nonlinear import MAX_HISTORY, nonlinearity
from auv_formation_env.validation import InputError

from .policy import Policy, restart_rows


class PaperHeterogeneous(Policy):
    """Eq. 35-36 with pinning to the leader; see the module docstring."""

    name = "paper-heterogeneous"

    def __init__(self, slots: int, max_acceleration: float = 2.0, c: float = 1.0,
                 k_position: float = 1.0, k_velocity: float = 2.0, gain: float = 0.0,
                 delayed_gain: float = 0.0, state_delay: float | Sequence[float] = 0.0,
                 dt: float = 0.05, form: str = "eq35"):
        super().__init__(slots, max_acceleration)
        for label, value in (("c", c), ("k_position", k_position), ("k_velocity", k_velocity),
                             ("dt", dt)):
            if not (np.isfinite(value) and value > 0):
                raise InputError(f"{label}: got {value!r}; allowed: a finite number > 0")
        for label, value in (("gain", gain), ("delayed_gain", delayed_gain)):
            if not np.isfinite(value):
                raise InputError(f"{label}: got {value!r}; allowed: a finite number (m/s^2)")
        delays = np.atleast_1d(np.asarray(state_delay, dtype=float))
        if delays.ndim != 1 or len(delays) == 0 or not np.all(np.isfinite(delays) &
                                                               (delays >= 0)):
            raise InputError(f"state_delay: got {state_delay!r}; allowed: a finite number >= 0 "
                             "(s), or one per agent")
        if form not in ("eq35", "symmetric"):
            raise InputError(f"form: got {form!r}; allowed: eq35, symmetric")
        self.c, self.k_position, self.k_velocity = c, k_position, k_velocity
        self.gain, self.delayed_gain = gain, delayed_gain
        #: Each agent's own state delay in control steps (fractional where tau_i / dt is).
        self.lags = delays / dt
        if not np.all(self.lags <= MAX_HISTORY):  # the memory holds one velocity per step
            raise InputError(f"state_delay: got {state_delay!r} s, {self.lags.max():.3g} steps "
                             f"of {dt:g} s; allowed: at most {MAX_HISTORY:.0e} control steps")
        whole = np.abs(self.lags - np.rint(self.lags)) < 1e-9
        self.lags[whole] = np.rint(self.lags[whole])
        self.lag = int(np.ceil(self.lags.max()))
        self.form = form

    def row_lags(self, rows: int) -> np.ndarray:
        """The delay (control steps) of each of ``rows`` observations: agents in order,
        repeated per world."""
        if rows % len(self.lags):
            raise InputError(f"observation: got {rows} rows; allowed: a multiple of the "
                             f"{len(self.lags)} agents whose state delays the law was given, "
                             "in agent order")
        return np.tile(self.lags, rows // len(self.lags))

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
            raise InputError(f"state: got shape {state.shape}; allowed: {fresh.shape} (as "
                             "returned by the previous predict on the same agents), or None")
        history = np.concatenate((own_velocity[:, None], state[:, :-1]), axis=1)
        restart = restart_rows(episode_start, len(own_velocity))
        history[restart] = fresh[restart]
        return history

    def delayed_velocity(self, history: np.ndarray) -> np.ndarray:
        """x_i(t - tau_i) of every row from the history (newest first)."""
        lags = self.row_lags(len(history))
        below = np.floor(lags).astype(int)
        above = np.minimum(below + 1, self.lag)
        frac = (lags - below)[:, None]
        rows = np.arange(len(history))
        return (1 - frac) * history[rows, below] + frac * history[rows, above]

    def act_with_state(self, fields, state, episode_start):
        history = self.remember(fields["own_velocity"], state, episode_start)
        e_position, e_velocity = self.local_error(fields)
        u = (self.c * (self.k_position * e_position + self.k_velocity * e_velocity)
             - self.gain * nonlinearity(history[:, 0])
             - self.delayed_gain * nonlinearity(self.delayed_velocity(history)))
        return self.acceleration_to_action(u), history

    def act(self, fields):
        return self.act_with_state(fields, None, None)[0]


def model_knowledge(scenario) -> dict:
    """What the paper's heterogeneous law is told off-line about the vehicles: Eq. 36's A and B,
    each agent's own state delay tau_i (in agent order: the followers, after a leader agent,
    which has follower 0's, as the fleet gives it), and the control period its memory runs at.
    Vehicles other than the Eq. 29 model have no such terms, so A = B = 0 there and the law is
    pure consensus."""
    if scenario.model != "delayed_nonlinear":
        return {"gain": 0.0, "delayed_gain": 0.0, "state_delay": 0.0, "dt": scenario.dt}
    delays = tuple(float(v) for v in scenario.per_follower("state_delay"))
    if scenario.leader == "agent":
        delays = delays[:1] + delays
    return {"gain": scenario.vehicle.nonlinear_gain,
            "delayed_gain": scenario.vehicle.delayed_nonlinear_gain,
            "state_delay": delays, "dt": scenario.dt}
