"""The channel on the ``numba`` backend: :class:`~.channel.Channel` with its tick and view done
by one compiled call each (:mod:`auv_formation_env.kernels.channel_tick`); same state, same results,
bit for bit (tests/kernels/test_kernels_channel.py).

The view's arrays are buffers made once per link capacity and the :class:`ChannelView` over them
is one object (a view is valid until the next step, so nothing keeps an old one), which spares
the per-step path every allocation but the tick's delays.
"""

from __future__ import annotations

import numpy as np

from ..comms.channel import Channel, ChannelView, _read_only
from ..kernels import channel_tick as kernel


class CompiledChannel(Channel):
    """See the module docstring."""

    _flags: tuple | None = None
    _view: ChannelView | None = None
    _packed: tuple | None = None  # (ChannelState, ChannelModels) over the arrays

    def __setstate__(self, state: dict) -> None:
        """Loaded (pickle, deepcopy): the view's read-only views of the history came back as
        copies, so the next view is made again."""
        self.__dict__.update(state)
        self._view = None
        self._packed = None

    def _links_allocated(self, capacity):
        super()._links_allocated(capacity)
        self._view = None  # the per-link arrays were replaced
        self._packed = None
        self._all = np.ones(self.worlds, dtype=bool)
        self._no_distance = np.zeros((self.worlds, capacity))

    def configure(self, world, delay, loss, delay_key, loss_key):
        self._flags = None  # recomputed at the next step
        super().configure(world, delay, loss, delay_key, loss_key)

    def step(self, payload, receivers, senders, weights, distance=None, rows=None):
        w = self.worlds
        if payload.shape != (w, self.n_nodes, self.payload_dim):
            raise ValueError(f"payload: got shape {payload.shape}; allowed: "
                             f"{(w, self.n_nodes, self.payload_dim)}")
        f = np.ascontiguousarray
        return self.advance(f(payload, dtype=float), f(receivers), f(senders),
                            f(weights, dtype=float),
                            None if distance is None else f(distance, dtype=float),
                            None if rows is None else f(rows, dtype=bool))

    def advance(self, payload, receivers, senders, weights, distance=None, rows=None):
        """:meth:`step` for callers whose arrays are already contiguous floats (and ints) of
        the right shapes: the physics' own buffers."""
        if self._flags is None:
            self._flags = (bool(self._span.any()), bool(self._p_gb.any() or
                                                        self._loss_good.any()),
                           self.needs_distance)
            self._loss_state = np.ascontiguousarray(self._loss_state)
            self._packed = None
        any_span, any_loss, needs_distance = self._flags
        if distance is None:
            if needs_distance:
                raise ValueError("distance: this channel's delay models need link lengths; "
                                 "allowed: an array (worlds, links)")
            distance = self._no_distance
        if self._packed is None:
            self._packed = self._pack()
        state, models = self._packed
        self.last_delays = np.empty((self.worlds, self.capacity))  # new each tick, as the
        kernel.step(self._all if rows is None else rows, payload, receivers,  # reference's
                    senders, weights, distance, self.phase, self.config.period_ticks,
                    self.config.dt, self.max_tick, self.last_delays, any_span, any_loss,
                    *state, *models)
        return self.view()

    def _pack(self) -> tuple:
        """The kernel's state and models tuples over this channel's arrays (made again only
        when an array is replaced: a growth, a load)."""
        state = kernel.ChannelState(
            self.ticks, self._history, self._weight_history, self._pending, self._held_tick,
            self._held_weight, self._content, self._own, self._link_uniform, self._loss_state,
            self.sent, self.dropped)
        models = kernel.ChannelModels(
            self._fixed, self._span, self._per_link, self._inv_speed, self._range, self._p_gb,
            self._p_bg, self._loss_good, self._loss_bad, self._delay_keys, self._loss_keys)
        return state, models

    def view(self) -> ChannelView:
        v = self._view
        if v is None:
            shape = self._held_tick.shape
            v = self._view = ChannelView(
                content=_read_only(self._content), own_at_send=_read_only(self._own),
                weight=np.empty(shape), age=np.empty(shape), valid=np.empty(shape, dtype=bool))
        kernel.view(self.ticks, self._held_tick, self._held_weight, self.config.dt, v.weight,
                    v.age, v.valid)
        return v
