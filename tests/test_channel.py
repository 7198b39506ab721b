"""The timestamped channel: property tests of delivery, ages, losses, ordering and seeding."""

import math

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
    RandomSwitching,
    SwitchingLinks,
    SwitchingSchedule,
    UniformDelay,
    delay_ticks,
)
from auv_formation_env.comms import generators as gen


def tick_payload(k, batch, n):
    """Payload that encodes its own tick and sender: value = 1000 k + vehicle."""
    return np.broadcast_to(1000.0 * k + np.arange(n)[None, :, None], (batch, n, 1)).copy()


def run(config, topology, steps, batch=2, seed=0, loss_seed=1, positions=None):
    links = topology.links()
    channel = Channel(config, links, batch, 1)
    views = [channel.reset(np.random.default_rng(seed), np.random.default_rng(loss_seed),
                           tick_payload(0, batch, topology.n), positions)]
    views[0] = _snapshot(views[0])
    for k in range(1, steps):
        views.append(_snapshot(channel.step(tick_payload(k, batch, topology.n), positions)))
    return channel, views


def _snapshot(view):
    return {name: np.array(getattr(view, name)) for name in
            ("content", "own_at_send", "send_time", "age", "valid")} | {"now": view.now}


dts = st.sampled_from([0.05, 0.1, 0.2, 0.5, 1.0])


@settings(max_examples=60, deadline=None)
@given(dt=dts, delay=st.floats(0.0, 3.0))
def test_a_message_is_invisible_before_t_plus_d_and_visible_from_it(dt, delay):
    # One send only (at t = 0): the period is longer than the run.
    config = ChannelConfig(dt=dt, delay=ConstantDelay(delay), period=dt * 1000)
    _, views = run(config, gen.line(2), steps=int(delay / dt) + 4, batch=1)
    first = next(k for k, v in enumerate(views) if v["valid"].any())
    assert first == delay_ticks(delay, dt)
    # Not before t + d, and at the first grid tick from it (tolerance: 1e-9 of a tick).
    assert first >= delay / dt - 1e-9
    assert first == 0 or first - 1 < delay / dt - 1e-9
    assert views[first]["valid"].all()


@settings(max_examples=40, deadline=None)
@given(dt=dts, delay=st.floats(0.0, 2.0), batch=st.integers(1, 3))
def test_held_message_is_the_senders_state_d_seconds_ago(dt, delay, batch):
    topo = gen.paper()
    config = ChannelConfig(dt=dt, delay=ConstantDelay(delay))
    channel, views = run(config, topo, steps=30, batch=batch)
    m = delay_ticks(delay, dt)
    links = channel.links
    for k, view in enumerate(views):
        if k < m:
            assert not view["valid"].any()
            continue
        sent = k - m
        np.testing.assert_array_equal(view["content"][..., 0],
                                      np.broadcast_to(1000.0 * sent + links.senders, (batch, 10)))
        np.testing.assert_array_equal(view["own_at_send"][..., 0],
                                      np.broadcast_to(1000.0 * sent + links.receivers,
                                                      (batch, 10)))
        np.testing.assert_allclose(view["age"], m * dt)


