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

from .atomic import atomic_write_text
from .environment import AUVFormationEnv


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


def run_episode(env: AUVFormationEnv, policy: Any, seed: int) -> Episode:
    """Roll out ``policy`` (anything with SB3's ``predict``) for one episode."""
    obs, _ = env.reset(seed=seed)
    names = list(env.agents)
    actions_log, errors, separations, rewards = [], [], [], []
    memory, start = None, True  # a policy's own state, handed back as SB3's recurrent API does
    while env.agents:
        actions, memory = policy.predict(obs, state=memory, episode_start=start,
                                         deterministic=True)
        start = False
        obs, reward, _, _, infos = env.step(actions)
        actions_log.append([np.clip(np.asarray(actions[a], dtype=float), -1, 1) for a in names])
        errors.append([infos[a]["formation_error"] for a in names])
        separations.append([infos[a]["min_separation"] for a in names])
        rewards.append([reward[a] for a in names])
    frames = env.history
    return Episode(
        time=np.array([f["time"] for f in frames]),
        leader=np.array([f["leader"] for f in frames]),
        followers=np.array([f["followers"] for f in frames]),
        reference=np.array([f["reference"] for f in frames]),
        offsets=np.array([f["offsets"] for f in frames]),
        accelerations=np.array(actions_log) * env.scenario.max_acceleration,
        formation_error=np.array(errors),
        min_separation=np.array(separations),
        rewards=np.array(rewards),
        agents=names,
    )


def episode_metrics(episode: Episode, dt: float, threshold: float) -> dict:
    """Summary figures; the formation error is the mean over agents of the distance to the slot.

    ``settling_time``: the first time after which the formation error stays below ``threshold``
    (m) to the end (None if it never does); ``converged``: settled, and the error over the last
    quarter never exceeded the threshold; ``control_energy``: sum over agents and steps of
    |u|^2 dt with u the commanded acceleration (m^2/s^3); ``rms_last_quarter``: RMS formation error
    over the last quarter of the episode.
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
        "converged": bool(settling is not None and quarter.max() < threshold),
        "control_energy": float(np.sum(episode.accelerations**2) * dt),
        "min_separation": float(episode.min_separation.min()),
        "return_mean": float(episode.rewards.sum(axis=0).mean()),
    }


def write_trajectories(episode: Episode, path: Path) -> None:
    """CSV, one row per step and vehicle: t, vehicle, x, y, z, vx, vy, vz, slot_x, slot_y, slot_z.
    """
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
    from .plots import episode_figures

    out.mkdir(parents=True, exist_ok=True)
    write_trajectories(episode, out / "trajectories.csv")
    atomic_write_text(out / "metrics.json", json.dumps(metrics, indent=2) + "\n")
    return [out / "trajectories.csv", out / "metrics.json", *episode_figures(episode, out, title)]
