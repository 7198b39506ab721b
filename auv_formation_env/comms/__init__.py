"""Communication: topologies, delay and loss models, link processes and the timestamped channel.

What each vehicle knows of the others is what actually arrived over a slow, lossy acoustic link,
and how old it is. See :mod:`.channel` for the tick grid and its rounding rule.
"""

from .channel import Channel, ChannelConfig, ChannelView, delay_ticks, ring_ticks
from .delay import (
    DELAYS,
    LOSSES,
    AcousticDelay,
    BernoulliLoss,
    ConstantDelay,
    DelayForm,
    GilbertElliottLoss,
    LossForm,
    NoDelay,
    NoLoss,
    PerLinkDelay,
    UniformDelay,
    register_delay,
    register_loss,
)
from .links import LinkPlan, LinkTable
from .topology import LinkSet, Topology

__all__ = [
    "DELAYS",
    "LOSSES",
    "AcousticDelay",
    "BernoulliLoss",
    "Channel",
    "ChannelConfig",
    "ChannelView",
    "ConstantDelay",
    "DelayForm",
    "GilbertElliottLoss",
    "LinkPlan",
    "LinkSet",
    "LinkTable",
    "LossForm",
    "NoDelay",
    "NoLoss",
    "PerLinkDelay",
    "Topology",
    "UniformDelay",
    "delay_ticks",
    "register_delay",
    "register_loss",
    "ring_ticks",
]
