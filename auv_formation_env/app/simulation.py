"""Run one episode of a policy and summarise it: the application layer behind ``simulate``.

It drives the environment through its public API only (observations in, actions out, infos for
the true metrics), so a learned policy and a baseline are run by the same code.
"""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..environment import ENDINGS, AUVFormationEnv
from ..util.atomic import atomic_write_text


@dataclass(frozen=True)
class Episode:
    """Everything recorded from one episode, as arrays over steps."""

    time: np.ndarray  # (T + 1,)
    leader: np.ndarray  # (T + 1, 6) node 0: position and velocity
    followers: np.ndarray  # (T + 1, N, 6)
    reference: np.ndarray  # (T + 1, 6)
    offsets: np.ndarray  # (T + 1, N, 3)
    accelerations: np.ndarray  # (T, agents, 3) commanded, m/s^2 (actions x max_acceleration)
    formation_error: np.ndarray  # (T, agents) m, from infos
    min_separation: np.ndarray  # (T, agents) m, from infos
    rewards: np.ndarray  # (T, agents)
    agents: list[str]
    ended_by: str = "horizon"  # horizon, collision, left_region (or error, see run_episodes)
    end_time: float = 0.0  # s
    steps: int = 0
    end_detail: tuple[str, ...] = ()  # the colliding pair, or the agents that left the region
    conditions: dict | None = None  # the episode's seed and drawn conditions


class _Record:
    """An episode record of ``batch`` worlds, preallocated for the longest episode (no
    per-step Python objects: a list of per-step arrays and its stacked copy cost about three
    times the numbers; measured 1.9 kB per step and world against 0.58 kB here)."""

    def __init__(self, scenario: Any, batch: int, agents: int):
        frames, steps = scenario.max_steps + 1, scenario.max_steps
        n, nodes = scenario.n_followers, scenario.n_nodes
        self.time = np.zeros((frames, batch))
        self.nodes = np.zeros((frames, batch, nodes, 6))
        self.reference = np.zeros((frames, batch, 6))
        self.offsets = np.zeros((frames, batch, n, 3))
        self.actions = np.zeros((steps, batch, agents, 3))
        self.errors = np.zeros((steps, batch, agents))
        self.separations = np.zeros((steps, batch, agents))
        self.rewards = np.zeros((steps, batch, agents))

    def frame(self, k: int, snapshot) -> None:
        self.time[k] = snapshot.time
        self.nodes[k, ..., 0:3] = snapshot.node_position
        self.nodes[k, ..., 3:6] = snapshot.node_velocity
        self.reference[k, :, 0:3] = snapshot.reference_position
        self.reference[k, :, 3:6] = snapshot.reference_velocity
        self.offsets[k] = snapshot.node_offset[:, 1:]

    def episode(self, w: int, names, max_acceleration, ended_by, end_time, steps, detail,
                conditions) -> Episode:
        """World ``w``'s episode: views of the record up to its end (no copy)."""
        frames = slice(0, steps + 1)
        return Episode(time=self.time[frames, w], leader=self.nodes[frames, w, 0],
                       followers=self.nodes[frames, w, 1:], reference=self.reference[frames, w],
                       offsets=self.offsets[frames, w],
                       accelerations=self.actions[:steps, w] * max_acceleration,
                       formation_error=self.errors[:steps, w],
                       min_separation=self.separations[:steps, w],
                       rewards=self.rewards[:steps, w], agents=list(names), ended_by=ended_by,
                       end_time=float(end_time), steps=int(steps), end_detail=tuple(detail),
                       conditions=conditions)


