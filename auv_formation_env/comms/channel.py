"""The timestamped channel: what each vehicle actually knows of its neighbours, and how old it is.

Time runs on the control tick grid, t_k = k dt. On each of its send ticks a vehicle broadcasts a
snapshot of its payload (its state), stamped with the send time (the paper's GPS clock, §2.3).
Each directed link draws the message's delay and whether it is lost. A receiver holds, per link,
the newest message delivered so far: its content (the sender's payload at the send time), its age
(now minus the send time) and a validity flag (False until something arrives). It also gets its
*own* payload at that send time, since the paper's Eq. 16 uses v_i(t - tau_ij).

**Rounding rule.** A message sent at tick s with delay d becomes visible at tick
``s + ceil(d / dt - 1e-9)``: the first tick at or after s dt + d (the 1e-9 tolerance keeps a
delay of exactly m dt from slipping to tick m + 1 through floating-point error). So it is
invisible at every t < s dt + d and visible from the first grid time >= s dt + d. Zero delay means
visible at the send tick itself.

**Order within a tick.** Record every vehicle's payload in the history; senders send (delays and
drops drawn); everything due now is delivered; the view is returned. A delivered message older
than (or as old as) the one already held on its link is discarded, so an out-of-order arrival
never replaces newer information.

**Memory** is bounded by the largest delay the delay model allows: both the in-flight schedule
and the payload history are ring buffers of ``ceil(max_delay / dt) + 1`` ticks. Held contents are
copied out of the history when they arrive, so a held message can grow arbitrarily old (when
later ones are lost) without holding history alive. The per-tick cost is linear in
``batch x links`` (plus ``batch x vehicles x payload`` for the history write); nothing loops over
links, vehicles or worlds in Python.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .delay import DelayModel, LossModel, NoDelay, NoLoss
from .topology import LinkSet

_EPS = 1e-9


@dataclass(frozen=True)
class ChannelConfig:
    """How the acoustic channel behaves.

    Attributes:
        dt: control tick (s), > 0.
        delay: the delay model.
        loss: the loss model.
        period: communication period T_comm (s); None sends every tick. Must be a whole number of
            ticks (acoustic modems send seldom: several seconds is realistic).
        phase: per-vehicle send offset within the period: "none" (all send together), "tdma"
            (vehicle i sends at tick offset i mod period_ticks, a time-division schedule) or an
            explicit tuple of tick offsets, one per vehicle.
    """

    dt: float
    delay: DelayModel = field(default_factory=NoDelay)
    loss: LossModel = field(default_factory=NoLoss)
    period: float | None = None
    phase: str | tuple[int, ...] = "none"

    def __post_init__(self) -> None:
        if not (isinstance(self.dt, (int, float)) and math.isfinite(self.dt) and self.dt > 0):
            raise ValueError(f"dt: got {self.dt!r}; allowed: a finite number > 0 (s)")
        if self.period is not None:
            ratio = self.period / self.dt if math.isfinite(self.period) else math.nan
            if not (self.period > 0 and abs(ratio - round(ratio)) < 1e-6 and round(ratio) >= 1):
                raise ValueError(f"period: got {self.period!r}; allowed: a positive whole "
                                 f"multiple of dt = {self.dt:g} s")
        if isinstance(self.phase, str):
            if self.phase not in ("none", "tdma"):
                raise ValueError(f"phase: got {self.phase!r}; allowed: 'none', 'tdma' or a "
                                 "tuple of tick offsets")
        elif any(int(p) != p or p < 0 or p >= self.period_ticks for p in self.phase):
            raise ValueError(f"phase: got {self.phase!r}; allowed: integer tick offsets in "
                             f"0..{self.period_ticks - 1}")

    @property
    def period_ticks(self) -> int:
        return 1 if self.period is None else round(self.period / self.dt)

    @property
    def max_delay_ticks(self) -> int:
        return delay_ticks(self.delay.max_delay, self.dt)

    def phase_ticks(self, n_agents: int) -> np.ndarray:
        if self.phase == "none":
            return np.zeros(n_agents, dtype=np.int64)
        if self.phase == "tdma":
            return np.arange(n_agents, dtype=np.int64) % self.period_ticks
        if len(self.phase) != n_agents:
            raise ValueError(f"phase: got {len(self.phase)} offsets; allowed: one per vehicle "
                             f"({n_agents})")
        return np.asarray(self.phase, dtype=np.int64)


def delay_ticks(delay: np.ndarray | float, dt: float) -> np.ndarray | int:
    """Ticks until a message with this delay is visible (see the module's rounding rule)."""
    ticks = np.ceil(np.asarray(delay, dtype=float) / dt - _EPS).astype(np.int64)
    ticks = np.maximum(ticks, 0)
    return int(ticks) if ticks.ndim == 0 else ticks


@dataclass(frozen=True)
class ChannelView:
    """What the receivers hold now, per ``(batch, link)``; read-only views, valid until the next
    step.

    Attributes:
        content: ``(batch, links, payload)``, the sender's payload at the message's send time.
        own_at_send: ``(batch, links, payload)``, the receiver's own payload at that send time.
        send_time: ``(batch, links)`` send time stamp (s); -inf where nothing is held.
        age: ``(batch, links)`` now minus send time (s); +inf where nothing is held.
        valid: ``(batch, links)`` True once a message has arrived on the link.
        now: the current time (s).
    """

    content: np.ndarray
    own_at_send: np.ndarray
    send_time: np.ndarray
    age: np.ndarray
    valid: np.ndarray
    now: float


class Channel:
    """Batched, timestamped message passing over a fixed set of directed links.

    Build it once per environment; :meth:`reset` starts an episode with the episode's delay and
    loss generators (two separate streams) and :meth:`step` advances one tick.
    """

    def __init__(self, config: ChannelConfig, links: LinkSet, batch: int, payload_dim: int):
        if batch < 1 or payload_dim < 1:
            raise ValueError(f"batch, payload_dim: got {batch}, {payload_dim}; allowed: >= 1")
        self.config = config
        self.links = links
        self.batch = batch
        self.payload_dim = payload_dim
        self.horizon = config.max_delay_ticks + 1
        self.phase = config.phase_ticks(links.n_nodes)
        shape = (batch, links.size)
        self._history = np.zeros((self.horizon, batch, links.n_nodes, payload_dim))
        self._pending = np.full((self.horizon, *shape), -1, dtype=np.int64)
        self._held_tick = np.full(shape, -1, dtype=np.int64)
        self._content = np.zeros((*shape, payload_dim))
        self._own = np.zeros((*shape, payload_dim))
        self._batch_index = np.arange(batch)[:, None]
        self._tick = -1
        self._delay_rng: np.random.Generator | None = None
        self._loss_rng: np.random.Generator | None = None
        self._delay_episode = None
        self._loss_state = None
        self.last_delays = np.zeros((batch, links.size))
        self.sent = 0  # message attempts on existing, in-range links, this episode
        self.dropped = 0  # of which lost

    @property
    def tick(self) -> int:
        return self._tick

    @property
    def now(self) -> float:
        return self._tick * self.config.dt

    def reset(
        self,
        delay_rng: np.random.Generator,
        loss_rng: np.random.Generator,
        payload: np.ndarray,
        positions: np.ndarray | None = None,
        active: np.ndarray | None = None,
    ) -> ChannelView:
        """Start an episode at t = 0 (tick 0, a send tick for vehicles with phase 0)."""
        shape = (self.batch, self.links.size)
        self._delay_rng, self._loss_rng = delay_rng, loss_rng
        self._delay_episode = self.config.delay.draw_episode(delay_rng, shape)
        self._loss_state = self.config.loss.initial_state(loss_rng, shape)
        self._history[...] = 0.0
        self._pending[...] = -1
        self._held_tick[...] = -1
        self._content[...] = 0.0
        self._own[...] = 0.0
        self._tick = -1
        self.sent = self.dropped = 0
        return self.step(payload, positions, active)

    def step(
        self,
        payload: np.ndarray,
        positions: np.ndarray | None = None,
        active: np.ndarray | None = None,
    ) -> ChannelView:
        """Advance one tick with every vehicle's current payload ``(batch, vehicles, payload)``.

        Args:
            payload: what each vehicle would send now.
            positions: ``(batch, vehicles, 3)`` NED positions (m), needed by distance-dependent
                delay models (acoustic).
            active: ``(batch, links)`` mask of links that exist now (switching or range-limited
                topologies); None means all. A message already in flight still arrives.
        """
        if self._delay_rng is None:
            raise RuntimeError("Channel.step called before reset")
        expected = (self.batch, self.links.n_nodes, self.payload_dim)
        if payload.shape != expected:
            raise ValueError(f"payload: got shape {payload.shape}; allowed: {expected}")
        self._tick += 1
        k = self._tick
        slot = k % self.horizon
        self._history[slot] = payload

        senders, receivers = self.links.senders, self.links.receivers
        distance = self._distance(positions)
        shape = (self.batch, self.links.size)
        delays = self.config.delay.draw(self._delay_rng, self._delay_episode, distance)
        self.last_delays = delays  # this tick's draws, every link; for diagnostics and tests
        drops, self._loss_state = self.config.loss.draw(self._loss_rng, self._loss_state, shape)

        sending = (k - self.phase[senders]) % self.config.period_ticks == 0
        attempt = np.broadcast_to(sending[None, :], shape)
        if active is not None:
            attempt = attempt & active
        limit = self.config.delay.range_limit
        if limit is not None:
            attempt = attempt & (distance <= limit)
        send = attempt & ~drops
        n_attempts = int(attempt.sum())
        self.sent += n_attempts
        self.dropped += n_attempts - int(send.sum())

        b_idx, l_idx = np.nonzero(send)
        if len(b_idx):
            arrive = k + delay_ticks(delays[b_idx, l_idx], self.config.dt)
            arrive_slot = arrive % self.horizon
            current = self._pending[arrive_slot, b_idx, l_idx]
            self._pending[arrive_slot, b_idx, l_idx] = np.maximum(current, k)

        due = self._pending[slot]
        newer = due > self._held_tick
        b_idx, l_idx = np.nonzero(newer)
        if len(b_idx):
            ticks = due[b_idx, l_idx]
            hist_slot = ticks % self.horizon
            self._held_tick[b_idx, l_idx] = ticks
            self._content[b_idx, l_idx] = self._history[hist_slot, b_idx, senders[l_idx]]
            self._own[b_idx, l_idx] = self._history[hist_slot, b_idx, receivers[l_idx]]
        due[...] = -1
        return self.view()

    def view(self) -> ChannelView:
        valid = self._held_tick >= 0
        send_time = np.where(valid, self._held_tick * self.config.dt, -np.inf)
        age = np.where(valid, (self._tick - self._held_tick) * self.config.dt, np.inf)
        return ChannelView(
            content=_read_only(self._content),
            own_at_send=_read_only(self._own),
            send_time=send_time,
            age=age,
            valid=valid,
            now=self.now,
        )

    def _distance(self, positions: np.ndarray | None) -> np.ndarray:
        shape = (self.batch, self.links.size)
        delay = self.config.delay
        if not delay.needs_positions and delay.range_limit is None:
            return np.zeros(shape)  # this delay model ignores where the vehicles are
        if positions is None:
            if self.config.delay.needs_positions:
                raise ValueError(f"positions: {type(self.config.delay).__name__} needs vehicle "
                                 "positions; allowed: an array (batch, vehicles, 3)")
            return np.zeros(shape)
        diff = positions[:, self.links.senders] - positions[:, self.links.receivers]
        return np.sqrt(np.sum(diff * diff, axis=-1))


def _read_only(array: np.ndarray) -> np.ndarray:
    view = array.view()
    view.flags.writeable = False
    return view
