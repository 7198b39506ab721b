"""Every registered part on both backends: the numba backend against the numpy reference, over
every entry of every registry the per-step path reads, read when the tests are collected.

A part added as the extension guide says (a delay or loss model, a vehicle model and its action
levels, a graph kind, a link process, a formation shape, a reference path, a reward term, an
observation block, a preset) is run here on both backends without anyone editing this file,
whether it is registered by a module of the package or by a file of ``examples/extending/``
(each loaded for its own cases only, its registrations undone after): each entry becomes a
short episode of three seeded worlds with random actions, one world restarting halfway, and
every output is compared (observations, every block row, terminations, truncations, collision
flags, endings).
Results agree bit for bit, except where the part's compiled form declares a tolerance
(``agreement``: the 6-DoF and Eq. 29 fleets, whose steps call transcendental functions numba and
numpy round differently in the last bit). An entry that cannot run from its defaults declares
the settings it runs with on its register line (``example=``, the scenario section's keys).
"""

from __future__ import annotations

import importlib
import pkgutil
import runpy
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest

from auv_formation_env.backend import pick
from auv_formation_env.comms.delay import DELAYS, LOSSES
from auv_formation_env.comms.generators import KINDS as GRAPHS
from auv_formation_env.comms.switching import SWITCHING
from auv_formation_env.core.fleet import FLEETS
from auv_formation_env.core.task import ENDINGS
from auv_formation_env.core.world import BatchedWorld
from auv_formation_env.dynamics.models import MODELS
from auv_formation_env.registry import Registry
from auv_formation_env.task.formation import SHAPES
from auv_formation_env.task.observation_blocks import OBSERVATION_BLOCKS
from auv_formation_env.task.presets import PRESETS
from auv_formation_env.task.reference import KINDS as PATHS
from auv_formation_env.task.scenario import get_scenario
from auv_formation_env.task.sections import _WEIGHT_FIELDS
from auv_formation_env.task.terms import REWARD_TERMS

pytest.importorskip("numba")
import auv_formation_env

EXAMPLES = sorted((Path(__file__).resolve().parents[2] / "examples" / "extending").glob("*.py"))
#: The registries the per-step path reads.
PER_STEP = (DELAYS, LOSSES, GRAPHS, SWITCHING, SHAPES, PATHS, REWARD_TERMS, OBSERVATION_BLOCKS,
            FLEETS, MODELS)
#: Layers that register no part (and import the optional extras).
_NO_PARTS = ("auv_formation_env.app", "auv_formation_env.visual", "auv_formation_env.learning",
             "auv_formation_env.torchrl", "auv_formation_env.__main__")


def import_the_package():
    """Every module of the package below the app layers (so that every part a module
    registers is in the registries), and the modules imported."""
    modules = []
    for info in pkgutil.walk_packages(auv_formation_env.__path__, "auv_formation_env."):
        if not info.name.startswith(_NO_PARTS):
            modules.append(importlib.import_module(info.name))
    return modules


@contextmanager
def loaded(path: Path | None):
    """The parts the example file ``path`` registers, registered while the block runs."""
    if path is None:
        yield
        return
    before = [set(r.names()) for r in PER_STEP]
    try:
        runpy.run_path(str(path), run_name=f"example_{path.stem}")
        yield
    finally:
        for registry, names in zip(PER_STEP, before, strict=True):
            for name in set(registry.names()) - names:
                registry.unregister(name)

BASE = dict(model="kinematic", n_followers=4, topology={"kind": "ring"}, neighbour_slots=4,
            region_radius=1e6, terminate_on_collision=False, duration=6.0)


def section(registry: Registry, name: str, key: str = "kind") -> dict:
    """The scenario section that selects ``name``, with the settings it was registered to run
    with (``register(..., example=...)``)."""
    return {key: name, **registry.example(name)}


def term_weights(name: str) -> dict:
    if name in _WEIGHT_FIELDS:
        return {"rewards": {name: 1.0}}
    return {"rewards": {"extra": {name: 1.0}}}


#: (registry, id, scenario overrides) for every entry of every registry on the per-step path.
def cases():
    out = []
    for name in DELAYS:
        out.append(("delay", name, {"delay": section(DELAYS, name)}))
    for name in LOSSES:
        out.append(("loss", name, {"loss": section(LOSSES, name)}))
    for name in GRAPHS:
        topology = section(GRAPHS, name)
        out.append(("graph", name, {"topology": topology,
                                    "n_followers": topology.pop("n_followers", 4)}))
    for name in SWITCHING:
        out.append(("switching", name, {"topology": {"kind": "ring", "mean_dwell": 1.0,
                                                     **section(SWITCHING, name, "switching")}}))
    for name in SHAPES:
        out.append(("shape", name, {"formation": section(SHAPES, name, "shape")}))
    for name in PATHS:
        out.append(("path", name, {"reference": section(PATHS, name)}))
    for name in REWARD_TERMS:
        out.append(("term", name, term_weights(name)))
    for name in OBSERVATION_BLOCKS:
        out.append(("block", name, {"observation_blocks": [name]}))
    for name in FLEETS:
        for level in MODELS.get(name).action_levels:
            extra = {"initial_speed": 1.5} if name == "fossen6dof" else {}
            out.append(("model", f"{name}-{level}", {"model": name, "action_level": level,
                                                     **extra}))
    for name in PRESETS:
        out.append(("preset", name, None))
    return out


