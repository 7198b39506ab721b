"""The evaluation harness: policies x scenarios x delays x topologies x seeds, on identical seeds.

Every episode is a job with a stable id. For a given seed every policy meets identical conditions,
because the environment draws initial states, topology, every delay and every drop from the seed
alone. A *cell* is the jobs (seeds) that share a policy, scenario, delay setting and topology: the
report's unit. The unit of work is larger: the jobs that share a policy and a scenario run as the
worlds of one batch, each world with its own delay and graph (:func:`run_unit`), in worker
processes (or Ray tasks); each finished unit's rows are appended, flushed, to
``episodes.partial.csv``, so an interrupted sweep loses at most the units in flight. At the end
the rows are sorted into canonical job order and ``episodes.csv`` is written atomically, once.
``manifest.json`` records what the sweep is; ``resume=True`` refuses a sweep that differs from it,
discards a cut or malformed trailing row, and runs only what is missing, so a resumed sweep gives
the same bytes as an uninterrupted one. ``report.md`` and ``robustness.png`` summarise the sweep
with intervals that respect each metric's range.
"""

from __future__ import annotations

import contextlib
import csv
import hashlib
import io
import itertools
import json
import math
import os
import signal
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .atomic import atomic_write_text

COLUMNS = (
    "job", "policy", "scenario", "delay", "topology", "seed", "formation_error",
    "final_formation_error", "max_formation_error", "settling_time", "success",
    "control_energy", "min_separation", "collision_steps", "ended_by", "end_time", "steps",
    "delay_kind", "delay_bound", "loss_rate", "graph", "margin",
)
#: How an episode ended, as the CSV says it (see ``ended_by``); only "horizon" episodes enter the
#: cell means of the formation error, settling time and energy, the others are counted apart.
ENDINGS = ("horizon", "collision", "left_region")
METRICS = ("formation_error", "settling_time", "success", "control_energy", "min_separation",
           "collision_steps")

#: The delay setting that keeps each scenario's own delay and loss model, randomisation included
#: (for example ``paper-random-delay``: a delay model and bound drawn per episode from the seed).
SCENARIO_DELAY = "scenario"

#: Files of a sweep folder: the result, the rows appended while it runs, and what the sweep is.
EPISODES = "episodes.csv"
WORKING = "episodes.partial.csv"
MANIFEST = "manifest.json"
#: Version of the manifest's layout (raise it when the manifest's keys change).
MANIFEST_FORMAT = 1

#: Worker processes allowed per core. Cells are CPU-bound, so more than one per core gains nothing;
#: the margin leaves room for cores that idle on I/O, and stops ``--workers 10000`` from forking the
#: machine to a halt.
WORKERS_PER_CORE = 4


def max_workers() -> int:
    """The most worker processes :func:`evaluate` starts: ``WORKERS_PER_CORE`` per core."""
    return WORKERS_PER_CORE * (os.cpu_count() or 1)


def _delay_label(delay) -> str:
    return delay if delay == SCENARIO_DELAY else f"{delay:g}"


def _job_id(policy: str, scenario: str, topology: str, delay, seed: int) -> str:
    return f"{policy}|{scenario}|{topology}|tau={_delay_label(delay)}|seed={seed}"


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
            if len(getattr(self, name)) == 0:
                raise ValueError(f"{name}: got an empty list; allowed: at least one value")
        for name in ("policies", "scenarios", "topologies"):
            bad = [v for v in getattr(self, name) if not isinstance(v, str)
                   or "\n" in v or "\r" in v]
            if bad:
                raise ValueError(f"{name}: got {bad}; allowed: names without line breaks")
        bad = [d for d in self.delays if d != SCENARIO_DELAY
               and not (isinstance(d, (int, float)) and not isinstance(d, bool)
                        and math.isfinite(d) and d >= 0)]
        if bad:
            raise ValueError(f"delays: got {bad}; allowed: finite delays >= 0 s, or "
                             f"{SCENARIO_DELAY!r}")
        bad = [s for s in self.seeds if not isinstance(s, (int, np.integer))
               or isinstance(s, bool) or s < 0]
        if bad:
            raise ValueError(f"seeds: got {bad}; allowed: integers >= 0")
        # Job ids carry the delay as %g: two delays with one label would share their rows.
        for name, key in (("policies", None), ("scenarios", None), ("topologies", None),
                          ("seeds", int), ("delays", _delay_label)):
            repeated = _duplicates(getattr(self, name), key or (lambda v: v))
            if repeated:
                what = "distinct values" if name != "delays" else \
                    "distinct delays (to 6 significant digits, as job ids write them)"
                raise ValueError(f"{name}: got {', '.join(map(str, repeated))} more than once; "
                                 f"allowed: {what}")
        if not (isinstance(self.duration, (int, float)) and math.isfinite(self.duration)
                and self.duration > 0):
            raise ValueError(f"duration: got {self.duration!r}; allowed: > 0 s")
        if not isinstance(self.overrides, dict):
            raise ValueError(f"overrides: got {self.overrides!r}; allowed: a dict of scenario "
                             "fields")

    def jobs(self) -> list[dict]:
        """Every episode, in canonical order (the order of the CSV's rows)."""
        out = []
        for scenario, topology, delay, seed, policy in itertools.product(
                self.scenarios, self.topologies, self.delays, self.seeds, self.policies):
            out.append({"job": _job_id(policy, scenario, topology, delay, int(seed)),
                        "policy": policy, "scenario": scenario, "delay": delay,
                        "topology": topology, "seed": int(seed)})
        return out


