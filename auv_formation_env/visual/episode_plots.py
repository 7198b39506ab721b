"""Figures of an episode like the paper's Fig. 5 and 6; matplotlib is imported only here."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .png import save_png

#: The leader (virtual or a vehicle) is drawn black and dashed; the followers take matplotlib's
#: colour cycle, which has no black, so no follower looks like it (the cycle's red, C3, did).
LEADER_STYLE: dict[str, Any] = {"color": "black", "ls": "--"}


def _save(fig, path: Path) -> Path:
    return save_png(fig, path, dpi=90, tight=True)


def episode_figures(episode, out: Path, title: str) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    n = episode.followers.shape[1]
    fig, ax = plt.subplots(figsize=(6, 5))
    ax.plot(episode.leader[:, 1], episode.leader[:, 0], lw=1.5, label="leader", **LEADER_STYLE)
    for i in range(n):
        ax.plot(episode.followers[:, i, 1], episode.followers[:, i, 0], lw=1,
                label=f"follower {i}")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_title(f"{title}: top view (cf. Fig. 5A)")
    ax.legend(fontsize=7)
    written.append(_save(fig, out / "top_view.png"))

    fig = plt.figure(figsize=(6, 5))
    ax = fig.add_subplot(projection="3d")
    ax.plot(*episode.leader[:, 0:3].T, lw=1.5, label="leader", **LEADER_STYLE)
    for i in range(n):
        ax.plot(*episode.followers[:, i, 0:3].T, lw=1)
    ax.set_xlabel("north (m)")
    ax.set_ylabel("east (m)")
    ax.set_zlabel("depth (m)")
    ax.invert_zaxis()
    ax.set_title(f"{title}: 3-D (cf. Fig. 5B)")
    written.append(_save(fig, out / "view_3d.png"))

    t = episode.time
    accel_t = t[1:]
    fig, axes = plt.subplots(3, 3, figsize=(11, 8), sharex=True)
    for axis, name in enumerate("xyz"):
        for i in range(n):
            axes[0, axis].plot(t, episode.followers[:, i, axis], lw=0.8)
            axes[1, axis].plot(t, episode.followers[:, i, 3 + axis], lw=0.8)
            column = i + episode.accelerations.shape[1] - n
            axes[2, axis].plot(accel_t, episode.accelerations[:, column, axis], lw=0.8)
        axes[0, axis].plot(t, episode.leader[:, axis], lw=1, **LEADER_STYLE)
        axes[1, axis].plot(t, episode.leader[:, 3 + axis], lw=1, **LEADER_STYLE)
        axes[0, axis].set_title(f"{name}")
        axes[2, axis].set_xlabel("t (s)")
    axes[0, 0].set_ylabel("position (m)")
    axes[1, 0].set_ylabel("velocity (m/s)")
    axes[2, 0].set_ylabel("acceleration (m/s²)")
    fig.suptitle(f"{title}: states against time (cf. Fig. 6)")
    written.append(_save(fig, out / "states.png"))

    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.semilogy(accel_t, np.maximum(episode.formation_error.mean(axis=1), 1e-6))
    ax.set_xlabel("t (s)")
    ax.set_ylabel("mean formation error (m)")
    ax.set_title(f"{title}: formation error")
    ax.grid(True, which="both", alpha=0.3)
    written.append(_save(fig, out / "formation_error.png"))
    return written
