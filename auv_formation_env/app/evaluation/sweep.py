"""What a sweep is: its jobs (one per policy, scenario, delay, topology and seed), the cells
the report averages over, the units of work that run as one batch, and the checks made before
anything runs.
"""

from __future__ import annotations

import itertools
import math
import os
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...validation import InputError

COLUMNS = (
    "job", "policy", "scenario", "delay", "topology", "seed", "formation_error",
    "final_formation_error", "max_formation_error", "settling_time", "success",
    "control_energy", "min_separation", "collision_steps", "ended_by", "end_time", "steps",
    "delay_kind", "delay_bound", "loss_rate", "graph", "margin",
)
# How an episode ended: the CSV's ``ended_by`` is one of core.task.ENDINGS' names after
# "running"; only "horizon" episodes enter the cell means of the formation error, settling
# time and energy, the others are counted apart.

#: The delay setting that keeps each scenario's own delay and loss model, randomisation included
#: (for example ``paper-random-delay``: a delay model and bound drawn per episode from the seed).
SCENARIO_DELAY = "scenario"

#: Files of a sweep folder: the result, the rows appended while it runs, and what the sweep is.
EPISODES = "episodes.csv"
WORKING = "episodes.partial.csv"
MANIFEST = "manifest.json"
#: One line per finished row, ``job digest`` (SHA-256 of the row's CSV line, 16 hex digits),
#: appended with the rows; ``--resume`` keeps a row only when its line matches (see
#: ``store.read_rows``). The manifest names it (``row_digests``).
DIGESTS = "episodes.digests"
#: Version of the manifest's layout (raise it when the manifest's keys change).
MANIFEST_FORMAT = 1

#: Worker processes allowed per core. Cells are CPU-bound, so more than one per core gains nothing;
#: the margin leaves room for cores that idle on I/O, and stops ``--workers 10000`` from forking the
#: machine to a halt.
WORKERS_PER_CORE = 4


#: Most episodes (jobs) one sweep may hold: policies x scenarios x delays x topologies x seeds.
#: Checked first, from the lengths alone (``seeds`` may be a ``range``, never listed), so a sweep
#: of 10**8 seeds is refused at once. A sweep keeps its finished rows in memory and one CSV row
#: per job on disk (about 300 bytes): at the bound, some 0.3 GB of CSV and about 1.5 GB of rows.
MAX_JOBS = 1_000_000
#: Seeds are numpy SeedSequence entropy: integers in 0 .. 2**63 - 1 (``core.seeding``).
SEED_BOUND = 2**63


def max_workers() -> int:
    """The most worker processes :func:`evaluate` starts: ``WORKERS_PER_CORE`` per core."""
    return WORKERS_PER_CORE * (os.cpu_count() or 1)


def delay_label(delay) -> str:
    return delay if delay == SCENARIO_DELAY else f"{delay:g}"


def _job_id(policy: str, scenario: str, topology: str, delay, seed: int) -> str:
    return f"{policy}|{scenario}|{topology}|tau={delay_label(delay)}|seed={seed}"


def _duplicates(values, key=lambda v: v) -> list:
    seen, out = set(), []
    for value in values:
        k = key(value)
        if k in seen and value not in out:
            out.append(value)
        seen.add(k)
    return out


