"""Train a shared formation policy with SB3 PPO on the project's batched VecEnv.

One file, in the manner of CleanRL: the arguments are a dataclass (one docstring line per field),
parsed with argparse. Every follower of every world is one sub-environment of one policy
(parameter sharing). The run folder ``<out>/<scenario>__ppo__seed<seed>/`` holds:
- ``args.json``;
- ``model.zip`` and ``model.pkl`` (the VecNormalize observation statistics), written at the end;
- ``checkpoints/`` (model plus normalisation, every ``checkpoint_every`` steps), which ``--resume``
  continues from;
- ``tb/`` (TensorBoard logs);
- ``eval.csv``: deterministic evaluation on fixed seeds every ``eval_every`` steps.

Example (a smoke run; the shipped policy's command is in the README):

    python train/ppo.py --total-timesteps 20000 --n-envs 8 --seed 0
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import io
import itertools
import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


@dataclass
class Args:
    """Training arguments; each becomes a ``--kebab-case`` command-line option."""

    scenario: str = "paper-random-delay"
    """scenario preset; the default draws delays per episode up to 1.5 s, past the paper's 0.5 s"""
    duration: float = 20.0
    """episode length (s) during training (the preset's own is 60 s)"""
    n_envs: int = 16
    """worlds stepped together; sub-environments = n_envs x followers"""
    total_timesteps: int = 1_000_000
    """agent-steps to train for (summed over sub-environments)"""
    seed: int = 0
    """seed of the environments, the policy initialisation and PPO's sampling"""
    learning_rate: float = 3e-4
    """Adam learning rate"""
    n_steps: int = 128
    """rollout length per sub-environment"""
    batch_size: int = 1024
    """minibatch size"""
    n_epochs: int = 5
    """optimisation epochs per rollout"""
    gamma: float = 0.99
    """discount factor"""
    gae_lambda: float = 0.95
    """GAE lambda"""
    ent_coef: float = 0.0
    """entropy bonus"""
    net_arch: list[int] = field(default_factory=lambda: [64, 64])
    """hidden layer sizes of the policy and value networks"""
    normalize: bool = True
    """normalise observations and rewards (statistics saved beside the model)"""
    curriculum: bool = False
    """delay curriculum: the upper bound of the drawn delay grows linearly over the first half"""
    eval_every: int = 50_000
    """evaluate every this many agent-steps"""
    eval_seeds: int = 5
    """evaluation episodes, on seeds 10_000, 10_001, ..."""
    checkpoint_every: int = 100_000
    """checkpoint every this many agent-steps"""
    out: str = "runs"
    """folder holding the run folders"""
    resume: bool = False
    """continue from the newest checkpoint of this run"""
    torch_threads: int = 1
    """torch CPU threads; one is fastest for these small networks on small machines"""
    progress: bool = True
    """show a progress bar"""


def parse_args(argv: list[str] | None = None) -> Args:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    docs = _field_docs()
    for f in dataclasses.fields(Args):
        default = getattr(Args(), f.name)
        flag = "--" + f.name.replace("_", "-")
        if isinstance(default, bool):
            parser.add_argument(flag, action=argparse.BooleanOptionalAction, default=default,
                                help=docs.get(f.name))
        elif isinstance(default, list):
            parser.add_argument(flag, type=int, nargs="+", default=default, help=docs.get(f.name))
        else:
            parser.add_argument(flag, type=type(default), default=default, help=docs.get(f.name))
    return Args(**vars(parser.parse_args(argv)))


def _field_docs() -> dict[str, str]:
    """The string under each field of Args, for --help."""
    import ast
    import inspect

    tree = ast.parse(inspect.getsource(Args))
    body = tree.body[0].body
    docs = {}
    for node, nxt in itertools.pairwise(body):
        if isinstance(node, ast.AnnAssign) and isinstance(nxt, ast.Expr):
            docs[node.target.id] = nxt.value.value
    return docs


def run_name(args: Args) -> str:
    return f"{args.scenario}__ppo__seed{args.seed}"


def make_envs(args: Args, n_envs: int, seed: int):
    from auv_formation_env.vector import make_vec_env

    return make_vec_env(args.scenario, n_envs=n_envs, seed=seed, duration=args.duration)


