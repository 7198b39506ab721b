"""Train a shared formation policy with SB3 PPO on the project's batched VecEnv.

One file, in the manner of CleanRL: the arguments are a dataclass (one docstring line per field),
parsed with argparse. Every follower of every world is one sub-environment of one policy
(parameter sharing). The run folder ``<out>/<scenario>__ppo__seed<seed>/`` holds:
- ``args.json``;
- ``model.zip`` and ``model.pkl`` (the VecNormalize observation statistics), written at the end;
- ``checkpoints/`` (model plus normalisation, every ``checkpoint_every`` steps), which ``--resume``
  continues from;
- ``tb/`` (TensorBoard logs);
- ``eval.csv``: deterministic evaluation on fixed seeds every ``eval_every`` steps, with the
  held-out curve (paper-homogeneous on the paper, ring, star and random graphs at 0 and 0.5 s,
  seeds 50_000, ...) and ``eval_curve.png`` of it beside the model;
- ``summary.json``: the final evaluation, throughput and where the wall time went.

``--policy set`` (the default) is the permutation-invariant ``SlotSetExtractor`` with a fixed,
K-invariant scaling (rewards alone are normalised); ``--policy mlp`` the flat MLP of ``ppo-paper``
with VecNormalize observation statistics. ``--randomise`` draws a graph, a delay model and bound
and a loss model and rate per episode and world; ``--teams 3 4 5 6`` trains every team size at once
(one VecEnv each, observations padded to the largest K with empty slots).

Example (a smoke run; the shipped policies' commands are in the README):

    python train/ppo.py --total-timesteps 20000 --n-envs 8 --seed 0
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import io
import itertools
import json
import math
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
    clip_range: float = 0.2
    """PPO's clip range of the probability ratio"""
    target_kl: float = 0.0
    """stop an update's epochs early once the approximate KL passes 1.5 x this (0: never)"""
    share_extractor: bool = True
    """one features extractor for the policy and the value function; --no-share-extractor gives
    the value function its own (copied from the policy's with --init-from), so the value loss
    cannot move the policy's features"""
    net_arch: list[int] = field(default_factory=lambda: [64, 64])
    """hidden layer sizes of the policy and value networks"""
    policy: str = "set"
    """set (permutation-invariant SlotSetExtractor, any K) or mlp (flat, one K)"""
    log_std_init: float = 0.0
    """initial log standard deviation of the Gaussian actions (0: sigma = 1, the full range)"""
    hidden: int = 64
    """width of the set extractor's slot encoder and own encoding"""
    normalize: bool = True
    """normalise rewards, and for --policy mlp observations (statistics saved beside the model)"""
    randomise: bool = False
    """per episode and world: a graph of --graphs, delay model constant, uniform or per_link with
    bound U(0, --tau-max), Bernoulli or bursty (Gilbert-Elliott) loss with mean U(0, --loss-max)"""
    graphs: str = "ring,line,star,complete,random,knn"
    """graph kinds drawn with --randomise (comma-separated)"""
    tau_max: float = 1.5
    """largest delay bound drawn with --randomise (s)"""
    loss_max: float = 0.2
    """largest mean loss drawn with --randomise"""
    train_overrides: str = ""
    """JSON of scenario overrides for the training VecEnvs only (not the evaluation's held-out
    curve), e.g. '{"rewards": {"success": 1.0}, "success_threshold": 0.25}'"""
    teams: list[int] = field(default_factory=list)
    """team sizes trained together, one VecEnv of n_envs worlds each (default: the scenario's)"""
    init_from: str = ""
    """start from the weights of this model.zip (e.g. a run's checkpoints/imitation.zip), with
    the log-std of --log-std-init"""
    value_warmup: int = 0
    """agent-steps at the start during which only the value head learns (the policy, its
    log-std and the shared extractor frozen), so PPO's first advantages come from a fitted critic"""
    imitate: str = ""
    """warm start: DAgger on this policy name (e.g. predictor) before PPO; empty: none"""
    imitate_rounds: int = 4
    """DAgger rounds; the expert drives a share 1, ..., 0 of the sub-environments, linearly"""
    imitate_steps: int = 200
    """environment steps per DAgger round (each gives one labelled sample per sub-environment)"""
    imitate_epochs: int = 3
    """passes over the aggregated samples after each round"""
    imitate_lr: float = 1e-3
    """Adam learning rate of the imitation (mean action regressed on the expert's, MSE)"""
    curriculum: bool = False
    """delay curriculum: the upper bound of the drawn delay grows linearly over the first half"""
    eval_every: int = 50_000
    """evaluate every this many agent-steps"""
    eval_seeds: int = 5
    """evaluation episodes, on seeds 10_000, 10_001, ... (training scenario) and 50_000, ...
    (the held-out curve)"""
    heldout_curve: bool = True
    """also evaluate on paper-homogeneous, paper/ring/star/random graphs, tau = 0 and 0.5 s"""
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