@dataclass(frozen=True)
class Sweep:
    """What to evaluate. ``delays`` are constant delays (s), or "scenario" for each scenario's own
    delay and loss models (random ones included); ``topologies`` are graph kinds; ``seeds`` are
    distinct non-negative integers; ``overrides`` are scenario fields applied to every scenario."""

    policies: tuple[str, ...] = ("paper-consensus", "paper-consensus:symmetric",
                                 "leader-follower", "predictor", "random", "zero", "ppo-generalist")
    scenarios: tuple[str, ...] = ("paper-homogeneous", "paper-remus")
    delays: tuple[float | str, ...] = (0.0, 0.1, 0.2, 0.5, 1.0)
    topologies: tuple[str, ...] = ("paper", "ring", "star")
    seeds: tuple[int, ...] = tuple(range(20))
    duration: float = 20.0
    overrides: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in ("policies", "scenarios", "delays", "topologies", "seeds"):
            value = getattr(self, name)
            if isinstance(value, (str, bytes)) or not hasattr(value, "__len__"):
                raise InputError(f"{name}: got {value!r}; allowed: a list of values")
            if len(value) == 0:
                raise InputError(f"{name}: got an empty list; allowed: at least one value")
        if self.size > MAX_JOBS:
            raise InputError(
                f"sweep: got {self.size:,} episodes ({len(self.policies)} policies x "
                f"{len(self.scenarios)} scenarios x {len(self.delays)} delays x "
                f"{len(self.topologies)} topologies x {len(self.seeds):,} seeds); allowed: at "
                f"most MAX_JOBS = {MAX_JOBS:,} per sweep (split it over several --out folders)")
        for name in ("policies", "scenarios", "topologies"):
            bad = [v for v in getattr(self, name) if not isinstance(v, str)
                   or "\n" in v or "\r" in v]
            if bad:
                raise InputError(f"{name}: got {bad}; allowed: names without line breaks")
        # -0 is 0: one delay, one label (else --delays 0 -0 runs the same cell twice)
        object.__setattr__(self, "delays", tuple(0.0 if d == 0 and not isinstance(d, bool)
                                                 and d != SCENARIO_DELAY else d
                                                 for d in self.delays))
        bad = [d for d in self.delays if d != SCENARIO_DELAY
               and not (isinstance(d, (int, float)) and not isinstance(d, bool)
                        and math.isfinite(d) and d >= 0)]
        if bad:
            raise InputError(f"delays: got {bad}; allowed: finite delays >= 0 s, or "
                             f"{SCENARIO_DELAY!r}")
        if isinstance(self.seeds, range):
            bad = [] if self.seeds[0] >= 0 and self.seeds[-1] >= 0 and max(
                self.seeds[0], self.seeds[-1]) < SEED_BOUND else [self.seeds]
        else:
            bad = [s for s in self.seeds if not isinstance(s, (int, np.integer))
                   or isinstance(s, bool) or not 0 <= s < SEED_BOUND]
        if bad:
            raise InputError(f"seeds: got {bad[:5]}; allowed: integers in 0..2**63 - 1")
        # Job ids carry the delay as %g: two delays with one label would share their rows.
        for name, key in (("policies", None), ("scenarios", None), ("topologies", None),
                          ("seeds", int), ("delays", delay_label)):
            if name == "seeds" and isinstance(self.seeds, range):
                continue  # distinct by construction
            repeated = _duplicates(getattr(self, name), key or (lambda v: v))
            if repeated:
                what = "distinct values" if name != "delays" else \
                    "distinct delays (to 6 significant digits, as job ids write them)"
                raise InputError(f"{name}: got {', '.join(map(str, repeated))} more than once; "
                                 f"allowed: {what}")
        if not (isinstance(self.duration, (int, float)) and math.isfinite(self.duration)
                and self.duration > 0):
            raise InputError(f"duration: got {self.duration!r}; allowed: > 0 s")
        if not isinstance(self.overrides, dict):
            raise InputError(f"overrides: got {self.overrides!r}; allowed: a dict of scenario "
                             "fields")

    @property
    def size(self) -> int:
        """The number of episodes (jobs), from the lengths alone."""
        return (len(self.policies) * len(self.scenarios) * len(self.delays)
                * len(self.topologies) * len(self.seeds))

    def iter_jobs(self) -> Iterator[dict]:
        """Every episode, in canonical order (the order of the CSV's rows), made as needed."""
        for scenario, topology, delay, seed, policy in itertools.product(
                self.scenarios, self.topologies, self.delays, self.seeds, self.policies):
            yield {"job": _job_id(policy, scenario, topology, delay, int(seed)),
                   "policy": policy, "scenario": scenario, "delay": delay,
                   "topology": topology, "seed": int(seed)}

    def jobs(self) -> list[dict]:
        """:meth:`iter_jobs` as a list."""
        return list(self.iter_jobs())


def cell_key(job: dict) -> tuple:
    """The sweep cell of a job: what its episodes share apart from the seed."""
    return (job["policy"], job["scenario"], delay_label(job["delay"]), job["topology"])


def cells(jobs: list[dict]) -> list[list[dict]]:
    """``jobs`` grouped by sweep cell, cells in the order of their first job, jobs in order."""
    groups: dict[tuple, list[dict]] = {}
    for job in jobs:
        groups.setdefault(cell_key(job), []).append(job)
    return list(groups.values())


def unit_key(job: dict) -> tuple:
    """What the worlds of one batch share: the policy and the scenario (delays, graphs and seeds
    are each world's own conditions)."""
    return (job["policy"], job["scenario"])


#: Most worlds in one batch: bounds a worker's memory and lets a sweep spread over workers.
MAX_BATCH = 256


def units(jobs: list[dict], caps: dict[str, int] | None = None) -> list[list[dict]]:
    """``jobs`` grouped by policy and scenario, in order, each group cut into consecutive parts of
    at most :data:`MAX_BATCH` worlds, or fewer where ``caps`` (scenario -> worlds, see
    :func:`memory_caps`) says so: the batches that workers run."""
    groups: dict[tuple, list[dict]] = {}
    for job in jobs:
        groups.setdefault(unit_key(job), []).append(job)
    out = []
    for (_, scenario), group in groups.items():
        size = min(MAX_BATCH, (caps or {}).get(scenario, MAX_BATCH))
        out += [group[k:k + size] for k in range(0, len(group), size)]
    return out


