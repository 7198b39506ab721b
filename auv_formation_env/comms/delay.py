"""Delay and loss models of acoustic links, drawn per directed link and per message.

Each model is a frozen, validated dataclass that the batched channel reads through one small
form, so that the worlds of one batch can run different models in one vectorised step:

- a delay model gives a :class:`DelayForm`: ``d = fixed + span * U + distance / sound_speed``,
  with U ~ U[0, 1) drawn per message or once per link and episode;
- a loss model gives a :class:`LossForm`: a two-state Gilbert-Elliott chain per link. Bernoulli
  loss is the chain that never leaves its good state.

The draws are counter-based (:mod:`.random`): delays and losses come from separate streams, so
changing one model never changes the other's draws, and a link's draws do not depend on whether
it sent or on which other worlds share the batch.

Units: seconds, metres, bits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from ..registry import Registry
from ..validation import InputError, nonneg, positive, probability

#: How the uniform part of a delay is drawn.
PER_MESSAGE, PER_LINK = "message", "link"
#: Probability per tick of leaving the lossy (bad) state of the drawn bursty channel
#: (``GilbertElliottLoss.with_mean``): a mean burst of 1 / 0.3 = 3.3 ticks (chosen; acoustic
#: fades last a few packets).
BURST_EXIT = 0.3


def _delay_bounds(owner: str, tau_min: float, tau_max: float) -> None:
    nonneg(owner, "tau_min", tau_min)
    nonneg(owner, "tau_max", tau_max)
    if tau_min > tau_max:
        raise InputError(f"{owner}.tau_min: got {tau_min} > tau_max {tau_max}; allowed: "
                         "tau_min <= tau_max")


@dataclass(frozen=True)
class DelayForm:
    """``delay = fixed + span * U + distance * inv_speed`` (s); messages to vehicles farther than
    ``range_limit`` (m) are lost. ``draw`` is PER_MESSAGE or PER_LINK (U fixed per link and
    episode)."""

    fixed: float = 0.0
    span: float = 0.0
    draw: str = PER_MESSAGE
    inv_speed: float = 0.0
    range_limit: float = math.inf


@dataclass(frozen=True)
class LossForm:
    """A Gilbert-Elliott chain per link: per-tick transition probabilities and the drop
    probability in each state; the first state is drawn from the chain's stationary law."""

    p_good_to_bad: float = 0.0
    p_bad_to_good: float = 1.0
    loss_good: float = 0.0
    loss_bad: float = 0.0

    @property
    def stationary_bad(self) -> float:
        return self.p_good_to_bad / (self.p_good_to_bad + self.p_bad_to_good)


# --- delays -------------------------------------------------------------------------------

@dataclass(frozen=True)
class NoDelay:
    """Every message arrives at the tick it is sent."""

    kind = "none"

    @property
    def max_delay(self) -> float:
        return 0.0

    def form(self) -> DelayForm:
        return DelayForm()

    @classmethod
    def with_bound(cls, tau: float) -> NoDelay:
        """Drawn under randomisation: the drawn bound is ignored."""
        return cls()


@dataclass(frozen=True)
class ConstantDelay:
    """Every message takes ``tau`` seconds (the paper's §4.1 uses tau = 0.5 s)."""

    tau: float = 0.5
    kind = "constant"

    def __post_init__(self) -> None:
        nonneg("ConstantDelay", "tau", self.tau)

    @property
    def max_delay(self) -> float:
        return float(self.tau)

    def form(self) -> DelayForm:
        return DelayForm(fixed=float(self.tau))

    @classmethod
    def with_bound(cls, tau: float) -> ConstantDelay:
        """Drawn under randomisation (``Randomisation.tau_range``): tau is the drawn bound."""
        return cls(tau)


