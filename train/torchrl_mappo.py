"""Train a formation policy with TorchRL's MAPPO (or IPPO) on the native TorchRL environment.

One file, in the pattern of TorchRL's multi-agent PPO tutorial: the worlds of
:func:`auv_formation_env.torchrl.make_env` are the batch, the vehicles one group sharing one
policy (a ``MultiAgentMLP`` giving a tanh-Gaussian over the 3 commands); MAPPO's critic sees every
vehicle's observation (``centralised=True``), IPPO's only its own (``--algorithm ippo``). GAE,
the clipped PPO loss and Adam, a few epochs of minibatches per collected batch; the reward is the
environment's v2 (the learnable one) by default, with PPO's gamma equal to its 0.99. The arguments
are a dataclass (one docstring line per field), parsed with argparse. The run folder
``<out>/<scenario>__<algorithm>__seed<seed>/`` holds ``args.json``, ``tb/`` (TensorBoard:
episode reward, formation error, losses), ``curve.csv`` (one row per batch) and ``policy.pt``
(the actor's state dict); the last line printed is a JSON summary.

Example (a smoke run):

    python train/torchrl_mappo.py --total-frames 20000 --num-envs 32 --seed 0
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import time
from dataclasses import dataclass
from pathlib import Path


@dataclass
class Args:
    """Training arguments; each becomes a ``--kebab-case`` command-line option."""

    scenario: str = "paper-homogeneous"
    """scenario preset"""
    duration: float = 20.0
    """episode length (s) during training"""
    reward_version: int = 2
    """the environment version's reward: 2 is the learnable one (progress term, action rate), 1
    the presets' per-step levels (auv_formation_env.task.versions)"""
    algorithm: str = "mappo"
    """mappo (centralised critic) or ippo (each agent's own critic input)"""
    num_envs: int = 64
    """worlds stepped together (the env's batch size)"""
    frames_per_batch: int = 6400
    """world-steps collected per iteration (each is one step of every agent of a world)"""
    total_frames: int = 640_000
    """world-steps to train for"""
    seed: int = 0
    """seed of the worlds (world w plays episode seed + w) and of torch"""
    learning_rate: float = 3e-4
    """Adam learning rate"""
    epochs: int = 4
    """passes over each batch"""
    minibatch_size: int = 1600
    """world-steps per gradient step"""
    gamma: float = 0.99
    """discount"""
    gae_lambda: float = 0.95
    """GAE lambda"""
    clip_epsilon: float = 0.2
    """PPO clip range"""
    entropy_coef: float = 1e-3
    """entropy bonus weight"""
    max_grad_norm: float = 1.0
    """gradient clipping"""
    hidden: int = 128
    """units of each of the two hidden layers (actor and critic)"""
    out: str = "runs"
    """folder of the run folders"""


def parse_args(argv: list[str] | None = None) -> Args:
    from auv_formation_env.util.dataclass_cli import parse_dataclass

    description = __doc__.splitlines()[0]
    args = parse_dataclass(Args, argv, description)
    fail = argparse.ArgumentParser(description=description).error
    if args.algorithm not in ("mappo", "ippo"):
        fail(f"--algorithm: got {args.algorithm!r}; allowed: mappo, ippo")
    if args.frames_per_batch % args.num_envs or args.frames_per_batch % args.minibatch_size:
        fail(f"--frames-per-batch: got {args.frames_per_batch}; allowed: a multiple of "
             f"--num-envs ({args.num_envs}) and of --minibatch-size ({args.minibatch_size})")
    return args


def run_name(args: Args) -> str:
    return f"{args.scenario}__{args.algorithm}__seed{args.seed}"


