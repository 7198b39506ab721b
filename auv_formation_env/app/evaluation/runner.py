"""Running jobs: one unit of work (the jobs of one policy and scenario) as the worlds of one
batch, in worker processes or on Ray; finished units are appended to the working file at once,
so an interrupted sweep loses at most the units in flight.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

from ...extras import missing_extra
from ...util.atomic import atomic_write_text
from ...util.lock import check_free, folder_lock
from ...util.runtime import die_with_parent
from ...validation import InputError
from .report import write_report
from .store import digest_lines, prior_rows, read_rows, row_line, sweep_manifest, write_rows
from .sweep import (
    DIGESTS,
    EPISODES,
    MANIFEST,
    WORKERS_PER_CORE,
    WORKING,
    Sweep,
    _scenario_for,
    delay_label,
    max_workers,
    memory_caps,
    unit_key,
    units,
    validate,
    work_units,
)


def episode_row(job: dict, episode, scenario) -> dict:
    """An episode's CSV row (no wall-clock fields, so runs compare bit for bit): its metrics, how
    and when it ended, the conditions it drew, and the exact delay margin of its graph."""
    from ..simulation import episode_metrics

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
    from ...analysis import delay_margin

    a = np.asarray(adjacency, dtype=float)
    key = a.tobytes()
    if key not in _MARGINS:
        _MARGINS[key] = float(delay_margin(a, gamma=2.0, form="eq16", leader="exact"))
    return _MARGINS[key]


def run_job(job: dict, duration: float, overrides: dict) -> dict:
    """One episode on its own (the reference that :func:`run_unit` equals, bit for bit)."""
    from ...environment import AUVFormationEnv
    from ..policies import resolve_policy
    from ..simulation import run_episode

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
    from ..policies import resolve_policy
    from ..simulation import run_episodes

    if len({unit_key(job) for job in jobs}) > 1:
        raise InputError(f"jobs: got jobs of {len({unit_key(j) for j in jobs})} policy and "
                         "scenario pairs; allowed: the jobs of one (see units())")
    built: dict[tuple, object] = {}
    scenarios = []
    for job in jobs:
        key = (job["topology"], delay_label(job["delay"]))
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


def _init_worker(parent: int | None = None) -> None:
    """Single-threaded numerics, Ctrl-C left to the parent, which stops the workers itself
    (otherwise every worker prints its own traceback), and, given the ``parent``'s pid, a
    worker that ends when its parent does, whatever ends it (:func:`die_with_parent`)."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if parent is not None:
        die_with_parent(parent)
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:
        pass


#: Where a sweep's cells run (``evaluate --backend``): a local process pool, or Ray tasks.
EXECUTORS = ("process", "ray")


def evaluate(sweep: Sweep, out: Path, workers: int = 2, resume: bool = False,
             progress: bool = True, executor: str = "process") -> Path:
    """Run the sweep into ``out``; returns the path of ``episodes.csv``.

    Everything is checked before anything is written (:func:`validate`, the manifest, the rows
    already there). ``executor="process"`` runs cells in a local process pool of at most
    ``workers`` processes (1: in this process); ``"ray"`` sends each cell to Ray as a task
    (joining a running cluster if ``ray.init`` was called, else starting a local one with
    ``workers`` CPUs). Both write the same rows in the same order. On ``KeyboardInterrupt`` the
    workers are stopped and the rows appended so far are kept for ``resume``.
    """
    if executor not in EXECUTORS:
        raise InputError(f"executor (--backend): got {executor!r}; allowed: "
                         f"{', '.join(EXECUTORS)}")
    cap = max_workers()
    if not isinstance(workers, int) or isinstance(workers, bool) or not 1 <= workers <= cap:
        raise InputError(f"workers: got {workers!r}; allowed: 1 to {cap} ({WORKERS_PER_CORE} "
                         f"per core on {os.cpu_count() or 1} cores)")
    if executor == "ray":
        try:
            import ray  # noqa: F401
        except ImportError:
            raise InputError(f"executor (--backend): 'ray' needs Ray; "
                             f"{missing_extra('it', 'ray')}") from None
    check_free(out)  # a sweep running there is named, not its files
    validate(sweep, out, resume)
    made = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    try:
        with folder_lock(out):
            validate(sweep, out, resume)  # again: another sweep may have written meanwhile
            return _evaluate_locked(sweep, out, workers, resume, progress, executor)
    except BaseException:  # refused (busy, or changed meanwhile) or stopped: a folder made
        if made:            # here and still empty is taken away again
            with contextlib.suppress(OSError):
                out.rmdir()  # only if still empty
        raise


