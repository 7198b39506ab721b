"""Scenario serialisation: plain dicts and TOML files, both ways.

Unknown keys are an error listing the allowed ones. The ``[delay]`` and ``[loss]`` tables hold
``kind`` and that registered model's fields; older files, which listed every kind's keys, still
load (see :func:`.sections.build_registered`). The ``[vehicle]`` table holds the parameters of
the scenario's ``model``. Older files and overrides give them as top-level keys (``lambda_v``,
``state_delay``, ``vehicles``, ...): those are moved into ``[vehicle]`` when they belong to the
model, and accepted at their default when they belong to another model (what older files held
for every model); see :func:`migrate_flat_vehicle_keys`.
"""

from __future__ import annotations

import dataclasses
import sys
from dataclasses import fields
from pathlib import Path
from typing import Any

import numpy as np

from ..comms.delay import DELAYS, LOSSES
from ..dynamics.models import MODELS, parameter_names
from ..util.atomic import atomic_write_text
from ..validation import InputError
from .reference import ReferencePath
from .scenario_spec import Scenario
from .sections import (
    FormationSpec,
    Randomisation,
    RewardWeights,
    TopologySpec,
    build_registered,
    section_dict,
)

#: Sections that are one dataclass each.
_SECTIONS = {
    "topology": TopologySpec,
    "formation": FormationSpec,
    "reference": ReferencePath,
    "rewards": RewardWeights,
    "randomisation": Randomisation,
}
#: Sections that are a registered component chosen by ``kind``.
_REGISTERED = {"delay": DELAYS, "loss": LOSSES}


def migrate_flat_vehicle_keys(data: dict) -> dict:
    """``data`` with the old top-level model parameters moved into its ``vehicle`` table."""
    model = data.get("model", "kinematic")
    if model not in MODELS:
        return data  # the Scenario names the bad model
    own = parameter_names(model)
    flat = {key for _, m in MODELS.items() for key in parameter_names(m.name)} - {"model"}
    moved = {key: data[key] for key in data if key in flat}
    if not moved:
        return data
    out = {k: v for k, v in data.items() if k not in moved}
    table = dict(out.get("vehicle") or {})
    for key, value in moved.items():
        if key in own:
            table[key] = value
            continue
        owner = next(m for _, m in MODELS.items() if key in parameter_names(m.name))
        default = next(f.default for f in fields(owner.parameters) if f.name == key)
        if not _same_value(value, default):
            raise InputError(f"{key}: got {value!r} with model {model!r}; allowed: the "
                             f"parameters of model {model!r} ({', '.join(own) or 'none'}); "
                             f"{key} belongs to model {owner.name!r}")
    out["vehicle"] = table
    return out


def _same_value(value: Any, default: Any) -> bool:
    """An old file's value equals a default (a list for a tuple, a number for a 1-tuple)."""
    if isinstance(value, list):
        value = tuple(value)
    if isinstance(default, tuple) and not isinstance(value, tuple):
        value = (value,)
    return value == default


def merge(base: dict, overrides: dict) -> dict:
    """``base`` with ``overrides``; a section given as a dict updates the base's section, except
    that a registered section whose ``kind`` changes starts afresh from the new kind's
    defaults (the old kind's fields mean nothing to it)."""
    out = dict(base)
    model_changes = "model" in overrides and overrides["model"] != base.get("model")
    for key, value in overrides.items():
        old = out.get(key)
        tables = (*_SECTIONS, *_REGISTERED, "vehicle")
        if key in tables and isinstance(value, dict) and isinstance(old, dict):
            fresh = key in _REGISTERED and value.get("kind", old.get("kind")) != old.get("kind")
            # Another model's [vehicle] keys mean nothing to the new one: it starts afresh.
            fresh = fresh or (key == "vehicle" and model_changes)
            out[key] = dict(value) if fresh else {**old, **value}
        else:
            out[key] = value
    if model_changes and "vehicle" not in overrides:
        out["vehicle"] = None  # another model: its own default parameters
    return out


def _build(cls, data: dict, where: str):
    if not isinstance(data, dict):
        raise InputError(f"{where}: got {data!r}; allowed: a table of keys")
    allowed = {f.name: f for f in fields(cls)}
    unknown = sorted(set(data) - set(allowed))
    if unknown:
        raise InputError(f"{where}: unknown key{'s' if len(unknown) > 1 else ''} "
                         f"{', '.join(unknown)}; allowed: {', '.join(allowed)}")
    kwargs = {}
    for key, value in data.items():
        if cls is Scenario and key in _REGISTERED:
            if not isinstance(value, dict) and getattr(value, "kind", None) in _REGISTERED[key]:
                kwargs[key] = value  # a model object as is; the Scenario checks its class
                continue
            value = build_registered(_REGISTERED[key], value, key)
        elif cls is Scenario and key == "vehicle" and isinstance(value, dict):
            model = data.get("model", "kinematic")
            if model not in MODELS:
                continue  # the Scenario names the bad model
            value = _build(MODELS.get(model).parameters, value, "vehicle")
        elif cls is Scenario and key in _SECTIONS:
            value = _build(_SECTIONS[key], value, key)
        elif isinstance(value, list):
            value = tuple(tuple(v) if isinstance(v, list) else v for v in value)
        kwargs[key] = value
    return cls(**kwargs)


def scenario_from_dict(data: dict) -> Scenario:
    """Build a :class:`Scenario` from plain data; unknown keys are an error listing allowed ones."""
    if isinstance(data, dict):
        data = migrate_flat_vehicle_keys(data)
    return _build(Scenario, data, "scenario")


def scenario_to_dict(scenario: Scenario) -> dict:
    """Plain data; the delay and loss sections as their kind and fields."""
    data = dataclasses.asdict(scenario)
    data["vehicle"] = dataclasses.asdict(scenario.vehicle)
    for key in _REGISTERED:
        data[key] = section_dict(getattr(scenario, key))
    if not data["observation_blocks"]:
        del data["observation_blocks"]  # none: the scenario's data as it always was
    if not data["rewards"]["extra"]:
        del data["rewards"]["extra"]  # no registered extra terms: the table as it always was
    else:
        data["rewards"]["extra"] = dict(data["rewards"]["extra"])
    return data


def _plain(value: Any) -> Any:
    """Plain TOML data: numpy scalars as Python numbers, tuples as lists, ``None`` left out."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items() if v is not None}
    if isinstance(value, (tuple, list)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def save_toml(scenario: Scenario, path: str | Path) -> None:
    """Write the scenario as TOML (atomically, with tomli-w, so any string round-trips);
    ``None`` values are left out."""
    import tomli_w

    atomic_write_text(path, tomli_w.dumps(_plain(scenario_to_dict(scenario))))


def load_toml(path: str | Path) -> Scenario:
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover
        import tomli as tomllib
    with open(path, "rb") as handle:
        try:
            data = tomllib.load(handle)
        except tomllib.TOMLDecodeError as exc:
            raise InputError(f"{path}: not valid TOML: {exc}") from None
        except UnicodeDecodeError as exc:
            raise InputError(f"{path}: byte {exc.object[exc.start]:#04x} at offset {exc.start} "
                             "is not UTF-8; allowed: a UTF-8 TOML file (TOML is UTF-8 by its "
                             "specification)") from None
    return scenario_from_dict(data)