def training_overrides(args: Args, team: int | None = None) -> dict:
    """Scenario overrides of one training VecEnv: duration, team size (with K = the team size,
    the largest in-degree any graph can give) and the randomisation."""
    overrides: dict = {"duration": args.duration}
    if team is not None:
        overrides.update(n_followers=team, neighbour_slots=team)
    if args.randomise:
        from auv_formation_env.task.scenario import get_scenario

        n = team if team is not None else get_scenario(args.scenario).n_followers
        # The base graph; the kind is drawn per episode. knn's k: with k = 2 nearest, 4 % of
        # 6-node and 11 % of 7-node position draws give a graph cut off from the leader; with
        # k = 3 (up to 5 nodes) and 4 (more) none of 500 draws did, for teams of 3 to 6 and 8.
        overrides["topology"] = {"kind": args.graphs.split(",")[0], "k": 3 if n <= 4 else 4}
        overrides["randomisation"] = {
            "delay_kinds": ("constant", "uniform", "per_link"), "tau_range": (0.0, args.tau_max),
            "loss_range": (0.0, args.loss_max), "loss_kinds": ("bernoulli", "gilbert_elliott"),
            "topology_kinds": tuple(args.graphs.split(","))}
    if args.train_overrides:
        overrides.update(json.loads(args.train_overrides))
    return overrides


def make_envs(args: Args, n_envs: int, seed: int):
    """The training VecEnv: one per team size, joined by ``MixedVecEnv`` when there are several
    (part j seeded ``seed + 10_000 j``)."""
    from auv_formation_env.vector import make_vec_env

    if not args.teams:
        return make_vec_env(args.scenario, n_envs=n_envs, seed=seed,
                            **training_overrides(args))
    from auv_formation_env.learning.mixed import MixedVecEnv

    return MixedVecEnv([make_vec_env(args.scenario, n_envs=n_envs, seed=seed + 10_000 * j,
                                     **training_overrides(args, team))
                        for j, team in enumerate(args.teams)])


def worlds_of(venv) -> list:
    """The BatchedWorlds under a training VecEnv (for the curriculum)."""
    return [part.world for part in getattr(venv, "parts", [venv])]