def cell_key(job: dict) -> tuple:
    """The sweep cell of a job: what its episodes share apart from the seed."""
    return (job["policy"], job["scenario"], _delay_label(job["delay"]), job["topology"])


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


def units(jobs: list[dict]) -> list[list[dict]]:
    """``jobs`` grouped by policy and scenario, in order, each group cut into consecutive parts of
    at most :data:`MAX_BATCH` worlds: the batches that workers run."""
    groups: dict[tuple, list[dict]] = {}
    for job in jobs:
        groups.setdefault(unit_key(job), []).append(job)
    out = []
    for group in groups.values():
        out += [group[k:k + MAX_BATCH] for k in range(0, len(group), MAX_BATCH)]
    return out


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
    from .task.scenario import get_scenario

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
        from .task.scenario import load_toml

        return load_toml(name)
    return name


def _observation_length(scenario) -> int:
    from .environment import AUVFormationEnv

    env = AUVFormationEnv(scenario)
    return int(env.observation_space(env.possible_agents[0]).shape[-1])


def validate(sweep: Sweep, out: Path, resume: bool = False) -> None:
    """Fail before any work: unknown policies or scenarios, unreadable checkpoints, a trained model
    whose observation length does not fit a scenario, an output folder that cannot be written, or
    one that holds a sweep already (without ``resume``)."""
    from .policies import build_policy, check_policy

    for name in sweep.policies:
        check_policy(name)  # the names first; nothing is built with made-up arguments
    lengths: dict[tuple[str, str, str], int] = {}  # observation length of every scenario run
    first = None
    for name, topology, delay in itertools.product(sweep.scenarios, sweep.topologies,
                                                   sweep.delays):
        scenario = _scenario_for(name, topology, delay, sweep.duration, sweep.overrides)
        first = first or scenario
        lengths[name, topology, _delay_label(delay)] = _observation_length(scenario)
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
                raise ValueError(
                    f"policies: {policy_name} observes {space.shape[-1]} values, but scenario "
                    f"{name} on the {topology} graph gives {length}; allowed: a model trained "
                    "on this scenario's observation layout (the same neighbour slots K)")
    target = out if out.exists() else out.parent
    if target.exists() and not os.access(target, os.W_OK):
        raise OSError(f"output folder is not writable: {target}")
    if not resume:
        for name in (EPISODES, WORKING, MANIFEST):
            if (out / name).exists():
                raise ValueError(f"{out / name} exists; allowed: --resume to continue it, or "
                                 "another --out")


def episode_row(job: dict, episode, scenario) -> dict:
    """An episode's CSV row (no wall-clock fields, so runs compare bit for bit): its metrics, how
    and when it ended, the conditions it drew, and the exact delay margin of its graph."""
    from .simulation import episode_metrics

    m = episode_metrics(episode, scenario.dt, scenario.success_threshold)
    # Steps during which some agent was closer than the collision distance to another vehicle.
    collision_steps = int(np.sum(np.any(episode.min_separation < scenario.collision_distance,
                                        axis=1)))
    conditions = episode.conditions
    return {**job, "formation_error": m["rms_last_quarter"],
            "final_formation_error": m["final_formation_error"],
            "max_formation_error": m["max_formation_error"],
            "settling_time": m["settling_time"], "success": int(bool(m["converged"])),
            "control_energy": m["control_energy"], "min_separation": m["min_separation"],
            "collision_steps": collision_steps, "ended_by": episode.ended_by,
            "end_time": episode.end_time, "steps": episode.steps,
            "delay_kind": conditions["delay"]["kind"],
            "delay_bound": float(conditions["delay"]["max_delay"]),
            "loss_rate": float(conditions["loss"]["mean_loss"]),
            "graph": conditions["topology"]["name"],
            "margin": graph_margin(conditions["topology"]["adjacency"])}


_MARGINS: dict[bytes, float] = {}


def graph_margin(adjacency) -> float:
    """Exact delay margin (s) of Eq. 16 with gamma = 2 on the double integrator, for the loop the
    environment simulates (the leader exact), cached per graph."""
    from .analysis import delay_margin

    a = np.asarray(adjacency, dtype=float)
    key = a.tobytes()
    if key not in _MARGINS:
        _MARGINS[key] = float(delay_margin(a, gamma=2.0, form="eq16", leader="exact"))
    return _MARGINS[key]


def run_job(job: dict, duration: float, overrides: dict) -> dict:
    """One episode on its own (the reference that :func:`run_unit` equals, bit for bit)."""
    from .environment import AUVFormationEnv
    from .policies import resolve_policy
    from .simulation import run_episode

    scenario = _scenario_for(job["scenario"], job["topology"], job["delay"], duration, overrides)
    policy = resolve_policy(job["policy"], scenario.neighbour_slots, scenario.max_acceleration,
                            scenario)
    episode = run_episode(AUVFormationEnv(scenario), policy, int(job["seed"]))
    return episode_row(job, episode, scenario)


