"""The channel on the ``numba`` backend: :class:`~.channel.Channel` with its tick and view done
by one compiled call each (:mod:`auv_formation_env.kernels.channel`); same state, same results,
bit for bit (tests/test_kernels_channel.py)."""

from __future__ import annotations

import numpy as np

from ..kernels import channel as kernel
from .channel import Channel, ChannelView, _read_only


class CompiledChannel(Channel):
    """See the module docstring."""

    _flags: tuple | None = None

    def configure(self, world, delay, loss, delay_key, loss_key):
        self._flags = None  # recomputed at the next step
        super().configure(world, delay, loss, delay_key, loss_key)

    def step(self, payload, receivers, senders, weights, distance=None, rows=None):
        if self._flags is None:
            self._flags = (bool(self._span.any()), bool(self._p_gb.any() or
                                                        self._loss_good.any()),
                           self.needs_distance)
        any_span, any_loss, needs_distance = self._flags
        w, cap = self.worlds, self.capacity
        if payload.shape != (w, self.n_nodes, self.payload_dim):
            raise ValueError(f"payload: got shape {payload.shape}; allowed: "
                             f"{(w, self.n_nodes, self.payload_dim)}")
        rows = np.ones(w, dtype=bool) if rows is None else np.ascontiguousarray(rows, dtype=bool)
        if distance is None:
            if needs_distance:
                raise ValueError("distance: this channel's delay models need link lengths; "
                                 "allowed: an array (worlds, links)")
            distance = np.zeros((w, cap))
        self.last_delays = np.empty((w, cap))  # a new array each tick, as the reference's
        self._loss_state = np.ascontiguousarray(self._loss_state)
        f = np.ascontiguousarray
        kernel.step(rows, f(payload, dtype=float), f(receivers), f(senders),
                    f(weights, dtype=float), f(distance, dtype=float), self.ticks, self.phase,
                    self.config.period_ticks, self.config.dt, self.max_tick, self._history,
                    self._weight_history, self._pending, self._held_tick, self._held_weight,
                    self._content, self._own, self._link_uniform, self._loss_state, self._fixed,
                    self._span, self._per_link, self._inv_speed, self._range, self._p_gb,
                    self._p_bg, self._loss_good, self._loss_bad, self._delay_keys,
                    self._loss_keys, self.sent, self.dropped, self.last_delays,
                    any_span, any_loss)
        return self.view()

    def view(self) -> ChannelView:
        shape = self._held_tick.shape
        weight, send_time, age = np.empty(shape), np.empty(shape), np.empty(shape)
        valid, now = np.empty(shape, dtype=bool), np.empty(self.worlds)
        kernel.view(self.ticks, self._held_tick, self._held_weight, self.config.dt, weight,
                    send_time, age, valid, now)
        return ChannelView(content=_read_only(self._content), own_at_send=_read_only(self._own),
                           weight=weight, send_time=send_time, age=age, valid=valid, now=now)
