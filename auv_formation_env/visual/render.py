"""Rendering: a top view of an episode (trajectories, leader, formation slots, links coloured by
message age) and a helper that writes an episode to GIF or MP4. matplotlib is imported only here,
and only when called.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..validation import InputError


def _plt(mode: str = "rgb_array"):
    """pyplot with a backend for the mode: off-screen (Agg) for frames, matplotlib's own choice of
    window for "human" where a display exists (it falls back to Agg without one)."""
    import os

    import matplotlib

    has_display = bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
                       or os.name == "nt" or os.uname().sysname == "Darwin")
    if not (mode == "human" and has_display) and matplotlib.get_backend().lower() not in (
            "agg", "module://matplotlib_inline.backend_inline"):
        try:
            matplotlib.use("Agg")
        except Exception:  # pragma: no cover - a GUI backend already in use
            pass
    import matplotlib.pyplot as plt

    return plt


def draw_top_view(ax, env) -> None:
    """Draw the current state of ``env`` (an AUVFormationEnv) onto ``ax``."""
    snapshot = env.world.snapshot
    history = env.history
    leader = np.array([h["leader"][0:2] for h in history])
    followers = np.array([h["followers"][:, 0:2] for h in history])
    ax.plot(leader[:, 1], leader[:, 0], color="tab:red", lw=1.5, label="leader")
    for i in range(followers.shape[1]):
        ax.plot(followers[:, i, 1], followers[:, i, 0], lw=0.8, color="tab:blue", alpha=0.6)
    now = history[-1]
    slots = now["reference"][None, 0:3] + now["offsets"]
    ax.scatter(slots[:, 1], slots[:, 0], marker="x", color="0.3", s=30, label="slots")
    ax.scatter(now["followers"][:, 1], now["followers"][:, 0], color="tab:blue", s=25,
               label="followers")
    ax.scatter([now["leader"][1]], [now["leader"][0]], marker="^", color="tab:red", s=60)
    nodes = np.concatenate((now["leader"][None, 0:3], now["followers"][:, 0:3]))
    count = env.world.episodes[0].plan.size
    receivers, senders = snapshot.link_receivers[0, :count], snapshot.link_senders[0, :count]
    ages = snapshot.channel.age[0, :count]
    finite = np.isfinite(ages)
    top = max(float(ages[finite].max()) if finite.any() else 1.0, 1e-6)
    cmap = _plt().get_cmap("viridis")
    pairs = set(zip(receivers.tolist(), senders.tolist(), strict=True))
    for link in range(count):
        i, j = int(receivers[link]), int(senders[link])
        if i < j and (j, i) in pairs:
            continue  # draw two-way pairs once
        color = cmap(min(ages[link] / top, 1.0)) if finite[link] else (0.8, 0.8, 0.8, 1.0)
        ax.plot(nodes[[i, j], 1], nodes[[i, j], 0], color=color, lw=0.8, alpha=0.8)
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_title(f"{env.scenario.name}  t = {now['time']:.1f} s  (links: age, max {top:.2f} s)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="upper left", fontsize=7)


def draw_3d_view(ax, env) -> None:
    """Trajectories in 3-D (north, east, depth; depth axis pointing down), like the paper's
    Fig. 5B."""
    history = env.history
    leader = np.array([h["leader"][0:3] for h in history])
    followers = np.array([h["followers"][:, 0:3] for h in history])
    ax.plot(leader[:, 0], leader[:, 1], leader[:, 2], color="tab:red", lw=1.5, label="leader")
    for i in range(followers.shape[1]):
        ax.plot(followers[:, i, 0], followers[:, i, 1], followers[:, i, 2], lw=0.8,
                color="tab:blue", alpha=0.7)
    now = history[-1]
    ax.scatter(*now["followers"][:, 0:3].T, color="tab:blue", s=20, label="followers")
    ax.scatter(*now["leader"][0:3], marker="^", color="tab:red", s=50)
    ax.set_xlabel("north (m)")
    ax.set_ylabel("east (m)")
    ax.set_zlabel("depth (m)")
    ax.invert_zaxis()
    ax.set_title(f"{env.scenario.name}  t = {history[-1]['time']:.1f} s")
    ax.legend(loc="upper left", fontsize=7)


def world_frame(snapshot, world: int, links: int, title: str) -> np.ndarray:
    """An RGB frame of one world of a batch now (no trajectories: a batch keeps no history):
    vehicles, formation slots and links coloured by the age of what they hold."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(4, 4), dpi=60)
    nodes = snapshot.node_position[world]
    slots = snapshot.reference_position[world][None] + snapshot.agent_offset[world]
    ax.scatter(slots[:, 1], slots[:, 0], marker="x", color="0.3", s=30)
    ax.scatter(nodes[1:, 1], nodes[1:, 0], color="tab:blue", s=25)
    ax.scatter([nodes[0, 1]], [nodes[0, 0]], marker="^", color="tab:red", s=60)
    ages = snapshot.channel.age[world, :links]
    finite = np.isfinite(ages)
    top = max(float(ages[finite].max()) if finite.any() else 1.0, 1e-6)
    cmap = plt.get_cmap("viridis")
    for link in range(links):
        i, j = snapshot.link_receivers[world, link], snapshot.link_senders[world, link]
        color = cmap(min(ages[link] / top, 1.0)) if finite[link] else (0.8, 0.8, 0.8, 1.0)
        ax.plot(nodes[[i, j], 1], nodes[[i, j], 0], color=color, lw=0.8, alpha=0.8)
    ax.set_title(f"{title}  t = {snapshot.time[world]:.1f} s", fontsize=8)
    ax.set_aspect("equal", adjustable="datalim")
    fig.canvas.draw()
    frame = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    plt.close(fig)
    return frame