def run_unit(jobs: list[dict], duration: float, overrides: dict) -> list[dict]:
    """The unit of work: jobs that share a policy and a scenario (any delays, graphs and seeds,
    see :func:`units`), run as the worlds of one batch, each world with its own job's delay and
    graph. Returns their rows in the order given; each equals :func:`run_job`'s for that job,
    byte for byte (worlds are independent, and policies keep their memory per row; tested)."""
    from .policies import resolve_policy
    from .simulation import run_episodes

    if len({unit_key(job) for job in jobs}) > 1:
        raise ValueError(f"jobs: got jobs of {len({unit_key(j) for j in jobs})} policy and "
                         "scenario pairs; allowed: the jobs of one (see units())")
    built: dict[tuple, object] = {}
    scenarios = []
    for job in jobs:
        key = (job["topology"], _delay_label(job["delay"]))
        if key not in built:
            built[key] = _scenario_for(job["scenario"], job["topology"], job["delay"], duration,
                                       overrides)
        scenarios.append(built[key])
    first = scenarios[0]
    policy = resolve_policy(jobs[0]["policy"], first.neighbour_slots, first.max_acceleration,
                            first)
    episodes = run_episodes(first, policy, [int(job["seed"]) for job in jobs], scenarios)
    return [episode_row(job, episode, scenario)
            for job, episode, scenario in zip(jobs, episodes, scenarios, strict=True)]


def _init_worker() -> None:
    """Single-threaded numerics, and Ctrl-C left to the parent, which stops the workers itself
    (otherwise every worker prints its own traceback)."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:
        pass


# --- rows: the CSV, the working file, the manifest -------------------------------------------

def _format(value) -> str:
    if value is None:
        return ""
    if isinstance(value, str):
        return value
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _csv_line(values) -> str:
    buffer = io.StringIO()
    csv.writer(buffer, lineterminator="\n").writerow(values)
    return buffer.getvalue()


HEADER = _csv_line(COLUMNS)


def _row_line(row: dict) -> str:
    return _csv_line([_format(row[c]) for c in COLUMNS])


def _row_problem(row: dict, jobs: dict[str, dict]) -> str | None:
    """Why a parsed row is not a whole row of this sweep, or None."""
    job = jobs.get(row["job"])
    if job is None:
        return f"job {row['job']!r} is not in this sweep"
    for column in ("policy", "scenario", "topology"):
        if row[column] != job[column]:
            return f"{column} {row[column]!r} does not match job {row['job']!r}"
    if row["delay"] != _format(job["delay"]) or row["seed"] != str(job["seed"]):
        return f"delay or seed does not match job {row['job']!r}"
    try:
        for column in ("formation_error", "final_formation_error", "max_formation_error",
                       "control_energy", "min_separation"):
            float(row[column])
        if row["settling_time"] != "":
            float(row["settling_time"])
        for column in ("end_time", "delay_bound", "loss_rate", "margin"):
            float(row[column])
        if int(row["collision_steps"]) < 0:
            return f"collision_steps {row['collision_steps']!r} is negative"
        if int(row["steps"]) < 1:
            return f"steps {row['steps']!r} is not a positive count"
    except ValueError as exc:
        return f"not a number ({exc})"
    if row["success"] not in ("0", "1"):
        return f"success {row['success']!r} is not 0 or 1"
    if row["ended_by"] not in ENDINGS:
        return f"ended_by {row['ended_by']!r} is not one of {', '.join(ENDINGS)}"
    if not row["graph"] or not row["delay_kind"]:
        return "graph or delay_kind is empty"
    return None


def read_rows(path: Path, jobs: dict[str, dict] | None = None) -> dict[str, dict]:
    """The whole rows of an episodes file, by job. A cut or malformed last row (an interrupted
    write) is dropped, to be run again; a malformed row before it is an error naming the line.
    With ``jobs`` (id -> job), every row must be one of them and match it."""
    if not path.exists():
        return {}
    text = path.read_text(encoding="utf-8")
    lines = text.split("\n")
    complete = lines[:-1]  # the last piece is "" after a final newline, else a cut row
    if not complete:
        return {}  # cut inside the header
    if complete[0] + "\n" != HEADER:
        raise ValueError(f"{path}: not an episodes file of this version (columns differ); "
                         "allowed: resume only into a folder written by this evaluate")
    rows: dict[str, dict] = {}
    for number, line in enumerate(complete[1:], start=2):
        values = next(csv.reader([line]), [])
        row = dict(zip(COLUMNS, values, strict=True)) if len(values) == len(COLUMNS) else None
        if row is None:
            problem = f"expected {len(COLUMNS)} fields, got {len(values)}"
        else:
            problem = _row_problem(row, jobs) if jobs is not None else None
        if problem is None and row["job"] in rows:
            problem = f"job {row['job']!r} appears twice"
        if problem is not None:
            if number == len(complete) and lines[-1] == "":
                break  # the last row: an interrupted write, run it again
            raise ValueError(f"{path}, line {number}: malformed row ({problem}); allowed: whole "
                             "rows written by evaluate (delete the line to run it again)")
        rows[row["job"]] = row
    return rows


def write_rows(path: Path, rows: dict[str, dict], order: list[str]) -> None:
    """The episodes file, atomically, with ``rows`` in the canonical ``order``."""
    atomic_write_text(path, HEADER + "".join(_row_line(rows[j]) for j in order if j in rows))


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _model_files(policies: tuple[str, ...]) -> dict[str, dict[str, str]]:
    """SHA-256 of every trained model's files, so a retrained model under the same name is seen."""
    from .policies import SHIPPED

    out = {}
    for name in policies:
        if not (name.startswith("ppo:") or name in SHIPPED):
            continue
        path = Path(name[4:]) if name.startswith("ppo:") else SHIPPED[name]
        path = path / "model.zip" if path.is_dir() else path
        out[name] = {f.name: _digest(f) for f in (path, path.with_suffix(".pkl")) if f.exists()}
    return out


