"""The evaluation harness: policies x scenarios x delays x topologies x seeds, on identical seeds.

Every episode is a job with a stable id. For a given seed every policy meets identical conditions,
because the environment draws initial states, topology, every delay and every drop from the seed
alone. Jobs run in worker processes. ``episodes.csv`` (one row per episode, in canonical job order)
is rewritten atomically as results arrive, so an interrupted sweep loses nothing; ``resume=True``
skips the jobs already in it, so it repeats nothing. ``report.md`` and ``robustness.png`` summarise
the sweep: means with 95 % confidence intervals, and each metric against delay with the exact delay
margin marked.
"""

from __future__ import annotations

import csv
import io
import itertools
import math
import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .atomic import atomic_write_text

COLUMNS = (
    "job", "policy", "scenario", "delay", "topology", "seed", "formation_error",
    "final_formation_error", "max_formation_error", "settling_time", "success",
    "control_energy", "min_separation", "collision_steps",
)
METRICS = ("formation_error", "settling_time", "success", "control_energy", "min_separation",
           "collision_steps")


#: The delay setting that keeps each scenario's own delay and loss model, randomisation included
#: (for example ``paper-random-delay``: a delay model and bound drawn per episode from the seed).
SCENARIO_DELAY = "scenario"


@dataclass(frozen=True)
class Sweep:
    """What to evaluate. ``delays`` are constant delays (s), or "scenario" for each scenario's own
    delay and loss models (random ones included); ``topologies`` are graph kinds."""

    policies: tuple[str, ...] = ("paper-consensus", "paper-consensus:symmetric",
                                 "leader-follower", "predictor", "random", "zero", "ppo-paper")
    scenarios: tuple[str, ...] = ("paper-homogeneous",)
    delays: tuple[float | str, ...] = (0.0, 0.1, 0.2, 0.5, 1.0)
    topologies: tuple[str, ...] = ("paper", "ring", "star")
    seeds: tuple[int, ...] = tuple(range(20))
    duration: float = 20.0
    overrides: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in ("policies", "scenarios", "delays", "topologies", "seeds"):
            if len(getattr(self, name)) == 0:
                raise ValueError(f"{name}: got an empty list; allowed: at least one value")
        bad = [d for d in self.delays if d != SCENARIO_DELAY
               and not (isinstance(d, (int, float)) and math.isfinite(d) and d >= 0)]
        if bad:
            raise ValueError(f"delays: got {bad}; allowed: finite delays >= 0 s, or "
                             f"{SCENARIO_DELAY!r}")
        if not (math.isfinite(self.duration) and self.duration > 0):
            raise ValueError(f"duration: got {self.duration!r}; allowed: > 0 s")

    def jobs(self) -> list[dict]:
        """Every episode, in canonical order (the order of the CSV's rows)."""
        out = []
        for scenario, topology, delay, seed, policy in itertools.product(
                self.scenarios, self.topologies, self.delays, self.seeds, self.policies):
            tau = delay if delay == SCENARIO_DELAY else f"{delay:g}"
            job = f"{policy}|{scenario}|{topology}|tau={tau}|seed={seed}"
            out.append({"job": job, "policy": policy, "scenario": scenario, "delay": delay,
                        "topology": topology, "seed": seed})
        return out


def scenario_base(name: str):
    """A preset name as is, or the scenario of a TOML file (``save_toml`` writes one)."""
    if name.endswith(".toml"):
        from .task.scenario import load_toml

        return load_toml(name)
    return name


def validate(sweep: Sweep, out: Path) -> None:
    """Fail before any work: unknown policies or scenarios, unreadable checkpoints, an output
    folder that cannot be written."""
    from .policies import resolve_policy
    from .task.scenario import get_scenario

    for name in sweep.policies:
        resolve_policy(name, 4, 2.0)
    for name in sweep.scenarios:
        for topology in sweep.topologies:
            get_scenario(scenario_base(name), topology={"kind": topology},
                         duration=sweep.duration, **sweep.overrides)
    target = out if out.exists() else out.parent
    if target.exists() and not os.access(target, os.W_OK):
        raise OSError(f"output folder is not writable: {target}")