def main(argv: list[str] | None = None) -> Path:
    args = parse_args(argv)
    check_args(args)
    import torch
    from stable_baselines3.common.callbacks import BaseCallback, CallbackList
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from auv_formation_env.util.atomic import atomic_write_text
    from auv_formation_env.util.runtime import keep_freed_memory

    keep_freed_memory()
    torch.set_num_threads(args.torch_threads)
    folder = Path(args.out) / run_name(args)
    checkpoints = folder / "checkpoints"
    checkpoints.mkdir(parents=True, exist_ok=True)
    atomic_write_text(folder / "args.json", json.dumps(dataclasses.asdict(args), indent=2))

    TimedPPO, TimedVecEnv = timed_classes()
    base = make_envs(args, args.n_envs, args.seed)
    timed = TimedVecEnv(base)
    venv = VecMonitor(timed)
    newest = _newest_checkpoint(checkpoints) if args.resume else None
    if newest is not None:
        stats = newest.with_suffix(".pkl")
        venv = VecNormalize.load(str(stats), venv) if stats.exists() else venv
        model = TimedPPO.load(str(newest), env=venv, device="cpu")
        print(f"resuming from {newest} at {model.num_timesteps} steps")
    else:
        if args.resume:
            print("no checkpoint to resume from; starting afresh")
        if args.normalize:
            venv = VecNormalize(venv, gamma=args.gamma, norm_obs=args.policy == "mlp")
        tensorboard = str(folder / "tb") if _has_tensorboard() else None
        if args.policy == "set":
            from auv_formation_env.learning.extractor import policy_kwargs

            kwargs = policy_kwargs(args.hidden, args.net_arch)
        else:
            kwargs = {"net_arch": list(args.net_arch)}
        kwargs["log_std_init"] = args.log_std_init
        kwargs["share_features_extractor"] = args.share_extractor
        model = TimedPPO(
            "MlpPolicy", venv, learning_rate=args.learning_rate, n_steps=args.n_steps,
            batch_size=args.batch_size, n_epochs=args.n_epochs, gamma=args.gamma,
            gae_lambda=args.gae_lambda, ent_coef=args.ent_coef, seed=args.seed,
            clip_range=args.clip_range, target_kl=args.target_kl or None,
            policy_kwargs=kwargs, tensorboard_log=tensorboard, device="cpu", verbose=0,
        )
    model.env_timer = timed
    if newest is None and args.init_from:
        from stable_baselines3.common.save_util import load_from_zip_file

        # The network only: a fresh Adam (the source's state is of another loss, and of other
        # parameter groups when the extractor is not shared). A shared-extractor source holds
        # the extractor under all three names, so an unshared value extractor starts as a copy.
        _, params, _ = load_from_zip_file(args.init_from, device="cpu")
        model.policy.load_state_dict(params["policy"], strict=True)
        with torch.no_grad():  # the exploration noise of this run, not of the source's
            model.policy.log_std.fill_(args.log_std_init)
        print(f"weights from {args.init_from}")
        # The starting network's score, the "before" of the curve.
        _append_eval(folder / "eval.csv", {"steps": 0, **evaluate(model, args),
                                           "agent_steps_per_s": 0.0})

    class Periodic(BaseCallback):
        """Checkpoints, evaluation on fixed seeds, and the optional delay curriculum."""

        def __init__(self):
            super().__init__()
            self.next_eval = (model.num_timesteps // args.eval_every + 1) * args.eval_every
            self.next_save = (model.num_timesteps // args.checkpoint_every + 1) * \
                args.checkpoint_every
            self.start = time.perf_counter()
            self.start_steps = model.num_timesteps
            self.eval_time = 0.0

        def _on_rollout_start(self) -> None:
            _freeze_policy(model, self.num_timesteps < args.value_warmup)
            if args.curriculum:
                fraction = min(1.0, 2 * self.num_timesteps / args.total_timesteps)
                for world in worlds_of(base):
                    _set_curriculum(world, tau_max, fraction)

        def _on_step(self) -> bool:
            if self.num_timesteps >= self.next_save:
                _save(model, checkpoints / f"step_{self.num_timesteps:012d}")
                self.next_save += args.checkpoint_every
            if self.num_timesteps >= self.next_eval:
                began = time.perf_counter()
                row = evaluate(model, args)
                self.eval_time += time.perf_counter() - began
                rate = (self.num_timesteps - self.start_steps) / (
                    time.perf_counter() - self.start - self.eval_time)
                row = {"steps": self.num_timesteps, **row, "agent_steps_per_s": rate}
                _append_eval(folder / "eval.csv", row)
                for key, value in row.items():
                    self.logger.record(f"eval/{key}", value)
                self.next_eval += args.eval_every
            return True

    if newest is None and args.imitate:
        began = time.perf_counter()
        for row in imitate(model, base, args):
            print(json.dumps(row))
        imitation_time = time.perf_counter() - began
        row = {"steps": 0, **evaluate(model, args), "agent_steps_per_s": 0.0}
        _append_eval(folder / "eval.csv", row)
        _save(model, checkpoints / "imitation")
        atomic_write_text(folder / "imitation.json", json.dumps(
            {"wall_time_s": imitation_time, "eval": row}, indent=2))

    tau_max = args.tau_max if args.randomise else \
        worlds_of(base)[0].scenario.randomisation.tau_range[1]
    remaining = max(args.total_timesteps - model.num_timesteps, 0)
    periodic = Periodic()
    started = time.perf_counter()
    model.learn(remaining, callback=CallbackList([periodic]), tb_log_name="ppo",
                reset_num_timesteps=newest is None,
                progress_bar=args.progress and _has_progress_bar())
    elapsed = time.perf_counter() - started
    _save(model, folder / "model")
    summary = evaluate(model, args)
    training = elapsed - periodic.eval_time
    summary.update(steps=model.num_timesteps, wall_time_s=elapsed,
                   agent_steps_per_s=remaining / training if training > 0 else 0.0,
                   time_s=model.timing(periodic.eval_time))
    atomic_write_text(folder / "summary.json", json.dumps(summary, indent=2))
    if (folder / "eval.csv").exists():
        _plot_curve(folder / "eval.csv", folder / "eval_curve.png")
    print(json.dumps(summary))
    return folder


def check_args(args: Args) -> None:
    """``ValueError`` naming the argument for values no run can use."""
    if args.policy not in ("set", "mlp"):
        raise ValueError(f"policy: got {args.policy!r}; allowed: set, mlp")
    if args.teams and args.policy != "set":
        raise ValueError("teams: got several team sizes with --policy mlp; allowed: only with "
                         "--policy set (a flat MLP reads one K)")
    if any(team < 1 for team in args.teams):
        raise ValueError(f"teams: got {args.teams}; allowed: team sizes >= 1")
    if not (args.tau_max >= 0 and math.isfinite(args.tau_max)):
        raise ValueError(f"tau_max: got {args.tau_max}; allowed: a finite delay >= 0 s")
    if not 0 < args.clip_range:
        raise ValueError(f"clip_range: got {args.clip_range}; allowed: > 0")
    if args.target_kl < 0:
        raise ValueError(f"target_kl: got {args.target_kl}; allowed: >= 0 (0: no early stop)")
    if args.train_overrides:
        try:
            parsed = json.loads(args.train_overrides)
        except json.JSONDecodeError as exc:
            raise ValueError(f"train_overrides: got {args.train_overrides!r}; allowed: a JSON "
                             f"object of scenario overrides ({exc})") from None
        if not isinstance(parsed, dict):
            raise ValueError(f"train_overrides: got {args.train_overrides!r}; allowed: a JSON "
                             "object of scenario overrides")
    if not 0 <= args.loss_max < 1:
        raise ValueError(f"loss_max: got {args.loss_max}; allowed: 0 <= loss < 1")


def timed_classes():
    """SB3's PPO and a VecEnv wrapper that time rollout collection, the environment's steps and
    the optimisation (defined on call, so that --help and bad arguments import no SB3)."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class TimedVecEnv(VecEnvWrapper):
        """Accumulates the wall time spent stepping and resetting the environment."""

        def __init__(self, venv):
            super().__init__(venv)
            self.env_time = 0.0
            self.last_formation_error = None

        def reset(self):
            began = time.perf_counter()
            out = self.venv.reset()
            self.env_time += time.perf_counter() - began
            return out

        def step_wait(self):
            began = time.perf_counter()
            out = self.venv.step_wait()
            self.env_time += time.perf_counter() - began
            self.last_formation_error = self.venv.last_formation_error
            return out

    class TimedPPO(PPO):
        """SB3's PPO, timing its rollout collection and its optimisation."""

        rollout_time = 0.0
        train_time = 0.0
        env_timer = None

        rollout_env_time = 0.0

        def collect_rollouts(self, *a, **k):
            began = time.perf_counter()
            env_before = self.env_timer.env_time if self.env_timer is not None else 0.0
            try:
                return super().collect_rollouts(*a, **k)
            finally:
                self.rollout_time += time.perf_counter() - began
                if self.env_timer is not None:
                    self.rollout_env_time += self.env_timer.env_time - env_before

        def train(self) -> None:
            began = time.perf_counter()
            super().train()
            self.train_time += time.perf_counter() - began

        def _excluded_save_params(self) -> list[str]:
            return [*super()._excluded_save_params(), "env_timer"]

        def timing(self, eval_time: float) -> dict:
            """Wall time (s) by part: the environment's step, the rest of the rollout (policy
            forward passes, the rollout buffer, callbacks less evaluation) and the optimisation."""
            env = self.rollout_env_time  # the steps inside rollouts (not the first reset)
            return {"environment": env,
                    "rollout_policy_and_buffer": self.rollout_time - env - eval_time,
                    "optimisation": self.train_time, "evaluation": eval_time}

    return TimedPPO, TimedVecEnv


def imitate(model, venv, args: Args) -> list[dict]:
    """DAgger warm start: each round steps ``venv`` ``imitate_steps`` times, a falling share of
    the sub-environments driven by the expert (``args.imitate``, resolved as evaluate resolves
    it, on the padded observation) and the rest by the network, labels every observation with
    the expert's action, and regresses the network's mean action on all labels so far."""
    import torch

    from auv_formation_env.app.policies import resolve_policy
    from auv_formation_env.learning.extractor import slots_of

    scenario = worlds_of(venv)[0].scenario
    slots = slots_of(venv.observation_space.shape[-1]).slots
    expert = resolve_policy(args.imitate, slots, scenario.max_acceleration, scenario)
    policy = model.policy
    optimizer = torch.optim.Adam(policy.parameters(), lr=args.imitate_lr)
    rng = np.random.default_rng(args.seed)
    inputs, labels, log = [], [], []
    obs = venv.reset()
    for round_ in range(args.imitate_rounds):
        share = 1.0 - round_ / max(args.imitate_rounds - 1, 1)
        for _ in range(args.imitate_steps):
            target = np.asarray(expert.predict(obs)[0], dtype=np.float32)
            inputs.append(obs)
            labels.append(target)
            driven = rng.random(len(obs)) < share
            action = np.where(driven[:, None], target, act(model, obs))
            obs, *_ = venv.step(action)
        x = torch.as_tensor(np.concatenate(inputs))
        y = torch.as_tensor(np.concatenate(labels))
        policy.set_training_mode(True)
        losses = []
        for _ in range(args.imitate_epochs):
            order = torch.as_tensor(rng.permutation(len(x)))
            for start in range(0, len(x), args.batch_size):
                idx = order[start:start + args.batch_size]
                mean = policy.get_distribution(x[idx]).distribution.mean
                loss = torch.mean((mean - y[idx]) ** 2)
                optimizer.zero_grad()
                loss.backward()
                optimizer.step()
                losses.append(loss.item())
        policy.set_training_mode(False)
        log.append({"imitation_round": round_, "expert_share": share, "samples": len(x),
                    "mse_last_epoch": float(np.mean(losses[-max(1, len(x) // args.batch_size):]))})
    return log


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


def _episodes(model, env, seed: int) -> np.ndarray:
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
    trace = np.array(trace)  # (steps, worlds)
    out = np.empty(n)
    for w in range(n):
        column = trace[:, w][np.isfinite(trace[:, w])]
        quarter = column[int(0.75 * len(column)):] if len(column) else np.array([np.nan])
        out[w] = np.sqrt(np.mean(quarter**2))
    return out


#: The held-out curve: graphs and constant delays on paper-homogeneous (the paper graph is not
#: among the training graphs of --randomise).
HELDOUT_GRAPHS = ("paper", "ring", "star", "random")
HELDOUT_DELAYS = (0.0, 0.5)


def evaluate(model, args: Args) -> dict:
    """Deterministic episodes: on the training scenario (first team size) on seeds 10_000, ...
    (``formation_error_rms``, m), and with ``--heldout-curve`` on paper-homogeneous over
    HELDOUT_GRAPHS x HELDOUT_DELAYS on seeds 50_000, ... (``heldout_<graph>_<tau>`` and their
    mean ``heldout_mean``, m)."""
    from auv_formation_env.vector import make_vec_env

    team = args.teams[0] if args.teams else None
    env = make_vec_env(args.scenario, n_envs=args.eval_seeds, seed=0,
                       **training_overrides(args, team))
    row = {"formation_error_rms": float(np.mean(_episodes(model, env, 10_000)))}
    if args.heldout_curve and (args.policy == "set" or env.world.layout.slots == 4):
        cells = []
        for graph in HELDOUT_GRAPHS:
            for tau in HELDOUT_DELAYS:
                held = make_vec_env("paper-homogeneous", n_envs=args.eval_seeds, seed=0,
                                    duration=20.0, topology={"kind": graph},
                                    delay={"kind": "constant", "tau": tau})
                value = float(np.mean(_episodes(model, held, 50_000)))
                row[f"heldout_{graph}_{tau:g}"] = value
                cells.append(value)
        row["heldout_mean"] = float(np.mean(cells))
    return row


def _plot_curve(csv_path: Path, png: Path) -> None:
    """Formation error against agent-steps, one line per held-out cell and their mean."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from auv_formation_env.util.atomic import atomic_write_bytes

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
    ax.set_title("evaluation on held-out seeds (paper-homogeneous, 20 s episodes)")
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    atomic_write_bytes(png, buffer.getvalue())


def _save(model, path: Path) -> None:
    model.save(str(path))
    normaliser = model.get_vec_normalize_env()
    if normaliser is not None:
        normaliser.save(str(path.with_suffix(".pkl")))


def _newest_checkpoint(folder: Path) -> Path | None:
    found = sorted(folder.glob("step_*.zip"))
    return found[-1] if found else None


def _set_curriculum(world, tau_max: float, fraction: float) -> None:
    """Draw delays up to ``fraction * tau_max`` from each world's next reset on (every world
    draws from its own ``conditions`` scenario)."""
    tau_range = (0.0, tau_max * fraction)

    def bounded(scenario):
        return dataclasses.replace(scenario, randomisation=dataclasses.replace(
            scenario.randomisation, tau_range=tau_range))

    world.scenario = bounded(world.scenario)
    world.conditions = [bounded(c) for c in world.conditions]


def _freeze_policy(model, frozen: bool) -> None:
    """Freeze (or free) everything but the value function: no gradient, so Adam leaves it as
    is. The value function is its head and, unshared (``--no-share-extractor``), its own
    features extractor; a shared extractor is the policy's and freezes with it."""
    policy = model.policy
    own = () if policy.share_features_extractor else policy.vf_features_extractor.parameters()
    value = {id(p) for p in (*policy.mlp_extractor.value_net.parameters(),
                             *policy.value_net.parameters(), *own)}
    for parameter in policy.parameters():
        if id(parameter) not in value:
            parameter.requires_grad_(not frozen)


def _append_eval(path: Path, row: dict) -> None:
    from auv_formation_env.util.atomic import atomic_write_text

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