def sweep_manifest(sweep: Sweep) -> dict:
    """What the sweep is, as JSON data: its settings, the package version, the scenario overrides
    and the resolved presets they apply to, the CSV's columns and the trained models' digests.
    Workers and backend are left out: they do not change a row."""
    from . import __version__
    from .task.scenario import get_scenario, scenario_to_dict

    data = {
        "format": MANIFEST_FORMAT, "package": "auv-formation-env", "version": __version__,
        "columns": list(COLUMNS),
        "sweep": {"policies": list(sweep.policies), "scenarios": list(sweep.scenarios),
                  "delays": [d if d == SCENARIO_DELAY else float(d) for d in sweep.delays],
                  "topologies": list(sweep.topologies), "seeds": [int(s) for s in sweep.seeds],
                  "duration": float(sweep.duration), "overrides": sweep.overrides},
        "scenarios": {name: scenario_to_dict(get_scenario(scenario_base(name),
                                                          **sweep.overrides))
                      for name in sweep.scenarios},
        "models": _model_files(sweep.policies),
    }
    return json.loads(json.dumps(data))  # tuples as lists: what reading the file gives back


def _same(a, b) -> bool:
    return json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)


def _short(value) -> str:
    text = json.dumps(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _current_form(data):
    """A recorded scenario in today's serialised form (a manifest written before the [vehicle],
    [delay] and [loss] sections changed shape still matches), or as recorded if it does not
    load."""
    from .task.scenario import scenario_from_dict, scenario_to_dict

    try:
        return json.loads(json.dumps(scenario_to_dict(scenario_from_dict(data))))
    except (ValueError, TypeError):
        return data


def manifest_differences(recorded: dict, given: dict) -> list[str]:
    """What differs between two manifests, one phrase per setting."""
    out = []
    for key in ("format", "version", "columns"):
        if not _same(recorded.get(key), given[key]):
            out.append(f"{key} (recorded {_short(recorded.get(key))}, given {_short(given[key])})")
    old = recorded.get("sweep") or {}
    for key, value in given["sweep"].items():
        if not _same(old.get(key), value):
            out.append(f"{key} (recorded {_short(old.get(key))}, given {_short(value)})")
    old = {name: _current_form(value) for name, value in (recorded.get("scenarios") or {}).items()}
    for name, value in given["scenarios"].items():
        if name in old and not _same(old[name], value):
            keys = sorted(k for k in set(old[name]) | set(value)
                          if not _same(old[name].get(k), value.get(k)))
            out.append(f"scenario {name} (fields {', '.join(keys)} differ from the recorded)")
    old = recorded.get("models") or {}
    for name, value in given["models"].items():
        if name in old and not _same(old[name], value):
            out.append(f"model {name} (its files changed since the sweep started)")
    return out


def _prior_rows(sweep: Sweep, out: Path, manifest: dict) -> dict[str, dict]:
    """The rows a sweep folder already holds, after checking it is this sweep (``--resume``)."""
    files = (out / EPISODES, out / WORKING)
    path = out / MANIFEST
    if not path.exists():
        if any(f.exists() for f in files):
            raise ValueError(f"{path}: missing, so the sweep in {out} cannot be checked; "
                             "allowed: --resume a folder written by this evaluate, or another "
                             "--out")
        return {}
    try:
        recorded = json.loads(path.read_text(encoding="utf-8"))
        if not isinstance(recorded, dict):
            raise ValueError("not a JSON object")
    except ValueError as exc:
        raise ValueError(f"{path}: not a manifest written by evaluate ({exc}); allowed: "
                         "another --out") from None
    differences = manifest_differences(recorded, manifest)
    if differences:
        raise ValueError(f"--resume: the sweep in {out} differs from the one given: "
                         f"{'; '.join(differences)}; allowed: the recorded settings "
                         f"(see {path}), or another --out")
    jobs = {job["job"]: job for job in sweep.jobs()}
    rows = read_rows(files[0], jobs)
    for job, row in read_rows(files[1], jobs).items():
        if job in rows and rows[job] != row:
            raise ValueError(f"{files[1]}: the row of {job} differs from the one in {files[0]}; "
                             "allowed: rows of one sweep (another --out)")
        rows[job] = row
    return rows


BACKENDS = ("process", "ray")


def evaluate(sweep: Sweep, out: Path, workers: int = 2, resume: bool = False,
             progress: bool = True, backend: str = "process") -> Path:
    """Run the sweep into ``out``; returns the path of ``episodes.csv``.

    Everything is checked before anything is written (:func:`validate`, the manifest, the rows
    already there). ``backend="process"`` runs cells in a local process pool of at most
    ``workers`` processes (1: in this process); ``"ray"`` sends each cell to Ray as a task
    (joining a running cluster if ``ray.init`` was called, else starting a local one with
    ``workers`` CPUs). Both write the same rows in the same order. On ``KeyboardInterrupt`` the
    workers are stopped and the rows appended so far are kept for ``resume``.
    """
    if backend not in BACKENDS:
        raise ValueError(f"backend: got {backend!r}; allowed: {', '.join(BACKENDS)}")
    cap = max_workers()
    if not isinstance(workers, int) or isinstance(workers, bool) or not 1 <= workers <= cap:
        raise ValueError(f"workers: got {workers!r}; allowed: 1 to {cap} ({WORKERS_PER_CORE} "
                         f"per core on {os.cpu_count() or 1} cores)")
    if backend == "ray":
        try:
            import ray  # noqa: F401
        except ImportError:
            raise ValueError("backend: 'ray' needs Ray (pip install -e '.[ray]')") from None
    validate(sweep, out, resume)
    manifest = sweep_manifest(sweep)
    rows = _prior_rows(sweep, out, manifest) if resume else {}

    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / MANIFEST, json.dumps(manifest, indent=1) + "\n")
    jobs = sweep.jobs()
    order = [job["job"] for job in jobs]
    working = out / WORKING
    write_rows(working, rows, order)  # what is done, with a whole last row to append after
    todo = units([job for job in jobs if job["job"] not in rows])
    bar = _progress(len(jobs), len(rows), progress)
    try:
        with working.open("a", encoding="utf-8", newline="") as handle, \
                contextlib.closing(_run_units(todo, sweep, workers, backend)) as results:
            for cell_rows in results:
                handle.write("".join(_row_line(row) for row in cell_rows))
                handle.flush()  # a killed run keeps every finished cell
                rows.update((row["job"], row) for row in cell_rows)
                bar(len(cell_rows))
    finally:
        bar(0, close=True)
    path = out / EPISODES
    write_rows(path, rows, order)
    working.unlink()
    write_report(sweep, read_rows(path), out)
    return path