def all_cases():
    """The package's cases, then each example file's own (its registrations undone)."""
    import_the_package()
    out = [(None, *case) for case in cases()]
    known = {(r, n) for _, r, n, _ in out}
    for path in EXAMPLES:
        with loaded(path):
            out += [(path, r, n, o) for r, n, o in cases() if (r, n) not in known]
    return out


CASES = all_cases()


def run(scenario, backend, steps=40):
    """Three worlds, seeded, random actions; world 1 restarts halfway. Every per-step output."""
    world = BatchedWorld(scenario, batch=3, backend=backend)
    out = [world.reset(11)]
    rng = np.random.default_rng(5)
    for k in range(steps):
        if k == steps // 2:
            world.reset_worlds([1], [99])
        r = world.step(rng.uniform(-1, 1, (3, world.n_agents, 3)))
        ended = np.array([ENDINGS.index(e or "running") for e in r.ended_by])
        out += [r.observation, np.moveaxis(r.block, 0, -1), r.terminated[:, None],
                r.truncated[:, None], r.collision, ended[:, None]]
    return np.concatenate([np.asarray(o, dtype=float).reshape(3, -1) for o in out], axis=1)


def tolerance(scenario) -> float:
    """The agreement the fleet's compiled form declares (0: bit for bit)."""
    return float(getattr(pick(FLEETS.forms(scenario.model), "numba", "fleet"), "agreement",
                         0.0))


@pytest.mark.parametrize("path, registry, name, overrides", CASES,
                         ids=[f"{r}:{n}" for _, r, n, _ in CASES])
def test_every_registered_part_runs_the_same_on_both_backends(path, registry, name, overrides):
    with loaded(path):
        if registry == "preset":
            scenario = get_scenario(name, duration=3.0)
        else:
            scenario = get_scenario("paper-homogeneous", **{**BASE, **overrides})
        expected, got = run(scenario, "numpy"), run(scenario, "numba")
        tol = tolerance(scenario)
    if tol == 0.0:  # bit for bit: the sign of a zero included
        np.testing.assert_array_equal(got.view(np.int64), expected.view(np.int64))
    else:
        np.testing.assert_allclose(got, expected, rtol=tol, atol=tol)


@pytest.mark.parametrize("path", [None, *EXAMPLES], ids=lambda p: p.stem if p else "package")
def test_a_term_of_weight_one_changes_the_reward(path):
    """The term cases above exercise each term: with its weight at 1 it is not 0 everywhere
    (else a term that ignored its inputs on one backend would pass)."""
    with loaded(path):
        check_every_term_moves()


def test_the_examples_add_one_part_each_and_are_run():
    """Each file of examples/extending/ registers at least one part, and its cases are above."""
    assert EXAMPLES, "examples/extending/ is empty"
    for path in EXAMPLES:
        assert any(p == path for p, *_ in CASES), f"{path.name} registers nothing"


def check_every_term_moves():
    for name in REWARD_TERMS:
        scenario = get_scenario("paper-homogeneous", **{**BASE, **term_weights(name),
                                                        "near_miss_distance": 40.0,
                                                        "collision_distance": 20.0,
                                                        "success_threshold": 50.0})
        world = BatchedWorld(scenario, batch=2, backend="numba")
        world.reset(3)
        rng = np.random.default_rng(1)
        row = world.task.row(name)
        seen = [world.step(rng.uniform(-1, 1, (2, world.n_agents, 3))).block[row]
                for _ in range(5)]
        assert np.any(np.stack(seen) != 0.0), name


#: Registries not on the per-step path (what they build is checked where it is used).
NOT_PER_STEP = {"vehicle", "baseline", "policy", "scenario.model"}


def test_every_registry_of_the_package_is_covered():
    """A registry added to the package must be added to :func:`cases` or to NOT_PER_STEP (the
    vehicle models' registry is covered through FLEETS, which shares its name)."""
    found = {}
    for info in pkgutil.walk_packages(auv_formation_env.__path__, "auv_formation_env."):
        if info.name.startswith("auv_formation_env.torchrl") or info.name.endswith("__main__"):
            continue
        try:
            module = importlib.import_module(info.name)
        except ImportError:
            continue  # an optional extra
        for value in vars(module).values():
            if isinstance(value, Registry):
                found[id(value)] = value
    covered = {id(r) for r in PER_STEP}
    missing = sorted(r.what for i, r in found.items()
                     if i not in covered and r.what not in NOT_PER_STEP)
    assert not missing, f"registries not run on both backends: {missing}"
