"""A delay model, added as a user adds one: messages relayed through a surface buoy.

Each message goes up to the buoy and down again (twice the link's length at the speed of sound)
and waits at the buoy for its forwarding time plus a uniform jitter. It is a
:class:`~auv_formation_env.comms.delay.DelayForm` like every delay model, so both backends' channels
run it; the agreement tests run it on both (``tests/kernels/test_agreement_over_registries.py``
loads every file of this folder).
"""

from dataclasses import dataclass

from auv_formation_env.comms import register_delay
from auv_formation_env.comms.delay import DelayForm
from auv_formation_env.validation import nonneg, positive


@register_delay
@dataclass(frozen=True)
class RelayDelay:
    """Buoy relay: ``forward + jitter U + 2 distance / sound_speed`` (s)."""

    forward: float = 0.2  # s, the buoy's forwarding time
    jitter: float = 0.3  # s, the spread of its queueing time
    sound_speed: float = 1500.0  # m/s
    max_range: float = 1000.0  # m; farther messages are lost
    kind = "relay"

    def __post_init__(self) -> None:
        nonneg("RelayDelay", "forward", self.forward)
        nonneg("RelayDelay", "jitter", self.jitter)
        positive("RelayDelay", "sound_speed", self.sound_speed)
        positive("RelayDelay", "max_range", self.max_range)

    @property
    def max_delay(self) -> float:
        return self.forward + self.jitter + 2.0 * self.max_range / self.sound_speed  # s

    def form(self) -> DelayForm:
        return DelayForm(fixed=self.forward, span=self.jitter, inv_speed=2.0 / self.sound_speed,
                         range_limit=self.max_range)