@dataclass(frozen=True)
class _BoundedDelay:
    """Delays drawn from U[tau_min, tau_max] (s): validation and the bound they share."""

    tau_min: float = 0.0
    tau_max: float = 1.0

    def __post_init__(self) -> None:
        _delay_bounds(type(self).__name__, self.tau_min, self.tau_max)

    @property
    def max_delay(self) -> float:
        return float(self.tau_max)

    @classmethod
    def with_bound(cls, tau: float):
        """Drawn under randomisation: U[0, tau] with tau the drawn bound."""
        return cls(0.0, tau)


@dataclass(frozen=True)
class UniformDelay(_BoundedDelay):
    """Bounded time-varying delay: each message draws tau ~ U[tau_min, tau_max] (the paper's
    assumption 0 < tau_ij(t) <= tau_0 of §3.1)."""

    kind = "uniform"

    def form(self) -> DelayForm:
        return DelayForm(fixed=float(self.tau_min), span=float(self.tau_max - self.tau_min))


@dataclass(frozen=True)
class PerLinkDelay(_BoundedDelay):
    """A constant delay per directed link, drawn once per episode from U[tau_min, tau_max]."""

    kind = "per_link"

    def form(self) -> DelayForm:
        return DelayForm(fixed=float(self.tau_min), span=float(self.tau_max - self.tau_min),
                         draw=PER_LINK)


@dataclass(frozen=True)
class AcousticDelay:
    """Propagation plus transmission plus processing: d = r / c + bits / rate + processing.

    Attributes:
        sound_speed: speed of sound in sea water (m/s); 1,500 m/s is the usual round figure
            (it varies from about 1,450 to 1,550 m/s with temperature, salinity and depth).
        message_bits: message size (bits); 256 bits hold six float32 state values, a time stamp and
            an id.
        bit_rate: modem bit rate (bit/s); 5,400 bit/s is the WHOI Micro-Modem's PSK rate
            (Freitag et al., OCEANS 2005; its FH-FSK mode is 80 bit/s).
        processing: fixed encode, decode and scheduling time (s).
        max_range: acoustic range (m); messages to vehicles farther than this are lost. It also
            bounds the delay, and so the channel's memory.
    """

    sound_speed: float = 1500.0
    message_bits: float = 256.0
    bit_rate: float = 5400.0
    processing: float = 0.05
    max_range: float = 3000.0
    kind = "acoustic"

    def __post_init__(self) -> None:
        for name in ("sound_speed", "bit_rate", "max_range"):
            positive("AcousticDelay", name, getattr(self, name))
        nonneg("AcousticDelay", "message_bits", self.message_bits)
        nonneg("AcousticDelay", "processing", self.processing)

    @property
    def fixed_delay(self) -> float:
        return self.message_bits / self.bit_rate + self.processing

    @property
    def max_delay(self) -> float:
        return self.max_range / self.sound_speed + self.fixed_delay

    def form(self) -> DelayForm:
        return DelayForm(fixed=float(self.fixed_delay), inv_speed=1.0 / self.sound_speed,
                         range_limit=float(self.max_range))


@runtime_checkable
class DelayModel(Protocol):
    """What the channel reads of a delay model. A model that can be drawn per episode
    (``Randomisation.delay_kinds``) also has a classmethod ``with_bound(tau)`` (s)."""

    kind: str

    @property
    def max_delay(self) -> float: ...

    def form(self) -> DelayForm: ...


# --- losses -------------------------------------------------------------------------------

@dataclass(frozen=True)
class NoLoss:
    """Every message is delivered."""

    kind = "none"

    @property
    def mean_loss(self) -> float:
        return 0.0

    def form(self) -> LossForm:
        return LossForm()


@dataclass(frozen=True)
class BernoulliLoss:
    """Each message is dropped independently with probability ``p``."""

    p: float = 0.0
    kind = "bernoulli"

    def __post_init__(self) -> None:
        probability("BernoulliLoss", "p", self.p)

    @property
    def mean_loss(self) -> float:
        return float(self.p)

    def form(self) -> LossForm:
        return LossForm(loss_good=float(self.p), loss_bad=float(self.p))

    @classmethod
    def with_mean(cls, mean: float) -> BernoulliLoss:
        """Drawn under randomisation (``Randomisation.loss_range``): p is the drawn mean."""
        return cls(mean)


