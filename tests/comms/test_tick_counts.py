"""Inputs that become tick counts: a delay past the episode never arrives, on both backends,
however long it is; one whose tick count cannot be represented is refused, naming its field, for
every registered delay model and for the period and the switching dwell."""

from __future__ import annotations

import math
from dataclasses import fields

import numpy as np
import pytest

from auv_formation_env.comms import Channel, ChannelConfig, delay_ticks
from auv_formation_env.comms import generators as gen
from auv_formation_env.comms.channel import MAX_TICKS, TICK_CAP
from auv_formation_env.comms.delay import DELAYS, DelayForm, LossForm
from auv_formation_env.comms.random import episode_keys
from auv_formation_env.comms.switching import switching_schedule
from auv_formation_env.core.compiled_channel import CompiledChannel
from auv_formation_env.environment import AUVFormationEnv
from auv_formation_env.kernels import channel_tick as kernel
from auv_formation_env.task.scenario import get_scenario
from auv_formation_env.validation import InputError, is_number

BACKENDS = ("numpy", "numba")


def held_ever(scenario, backend: str, steps: int) -> bool:
    """Whether any link of the environment holds a message at any step of ``steps``."""
    env = AUVFormationEnv(scenario, backend=backend)
    env.reset(seed=3)
    held = bool(env.snapshot.channel.valid.any())
    zero = {agent: np.zeros(3, dtype=np.float32) for agent in env.possible_agents}
    for _ in range(steps):
        env.step(zero)
        held |= bool(env.snapshot.channel.valid.any())
    return held


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("tau", [25.0, 1e6, MAX_TICKS * 0.05])
def test_a_delay_past_the_episode_never_arrives(backend, tau):
    # 20 s at dt 0.05 s: 400 steps. The last delay is the representable bound itself.
    scenario = get_scenario("paper-homogeneous", duration=20.0,
                            delay={"kind": "constant", "tau": tau})
    assert not held_ever(scenario, backend, scenario.max_steps)


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_delay_inside_the_episode_arrives_on_time(backend):
    scenario = get_scenario("paper-homogeneous", duration=2.0,
                            delay={"kind": "constant", "tau": 1.0})
    assert not held_ever(scenario, backend, 19)  # sent at 0 s, visible from 1 s = tick 20
    assert held_ever(scenario, backend, 20)


@pytest.mark.parametrize("channel_class", [Channel, CompiledChannel])
@pytest.mark.parametrize("tau", [1e300, math.inf, math.nan])
def test_the_channel_itself_never_delivers_an_unrepresentable_delay(channel_class, tau):
    # Below the scenario's checks: the channel alone, with a delay whose tick count overflows
    # int64 (it used to wrap round to "at once").
    links = gen.ring(4).links()
    channel = channel_class(ChannelConfig(dt=0.1), 1, 4, 1, 1, 1000)
    channel.grow(links.size)
    key = episode_keys(np.random.SeedSequence(0), 1)[0]
    channel.configure(0, DelayForm(fixed=tau), LossForm(), key, key)
    channel.restart(np.ones(1, dtype=bool))
    shape = (1, links.size)
    receivers = np.broadcast_to(links.receivers, shape).copy()
    senders = np.broadcast_to(links.senders, shape).copy()
    weights = np.broadcast_to(links.weights, shape).copy()
    for _ in range(50):
        view = channel.step(np.ones((1, 4, 1)), receivers, senders, weights)
        assert not view.valid.any()


def test_tick_counts_are_held_at_one_cap_on_both_backends():
    assert kernel._TICK_CAP == TICK_CAP and TICK_CAP > MAX_TICKS
    assert delay_ticks(1e300, 0.1) == int(TICK_CAP)
    assert delay_ticks(np.array([0.25, math.inf, math.nan]), 0.1).tolist() == [3, 2**62, 2**62]


def numeric_fields(cls):
    """The numeric fields of a registered delay model, with their defaults."""
    return [f.name for f in fields(cls) if is_number(f.default)]


EXTREMES = (1e300, 1e-300, 5e-324, 1e17)


@pytest.mark.parametrize("kind", list(DELAYS))
def test_every_registered_delay_model_gives_a_representable_tick_count_or_names_its_field(kind):
    """Each numeric field of each registered model, at extreme values: either refused with the
    field named, or a scenario whose delay bound is a tick count the channel holds exactly."""
    dt = 0.05
    for name in numeric_fields(DELAYS.get(kind)):
        for value in EXTREMES:
            try:
                scenario = get_scenario("paper-homogeneous", duration=2.0,
                                        delay={"kind": kind, name: value})
            except InputError as exc:
                message = str(exc)
                assert "\n" not in message
                assert message.startswith((f"delay.{name}: got ", f"{DELAYS.get(kind).__name__}"
                                           f".{name}: got ", f"{DELAYS.get(kind).__name__}.")), \
                    message
                assert "allowed:" in message
                continue
            bound = scenario.max_delay
            assert bound / dt <= MAX_TICKS, (kind, name, value)
            assert delay_ticks(bound, dt) == max(math.ceil(bound / dt - 1e-9), 0)


