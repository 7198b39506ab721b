"""Communication: topologies, delay and loss models, and the timestamped channel.

What each vehicle knows of the others is what actually arrived over a slow, lossy acoustic link,
and how old it is. See :mod:`.channel` for the tick grid and its rounding rule.
"""

from .channel import Channel, ChannelConfig, ChannelView, delay_ticks
from .delay import (
    AcousticDelay,
    BernoulliLoss,
    ConstantDelay,
    GilbertElliottLoss,
    NoDelay,
    NoLoss,
    PerLinkDelay,
    UniformDelay,
)
from .switching import (
    ProximityLinks,
    RandomSwitching,
    StaticLinks,
    SwitchingLinks,
    SwitchingSchedule,
)
from .topology import LinkSet, Topology

__all__ = [
    "AcousticDelay",
    "BernoulliLoss",
    "Channel",
    "ChannelConfig",
    "ChannelView",
    "ConstantDelay",
    "GilbertElliottLoss",
    "LinkSet",
    "NoDelay",
    "NoLoss",
    "PerLinkDelay",
    "ProximityLinks",
    "RandomSwitching",
    "StaticLinks",
    "SwitchingLinks",
    "SwitchingSchedule",
    "Topology",
    "UniformDelay",
    "delay_ticks",
]