def run_job(job: dict, duration: float, overrides: dict) -> dict:
    """One episode; returns its CSV row (no wall-clock fields, so runs compare bit for bit)."""
    from .environment import AUVFormationEnv
    from .policies import resolve_policy
    from .simulation import episode_metrics, run_episode
    from .task.scenario import get_scenario

    conditions = {"topology": {"kind": job["topology"]}, "duration": duration}
    if job["delay"] != SCENARIO_DELAY:
        conditions["delay"] = {"kind": "constant", "tau": float(job["delay"])}
        conditions["randomisation"] = {"delay_kinds": [], "loss_range": [0.0, 0.0],
                                       "topology_kinds": []}
    else:
        conditions["randomisation"] = {"topology_kinds": []}  # the sweep fixes the graph
    scenario = get_scenario(scenario_base(job["scenario"]), **conditions, **overrides)
    policy = resolve_policy(job["policy"], scenario.neighbour_slots, scenario.max_acceleration,
                            scenario)
    episode = run_episode(AUVFormationEnv(scenario), policy, int(job["seed"]))
    m = episode_metrics(episode, scenario.dt, scenario.success_threshold)
    # Steps during which some agent was closer than the collision distance to another vehicle.
    collision_steps = int(np.sum(np.any(episode.min_separation < scenario.collision_distance,
                                        axis=1)))
    return {**job, "formation_error": m["rms_last_quarter"],
            "final_formation_error": m["final_formation_error"],
            "max_formation_error": m["max_formation_error"],
            "settling_time": m["settling_time"], "success": int(m["converged"]),
            "control_energy": m["control_energy"], "min_separation": m["min_separation"],
            "collision_steps": collision_steps}


def _init_worker() -> None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:
        pass


def _format(value) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    return str(value)


def read_rows(path: Path) -> dict[str, dict]:
    if not path.exists():
        return {}
    with path.open() as handle:
        reader = csv.DictReader(handle)
        if reader.fieldnames is None or tuple(reader.fieldnames) != COLUMNS:
            raise ValueError(f"{path}: not an episodes file of this version (columns differ); "
                             "allowed: resume only into a folder written by evaluate")
        return {row["job"]: row for row in reader}


def write_rows(path: Path, rows: dict[str, dict], order: list[str]) -> None:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(COLUMNS)
    for job in order:
        if job in rows:
            row = rows[job]
            writer.writerow([row[c] if isinstance(row[c], str) else _format(row[c])
                             for c in COLUMNS])
    atomic_write_text(path, buffer.getvalue())


BACKENDS = ("process", "ray")