class Renderer:
    """The figure an environment draws into, kept by that environment (one per instance, so two
    environments never share or leak a figure); made on the first frame, closed by :meth:`close`."""

    def __init__(self, mode: str, view: str):
        self.mode, self.view = mode, view
        self._figure: tuple[Any, Any] | None = None  # (matplotlib figure, axes)

    def frame(self, env) -> np.ndarray | None:
        """Draw ``env`` now: an RGB array in "rgb_array" mode, a window update (None) in "human"."""
        plt = _plt(self.mode)
        if self._figure is None:
            if self.view == "3d":
                fig = plt.figure(figsize=(6, 6), dpi=80)
                self._figure = (fig, fig.add_subplot(projection="3d"))
            else:
                self._figure = plt.subplots(figsize=(6, 6), dpi=80)
        fig, ax = self._figure
        ax.clear()
        (draw_3d_view if self.view == "3d" else draw_top_view)(ax, env)
        fig.canvas.draw()
        frame = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
        if self.mode == "human":
            plt.pause(0.001)
            return None
        return frame

    def close(self) -> None:
        if self._figure is not None:
            _plt(self.mode).close(self._figure[0])
            self._figure = None


def write_episode(frames: list[np.ndarray], path: str | Path, fps: int = 10) -> None:
    """Write RGB frames to a GIF (Pillow) or MP4 (needs ffmpeg) file."""
    from ..util.atomic import atomic_write_bytes

    path = Path(path)
    if not frames:
        raise InputError("frames: got none; allowed: at least one RGB frame")
    if path.suffix.lower() == ".gif":
        import io

        from PIL import Image

        images = [Image.fromarray(f) for f in frames]
        buffer = io.BytesIO()
        images[0].save(buffer, format="GIF", save_all=True, append_images=images[1:],
                       duration=int(1000 / fps), loop=0)
        atomic_write_bytes(path, buffer.getvalue())
        return
    if path.suffix.lower() == ".mp4":
        plt = _plt()
        from matplotlib.animation import FFMpegWriter

        if not FFMpegWriter.isAvailable():
            raise InputError("path: MP4 needs ffmpeg on PATH; allowed: a .gif path instead")
        fig, ax = plt.subplots()
        ax.axis("off")
        image = ax.imshow(frames[0])
        writer = FFMpegWriter(fps=fps)
        with writer.saving(fig, str(path), dpi=80):
            for frame in frames:
                image.set_data(frame)
                writer.grab_frame()
        plt.close(fig)
        return
    raise InputError(f"path: got {path.suffix!r}; allowed: .gif or .mp4")