def test_the_refusal_names_the_field_and_the_bound():
    with pytest.raises(InputError, match=r"^delay\.tau: got 1e\+300 s: a delay bound of "
                                         r"1e\+300 s is 2e\+301 ticks of 0\.05 s; allowed: "
                                         r"at most 2\*\*53"):
        get_scenario("paper-homogeneous", delay={"kind": "constant", "tau": 1e300})
    with pytest.raises(InputError, match=r"^delay\.sound_speed: got 1e-300: a delay bound of "
                                         r"3e\+303 s"):
        get_scenario("paper-homogeneous", delay={"kind": "acoustic", "sound_speed": 1e-300})
    with pytest.raises(InputError, match=r"^delay\.tau_m(in|ax): got 1e\+300 s"):
        get_scenario("paper-homogeneous",
                     delay={"kind": "uniform", "tau_min": 1e300, "tau_max": 1e300})
    with pytest.raises(InputError, match=r"^randomisation\.tau_range: got 1e\+300 s"):
        get_scenario("paper-homogeneous",
                     randomisation={"delay_kinds": ["uniform"], "tau_range": [0.0, 1e300]})
    edge = MAX_TICKS * 0.05
    assert get_scenario("paper-homogeneous", delay={"kind": "constant", "tau": edge})
    with pytest.raises(InputError, match=r"^delay\.tau: "):
        get_scenario("paper-homogeneous", delay={"kind": "constant", "tau": edge * 1.01})


def test_a_period_past_the_bound_is_refused_and_one_past_the_episode_is_allowed():
    with pytest.raises(InputError, match=r"^scenario\.period: got 1e\+300 s, 2e\+301 ticks of "
                                         r"0\.05 s; allowed: a period of at most 2\*\*53"):
        get_scenario("paper-homogeneous", period=1e300)
    with pytest.raises(InputError, match=r"^period: got inf s, inf ticks"):
        ChannelConfig(dt=0.1, period=math.inf)
    # A period longer than the episode: every vehicle sends once, at tick 0.
    long = get_scenario("paper-homogeneous", period=1e6, duration=2.0)
    for backend in BACKENDS:
        assert held_ever(long, backend, 15)


def test_switching_dwell_times_are_bounded_by_the_tick():
    with pytest.raises(InputError, match=r"^topology\.mean_dwell: got 1e-300 s with dt 0\.05 s; "
                                         r"allowed: at least dt"):
        get_scenario("paper-homogeneous", topology={"switching": "random", "mean_dwell": 1e-300})
    # A dwell of 1e300 s: the first switch never comes (the start tick used to wrap negative,
    # switching graphs before the episode began).
    starts, _ = switching_schedule(np.random.default_rng(0), 3, 1e300, 400, 0.05)
    assert starts[0] == 0 and np.all(starts[1:] == int(TICK_CAP))
    scenario = get_scenario("paper-homogeneous", duration=2.0, topology={
        "kind": "ring", "switching": "random", "switching_pool": ["ring", "star"],
        "mean_dwell": 1e300})
    for backend in BACKENDS:
        env = AUVFormationEnv(scenario, backend=backend)
        env.reset(seed=0)
        first = env.snapshot.link_weights.copy()
        zero = {agent: np.zeros(3, dtype=np.float32) for agent in env.possible_agents}
        for _ in range(scenario.max_steps - 1):
            env.step(zero)
            np.testing.assert_array_equal(env.snapshot.link_weights, first)


def test_a_state_delay_is_bounded_in_steps_for_the_model_and_its_law():
    from auv_formation_env.baselines.heterogeneous import PaperHeterogeneous

    for value in (1e300, 1e6):
        with pytest.raises(InputError, match=r"^state_delay: got \[.*\] s, up to .* steps of "
                                             r"0\.05 s; allowed: at most 1e\+07 integration"):
            get_scenario("paper-heterogeneous", vehicle={"state_delay": [value]})
        with pytest.raises(InputError, match=r"^state_delay: got .*; allowed: at most 1e\+07 "
                                             r"control steps"):
            PaperHeterogeneous(4, state_delay=value, dt=0.05)
    assert get_scenario("paper-heterogeneous", vehicle={"state_delay": [0.5]})