def memory_caps(sweep: Sweep) -> dict[str, int]:
    """The most worlds of each scenario one batch may hold within the batch memory bound (the
    estimate of ``app.simulation.batch_bytes`` for the sweep's longest delay there), or the
    one-line refusal when not even one fits."""
    from ..simulation import check_episode_memory, most_worlds

    caps = {}
    for name, topology, delay in itertools.product(sweep.scenarios, sweep.topologies,
                                                   sweep.delays):
        scenario = _scenario_for(name, topology, delay, sweep.duration, sweep.overrides)
        check_episode_memory(scenario, 1)
        caps[name] = min(caps.get(name, MAX_BATCH), most_worlds(scenario))
    return caps


def work_units(todo: list[list[dict]], workers: int) -> list[list[dict]]:
    """The lists of jobs handed to workers: the given units (:func:`units`), or, when there are
    fewer than workers, each cut into near-equal consecutive parts so that every worker has one.
    A part of a unit is still a unit (one policy and scenario)."""
    if not todo or len(todo) >= workers:
        return todo
    parts = math.ceil(workers / len(todo))
    units = []
    for cell in todo:
        count = min(parts, len(cell))  # near-equal consecutive parts
        bounds = [k * len(cell) // count for k in range(count + 1)]
        units += [cell[a:b] for a, b in itertools.pairwise(bounds)]
    return units


def _scenario_for(scenario: str, topology: str, delay, duration: float, overrides: dict):
    """The scenario one cell runs: the sweep's graph and delay setting over the preset."""
    from ...task.scenario import get_scenario

    conditions = {"topology": {"kind": topology}, "duration": duration}
    if delay != SCENARIO_DELAY:
        conditions["delay"] = {"kind": "constant", "tau": float(delay)}
        conditions["randomisation"] = {"delay_kinds": [], "loss_range": [0.0, 0.0],
                                       "topology_kinds": []}
    else:
        conditions["randomisation"] = {"topology_kinds": []}  # the sweep fixes the graph
    return get_scenario(scenario_base(scenario), **conditions, **overrides)


def scenario_base(name: str):
    """A preset name as is, or the scenario of a TOML file (``save_toml`` writes one)."""
    if name.endswith(".toml"):
        from ...task.scenario import load_toml

        return load_toml(name)
    return name


def _observation_length(scenario) -> int:
    from ...environment import AUVFormationEnv

    env = AUVFormationEnv(scenario)
    return int(env.observation_space(env.possible_agents[0]).shape[-1])


def validate(sweep: Sweep, out: Path, resume: bool = False) -> None:
    """Fail before any work: unknown policies or scenarios, unreadable checkpoints, a trained model
    whose observation length does not fit a scenario, an output folder that cannot be written, or
    one that holds a sweep already (without ``resume``)."""
    from ..policies import build_policy, check_policy

    check_out(out)
    memory_caps(sweep)  # a world too large for the memory bound is refused here
    for name in sweep.policies:
        check_policy(name)  # the names first; nothing is built with made-up arguments
    lengths: dict[tuple[str, str, str], int] = {}  # observation length of every scenario run
    first = None
    for name, topology, delay in itertools.product(sweep.scenarios, sweep.topologies,
                                                   sweep.delays):
        scenario = _scenario_for(name, topology, delay, sweep.duration, sweep.overrides)
        first = first or scenario
        lengths[name, topology, delay_label(delay)] = _observation_length(scenario)
    # Built for a real scenario of the sweep: a trained model's checkpoint is read here.
    policies = {name: build_policy(name, first) for name in sweep.policies} if first else {}
    for policy_name, policy in policies.items():
        if getattr(policy, "any_slots", False):  # a set-extractor model reads any K
            continue
        model = getattr(policy, "model", None)  # a trained model knows what it observes
        space = getattr(model, "observation_space", None)
        if space is None or space.shape is None:
            continue
        for (name, topology, _), length in lengths.items():
            if space.shape[-1] != length:
                raise InputError(
                    f"policies: {policy_name} observes {space.shape[-1]} values, but scenario "
                    f"{name} on the {topology} graph gives {length}; allowed: a model trained "
                    "on this scenario's observation layout (the same neighbour slots K)")
    target = out if out.exists() else out.parent
    if target.exists() and not os.access(target, os.W_OK):
        raise OSError(f"output folder is not writable: {target}")
    if not resume:
        for name in (EPISODES, WORKING, MANIFEST, DIGESTS):
            if (out / name).exists():
                raise InputError(f"{out / name} exists; allowed: --resume to continue it, or "
                                 "another --out")


def check_out(out: Path) -> None:
    """``--out`` is a folder: not an existing file."""
    if out.exists() and not out.is_dir():
        raise InputError(f"--out: got {str(out)!r}, which is a file; allowed: a folder (new, "
                         "or one evaluate wrote)")