def build(args: Args, env):
    """The policy (actor), the critic and the PPO loss, as in TorchRL's multi-agent tutorial."""
    import torch
    from tensordict.nn import TensorDictModule
    from tensordict.nn.distributions import NormalParamExtractor
    from torchrl.modules import MultiAgentMLP, ProbabilisticActor, TanhNormal
    from torchrl.objectives import ClipPPOLoss, ValueEstimators

    group = "agents"
    n_agents, size = env.n_agents, env.layout.size
    mlp = {"n_agents": n_agents, "share_params": True, "depth": 2, "num_cells": args.hidden,
           "activation_class": torch.nn.Tanh}
    actor_net = torch.nn.Sequential(
        MultiAgentMLP(n_agent_inputs=size, n_agent_outputs=2 * 3, centralised=False, **mlp),
        NormalParamExtractor())
    spec = env.full_action_spec_unbatched[group, "action"]
    policy = ProbabilisticActor(
        TensorDictModule(actor_net, in_keys=[(group, "observation")],
                         out_keys=[(group, "loc"), (group, "scale")]),
        spec=env.full_action_spec_unbatched, in_keys=[(group, "loc"), (group, "scale")],
        out_keys=[env.action_key], distribution_class=TanhNormal,
        distribution_kwargs={"low": spec.space.low, "high": spec.space.high},
        return_log_prob=True, log_prob_key=(group, "action_log_prob"))
    critic = TensorDictModule(
        MultiAgentMLP(n_agent_inputs=size, n_agent_outputs=1,
                      centralised=args.algorithm == "mappo", **mlp),
        in_keys=[(group, "observation")], out_keys=[(group, "state_value")])
    loss = ClipPPOLoss(actor_network=policy, critic_network=critic,
                       clip_epsilon=args.clip_epsilon, entropy_coeff=args.entropy_coef,
                       normalize_advantage=False)
    loss.set_keys(reward=(group, "reward"), action=env.action_key,
                  sample_log_prob=(group, "action_log_prob"), value=(group, "state_value"),
                  done=(group, "done"), terminated=(group, "terminated"))
    loss.make_value_estimator(ValueEstimators.GAE, gamma=args.gamma, lmbda=args.gae_lambda)
    return policy, critic, loss


def main(argv: list[str] | None = None) -> Path:
    args = parse_args(argv)
    import torch
    from torch.utils.tensorboard import SummaryWriter
    try:
        from torchrl.collectors import Collector
    except ImportError:  # torchrl < 0.11 names it SyncDataCollector
        from torchrl.collectors import SyncDataCollector as Collector
    from torchrl.data import LazyTensorStorage, ReplayBuffer, SamplerWithoutReplacement
    from torchrl.envs import RewardSum, TransformedEnv

    from auv_formation_env.task.versions import versioned
    from auv_formation_env.torchrl import make_env

    torch.manual_seed(args.seed)
    folder = Path(args.out) / run_name(args)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "args.json").write_text(json.dumps(dataclasses.asdict(args), indent=2))
    base = make_env(args.scenario, args.num_envs, seed=args.seed,
                    **versioned(args.reward_version, {"duration": args.duration}))
    env = TransformedEnv(base, RewardSum(in_keys=[base.reward_key],
                                         out_keys=[("agents", "episode_reward")],
                                         reset_keys=["_reset"]))
    policy, _, loss = build(args, env)
    collector = Collector(env, policy, frames_per_batch=args.frames_per_batch,
                                  total_frames=args.total_frames)
    buffer = ReplayBuffer(storage=LazyTensorStorage(args.frames_per_batch),
                          sampler=SamplerWithoutReplacement(), batch_size=args.minibatch_size)
    optimiser = torch.optim.Adam(loss.parameters(), lr=args.learning_rate)
    writer = SummaryWriter(str(folder / "tb"))
    rows, frames, start = [], 0, time.perf_counter()
    for iteration, data in enumerate(collector):
        with torch.no_grad():
            loss.value_estimator(data, params=loss.critic_network_params,
                                 target_params=loss.target_critic_network_params)
        buffer.extend(data.reshape(-1))
        for _ in range(args.epochs * (args.frames_per_batch // args.minibatch_size)):
            terms = loss(buffer.sample())
            total = terms["loss_objective"] + terms["loss_critic"] + terms["loss_entropy"]
            optimiser.zero_grad()
            total.backward()
            torch.nn.utils.clip_grad_norm_(loss.parameters(), args.max_grad_norm)
            optimiser.step()
        collector.update_policy_weights_()
        frames += data.numel()
        done = data["next", "done"].squeeze(-1)
        returns = data["next", "agents", "episode_reward"][done]
        row = {"iteration": iteration, "frames": frames,
               "agent_steps": frames * base.n_agents,
               "episode_reward": float(returns.mean()) if done.any() else float("nan"),
               "formation_error": float(data["next", "agents", "info", "formation_error"].mean()),
               "loss_objective": float(terms["loss_objective"]),
               "loss_critic": float(terms["loss_critic"])}
        rows.append(row)
        for key, value in row.items():
            if key not in ("iteration", "frames"):
                writer.add_scalar(f"train/{key}", value, frames)
    writer.close()
    collector.shutdown()
    with open(folder / "curve.csv", "w", newline="") as handle:
        out = csv.DictWriter(handle, fieldnames=list(rows[0]))
        out.writeheader()
        out.writerows(rows)
    torch.save(policy.state_dict(), folder / "policy.pt")
    summary = {"run": run_name(args), "frames": frames, "iterations": len(rows),
               "seconds": time.perf_counter() - start, "first": rows[0], "last": rows[-1]}
    print(json.dumps(summary))
    return folder


if __name__ == "__main__":
    main()
