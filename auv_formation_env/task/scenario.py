"""Scenarios: frozen, validated configuration of one formation-control task, with named presets.

This module gathers the public names of the scenario modules, which users and the package import
from here: the sections (:mod:`.sections`), the scenario (:mod:`.scenario_spec`), serialisation
(:mod:`.scenario_io`) and the presets (:mod:`.presets`). The delay and loss sections are the
registered comms models (:data:`DELAYS`, :data:`LOSSES`).
"""

from __future__ import annotations

from ..comms.delay import DELAYS, LOSSES
from ..comms.generators import KINDS as TOPOLOGY_KINDS
from ..dynamics.models import ACTION_LEVELS, MODELS
from .presets import PAPER_HOMOGENEOUS, PRESETS, get_scenario
from .scenario_io import load_toml, save_toml, scenario_from_dict, scenario_to_dict
from .scenario_spec import (
    CHANNEL_MEMORY_LIMIT,
    LIMITS,
    MAX_FOLLOWERS,
    MAX_STEPS,
    PER_FOLLOWER,
    Scenario,
    channel_bytes_per_tick,
    channel_ticks,
)
from .sections import FormationSpec, Randomisation, RewardWeights, TopologySpec

__all__ = [
    "ACTION_LEVELS", "CHANNEL_MEMORY_LIMIT", "DELAYS", "LIMITS", "LOSSES", "MAX_FOLLOWERS",
    "MAX_STEPS", "MODELS", "PAPER_HOMOGENEOUS", "PER_FOLLOWER", "PRESETS", "TOPOLOGY_KINDS",
    "FormationSpec", "Randomisation", "RewardWeights", "Scenario", "TopologySpec",
    "channel_bytes_per_tick", "channel_ticks", "get_scenario", "load_toml", "save_toml",
    "scenario_from_dict", "scenario_to_dict",
]