def evaluate(sweep: Sweep, out: Path, workers: int = 2, resume: bool = False,
             progress: bool = True, backend: str = "process") -> Path:
    """Run the sweep into ``out``; returns the path of ``episodes.csv``.

    ``backend="process"`` uses a local process pool; ``"ray"`` sends each episode to Ray as a
    task (joining a running cluster if ``ray.init`` was called, else starting a local one with
    ``workers`` CPUs). Both write the same rows in the same order.
    """
    if backend not in BACKENDS:
        raise ValueError(f"backend: got {backend!r}; allowed: {', '.join(BACKENDS)}")
    if backend == "ray":
        try:
            import ray  # noqa: F401
        except ImportError:
            raise ValueError("backend: 'ray' needs Ray (pip install -e '.[ray]')") from None
    validate(sweep, out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "episodes.csv"
    jobs = sweep.jobs()
    order = [j["job"] for j in jobs]
    rows = read_rows(path) if resume else {}
    if not resume and path.exists():
        raise ValueError(f"{path} exists; allowed: --resume to continue it, or another --out")
    todo = [j for j in jobs if j["job"] not in rows]
    bar = _progress(len(jobs), len(jobs) - len(todo), progress)
    if backend == "ray":
        for row in _run_on_ray(todo, sweep, workers):
            rows[row["job"]] = row
            write_rows(path, rows, order)
            bar(1)
    elif workers <= 1:
        for job in todo:
            rows[job["job"]] = run_job(job, sweep.duration, sweep.overrides)
            write_rows(path, rows, order)
            bar(1)
    else:
        with ProcessPoolExecutor(max_workers=workers, initializer=_init_worker) as pool:
            futures = [pool.submit(run_job, job, sweep.duration, sweep.overrides)
                       for job in todo]
            for future in as_completed(futures):
                row = future.result()
                rows[row["job"]] = row
                write_rows(path, rows, order)
                bar(1)
    bar(0, close=True)
    write_report(sweep, read_rows(path), out)
    return path


def _job_in_worker(job: dict, duration: float, overrides: dict) -> dict:
    _init_worker()
    return run_job(job, duration, overrides)


def _run_on_ray(todo: list[dict], sweep: Sweep, workers: int):
    """Yield rows as Ray tasks finish."""
    import ray

    started = not ray.is_initialized()
    if started:
        ray.init(num_cpus=max(workers, 1), include_dashboard=False, log_to_driver=False,
                 configure_logging=False)
    try:
        task = ray.remote(num_cpus=1)(_job_in_worker)
        pending = [task.remote(job, sweep.duration, sweep.overrides) for job in todo]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            yield ray.get(done[0])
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

def _ci95(values: np.ndarray) -> tuple[float, float]:
    """Mean and the half-width of its 95 % confidence interval (Student t)."""
    from scipy import stats

    values = values[np.isfinite(values)]
    if len(values) == 0:
        return math.nan, math.nan
    if len(values) == 1:
        return float(values[0]), math.nan
    half = stats.t.ppf(0.975, len(values) - 1) * values.std(ddof=1) / math.sqrt(len(values))
    return float(values.mean()), float(half)


def aggregate(rows: dict[str, dict]) -> list[dict]:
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
        for metric in METRICS:
            values = np.array([float(r[metric]) if r[metric] not in ("", None) else math.nan
                               for r in members])
            entry[metric] = _ci95(values)
            if metric == "settling_time":
                entry["settled"] = int(np.isfinite(values).sum())
        out.append(entry)
    return out


def _delay_label(delay) -> str:
    return delay if delay == SCENARIO_DELAY else f"{delay:g}"


def _sort_key(key: tuple) -> tuple:
    policy, scenario, topology, delay = key
    return (policy, scenario, topology, (1, 0.0) if delay == SCENARIO_DELAY else (0, delay))


def write_report(sweep: Sweep, rows: dict[str, dict], out: Path) -> Path:
    from .analysis import exact_margin_sweep
    from .comms.generators import from_kind

    table = aggregate(rows)
    margins = {}
    for topology in sweep.topologies:
        topo, _ = from_kind(topology, n=5, rng=np.random.default_rng(0))
        margins[topology] = exact_margin_sweep(topo.adjacency, 2.0, "eq16")
    lines = [
        "# Evaluation report", "",
        f"{len(rows)} episodes: policies {', '.join(sweep.policies)}; scenarios "
        f"{', '.join(sweep.scenarios)}; delays "
        f"{', '.join(d if d == SCENARIO_DELAY else f'{d:g} s' for d in sweep.delays)}"
        f" ('scenario': each scenario's own delay and loss models); topologies "
        f"{', '.join(sweep.topologies)}; seeds {sweep.seeds[0]}..{sweep.seeds[-1]}"
        f" ({len(sweep.seeds)}); {sweep.duration:g} s episodes. Every policy meets identical "
        "conditions for a given seed.", "",
        "Formation error: RMS over the last quarter of the episode of the mean distance to the "
        "slots (m). Success: settled below the scenario's threshold and stayed there. Values are "
        "means ± 95 % confidence half-widths (Student t) over seeds.", "",
        "Exact delay margins of Eq. 16 with gamma = 2 on the double integrator: "
        + ", ".join(f"{k} {v:.4f} s" for k, v in margins.items()) + ".", "",
        "| topology | delay (s) | policy | formation error (m) | success | settling (s, settled) "
        "| control energy | min separation (m) | collision steps |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for e in table:
        def cell(metric, digits=2, e=e):
            mean, half = e[metric]
            if math.isnan(mean):
                return "–"
            return f"{mean:.{digits}f}" + ("" if math.isnan(half) else f" ± {half:.{digits}f}")
        lines.append(
            f"| {e['topology']} | {_delay_label(e['delay'])} | {e['policy']} | "
            f"{cell('formation_error')} | "
            f"{cell('success')} | {cell('settling_time', 1)} ({e['settled']}/{e['episodes']}) | "
            f"{cell('control_energy', 0)} | {cell('min_separation')} | "
            f"{cell('collision_steps', 1)} |")
    lines += ["", "![robustness](robustness.png)", ""]
    atomic_write_text(out / "report.md", "\n".join(lines))
    _robustness_plot(table, margins, out / "robustness.png")
    return out / "report.md"


def _robustness_plot(table: list[dict], margins: dict[str, float], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .atomic import atomic_write_bytes

    topologies = sorted({e["topology"] for e in table})
    fig, axes = plt.subplots(2, len(topologies), figsize=(5 * len(topologies), 7), squeeze=False)
    for col, topology in enumerate(topologies):
        for policy in sorted({e["policy"] for e in table}):
            entries = sorted((e for e in table if e["topology"] == topology
                              and e["policy"] == policy and e["delay"] != SCENARIO_DELAY),
                             key=lambda e: e["delay"])
            if not entries:
                continue
            delays = [e["delay"] for e in entries]
            for row, metric in enumerate(("formation_error", "success")):
                means = np.array([e[metric][0] for e in entries])
                halves = np.nan_to_num(np.array([e[metric][1] for e in entries]))
                axes[row, col].errorbar(delays, means, yerr=halves, marker="o", ms=3,
                                        capsize=2, label=policy)
        for row, label in enumerate(("formation error (m)", "success rate")):
            ax = axes[row, col]
            ax.axvline(margins[topology], color="k", ls="--", lw=1)
            ax.set_xlabel("constant delay (s)")
            ax.set_ylabel(label)
            ax.set_title(f"{topology}: exact margin {margins[topology]:.3f} s (dashed)")
            if row == 0:
                ax.set_yscale("log")
        axes[0, col].legend(fontsize=7)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=90, bbox_inches="tight")
    plt.close(fig)
    atomic_write_bytes(path, buffer.getvalue())