def _evaluate_locked(sweep: Sweep, out: Path, workers: int, resume: bool, progress: bool,
                     executor: str) -> Path:
    manifest = sweep_manifest(sweep)
    rows = prior_rows(sweep, out, manifest) if resume else {}
    atomic_write_text(out / MANIFEST, json.dumps(manifest, indent=1) + "\n")
    working = out / WORKING
    write_rows(working, rows, _order(sweep))  # what is done, a whole last row to append after
    kept = [rows[j] for j in _order(sweep) if j in rows]
    atomic_write_text(out / DIGESTS, digest_lines(kept))
    todo = units((job for job in sweep.iter_jobs() if job["job"] not in rows),
                 memory_caps(sweep))
    todo = _first_of_each_scenario(todo)
    _announce_compile(todo, sweep)
    bar = _progress(sweep.size, len(rows), progress)
    try:
        with working.open("a", encoding="utf-8", newline="") as handle, \
                (out / DIGESTS).open("a", encoding="utf-8", newline="") as digests, \
                contextlib.closing(_run_units(todo, sweep, workers, executor)) as results:
            for cell_rows in results:
                handle.write("".join(row_line(row) for row in cell_rows))
                handle.flush()  # a killed run keeps every finished cell
                digests.write(digest_lines(cell_rows))  # after the rows: a row without one
                digests.flush()  # is run again
                rows.update((row["job"], row) for row in cell_rows)
                bar(len(cell_rows))
    finally:
        bar(0, close=True)
    path = out / EPISODES
    write_rows(path, rows, _order(sweep))
    atomic_write_text(out / DIGESTS, digest_lines(rows[j] for j in _order(sweep)))
    working.unlink()
    write_report(sweep, read_rows(path), out)
    return path


def _model_of(cell: list[dict], sweep: Sweep) -> str:
    return _scenario_for(cell[0]["scenario"], cell[0]["topology"], cell[0]["delay"],
                         sweep.duration, sweep.overrides).model


def _first_of_each_scenario(todo: list[list[dict]]) -> list[list[dict]]:
    """The units with the first of each scenario moved to the front, so that on a first run the
    workers compile the kernels of different models side by side (the rows are written in the
    canonical order whatever order the units run in)."""
    first: dict[str, int] = {}
    for k, cell in enumerate(todo):
        first.setdefault(cell[0]["scenario"], k)
    lead = sorted(first.values())
    rest = set(range(len(todo))) - set(lead)
    return [todo[k] for k in lead] + [todo[k] for k in sorted(rest)]


def _announce_compile(todo: list[list[dict]], sweep: Sweep) -> None:
    """The one line on stderr while a first run compiles its kernels."""
    from ...backend import resolve_backend
    from ...kernels.first_run import announce

    if todo and resolve_backend() == "numba":
        scenarios = {cell[0]["scenario"]: cell for cell in todo}
        announce("auv-formation evaluate", [_model_of(c, sweep) for c in scenarios.values()],
                 "numba")


def _order(sweep: Sweep) -> Iterator[str]:
    """The job ids in canonical order, made as they are written."""
    return (job["job"] for job in sweep.iter_jobs())


def _run_units(todo: list[list[dict]], sweep: Sweep, workers: int,
               executor: str) -> Iterator[list[dict]]:
    """Yield each cell's rows as it finishes."""
    if executor == "ray":
        yield from _run_units_on_ray(work_units(todo, workers), sweep, workers)
    elif workers == 1 or sum(len(cell) for cell in todo) <= 1:
        for cell in todo:
            yield run_unit(cell, sweep.duration, sweep.overrides)
    else:
        parts = work_units(todo, workers)
        yield from _run_units_in_processes(parts, sweep, min(workers, len(parts)))


def _run_units_in_processes(todo: list[list[dict]], sweep: Sweep,
                            workers: int) -> Iterator[list[dict]]:
    pool = ProcessPoolExecutor(max_workers=workers, initializer=_init_worker,
                               initargs=(os.getpid(),))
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
    """A Ray task. Ray may run it in the calling process, so the Ctrl-C handler it replaces is
    put back afterwards: an in-process sweep must not leave the user's Ctrl-C ignored (nor the
    processes it starts later, which would inherit the ignored signal)."""
    previous = signal.getsignal(signal.SIGINT)
    _init_worker()
    try:
        return run_unit(jobs, duration, overrides)
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)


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