def main(argv: list[str] | None = None) -> Path:
    args = parse_args(argv)
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback, CallbackList
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from auv_formation_env.atomic import atomic_write_text
    from auv_formation_env.runtime import keep_freed_memory

    keep_freed_memory()
    torch.set_num_threads(args.torch_threads)
    folder = Path(args.out) / run_name(args)
    checkpoints = folder / "checkpoints"
    checkpoints.mkdir(parents=True, exist_ok=True)
    atomic_write_text(folder / "args.json", json.dumps(dataclasses.asdict(args), indent=2))

    base = make_envs(args, args.n_envs, args.seed)
    venv = VecMonitor(base)
    newest = _newest_checkpoint(checkpoints) if args.resume else None
    if newest is not None:
        stats = newest.with_suffix(".pkl")
        venv = VecNormalize.load(str(stats), venv) if stats.exists() else venv
        model = PPO.load(str(newest), env=venv, device="cpu")
        print(f"resuming from {newest} at {model.num_timesteps} steps")
    else:
        if args.resume:
            print("no checkpoint to resume from; starting afresh")
        if args.normalize:
            venv = VecNormalize(venv, gamma=args.gamma)
        tensorboard = str(folder / "tb") if _has_tensorboard() else None
        model = PPO(
            "MlpPolicy", venv, learning_rate=args.learning_rate, n_steps=args.n_steps,
            batch_size=args.batch_size, n_epochs=args.n_epochs, gamma=args.gamma,
            gae_lambda=args.gae_lambda, ent_coef=args.ent_coef, seed=args.seed,
            policy_kwargs={"net_arch": list(args.net_arch)}, tensorboard_log=tensorboard,
            device="cpu", verbose=0,
        )

    class Periodic(BaseCallback):
        """Checkpoints, evaluation on fixed seeds, and the optional delay curriculum."""

        def __init__(self):
            super().__init__()
            self.next_eval = (model.num_timesteps // args.eval_every + 1) * args.eval_every
            self.next_save = (model.num_timesteps // args.checkpoint_every + 1) * \
                args.checkpoint_every
            self.start = time.perf_counter()
            self.start_steps = model.num_timesteps

        def _on_rollout_start(self) -> None:
            if args.curriculum:
                _set_curriculum(base, tau_max,
                                min(1.0, 2 * self.num_timesteps / args.total_timesteps))

        def _on_step(self) -> bool:
            if self.num_timesteps >= self.next_save:
                _save(model, checkpoints / f"step_{self.num_timesteps:012d}")
                self.next_save += args.checkpoint_every
            if self.num_timesteps >= self.next_eval:
                row = evaluate(model, args)
                rate = (self.num_timesteps - self.start_steps) / (time.perf_counter()
                                                                  - self.start)
                row.update(steps=self.num_timesteps, agent_steps_per_s=rate)
                _append_eval(folder / "eval.csv", row)
                for key, value in row.items():
                    self.logger.record(f"eval/{key}", value)
                self.next_eval += args.eval_every
            return True

    tau_max = base.world.scenario.randomisation.tau_range[1]
    remaining = max(args.total_timesteps - model.num_timesteps, 0)
    started = time.perf_counter()
    model.learn(remaining, callback=CallbackList([Periodic()]), tb_log_name="ppo",
                reset_num_timesteps=newest is None,
                progress_bar=args.progress and _has_progress_bar())
    elapsed = time.perf_counter() - started
    _save(model, folder / "model")
    summary = evaluate(model, args)
    summary.update(steps=model.num_timesteps, wall_time_s=elapsed,
                   agent_steps_per_s=remaining / elapsed if elapsed > 0 else 0.0)
    atomic_write_text(folder / "summary.json", json.dumps(summary, indent=2))
    print(json.dumps(summary))
    return folder


def evaluate(model, args: Args) -> dict:
    """Deterministic episodes on seeds 10_000, 10_001, ...: mean formation error over the last
    quarter (m) and mean return, with the training run's observation normalisation."""
    env = make_envs(args, 1, 0)
    normaliser = model.get_vec_normalize_env()
    errors, returns = [], []
    for k in range(args.eval_seeds):
        env.seed(10_000 + k)
        obs = env.reset()
        trace, total = [], 0.0
        while True:
            policy_obs = normaliser.normalize_obs(obs) if normaliser is not None else obs
            action, _ = model.predict(policy_obs, deterministic=True)
            obs, reward, done, _ = env.step(action)
            total += float(np.mean(reward))
            if done.all():
                break
            trace.append(float(np.mean(env.last_formation_error)))
        quarter = np.array(trace[int(0.75 * len(trace)):] or [np.nan])
        errors.append(float(np.sqrt(np.mean(quarter**2))))
        returns.append(total)
    return {"formation_error_rms": float(np.mean(errors)), "return": float(np.mean(returns))}


def _save(model, path: Path) -> None:
    model.save(str(path))
    normaliser = model.get_vec_normalize_env()
    if normaliser is not None:
        normaliser.save(str(path.with_suffix(".pkl")))


def _newest_checkpoint(folder: Path) -> Path | None:
    found = sorted(folder.glob("step_*.zip"))
    return found[-1] if found else None


def _set_curriculum(base, tau_max: float, fraction: float) -> None:
    """Draw delays up to ``fraction * tau_max`` from the next batch reset on."""
    scenario = base.world.scenario
    tau_range = (0.0, tau_max * fraction)
    base.world.scenario = dataclasses.replace(
        scenario, randomisation=dataclasses.replace(scenario.randomisation, tau_range=tau_range))


def _append_eval(path: Path, row: dict) -> None:
    from auv_formation_env.atomic import atomic_write_text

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


def _has_tensorboard() -> bool:
    try:
        import tensorboard  # noqa: F401
    except ImportError:
        print("tensorboard not installed: no TensorBoard logs (pip install -e '.[train]')")
        return False
    return True


def _has_progress_bar() -> bool:
    try:
        import rich  # noqa: F401
        import tqdm  # noqa: F401
    except ImportError:
        return False
    return os.environ.get("CI") is None


if __name__ == "__main__":
    main()
