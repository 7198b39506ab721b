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
    LinkPlan,
    LinkTable,
    NoDelay,
    NoLoss,
    PerLinkDelay,
    UniformDelay,
    delay_ticks,
    ring_ticks,
)
from auv_formation_env.comms import generators as gen
from auv_formation_env.comms.random import episode_keys, uniforms
from auv_formation_env.core.episode import switching_schedule


class Setup:
    """A channel's configuration and the delay and loss models every world of a test's batch
    runs (``ChannelConfig`` holds what all worlds share; each world's models are configured)."""

    def __init__(self, dt, delay=None, loss=None, **shared):
        self.dt, self.delay, self.loss = dt, delay or NoDelay(), loss or NoLoss()
        self.channel = ChannelConfig(dt=dt, **shared)


class Harness:
    """One delay and loss model for every world of a batch, over one graph's links: the shape in
    which these properties are simplest to state. World w's keys come from seed + w."""

    def __init__(self, config, links, batch, payload_dim=1, seed=0, loss_seed=1,
                 max_tick=10**6):
        ring = ring_ticks(config.delay.max_delay, config.dt, max_tick)
        self.channel = Channel(config.channel, batch, links.n_nodes, payload_dim, ring, max_tick)
        self.channel.grow(links.size)
        self.links, self.batch = links, batch
        shape = (batch, links.size)
        self.receivers = np.broadcast_to(links.receivers, shape).copy()
        self.senders = np.broadcast_to(links.senders, shape).copy()
        self.weights = np.broadcast_to(links.weights, shape).copy()
        for w in range(batch):
            self.channel.configure(
                w, config.delay.form(), config.loss.form(),
                episode_keys(np.random.SeedSequence(seed + w), 1)[0],
                episode_keys(np.random.SeedSequence(loss_seed + w), 1)[0])

    def distance(self, positions):
        if positions is None:
            return None
        diff = positions[:, self.links.senders] - positions[:, self.links.receivers]
        return np.sqrt(np.sum(diff * diff, axis=-1))

    def reset(self, payload, positions=None):
        self.channel.restart(np.ones(self.batch, dtype=bool))
        return self.step(payload, positions)

    def step(self, payload, positions=None, weights=None):
        weights = self.weights if weights is None else weights
        return self.channel.step(payload, self.receivers, self.senders, weights,
                                 self.distance(positions))

    @property
    def last_delays(self):
        return self.channel.last_delays


def tick_payload(k, batch, n):
    """Payload that encodes its own tick and sender: value = 1000 k + vehicle."""
    return np.broadcast_to(1000.0 * k + np.arange(n)[None, :, None], (batch, n, 1)).copy()


def run(config, topology, steps, batch=2, seed=0, loss_seed=1, positions=None):
    channel = Harness(config, topology.links(), batch, seed=seed, loss_seed=loss_seed)
    views = [_snapshot(channel.reset(tick_payload(0, batch, topology.n), positions), channel)]
    for k in range(1, steps):
        views.append(_snapshot(channel.step(tick_payload(k, batch, topology.n), positions),
                               channel))
    return channel, views


def _snapshot(view, harness):
    """The view's arrays, with the held messages' send times and the time now (s), which the
    view does not carry (the observation needs only the ages)."""
    c = harness.channel
    held = np.where(view.valid, c._held_tick * c.config.dt, -np.inf)
    return {name: np.array(getattr(view, name)) for name in
            ("content", "own_at_send", "age", "valid")} | {"send_time": held, "now": c.now}


dts = st.sampled_from([0.05, 0.1, 0.2, 0.5, 1.0])


