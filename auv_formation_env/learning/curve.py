"""Validation of a training run: deterministic episodes on fixed validation seeds, the curve of
their formation error against agent-steps (``eval.csv``, ``eval_curve.png``), and the actions of a
training model on any observation."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np


def act(model, observation: np.ndarray) -> np.ndarray:
    """Deterministic actions of a training model for observations of any K (set policy) or of
    its own length (mlp), with its observation normalisation."""
    import torch

    normaliser = model.get_vec_normalize_env()
    if normaliser is not None and normaliser.norm_obs:
        observation = normaliser.normalize_obs(observation)
    with torch.no_grad():
        actions = model.policy._predict(torch.as_tensor(observation, dtype=torch.float32), True)
    return np.clip(actions.numpy(), -1.0, 1.0)


def episode_errors(model, env, seed: int) -> np.ndarray:
    """RMS over the last quarter of the mean formation error, one per world of ``env`` (each
    world's first episode from ``seed + w``; a world that ends early is scored on what it ran)."""
    env.seed(seed)
    obs = env.reset()
    n, agents = env.n_worlds, env.n_agents
    trace, alive = [], np.ones(n, dtype=bool)
    while alive.any():
        obs, _, done, _ = env.step(act(model, obs))
        worlds_done = done.reshape(n, agents)[:, 0]
        error = env.last_formation_error.reshape(n, agents).mean(axis=1)
        trace.append(np.where(alive & ~worlds_done, error, np.nan))
        alive &= ~worlds_done
    table = np.array(trace)  # (steps, worlds)
    out = np.empty(n)
    for w in range(n):
        column = table[:, w][np.isfinite(table[:, w])]
        quarter = column[int(0.75 * len(column)):] if len(column) else np.array([np.nan])
        out[w] = np.sqrt(np.mean(quarter**2))
    return out


#: The held-out curve: graphs and constant delays on paper-homogeneous (the paper graph is not
#: among the training graphs of --randomise).
HELDOUT_GRAPHS = ("paper", "ring", "star", "random")


HELDOUT_DELAYS = (0.0, 0.5)


def evaluate(model, args) -> dict:
    """Deterministic episodes on validation seeds: on the training scenario (first part) on seeds
    10_000, ... (``formation_error_rms``, m), and with ``--heldout-curve`` on
    ``--heldout-scenario`` over its graphs and delays on seeds 50_000, ...
    (``heldout_<graph>_<tau>`` and their mean ``heldout_mean``, m), at the run's control
    period. Checkpoints are chosen on these; the acceptance seeds (1000-1019) are never used."""
    from ..task.scenario import get_scenario
    from ..vector import make_vec_env
    from .recipe import control_period_overrides, shape_names, training_overrides

    team = args.teams[0] if args.teams else None
    shapes = shape_names(args.shapes)
    env = make_vec_env(args.scenario, n_envs=args.eval_seeds, seed=0,
                       **training_overrides(args, team, shapes[0] if shapes else None))
    row = {"formation_error_rms": float(np.mean(episode_errors(model, env, 10_000)))}
    if args.heldout_curve and (args.policy == "set" or env.world.layout.slots == 4):
        period = control_period_overrides(get_scenario(args.heldout_scenario),
                                          args.control_period)
        cells = []
        for graph in args.heldout_graphs.split(","):
            for tau in (float(t) for t in args.heldout_delays.split(",")):
                held = make_vec_env(args.heldout_scenario, n_envs=args.eval_seeds, seed=0,
                                    duration=args.heldout_duration, topology={"kind": graph},
                                    delay={"kind": "constant", "tau": tau}, **period)
                value = float(np.mean(episode_errors(model, held, 50_000)))
                row[f"heldout_{graph}_{tau:g}"] = value
                cells.append(value)
        row["heldout_mean"] = float(np.mean(cells))
    return row


def plot_curve(csv_path: Path, png: Path) -> None:
    """Formation error against agent-steps, one line per held-out cell and their mean."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..util.atomic import atomic_write_bytes

    with csv_path.open() as handle:
        rows = list(csv.DictReader(handle))
    steps = np.array([float(r["steps"]) for r in rows])
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for key in rows[0]:
        if key.startswith("heldout_") or key == "formation_error_rms":
            values = np.array([float(r[key]) if r.get(key) else np.nan for r in rows])
            label = {"formation_error_rms": "training scenario", "heldout_mean": "held-out mean"}
            ax.plot(steps, values, lw=2.5 if key in label else 1.0,
                    label=label.get(key, key[8:].replace("_", ", tau = ") + " s"))
    ax.set_xlabel("agent-steps")
    ax.set_ylabel("formation error, RMS of last quarter (m)")
    ax.set_yscale("log")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    ax.set_title("validation seeds (the run's held-out curve)")
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    atomic_write_bytes(png, buffer.getvalue())


def append_eval(path: Path, row: dict) -> None:
    from ..util.atomic import atomic_write_text

    rows = []
    if path.exists():
        with path.open() as handle:
            rows = list(csv.DictReader(handle))
    rows.append({k: f"{v:.6g}" if isinstance(v, float) else v for k, v in row.items()})
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(rows[-1]), lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    atomic_write_text(path, buffer.getvalue())