@dataclass(frozen=True)
class GilbertElliottLoss:
    """Bursty loss: a two-state Markov chain per directed link (Gilbert 1960, Elliott 1963).

    The chain steps once per tick; a message sent in the good state is lost with probability
    ``loss_good``, in the bad state with ``loss_bad``. The initial state is drawn from the chain's
    stationary distribution. Mean burst length is 1 / p_bad_to_good ticks.

    Attributes:
        p_good_to_bad: transition probability per tick from good to bad.
        p_bad_to_good: transition probability per tick from bad to good.
        loss_good: drop probability in the good state.
        loss_bad: drop probability in the bad state.
    """

    p_good_to_bad: float = 0.05
    p_bad_to_good: float = 0.3
    loss_good: float = 0.0
    loss_bad: float = 1.0
    kind = "gilbert_elliott"

    def __post_init__(self) -> None:
        for name in ("p_good_to_bad", "p_bad_to_good", "loss_good", "loss_bad"):
            probability("GilbertElliottLoss", name, getattr(self, name))
        if self.p_good_to_bad + self.p_bad_to_good == 0:
            raise InputError("GilbertElliottLoss: p_good_to_bad + p_bad_to_good is 0; allowed: "
                             "a chain that can move (their sum > 0)")

    @property
    def stationary_bad(self) -> float:
        return self.p_good_to_bad / (self.p_good_to_bad + self.p_bad_to_good)

    @property
    def mean_loss(self) -> float:
        bad = self.stationary_bad
        return bad * self.loss_bad + (1 - bad) * self.loss_good

    def form(self) -> LossForm:
        return LossForm(float(self.p_good_to_bad), float(self.p_bad_to_good),
                        float(self.loss_good), float(self.loss_bad))

    @classmethod
    def with_mean(cls, mean: float) -> GilbertElliottLoss:
        """A channel (every packet lost in the bad state, none in the good one) whose stationary
        loss, p_gb / (p_gb + p_bg), equals ``mean``, left at BURST_EXIT per tick."""
        return cls(p_good_to_bad=mean * BURST_EXIT / (1.0 - mean), p_bad_to_good=BURST_EXIT,
                   loss_good=0.0, loss_bad=1.0)


@runtime_checkable
class LossModel(Protocol):
    """What the channel reads of a loss model. A model that can be drawn per episode
    (``Randomisation.loss_kinds``) also has a classmethod ``with_mean(p)``."""

    kind: str

    @property
    def mean_loss(self) -> float: ...

    def form(self) -> LossForm: ...


# --- registries: a scenario's [delay] and [loss] sections build these by kind ---------------

#: Delay models by kind; ``register_delay(MyDelay)`` adds one (its ``kind`` is the name).
DELAYS: Registry[type] = Registry("delay.kind", DelayModel)
#: Loss models by kind.
LOSSES: Registry[type] = Registry("loss.kind", LossModel)


def register_delay(cls: type) -> type:
    """Register a delay model class under its ``kind`` (usable as a class decorator)."""
    return DELAYS.register(cls.kind, cls)


def register_loss(cls: type) -> type:
    """Register a loss model class under its ``kind`` (usable as a class decorator)."""
    return LOSSES.register(cls.kind, cls)


for _cls in (NoDelay, ConstantDelay, UniformDelay, PerLinkDelay, AcousticDelay):
    register_delay(_cls)
for _cls in (NoLoss, BernoulliLoss, GilbertElliottLoss):
    register_loss(_cls)


def drawable(registry: Registry, hook: str) -> tuple[str, ...]:
    """The kinds of ``registry`` that randomisation can draw (they have the classmethod
    ``hook``: ``with_bound`` for delays, ``with_mean`` for losses)."""
    return tuple(name for name, cls in registry.items() if hasattr(cls, hook))