@settings(max_examples=60, deadline=None)
@given(dt=dts, delay=st.floats(0.0, 3.0))
def test_a_message_is_invisible_before_t_plus_d_and_visible_from_it(dt, delay):
    # One send only (at t = 0): the period is longer than the run.
    config = Setup(dt=dt, delay=ConstantDelay(delay), period=dt * 1000)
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
    config = Setup(dt=dt, delay=ConstantDelay(delay))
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
    _, views = run(Setup(dt=0.1), gen.paper(), steps=10)
    for k, view in enumerate(views):
        assert view["valid"].all()
        np.testing.assert_array_equal(view["age"], 0.0)
        assert np.all(view["content"][..., 0] // 1000 == k)


def test_loss_probability_one_delivers_nothing():
    config = Setup(dt=0.1, delay=UniformDelay(0.0, 0.5), loss=BernoulliLoss(1.0))
    channel, views = run(config, gen.complete(4), steps=50)
    assert not any(v["valid"].any() for v in views)
    assert np.isinf(views[-1]["age"]).all()
    assert np.array_equal(channel.channel.dropped, channel.channel.sent)
    assert channel.channel.sent.min() > 0


@settings(max_examples=25, deadline=None)
@given(tau_max=st.floats(0.1, 3.0), p=st.floats(0.0, 0.9), seed=st.integers(0, 2**16))
def test_age_is_never_negative_and_out_of_order_never_replaces_newer(tau_max, p, seed):
    config = Setup(dt=0.1, delay=UniformDelay(0.0, tau_max), loss=BernoulliLoss(p))
    _, views = run(config, gen.complete(4), steps=60, seed=seed, loss_seed=seed + 1)
    last = np.full(views[0]["send_time"].shape, -np.inf)
    for view in views:
        valid = view["valid"]
        assert np.all(view["age"][valid] >= 0)
        np.testing.assert_allclose(view["age"][valid],
                                   (view["now"][:, None] - view["send_time"])[valid], atol=1e-9)
        assert np.all(view["send_time"] >= last)  # held messages only ever get newer
        last = view["send_time"]
        # The content is the one stamped with the held send time.
        sent_tick = np.round(view["send_time"][valid] / 0.1)
        np.testing.assert_array_equal(view["content"][..., 0][valid] // 1000, sent_tick)


def test_same_seed_same_draws_different_seed_different():
    config = Setup(dt=0.1, delay=UniformDelay(0.1, 1.5), loss=BernoulliLoss(0.3))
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
        config = Setup(dt=0.1, delay=UniformDelay(0.0, 1.0), loss=loss)
        channel = Harness(config, gen.paper().links(), 2, seed=11, loss_seed=12)
        channel.reset(tick_payload(0, 2, 5))
        draws = [channel.last_delays.copy()]
        for k in range(1, 20):
            channel.step(tick_payload(k, 2, 5))
            draws.append(channel.last_delays.copy())
        delays.append(np.array(draws))
    np.testing.assert_array_equal(delays[0], delays[1])
    np.testing.assert_array_equal(delays[0], delays[2])


def test_per_link_delay_is_constant_within_an_episode():
    config = Setup(dt=0.1, delay=PerLinkDelay(0.2, 1.0))
    channel = Harness(config, gen.paper().links(), 3)
    channel.reset(tick_payload(0, 3, 5))
    first = channel.last_delays.copy()
    for k in range(1, 10):
        channel.step(tick_payload(k, 3, 5))
        np.testing.assert_array_equal(channel.last_delays, first)
    assert len(np.unique(first)) == first.size


def test_acoustic_delay_and_range():
    model = AcousticDelay(sound_speed=1500.0, message_bits=300.0, bit_rate=3000.0,
                          processing=0.05, max_range=1000.0)
    positions = np.array([[[0.0, 0, 0], [750.0, 0, 0], [0.0, 1200.0, 0]]])
    config = Setup(dt=0.05, delay=model, period=100.0)
    links = gen.complete(3).links()
    channel = Harness(config, links, 1)
    channel.reset(tick_payload(0, 1, 3), positions)
    expected = 750.0 / 1500.0 + 300.0 / 3000.0 + 0.05  # 0.65 s
    np.testing.assert_allclose(channel.last_delays[0, links.index_of(1, 0)], expected)
    view = None
    for k in range(1, 40):
        view = channel.step(tick_payload(k, 1, 3), positions)
        visible = view.valid[0, links.index_of(1, 0)]
        assert visible == (k >= delay_ticks(expected, 0.05))
    far = links.index_of(2, 0)  # 1200 m > range: lost
    assert not view.valid[0, far]
    with pytest.raises(ValueError, match="distance"):
        Harness(config, links, 1).reset(tick_payload(0, 1, 3))


def test_period_and_tdma_phases():
    config = Setup(dt=0.5, period=2.0, phase="tdma")  # 4 ticks, vehicle i at tick i % 4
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
    topo = gen.complete(46)  # 2,070 links
    channel = Harness(Setup(dt=0.1, loss=model), topo.links(), 1)
    payload = np.zeros((1, 46, 1))
    drops = [~(channel.reset(payload).age[0] == 0)]
    for _ in range(499):  # zero delay: a link's message is fresh exactly when it got through
        drops.append(~(channel.step(payload).age[0] == 0))
    drops = np.array(drops)
    assert drops.mean() == pytest.approx(model.mean_loss, abs=0.01)  # 1/6
    # Mean burst length of consecutive drops: 1 / p_bad_to_good = 4 ticks.
    starts = np.sum(drops[1:] & ~drops[:-1])
    assert drops[1:].sum() / starts == pytest.approx(4.0, rel=0.05)


def test_switching_schedule_changes_the_links_at_the_stated_times():
    a, b = gen.line(3), gen.star(3, center=2)
    plan = LinkPlan.from_topologies((a, b), np.arange(3), starts=np.array([0, 10]),
                                    graphs=np.array([0, 1]))
    table = LinkTable(2, 3)
    for world in range(2):
        table.load(world, plan)

    def pairs(tick):
        weights = table.weights(np.full(2, tick), None)[0]
        return {(int(table.receivers[0, i]), int(table.senders[0, i]))
                for i in np.nonzero(weights > 0)[0]}

    assert pairs(9) == {(i, j) for i, j, _ in a.edges}
    assert pairs(10) == {(i, j) for i, j, _ in b.edges}


def test_random_switching_is_seeded_and_differs_between_worlds():
    def schedules(seed):
        rngs = [np.random.default_rng([seed, w]) for w in range(8)]
        out = []
        for rng in rngs:
            starts, graphs = switching_schedule(rng, 3, 2.0, 200, 0.1)
            out.append(graphs[np.searchsorted(starts, np.arange(200), side="right") - 1])
        return np.array(out).T

    first, again = schedules(3), schedules(3)
    np.testing.assert_array_equal(first, again)
    assert len({tuple(col) for col in first.T}) > 1  # worlds have their own schedules
    switches = np.sum(first[1:] != first[:-1])
    assert switches / 8 == pytest.approx(20.0 / 2.0, rel=0.35)  # ~ horizon / mean dwell


def test_memory_is_bounded_by_the_largest_delay_and_the_episode():
    config = Setup(dt=0.1, delay=UniformDelay(0.0, 2.0))
    channel = Harness(config, gen.complete(5).links(), 4, payload_dim=6).channel
    assert channel.ring == math.ceil(2.0 / 0.1) + 1
    assert channel._history.shape == (21, 4, 5, 6)
    # A delay longer than the episode costs no more than the episode.
    assert ring_ticks(1e5, 0.05, 20) == 21


def test_a_message_carries_the_links_weight_at_its_send_time():
    config = Setup(dt=0.1, delay=ConstantDelay(0.3))
    harness = Harness(config, gen.line(2).links(), 1)
    payload = np.zeros((1, 2, 1))
    harness.reset(payload)
    seen = []
    for k in range(1, 12):  # the weight is 1 + tick; the view holds the weight 3 ticks ago
        view = harness.step(payload, weights=np.full((1, 2), 1.0 + k))
        seen.append(view.weight[0, 0])
    assert seen[4:] == [1.0 + k - 3 for k in range(5, 12)]


def test_worlds_with_different_models_draw_independently():
    """A world's draws depend on its own key only: the same key in another batch, beside other
    models and links, draws the same delays."""
    keys = np.array([7, 8, 9], dtype=np.uint64)
    ticks = np.array([0, 5, 2])
    wide = uniforms(keys, 0, ticks, 50)
    narrow = uniforms(keys[1:2], 0, ticks[1:2], 10)
    np.testing.assert_array_equal(wide[1, :10], narrow[0])
    assert 0.0 <= wide.min() and wide.max() < 1.0
    assert abs(wide.mean() - 0.5) < 0.1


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
        (lambda: Setup(dt=0.0), "dt"),
        (lambda: Setup(dt=0.1, period=0.25), "period"),
        (lambda: Setup(dt=0.1, phase="random"), "phase"),
    ],
)
def test_bad_channel_config_raises_naming_the_field(build, fragment):
    with pytest.raises(ValueError, match=fragment):
        build()


def test_no_delay_model_is_the_default():
    assert isinstance(Setup(dt=0.1).delay, NoDelay)