def test_zero_delay_and_no_loss_hold_the_current_state():
    _, views = run(ChannelConfig(dt=0.1), gen.paper(), steps=10)
    for k, view in enumerate(views):
        assert view["valid"].all()
        np.testing.assert_array_equal(view["age"], 0.0)
        assert np.all(view["content"][..., 0] // 1000 == k)


def test_loss_probability_one_delivers_nothing():
    config = ChannelConfig(dt=0.1, delay=UniformDelay(0.0, 0.5), loss=BernoulliLoss(1.0))
    channel, views = run(config, gen.complete(4), steps=50)
    assert not any(v["valid"].any() for v in views)
    assert np.isinf(views[-1]["age"]).all()
    assert channel.dropped == channel.sent > 0


@settings(max_examples=25, deadline=None)
@given(tau_max=st.floats(0.1, 3.0), p=st.floats(0.0, 0.9), seed=st.integers(0, 2**16))
def test_age_is_never_negative_and_out_of_order_never_replaces_newer(tau_max, p, seed):
    config = ChannelConfig(dt=0.1, delay=UniformDelay(0.0, tau_max), loss=BernoulliLoss(p))
    _, views = run(config, gen.complete(4), steps=60, seed=seed, loss_seed=seed + 1)
    last = np.full(views[0]["send_time"].shape, -np.inf)
    for view in views:
        valid = view["valid"]
        assert np.all(view["age"][valid] >= 0)
        np.testing.assert_allclose(view["age"][valid], view["now"] - view["send_time"][valid],
                                   atol=1e-9)
        assert np.all(view["send_time"] >= last)  # held messages only ever get newer
        last = view["send_time"]
        # The content is the one stamped with the held send time.
        sent_tick = np.round(view["send_time"][valid] / 0.1)
        np.testing.assert_array_equal(view["content"][..., 0][valid] // 1000, sent_tick)


def test_same_seed_same_draws_different_seed_different():
    config = ChannelConfig(dt=0.1, delay=UniformDelay(0.1, 1.5), loss=BernoulliLoss(0.3))
    _, a = run(config, gen.paper(), 40, seed=5, loss_seed=6)
    _, b = run(config, gen.paper(), 40, seed=5, loss_seed=6)
    _, c = run(config, gen.paper(), 40, seed=7, loss_seed=8)
    for va, vb in zip(a, b, strict=True):
        for key in ("content", "send_time", "valid"):
            np.testing.assert_array_equal(va[key], vb[key])
    assert any(not np.array_equal(va["send_time"], vc["send_time"])
               for va, vc in zip(a, c, strict=True))


def test_delays_do_not_depend_on_the_loss_model():
    delays = []
    for loss in (NoLoss(), BernoulliLoss(0.5), GilbertElliottLoss(0.1, 0.3)):
        config = ChannelConfig(dt=0.1, delay=UniformDelay(0.0, 1.0), loss=loss)
        channel = Channel(config, gen.paper().links(), 2, 1)
        channel.reset(np.random.default_rng(11), np.random.default_rng(12),
                      tick_payload(0, 2, 5))
        draws = [channel.last_delays.copy()]
        for k in range(1, 20):
            channel.step(tick_payload(k, 2, 5))
            draws.append(channel.last_delays.copy())
        delays.append(np.array(draws))
    np.testing.assert_array_equal(delays[0], delays[1])
    np.testing.assert_array_equal(delays[0], delays[2])


def test_per_link_delay_is_constant_within_an_episode():
    config = ChannelConfig(dt=0.1, delay=PerLinkDelay(0.2, 1.0))
    channel = Channel(config, gen.paper().links(), 3, 1)
    channel.reset(np.random.default_rng(0), np.random.default_rng(1), tick_payload(0, 3, 5))
    first = channel.last_delays.copy()
    for k in range(1, 10):
        channel.step(tick_payload(k, 3, 5))
        np.testing.assert_array_equal(channel.last_delays, first)
    assert len(np.unique(first)) == first.size


def test_acoustic_delay_and_range():
    model = AcousticDelay(sound_speed=1500.0, message_bits=300.0, bit_rate=3000.0,
                          processing=0.05, max_range=1000.0)
    positions = np.array([[[0.0, 0, 0], [750.0, 0, 0], [0.0, 1200.0, 0]]])
    config = ChannelConfig(dt=0.05, delay=model, period=100.0)
    links = gen.complete(3).links()
    channel = Channel(config, links, 1, 1)
    channel.reset(np.random.default_rng(0), np.random.default_rng(1), tick_payload(0, 1, 3),
                  positions)
    expected = 750.0 / 1500.0 + 300.0 / 3000.0 + 0.05  # 0.65 s
    np.testing.assert_allclose(channel.last_delays[0, links.index_of(1, 0)], expected)
    view = None
    for k in range(1, 40):
        view = channel.step(tick_payload(k, 1, 3), positions)
        visible = view.valid[0, links.index_of(1, 0)]
        assert visible == (k >= delay_ticks(expected, 0.05))
    far = links.index_of(2, 0)  # 1200 m > range: lost
    assert not view.valid[0, far]
    with pytest.raises(ValueError, match="positions"):
        Channel(config, links, 1, 1).reset(np.random.default_rng(0), np.random.default_rng(1),
                                           tick_payload(0, 1, 3))


def test_period_and_tdma_phases():
    config = ChannelConfig(dt=0.5, period=2.0, phase="tdma")  # 4 ticks, vehicle i at tick i % 4
    channel, views = run(config, gen.complete(3), steps=12, batch=1)
    links = channel.links
    for k, view in enumerate(views):
        for link in range(links.size):
            sender = links.senders[link]
            if k >= sender:
                last_send = k - ((k - sender) % 4)
                assert view["content"][0, link, 0] // 1000 == last_send
            else:
                assert not view["valid"][0, link]


def test_gilbert_elliott_loss_rate_and_bursts():
    model = GilbertElliottLoss(p_good_to_bad=0.05, p_bad_to_good=0.25)
    rng = np.random.default_rng(0)
    state = model.initial_state(rng, (1, 2000))
    drops = []
    for _ in range(500):
        drop, state = model.draw(rng, state, (1, 2000))
        drops.append(drop)
    drops = np.array(drops)[:, 0, :]
    assert drops.mean() == pytest.approx(model.mean_loss, abs=0.01)  # 1/6
    # Mean burst length of consecutive drops: 1 / p_bad_to_good = 4 ticks.
    starts = np.sum(drops[1:] & ~drops[:-1])
    assert drops.sum() / starts == pytest.approx(4.0, rel=0.05)


def test_switching_schedule_changes_the_links_at_the_stated_times():
    a, b = gen.line(3), gen.star(3, center=2)
    process = SwitchingLinks(SwitchingSchedule(times=(0.0, 1.0), topologies=(a, b)))
    process.reset(np.random.default_rng(0), batch=2, horizon_ticks=40, dt=0.1)
    mask_a = process.active(9)[0][0]
    mask_b = process.active(10)[0][0]
    pairs = lambda mask: {(int(process.links.receivers[i]), int(process.links.senders[i]))  # noqa
                          for i in np.nonzero(mask)[0]}
    assert pairs(mask_a) == {(i, j) for i, j, _ in a.edges}
    assert pairs(mask_b) == {(i, j) for i, j, _ in b.edges}


def test_random_switching_is_seeded_and_differs_between_worlds():
    pool = (gen.line(4), gen.ring(4), gen.star(4))
    process = SwitchingLinks(RandomSwitching(pool=pool, mean_dwell=2.0))
    process.reset(np.random.default_rng(3), batch=8, horizon_ticks=200, dt=0.1)
    first = np.array([process.segment(k) for k in range(200)])
    process.reset(np.random.default_rng(3), batch=8, horizon_ticks=200, dt=0.1)
    again = np.array([process.segment(k) for k in range(200)])
    np.testing.assert_array_equal(first, again)
    assert len({tuple(col) for col in first.T}) > 1  # worlds have their own schedules
    switches = np.sum(first[1:] != first[:-1])
    assert switches / 8 == pytest.approx(20.0 / 2.0, rel=0.35)  # ~ horizon / mean dwell


def test_memory_is_bounded_by_the_largest_delay():
    config = ChannelConfig(dt=0.1, delay=UniformDelay(0.0, 2.0))
    channel = Channel(config, gen.complete(5).links(), 4, 6)
    assert channel.horizon == math.ceil(2.0 / 0.1) + 1
    assert channel._history.shape == (21, 4, 5, 6)


@pytest.mark.parametrize(
    "build, fragment",
    [
        (lambda: ConstantDelay(-0.1), "tau"),
        (lambda: UniformDelay(1.0, 0.5), "tau_min"),
        (lambda: UniformDelay(-1.0, 0.5), "tau_min"),
        (lambda: PerLinkDelay(0.0, float("inf")), "tau_max"),
        (lambda: BernoulliLoss(1.5), "p"),
        (lambda: BernoulliLoss(-0.1), "p"),
        (lambda: GilbertElliottLoss(0.1, 1.2), "p_bad_to_good"),
        (lambda: AcousticDelay(sound_speed=0.0), "sound_speed"),
        (lambda: ChannelConfig(dt=0.0), "dt"),
        (lambda: ChannelConfig(dt=0.1, period=0.25), "period"),
        (lambda: ChannelConfig(dt=0.1, phase="random"), "phase"),
    ],
)
def test_bad_channel_config_raises_naming_the_field(build, fragment):
    with pytest.raises(ValueError, match=fragment):
        build()


def test_no_delay_model_is_the_default():
    assert isinstance(ChannelConfig(dt=0.1).delay, NoDelay)