def record_bytes(scenario: Any) -> int:
    """Memory (bytes) of one world's episode record (:class:`_Record`) and its accelerations:
    ``(max_steps + 1)`` frames of ``8 (1 + 6 n_nodes + 6 + 3 n_followers)`` bytes and
    ``max_steps`` steps of ``8 agents (3 + 3 + 3)`` (actions, accelerations; error, separation
    and reward), and 5 % more for what a step's temporaries leave (measured: the growth of a
    batch's peak equals the arrays' bytes to 0.1 %, so the 5 % is the margin)."""
    agents = scenario.n_followers + int(scenario.leader == "agent")
    frame = 8 * (1 + 6 * scenario.n_nodes + 6 + 3 * scenario.n_followers)
    step = 8 * agents * (3 + 3 + 3)
    return ((scenario.max_steps + 1) * frame + scenario.max_steps * step) * 21 // 20


def episode_bytes(scenario: Any) -> int:
    """Memory (bytes) of one world run as an episode: the world (its channel history and step
    arrays, ``core.world.world_bytes``) and its record (:func:`record_bytes`)."""
    from ..core.world import world_bytes

    return world_bytes(scenario) + record_bytes(scenario)


def shared_bytes(scenario: Any) -> int:
    """Memory (bytes) the worlds of a batch share and that grows with the episode: the
    reference path on the tick grid (``core.physics.ReferenceTable``: 10 values and a cosine
    and sine per tick, computed in blocks of 4096 ticks, twice over while a block is appended)."""
    ticks = -(-(scenario.max_steps + 1) // 4096) * 4096
    return 2 * ticks * 12 * 8


def batch_bytes(scenario: Any, batch: int) -> int:
    """Estimated memory (bytes) of ``batch`` episodes of ``scenario`` run as one batch
    (:func:`run_episodes`); measured within it (tracemalloc and RSS growth, tested)."""
    return batch * episode_bytes(scenario) + shared_bytes(scenario)


def most_worlds(scenario: Any) -> int:
    """The most worlds of ``scenario`` one batch may run within the batch memory bound (0: not
    even one)."""
    from ..core.world import batch_memory_limit

    room = batch_memory_limit() - shared_bytes(scenario)
    return max(room // episode_bytes(scenario), 0)


def check_episode_memory(scenario: Any, batch: int) -> None:
    """Refuse ``batch`` episodes of ``scenario`` whose estimate (:func:`batch_bytes`) passes
    the batch memory bound (``core.world.batch_memory_limit``), naming what sets it."""
    from ..core.world import batch_memory_limit
    from ..validation import InputError

    limit, each = batch_memory_limit(), episode_bytes(scenario)
    if batch_bytes(scenario, batch) > limit:
        raise InputError(
            f"duration: got {scenario.duration:g} s at dt {scenario.dt:g} s with a delay bound "
            f"of {scenario.max_delay:g} s: {batch} episode{'s' if batch > 1 else ''} of "
            f"{each / 2**30:.3g} GiB each (the channel history and the record of "
            f"{scenario.max_steps} steps); allowed: at most {limit / 2**30:g} GiB in all "
            "(a shorter duration or delay; $AUV_FORMATION_BATCH_GIB sets another bound)")


def run_episode(env: AUVFormationEnv, policy: Any, seed: int) -> Episode:
    """Roll out ``policy`` (anything with SB3's ``predict``) for one episode."""
    check_episode_memory(env.scenario, 1)
    obs, _ = env.reset(seed=seed)
    conditions = env.episode_conditions()
    names = list(env.agents)
    record = _Record(env.scenario, 1, len(names))
    record.frame(0, env.snapshot)
    memory, start = None, True  # a policy's own state, handed back as SB3's recurrent API does
    infos: dict = {}
    k = 0
    while env.agents:
        actions, memory = policy.predict(obs, state=memory, episode_start=start,
                                         deterministic=True)
        start = False
        obs, reward, _, _, infos = env.step(actions)
        record.frame(k + 1, env.snapshot)
        record.actions[k, 0] = [np.clip(np.asarray(actions[a], dtype=float), -1, 1)
                                for a in names]
        record.errors[k, 0] = [infos[a]["formation_error"] for a in names]
        record.separations[k, 0] = [infos[a]["min_separation"] for a in names]
        record.rewards[k, 0] = [reward[a] for a in names]
        k += 1
    end = infos[names[0]]
    ended_by = ENDINGS[end["ended_by"]]
    detail: tuple = ()
    if ended_by == "collision":
        detail = tuple(sorted("virtual_leader" if k < 0 else env.possible_agents[k]
                              for k in end["collision_pair"]))
    elif ended_by == "left_region":
        detail = _left(env.snapshot, 0, names, env.scenario.region_radius)
    return record.episode(0, names, env.scenario.max_acceleration, ended_by, end["end_time"],
                          end["steps"], detail, conditions)


def _left(snapshot, world: int, names: list[str], radius: float) -> tuple[str, ...]:
    """Agents of one world farther than the region radius from the reference point now."""
    distance = np.linalg.norm(snapshot.agent_position[world]
                              - snapshot.reference_position[world], axis=-1)
    return tuple(a for a, d in zip(names, distance, strict=True) if d > radius)


def run_episodes(scenario: Any, policy: Any, seeds: list[int],
                 conditions: list | None = None) -> list[Episode]:
    """One episode per seed, run as the worlds of one batch: each equals, bit for bit,
    :func:`run_episode` with that seed (worlds are independent, and a policy's memory is per
    row). ``conditions`` optionally gives each world its own scenario, differing only in its
    delay, loss and graph (see :class:`~.core.world.BatchedWorld`). A world that ends early is
    restarted with its own seed and its later steps are ignored, so it stays finite while the
    others finish."""
    from ..core.task import collision_pair
    from ..core.world import BatchedWorld

    variants = {id(v): v for v in (conditions or [scenario])}.values()
    check_episode_memory(max(variants, key=episode_bytes), len(seeds))
    world = BatchedWorld(scenario, batch=len(seeds), conditions=conditions)
    obs = world.reset(list(seeds))
    conditions = world.episode_conditions()
    batch, agents = len(seeds), world.n_agents
    names = (["leader"] if world.lead_agent else []) + [
        f"follower_{i}" for i in range(scenario.n_followers)]
    record = _Record(scenario, batch, agents)
    record.frame(0, world.snapshot)
    ends: list[tuple | None] = [None] * batch
    running = np.ones(batch, dtype=bool)
    memory, start = None, np.ones(batch * agents, dtype=bool)
    k = 0
    while running.any():
        actions, memory = policy.predict(obs.reshape(batch * agents, -1), state=memory,
                                         episode_start=start, deterministic=True)
        start = np.zeros(batch * agents, dtype=bool)
        actions = np.asarray(actions).reshape(batch, agents, 3)
        result = world.step(actions, agent_names=names)
        snapshot = world.snapshot
        record.frame(k + 1, snapshot)
        record.actions[k] = np.clip(actions.astype(float), -1, 1)
        record.errors[k] = result.formation_error
        record.separations[k] = result.min_separation
        record.rewards[k] = result.reward
        k += 1
        ended = np.nonzero(running & (result.terminated | result.truncated))[0]
        for w in ended:  # once per episode end, not per step
            how = str(result.ended_by[w])
            detail = (collision_pair(snapshot, w, world.agent_nodes, names)
                      if how == "collision" else
                      _left(snapshot, w, names, scenario.region_radius)
                      if how == "left_region" else ())
            ends[w] = (how, float(snapshot.time[w]), int(snapshot.ticks[w]), tuple(detail))
        if len(ended):
            running[ended] = False
            obs = world.reset_worlds(ended, [seeds[w] for w in ended])
            start = np.repeat(~running, agents)
        else:
            obs = result.observation
    return [record.episode(w, names, scenario.max_acceleration, *ends[w], conditions[w])
            for w in range(batch)]


def episode_metrics(episode: Episode, dt: float, threshold: float) -> dict:
    """Summary figures; the formation error is the mean over agents of the distance to the slot.

    ``settling_time``: the first time after which the formation error stays below ``threshold``
    (m) to the end (None if it never does); ``converged``: settled, and the error over the last
    quarter never exceeded the threshold; ``control_energy``: sum over agents and steps of
    |u|^2 dt with u the commanded acceleration (m^2/s^3); ``rms_last_quarter``: RMS formation error
    over the last quarter of the steps that ran. ``ended_by``, ``end_time`` and ``steps`` say how
    and when the episode ended; ``converged`` is defined only for an episode that reached the
    horizon, and is None (JSON null) for one that ended early (``ended_by`` says why).
    """
    error = episode.formation_error.mean(axis=1)
    t = episode.time[1:]
    above = np.nonzero(error >= threshold)[0]
    if len(above) == 0:
        settling = float(t[0])
    elif above[-1] == len(error) - 1:
        settling = None
    else:
        settling = float(t[above[-1] + 1])
    quarter = error[int(0.75 * len(error)):]
    return {
        "threshold_m": threshold,
        "final_formation_error": float(error[-1]),
        "max_formation_error": float(error.max()),
        "rms_last_quarter": float(np.sqrt(np.mean(quarter**2))),
        "settling_time": settling,
        "converged": (bool(settling is not None and quarter.max() < threshold)
                      if episode.ended_by == "horizon" else None),
        "ended_by": episode.ended_by,
        "end_time": episode.end_time,
        "steps": episode.steps,
        "end_detail": list(episode.end_detail),
        "control_energy": float(np.sum(episode.accelerations**2) * dt),
        "min_separation": float(episode.min_separation.min()),
        "return_mean": float(episode.rewards.sum(axis=0).mean()),
    }


def end_summary(episode: Episode) -> str:
    """One line on how the episode ended: ``ended_by=horizon end_time=60 s steps=1200`` and, for
    an early end, who was involved."""
    text = f"ended_by={episode.ended_by} end_time={episode.end_time:g} s steps={episode.steps}"
    if episode.ended_by == "collision":
        text += f" (collision between {' and '.join(episode.end_detail)})"
    elif episode.ended_by == "left_region":
        text += f" ({', '.join(episode.end_detail)} left the region)"
    return text


def write_trajectories(episode: Episode, path: Path) -> None:
    """CSV, one row per step and vehicle: t, vehicle, x, y, z, vx, vy, vz, slot_x, slot_y, slot_z;
    plain (``pandas.read_csv`` reads it as is). How the episode ended is in ``metrics.json``
    beside it (``ended_by``, ``end_time``, ``steps``, ``end_detail``)."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(["t", "vehicle", "x", "y", "z", "vx", "vy", "vz", "slot_x", "slot_y",
                     "slot_z"])
    for k, t in enumerate(episode.time):
        writer.writerow([f"{t:.6g}", "leader", *(f"{v:.9g}" for v in episode.leader[k]),
                         *(f"{v:.9g}" for v in episode.reference[k, 0:3])])
        slots = episode.reference[k, None, 0:3] + episode.offsets[k]
        for i, state in enumerate(episode.followers[k]):
            writer.writerow([f"{t:.6g}", f"follower_{i}", *(f"{v:.9g}" for v in state),
                             *(f"{v:.9g}" for v in slots[i])])
    atomic_write_text(path, buffer.getvalue())


def write_outputs(episode: Episode, metrics: dict, out: Path, title: str) -> list[Path]:
    """Trajectories CSV, metrics JSON and the figures; returns the files written."""
    from ..visual.episode_plots import episode_figures

    out.mkdir(parents=True, exist_ok=True)
    write_trajectories(episode, out / "trajectories.csv")
    atomic_write_text(out / "metrics.json", json.dumps(metrics, indent=2) + "\n")
    return [out / "trajectories.csv", out / "metrics.json", *episode_figures(episode, out, title)]
