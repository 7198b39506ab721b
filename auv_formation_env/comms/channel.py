"""The timestamped channel: what each vehicle actually knows of its neighbours, and how old it is.

Each world of a batch has its own clock, t_k = k dt with k its own tick. On each of its send ticks
a vehicle broadcasts a snapshot of its payload (its state), stamped with the send time (the
paper's GPS clock, §2.3). Each directed link draws the message's delay and whether it is lost. A
receiver holds, per link, the newest message delivered so far: its content (the sender's payload at
the send time), the link's weight at the send time (what the message says of the link; never the
link's weight now), its age (now minus the send time) and a validity flag (False until something
arrives). It also gets its *own* payload at that send time, since the paper's Eq. 16 uses
v_i(t - tau_ij).

**Rounding rule.** A message sent at tick s with delay d becomes visible at tick
``s + ceil(d / dt - 1e-9)``: the first tick at or after s dt + d (the 1e-9 tolerance keeps a
delay of exactly m dt from slipping to tick m + 1 through floating-point error). So it is
invisible at every t < s dt + d and visible from the first grid time >= s dt + d. Zero delay means
visible at the send tick itself. A message due after the episode's last tick is never delivered,
however long its delay: tick counts past :data:`TICK_CAP` are held at it before the integer
conversion (which would otherwise wrap a delay of 1e300 s round to "at once"), and a delay that
is not a number never arrives. Configurations are refused (:func:`check_ticks`) where a delay or
a period spans more than :data:`MAX_TICKS` ticks.

**Order within a tick.** Record every vehicle's payload and every link's weight in the history;
senders send (delays and drops drawn); everything due now is delivered; the view is returned. A
delivered message older than (or as old as) the one already held on its link is discarded, so an
out-of-order arrival never replaces newer information.

**Worlds are independent.** Each world has its own links (padded to the batch's capacity, see
:mod:`.links`), its own delay and loss models (as :class:`~.delay.DelayForm` and
:class:`~.delay.LossForm` parameters), its own keys for the counter-based draws (:mod:`.random`)
and its own tick; :meth:`Channel.step` advances the worlds of a mask, so one world can restart
while the others go on.

**Memory** is bounded by the largest delay the batch allows and by the episode length: the in-flight
schedule and the payload history are ring buffers of ``min(ceil(max_delay / dt), max_steps) + 1``
ticks. Held contents are copied out of the history when they arrive. The per-tick cost is linear
in ``worlds x links`` (plus ``worlds x vehicles x payload`` for the history write); nothing loops
over links, vehicles or worlds in Python.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import ClassVar

import numpy as np

from ..validation import InputError
from .delay import PER_LINK, DelayForm, LossForm
from .random import uniforms

_EPS = 1e-9
#: Most ticks a configured delay or period may span: 2**53 (9.0e15), the largest whole count a
#: float64 holds exactly; at dt = 0.1 s that is 28 million years. A delay longer than the episode
#: but within this bound is legitimate (its messages never arrive); beyond it, refused.
MAX_TICKS = 2**53
#: What a longer (or non-numeric) delay's tick count is held at before the int64 conversion:
#: far past any episode (at most 10**7 steps), and exactly representable in both types.
TICK_CAP = float(2**62)
#: Streams of the counter-based draws.
DELAY_STREAM, LINK_DELAY_STREAM, LOSS_SWITCH_STREAM, LOSS_DROP_STREAM, LOSS_START_STREAM = \
    range(5)


@dataclass(frozen=True)
class ChannelConfig:
    """How the acoustic channel behaves (the parts all worlds of a batch share).

    Attributes:
        dt: control tick (s), > 0.
        period: communication period T_comm (s); None sends every tick. Must be a whole number of
            ticks (acoustic modems send seldom: several seconds is realistic).
        phase: per-vehicle send offset within the period: "none" (all send together), "tdma"
            (vehicle i sends at tick offset i mod period_ticks, a time-division schedule) or an
            explicit tuple of tick offsets, one per vehicle.
    """

    dt: float
    period: float | None = None
    phase: str | tuple[int, ...] = "none"

    def __post_init__(self) -> None:
        if not (isinstance(self.dt, (int, float)) and math.isfinite(self.dt) and self.dt > 0):
            raise InputError(f"dt: got {self.dt!r}; allowed: a finite number > 0 (s)")
        if self.period is not None:
            if isinstance(self.period, (int, float)) and self.period > 0:
                check_ticks("period", self.period, self.dt, "a period")
            ratio = self.period / self.dt if math.isfinite(self.period) else math.nan
            if not (self.period > 0 and abs(ratio - round(ratio)) < 1e-6 and round(ratio) >= 1):
                raise InputError(f"period: got {self.period!r}; allowed: a positive whole "
                                 f"multiple of dt = {self.dt:g} s")
        if isinstance(self.phase, str):
            if self.phase not in ("none", "tdma"):
                raise InputError(f"phase: got {self.phase!r}; allowed: 'none', 'tdma' or a "
                                 "tuple of tick offsets")
        elif any(int(p) != p or p < 0 or p >= self.period_ticks for p in self.phase):
            raise InputError(f"phase: got {self.phase!r}; allowed: integer tick offsets in "
                             f"0..{self.period_ticks - 1}")

    @property
    def period_ticks(self) -> int:
        return 1 if self.period is None else round(self.period / self.dt)

    def phase_ticks(self, n_nodes: int) -> np.ndarray:
        if self.phase == "none":
            return np.zeros(n_nodes, dtype=np.int64)
        if self.phase == "tdma":
            return np.arange(n_nodes, dtype=np.int64) % self.period_ticks
        if len(self.phase) != n_nodes:
            raise InputError(f"phase: got {len(self.phase)} offsets; allowed: one per vehicle "
                             f"({n_nodes})")
        return np.asarray(self.phase, dtype=np.int64)


def delay_ticks(delay: np.ndarray | float, dt: float) -> np.ndarray | int:
    """Ticks until a message with this delay is visible (see the module's rounding rule); a
    count past :data:`TICK_CAP`, or of a delay that is not a number, is TICK_CAP (never)."""
    raw = np.asarray(delay, dtype=float) / dt - _EPS
    ticks = np.ceil(np.where(raw <= TICK_CAP, raw, TICK_CAP)).astype(np.int64)
    ticks = np.maximum(ticks, 0)
    return int(ticks) if ticks.ndim == 0 else ticks


def check_ticks(name: str, seconds: float, dt: float, what: str = "a delay") -> None:
    """Refuse ``seconds`` (field ``name``) whose count of ticks of ``dt`` is not a number or is
    above :data:`MAX_TICKS`."""
    count = seconds / dt
    if not count <= MAX_TICKS:
        never = "; a delay past the episode's end is allowed and never arrives" \
            if what == "a delay" else ""
        raise InputError(f"{name}: got {seconds:g} s, {count:.3g} ticks of {dt:g} s; allowed: "
                         f"{what} of at most 2**53 = {MAX_TICKS:.3g} ticks ({MAX_TICKS * dt:.3g}"
                         f" s at this dt{never})")


def ring_ticks(max_delay: float, dt: float, max_steps: int) -> int:
    """Length of the channel's ring buffers: the longest deliverable delay in ticks, plus one."""
    return min(delay_ticks(max_delay, dt), max_steps) + 1


@dataclass(frozen=True)
class ChannelView:
    """What the receivers hold now, per ``(world, link)``; read-only views, valid until the next
    step.

    Attributes:
        content: ``(worlds, links, payload)``, the sender's payload at the message's send time.
        own_at_send: ``(worlds, links, payload)``, the receiver's own payload at that send time.
        weight: ``(worlds, links)`` the link's weight at the send time (0 where nothing is held).
        age: ``(worlds, links)`` now minus the send time (s); +inf where nothing is held.
        valid: ``(worlds, links)`` True once a message has arrived on the link.
    """

    content: np.ndarray
    own_at_send: np.ndarray
    weight: np.ndarray
    age: np.ndarray
    valid: np.ndarray

    def copy(self) -> ChannelView:
        """A copy that later steps leave alone (writable arrays)."""
        return ChannelView(**{f.name: getattr(self, f.name).copy() for f in fields(self)})


class Channel:
    """Batched, timestamped message passing; see the module docstring.

    Args:
        config: the shared settings (dt, period, phase).
        worlds: batch size.
        n_nodes: vehicles per world (the graph's nodes).
        payload_dim: numbers per message.
        ring: ring-buffer length in ticks (:func:`ring_ticks`).
        max_tick: the last tick of an episode; later arrivals are never delivered.
    """

    def __init__(self, config: ChannelConfig, worlds: int, n_nodes: int, payload_dim: int,
                 ring: int, max_tick: int):
        if worlds < 1 or payload_dim < 1 or n_nodes < 1 or ring < 1:
            raise InputError(f"worlds, n_nodes, payload_dim, ring: got {worlds}, {n_nodes}, "
                             f"{payload_dim}, {ring}; allowed: >= 1")
        self.config = config
        self.worlds, self.n_nodes, self.payload_dim = worlds, n_nodes, payload_dim
        self.ring, self.max_tick = ring, max_tick
        self.phase = config.phase_ticks(n_nodes)
        self.ticks = np.full(worlds, -1, dtype=np.int64)
        self._history = np.zeros((ring, worlds, n_nodes, payload_dim))
        self._rows = np.arange(worlds)
        # Per-world model parameters (DelayForm and LossForm as arrays).
        self._fixed = np.zeros(worlds)
        self._span = np.zeros(worlds)
        self._per_link = np.zeros(worlds, dtype=bool)
        self._inv_speed = np.zeros(worlds)
        self._range = np.full(worlds, math.inf)
        self._p_gb = np.zeros(worlds)
        self._p_bg = np.ones(worlds)
        self._loss_good = np.zeros(worlds)
        self._loss_bad = np.zeros(worlds)
        self._delay_keys = np.zeros(worlds, dtype=np.uint64)
        self._loss_keys = np.zeros(worlds, dtype=np.uint64)
        self.sent = np.zeros(worlds, dtype=np.int64)  # attempts on existing, in-range links
        self.dropped = np.zeros(worlds, dtype=np.int64)  # of which lost
        self._links_allocated(0)

    #: Per-link arrays: (leading shape before the link axis, trailing shape, fill, dtype).
    _PER_LINK: ClassVar[dict] = {
        "_weight_history": ("ring", (), 0.0, float),
        "_pending": ("ring", (), -1, np.int64),
        "_held_tick": ("", (), -1, np.int64),
        "_held_weight": ("", (), 0.0, float),
        "_content": ("", ("payload",), 0.0, float),
        "_own": ("", ("payload",), 0.0, float),
        "_link_uniform": ("", (), 0.0, float),
        "_loss_state": ("", (), False, bool),
    }

    def _links_allocated(self, capacity: int) -> None:
        """(Re)allocate the per-link arrays for ``capacity`` links, keeping what they hold."""
        sizes = {"ring": self.ring, "payload": self.payload_dim}
        for name, (lead, trail, fill, dtype) in self._PER_LINK.items():
            shape = ((sizes[lead],) if lead else ()) + (self.worlds, capacity) + tuple(
                sizes[t] for t in trail)
            array = np.full(shape, fill, dtype=dtype)
            old = getattr(self, name, None)
            if old is not None:
                axis = 2 if lead else 1
                index = [slice(None)] * array.ndim
                index[axis] = slice(0, old.shape[axis])
                array[tuple(index)] = old
            setattr(self, name, array)
        self.capacity = capacity
        self.last_delays = np.zeros((self.worlds, capacity))

    def grow(self, capacity: int) -> None:
        """Make room for ``capacity`` links per world, keeping what every world holds."""
        if capacity > self.capacity:
            self._links_allocated(capacity)

    def configure(self, world: int, delay: DelayForm, loss: LossForm,
                  delay_key: np.uint64, loss_key: np.uint64) -> None:
        """Set one world's delay and loss models and its draw keys (episode set-up)."""
        self._fixed[world], self._span[world] = delay.fixed, delay.span
        self._per_link[world] = delay.draw == PER_LINK
        self._inv_speed[world], self._range[world] = delay.inv_speed, delay.range_limit
        self._p_gb[world], self._p_bg[world] = loss.p_good_to_bad, loss.p_bad_to_good
        self._loss_good[world], self._loss_bad[world] = loss.loss_good, loss.loss_bad
        self._delay_keys[world], self._loss_keys[world] = delay_key, loss_key

    @property
    def needs_distance(self) -> bool:
        return bool((self._inv_speed > 0).any() or np.isfinite(self._range).any())

    def restart(self, rows: np.ndarray) -> None:
        """Clear the worlds in ``rows`` (bool mask) before their first tick of a new episode."""
        self.ticks[rows] = -1
        self._pending[:, rows] = -1
        self._held_tick[rows] = -1
        self._held_weight[rows] = 0.0
        self._content[rows] = 0.0
        self._own[rows] = 0.0
        self.sent[rows] = self.dropped[rows] = 0
        capacity = self.capacity
        index = np.nonzero(rows)[0]
        self._link_uniform[index] = uniforms(self._delay_keys[index], LINK_DELAY_STREAM,
                                             np.full(len(index), -1), capacity)
        start = uniforms(self._loss_keys[index], LOSS_START_STREAM, np.full(len(index), -1),
                         capacity)
        p_gb, p_bg = self._p_gb[index, None], self._p_bg[index, None]
        self._loss_state[index] = start < p_gb / (p_gb + p_bg)

    def step(self, payload: np.ndarray, receivers: np.ndarray, senders: np.ndarray,
             weights: np.ndarray, distance: np.ndarray | None = None,
             rows: np.ndarray | None = None) -> ChannelView:
        """Advance the worlds in ``rows`` (all if None) by one tick.

        Args:
            payload: ``(worlds, nodes, payload)`` what each vehicle would send now.
            receivers, senders: ``(worlds, links)`` node indices of every link slot.
            weights: ``(worlds, links)`` each link's weight now (0: the link is down, or padding);
                a message already in flight still arrives.
            distance: ``(worlds, links)`` link lengths (m), needed by distance-dependent delays.
            rows: ``(worlds,)`` bool mask of the worlds to advance.
        """
        w, cap = self.worlds, self.capacity
        if payload.shape != (w, self.n_nodes, self.payload_dim):
            raise InputError(f"payload: got shape {payload.shape}; allowed: "
                             f"{(w, self.n_nodes, self.payload_dim)}")
        rows = np.ones(w, dtype=bool) if rows is None else rows
        self.ticks[rows] += 1
        ticks = self.ticks
        slot = ticks % self.ring
        advancing = np.nonzero(rows)[0]
        self._history[slot[advancing], advancing] = payload[advancing]
        self._weight_history[slot[advancing], advancing] = weights[advancing]

        if distance is None:
            if self.needs_distance:
                raise InputError("distance: this channel's delay models need link lengths; "
                                 "allowed: an array (worlds, links)")
            distance = np.zeros((w, cap))
        # Draws are counter-based, so skipping a stream that every world ignores (no spread of
        # delays, no loss) changes no other draw and no result, bit for bit.
        delays = self._fixed[:, None] + distance * self._inv_speed[:, None]
        if self._span.any():
            u = uniforms(self._delay_keys, DELAY_STREAM, ticks, cap)
            delays = delays + self._span[:, None] * np.where(self._per_link[:, None],
                                                             self._link_uniform, u)
        self.last_delays = delays  # this tick's delays, every link; diagnostics and tests
        if self._p_gb.any() or self._loss_good.any():
            switch = uniforms(self._loss_keys, LOSS_SWITCH_STREAM, ticks, cap)
            drop_u = uniforms(self._loss_keys, LOSS_DROP_STREAM, ticks, cap)
            state = self._loss_state
            bad = np.where(state, switch >= self._p_bg[:, None], switch < self._p_gb[:, None])
            drops = drop_u < np.where(bad, self._loss_bad[:, None], self._loss_good[:, None])
            self._loss_state = np.where(rows[:, None], bad, state)
        else:
            drops = np.zeros((w, cap), dtype=bool)

        sending = (ticks[:, None] - self.phase[senders]) % self.config.period_ticks == 0
        attempt = sending & (weights > 0) & rows[:, None] & (distance <= self._range[:, None])
        send = attempt & ~drops
        arrive = ticks[:, None] + delay_ticks(delays, self.config.dt)
        send &= arrive <= self.max_tick
        self.sent += attempt.sum(axis=1)
        self.dropped += (attempt & drops).sum(axis=1)

        b_idx, l_idx = np.nonzero(send)
        if len(b_idx):
            arrive_slot = arrive[b_idx, l_idx] % self.ring
            current = self._pending[arrive_slot, b_idx, l_idx]
            self._pending[arrive_slot, b_idx, l_idx] = np.maximum(current, ticks[b_idx])

        due = self._pending[slot, self._rows]  # (worlds, links)
        newer = (due > self._held_tick) & rows[:, None]
        b_idx, l_idx = np.nonzero(newer)
        if len(b_idx):
            sent_at = due[b_idx, l_idx]
            hist = sent_at % self.ring
            self._held_tick[b_idx, l_idx] = sent_at
            self._held_weight[b_idx, l_idx] = self._weight_history[hist, b_idx, l_idx]
            self._content[b_idx, l_idx] = self._history[hist, b_idx, senders[b_idx, l_idx]]
            self._own[b_idx, l_idx] = self._history[hist, b_idx, receivers[b_idx, l_idx]]
        self._pending[slot[advancing], advancing] = -1
        return self.view()

    @property
    def now(self) -> np.ndarray:
        return self.ticks * self.config.dt

    def view(self) -> ChannelView:
        valid = self._held_tick >= 0
        age = np.where(valid, (self.ticks[:, None] - self._held_tick) * self.config.dt, np.inf)
        return ChannelView(content=_read_only(self._content), own_at_send=_read_only(self._own),
                           weight=np.where(valid, self._held_weight, 0.0), age=age, valid=valid)


def _read_only(array: np.ndarray) -> np.ndarray:
    view = array.view()
    view.flags.writeable = False
    return view
