"""The paper's consensus law (Chen et al. 2022, Eq. 16-17), its symmetric form (the loop of the
proof, Eq. 21-27), and a delay-compensating predictor, computed from the observation alone.

Eq. 16 as printed, per axis (x, y with gain gamma; z with gamma_z):

    u_i = f'(t) - gamma (v_i(t - tau) - f(t - tau))
          - sum_j a_ij [(x_i(t) - x_j(t - tau_ij)) - (delta_i - delta_j)]
          - sum_j a_ij gamma (v_i(t - tau_ij) - v_j(t - tau_ij))

From the observation: ``x_i(t) - x_j(t - tau_ij) = -relative_position``, v_j(t - tau_ij) is the
slot's ``velocity``, v_i(t - tau_ij) its ``own_velocity_at_send``, f(t - tau_ij) its
``reference_velocity_at_send``, delta_j its ``offset`` and a_ij its ``weight``. The paper leaves the
delay of the second term (outside the sum) unstated; this takes the mean of
``own_velocity_at_send - reference_velocity_at_send`` over the valid slots (all equal under the
paper's common delay), or ``own_velocity - f(t)`` before anything has arrived. Slots not yet valid
contribute nothing.

``form="symmetric"`` uses the agent's own position at the send time, x_i(t - tau_ij), in the
position term: the closed loop that the paper's proof analyses (Eq. 21-27; Eq. 20, the law per
agent, still has the agent's current position, as Eq. 16 does).

The predictor extrapolates each held neighbour forward by its age at its held velocity (and the
agent's own delayed state likewise), using the time stamps as the paper's §2.3 suggests, then
applies the law with zero delay.
"""

from __future__ import annotations

import numpy as np

from auv_formation_env.validation import InputError

from .policy import Policy


class PaperConsensus(Policy):
    """Eq. 16-17 (``form="eq16"``) or the symmetric closed loop (``form="symmetric"``)."""

    name = "paper-consensus"

    def __init__(self, slots: int, max_acceleration: float = 2.0, gamma: float = 2.0,
                 gamma_z: float = 1.0, form: str = "eq16"):
        super().__init__(slots, max_acceleration)
        for label, value in (("gamma", gamma), ("gamma_z", gamma_z)):
            if not (np.isfinite(value) and value > 0):
                raise InputError(f"{label}: got {value!r}; allowed: a finite gain > 0")
        if form not in ("eq16", "symmetric"):
            raise InputError(f"form: got {form!r}; allowed: eq16, symmetric")
        self.gains = np.array([gamma, gamma, gamma_z])
        self.form = form

    def acceleration(self, fields: dict[str, np.ndarray]) -> np.ndarray:
        """The law's acceleration (m/s^2), ``(n, 3)``, before action scaling."""
        g = self.gains
        valid = fields["valid"][..., None]  # (n, K, 1)
        a = fields["weight"][..., None] * valid
        own_then = fields["own_velocity_at_send"]
        position_gap = -fields["relative_position"]  # x_i(t) - x_j(t - tau)
        if self.form == "symmetric":
            position_gap = fields["own_relative_position_at_send"] - fields["relative_position"]
        offset_gap = fields["own_offset"][:, None, :] - fields["offset"]
        coupling = np.sum(a * ((position_gap - offset_gap) + g * (own_then - fields["velocity"])),
                          axis=1)
        count = valid.sum(axis=1)
        delayed_error = np.sum(valid * (own_then - fields["reference_velocity_at_send"]), axis=1)
        current_error = fields["own_velocity"] - fields["reference_velocity"]
        velocity_error = np.where(count > 0, delayed_error / np.maximum(count, 1), current_error)
        return fields["reference_acceleration"] - g * velocity_error - coupling

    def act(self, fields):
        return self.acceleration_to_action(self.acceleration(fields))


class Predictor(PaperConsensus):
    """Delay compensation: every held state is extrapolated to now by its age, then the law runs
    as if the delay were zero."""

    name = "predictor"

    def acceleration(self, fields):
        age = fields["age"][..., None]
        predicted = dict(fields)
        predicted["relative_position"] = fields["relative_position"] + fields["velocity"] * age
        predicted["own_relative_position_at_send"] = np.zeros_like(fields["relative_position"])
        predicted["own_velocity_at_send"] = np.broadcast_to(
            fields["own_velocity"][:, None, :], fields["velocity"].shape)
        predicted["reference_velocity_at_send"] = np.broadcast_to(
            fields["reference_velocity"][:, None, :], fields["velocity"].shape)
        return super().acceleration(predicted)


class LeaderFollower(Policy):
    """Classic leader-follower: PD on the offset to the held (delayed) leader message, plus the
    reference acceleration: u = f' - kp (x_i - x_0(t - tau) - delta_i) - kd (v_i - v_0(t - tau)).
    Agents that do not hear the leader hold their velocity on the reference."""

    name = "leader-follower"

    def __init__(self, slots: int, max_acceleration: float = 2.0, kp: float = 1.0,
                 kd: float = 2.0):
        super().__init__(slots, max_acceleration)
        self.kp, self.kd = kp, kd

    def act(self, fields):
        leader = (fields["is_leader"] * fields["valid"])[..., None]  # (n, K, 1)
        heard = leader.sum(axis=1) > 0
        gap = -np.sum(leader * fields["relative_position"], axis=1) - fields["own_offset"]
        velocity_gap = fields["own_velocity"] - np.sum(leader * fields["velocity"], axis=1)
        fallback = fields["own_velocity"] - fields["reference_velocity"]
        u = fields["reference_acceleration"] - np.where(
            heard, self.kp * gap + self.kd * velocity_gap, self.kd * fallback)
        return self.acceleration_to_action(u)
