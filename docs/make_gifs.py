"""Make the GIF that heads each environment page, with the project's own renderer.

Run from the repository root: ``python docs/make_gifs.py [preset ...]``. Each GIF is one seeded
episode of the preset under the ``predictor`` baseline, rendered by the environment itself
(``render_mode="rgb_array"``), every few steps, shrunk and palette-reduced to stay well under 1 MB.
The GIFs are committed (``docs/_static/gifs/``); the docs build does not run this script.
"""

from __future__ import annotations

import io
import sys
from pathlib import Path

import numpy as np
from PIL import Image

import auv_formation_env as afe
from auv_formation_env.baselines import make_policy

OUT = Path(__file__).parent / "_static" / "gifs"
#: preset -> (seconds of episode to show, overrides); ~60 frames each.
EPISODES = {
    "paper-homogeneous": (30.0, {}),
    "paper-heterogeneous": (30.0, {}),
    "paper-random-delay": (30.0, {}),
    "switching-topology": (30.0, {}),
    "paper-remus": (60.0, {}),
    "remus-hybrid": (120.0, {}),
}
FRAMES = 60
SIZE = 280  # pixels, square


def _compress(frame: np.ndarray) -> Image.Image:
    image = Image.fromarray(frame).resize((SIZE, SIZE), Image.LANCZOS)
    return image.quantize(colors=64, method=Image.MEDIANCUT)


def episode_frames(preset: str, seconds: float, overrides: dict) -> list[Image.Image]:
    """One seeded episode of ``preset`` under ``predictor``, ``FRAMES`` rendered frames."""
    env = afe.parallel_env(preset, render_mode="rgb_array", duration=seconds, **overrides)
    scenario = env.scenario
    policy = make_policy("predictor", scenario.neighbour_slots, scenario.max_acceleration)
    observations, _ = env.reset(seed=0)
    steps = round(seconds / scenario.dt)
    every = max(1, steps // FRAMES)
    frames = [_compress(env.render())]
    step = 0
    while env.agents:
        actions, _ = policy.predict(observations)
        observations, *_ = env.step(actions)
        step += 1
        if step % every == 0 and env.agents:
            frames.append(_compress(env.render()))
    env.close()
    return frames


def write_gif(frames: list[Image.Image], path: Path) -> int:
    buffer = io.BytesIO()
    frames[0].save(buffer, format="GIF", save_all=True, append_images=frames[1:],
                   duration=120, loop=0, optimize=True)
    path.write_bytes(buffer.getvalue())
    return len(buffer.getvalue())


def main(presets: list[str]) -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    for preset in presets or list(EPISODES):
        seconds, overrides = EPISODES[preset]
        frames = episode_frames(preset, seconds, overrides)
        size = write_gif(frames, OUT / f"{preset}.gif")
        print(f"{preset}: {len(frames)} frames, {size / 1024:.0f} KiB")


if __name__ == "__main__":
    main(sys.argv[1:])
