"""A permutation-invariant features extractor for SB3 policies: one network for every team size.

The observation is the own-vehicle block followed by K neighbour slots (``ObservationLayout``).
:class:`SlotSetExtractor` reads K from the observation's length, so the same weights act on any K:

1. **Scaling** (K-invariant, fixed, no statistics): each field is divided by a physical scale
   chosen per field name (below), shared by every slot, and clamped to +-``CLAMP``.
2. **Per-slot encoding**: one shared network phi maps each slot's scaled fields, plus four derived
   vectors computed from the same fields (below), to ``hidden`` features.
3. **Masked pooling** over the valid slots only: the mean and the element-wise maximum, and
   optionally (``pools``) the sum, divided by a fixed :data:`SUM_SCALE`: the degree-aware pool
   Eq. 16's sum over neighbours needs, which a mean and a max cannot form on dense graphs. An
   invalid slot's content is replaced by zeros before phi and left out of every pool, so it has
   no effect whatever it holds; a slot order has none either (the float sums aside).
4. The pooled features, log(1 + valid slots) and an encoding of the own block are concatenated.

Derived per-slot vectors (what Eq. 16, its symmetric form and the predictor combine; the network
still learns how): the formation error to the sender extrapolated by the message age
(sender position at send time + velocity x age - own position now, less the offset difference),
the same error at the send time (both positions then), and the velocity differences with the own
velocity now and at the send time. Own block: the velocity error to f(t) besides the fields.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from ..task.observation import OWN_FIELDS, SLOT_FIELDS, ObservationLayout
from ..validation import InputError

#: Scaled values are clamped to this magnitude (a follower 100 m off its slot reads like 50 m).
CLAMP = 10.0
#: Physical scale per field: m for positions and offsets, m/s for velocities, s for ages,
#: m/s^2 for f', rad or rad/s for angles and rates; 1 for flags, weights and unit vectors.
#: Chosen from the presets: 5 m formation spacing and +-8 m starts, 5 m/s reference speed,
#: delays up to 1.5 s.
OWN_SCALES = {
    "own_velocity": 5.0, "own_depth": 10.0, "own_heading": 1.0, "own_pitch": 1.0,
    "own_surge": 5.0, "own_yaw_rate": 1.0, "own_pitch_rate": 1.0, "own_offset": 10.0,
    "reference_velocity": 5.0, "reference_acceleration": 1.0,
}
SLOT_SCALES = {
    "valid": 1.0, "age": 1.0, "is_leader": 1.0, "weight": 1.0, "relative_position": 10.0,
    "velocity": 5.0, "offset": 10.0, "own_relative_position_at_send": 10.0,
    "own_velocity_at_send": 5.0, "reference_velocity_at_send": 5.0,
}
#: Scales of the derived vectors: formation errors (m) and velocity differences (m/s).
ERROR_SCALE = 5.0
VELOCITY_ERROR_SCALE = 2.0
#: The sum pool is divided by this (a typical in-degree), so its features start near the mean's.
SUM_SCALE = 4.0
#: The pools :class:`SlotSetExtractor` can concatenate, in this order.
POOLS = ("mean", "max", "sum")
class _SigmoidTanh(torch.autograd.Function):
    """tanh(x) as 2 sigmoid(2x) - 1, with the derivative 1 - y^2 from the saved output."""

    @staticmethod
    def forward(ctx, x):
        y = torch.sigmoid(x * 2.0).mul_(2.0).sub_(1.0)
        ctx.save_for_backward(y)
        return y

    @staticmethod
    def backward(ctx, grad):
        (y,) = ctx.saved_tensors
        return grad * (1.0 - y * y)


class FastTanh(nn.Module):
    """tanh, computed as 2 sigmoid(2x) - 1: the same function to float32 rounding (within
    2e-7 here), twice as fast on this CPU (0.60 against 1.16 ms per 262,144 values, one thread:
    torch's tanh is the costliest op of these small networks)."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return _SigmoidTanh.apply(x)


#: Activations of phi and the own encoding (and, through :func:`policy_kwargs`, of the heads):
#: tanh (the shipped v1 networks'), fast_tanh (the same function, cheaper), and the cheaper
#: but differently shaped softsign and relu (each learned worse than tanh here at 1 M steps).
ACTIVATIONS = {"tanh": nn.Tanh, "fast_tanh": FastTanh, "softsign": nn.Softsign,
               "relu": nn.ReLU}


def _scale_vector(spec, scales: dict[str, float]) -> np.ndarray:
    """One scale per entry of a field spec; a field without a scale is an error, so a change of
    the observation layout cannot slip through unscaled."""
    missing = [name for name, _ in spec if name not in scales]
    if missing:
        raise InputError(f"extractor scales: no scale for fields {missing}; allowed: the fields "
                         f"of ObservationLayout, {[name for name, _ in spec]}")
    return np.concatenate([np.full(size, scales[name]) for name, size in spec])


def slots_of(length: int) -> ObservationLayout:
    """The layout of an observation of ``length`` entries: K = (length - own) / slot."""
    probe = ObservationLayout(0)
    k, rest = divmod(length - probe.own_size, probe.slot_size)
    if rest or k < 0:
        raise InputError(f"observation: got length {length}; allowed: {probe.own_size} + "
                         f"{probe.slot_size} K for K = 0, 1, 2, ...")
    return ObservationLayout(k)


class SlotSetExtractor(BaseFeaturesExtractor):
    """See the module docstring. ``features_dim = (1 + len(pools)) * hidden + 1``.

    Args:
        observation_space: the training VecEnv's space (any K; only its length is checked).
        hidden: width of phi, of the pooled features and of the own encoding.
        pools: which of :data:`POOLS` to concatenate (the shipped v1 networks: mean and max).
        activation: a name of :data:`ACTIVATIONS`.
    """

    def __init__(self, observation_space: gym.spaces.Box, hidden: int = 64,
                 pools: tuple[str, ...] = ("mean", "max"), activation: str = "tanh"):
        if activation not in ACTIVATIONS:
            raise InputError(f"activation: got {activation!r}; allowed: "
                             f"{', '.join(ACTIVATIONS)}")
        pools = tuple(pools)
        if not pools or any(p not in POOLS for p in pools) or len(set(pools)) != len(pools):
            raise InputError(f"pools: got {pools!r}; allowed: distinct names of {POOLS}")
        super().__init__(observation_space, features_dim=(1 + len(pools)) * hidden + 1)
        self.pools = tuple(p for p in POOLS if p in pools)
        slots_of(int(observation_space.shape[-1]))
        layout = ObservationLayout(0)
        self.own_size, self.slot_size = layout.own_size, layout.slot_size
        own, slot = layout.own, layout.slot
        self._own = {name: own[name] for name in ("own_velocity", "own_offset",
                                                  "reference_velocity")}
        self._slot = slot
        self.register_buffer("own_scale", torch.as_tensor(
            _scale_vector(OWN_FIELDS, OWN_SCALES), dtype=torch.float32))
        self.register_buffer("slot_scale", torch.as_tensor(
            _scale_vector(SLOT_FIELDS, SLOT_SCALES), dtype=torch.float32))
        slot_in = self.slot_size + 12
        act = ACTIVATIONS[activation]
        self.phi = nn.Sequential(nn.Linear(slot_in, hidden), act(),
                                 nn.Linear(hidden, hidden), act())
        self.own_net = nn.Sequential(nn.Linear(self.own_size + 3, hidden), act())

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        obs = torch.nan_to_num(observations.float())
        batch = obs.shape[:-1]
        k = slots_of(obs.shape[-1]).slots
        own = obs[..., :self.own_size]
        slots = obs[..., self.own_size:].reshape(*batch, k, self.slot_size)
        valid = slots[..., self._slot["valid"].start] > 0.5
        slots = torch.where(valid[..., None], slots, torch.zeros_like(slots))

        o, s = self._own, self._slot
        own_velocity = own[..., o["own_velocity"]]
        own_offset = own[..., o["own_offset"]][..., None, :]
        relative = slots[..., s["relative_position"]]
        velocity = slots[..., s["velocity"]]
        age = slots[..., s["age"]]
        offset_gap = slots[..., s["offset"]] - own_offset
        predicted = relative + velocity * age - offset_gap
        at_send = relative - slots[..., s["own_relative_position_at_send"]] - offset_gap
        derived = torch.cat((predicted / ERROR_SCALE, at_send / ERROR_SCALE,
                             (velocity - own_velocity[..., None, :]) / VELOCITY_ERROR_SCALE,
                             (velocity - slots[..., s["own_velocity_at_send"]])
                             / VELOCITY_ERROR_SCALE), dim=-1)
        slot_in = torch.cat((slots / self.slot_scale, derived), dim=-1).clamp(-CLAMP, CLAMP)
        slot_in = torch.where(valid[..., None], slot_in, torch.zeros_like(slot_in))
        encoded = self.phi(slot_in)

        mask = valid[..., None]
        count = valid.sum(dim=-1, keepdim=True).float()
        total = torch.where(mask, encoded, torch.zeros_like(encoded)).sum(dim=-2)
        mean = total / count.clamp(min=1.0)
        peak = torch.where(mask, encoded, torch.full_like(encoded, -2.0)).amax(dim=-2) \
            if k else torch.zeros_like(mean)
        peak = torch.where(count > 0, peak, torch.zeros_like(peak))

        own_error = (own_velocity - own[..., o["reference_velocity"]]) / VELOCITY_ERROR_SCALE
        own_in = torch.cat((own / self.own_scale, own_error), dim=-1).clamp(-CLAMP, CLAMP)
        pooled = {"mean": mean, "max": peak, "sum": total / SUM_SCALE}
        return torch.cat((self.own_net(own_in), *(pooled[p] for p in self.pools),
                          torch.log1p(count)), dim=-1)


def policy_kwargs(hidden: int = 64, net_arch: list[int] | None = None,
                  pools: tuple[str, ...] = ("mean", "max"), activation: str = "tanh") -> dict:
    """SB3 ``policy_kwargs`` for a PPO ``MlpPolicy`` on :class:`SlotSetExtractor` (the heads
    use the same activation)."""
    arch = list(net_arch or [64, 64])
    extractor: dict = {"hidden": hidden}
    if tuple(pools) != ("mean", "max"):
        extractor["pools"] = tuple(pools)
    extra: dict = {}
    if activation != "tanh":
        extractor["activation"] = activation
        extra["activation_fn"] = ACTIVATIONS[activation]
    return {"features_extractor_class": SlotSetExtractor,
            "features_extractor_kwargs": extractor, **extra,
            "net_arch": {"pi": arch, "vf": arch}}
