"""The channel's tick (:meth:`auv_formation_env.comms.channel.Channel.step`) and its view,
compiled: one pass over ``(world, link)``.

Bit for bit the reference: the draws are the same SplitMix64 counters (:mod:`..comms.random`)
in wrapping uint64 arithmetic, the delays the same sums, the tick rounding the same expression,
and the rest integer bookkeeping.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_EPS = 1e-9
#: ``comms.channel.TICK_CAP``: longer (or non-numeric) delays are held here before the int64
#: conversion, so they never arrive instead of wrapping round to "at once".
_TICK_CAP = float(2**62)
DELAY_STREAM, LOSS_SWITCH_STREAM, LOSS_DROP_STREAM = 0, 2, 3


class ChannelState(NamedTuple):
    """What the channel keeps between ticks (the reference's arrays of the same names)."""

    ticks: np.ndarray  # (worlds,)
    history: np.ndarray  # (ring, worlds, nodes, payload)
    weight_history: np.ndarray  # (ring, worlds, links)
    pending: np.ndarray  # (ring, worlds, links) send tick of the newest message due
    held_tick: np.ndarray  # (worlds, links) send tick of the message held, -1: none
    held_weight: np.ndarray  # (worlds, links)
    content: np.ndarray  # (worlds, links, payload) the sender's payload held
    own: np.ndarray  # (worlds, links, payload) the receiver's own payload at the send time
    link_uniform: np.ndarray  # (worlds, links) U of per-link delays
    loss_state: np.ndarray  # (worlds, links) Gilbert-Elliott state, True: bad
    sent: np.ndarray  # (worlds,)
    dropped: np.ndarray  # (worlds,)


class ChannelModels(NamedTuple):
    """Each world's delay and loss forms (``comms.delay.DelayForm``, ``LossForm``) and its
    draw keys."""

    fixed: np.ndarray
    span: np.ndarray
    per_link: np.ndarray
    inv_speed: np.ndarray
    comm_range: np.ndarray
    p_gb: np.ndarray
    p_bg: np.ndarray
    loss_good: np.ndarray
    loss_bad: np.ndarray
    delay_keys: np.ndarray
    loss_keys: np.ndarray


@njit(cache=True, error_model="numpy", inline="always")
def _mix64(z):
    z = z ^ (z >> np.uint64(30))
    z = z * _M1
    z = z ^ (z >> np.uint64(27))
    z = z * _M2
    return z ^ (z >> np.uint64(31))


@njit(cache=True, error_model="numpy", inline="always")
def uniform(key, stream, tick, link):
    """``uniforms(keys, stream, ticks, count)[w, link]`` for one world's key and tick."""
    counter = ((np.uint64(stream) << np.uint64(56)) + (np.uint64(tick + 1) << np.uint64(24))
               + np.uint64(link))
    z = _mix64(_mix64(counter * _GOLDEN) + key)
    return np.float64(z >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@njit(cache=True, error_model="numpy")
def step(rows, payload, receivers, senders, weights, distance, phase, period_ticks, dt,
         max_tick, last_delays, any_span, any_loss, ticks, history, weight_history, pending,
         held_tick, held_weight, content, own, link_uniform, loss_state, sent, dropped, fixed,
         span, per_link, inv_speed, comm_range, p_gb, p_bg, loss_good, loss_bad, delay_keys,
         loss_keys):
    """The entry of :func:`tick`: the :class:`ChannelState` fields, then the
    :class:`ChannelModels` fields, as positional arguments (callers pass ``*state, *models``).
    They are not passed as the named tuples because numba's dispatcher types a NamedTuple
    argument 1.4 us slower per call than its fields (12 arrays: 2.77 against 1.41 us,
    measured); inside compiled code the tuples cost nothing."""
    tick(rows, payload, receivers, senders, weights, distance, phase, period_ticks, dt,
         max_tick, ChannelState(ticks, history, weight_history, pending, held_tick, held_weight,
                                content, own, link_uniform, loss_state, sent, dropped),
         ChannelModels(fixed, span, per_link, inv_speed, comm_range, p_gb, p_bg, loss_good,
                       loss_bad, delay_keys, loss_keys), last_delays, any_span, any_loss)


@njit(cache=True, error_model="numpy")
def tick(rows, payload, receivers, senders, weights, distance, phase, period_ticks, dt,
         max_tick, state, models, last_delays, any_span, any_loss):
    """Advance the worlds where ``rows`` is True by one tick, in place (the reference's order:
    record, send with drawn delays and drops, deliver what is due); ``state`` a
    :class:`ChannelState`, ``models`` a :class:`ChannelModels`."""
    (ticks, history, weight_history, pending, held_tick, held_weight, content, own,
     link_uniform, loss_state, sent, dropped) = state
    (fixed, span, per_link, inv_speed, comm_range, p_gb, p_bg, loss_good, loss_bad, delay_keys,
     loss_keys) = models
    worlds, cap = weights.shape
    ring = history.shape[0]
    nodes, dim = payload.shape[1], payload.shape[2]
    for b in range(worlds):
        if rows[b]:
            ticks[b] += 1
        tick = ticks[b]
        slot = tick % ring
        if rows[b]:
            for n in range(nodes):
                for d in range(dim):
                    history[slot, b, n, d] = payload[b, n, d]
            for k in range(cap):
                weight_history[slot, b, k] = weights[b, k]
        for k in range(cap):
            delay = fixed[b] + distance[b, k] * inv_speed[b]
            if any_span:
                u = link_uniform[b, k] if per_link[b] else uniform(delay_keys[b], DELAY_STREAM,
                                                                   tick, k)
                delay = delay + span[b] * u
            last_delays[b, k] = delay
            drop = False
            if any_loss:
                switch = uniform(loss_keys[b], LOSS_SWITCH_STREAM, tick, k)
                drop_u = uniform(loss_keys[b], LOSS_DROP_STREAM, tick, k)
                bad = switch >= p_bg[b] if loss_state[b, k] else switch < p_gb[b]
                drop = drop_u < (loss_bad[b] if bad else loss_good[b])
                if rows[b]:
                    loss_state[b, k] = bad
            if not rows[b]:
                continue
            sending = (tick - phase[senders[b, k]]) % period_ticks == 0
            attempt = sending and weights[b, k] > 0 and distance[b, k] <= comm_range[b]
            if not attempt:
                continue
            sent[b] += 1
            if drop:
                dropped[b] += 1
                continue
            raw = delay / dt - _EPS
            lag = max(np.int64(math.ceil(raw if raw <= _TICK_CAP else _TICK_CAP)), 0)
            arrive = tick + lag
            if arrive <= max_tick:
                s = arrive % ring
                pending[s, b, k] = max(pending[s, b, k], tick)
        if not rows[b]:
            continue
        for k in range(cap):
            due = pending[slot, b, k]
            if due > held_tick[b, k]:
                h = due % ring
                held_tick[b, k] = due
                held_weight[b, k] = weight_history[h, b, k]
                for d in range(dim):
                    content[b, k, d] = history[h, b, senders[b, k], d]
                    own[b, k, d] = history[h, b, receivers[b, k], d]
            pending[slot, b, k] = -1


@njit(cache=True, error_model="numpy")
def view(ticks, held_tick, held_weight, dt, weight, age, valid):
    """The reference's ``Channel.view`` arrays, written into the given ones."""
    worlds, cap = held_tick.shape
    for b in range(worlds):
        for k in range(cap):
            held = held_tick[b, k]
            ok = held >= 0
            valid[b, k] = ok
            weight[b, k] = held_weight[b, k] if ok else 0.0
            age[b, k] = (ticks[b] - held) * dt if ok else np.inf
