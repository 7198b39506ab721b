"""The compiled channel against the numpy reference: the same state and the same views, bit
for bit, over random delay and loss models per world, send periods and phases, link lengths,
weights that switch links off and worlds that pause or restart."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auv_formation_env.comms import (
    AcousticDelay,
    BernoulliLoss,
    Channel,
    ChannelConfig,
    ConstantDelay,
    GilbertElliottLoss,
    NoDelay,
    NoLoss,
    PerLinkDelay,
    UniformDelay,
    ring_ticks,
)
from auv_formation_env.comms.random import episode_keys

pytest.importorskip("numba")
from auv_formation_env.core.compiled_channel import CompiledChannel

DELAYS = (NoDelay(), ConstantDelay(0.3), UniformDelay(0.0, 0.7), PerLinkDelay(0.1, 0.9),
          AcousticDelay(max_range=150.0))
LOSSES = (NoLoss(), BernoulliLoss(0.3), GilbertElliottLoss(0.1, 0.3, 0.05, 0.9))
STATE = ("ticks", "_history", "_weight_history", "_pending", "_held_tick", "_held_weight",
         "_content", "_own", "_link_uniform", "_loss_state", "sent", "dropped", "last_delays")


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31), period=st.sampled_from([None, 0.2, 0.5]),
       phase=st.sampled_from(["none", "tdma"]))
def test_compiled_channel_is_the_reference_bit_for_bit(seed, period, phase):
    rng = np.random.default_rng(seed)
    worlds, nodes, dim, dt, max_tick = 3, 5, 4, 0.1, 60
    config = ChannelConfig(dt=dt, period=period, phase=phase)
    ring = ring_ticks(1.0, dt, max_tick)
    channels = [cls(config, worlds, nodes, dim, ring, max_tick)
                for cls in (Channel, CompiledChannel)]
    cap = 8
    receivers = rng.integers(1, nodes, (worlds, cap))
    senders = (receivers + rng.integers(1, nodes, (worlds, cap))) % nodes
    for channel in channels:
        channel.grow(cap)
    for w in range(worlds):
        delay, loss = DELAYS[rng.integers(len(DELAYS))], LOSSES[rng.integers(len(LOSSES))]
        keys = episode_keys(np.random.SeedSequence(seed + w), 2)
        for channel in channels:
            channel.configure(w, delay.form(), loss.form(), keys[0], keys[1])
    for channel in channels:
        channel.restart(np.ones(worlds, dtype=bool))
    for tick in range(70):
        payload = rng.normal(size=(worlds, nodes, dim))
        weights = np.where(rng.uniform(size=(worlds, cap)) < 0.8, rng.uniform(0.5, 2, cap), 0)
        distance = rng.uniform(0, 200, (worlds, cap))
        rows = rng.uniform(size=worlds) < 0.85 if tick else np.ones(worlds, dtype=bool)
        if tick == 35:  # one world starts a new episode in the middle of the others'
            for channel in channels:
                channel.restart(np.array([False, True, False]))
        views = [c.step(payload, receivers, senders, weights, distance, rows) for c in channels]
        for name in STATE:
            np.testing.assert_array_equal(getattr(channels[0], name),
                                          getattr(channels[1], name), err_msg=name)
        for field in ("content", "own_at_send", "weight", "age", "valid"):
            np.testing.assert_array_equal(getattr(views[0], field), getattr(views[1], field),
                                          err_msg=field)
    assert channels[1].sent.sum() > 0


def test_missing_distance_is_refused_like_the_reference():
    config = ChannelConfig(dt=0.1)
    channel = CompiledChannel(config, 1, 2, 1, 3, 10)
    channel.grow(1)
    channel.configure(0, AcousticDelay().form(), NoLoss().form(), np.uint64(1), np.uint64(2))
    channel.restart(np.ones(1, dtype=bool))
    with pytest.raises(ValueError, match="distance"):
        channel.step(np.zeros((1, 2, 1)), np.ones((1, 1), int), np.zeros((1, 1), int),
                     np.ones((1, 1)))