def _run_units(todo: list[list[dict]], sweep: Sweep, workers: int,
               backend: str) -> Iterator[list[dict]]:
    """Yield each cell's rows as it finishes."""
    if backend == "ray":
        yield from _run_units_on_ray(work_units(todo, workers), sweep, workers)
    elif workers == 1 or sum(len(cell) for cell in todo) <= 1:
        for cell in todo:
            yield run_unit(cell, sweep.duration, sweep.overrides)
    else:
        parts = work_units(todo, workers)
        yield from _run_units_in_processes(parts, sweep, min(workers, len(parts)))


def _run_units_in_processes(todo: list[list[dict]], sweep: Sweep,
                            workers: int) -> Iterator[list[dict]]:
    pool = ProcessPoolExecutor(max_workers=workers, initializer=_init_worker)
    try:
        futures = [pool.submit(run_unit, cell, sweep.duration, sweep.overrides) for cell in todo]
        for future in as_completed(futures):
            yield future.result()
    except BaseException:  # Ctrl-C, a failed cell, or the caller stopping early
        # The executor has no public way to stop running work before Python 3.14
        # (terminate_workers): end its processes, which run nothing but our cells.
        processes = list((getattr(pool, "_processes", None) or {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for process in processes:
            process.terminate()
        for process in processes:
            process.join()
        raise
    pool.shutdown()


def _unit_in_worker(jobs: list[dict], duration: float, overrides: dict) -> list[dict]:
    _init_worker()
    return run_unit(jobs, duration, overrides)


def _run_units_on_ray(todo: list[list[dict]], sweep: Sweep,
                      workers: int) -> Iterator[list[dict]]:
    import ray

    started = not ray.is_initialized()
    if started:
        ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False,
                 configure_logging=False)
    pending = []
    try:
        task = ray.remote(num_cpus=1)(_unit_in_worker)
        pending = [task.remote(cell, sweep.duration, sweep.overrides) for cell in todo]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            yield ray.get(done[0])
    except BaseException:
        for ref in pending:
            ray.cancel(ref, force=True)
        raise
    finally:
        if started:
            ray.shutdown()


def _progress(total: int, done: int, enabled: bool):
    if enabled:
        try:
            from tqdm import tqdm

            bar = tqdm(total=total, initial=done, unit="episode", dynamic_ncols=True)

            def update(n: int, close: bool = False) -> None:
                bar.update(n)
                if close:
                    bar.close()

            return update
        except ImportError:
            pass
    return lambda n, close=False: None


# --- the report -----------------------------------------------------------------------------

#: Confidence level of every interval in the report.
CONFIDENCE = 0.95


def _too_few(values: np.ndarray) -> tuple[float, float, float]:
    """(mean, nan, nan) of fewer than two values: no interval; all NaN for none."""
    mean = float(values[0]) if len(values) else math.nan
    return mean, math.nan, math.nan


def mean_interval(values: np.ndarray) -> tuple[float, float, float]:
    """Mean and its Student-t interval, over the finite values (for metrics that are roughly
    normal over seeds: formation error, settling time, energy, separation)."""
    from scipy import stats

    values = values[np.isfinite(values)]
    if len(values) < 2:
        return _too_few(values)
    mean = float(values.mean())
    half = float(stats.t.ppf(0.5 + CONFIDENCE / 2, len(values) - 1) * values.std(ddof=1)
                 / math.sqrt(len(values)))
    return mean, mean - half, mean + half


def proportion_interval(successes: int, trials: int) -> tuple[float, float]:
    """Clopper-Pearson ("exact") interval of a success probability from 0/1 episodes: it never
    leaves [0, 1] and covers at least the nominal level for every n, which matters at 20 seeds
    where a normal approximation gives 1.00 +- 0.00 for 20 of 20."""
    from scipy import stats

    ci = stats.binomtest(successes, trials).proportion_ci(CONFIDENCE, method="exact")
    return float(ci.low), float(ci.high)


def count_interval(values: np.ndarray) -> tuple[float, float, float]:
    """Mean of non-negative counts (collision steps) and its percentile-bootstrap interval. The
    counts are mostly 0 with a few large ones, far from normal; percentiles of resampled means stay
    within [min, max] of the data, so the interval never goes below zero. Fixed resampling seed,
    so reports compare bit for bit."""
    from scipy import stats

    values = values[np.isfinite(values)]
    if len(values) < 2:
        return _too_few(values)
    mean = float(values.mean())
    ci = stats.bootstrap((values,), np.mean, confidence_level=CONFIDENCE, n_resamples=9999,
                         method="percentile", rng=np.random.default_rng(0)).confidence_interval
    return mean, float(ci.low), float(ci.high)


def _values(members: list[dict], metric: str) -> np.ndarray:
    return np.array([float(r[metric]) if r[metric] not in ("", None) else math.nan
                     for r in members])


def aggregate(rows: dict[str, dict]) -> list[dict]:
    """One entry per cell: ``(mean, low, high)`` per metric, and the counts behind them."""
    groups: dict[tuple, list[dict]] = {}
    for row in rows.values():
        delay = row["delay"]
        delay = delay if delay == SCENARIO_DELAY else float(delay)
        key = (row["policy"], row["scenario"], row["topology"], delay)
        groups.setdefault(key, []).append(row)
    out = []
    for (policy, scenario, topology, delay), members in sorted(groups.items(),
                                                               key=lambda kv: _sort_key(kv[0])):
        entry = {"policy": policy, "scenario": scenario, "topology": topology, "delay": delay,
                 "episodes": len(members)}
        full = [r for r in members if r["ended_by"] == "horizon"]
        for ending in ENDINGS[1:]:
            entry[ending] = sum(r["ended_by"] == ending for r in members)
        entry["full"] = len(full)
        for metric in ("formation_error", "settling_time", "control_energy"):
            entry[metric] = mean_interval(_values(full, metric))
        entry["min_separation"] = mean_interval(_values(members, "min_separation"))
        entry["settled"] = int(np.isfinite(_values(full, "settling_time")).sum())
        successes = int(_values(members, "success").sum())
        entry["successes"] = successes
        entry["success"] = (successes / len(members), *proportion_interval(successes,
                                                                             len(members)))
        collisions = _values(members, "collision_steps")
        entry["collision_steps"] = count_interval(collisions)
        entry["collided"] = int((collisions > 0).sum())
        out.append(entry)
    return out


def _sort_key(key: tuple) -> tuple:
    policy, scenario, topology, delay = key
    return (policy, scenario, topology, (1, 0.0) if delay == SCENARIO_DELAY else (0, delay))


#: Delay bands of the summary, in order: relative to each graph's exact margin of Eq. 16.
BANDS = ("no delay", "within the margin", "beyond the margin", "scenario's own")


def delay_band(delay, margin: float) -> str:
    """The summary's band of a delay setting, given the graph's exact delay margin (s)."""
    if delay == SCENARIO_DELAY:
        return BANDS[3]
    if float(delay) == 0.0:
        return BANDS[0]
    return BANDS[1] if float(delay) <= margin else BANDS[2]


def summary(rows: dict[str, dict], margins: dict[str, float]) -> list[dict]:
    """Best policy per scenario, graph and delay band: the highest success rate over the band's
    episodes, ties broken by the lower mean formation error; the runner-up beside it."""
    pools: dict[tuple, dict[str, list[dict]]] = {}
    for row in rows.values():
        delay = row["delay"] if row["delay"] == SCENARIO_DELAY else float(row["delay"])
        key = (row["scenario"], row["topology"], delay_band(delay, margins[row["topology"]]))
        pools.setdefault(key, {}).setdefault(row["policy"], []).append(row)
    scenarios = list(dict.fromkeys(r["scenario"] for r in rows.values()))
    topologies = list(dict.fromkeys(r["topology"] for r in rows.values()))
    out = []
    for key in sorted(pools, key=lambda k: (scenarios.index(k[0]), topologies.index(k[1]),
                                            BANDS.index(k[2]))):
        ranked = []
        for policy, members in pools[key].items():
            successes = int(_values(members, "success").sum())
            error = mean_interval(_values([r for r in members if r["ended_by"] == "horizon"],
                                          "formation_error"))
            rate = successes / len(members)
            ranked.append({"policy": policy, "successes": successes, "episodes": len(members),
                           "success": (rate, *proportion_interval(successes, len(members))),
                           "formation_error": error,
                           "delays": sorted({_delay_label(r["delay"] if r["delay"] ==
                                                          SCENARIO_DELAY else float(r["delay"]))
                                             for r in members}, key=_label_order)})
        ranked.sort(key=lambda e: (-e["success"][0], _nan_last(e["formation_error"][0]),
                                   e["policy"]))
        out.append({"scenario": key[0], "topology": key[1], "band": key[2],
                    "best": ranked[0], "runner_up": ranked[1] if len(ranked) > 1 else None})
    return out


def _nan_last(value: float) -> float:
    return math.inf if math.isnan(value) else value


def _label_order(label: str) -> tuple:
    return (1, 0.0) if label == SCENARIO_DELAY else (0, float(label))


def _interval(value: tuple[float, float, float], digits: int, bounds: bool = False) -> str:
    """``mean ± half-width``, or with ``bounds`` ``mean [low, high]``; "–" without a mean."""
    mean, low, high = value
    if math.isnan(mean):
        return "–"
    if math.isnan(low):
        return f"{mean:.{digits}f}"
    if bounds:
        return f"{mean:.{digits}f} [{low:.{digits}f}, {high:.{digits}f}]"
    return f"{mean:.{digits}f} ± {(high - low) / 2:.{digits}f}"


def _range(value: tuple[float, float, float], digits: int) -> str:
    return _interval(value, digits, bounds=True)


def _seeds_text(seeds: tuple[int, ...]) -> str:
    seeds = tuple(int(s) for s in seeds)
    if seeds == tuple(range(seeds[0], seeds[0] + len(seeds))):
        return f"{seeds[0]}..{seeds[-1]} ({len(seeds)})"
    listed = ", ".join(map(str, seeds[:10])) + (", ..." if len(seeds) > 10 else "")
    return f"{listed} ({len(seeds)})"


def write_report(sweep: Sweep, rows: dict[str, dict], out: Path) -> Path:
    table = aggregate(rows)
    spans = graph_margins(rows)
    margins = {topology: low for topology, (low, _) in spans.items()}
    several = len(sweep.scenarios) > 1
    lines = [
        "# Evaluation report", "",
        f"{len(rows)} episodes: policies {', '.join(sweep.policies)}; scenarios "
        f"{', '.join(sweep.scenarios)}; delays "
        f"{', '.join(d if d == SCENARIO_DELAY else f'{d:g} s' for d in sweep.delays)}"
        f" ('scenario': each scenario's own delay and loss models); topologies "
        f"{', '.join(sweep.topologies)}; seeds {_seeds_text(sweep.seeds)}; "
        f"{sweep.duration:g} s episodes. Every policy meets identical conditions for a given "
        "seed.", "",
        "Exact delay margins of Eq. 16 with gamma = 2 on the double integrator, for the loop "
        "the environment simulates (the leader exact), over the graphs the episodes drew (a "
        "range where they differ; bands and dashed lines use the smallest): "
        + ", ".join(f"{k} {lo:.4f} s" if lo == hi else f"{k} {lo:.4f}-{hi:.4f} s"
                    for k, (lo, hi) in spans.items()) + ".", "",
        "Episodes that ended early (a collision, where the scenario terminates on one, or a "
        "vehicle leaving the region) count as failures in the success rate, and are counted "
        "apart in the 'ended early' column; the formation error, settling time and energy of a "
        "cell are means over the episodes that reached the horizon only, so that every mean is "
        "over the same window.", "",
        "## Summary", "",
        "Best policy per graph and delay band (bands relative to the graph's exact margin): the "
        "highest success rate over the band's episodes, ties broken by the lower formation "
        "error. Success with its 95 % Clopper-Pearson interval; formation error as mean ± 95 % "
        "Student-t half-width.", "",
        ("| scenario " if several else "") + "| graph | delay band | delays (s) | best policy "
        "| success | formation error (m) | runner-up (success, error) |",
        ("|---" if several else "") + "|---|---|---|---|---|---|---|",
    ]
    for s in summary(rows, margins):
        best, second = s["best"], s["runner_up"]
        runner = "–" if second is None else (
            f"{second['policy']} ({second['successes']}/{second['episodes']}, "
            f"{_interval(second['formation_error'], 2)} m)")
        lines.append(
            (f"| {s['scenario']} " if several else "") + f"| {s['topology']} | {s['band']} | "
            f"{', '.join(best['delays'])} | {best['policy']} | "
            f"{best['successes']}/{best['episodes']} [{best['success'][1]:.2f}, "
            f"{best['success'][2]:.2f}] | "
            f"{_interval(best['formation_error'], 2)} | {runner} |")
    lines += [
        "", "## Every cell", "",
        "Formation error: RMS over the last quarter of the episode of the mean distance to the "
        "slots (m). Success: settled below the scenario's threshold and stayed there; the rate "
        "with its 95 % Clopper-Pearson interval (exact binomial, within [0, 1]). Collision steps: "
        "mean over seeds with a 95 % percentile-bootstrap interval (never below zero), and the "
        "episodes with any collision. Other metrics: mean ± 95 % Student-t half-width over "
        "seeds; settling time over the episodes that settled.", "",
        "| topology | delay (s) | policy | formation error (m) | success | "
        "settling (s, settled) | control energy | min separation (m) | collision steps "
        "(episodes) | ended early (collision, left region) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for e in table:
        lines.append(
            f"| {e['topology']} | {_delay_label(e['delay'])} | {e['policy']} | "
            f"{_interval(e['formation_error'], 2)} | {_range(e['success'], 2)} | "
            f"{_interval(e['settling_time'], 1)} ({e['settled']}/{e['episodes']}) | "
            f"{_interval(e['control_energy'], 0)} | {_interval(e['min_separation'], 2)} | "
            f"{_range(e['collision_steps'], 1)} ({e['collided']}/{e['episodes']}) | "
            f"{e['collision'] + e['left_region']} ({e['collision']}, {e['left_region']}) |")
    lines += ["", "![robustness](robustness.png)", ""]
    drawn = [r for r in rows.values() if r["delay"] == SCENARIO_DELAY]
    if drawn:
        lines += ["Under each scenario's own (drawn) delays: every episode's formation error "
                  "against the delay bound it drew.", "", "![drawn delays](drawn_delays.png)",
                  ""]
        _save_figure(drawn_delay_figure(drawn, margins), out / "drawn_delays.png")
    atomic_write_text(out / "report.md", "\n".join(lines))
    _robustness_plot(table, margins, out / "robustness.png")
    return out / "report.md"


def graph_margins(rows: dict[str, dict]) -> dict[str, tuple[float, float]]:
    """Per topology kind, the smallest and largest exact margin of the graphs its episodes drew."""
    out: dict[str, list[float]] = {}
    for row in rows.values():
        out.setdefault(row["topology"], []).append(float(row["margin"]))
    return {k: (min(v), max(v)) for k, v in out.items()}


def drawn_delay_figure(rows: list[dict], margins: dict[str, float]):
    """Formation error of every episode under drawn conditions against its drawn delay bound, one
    panel per graph, one colour per policy; crosses mark episodes that ended early."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    topologies = sorted({r["topology"] for r in rows})
    policies = sorted({r["policy"] for r in rows})
    colours = {p: plt.get_cmap("tab10")(k % 10) for k, p in enumerate(policies)}
    fig, axes = plt.subplots(1, len(topologies), figsize=(4.2 * len(topologies) + 2.4, 3.6),
                             squeeze=False, layout="constrained")
    for col, topology in enumerate(topologies):
        ax = axes[0, col]
        for policy in policies:
            members = [r for r in rows if r["topology"] == topology and r["policy"] == policy]
            for full, marker in ((True, "o"), (False, "x")):
                part = [r for r in members if (r["ended_by"] == "horizon") == full]
                if part:
                    ax.scatter([float(r["delay_bound"]) for r in part],
                               [float(r["formation_error"]) for r in part], s=12,
                               marker=marker, color=colours[policy],
                               label=policy if full else None)
        ax.axvline(margins[topology], color="k", ls="--", lw=1, label="exact margin")
        ax.set_yscale("log")
        ax.set_xlabel("drawn delay bound (s)")
        ax.set_title(f"{topology} graph")
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("formation error (m)")
    handles, labels = [], []
    for ax in axes.flat:
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            if label not in labels:
                handles.append(handle)
                labels.append(label)
    fig.legend(handles, labels, loc="outside right upper", fontsize=8)
    return fig


def _save_figure(fig, path: Path) -> None:
    import matplotlib.pyplot as plt

    from .atomic import atomic_write_bytes

    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=90)
    plt.close(fig)
    atomic_write_bytes(path, buffer.getvalue())


def robustness_figure(table: list[dict], margins: dict[str, float]):
    """Formation error (top) and success rate (bottom) against constant delay, one column per
    graph, one colour per policy throughout, with the exact margin dashed and one legend for
    every panel. Error bars: the intervals of :func:`aggregate` (one reaching zero runs off the
    bottom of the log axis); policies are dodged sideways by
    0.6 % of the largest delay so that their bars do not hide one another."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = sorted({(e["scenario"], e["topology"]) for e in table})  # one column each
    several = len({scenario for scenario, _ in panels}) > 1
    policies = sorted({e["policy"] for e in table})
    colours = {p: plt.get_cmap("tab10")(k % 10) for k, p in enumerate(policies)}
    fig, axes = plt.subplots(2, len(panels), figsize=(4.2 * len(panels) + 2.4, 6.6),
                             squeeze=False, sharex="col", layout="constrained")
    constant = [e["delay"] for e in table if e["delay"] != SCENARIO_DELAY]
    dodge = 0.006 * (max(constant, default=0.0) or 1.0)
    for col, (scenario, topology) in enumerate(panels):
        top, bottom = axes[0, col], axes[1, col]
        mine = [e for e in table if (e["scenario"], e["topology"]) == (scenario, topology)]
        positive = [v for e in mine if e["delay"] != SCENARIO_DELAY
                    for v in e["formation_error"][:2] if v > 0]  # NaN compares False
        floor = 0.5 * min(positive, default=1.0)  # the bottom of the log axis (m)
        for policy in policies:
            entries = sorted((e for e in mine if e["policy"] == policy
                              and e["delay"] != SCENARIO_DELAY), key=lambda e: e["delay"])
            if not entries:
                continue
            # Dodge the policies sideways a little, so that bars at one delay stay apart.
            shift = (policies.index(policy) - (len(policies) - 1) / 2) * dodge
            delays = [e["delay"] + shift for e in entries]
            for ax, metric in ((top, "formation_error"), (bottom, "success")):
                mean, low, high = (np.array([e[metric][k] for e in entries]) for k in range(3))
                if metric == "formation_error":
                    # A log axis cannot show zero: an interval reaching it runs off the bottom.
                    low = np.where(low > 0, low, floor * 1e-3)
                below = np.nan_to_num(mean - low)
                yerr = np.vstack([below, np.nan_to_num(high - mean)])
                ax.errorbar(delays, mean, yerr=yerr, marker="o", ms=3, capsize=2,
                            color=colours[policy], label=policy)
        for ax in (top, bottom):
            ax.axvline(margins[topology], color="k", ls="--", lw=1, label="exact margin")
            ax.grid(alpha=0.3)
        top.set_yscale("log")
        top.set_ylim(bottom=floor)
        top.set_title((f"{scenario}\n" if several else "")
                      + f"{topology} graph: exact margin {margins[topology]:.3f} s")
        top.set_ylabel("formation error (m)")
        bottom.set_ylabel("success rate")
        bottom.set_ylim(-0.05, 1.05)
        bottom.set_xlabel("constant delay (s)")
        if not any(e["delay"] != SCENARIO_DELAY for e in mine):
            for ax in (top, bottom):
                ax.text(0.5, 0.5, "no constant delays in this sweep", ha="center",
                        va="center", transform=ax.transAxes)
    handles, labels = axes[1, 0].get_legend_handles_labels()
    for ax in axes.flat:  # every policy and the margin line, once, from whichever panel has it
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            if label not in labels:
                handles.append(handle)
                labels.append(label)
    fig.legend(handles, labels, loc="outside right upper", fontsize=8,
               title="policy (both rows)", title_fontsize=8)
    return fig


def _robustness_plot(table: list[dict], margins: dict[str, float], path: Path) -> None:
    _save_figure(robustness_figure(table, margins), path)
